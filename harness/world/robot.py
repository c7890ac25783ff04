"""The robot's kinematics: the Panda at R (or Where2Act's flying gripper) through Pinocchio.

Both robots are ManiSkill agents; this module wraps the SAPIEN Pinocchio model of the agent's
articulation with what the primitives need: forward kinematics, inverse kinematics of the
tool-centre point (``panda_hand_tcp``, between the fingertips, its z axis the approach direction)
within joint limits, and the link classes the contact rule uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien

TCP_LINK = "panda_hand_tcp"
HAND_LINK = "panda_hand"
"""The hand frame: the start pose puts it 0.15 m out along n (released code, docs/PROTOCOL.md section 3)."""
HAND_LINKS = frozenset(
    {
        "panda_hand",
        "panda_hand_tcp",
        "panda_leftfinger",
        "panda_rightfinger",
        "panda_leftfinger_pad",
        "panda_rightfinger_pad",
    }
)
"""Links that may touch the target link (docs/PROTOCOL.md section 3); every other robot link is 'arm'."""
FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
FINGERS_OPEN = 0.04
"""Finger joint position (m) of an open gripper: the ready pose and a pull's approach."""
FINGERS_CLOSED = 0.0
"""Finger joint position (m) of a closed gripper: a push's approach and a grasp."""
READY_ARM_QPOS = (0.0, -1.5, 0.0, -2.9, 0.0, 1.5, 0.785)
"""The Panda's start configuration: folded up over its own base (TCP 0.16 m forward, 0.38 m up).

ManiSkill's 'rest' keyframe reaches 0.6 m forward, which at the paper's robot distances
(2.3-2.6 x the target's front) puts the hand inside the occluder band or the target itself.
"""
IK_ITERATIONS = 300
IK_TOLERANCE = 2e-3
IK_SEEDS = 8
"""Seeds tried per target pose when collecting several IK solutions (the ready pose first)."""
IK_DUPLICATE = 1e-2
"""Two IK solutions closer than this (max joint difference, rad) are the same solution."""


def look_rotation(approach: np.ndarray, closing_hint: np.ndarray) -> np.ndarray:
    """Rotation matrix of the TCP: z along ``approach``, y (finger closing axis) near ``closing_hint``."""
    z = approach / np.linalg.norm(approach)
    y = closing_hint - z * float(closing_hint @ z)
    if np.linalg.norm(y) < 1e-6:
        y = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1)


def pose_from(position: np.ndarray, rotation: np.ndarray) -> sapien.Pose:
    """A sapien Pose from a position and a rotation matrix."""
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = position
    return sapien.Pose(m)


@dataclass
class IKResult:
    """The outcome of an inverse-kinematics query."""

    qpos: np.ndarray | None
    """Full joint vector (arm and fingers) or None when no solution within limits was found."""
    error: float
    """Residual of the best attempt (metres + radians)."""
    tries: int
    """Seeds tried."""


class RobotModel:
    """Kinematics of the agent of a World (Panda with a fixed base, or the flying gripper)."""

    def __init__(self, agent, *, gripper: bool):
        self.agent = agent
        self.gripper = gripper
        self.articulation = agent.robot._objs[0]
        self.pinocchio = self.articulation.create_pinocchio_model()
        self.link_names = [link.name for link in agent.robot.get_links()]
        self.joint_names = [j.name for j in agent.robot.get_active_joints()]
        self.tcp = self.link_names.index(TCP_LINK)
        limits = self.articulation.get_qlimits()
        self.lower, self.upper = limits[:, 0].astype(float), limits[:, 1].astype(float)
        self.finger_index = [self.joint_names.index(n) for n in FINGER_JOINTS]
        self.arm_index = [i for i in range(len(self.joint_names)) if i not in self.finger_index]
        self.active_mask = np.zeros(len(self.joint_names), dtype=np.int32)
        self.active_mask[self.arm_index] = 1
        self.rest = np.zeros(len(self.joint_names))
        if not gripper:
            self.rest[self.arm_index] = READY_ARM_QPOS
        self.rest[self.finger_index] = FINGERS_OPEN

        poses = self.link_poses(self.rest) if TCP_LINK in self.link_names else None
        self.hand_to_tcp = (
            float(np.linalg.norm(poses[self.link_names.index(HAND_LINK)][:3, 3] - poses[self.tcp][:3, 3]))
            if poses is not None and HAND_LINK in self.link_names
            else 0.0
        )
        """Distance (m) from the hand frame to the TCP along the approach axis (0.1034 on the Panda)."""

    @property
    def dof(self) -> int:
        """Number of controlled (non-finger) joints."""
        return len(self.arm_index)

    def root_pose(self) -> sapien.Pose:
        """Pose of the robot's root in the world."""
        return self.articulation.root_pose

    def link_poses(self, qpos: np.ndarray) -> list[np.ndarray]:
        """4x4 world poses of every link at ``qpos``."""
        return list(self.link_pose_stack(qpos))

    def link_pose_stack(self, qpos: np.ndarray) -> np.ndarray:
        """(links, 4, 4) world poses of every link at ``qpos``: :meth:`link_poses` as one array.

        One matrix product for all links (the planner's checks call this a few hundred times an
        attempt); the same bits as a product per link.
        """
        self.pinocchio.compute_forward_kinematics(np.asarray(qpos, dtype=float))
        root = self.root_pose().to_transformation_matrix()
        pose = self.pinocchio.get_link_pose
        return root @ np.stack([pose(i).to_transformation_matrix() for i in range(len(self.link_names))])

    def tcp_pose(self, qpos: np.ndarray) -> np.ndarray:
        """4x4 world pose of the TCP at ``qpos``."""
        self.pinocchio.compute_forward_kinematics(np.asarray(qpos, dtype=float))
        root = self.root_pose().to_transformation_matrix()
        return root @ self.pinocchio.get_link_pose(self.tcp).to_transformation_matrix()

    def within_limits(self, qpos: np.ndarray) -> bool:
        """Whether the controlled joints of ``qpos`` lie within their limits."""
        q = qpos[self.arm_index]
        return bool(
            np.all(q >= self.lower[self.arm_index] - 1e-6) and np.all(q <= self.upper[self.arm_index] + 1e-6)
        )

    def _solve(self, local: sapien.Pose, start: np.ndarray) -> tuple[np.ndarray, bool, float]:
        """One Pinocchio IK solve of the TCP pose ``local`` (robot root frame) from ``start``."""
        q, ok, err = self.pinocchio.compute_inverse_kinematics(
            self.tcp, local, initial_qpos=start, active_qmask=self.active_mask, max_iterations=IK_ITERATIONS
        )
        return np.asarray(q, dtype=float), bool(ok), float(np.abs(err).sum())

    def ik(
        self, target: sapien.Pose, seed: np.ndarray, rng: np.random.Generator | None = None, *, tries: int = 6
    ) -> IKResult:
        """TCP inverse kinematics within joint limits: from ``seed``, then from perturbed seeds.

        SAPIEN's Pinocchio IK ignores joint limits, so each solution is checked and a
        failure retried from a random seed drawn by ``rng``.
        """
        local = self.root_pose().inv() * target
        best = np.inf
        start = np.asarray(seed, dtype=float).copy()
        for attempt in range(tries):
            q, ok, residual = self._solve(local, start)
            best = min(best, residual)
            q[self.finger_index] = seed[self.finger_index]
            if ok and residual < IK_TOLERANCE and self.within_limits(q):
                return IKResult(q, residual, attempt + 1)
            if rng is None:
                break
            start = np.asarray(seed, dtype=float).copy()
            lo, hi = self.lower[self.arm_index], self.upper[self.arm_index]
            start[self.arm_index] = (
                rng.uniform(lo, hi)
                if attempt % 2
                else np.clip(seed[self.arm_index] + rng.normal(0.0, 0.5, len(self.arm_index)), lo, hi)
            )
        return IKResult(None, best, tries)

    def ik_solutions(
        self,
        target: sapien.Pose,
        rng: np.random.Generator,
        *,
        seeds: int = IK_SEEDS,
        fingers: np.ndarray | None = None,
    ) -> list[np.ndarray]:
        """Distinct TCP IK solutions within joint limits, from the ready pose and random seeds.

        Unlike :meth:`ik` it does not stop at the first solution: the caller filters them for
        collisions and picks the best, so a colliding first solution never hides a free one.
        """
        local = self.root_pose().inv() * target
        lo, hi = self.lower[self.arm_index], self.upper[self.arm_index]
        found: list[np.ndarray] = []
        for attempt in range(seeds):
            start = self.rest.copy()
            if attempt:
                start[self.arm_index] = (
                    rng.uniform(lo, hi)
                    if attempt % 2 == 0
                    else np.clip(self.rest[self.arm_index] + rng.normal(0.0, 0.5, len(lo)), lo, hi)
                )
            q, ok, residual = self._solve(local, start)
            q[self.finger_index] = self.rest[self.finger_index] if fingers is None else fingers
            if not (ok and residual < IK_TOLERANCE and self.within_limits(q)):
                continue
            if any(np.abs(q[self.arm_index] - f[self.arm_index]).max() < IK_DUPLICATE for f in found):
                continue
            found.append(q)
        return found

    def distance_to_ready(self, qpos: np.ndarray) -> float:
        """Euclidean joint distance (rad) between ``qpos`` and the ready pose (the arm's effort)."""
        return float(np.linalg.norm(qpos[self.arm_index] - self.rest[self.arm_index]))


def facing_yaw(position: np.ndarray | list[float]) -> float:
    """Yaw of a robot base at ``position`` that faces the target at the origin."""
    return float(np.arctan2(-position[1], -position[0]))


def base_to_world(points: np.ndarray, position: np.ndarray | list[float]) -> np.ndarray:
    """Points in the frame of a robot base at ``position`` (facing the origin), in the world frame."""
    yaw = facing_yaw(position)
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(points) @ rot.T + np.asarray(position, dtype=float)


def panda_surface_points(n: int = 1000) -> np.ndarray:
    """``n`` points on the Panda's collision surfaces in its ready pose, in the robot base frame.

    O2O-Afford's second object is the robot: its surface at R in the rest pose (docs/PROTOCOL.md section 8).
    Computed once with a bare physics scene (no World needed) and cached on disk.
    """
    from harness.assets.cache import cache_root

    path = cache_root() / "robot" / f"panda_ready_{n}.npy"
    if path.is_file():
        return np.load(path)
    import sapien
    import trimesh
    from mani_skill import PACKAGE_ASSET_DIR

    from harness.world.shapes import shape_mesh

    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    loader = scene.create_urdf_loader()
    loader.fix_root_link = True
    builders, _, _ = loader.parse(f"{PACKAGE_ASSET_DIR}/robots/panda/panda_v2.urdf")
    for link_builder in builders[0].link_builders:
        link_builder.visual_records = []
    robot = builders[0].build()
    qpos = np.zeros(robot.dof)
    qpos[:7] = READY_ARM_QPOS
    qpos[7:] = FINGERS_OPEN
    robot.set_qpos(qpos)
    meshes = []
    for link in robot.get_links():
        pose = link.entity_pose.to_transformation_matrix()
        for shape in link.get_collision_shapes():
            mesh = shape_mesh(shape)
            if mesh is not None:
                meshes.append(mesh.apply_transform(pose))
    surface = trimesh.util.concatenate(meshes)
    points, _ = trimesh.sample.sample_surface_even(surface, n, seed=0)
    if len(points) < n:  # even sampling can fall short; top up deterministically
        extra, _ = trimesh.sample.sample_surface(surface, n - len(points), seed=1)
        points = np.concatenate([points, extra])
    points = points[:n].astype(np.float32)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, points)
    return points
