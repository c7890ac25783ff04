"""Joint-space motion planning with OMPL's RRT-Connect around a checker of :mod:`harness.world.collision`.

Plans are reproducible: OMPL's RNG is seeded per attempt and planning stops on a budget of
validity checks (never on wall time), so a label never depends on machine load.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from harness.world.robot import RobotModel

PLAN_CHECK_BUDGET = 6000
"""Validity checks RRT-Connect may spend on one plan."""
CHECK_RESOLUTION = 0.004
"""OMPL's motion-validation resolution as a fraction of the joint space's extent."""
WAYPOINT_STEP = 0.03
"""Maximum joint change (rad) between consecutive executed waypoints."""


@dataclass
class PlanResult:
    """A planned joint path or the reason there is none."""

    path: np.ndarray | None
    """(K, dof) waypoints from start to goal, at most WAYPOINT_STEP apart; None on failure."""
    reason: str = "ok"
    """``ok``, ``start_invalid``, ``goal_invalid`` or ``no_plan``."""
    checks: int = 0
    """Validity checks spent."""
    seconds: float = 0.0
    """Wall time of planning (reported, never used to stop)."""
    extra: dict = field(default_factory=dict)


def plan(
    checker,
    robot: RobotModel,
    start: np.ndarray,
    goal: np.ndarray,
    *,
    seed: int,
    budget: int = PLAN_CHECK_BUDGET,
) -> PlanResult:
    """RRT-Connect from ``start`` to ``goal`` (full joint vectors; fingers held) within ``budget`` checks."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    t0 = time.perf_counter()
    checks0 = checker.stats.checks
    arm = robot.arm_index
    template = np.asarray(start, float).copy()

    def full(state_values) -> np.ndarray:
        q = template.copy()
        q[arm] = state_values
        return q

    if not checker.valid(start):
        return PlanResult(None, "start_invalid", checker.stats.checks - checks0, time.perf_counter() - t0)
    if not robot.within_limits(goal) or not checker.valid(goal):
        return PlanResult(None, "goal_invalid", checker.stats.checks - checks0, time.perf_counter() - t0)
    if _segment_valid(checker, start, goal):
        path = _densify(np.stack([start[arm], goal[arm]]))
        return PlanResult(path, "ok", checker.stats.checks - checks0, time.perf_counter() - t0)

    # setSeed re-seeds OMPL's seed generator, so every RNG created below (planner, samplers,
    # simplifier) is a function of `seed` alone; OMPL logs an error when RNGs existed before
    # (they do, from earlier plans, and are never used again), hence the silenced log.
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    dof = len(arm)
    space = ob.RealVectorStateSpace(dof)
    bounds = ob.RealVectorBounds(dof)
    for i, j in enumerate(arm):
        bounds.setLow(i, float(robot.lower[j]))
        bounds.setHigh(i, float(robot.upper[j]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda s: checker.valid(full([s[i] for i in range(dof)])))
    setup.getSpaceInformation().setStateValidityCheckingResolution(CHECK_RESOLUTION)
    s, g = space.allocState(), space.allocState()
    for i, j in enumerate(arm):
        s[i], g[i] = float(start[j]), float(goal[j])
    setup.setStartAndGoalStates(s, g)
    setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
    calls = [0]

    def stop() -> bool:
        # Count our own calls too: with an unreachable goal OMPL may stop calling the checker.
        calls[0] += 1
        return checker.stats.checks - checks0 >= budget or calls[0] > 20 * budget

    solved = setup.solve(ob.PlannerTerminationCondition(stop))
    if not solved or not setup.haveExactSolutionPath():
        return PlanResult(None, "no_plan", checker.stats.checks - checks0, time.perf_counter() - t0)
    setup.simplifySolution(
        ob.PlannerTerminationCondition(lambda: checker.stats.checks - checks0 >= 2 * budget)
    )
    states = setup.getSolutionPath().getStates()
    raw = np.array([[st[i] for i in range(dof)] for st in states])
    return PlanResult(_densify(raw), "ok", checker.stats.checks - checks0, time.perf_counter() - t0)


def _segment_valid(checker, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the straight joint-space segment a->b is collision free (checked every 0.02 rad)."""
    steps = max(2, int(np.ceil(np.abs(b - a).max() / 0.02)) + 1)
    return all(checker.valid(a + (b - a) * t) for t in np.linspace(0.0, 1.0, steps)[1:-1])


def _densify(path: np.ndarray) -> np.ndarray:
    """Insert waypoints so consecutive ones differ by at most WAYPOINT_STEP on every joint."""
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, int(np.ceil(np.abs(b - a).max() / WAYPOINT_STEP)))
        out.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.array(out)
