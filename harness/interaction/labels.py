"""Labelled target points of a scene, each also labelled in free space (every occluder removed).

The free-space label answers the benchmark's premise question for one attempt: would the robot
at R have succeeded (or failed) at this point had the occluders not been there? The same
attempt (point, normal, R, seed) is replayed in a copy of the settled scene without occluders.
The harness run labels its evaluation points this way, data collection labels every record this
way, and :mod:`harness.evaluation.influence` aggregates both into occluder influence.
"""

from __future__ import annotations

import copy
import time
from typing import Any

from harness import seeding
from harness.scenario import Scenario
from harness.world.spec import SceneSpec


def free_space_spec(spec: SceneSpec) -> SceneSpec:
    """The settled spec with every occluder removed (target joints and robots unchanged).

    Occluders touching the target were removed before settling, so removing the others leaves
    the target where it rests.
    """
    free = copy.deepcopy(spec)
    free.occluders = []
    return free


class FreeSpace:
    """A lazily built occluder-free twin of a World, to replay attempts in free space."""

    def __init__(self, spec: SceneSpec, *, gripper: bool = False):
        self.spec = free_space_spec(spec)
        self.gripper = gripper
        self._world = None
        self._interactor = None

    def run(self, attempt, **kwargs):
        """The Record of ``attempt`` in free space (a scene without occluders returns None: same scene)."""
        from harness.interaction.primitives import Interactor
        from harness.world.scene import build_world

        if self._interactor is None:
            self._world = build_world(self.spec, gripper=self.gripper)
            self._interactor = Interactor(self._world)
        return self._interactor.run(attempt, **kwargs)

    def close(self) -> None:
        """Release the twin's simulation."""
        if self._world is not None:
            self._world.close()
            self._world = self._interactor = None


def label_points(
    scenario: Scenario,
    spec: SceneSpec,
    obs,
    interactor,
    task: str,
    index: int,
    *,
    free: FreeSpace | None = None,
    points: int | None = None,
    timings: dict[str, float] | None = None,
) -> list[dict[str, Any]]:
    """The evaluation's labelled points of scene ``index`` for ``task`` (and their free-space labels).

    Every point is a distinct cloud point (:class:`~harness.interaction.points.DistinctPoints`); the
    row's ``handle_shortfall`` says its draw wanted a handle but found every visible handle point
    taken.

    Points and seeds come from the streams ``eval/points/<task>`` and ``eval/label/<task>`` at
    (index, j), so the harness run and ``harness influence`` label exactly the same attempts;
    ``points`` keeps the first ``points`` of them (default: the scenario's ``points_per_scene``).
    ``timings``, when given, gets the seconds and counts of the attempts with the occluders
    (``attempts_s``, ``attempts``) and without them (``free_s``, ``free_attempts``; the free-space
    twin's first attempt builds it).
    """
    from harness.interaction.points import DistinctPoints, attempt_at

    seed, ev = scenario.seed, scenario.evaluation
    rows = []
    drawer = DistinctPoints(obs, task, handle_fraction=ev.handle_fraction)
    for j in range(ev.points_per_scene if points is None else points):
        rng = seeding.rng(seed, f"eval/points/{task}", index, j)
        point = drawer.draw(rng)
        if point < 0:
            continue
        k = j % len(spec.robots)
        attempt = attempt_at(
            obs,
            point,
            task=task,
            robot=spec.robots[k],
            seed=seeding.int_seed(seed, f"eval/label/{task}", index, j),
        )
        t0 = time.perf_counter()
        record = interactor.run(attempt)
        _count(timings, "attempts", time.perf_counter() - t0)
        row: dict[str, Any] = {
            "j": j,
            "point": int(point),
            "robot": k,
            "label": int(record.label),
            "reason": record.reason,
            "xyz": [round(float(v), 4) for v in attempt.point],
            "link": attempt.link,
            "handle": bool(attempt.handle),
            "handle_shortfall": drawer.last_shortfall,
        }
        if record.contact and record.contact.get("blocked_by"):
            row["blocked_by"] = record.contact["blocked_by"]
        if free is not None:
            if spec.occluders:
                t0 = time.perf_counter()
                free_record = free.run(attempt)
                _count(timings, "free", time.perf_counter() - t0)
                row["free_label"], row["free_reason"] = int(free_record.label), free_record.reason
            else:
                row["free_label"], row["free_reason"] = row["label"], row["reason"]
        rows.append(row)
    return rows


def _count(timings: dict[str, float] | None, name: str, seconds: float) -> None:
    """Add one attempt of ``seconds`` to ``timings[name + "_s"]`` and its count."""
    if timings is None:
        return
    count = "attempts" if name == "attempts" else f"{name}_attempts"
    timings[f"{name}_s"] = round(timings.get(f"{name}_s", 0.0) + seconds, 4)
    timings[count] = timings.get(count, 0) + 1
