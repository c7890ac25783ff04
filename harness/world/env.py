"""The registered ManiSkill3 environment: a target, its occluders and a Panda on CPU PhysX.

**EnvAware-v1** (task sheet)
- Scene: one articulated target (cabinet or table) fixed at the origin, front towards -x; k
  occluders standing on the ground in front of it; a Panda arm with a fixed base (or Where2Act's
  flying Panda gripper) that the harness moves between robot positions R.
- Randomised: nothing inside the env. Everything random is drawn beforehand into a
  :class:`~harness.world.spec.SceneSpec` (``harness.world.sampling``), so the env is a pure
  function of its spec and rebuilds a scene exactly.
- Physics (docs/PROTOCOL.md section 2): 500 Hz, 20 solver iterations, PCM off, no sleeping, gravity 9.81,
  friction 4.0 static and dynamic, restitution 0.01; target joints stiffness 0, damping 10.
- Success is not judged here: an interaction's label comes from
  :mod:`harness.interaction.primitives`, which reads contacts through the per-step hook below.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import sapien
import torch
from mani_skill.agents.registration import register_agent
from mani_skill.agents.robots.panda.panda import Panda
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.types import DefaultMaterialsConfig, SceneConfig, SimConfig
from sapien import physx

from harness.assets import library
from harness.world.spec import SceneSpec

ENV_ID = "EnvAware-v1"
SIM_FREQ = 500
CONTROL_FREQ = 50
JOINT_DAMPING = 10.0
DEFAULT_JOINT_FRICTION = 0.05
"""PhysX's own default joint friction, used for targets whose folder names none (real PartNet-Mobility)."""
PARK_POSITION = (-10.0, 0.0, 0.0)
"""Where the robot waits while the scene settles and is observed (outside every scene, yet within
the +-20 m reach of the flying gripper's free joints)."""


@register_agent()
class EnvAwarePanda(Panda):
    """ManiSkill's Panda with the drive gains of the paper's released code (docs/PROTOCOL.md section 2)."""

    uid = "envaware_panda"
    arm_stiffness = 1000.0
    arm_damping = 400.0
    gripper_stiffness = 200.0
    gripper_damping = 60.0


def _yaw_towards_origin(position: np.ndarray) -> float:
    return float(np.arctan2(-position[1], -position[0]))


def robot_pose(position: np.ndarray | list[float]) -> sapien.Pose:
    """Base pose of a robot standing at ``position`` and facing the target at the origin."""
    p = np.asarray(position, dtype=float)
    yaw = _yaw_towards_origin(p)
    return sapien.Pose(p=p.tolist(), q=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


STATIC_PAIR_BIT = 1 << 29
"""Collision group-2 bit shared by the ground and the target's fixed links (never in contact)."""

OCCLUDER_DENSITY = 300.0
"""kg/m^3 of every occluder piece and stand."""


def stand_box(placement) -> tuple[list[float], list[float]] | None:
    """(centre, half size) of an occluder's stand in its actor frame, or None without a stand.

    The stand is a box under the object with the scaled shape's xy bounds, from the ground to
    ``placement.stand``, so it adds nothing to the footprint placement checks against.
    """
    if placement.stand <= 0.0:
        return None
    shape = library.occluder_shape(placement.category, placement.shape_id, placement.source)
    lo, hi = shape.bounds()
    sx, sy, _ = placement.scale_xyz()
    centre = [float((lo[0] + hi[0]) / 2 * sx), float((lo[1] + hi[1]) / 2 * sy), placement.stand / 2.0]
    half = [float((hi[0] - lo[0]) / 2 * sx), float((hi[1] - lo[1]) / 2 * sy), placement.stand / 2.0]
    return centre, half


@register_env(ENV_ID, max_episode_steps=10**9)
class EnvAwareEnv(BaseEnv):
    """A scene of the benchmark built from a :class:`SceneSpec` (see the module task sheet)."""

    SUPPORTED_ROBOTS = ["envaware_panda", "floating_panda_gripper"]

    def __init__(self, *args, scene_spec: SceneSpec, robot_uids: str = "envaware_panda", **kwargs):
        self.scene_spec = scene_spec
        self.target = None
        self.occluders: list = []
        self.step_hooks: list[Callable[[], None]] = []
        super().__init__(*args, robot_uids=robot_uids, **kwargs)

    def _clear(self) -> None:
        # ManiSkill 3.0.1's BaseEnv._clear (pinned; copied less its last line) ends with gc.collect()
        # to release GPU memory at once. On the CPU backend that frees nothing sooner than Python's own
        # collector and costs about 0.2 s a call; a World is built and closed per scene, free-space
        # twin and attempt batch (a smoke run: 61.6 s with it, 43.0 s without, identical outputs).
        self._close_viewer()
        self.agent = None
        self._sensors = dict()
        self._human_render_cameras = dict()
        self.scene = None
        self._hidden_objects = []

    @property
    def _default_sim_config(self) -> SimConfig:
        return SimConfig(
            sim_freq=SIM_FREQ,
            control_freq=CONTROL_FREQ,
            scene_config=SceneConfig(
                gravity=np.array([0.0, 0.0, -9.81]),
                solver_position_iterations=20,
                enable_pcm=False,
                sleep_threshold=0.0,
            ),
            default_materials_config=DefaultMaterialsConfig(
                static_friction=4.0, dynamic_friction=4.0, restitution=0.01
            ),
        )

    @property
    def _default_sensor_configs(self) -> list:
        return []  # observation comes from harness.world.camera (no render device)

    @property
    def _default_human_render_camera_configs(self) -> list:
        return []

    def _load_agent(self, options: dict) -> None:
        super()._load_agent(options, sapien.Pose(p=list(PARK_POSITION)))

    def _load_scene(self, options: dict) -> None:
        spec = self.scene_spec
        ground = self.scene.create_actor_builder()
        ground.add_plane_collision(sapien.Pose(q=[0.7071068, 0.0, -0.7071068, 0.0]))
        ground.initial_pose = sapien.Pose()
        self.ground = ground.build_static(name="ground")

        model = library.target_model(
            spec.target.category, spec.target.shape_id, spec.target.folder, spec.target.scale
        )
        loader = self.scene.create_urdf_loader()
        loader.fix_root_link = True
        loader.name = "target"
        parsed = loader.parse(str(model.urdf))
        builder = parsed["articulation_builders"][0]
        for link_builder in builder.link_builders:
            link_builder.visual_records = []  # no render device on a CPU-only machine
        builder.initial_pose = sapien.Pose(p=[0.0, 0.0, float(model.base_height)])
        self.target = builder.build(name="target")
        # SAPIEN 3.0.3 reads URDF <dynamics friction> but never applies it; without friction a
        # flip-down door falls open under gravity and the scene never settles.
        friction = float(model.meta.get("joint_friction", DEFAULT_JOINT_FRICTION))
        for joint in self.target.get_active_joints():
            joint.set_drive_properties(stiffness=0.0, damping=JOINT_DAMPING)
            joint.set_friction(friction)
        self.target_model = model
        self._filter_static_contacts(model)

        self.occluders = []
        for k, placement in enumerate(spec.occluders):
            shape = library.occluder_shape(placement.category, placement.shape_id, placement.source)
            b = self.scene.create_actor_builder()
            lift = sapien.Pose(p=[0.0, 0.0, placement.stand])
            for path in library.occluder_part_files(shape):
                b.add_convex_collision_from_file(
                    str(path), pose=lift, scale=placement.scale_xyz(), density=OCCLUDER_DENSITY
                )
            box = stand_box(placement)
            if box is not None:
                centre, half = box
                b.add_box_collision(sapien.Pose(p=centre), half_size=half, density=OCCLUDER_DENSITY)
            b.initial_pose = sapien.Pose(p=placement.position, q=placement.quaternion)
            self.occluders.append(b.build(name=f"occluder_{k}"))

    def _filter_static_contacts(self, model) -> None:
        """No contacts between the ground and the target links that can never move.

        The target's root is fixed, so its resting contacts with the ground (36 points a step in a
        typical scene) only cost solver time. A shared bit in collision group 2 makes PhysX skip
        the pair (SAPIEN's filter: equal group-3 words and a common group-2 bit); the Panda's own
        group-2 bits (ManiSkill's self-collision masks) do not use it.
        """
        static = {model.root}
        changed = True
        while changed:
            changed = False
            for joint in model.joints.values():
                if joint.type == "fixed" and joint.parent in static and joint.child not in static:
                    static.add(joint.child)
                    changed = True
        shapes = list(
            self.ground._objs[0].find_component_by_type(physx.PhysxRigidStaticComponent).collision_shapes
        )
        for link in self.target.get_links():
            if link.name in static:
                shapes.extend(link._objs[0].collision_shapes)
        for shape in shapes:
            groups = shape.get_collision_groups()
            groups[2] |= STATIC_PAIR_BIT
            shape.set_collision_groups(groups)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        self.reset_objects()

    def reset_objects(self) -> None:
        """Put the target's joints and the occluders back where the spec says, at rest."""
        spec = self.scene_spec
        names = [j.name for j in self.target.get_active_joints()]
        qpos = np.array([spec.target.joint_positions.get(n, 0.0) for n in names], dtype=np.float32)
        self.target.set_qpos(torch.from_numpy(qpos)[None])
        self.target.set_qvel(torch.zeros((1, len(names))))
        for actor, placement in zip(self.occluders, spec.occluders, strict=True):
            actor.set_pose(sapien.Pose(p=placement.position, q=placement.quaternion))
            actor.set_linear_velocity(torch.zeros((1, 3)))
            actor.set_angular_velocity(torch.zeros((1, 3)))

    def _after_simulation_step(self) -> None:
        for hook in self.step_hooks:
            hook()

    def evaluate(self) -> dict:
        return {}

    def _get_obs_extra(self, info: dict) -> dict:
        return {}

    def compute_dense_reward(self, obs, action, info) -> torch.Tensor:
        return torch.zeros(self.num_envs)

    def compute_normalized_dense_reward(self, obs, action, info) -> torch.Tensor:
        return torch.zeros(self.num_envs)
