"""SceneSpec -> World: build the env, drop occluders touching the target, settle, observe.

:func:`scene_spec` turns (scenario, index) into a settled, valid :class:`SceneSpec`, drawing new
drafts of the same index while a draft is discarded (and recording why). :func:`build_world`
builds a spec into a :class:`World`, which observes it with the ray-cast camera.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import sapien
import trimesh

from harness.assets import library
from harness.errors import HarnessError
from harness.scenario import Scenario
from harness.world import camera
from harness.world.env import ENV_ID, EnvAwareEnv, robot_pose, stand_box
from harness.world.observation import Observation
from harness.world.sampling import DraftDiscarded, draft_scene
from harness.world.spec import SceneSpec

MAX_DRAFTS = 20
"""Draws of one scene index before giving up with an error."""
SETTLE_MAX_STEPS = 20000
"""Physics steps a scene may take to come to rest."""
SETTLE_REST_STEPS = 500
"""Consecutive still steps (1 s at 500 Hz) that make a scene at rest. The released code waits 5 000;
``harness bench --only settle`` compares the two rules' settled poses (results/BENCHMARKS.md)."""
SETTLE_TOLERANCE = 1e-6
"""A step is still when no joint or occluder coordinate changes more than this."""
TOUCH_DISTANCE = 1e-3
"""Contact separation below which an occluder counts as touching the target at load."""

log = logging.getLogger(__name__)


def _translation(offset) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, 3] = offset
    return matrix


logging.getLogger("mani_skill").setLevel(logging.ERROR)


@dataclass
class BuildTimings:
    """Seconds spent in each stage of making and observing a scene."""

    build: float = 0.0
    settle: float = 0.0
    ray_cast: float = 0.0
    sampling: float = 0.0
    settle_steps: int = 0
    extra: dict[str, float] = field(default_factory=dict)


class World:
    """A built scene: the ManiSkill env plus what the harness needs to observe and act in it."""

    def __init__(self, spec: SceneSpec, *, gripper: bool = False):
        self.spec = spec
        self.gripper = gripper
        self.timings = BuildTimings()
        t0 = time.perf_counter()
        self.gym_env = gym.make(
            ENV_ID,
            scene_spec=spec,
            robot_uids="floating_panda_gripper" if gripper else "envaware_panda",
            render_backend="none",
            sim_backend="physx_cpu",
            obs_mode="state",
            # Position + velocity targets: with the paper's heavy arm damping (400) a position-only
            # drive lags a moving target by v * 0.4 s; the velocity feed-forward removes that lag.
            control_mode="pd_joint_pos" if gripper else "pd_joint_pos_vel",
        )
        self.env: EnvAwareEnv = self.gym_env.unwrapped
        self.gym_env.reset(seed=0)
        self.model = self.env.target_model
        self.link_names = tuple(link.name for link in self.env.target.get_links())
        self.timings.build = time.perf_counter() - t0

    # -- physics ---------------------------------------------------------------------------------
    @property
    def px(self) -> sapien.physx.PhysxCpuSystem:
        """The PhysX system of the scene."""
        return self.env.scene.px

    def step(self, n: int = 1) -> None:
        """Advance physics ``n`` steps, running the env's per-step hooks."""
        for _ in range(n):
            self.px.step()
            self.env._after_simulation_step()

    def state_vector(self) -> np.ndarray:
        """Target joint positions and occluder poses, flattened (for rest and stability checks)."""
        parts = [self.env.target.get_qpos().numpy().ravel()]
        for actor in self.env.occluders:
            parts.append(actor.pose.raw_pose.numpy().ravel())
        return np.concatenate(parts)

    def touching_occluders(self) -> list[int]:
        """Indices of occluders in contact with (or penetrating) the target."""
        target_entities = {link._objs[0].entity for link in self.env.target.get_links()}
        occluder_index = {actor._objs[0]: k for k, actor in enumerate(self.env.occluders)}
        self.px.step()
        touching: set[int] = set()
        for contact in self.px.get_contacts():
            a, b = (body.entity for body in contact.bodies)
            for first, second in ((a, b), (b, a)):
                if first in occluder_index and second in target_entities:
                    if any(p.separation < TOUCH_DISTANCE for p in contact.points):
                        touching.add(occluder_index[first])
        self.env.reset_objects()
        return sorted(touching)

    def settle(self, rest_steps: int | None = None) -> tuple[bool, str]:
        """Step until ``rest_steps`` (default ``SETTLE_REST_STEPS``) consecutive still steps (True),
        within ``SETTLE_MAX_STEPS``.

        False with a reason when the scene blows up (``unstable_sim``) or never rests.
        """
        t0 = time.perf_counter()
        rest_steps = SETTLE_REST_STEPS if rest_steps is None else rest_steps
        start = previous = self.state_vector()
        steps = still = 0
        ok, reason = False, "not_settled"
        while steps < SETTLE_MAX_STEPS:
            self.step(1)
            steps += 1
            current = self.state_vector()
            if not np.all(np.isfinite(current)) or np.abs(current - start).max() > 1.0:
                ok, reason = False, "unstable_sim"
                break
            still = still + 1 if np.abs(current - previous).max() < SETTLE_TOLERANCE else 0
            previous = current
            if still >= rest_steps:
                ok, reason = True, "settled"
                break
        self.timings.settle, self.timings.settle_steps = time.perf_counter() - t0, steps
        return ok, reason

    def record_settled(self) -> None:
        """Write the current (rested) joint positions and occluder poses into the spec."""
        joints = self.env.target.get_active_joints()
        qpos = self.env.target.get_qpos().numpy().ravel()
        for joint, value in zip(joints, qpos, strict=True):
            if joint.name in self.spec.target.joint_positions:
                self.spec.target.joint_positions[joint.name] = float(value)
        for actor, placement in zip(self.env.occluders, self.spec.occluders, strict=True):
            pose = actor.pose.raw_pose.numpy().ravel().astype(float)
            placement.position = [float(v) for v in pose[:3]]
            placement.quaternion = [float(v) for v in pose[3:]]
        self.spec.settled = True
        self.env.scene_spec = self.spec
        self.env.reset_objects()

    # -- robot -----------------------------------------------------------------------------------
    def place_robot(self, position: list[float] | np.ndarray | None) -> None:
        """Stand the robot at ``position`` facing the target (None parks it far away)."""
        from harness.world.env import PARK_POSITION

        pose = robot_pose(PARK_POSITION if position is None else position)
        self.env.agent.robot.set_root_pose(pose)

    # -- observation -----------------------------------------------------------------------------
    def labelled_meshes(self) -> list[camera.LabelledMesh]:
        """Every convex piece of the target and the occluders at its current pose, with labels."""
        meshes: list[camera.LabelledMesh] = []
        for index, link in enumerate(self.env.target.get_links()):
            geometry = self.model.links.get(link.name)
            if geometry is None or not geometry.parts:
                continue
            matrix = link._objs[0].entity_pose.to_transformation_matrix()
            handles = geometry.handle or [False] * len(geometry.parts)
            for part, is_handle in zip(geometry.parts, handles, strict=True):
                meshes.append(
                    camera.LabelledMesh(
                        part.copy().apply_transform(matrix),
                        link=index,
                        movable=geometry.movable,
                        handle=bool(is_handle),
                    )
                )
        for k, (actor, placement) in enumerate(zip(self.env.occluders, self.spec.occluders, strict=True)):
            shape = library.occluder_shape(placement.category, placement.shape_id, placement.source)
            matrix = actor._objs[0].pose.to_transformation_matrix()
            pieces = []
            for part in shape.parts:
                mesh = part.copy()
                mesh.apply_scale(placement.scale_xyz())
                mesh.apply_translation([0.0, 0.0, placement.stand])
                pieces.append(mesh)
            box = stand_box(placement)
            if box is not None:
                centre, half = box
                pieces.append(
                    trimesh.creation.box(extents=2.0 * np.asarray(half), transform=_translation(centre))
                )
            for mesh in pieces:
                meshes.append(camera.LabelledMesh(mesh.apply_transform(matrix), occluder=k))
        return meshes

    def observe(self) -> Observation:
        """The partial point cloud of the scene (robot excluded) from the spec's camera."""
        t0 = time.perf_counter()
        meshes = self.labelled_meshes()
        hits = camera.ray_cast(meshes, self.spec.camera)
        t1 = time.perf_counter()
        obs = camera.sample(hits, self.spec.camera, self.link_names)
        self.timings.ray_cast, self.timings.sampling = t1 - t0, time.perf_counter() - t1
        return obs

    def close(self) -> None:
        """Release the simulation."""
        self.gym_env.close()


def build_world(spec: SceneSpec, *, gripper: bool = False) -> World:
    """Build a settled spec (see :func:`scene_spec`) into a World at rest."""
    if not spec.settled:
        raise HarnessError(f"scene {spec.scenario}#{spec.index} is not settled; get it from scene_spec()")
    return World(spec, gripper=gripper)


def settle_draft(spec: SceneSpec, scenario: Scenario, *, rest_steps: int | None = None) -> World:
    """Build a draft, remove occluders touching the target, settle; raises DraftDiscarded.

    ``rest_steps`` overrides :data:`SETTLE_REST_STEPS` (``harness bench --only settle`` compares rules).
    """
    world = World(spec)
    touching = world.touching_occluders()
    if touching:
        for k in touching:
            o = spec.occluders[k]
            spec.discarded.append(
                {
                    "what": "occluder",
                    "category": o.category,
                    "shape_id": o.shape_id,
                    "reason": "touching_target",
                }
            )
        spec.occluders = [o for k, o in enumerate(spec.occluders) if k not in touching]
        world.close()
        if scenario.occluders.exact_count or len(spec.occluders) < scenario.occluders.count_range()[0]:
            raise DraftDiscarded("occluder_touching_target", f"occluders {touching}")
        world = World(spec)
    ok, reason = world.settle(rest_steps)
    if not ok:
        world.close()
        raise DraftDiscarded(reason, f"after {world.timings.settle_steps} steps")
    world.record_settled()
    try:
        validate_robots(world, scenario)
    except DraftDiscarded:
        world.close()
        raise
    return world


def _ready_pose_checker(world: World):
    """(RobotModel, MeshChecker) of the Panda against the world's target, occluders and ground."""
    from harness.world.collision import MeshChecker
    from harness.world.robot import RobotModel

    robot = RobotModel(world.env.agent, gripper=False)
    components = {
        "target": [link._objs[0] for link in world.env.target.get_links()],
        "occluder": [
            actor._objs[0].find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
            for actor in world.env.occluders
        ],
    }
    return robot, MeshChecker(robot, components)


def _ready_blocked(robot, checker) -> list[str]:
    """What the ready pose collides with, with the fingers open (pull) or closed (push).

    An interaction starts from the ready pose with its fingers already as they will be on the
    approach (closed for a push); open fingers can straddle an edge or a handle that closed ones
    cut into, so both are checked (``start_invalid`` otherwise).
    """
    from harness.world.robot import FINGERS_CLOSED, FINGERS_OPEN

    blocked: set[str] = set()
    for opening in (FINGERS_OPEN, FINGERS_CLOSED):
        q = robot.rest.copy()
        q[robot.finger_index] = opening
        blocked.update(checker.blocking(q))
    return sorted(blocked)


def ready_pose_blocked(world: World) -> list[str]:
    """What the ready pose collides with at any of the spec's robot positions ([] when all are clear)."""
    robot, checker = _ready_pose_checker(world)
    blocked: set[str] = set()
    try:
        for position in world.spec.robots:
            world.place_robot(position)
            blocked.update(_ready_blocked(robot, checker))
    finally:
        world.place_robot(None)
    return sorted(blocked)


def validate_robots(world: World, scenario: Scenario) -> None:
    """Make every robot position of a settled scene valid, or raise :class:`DraftDiscarded`.

    Valid: the Panda standing at R in its ready pose, fingers open or closed, touches nothing (the
    target in its settled, possibly opened state, every occluder, the ground) and not itself. An
    invalid R is redrawn (outside the occluder boxes, from its own seed stream) up to
    ``robot.redraw_retries`` times; each rejection is recorded in ``spec.discarded``. Explicit
    positions are never redrawn.
    """
    from harness import seeding
    from harness.world.sampling import draw_robot_position, occluder_box, target_frame

    spec = world.spec
    robot, checker = _ready_pose_checker(world)
    boxes = [occluder_box(o) for o in spec.occluders]
    min_x, half_width, y_mid = target_frame(spec)
    try:
        for k, position in enumerate(spec.robots):
            rng = seeding.rng(spec.seed, "robot/redraw", spec.index, spec.draft, k)
            for _ in range(scenario.robot.redraw_retries + 1):
                world.place_robot(position)
                blocked = _ready_blocked(robot, checker)
                if not blocked:
                    break
                spec.discarded.append(
                    {
                        "what": "robot",
                        "slot": k,
                        "position": position,
                        "reason": "ready_pose_collides",
                        "blocked_by": blocked,
                    }
                )
                if scenario.robot.positions is not None:
                    raise DraftDiscarded("robot_in_collision", f"explicit robot position {position[:2]}")
                position = draw_robot_position(
                    scenario, rng, boxes, min_x=min_x, half_width=half_width, y_mid=y_mid
                )
                if position is None:
                    break
            else:
                position = None
            if position is None:
                raise DraftDiscarded("robot_placement_failed", f"robot {k}: no collision-free ready pose")
            spec.robots[k] = position
    finally:
        world.place_robot(None)


def scene_spec(scenario: Scenario, index: int, *, keep_world: bool = False):
    """The settled spec of scene ``index`` (and its World if ``keep_world``), deterministically."""
    available = max(scenario.scenes, scenario.collection.scenes or 0)
    if index < 0 or index >= available:
        where = (
            f"{scenario.scenes} evaluation scenes"
            if available == scenario.scenes
            else f"{scenario.scenes} evaluation scenes and {available} collection scenes (collection.scenes)"
        )
        raise HarnessError(
            f"scene index {index} out of range: scenario '{scenario.name}' has {where}; "
            f"valid --index 0..{available - 1}"
        )
    failures: list[dict] = []
    for draft in range(MAX_DRAFTS):
        try:
            spec = draft_scene(scenario, index, draft)
            world = settle_draft(spec, scenario)
        except DraftDiscarded as exc:
            failures.append({"what": "draft", "draft": draft, "reason": exc.reason, "detail": exc.detail})
            continue
        spec.discarded = failures + spec.discarded
        if keep_world:
            return spec, world
        world.close()
        return spec
    reasons = ", ".join(sorted({f["reason"] for f in failures}))
    raise HarnessError(
        f"scene {scenario.name}#{index}: no valid scene in {MAX_DRAFTS} draws (reasons: {reasons}); "
        "loosen occluders.count, band or robot ranges"
    )
