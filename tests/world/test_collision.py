"""The oracle checker's pruned tests give the answers of testing every object pair with fcl.

``MeshChecker`` (and ``CloudChecker``'s self-collision test) asks fcl only about the object pairs
whose bounds come close (bounding spheres of the robot's pieces against boxes of the scene's, the
ground and each other). Here a brute-force
reference poses every piece and tests every pair, on configurations across the joint space and
around start poses at the target, in a scene with occluders.
"""

from __future__ import annotations

import fcl
import numpy as np
import pytest

from harness.errors import HarnessError
from harness.interaction.points import DistinctPoints, attempt_at
from harness.interaction.primitives import Interactor
from harness.scenario import load_scenario
from harness.world import collision
from harness.world.robot import look_rotation, pose_from
from harness.world.scene import build_world, scene_spec
from tests.conftest import SCENARIOS

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def checker_scene():
    scenario = load_scenario(SCENARIOS / "train.yaml").with_occluders(3)
    for index in range(40):
        try:
            spec = scene_spec(scenario, index)
        except HarnessError:
            continue
        world = build_world(spec)
        yield world, spec
        world.close()
        return
    raise AssertionError("no 3-occluder train scene in 40")


def _collide(a, b) -> bool:
    return bool(fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()))


def _posed(shapes, poses, *, exact: bool = False) -> list[tuple[int, fcl.CollisionObject]]:
    out = []
    for index, objects in shapes.exact if exact else shapes.links:
        for obj, local in objects:
            matrix = poses[index] if local is None else poses[index] @ local
            obj.setTransform(fcl.Transform(matrix[:3, :3], matrix[:3, 3]))
            out.append((index, obj))
    return out


def _brute_blocking(checker: collision.MeshChecker, qpos: np.ndarray) -> list[str]:
    """Every piece posed, every pair tested: what ``blocking`` must answer."""
    poses = checker.robot.link_poses(qpos)
    names = checker.robot.link_names
    out = []
    for group, scene in checker.scene.items():
        shapes = checker.near_shapes if group == "target" else checker.robot_shapes
        if any(_collide(o, s) for _, o in _posed(shapes, poses) for s in scene.objects):
            out.append(group)
    moving = [o for i, o in _posed(checker.robot_shapes, poses) if names[i] != collision.BASE_LINK]
    if any(_collide(o, checker.ground) for o in moving):
        out.append("ground")
    if _self_collides(checker.robot_shapes, checker.robot, poses):
        out.append("self")
    return out


def _self_collides(shapes, robot, poses) -> bool:
    """Every exact piece posed, every piece pair of two links the SRDF does not exempt tested."""
    exempt = collision.srdf_exempt_pairs()
    names = robot.link_names
    posed = _posed(shapes, poses, exact=True)
    return any(
        _collide(a, b)
        for k, (ia, a) in enumerate(posed)
        for ib, b in posed[k + 1 :]
        if ia != ib and frozenset((names[ia], names[ib])) not in exempt
    )


def _configurations(interactor: Interactor, world, spec, rng) -> list[np.ndarray]:
    robot = interactor.robot
    lo, hi = robot.lower[robot.arm_index], robot.upper[robot.arm_index]
    out = []
    for _ in range(120):
        q = robot.rest.copy()
        q[robot.arm_index] = rng.uniform(lo, hi)
        out.append(q)
    obs = world.observe()
    drawer = DistinctPoints(obs, "push", handle_fraction=0.5)
    for j in range(4):
        point = drawer.draw(rng)
        if point < 0:
            continue
        attempt = attempt_at(obs, point, task="push", robot=spec.robots[0], seed=j)
        p, n = np.asarray(attempt.point), np.asarray(attempt.normal)
        n = n / np.linalg.norm(n)
        for offset in (0.0, 0.03, 0.08):
            target = pose_from(p + offset * n, look_rotation(-n, np.array([0.0, 0.0, 1.0])))
            for q in robot.ik_solutions(target, rng):
                out.append(q)
                for _ in range(4):
                    near = q.copy()
                    near[robot.arm_index] += rng.normal(0.0, 0.05, len(lo))
                    out.append(near)
    return out


def test_pruned_checks_answer_as_every_pair(checker_scene):
    world, spec = checker_scene
    interactor = Interactor(world)
    interactor.reset(spec.robots[0])
    checker = interactor.oracle_checker()
    configurations = _configurations(interactor, world, spec, np.random.default_rng(0))
    answers = {"free": 0, "blocked": 0, "self": 0, "scene": 0}
    exact = collision.robot_shapes(interactor.robot)  # the cloud checker's set: no margin
    for q in configurations:
        expected = _brute_blocking(checker, q)
        assert checker.blocking(q) == expected
        assert checker._valid(q) == (not expected)
        answers["blocked" if expected else "free"] += 1
        answers["self"] += "self" in expected
        answers["scene"] += bool({"target", "occluder"} & set(expected))
        poses = interactor.robot.link_poses(q)
        free = not _self_collides(exact, interactor.robot, poses)
        assert exact.free_of_self(np.stack(poses), poses) == free
    # The list must exercise both answers, and contacts with the scene as well as self-collision
    # (rare off the planner's paths: 7 of these 430 configurations).
    assert answers["free"] >= 20 and answers["blocked"] >= 20 and answers["scene"] >= 20, answers
    assert answers["self"] >= 5, answers


def test_checkers_of_two_worlds_share_the_robot_shapes(checker_scene):
    world, spec = checker_scene
    interactor = Interactor(world)
    interactor.reset(spec.robots[0])
    first = interactor.oracle_checker()
    second = collision.MeshChecker(interactor.robot, {"target": [], "occluder": []})
    assert second.robot_shapes is first.robot_shapes
    assert collision.robot_shapes(interactor.robot, 0.0) is not first.robot_shapes


def test_link_pose_stack_is_the_product_per_link(checker_scene):
    world, spec = checker_scene
    interactor = Interactor(world)
    interactor.reset(spec.robots[0])
    robot = interactor.robot
    rng = np.random.default_rng(3)
    root = robot.root_pose().to_transformation_matrix()
    for _ in range(50):
        q = robot.rest.copy()
        q[robot.arm_index] = rng.uniform(robot.lower[robot.arm_index], robot.upper[robot.arm_index])
        stacked = robot.link_pose_stack(q)
        pose = robot.pinocchio.get_link_pose  # at q: link_pose_stack ran the forward kinematics
        per_link = [root @ pose(i).to_transformation_matrix() for i in range(len(stacked))]
        assert np.array_equal(stacked, np.stack(per_link))  # the same bits: fcl sees the same poses
