"""The drive targets written by harness.interaction.control equal those of ManiSkill's controllers."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from harness.interaction.control import DriveTargets
from harness.interaction.primitives import GRIP_CLOSED, GRIP_OPEN, Interactor
from harness.scenario import load_scenario
from harness.world.scene import build_world, scene_spec
from tests.conftest import SCENARIOS

pytestmark = pytest.mark.sim


def _targets(agent) -> np.ndarray:
    """Every active joint's position and velocity drive target, as PhysX holds them."""
    joints = [j._objs[0] for j in agent.robot.get_active_joints()]
    return np.concatenate([np.concatenate([j.drive_target, j.drive_velocity_target]) for j in joints]).astype(
        np.float32
    )


@pytest.mark.parametrize("gripper", [False, True], ids=["panda", "flying_gripper"])
def test_written_targets_equal_maniskills(gripper):
    spec = scene_spec(load_scenario(SCENARIOS / "smoke.yaml"), 0)
    world = build_world(spec, gripper=gripper)
    try:
        interactor = Interactor(world)
        agent = world.env.agent
        drives = DriveTargets(agent, gripper=gripper)
        rng = np.random.default_rng(0)
        size = agent.controller.single_action_space.shape[0]
        for k in range(40):
            action = rng.uniform(-1.5, 1.5, size).astype(np.float32)
            action[-1] = (GRIP_OPEN, GRIP_CLOSED, 0.3)[k % 3]  # commands seen before, and a new one
            # Copies: ManiSkill keeps a view of the action it was given and writes into it on reset.
            agent.set_action(torch.from_numpy(action.copy())[None])
            expected = _targets(agent)
            interactor.reset(None if gripper else spec.robots[0])  # other targets in between
            agent.set_action(torch.from_numpy(-action)[None])
            drives.apply(action.copy())
            np.testing.assert_array_equal(_targets(agent), expected)
        assert set(drives.finger_targets) == {GRIP_OPEN, GRIP_CLOSED, float(np.float32(0.3))}
        assert drives.velocity is not gripper
    finally:
        world.close()
