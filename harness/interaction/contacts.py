"""The contact rule of docs/PROTOCOL.md section 3, checked after every physics step.

Fingers and hand may touch only the target link; other arm links may touch only the robot;
any robot part touching an occluder or the ground is a failure. Contacts count when a contact
point's impulse exceeds 1e-4. The monitor keeps the first forbidden contact (bodies, point, time).
When one physics step breaks the rule more than once, it keeps the violation that ranks first
(``choose``): PhysX lists a step's contacts in an order that varies between processes, so "the
first in the list" would make the recorded reason and bodies depend on the process.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.world.robot import HAND_LINKS

IMPULSE_THRESHOLD = 1e-4
REASON_RANK = {"occluder_collision": 0, "ground_collision": 1, "arm_collision": 2}
"""Which violation of one step is recorded: the environment's (occluders) before the ground's before
the robot's own (other target links)."""


@dataclass
class ForbiddenContact:
    """The first contact that broke the rule."""

    reason: str
    """``occluder_collision``, ``ground_collision`` or ``arm_collision``."""
    robot_link: str
    """The robot link involved."""
    other: str
    """The other body: ``occluder_<k>``, ``ground`` or ``target/<link>``."""
    point: list[float]
    """World position of the contact point."""
    time: float
    """Simulated seconds since monitoring started."""
    impulse: float = 0.0
    """The largest contact-point impulse of the contact (N s)."""


def choose(violations: list[ForbiddenContact]) -> ForbiddenContact:
    """The violation of one physics step to record, whatever order the contacts came in.

    Ranked by reason (``REASON_RANK``), then the other body's name, the robot link, the larger
    impulse and the point, so the choice is a function of the set of violations alone.
    """
    return min(
        violations,
        key=lambda v: (REASON_RANK[v.reason], v.other, v.robot_link, -v.impulse, tuple(v.point)),
    )


class ContactMonitor:
    """Classifies the contacts of each physics step against the rule; keeps the first violation.

    ``allowed_link`` is the target link the hand may touch (the link of the target point).
    """

    def __init__(self, world, *, allowed_link: str | None, timestep: float):
        import sapien

        env = world.env
        self.timestep = timestep
        self.steps = 0
        self.active = False
        self.first: ForbiddenContact | None = None
        self.touched_allowed = False
        # Keyed by the physics components that contacts name (SAPIEN hands back the same wrapper
        # object for a component every step), so a step costs one dict look-up per contact body.
        self.robot: dict[object, str] = {link._objs[0]: link.name for link in env.agent.robot.get_links()}
        ground = env.ground._objs[0].find_component_by_type(sapien.physx.PhysxRigidStaticComponent)
        self.other: dict[object, str] = {ground: "ground"}
        for k, actor in enumerate(env.occluders):
            body = actor._objs[0].find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
            self.other[body] = f"occluder_{k}"
        for link in env.target.get_links():
            self.other[link._objs[0]] = f"target/{link.name}"
        self.allowed = f"target/{allowed_link}" if allowed_link else None
        self.px = world.px

    def start(self) -> None:
        """Begin enforcing the rule (from the start pose on)."""
        self.active = True
        self.steps = 0

    def __call__(self) -> None:
        """The per-step hook."""
        if not self.active:
            return
        self.steps += 1
        if self.first is not None:
            return
        robot = self.robot
        violations: list[ForbiddenContact] = []
        for contact in self.px.get_contacts():
            b0, b1 = contact.bodies
            if b0 in robot:
                robot_link, other = robot[b0], b1
            elif b1 in robot:
                robot_link, other = robot[b1], b0
            else:
                continue
            if other in robot:
                continue  # robot-robot contacts are allowed
            name = self.other.get(other, "unknown")
            allowed = name == self.allowed and robot_link in HAND_LINKS
            if allowed and self.touched_allowed:
                continue  # nothing left to learn from this contact
            # The same float32 arithmetic as np.linalg.norm (sqrt of the dot), without its overhead.
            impulses = [np.sqrt(i.dot(i)) for i in (p.impulse for p in contact.points)]
            if not impulses or max(impulses) <= IMPULSE_THRESHOLD:
                continue
            if allowed:
                self.touched_allowed = True
                continue
            if name.startswith("occluder"):
                reason = "occluder_collision"
            elif name == "ground":
                reason = "ground_collision"
            else:
                reason = "arm_collision"
            strongest = int(np.argmax(impulses))
            point = contact.points[strongest].position
            violations.append(
                ForbiddenContact(
                    reason,
                    robot_link,
                    name,
                    [float(v) for v in point],
                    self.steps * self.timestep,
                    float(impulses[strongest]),
                )
            )
        if violations:
            self.first = choose(violations)
