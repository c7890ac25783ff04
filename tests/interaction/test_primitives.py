"""Interactions that really simulate: push and pull in free space, blocked, out of reach, replayable."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from harness.assets import library
from harness.assets.targets import target_shape_ids
from harness.interaction.primitives import Interactor
from harness.interaction.record import Attempt
from harness.scenario import load_scenario
from harness.world.sampling import camera_spec, yaw_quaternion
from harness.world.scene import settle_draft
from harness.world.spec import OccluderPlacement, SceneSpec, TargetPlacement
from tests.conftest import SCENARIOS

pytestmark = pytest.mark.sim


def _cabinet_with_drawer():
    """The first train cabinet with a drawer whose front centre is 0.5-0.85 m above the ground.

    (A floor-standing Panda points its hand horizontally forward only from about 0.5 m up: its
    joint limits, not the harness, make lower frontal pushes ``ik_fail``.)
    """
    for shape_id in target_shape_ids("cabinet", "train"):
        model = library.target_model("cabinet", shape_id)
        for name, geometry in model.links.items():
            if geometry.semantic != "drawer":
                continue
            joint = model.joint_of(name)
            pose = model.link_poses[name]
            front = [p for p, h in zip(geometry.parts, geometry.handle, strict=True) if not h][0]
            centre = pose[:3, :3] @ front.bounds.mean(axis=0) + pose[:3, 3]
            if 0.5 < centre[2] < 0.85:
                return shape_id, model, name, joint, front, pose
    raise AssertionError("no cabinet with a raised drawer")


@pytest.fixture(scope="module")
def drawer_scene():
    scenario = load_scenario(SCENARIOS / "train.yaml")
    scenario = scenario.model_copy(update={"occluders": scenario.occluders.model_copy(update={"count": 0})})
    shape_id, model, link, joint, front, pose = _cabinet_with_drawer()
    half_open = {name: 0.0 for name, j in model.joints.items() if j.type in ("revolute", "prismatic")}
    half_open[joint.name] = 0.5 * (joint.upper - joint.lower) + joint.lower
    lo, hi = model.bounds
    # The point: the middle of the drawer front, at its half-open position (drawers slide along -x).
    centre = pose[:3, :3] @ front.bounds.mean(axis=0) + pose[:3, 3]
    face_x = pose[0, 3] + front.bounds[0][0] * pose[0, 0] - half_open[joint.name]
    point = np.array([face_x, centre[1], centre[2]])
    robot = [2.4 * float(lo[0]) - 0.3, float(centre[1]), 0.0]  # the default stand-off: 0.2-0.4 m
    spec = SceneSpec(
        scenario="drawer_test",
        scenario_version=1,
        seed=0,
        index=0,
        target=TargetPlacement("cabinet", shape_id, half_open),
        occluders=[],
        robots=[robot],
        camera=camera_spec(scenario, (lo + hi) / 2, np.random.default_rng(0)),
    )
    world = settle_draft(spec, scenario)
    # Snap the point onto the drawer's front as the camera sees it: frontal, and at least 8 cm from
    # its handle (the fingertips start 5 cm out, where a protruding handle would be in the way).
    obs = world.observe()
    on_link = obs.link == obs.link_names.index(link)
    handle = obs.xyz[obs.handle]  # of every link: a neighbouring drawer's handle is in the way too
    front_points = np.flatnonzero(on_link & ~obs.handle & (obs.normal[:, 0] < -0.99))
    front_points = front_points[
        obs.xyz[front_points, 0] < obs.xyz[front_points, 0].min() + 0.01
    ]  # outer face
    if len(handle):
        clear = np.linalg.norm(obs.xyz[front_points][:, None] - handle[None], axis=2).min(axis=1) > 0.08
        front_points = front_points[clear]
    assert front_points.size, "the drawer front is visible"
    nearest = front_points[np.argmin(np.linalg.norm(obs.xyz[front_points][:, 1:] - point[1:], axis=1))]
    point = obs.xyz[nearest].astype(float)
    yield world, spec, link, point, scenario
    world.close()


def _push(point, link, robot, seed=0, task="push", handle=False):
    return Attempt(
        task=task,
        point=point.tolist(),
        normal=[-1.0, 0.0, 0.0],
        link=link,
        robot=robot,
        seed=seed,
        handle=handle,
    )


def test_push_drawer_in_free_space_succeeds(drawer_scene):
    world, spec, link, point, _ = drawer_scene
    record = Interactor(world).run(_push(point, link, spec.robots[0]))
    assert record.reason == "success", record
    assert record.label == 1 and record.joint_delta < -0.01 and record.direction_cosine > 0.5


def test_same_seed_same_record(drawer_scene):
    world, spec, link, point, _ = drawer_scene
    interactor = Interactor(world)
    a = interactor.run(_push(point + [0, 0.03, 0], link, spec.robots[0], seed=7))
    b = interactor.run(_push(point + [0, 0.03, 0], link, spec.robots[0], seed=7))
    da, db = a.to_dict(), b.to_dict()
    da.pop("timings"), db.pop("timings")
    assert da == db


def test_point_beyond_reach_is_ik_fail(drawer_scene):
    world, spec, link, point, _ = drawer_scene
    far = [spec.robots[0][0] - 1.5, spec.robots[0][1], 0.0]
    record = Interactor(world).run(_push(point, link, far))
    assert record.reason == "ik_fail" and record.label == 0


def test_box_on_the_approach_blocks_the_push_and_free_space_does_not(drawer_scene):
    world, spec, link, point, scenario = drawer_scene
    blocked = copy.deepcopy(spec)
    blocked.settled = False
    # A bottle of the library, taller than p, its back 3 cm in front of the drawer: on the approach.
    bounds = library.occluder_shape("bottle", 0).bounds()
    scale = float(point[2] + 0.1) / float(bounds[1][2])
    back = float(bounds[1][0]) * scale
    # 15 cm further back than the fixture's R, so the ready pose stays clear of the bottle.
    robot = [spec.robots[0][0] - 0.15, spec.robots[0][1], 0.0]
    blocked.robots = [robot]
    blocked.occluders = [
        OccluderPlacement(
            "bottle",
            0,
            scale=scale,
            position=[float(point[0]) - 0.03 - back, float(point[1]), 0.001],
            quaternion=yaw_quaternion(0.0),
        )
    ]
    w = settle_draft(blocked, scenario)
    try:
        assert len(w.spec.occluders) == 1, w.spec.discarded
        assert w.spec.robots[0] == robot, "the ready pose at R is clear of the bottle"
        record = Interactor(w).run(_push(point, link, robot))
    finally:
        w.close()
    assert record.label == 0
    assert record.reason in ("occluder_collision", "approach_blocked"), record
    if record.reason == "approach_blocked":
        assert "occluder" in record.contact["blocked_by"]
    free = Interactor(world).run(_push(point, link, robot))
    assert free.reason == "success", free


def test_planned_path_is_free_of_self_collision(drawer_scene):
    """A plan to a start pose far to the side: every waypoint clears the scene and the arm itself."""
    from harness.interaction import planning
    from harness.world.robot import look_rotation, pose_from

    world, spec, link, point, _ = drawer_scene
    interactor = Interactor(world)
    interactor.reset(spec.robots[0])
    checker = interactor.oracle_checker()
    robot = interactor.robot
    side = np.array([point[0] - 0.1, point[1] - 0.35, 0.15])
    rng = np.random.default_rng(0)
    goals = [
        q
        for q in robot.ik_solutions(
            pose_from(side, look_rotation(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))), rng
        )
        if checker.valid(q)
    ]
    assert goals, "the side pose has a collision-free IK solution"
    result = planning.plan(checker, robot, robot.rest.copy(), goals[0], seed=3)
    assert result.path is not None, result.reason
    for waypoint in result.path:
        q = robot.rest.copy()
        q[robot.arm_index] = waypoint
        poses = robot.link_poses(q)
        assert checker.robot_shapes.free_of_self(np.stack(poses), poses)
        assert checker.valid(q)


def test_pull_handle_in_free_space_succeeds(drawer_scene):
    world, spec, link, point, _ = drawer_scene
    world.env.reset_objects()  # earlier tests leave the drawer where their last attempt moved it
    obs = world.observe()
    on_link = (obs.link == obs.link_names.index(link)) & obs.handle & (obs.normal[:, 0] < -0.99)
    candidates = np.flatnonzero(on_link)
    assert candidates.size, "the drawer's handle is visible"
    interactor = Interactor(world)
    # Handle points nearest the handle's centre, most frontal first.
    centre = obs.xyz[candidates].mean(axis=0)
    order = candidates[np.argsort(np.linalg.norm(obs.xyz[candidates] - centre, axis=1))]
    reasons = []
    for index in order[:3]:
        attempt = Attempt(
            task="pull",
            point=obs.xyz[index].tolist(),
            normal=obs.normal[index].tolist(),
            link=link,
            robot=spec.robots[0],
            seed=1,
            handle=True,
        )
        record = interactor.run(attempt)
        reasons.append(record.reason)
        if record.label:
            assert record.joint_delta > 0.01 and record.grasp_opening > 0.01
            return
    raise AssertionError(f"no pull of the handle succeeded: {reasons}")


def test_rrt_ca_plans_around_the_cloud(drawer_scene):
    """RRT-CA proposes points on the observed target and its plans avoid the observed cloud."""
    from methods.registry import method_class

    world, spec, link, point, _ = drawer_scene
    world.env.reset_objects()  # earlier tests leave the drawer where their last attempt moved it
    obs = world.observe()
    method = method_class("rrt_ca")()
    picks = method.propose(
        obs, np.asarray(spec.robots[0]), "push", np.random.default_rng(0), n=20, threshold=0.5
    )
    assert picks.shape == (20,) and np.all(obs.on_target[picks])
    attempt = _push(point, link, spec.robots[0])
    attempt.planner = "cloud"
    record = Interactor(world).run(attempt, cloud_xyz=obs.xyz)
    assert record.reason == "success", record
