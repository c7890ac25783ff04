"""The contact rule of docs/PROTOCOL.md section 3, checked after every physics step.

Fingers and hand may touch only the target link; other arm links may touch only the robot;
any robot part touching an occluder or the ground is a failure. Contacts count when a contact
point's impulse exceeds 1e-4. The monitor keeps the first forbidden contact (bodies, point, time).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.interaction.robot import HAND_LINKS

IMPULSE_THRESHOLD = 1e-4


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


class ContactMonitor:
    """Classifies the contacts of each physics step against the rule; keeps the first violation.

    ``allowed_link`` is the target link the hand may touch (the link of the target point).
    """

    def __init__(self, world, *, allowed_link: str | None, timestep: float):
        env = world.env
        self.timestep = timestep
        self.steps = 0
        self.active = False
        self.first: ForbiddenContact | None = None
        self.touched_allowed = False
        self.robot: dict[object, str] = {
            link._objs[0].entity: link.name for link in env.agent.robot.get_links()
        }
        self.other: dict[object, str] = {env.ground._objs[0]: "ground"}
        for k, actor in enumerate(env.occluders):
            self.other[actor._objs[0]] = f"occluder_{k}"
        for link in env.target.get_links():
            self.other[link._objs[0].entity] = f"target/{link.name}"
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
        for contact in self.px.get_contacts():
            e0, e1 = contact.bodies[0].entity, contact.bodies[1].entity
            if e0 in self.robot:
                robot_link, other = self.robot[e0], e1
            elif e1 in self.robot:
                robot_link, other = self.robot[e1], e0
            else:
                continue
            if other in self.robot:
                continue  # robot-robot contacts are allowed
            impulses = [np.linalg.norm(p.impulse) for p in contact.points]
            if not impulses or max(impulses) <= IMPULSE_THRESHOLD:
                continue
            name = self.other.get(other, "unknown")
            if name == self.allowed and robot_link in HAND_LINKS:
                self.touched_allowed = True
                continue
            if name.startswith("occluder"):
                reason = "occluder_collision"
            elif name == "ground":
                reason = "ground_collision"
            else:
                reason = "arm_collision"
            point = contact.points[int(np.argmax(impulses))].position
            self.first = ForbiddenContact(
                reason, robot_link, name, [float(v) for v in point], self.steps * self.timestep
            )
            return
