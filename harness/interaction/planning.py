"""Joint-space motion planning with OMPL's RRT-Connect, and its two collision checkers.

- :class:`MeshChecker`: the robot's PhysX collision shapes against every collision shape of the
  scene the simulator knows (target links, occluders, the ground), with python-fcl. This is what
  data collection plans with (SPEC.md: the released code meant this but avoided only the last
  occluder through an API misuse; we avoid all).
- :class:`CloudChecker`: points sampled on the robot's collision shapes against a KD-tree of the
  observed point cloud: what a real robot would know (the RRT-CA baseline).

Plans are reproducible: OMPL's RNG is seeded per attempt and planning stops on a budget of
validity checks (never on wall time), so a label never depends on machine load.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import fcl
import numpy as np
import sapien
from scipy.spatial import cKDTree

from harness.interaction.robot import RobotModel

PLAN_CHECK_BUDGET = 6000
"""Validity checks RRT-Connect may spend on one plan."""
CHECK_RESOLUTION = 0.004
"""OMPL's motion-validation resolution as a fraction of the joint space's extent."""
WAYPOINT_STEP = 0.03
"""Maximum joint change (rad) between consecutive executed waypoints."""
CLOUD_CLEARANCE = 0.015
"""A robot surface sample closer than this to an observed point is a collision (metres)."""
SKIP_LINKS = frozenset({"panda_link0"})
"""Links never checked: the fixed base stands on the ground by design."""


def _fcl_geometry(shape) -> fcl.CollisionGeometry | None:
    """fcl geometry of one PhysX collision shape (None for planes: the ground is handled apart)."""
    physx = sapien.physx
    if isinstance(shape, physx.PhysxCollisionShapeConvexMesh | physx.PhysxCollisionShapeTriangleMesh):
        verts = np.asarray(shape.get_vertices(), float) * np.asarray(shape.get_scale(), float)
        tris = np.asarray(shape.get_triangles(), np.int32)
        model = fcl.BVHModel()
        model.beginModel(len(verts), len(tris))
        model.addSubModel(verts, tris)
        model.endModel()
        return model
    if isinstance(shape, physx.PhysxCollisionShapeBox):
        return fcl.Box(*(2.0 * np.asarray(shape.half_size, float)))
    if isinstance(shape, physx.PhysxCollisionShapeSphere):
        return fcl.Sphere(float(shape.radius))
    if isinstance(shape, physx.PhysxCollisionShapeCapsule):
        return fcl.Capsule(float(shape.radius), 2.0 * float(shape.half_length))
    if isinstance(shape, physx.PhysxCollisionShapeCylinder):
        return fcl.Cylinder(float(shape.radius), 2.0 * float(shape.half_length))
    return None


def _transform(matrix: np.ndarray) -> fcl.Transform:
    return fcl.Transform(matrix[:3, :3], matrix[:3, 3])


def body_objects(component) -> list[tuple[fcl.CollisionObject, np.ndarray]]:
    """fcl objects of a rigid body's shapes, each with its local pose (4x4) in the body frame."""
    out = []
    for shape in component.get_collision_shapes():
        geometry = _fcl_geometry(shape)
        if geometry is not None:
            out.append((fcl.CollisionObject(geometry), shape.local_pose.to_transformation_matrix()))
    return out


@dataclass
class CheckStats:
    """Counters of a checker (the planner's hot path)."""

    checks: int = 0
    seconds: float = 0.0


class _RobotShapes:
    """The robot's collision shapes, posed by forward kinematics."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.links: list[tuple[int, list[tuple[fcl.CollisionObject, np.ndarray]]]] = []
        for index, link in enumerate(robot.articulation.get_links()):
            name = robot.link_names[index]
            if name in SKIP_LINKS:
                continue
            objects = body_objects(link)
            if objects:
                self.links.append((index, objects))

    def posed(self, qpos: np.ndarray) -> list[fcl.CollisionObject]:
        poses = self.robot.link_poses(qpos)
        objs = []
        for index, objects in self.links:
            for obj, local in objects:
                obj.setTransform(_transform(poses[index] @ local))
                objs.append(obj)
        return objs


class MeshChecker:
    """Robot vs. every collision shape of the scene (oracle geometry), with fcl."""

    def __init__(self, robot: RobotModel, scene_components: list, *, ground: bool = True):
        self.robot_shapes = _RobotShapes(robot)
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self.scene_objects = []
        for component in scene_components:
            pose = component.entity_pose.to_transformation_matrix()
            for obj, local in body_objects(component):
                obj.setTransform(_transform(pose @ local))
                self.scene_objects.append(obj)
        if ground:
            box = fcl.CollisionObject(fcl.Box(50.0, 50.0, 1.0))
            box.setTransform(fcl.Transform(np.eye(3), np.array([0.0, 0.0, -0.5])))
            self.scene_objects.append(box)
        self.manager.registerObjects(self.scene_objects)
        self.manager.setup()
        self.robot_manager = fcl.DynamicAABBTreeCollisionManager()
        self.robot_manager.registerObjects(self.robot_shapes.posed(robot.rest))
        self.robot_manager.setup()
        self.stats = CheckStats()

    def valid(self, qpos: np.ndarray) -> bool:
        """Whether the robot at ``qpos`` touches no scene shape."""
        t0 = time.perf_counter()
        self.robot_shapes.posed(qpos)
        self.robot_manager.update()
        data = fcl.CollisionData()
        self.robot_manager.collide(self.manager, data, fcl.defaultCollisionCallback)
        self.stats.checks += 1
        self.stats.seconds += time.perf_counter() - t0
        return not data.result.is_collision


class CloudChecker:
    """Robot surface samples vs. a KD-tree of the observed cloud (what a real robot knows)."""

    def __init__(
        self, robot: RobotModel, cloud_xyz: np.ndarray, *, spacing: float = 0.02, ground: bool = True
    ):
        self.robot = robot
        self.tree = cKDTree(np.asarray(cloud_xyz, float))
        self.ground = ground
        self.samples: list[tuple[int, np.ndarray]] = []
        for index, link in enumerate(robot.articulation.get_links()):
            if robot.link_names[index] in SKIP_LINKS:
                continue
            pts = []
            for shape in link.get_collision_shapes():
                pts.append(_surface_samples(shape, spacing))
            pts = [p for p in pts if len(p)]
            if pts:
                self.samples.append((index, np.concatenate(pts)))
        self.stats = CheckStats()

    def valid(self, qpos: np.ndarray) -> bool:
        """Whether every robot sample keeps CLOUD_CLEARANCE from the cloud (and stays above ground)."""
        t0 = time.perf_counter()
        poses = self.robot.link_poses(qpos)
        world = np.concatenate([(poses[i][:3, :3] @ p.T).T + poses[i][:3, 3] for i, p in self.samples])
        ok = not (self.ground and world[:, 2].min() < 0.0)
        if ok:
            dist, _ = self.tree.query(world, k=1, distance_upper_bound=CLOUD_CLEARANCE)
            ok = bool(np.all(np.isinf(dist)))
        self.stats.checks += 1
        self.stats.seconds += time.perf_counter() - t0
        return ok


def _surface_samples(shape, spacing: float) -> np.ndarray:
    """Points on a collision shape's surface about ``spacing`` apart, in the body frame."""
    import trimesh

    from harness.world.shapes import shape_mesh

    mesh = shape_mesh(shape)
    if mesh is None:
        return np.zeros((0, 3))
    count = max(8, int(mesh.area / spacing**2))
    # Even sampling, seeded: the checker (and so every plan) is deterministic.
    pts, _ = trimesh.sample.sample_surface_even(mesh, count, seed=0)
    return np.concatenate([pts, mesh.vertices])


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
