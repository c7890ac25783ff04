"""The drive targets of an action, written straight to the robot's PhysX joints.

ManiSkill's ``agent.set_action`` turns an action into drive targets through torch (batching, shape
checks, clipping and scaling, the mimic gripper's bookkeeping): about a third of a control step's
overhead in an attempt, for a handful of numbers. The controllers this harness uses make those
numbers simple, and :class:`DriveTargets` writes them itself:

- the arm (``pd_joint_pos_vel`` for the Panda, ``pd_joint_pos`` for the flying gripper's free
  joints; no deltas, no interpolation, no normalisation): each joint's position target is its
  action entry as float32, and for ``pd_joint_pos_vel`` its velocity target too;
- the mimic gripper (normalised, one command for both fingers): its two targets are a function
  of the command alone, so the first time a command is seen ManiSkill sets it, and the targets it
  wrote are read back from the joints and reused.

tests/interaction/test_control.py checks every target against ManiSkill's own path.
"""

from __future__ import annotations

import numpy as np
import torch


class DriveTargets:
    """Sets an action's drive targets the way the agent's controllers would (see the module docstring)."""

    def __init__(self, agent, *, gripper: bool):
        controllers = agent.controller.controllers
        arm = controllers["root" if gripper else "arm"]
        self.agent = agent
        self.arm = [joint._objs[0] for joint in arm.joints]
        self.fingers = [joint._objs[0] for joint in controllers["gripper"].joints]
        self.velocity = bool(getattr(arm, "sets_target_qvel", False))
        """Whether the arm's controller sets velocity targets (the Panda's position-velocity one)."""
        self.finger_targets: dict[float, list[np.ndarray]] = {}
        """The finger targets ManiSkill set for each gripper command, as read back from the joints."""

    def apply(self, action: np.ndarray) -> None:
        """Set the drive targets of ``action`` (float32: arm positions, [arm velocities,] gripper)."""
        action = np.ascontiguousarray(action, dtype=np.float32)
        if np.isnan(action).any():  # ManiSkill's own check, kept so a NaN action fails as it did
            raise ValueError("Action cannot be NaN. Environment received:", action)
        command = float(action[-1])
        fingers = self.finger_targets.get(command)
        if fingers is None:
            # ManiSkill's own path, once per command. A copy: its position-velocity controller keeps
            # a view of the action as its target and writes the joint positions into it on reset.
            self.agent.set_action(torch.from_numpy(action.copy())[None])
            self.finger_targets[command] = [np.array(j.drive_target, dtype=np.float32) for j in self.fingers]
            return
        n = len(self.arm)
        for k, joint in enumerate(self.arm):
            joint.drive_target = action[k : k + 1]
        if self.velocity:
            for k, joint in enumerate(self.arm):
                joint.drive_velocity_target = action[n + k : n + k + 1]
        for joint, target in zip(self.fingers, fingers, strict=True):
            joint.drive_target = target
