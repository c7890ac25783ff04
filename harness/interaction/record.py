"""What one interaction is asked to do (Attempt) and what happened (Record), as plain data."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

REASONS = (
    "success",
    "ik_fail",
    "approach_blocked",
    "plan_fail",
    "occluder_collision",
    "arm_collision",
    "ground_collision",
    "grasp_fail",
    "no_motion",
    "wrong_direction",
    "unstable_sim",
    "start_invalid",
    "start_missed",
)
"""Every label reason (docs/PROTOCOL.md section 3).

``approach_blocked``: the start pose has IK solutions but every one collides (scene or self).
``start_invalid``: the ready pose collides; ``start_missed``: the arm did not arrive at the start
pose along its plan. Both are the harness's failures (with the oracle planner), as is
``unstable_sim``: :data:`HARNESS_REASONS`.
"""
HARNESS_REASONS = frozenset({"start_invalid", "start_missed", "unstable_sim"})
"""Reasons that blame the harness, not the environment: they must never occur with the oracle planner."""
NOT_MOVED_REASONS = frozenset({"ik_fail", "approach_blocked", "plan_fail", "start_invalid"})
"""Reasons with which an attempt ends before the arm leaves its ready pose (nothing to replay)."""


@dataclass
class Attempt:
    """One interaction to simulate: push or pull the target point p along its normal n."""

    task: str
    """``push`` or ``pull``."""
    point: list[float]
    """Target point p (world frame) on a movable link."""
    normal: list[float]
    """Outward unit normal n at p."""
    link: str
    """Name of the target link p lies on."""
    robot: list[float] | None
    """Robot base position R, or None for Where2Act's flying gripper."""
    planner: str = "oracle"
    """Geometry the planner avoids: ``oracle`` (simulator meshes) or ``cloud`` (observed points)."""
    seed: int = 0
    """Seed of every random choice of the attempt (IK restarts, OMPL)."""
    handle: bool = False
    """Whether p lies on a handle."""


@dataclass
class Record:
    """The outcome of an Attempt."""

    attempt: Attempt
    """What was tried."""
    label: int
    """1 on success, 0 otherwise."""
    reason: str
    """One of REASONS."""
    joint: str | None = None
    """The joint of the touched link."""
    joint_delta: float = 0.0
    """Signed change of that joint (m or rad)."""
    direction_cosine: float | None = None
    """Cosine between the motion of p and the intended direction (-n push, n pull)."""
    point_motion: float = 0.0
    """Distance p moved (m)."""
    contact: dict[str, Any] | None = None
    """The first forbidden contact: reason, robot link, other body, point, time."""
    grasp_opening: float | None = None
    """Finger opening right after closing on the handle (pull); the grasp holds if > 0.01."""
    final_opening: float | None = None
    """Finger opening at the end of the pull (the handle may slip once the joint hits its limit)."""
    sim_steps: int = 0
    """Physics steps simulated."""
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds per stage: ik, plan, execute, contacts, total; also plan_checks, and first_missed_by (m)
    when a missed start pose was planned again (:meth:`~harness.interaction.primitives.Interactor.run`)."""

    def to_dict(self) -> dict[str, Any]:
        """A flat JSON-friendly dict (attempt fields prefixed by nothing, timings kept nested)."""
        out = asdict(self)
        out.update(out.pop("attempt"))
        return out
