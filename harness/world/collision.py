"""The planner's two collision checkers: is the Panda, in a joint configuration, clear of the scene?

- :class:`MeshChecker`: the robot's PhysX collision shapes against every collision shape of the
  scene the simulator knows (target links, occluders, the ground), with python-fcl. This is what
  data collection plans with (docs/PROTOCOL.md section 10: the released code meant this but
  avoided only the last occluder through an API misuse; we avoid all). The world uses it too,
  to check that the ready pose at each robot position touches nothing.
- :class:`CloudChecker`: points sampled on the robot's collision shapes against a KD-tree of the
  observed point cloud: what a real robot would know (the RRT-CA baseline).

Both also reject self-collision: every pair of robot links that the Panda's SRDF (shipped with
ManiSkill) does not exempt as adjacent or never-colliding is checked with fcl. Without it, plans
drove panda_link5 into panda_link1 and the arm jammed on its way to the start pose.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import time
from dataclasses import dataclass

import fcl
import numpy as np
import sapien
from scipy.spatial import cKDTree

from harness.world import pruning
from harness.world.robot import RobotModel

Poses = np.ndarray | list[np.ndarray]
"""Link poses by link index: :meth:`RobotModel.link_pose_stack` (links x 4 x 4) or a list of 4 x 4."""

PLAN_CLEARANCE = 0.03
"""The oracle planner keeps the robot this far from occluders and the ground (m): its shapes are grown.

Shortcut paths graze obstacles, and the heavily damped arm tracks a fast path a few centimetres
off; with occluders as tall as the target's parts, 2 cm let the fingers catch on an occluder's top
on the way to a start pose just above it (``start_missed``)."""
TARGET_CLEARANCE = 0.005
"""The (smaller) clearance from the target: the start pose is a few centimetres from its surface,
where the arm moves slowly and tracks closely; 2 cm there blocked one start pose in four."""
CLOUD_CLEARANCE = 0.015
"""A robot surface sample closer than this to an observed point is a collision (metres)."""
BASE_LINK = "panda_link0"
"""The fixed base: it stands on the ground by design, so it is checked against everything else."""
GROUND_TOP = -0.001
"""Height of the ground's top face in the checkers (1 mm below z = 0, where the fixed base stands)."""
SRDF = "robots/panda/panda_v2.srdf"
"""The Panda's SRDF inside ManiSkill's assets: its ``disable_collisions`` pairs are exempt."""
PHYSX_SELF_CONTACTS = frozenset({frozenset(("panda_link2", "panda_link6"))})
"""Pairs the SRDF exempts as never in collision that PhysX was seen to hold in contact (the arm
jammed short of its start pose: tests/interaction/test_self_collision_gap.py). A ``strict`` shape
set checks them too; the planner uses one only to plan again after a missed start pose
(:meth:`harness.interaction.primitives.Interactor.run`)."""


def _fcl_geometry(shape, margin: float = 0.0) -> fcl.CollisionGeometry | None:
    """fcl geometry of one PhysX collision shape grown by ``margin`` (None for planes: the ground is apart).

    A mesh is grown by moving the vertices of its convex hull ``margin`` along their normals (the
    robot's links are convex pieces, so this is a close outer bound of the Minkowski sum).
    """
    physx = sapien.physx
    if isinstance(shape, physx.PhysxCollisionShapeConvexMesh | physx.PhysxCollisionShapeTriangleMesh):
        verts = np.asarray(shape.get_vertices(), float) * np.asarray(shape.get_scale(), float)
        tris = np.asarray(shape.get_triangles(), np.int32)
        if margin > 0:
            verts, tris = _grown_hull(verts.tobytes(), tris.tobytes(), margin)
        model = fcl.BVHModel()
        model.beginModel(len(verts), len(tris))
        model.addSubModel(verts, tris)
        model.endModel()
        return model
    if isinstance(shape, physx.PhysxCollisionShapeBox):
        return fcl.Box(*(2.0 * (np.asarray(shape.half_size, float) + margin)))
    if isinstance(shape, physx.PhysxCollisionShapeSphere):
        return fcl.Sphere(float(shape.radius) + margin)
    if isinstance(shape, physx.PhysxCollisionShapeCapsule):
        return fcl.Capsule(float(shape.radius) + margin, 2.0 * float(shape.half_length))
    if isinstance(shape, physx.PhysxCollisionShapeCylinder):
        return fcl.Cylinder(float(shape.radius) + margin, 2.0 * (float(shape.half_length) + margin))
    return None


@functools.lru_cache(maxsize=256)
def _grown_hull(verts: bytes, tris: bytes, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a mesh's convex hull grown by ``margin`` (the raw arrays as bytes).

    Cached per process: every checker grows the same robot shapes (two margins, 17 pieces), which
    cost about 0.15 s a checker, and the hull is a function of the arrays alone.
    """
    import trimesh

    points = np.frombuffer(verts, dtype=float).reshape(-1, 3)
    faces = np.frombuffer(tris, dtype=np.int32).reshape(-1, 3)
    hull = trimesh.Trimesh(points, faces, process=True).convex_hull
    grown = trimesh.Trimesh(hull.vertices + margin * hull.vertex_normals, process=True).convex_hull
    out = np.asarray(grown.vertices, float), np.asarray(grown.faces, np.int32)
    for array in out:
        array.setflags(write=False)  # shared by every caller
    return out


def _hull_points(shape, margin: float = 0.0) -> np.ndarray | None:
    """Points in the body frame whose convex hull holds the shape grown by ``margin`` (None for planes).

    Meshes give their (grown) vertices, the fcl geometry's own; boxes their corners; spheres,
    capsules and cylinders the corners of a cube around them (loose, and only ever used as a bound).
    """
    physx = sapien.physx
    if isinstance(shape, physx.PhysxCollisionShapeConvexMesh | physx.PhysxCollisionShapeTriangleMesh):
        verts = np.asarray(shape.get_vertices(), float) * np.asarray(shape.get_scale(), float)
        if margin > 0:
            tris = np.asarray(shape.get_triangles(), np.int32)
            verts = _grown_hull(verts.tobytes(), tris.tobytes(), margin)[0]
        points = verts
    else:
        if isinstance(shape, physx.PhysxCollisionShapeBox):
            half = np.asarray(shape.half_size, float) + margin
        elif isinstance(shape, physx.PhysxCollisionShapeSphere):
            half = np.full(3, float(shape.radius) + margin)
        elif isinstance(shape, physx.PhysxCollisionShapeCapsule | physx.PhysxCollisionShapeCylinder):
            half = np.full(3, float(shape.radius) + float(shape.half_length) + margin)
        else:
            return None
        points = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * half
    local = shape.local_pose.to_transformation_matrix()
    return points @ local[:3, :3].T + local[:3, 3]


def _sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """A sphere (centre, radius) holding every point: centred on their bounding box."""
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    return centre, float(np.sqrt(((points - centre) ** 2).sum(axis=1).max()))


PRUNE_GAP = 0.01
"""Bounds closer than this (m) count as touching: a robot piece is tested against a scene piece, the
ground or another robot piece unless their bounds stay this far apart. fcl never calls shapes that
far apart colliding, so skipping them changes no answer (only the cost of a check)."""


def _transform(matrix: np.ndarray) -> fcl.Transform:
    return fcl.Transform(matrix[:3, :3], matrix[:3, 3])


def body_parts(component, margin: float = 0.0) -> list[tuple[fcl.CollisionObject, np.ndarray, np.ndarray]]:
    """fcl objects of a rigid body's shapes (grown by ``margin``), each with its local pose in the body and
    points in the body frame whose hull holds it (a bound)."""
    out = []
    for shape in component.get_collision_shapes():
        geometry = _fcl_geometry(shape, margin)
        if geometry is not None:
            local = shape.local_pose.to_transformation_matrix()
            out.append((fcl.CollisionObject(geometry), local, _hull_points(shape, margin)))
    return out


@dataclass
class CheckStats:
    """Counters of a checker (the planner's hot path)."""

    checks: int = 0
    seconds: float = 0.0


def srdf_exempt_pairs() -> frozenset[frozenset[str]]:
    """Link pairs the Panda's SRDF exempts from self-collision (adjacent or never in contact)."""
    import xml.etree.ElementTree as ET

    from mani_skill import PACKAGE_ASSET_DIR

    root = ET.parse(f"{PACKAGE_ASSET_DIR}/{SRDF}").getroot()
    return frozenset(frozenset((e.get("link1"), e.get("link2"))) for e in root.iter("disable_collisions"))


def _shape_digest(shape) -> bytes:
    """The bytes that decide a collision shape's fcl geometry: its kind, size, mesh and local pose."""
    physx = sapien.physx
    parts = [type(shape).__name__.encode(), shape.local_pose.to_transformation_matrix().tobytes()]
    if isinstance(shape, physx.PhysxCollisionShapeConvexMesh | physx.PhysxCollisionShapeTriangleMesh):
        parts += [
            np.asarray(shape.get_vertices(), float).tobytes(),
            np.asarray(shape.get_scale(), float).tobytes(),
            np.asarray(shape.get_triangles(), np.int32).tobytes(),
        ]
    for attribute in ("half_size", "radius", "half_length"):
        if hasattr(shape, attribute):
            parts.append(np.asarray(getattr(shape, attribute), float).tobytes())
    return hashlib.sha256(b"|".join(parts)).digest()


def _robot_digest(robot: RobotModel) -> bytes:
    """The bytes that decide a robot's shape sets: link names, the gripper flag and every shape."""
    h = hashlib.sha256(repr((robot.gripper, robot.link_names)).encode())
    for link in robot.articulation.get_links():
        for shape in link.get_collision_shapes():
            h.update(_shape_digest(shape))
    return h.digest()


_SHAPE_SETS: dict[tuple[bytes, float, bool], _RobotShapes] = {}
"""The robot shape sets of this process, by (robot digest, margin, strict): see :func:`robot_shapes`."""


def robot_shapes(robot: RobotModel, margin: float = 0.0, *, strict: bool = False) -> _RobotShapes:
    """The robot's shape set grown by ``margin``, built once per process and robot geometry.

    Building one costs about 20 ms (fcl BVHs of 17 pieces, twice), paid by every checker of every
    attempt's world before. A set keeps no answer between checks: a check poses the pieces it asks
    about from its own checker's link poses (:class:`_Flat`), so checkers of different worlds (one
    process, one check at a time) share it and get the same answers. ``strict`` also checks the
    pairs of :data:`PHYSX_SELF_CONTACTS` for self-collision.
    """
    key = (_robot_digest(robot), float(margin), bool(strict))
    shapes = _SHAPE_SETS.get(key)
    if shapes is None:
        shapes = _SHAPE_SETS[key] = _RobotShapes(robot, margin, strict=strict)
    return shapes


class _RobotShapes:
    """The robot's collision shapes, posed by forward kinematics, and its self-collision pairs.

    Against the scene the shapes are grown by ``margin`` (the planner's clearance); the
    self-collision pairs use the exact shapes. Get one through :func:`robot_shapes`.

    Every object also has a bounding sphere (centre in its link's frame, radius), so a check can
    find the few object pairs that could touch with a few array operations and ask fcl about those
    alone (:meth:`hits`, :meth:`hits_ground`, :meth:`free_of_self`); the two checkers share this
    one path.
    """

    def __init__(self, robot: RobotModel, margin: float = 0.0, *, strict: bool = False):
        self.margin = margin
        self.links: list[tuple[int, list[tuple[fcl.CollisionObject, np.ndarray | None]]]] = []
        self.exact: list[tuple[int, list[tuple[fcl.CollisionObject, np.ndarray | None]]]] = []
        grown_parts, exact_parts = [], []
        for index, link in enumerate(robot.articulation.get_links()):
            parts = body_parts(link, margin)
            if parts:
                exact = body_parts(link) if margin > 0 else parts
                self.links.append((index, _identity_as_none([(o, local) for o, local, _ in parts])))
                self.exact.append((index, _identity_as_none([(o, local) for o, local, _ in exact])))
                grown_parts.append(parts)
                exact_parts.append(exact)
        names = robot.link_names
        exempt = srdf_exempt_pairs() - (PHYSX_SELF_CONTACTS if strict else frozenset())
        if robot.gripper:
            exempt = frozenset()
        object_pairs: list[tuple[int, int]] = []
        """The self-collision pairs: positions in the flat list of exact objects, the earlier link first."""
        first = np.cumsum([0] + [len(objects) for _, objects in self.exact])
        if not robot.gripper:  # the flying gripper's hand and fingers are all adjacent
            for a, (ia, objs_a) in enumerate(self.exact):
                for b, (ib, objs_b) in enumerate(self.exact[a + 1 :], start=a + 1):
                    if frozenset((names[ia], names[ib])) not in exempt:
                        object_pairs += [
                            (first[a] + ka, first[b] + kb)
                            for ka in range(len(objs_a))
                            for kb in range(len(objs_b))
                        ]
        self.grown = _Flat(self.links, grown_parts, names)
        self.exact_flat = _Flat(self.exact, exact_parts, names)
        self.pair_a = np.array([a for a, _ in object_pairs], dtype=int)
        self.pair_b = np.array([b for _, b in object_pairs], dtype=int)
        self.pair_reach = self.exact_flat.radii[self.pair_a] + self.exact_flat.radii[self.pair_b] + PRUNE_GAP

    def hits(self, stacked: np.ndarray, poses: Poses, scene: _SceneGroup) -> bool:
        """Whether the set at ``poses`` (``stacked``: the same, links x 4 x 4) touches an object of ``scene``.

        Only the object pairs whose bounds come within PRUNE_GAP are posed and given to fcl: the
        pairs skipped are ones fcl calls free, so the answer is that of testing every pair.
        """
        candidates = pruning.box_candidates(self.grown.centres(stacked), self.grown.reach, scene.lo, scene.hi)
        if not len(candidates):
            return False
        request = fcl.CollisionRequest()
        for e, m in candidates:
            obj = self.grown.pose(int(e), poses, stacked)
            if fcl.collide(obj, scene.objects[m], request, fcl.CollisionResult()):
                return True
        return False

    def hits_ground(self, stacked: np.ndarray, poses: Poses, ground, top: float) -> bool:
        """Whether a moving link at ``poses`` touches ``ground`` (top face at ``top``), as in :meth:`hits`."""
        centres = self.grown.centres(stacked)
        near = self.grown.moving & (centres[:, 2] - self.grown.radii <= top + PRUNE_GAP)
        request = fcl.CollisionRequest()
        for e in np.flatnonzero(near):
            if fcl.collide(self.grown.pose(int(e), poses, stacked), ground, request, fcl.CollisionResult()):
                return True
        return False

    def free_of_self(self, stacked: np.ndarray, poses: Poses) -> bool:
        """Whether no non-exempt pair of exact shapes collides at ``poses``, as in :meth:`hits`."""
        if not len(self.pair_a):
            return True
        centres = self.exact_flat.centres(stacked)
        request = fcl.CollisionRequest()
        for k in pruning.close_pairs(centres, self.pair_a, self.pair_b, self.pair_reach):
            oa = self.exact_flat.pose(int(self.pair_a[k]), poses, stacked)
            ob_ = self.exact_flat.pose(int(self.pair_b[k]), poses, stacked)
            if fcl.collide(oa, ob_, request, fcl.CollisionResult()):
                return False
        return True


class _Flat:
    """A shape set's objects in one flat list, with their link rows, bounding spheres and a pose stamp."""

    def __init__(self, links: list, parts: list, names: list[str]):
        self.objects: list[fcl.CollisionObject] = []
        self.locals: list[np.ndarray | None] = []
        rows, centres, radii, moving = [], [], [], []
        for (index, objects), link_parts in zip(links, parts, strict=True):
            for (obj, local), (_, _, points) in zip(objects, link_parts, strict=True):
                centre, radius = _sphere(points)
                self.objects.append(obj)
                self.locals.append(local)
                rows.append(index)
                centres.append(centre)
                radii.append(radius)
                moving.append(names[index] != BASE_LINK)
        self.rows = np.array(rows, dtype=int)
        self.local_centres = np.array(centres)
        self.radii = np.array(radii)
        self.reach = self.radii + PRUNE_GAP
        """How far from a sphere's centre another bound may come before the pair is tested."""
        self.moving = np.array(moving)
        self._posed_for: list[int] = [-1] * len(self.objects)
        self._stamp = 0
        self._stacked: np.ndarray | None = None
        self._centres: np.ndarray | None = None

    def centres(self, stacked: np.ndarray) -> np.ndarray:
        """The objects' sphere centres in the world at the link poses ``stacked`` (links x 4 x 4)."""
        if stacked is not self._stacked:
            self._stacked = stacked
            self._stamp += 1
            self._centres = pruning.sphere_centres(stacked, self.rows, self.local_centres)
        return self._centres

    def pose(self, e: int, poses: Poses, stacked: np.ndarray) -> fcl.CollisionObject:
        """Object ``e`` moved to its pose at ``poses`` (once per configuration)."""
        self.centres(stacked)
        obj = self.objects[e]
        if self._posed_for[e] != self._stamp:
            self._posed_for[e] = self._stamp
            link = poses[self.rows[e]]
            local = self.locals[e]
            matrix = link if local is None else link @ local
            obj.setRotation(matrix[:3, :3])
            obj.setTranslation(matrix[:3, 3])
        return obj


@dataclass
class _SceneGroup:
    """A group of static scene objects (the target's links, the occluders) and each one's bounding box."""

    objects: list[fcl.CollisionObject]
    lo: np.ndarray
    """Lowest corner of each object's box in the world (objects x 3)."""
    hi: np.ndarray
    """Highest corner (objects x 3)."""


def _identity_as_none(
    objects: list[tuple[fcl.CollisionObject, np.ndarray]],
) -> list[tuple[fcl.CollisionObject, np.ndarray | None]]:
    """Objects with an identity local pose get None: their world pose is the link's, with no product."""
    return [(obj, None if np.array_equal(local, np.eye(4)) else local) for obj, local in objects]


class _Memo:
    """A checker's answers by (configuration, robot base pose): a configuration asked twice is checked once.

    A check is a pure function of the configuration, the base pose and the checker's fixed scene
    geometry. A fifth of the planner's checks repeat one already made (start and goal, the ends of
    segments, the simplifier going over the path again); keying on the float64 bytes that the
    check itself reads returns exactly the answer it would compute.
    """

    LIMIT = 200_000
    """Answers kept before the memo starts afresh (about 30 MB; a scene's attempts need far fewer)."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.answers: dict[bytes, bool] = {}

    def key(self, qpos: np.ndarray) -> bytes:
        """The configuration and the base pose, as the bytes the check computes from."""
        root = self.robot.root_pose()
        return b"".join(np.asarray(v, dtype=float).tobytes() for v in (qpos, root.p, root.q))

    def check(self, qpos: np.ndarray, compute, stats: CheckStats) -> bool:
        """``compute(qpos)``, or its remembered answer; every call counts as a check in ``stats``."""
        t0 = time.perf_counter()
        key = self.key(qpos)
        ok = self.answers.get(key)
        if ok is None:
            if len(self.answers) >= self.LIMIT:
                self.answers.clear()
            ok = self.answers[key] = compute(qpos)
        stats.checks += 1
        stats.seconds += time.perf_counter() - t0
        return ok


class MeshChecker:
    """Robot (grown by ``margin``; ``target_margin`` near the target) vs. every collision shape of the
    scene (oracle geometry) and itself.

    ``scene_components`` maps a group name (``target``, ``occluder``) to its rigid components, so
    :meth:`blocking` can say what a configuration collides with. ``strict`` also checks the
    self-contacts of :data:`PHYSX_SELF_CONTACTS`.
    """

    def __init__(
        self,
        robot: RobotModel,
        scene_components: dict[str, list] | list,
        *,
        ground: bool = True,
        margin: float = PLAN_CLEARANCE,
        target_margin: float = TARGET_CLEARANCE,
        strict: bool = False,
    ):
        if not isinstance(scene_components, dict):
            scene_components = {"scene": list(scene_components)}
        self.robot = robot
        self.strict = strict
        self.robot_shapes = robot_shapes(robot, margin, strict=strict)
        self.near_shapes = (  # asked about the target only, never about self-collision
            robot_shapes(robot, target_margin) if target_margin != margin else self.robot_shapes
        )
        self.scene: dict[str, _SceneGroup] = {}
        """Each group's objects with their bounding boxes."""
        for group, components in scene_components.items():
            objects, lo, hi = [], [], []
            for component in components:
                pose = component.entity_pose.to_transformation_matrix()
                for obj, local, points in body_parts(component):
                    obj.setTransform(_transform(pose @ local))
                    objects.append(obj)
                    world = points @ pose[:3, :3].T + pose[:3, 3]
                    lo.append(world.min(axis=0))
                    hi.append(world.max(axis=0))
            if objects:
                self.scene[group] = _SceneGroup(objects, np.array(lo), np.array(hi))
        self.ground = None
        if ground:
            # The ground's top face lies 1 mm below z = 0, where the fixed base stands.
            self.ground = fcl.CollisionObject(fcl.Box(50.0, 50.0, 1.0))
            self.ground.setTransform(fcl.Transform(np.eye(3), np.array([0.0, 0.0, GROUND_TOP - 0.5])))
        self.stats = CheckStats()
        self.memo = _Memo(robot)

    def valid(self, qpos: np.ndarray) -> bool:
        """Whether the robot at ``qpos`` touches no scene shape, the ground, nor itself.

        Only the object pairs that could touch are given to fcl (the first contact found answers),
        and a configuration asked again at the same robot base is answered from :class:`_Memo`: both
        change the cost of a check, never its answer (nor the count the planner's budget reads).
        """
        return self.memo.check(qpos, self._valid, self.stats)

    def _valid(self, qpos: np.ndarray) -> bool:
        return not self._blocking(qpos, first=True)

    def _blocking(self, qpos: np.ndarray, *, first: bool) -> list[str]:
        # Each test poses and asks only the objects whose bounding spheres reach what it tests
        # against (_RobotShapes.hits): most links of most configurations are far from the target,
        # the occluders, the ground and the links they could hit, and posing objects was the cost.
        stacked = self.robot.link_pose_stack(qpos)  # once for every shape set
        poses = stacked  # indexed by link, as the list of link_poses
        out = []
        for group, scene in self.scene.items():
            shapes = self.near_shapes if group == "target" else self.robot_shapes
            if shapes.hits(stacked, poses, scene):
                out.append(group)
                if first:
                    return out
        if self.ground is not None and self.robot_shapes.hits_ground(stacked, poses, self.ground, GROUND_TOP):
            out.append("ground")
            if first:
                return out
        if not self.robot_shapes.free_of_self(stacked, poses):
            out.append("self")
        return out

    def blocking(self, qpos: np.ndarray) -> list[str]:
        """What the robot at ``qpos`` collides with: group names, ``ground`` and/or ``self``."""
        return self._blocking(qpos, first=False)


class CloudChecker:
    """Robot surface samples vs. a KD-tree of the observed cloud (what a real robot knows)."""

    def __init__(
        self, robot: RobotModel, cloud_xyz: np.ndarray, *, spacing: float = 0.02, ground: bool = True
    ):
        self.robot = robot
        self.tree = cKDTree(np.asarray(cloud_xyz, float))
        self.ground = ground
        self.robot_shapes = robot_shapes(robot)
        self.samples: list[tuple[int, np.ndarray]] = []
        for index, link in enumerate(robot.articulation.get_links()):
            if robot.link_names[index] == BASE_LINK:
                continue
            pts = []
            for shape in link.get_collision_shapes():
                pts.append(_surface_samples(shape, spacing))
            pts = [p for p in pts if len(p)]
            if pts:
                self.samples.append((index, np.concatenate(pts)))
        self.stats = CheckStats()
        self.memo = _Memo(robot)

    def valid(self, qpos: np.ndarray) -> bool:
        """Whether every robot sample keeps CLOUD_CLEARANCE from cloud and ground; no self-collision.

        A configuration asked again at the same robot base is answered from :class:`_Memo`.
        """
        return self.memo.check(qpos, self._valid, self.stats)

    def _valid(self, qpos: np.ndarray) -> bool:
        poses = self.robot.link_pose_stack(qpos)
        world = np.concatenate([(poses[i][:3, :3] @ p.T).T + poses[i][:3, 3] for i, p in self.samples])
        ok = not (self.ground and world[:, 2].min() < 0.0)
        if ok:
            dist, _ = self.tree.query(world, k=1, distance_upper_bound=CLOUD_CLEARANCE)
            ok = bool(np.all(np.isinf(dist)))
        if ok:
            ok = self.robot_shapes.free_of_self(poses, poses)
        return ok


def _surface_samples(shape, spacing: float) -> np.ndarray:
    """Points on a collision shape's surface about ``spacing`` apart, in the body frame."""
    import trimesh

    from harness.world.shapes import shape_mesh

    mesh = shape_mesh(shape)
    if mesh is None:
        return np.zeros((0, 3))
    count = max(8, int(mesh.area / spacing**2))
    # Even sampling, seeded: the checker (and so every plan) is deterministic. It may return a few
    # points short of ``count`` (the mesh vertices are added anyway), which trimesh logs as a
    # warning on every call: silenced, it says nothing a user can act on.
    log = logging.getLogger("trimesh")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        pts, _ = trimesh.sample.sample_surface_even(mesh, count, seed=0)
    finally:
        log.setLevel(level)
    return np.concatenate([pts, mesh.vertices])
