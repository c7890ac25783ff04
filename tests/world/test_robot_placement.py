"""Robot positions are valid in the settled scene: the ready pose touches nothing, not even itself."""

from __future__ import annotations

import numpy as np
import pytest

from harness.scenario import load_scenario
from harness.world.sampling import DraftDiscarded, draft_scene, target_frame
from harness.world.scene import _ready_pose_checker, ready_pose_blocked, settle_draft
from tests.conftest import SCENARIOS

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def crowded():
    """Train scenes with several robots each and joints often wide open: many chances to collide."""
    scenario = load_scenario(SCENARIOS / "train_multi.yaml")
    robot = scenario.robot.model_copy(update={"per_scene": 3})
    joints = scenario.target.joint_init.model_copy(update={"random_fraction": 1.0})
    target = scenario.target.model_copy(update={"joint_init": joints})
    return scenario.model_copy(update={"robot": robot, "target": target})


def test_ready_pose_is_clear_at_every_accepted_robot_position(crowded):
    accepted = 0
    for index in range(10):
        try:
            spec = draft_scene(crowded, index, 0)
            world = settle_draft(spec, crowded)
        except DraftDiscarded as exc:
            assert exc.reason, "a discarded draft says why"
            continue
        try:
            assert ready_pose_blocked(world) == []
            robot, checker = _ready_pose_checker(world)
            for position in spec.robots:
                world.place_robot(position)
                # The base itself is outside every occluder and every (opened) target part, and
                # the ready pose is free with the fingers open (pull) and closed (push).
                closed = robot.rest.copy()
                closed[robot.finger_index] = 0.0
                assert checker.valid(robot.rest) and checker.valid(closed)
            min_x, _, _ = target_frame(spec)
            assert all(x < min_x for x, _, _ in spec.robots), "robots stand in front of the target"
            accepted += len(spec.robots)
        finally:
            world.close()
    assert accepted >= 6, f"only {accepted} accepted robot positions"


def test_a_robot_inside_the_target_is_redrawn(crowded):
    """The check is not vacuous: R moved against the target's front is rejected and redrawn."""
    from harness.world.scene import validate_robots

    for index in range(10):
        try:
            spec = draft_scene(crowded, index, 0)
            world = settle_draft(spec, crowded)
        except DraftDiscarded:
            continue
        break
    try:
        min_x, _, y_mid = target_frame(spec)
        bad = [min_x + 0.02, y_mid, 0.0]  # the base inside the target's front
        spec.robots[0] = bad
        validate_robots(world, crowded)
        assert spec.robots[0] != bad and ready_pose_blocked(world) == []
        rejected = [d for d in spec.discarded if d.get("what") == "robot" and d["position"] == bad]
        assert (
            rejected
            and rejected[0]["reason"] == "ready_pose_collides"
            and "target" in rejected[0]["blocked_by"]
        )
    finally:
        world.close()


def test_checker_sees_self_collision_and_the_ready_pose_is_free(crowded):
    for draft in range(20):  # the first draft that places every occluder (exact counts)
        try:
            spec = draft_scene(crowded, 0, draft)
            world = settle_draft(spec, crowded)
            break
        except DraftDiscarded:
            continue
    try:
        robot, checker = _ready_pose_checker(world)
        world.place_robot(spec.robots[0])
        assert "self" not in checker.blocking(robot.rest)
        folded = robot.rest.copy()
        folded[robot.arm_index] = [0.0, 0.0, 0.0, -0.07, 0.0, 0.0, 0.0]
        # Hand folded back onto link 5 (joint 6 at 0): the SRDF does not exempt that pair.
        assert "self" in checker.blocking(folded)
        assert np.isfinite(robot.hand_to_tcp) and abs(robot.hand_to_tcp - 0.1034) < 1e-3
    finally:
        world.close()


def test_a_position_where_closed_fingers_cut_into_the_target_is_redrawn():
    """test.yaml scene 13: at the first R drawn, the open fingers straddle the cabinet and the
    closed ones (a push's approach state) cut into it; that R is redrawn, not kept."""
    from harness.world.scene import scene_spec

    spec = scene_spec(load_scenario(SCENARIOS / "test.yaml"), 13)
    rejected = [d for d in spec.discarded if d["what"] == "robot"]
    assert rejected and rejected[0]["reason"] == "ready_pose_collides"
    assert rejected[0]["blocked_by"] == ["target"]
    assert spec.robots[0] != rejected[0]["position"]
