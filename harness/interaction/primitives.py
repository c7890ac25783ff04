"""Push and pull: one interaction of the robot at R with the target point p, and its honest label.

Protocol (docs/PROTOCOL.md section 3): the start pose puts the hand frame (``panda_hand``, as the released
code) 0.15 m out along n, approaching along -n, so the fingertips are about 0.05 m out. Its
inverse kinematics is solved for several rolls about the approach axis and several seeds; the
solutions that collide (scene or self) are dropped and the one closest to the ready pose is
kept; none at all is ``ik_fail``, only colliding ones ``approach_blocked`` (the environment is in
the way). The Panda reaches it through an RRT-Connect plan (the flying gripper is teleported there). From
the start pose on, the contact rule is enforced after every physics step. Push: the closed hand
moves straight along -n to 3 cm past p. Pull: the open hand moves to p, closes, and moves back
0.15 m along n; the grasp holds while the finger opening stays above 0.01 m. Success: the touched
link's joint moved more than 0.01 (m or rad; or half its range if that is smaller) and p moved
along the intended direction (cosine > 0.5 with -n for push, n for pull), with no forbidden
contact. The released code labelled every collision-free handle pull a success; we do not.

"The grasp holds while the opening stays above 0.01" is checked once the gripper has closed: a
handle that slips out later, typically when a drawer reaches its limit before the 0.15 m pull
ends, has still been pulled, and the joint motion criterion decides.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from harness.interaction import planning
from harness.interaction.contacts import ContactMonitor
from harness.interaction.control import DriveTargets
from harness.interaction.record import Attempt, Record
from harness.world import collision
from harness.world.env import CONTROL_FREQ, SIM_FREQ
from harness.world.robot import FINGERS_CLOSED, FINGERS_OPEN, RobotModel, look_rotation, pose_from

START_OFFSET = 0.15
"""Distance of the start pose's hand frame (``panda_hand``) from p along n (m)."""
ROLLS = 8
"""Rolls about the approach axis tried for the start pose (over 180 degrees: the hand is symmetric)."""
PUSH_DEPTH = 0.03
"""How far past the surface the push goes (m)."""
GRASP_DEPTH = 0.01
"""For a pull the TCP (fingertip centre) goes this far past p, so the pads enclose the handle."""
PULL_DISTANCE = 0.15
"""How far back along n the pull goes (m)."""
CARTESIAN_STEP = 0.005
"""TCP advance per control step along straight moves (m), i.e. 0.25 m/s."""
GRIP_OPEN, GRIP_CLOSED = 1.0, -1.0
"""Normalised gripper commands of ManiSkill's Panda gripper controller."""
GRASP_MIN_OPENING = 0.01
"""Finger opening (m) above which a grasp holds (docs/PROTOCOL.md section 3)."""
CLOSE_STEPS = 25
"""Control steps given to closing the gripper."""
FINGER_SETTLE_STEPS = 50
"""At most this many more control steps for the closing fingers to come to rest before the grasp check."""
FINGER_REST_SPEED = 1e-3
"""Finger joint speed (m/s) below which the fingers count as at rest."""
SETTLE_STEPS = 15
"""Control steps held after a primitive that ran to its end (to see where the target comes to rest);
none after a forbidden contact or a failed grasp, whose label is already 0."""
HOLD_STEPS = 50
"""At most this many control steps to converge on the end of a motion."""
HOLD_TOLERANCE = 0.005
"""Joint error (rad) that counts as arrived."""
REACH_TOLERANCE = 0.02
"""The TCP must end within this distance of the start pose (m), else the approach failed."""
MOVE_THRESHOLD = 0.01
"""Minimum joint motion for success (m or rad)."""
MAX_JOINT_SPEED = 50.0
"""Any robot or target joint faster than this (rad/s or m/s) means the simulation blew up."""


class Interactor:
    """Runs attempts in one World, resetting the scene before each so attempts are independent."""

    def __init__(self, world):
        self.world = world
        self.env = world.env
        self.gripper = world.gripper
        self.robot = RobotModel(self.env.agent, gripper=self.gripper)
        self.dt = 1.0 / SIM_FREQ
        self.sim_per_control = SIM_FREQ // CONTROL_FREQ
        self.observers: list = []
        """Callables run after every control step with the simulated time (recording)."""
        self._oracle: dict[bool, collision.MeshChecker] = {}
        """The mesh checkers of this scene, by strictness (see :meth:`oracle_checker`)."""
        self._cloud: tuple[int, collision.CloudChecker] | None = None
        self.sim_steps = 0
        """Physics steps simulated by the current (or last) attempt."""
        self._applied: np.ndarray | None = None
        """The action whose drive targets the controller set last (None after a controller reset)."""
        self.drives = DriveTargets(self.env.agent, gripper=self.gripper)

    # -- scene state -----------------------------------------------------------------------------
    def reset(self, robot_position: list[float] | None) -> None:
        """Target and occluders back to the spec, the robot at R in its rest pose, at rest."""
        self.env.reset_objects()
        if self.gripper:
            self.world.place_robot(None)
        else:
            self.world.place_robot(robot_position)
        self._set_robot(self.robot.rest)

    def _set_robot(self, qpos: np.ndarray) -> None:
        agent = self.env.agent
        q = torch.as_tensor(qpos, dtype=torch.float32)[None]
        agent.robot.set_qpos(q)
        agent.robot.set_qvel(torch.zeros_like(q))
        agent.controller.reset()
        self._applied = None

    def _action(self, qpos: np.ndarray, grip: float, qvel: np.ndarray | None) -> np.ndarray:
        arm = qpos[self.robot.arm_index]
        if self.gripper:
            return np.concatenate([arm, [grip]]).astype(np.float32)
        vel = np.zeros_like(arm) if qvel is None else qvel[self.robot.arm_index]
        return np.concatenate([arm, vel, [grip]]).astype(np.float32)

    def _control(self, qpos: np.ndarray, grip: float, steps: int = 1, qvel: np.ndarray | None = None) -> None:
        action = self._action(qpos, grip, qvel)
        for _ in range(steps):
            # The physics half of env.step: the observation, reward and info it computes after
            # every control step are never read here, and cost about 4% of an attempt. The drive
            # targets are a function of the action alone (harness.interaction.control), so they
            # are written directly, and not at all when the action is the one applied last (holds
            # and settles repeat one for dozens of steps); ManiSkill then steps the physics.
            if self._applied is None or not np.array_equal(action, self._applied):
                self.drives.apply(action)
                self._applied = action
            self.env._step_action(None)
            self.sim_steps += self.sim_per_control
            for observer in self.observers:
                observer(self.sim_steps * self.dt)

    def _follow(
        self, waypoints: list[np.ndarray], grip: float, monitor: ContactMonitor | None = None
    ) -> None:
        """Track joint waypoints one control step apart, with velocity feed-forward, then hold."""
        control_dt = 1.0 / CONTROL_FREQ
        for k, q in enumerate(waypoints):
            nxt = waypoints[k + 1] if k + 1 < len(waypoints) else q
            self._control(q, grip, qvel=(nxt - q) / control_dt)
            if monitor is not None and monitor.first is not None:
                return
        self._hold(waypoints[-1], grip, monitor)

    def _hold(self, q: np.ndarray, grip: float, monitor: ContactMonitor | None = None) -> None:
        """Hold ``q`` until the arm is within HOLD_TOLERANCE of it, at most HOLD_STEPS control steps."""
        arm = self.robot.arm_index
        for _ in range(HOLD_STEPS):
            self._control(q, grip)
            if np.abs(self.qpos()[arm] - q[arm]).max() < HOLD_TOLERANCE:
                return
            if monitor is not None and monitor.first is not None:
                return

    def qpos(self) -> np.ndarray:
        """Current robot joint positions."""
        return self.env.agent.robot.get_qpos().numpy().ravel().astype(float)

    def oracle_checker(self, *, strict: bool = False) -> collision.MeshChecker:
        """The mesh checker of this scene (built once, at the spec state).

        ``strict``: the checker of a second plan after a missed start pose (:meth:`run`): it also
        checks the self-contacts of :data:`harness.world.collision.PHYSX_SELF_CONTACTS`, and keeps
        the occluders' clearance (PLAN_CLEARANCE) from the target too.
        """
        if strict not in self._oracle:
            env = self.env
            comps = {
                "target": [link._objs[0] for link in env.target.get_links()],
                "occluder": [actor._objs[0].find_component_by_type(_rigid()) for actor in env.occluders],
            }
            extra = {"target_margin": collision.PLAN_CLEARANCE} if strict else {}
            self._oracle[strict] = collision.MeshChecker(self.robot, comps, strict=strict, **extra)
        return self._oracle[strict]

    def cloud_checker(self, cloud_xyz: np.ndarray) -> collision.CloudChecker:
        """The point-cloud checker of an observed cloud (kept while the same cloud is used)."""
        key = hash(np.asarray(cloud_xyz).tobytes())
        if self._cloud is None or self._cloud[0] != key:
            self._cloud = (key, collision.CloudChecker(self.robot, cloud_xyz))
        return self._cloud[1]

    # -- one interaction -------------------------------------------------------------------------
    def run(self, attempt: Attempt, *, cloud_xyz: np.ndarray | None = None) -> Record:
        """Simulate one attempt; never raises for a failed interaction (the reason says why).

        An oracle attempt whose arm stops short of its start pose (``start_missed``, a harness
        failure) is planned again from the reset scene with the strict checker
        (:meth:`oracle_checker`). The misses seen on world 3 had two causes:
        - The Panda's SRDF exempts panda_link2-panda_link6 from self-collision, yet PhysX can hold
          the two in contact and jam the arm.
        - Within 5 mm of the target (TARGET_CLEARANCE) the lagging arm can catch a finger or the
          hand on a target link.
        Checking both for every attempt would change which goals and paths are valid everywhere:
        a world change. Checking them only here leaves every other attempt as it was, bit for bit
        (an attempt's outcome does not depend on the attempts before it in the same world). The
        second plan's outcome is the label, for example ``approach_blocked`` when no start
        configuration stays clear. The record counts the physics steps of both tries and keeps
        the first one's miss in ``timings["first_missed_by"]``.
        """
        record = self._run(attempt, cloud_xyz, strict=False)
        if record.reason != "start_missed" or self.gripper or attempt.planner != "oracle":
            return record
        first = record
        record = self._run(attempt, cloud_xyz, strict=True)
        record.sim_steps += first.sim_steps
        self.sim_steps = record.sim_steps
        record.timings["first_missed_by"] = float((first.contact or {}).get("missed_by", float("nan")))
        record.timings["total"] += first.timings.get("total", 0.0)
        return record

    def _run(self, attempt: Attempt, cloud_xyz: np.ndarray | None, *, strict: bool) -> Record:
        """One try of :meth:`run`, with the strict checker or not."""
        t_start = time.perf_counter()
        self.sim_steps = 0
        timings: dict[str, float] = {}
        p = np.asarray(attempt.point, float)
        n = np.asarray(attempt.normal, float)
        n = n / np.linalg.norm(n)
        rng = np.random.default_rng(attempt.seed)
        self.reset(attempt.robot)

        def done(label: int, reason: str, **extra) -> Record:
            timings["total"] = time.perf_counter() - t_start
            return Record(
                attempt=attempt,
                label=label,
                reason=reason,
                sim_steps=self.sim_steps,
                timings=timings,
                **extra,
            )

        grip = GRIP_CLOSED if attempt.task == "push" else GRIP_OPEN
        opening = FINGERS_CLOSED if grip == GRIP_CLOSED else FINGERS_OPEN
        fingers = np.full(len(self.robot.finger_index), opening)
        # The fingers start as they will be all along the approach (closed for a push): the planner
        # checks the path with them so, and fingers closing on the way would sweep space unchecked.
        ready = self.robot.rest.copy()
        ready[self.robot.finger_index] = fingers
        self._set_robot(ready)
        if self.gripper or attempt.planner == "oracle":
            checker = self.oracle_checker(strict=strict)
        else:
            checker = self.cloud_checker(cloud_xyz)
        start_tcp = p + (START_OFFSET - self.robot.hand_to_tcp) * n

        # Inverse kinematics of the start pose: every roll, several seeds, collision-filtered.
        t0 = time.perf_counter()
        goal, start_rotation, blocked = self._start_configuration(
            start_tcp, p, n, attempt, rng, checker, fingers
        )
        timings["ik"] = time.perf_counter() - t0
        if goal is None and not blocked:
            return done(0, "ik_fail")
        if goal is None:
            return done(0, "approach_blocked", contact={"blocked_by": blocked})

        if self.gripper:
            # Where2Act: teleport the flying gripper to the (collision-free) start pose.
            self._set_robot(goal)
            self._hold(goal, grip)
            timings["plan"], timings["plan_checks"] = 0.0, 1
        else:
            start = ready
            planned = planning.plan(checker, self.robot, start, goal, seed=attempt.seed)
            timings["plan"], timings["plan_checks"] = planned.seconds, planned.checks
            if planned.reason == "start_invalid":
                return done(0, "start_invalid", contact={"blocked_by": checker_blocking(checker, start)})
            if planned.path is None:
                return done(0, "plan_fail", contact={"planner": planned.reason})
            t0 = time.perf_counter()
            waypoints = []
            for waypoint in planned.path:
                q = goal.copy()
                q[self.robot.arm_index] = waypoint
                waypoints.append(q)
            self._follow(waypoints, grip)
            timings["approach"] = time.perf_counter() - t0
        reached = np.linalg.norm(self.robot.tcp_pose(self.qpos())[:3, 3] - start_tcp)
        if not np.isfinite(reached):
            return done(0, "unstable_sim")
        if reached > REACH_TOLERANCE:
            return done(0, "start_missed", contact={"missed_by": float(reached)})

        # From the start pose on: the contact rule, the straight motion, the outcome.
        t0 = time.perf_counter()
        monitor = ContactMonitor(self.world, allowed_link=attempt.link, timestep=self.dt)
        self.env.step_hooks.append(monitor)
        try:
            link = _link(self.env, attempt.link)
            joint = link.joint
            q_index = _active_index(self.env, joint.name)
            q_before = (
                float(self.env.target.get_qpos().numpy().ravel()[q_index]) if q_index is not None else 0.0
            )
            link_before = link._objs[0].entity_pose.to_transformation_matrix()
            monitor.start()
            opening = final_opening = None
            if attempt.task == "push":
                self._straight(start_tcp, p - PUSH_DEPTH * n, start_rotation, grip, monitor)
            else:
                grasp = p - GRASP_DEPTH * n
                self._straight(start_tcp, grasp, start_rotation, grip, monitor)
                if monitor.first is None:
                    self._control(self._last_q, GRIP_CLOSED, CLOSE_STEPS)
                    self._settle_fingers()
                    opening = self._opening()
                    if opening > GRASP_MIN_OPENING:
                        self._straight(grasp, grasp + PULL_DISTANCE * n, start_rotation, GRIP_CLOSED, monitor)
                        final_opening = self._opening()
            if monitor.first is None and (attempt.task == "push" or final_opening is not None):
                # Settling only decides the outcome of a motion that ran to its end: after a
                # forbidden contact or a failed grasp the label is already 0.
                self._control(self._last_q, GRIP_CLOSED if attempt.task == "pull" else grip, SETTLE_STEPS)
        finally:
            self.env.step_hooks.remove(monitor)
        timings["execute"] = time.perf_counter() - t0

        q_after = float(self.env.target.get_qpos().numpy().ravel()[q_index]) if q_index is not None else 0.0
        link_after = link._objs[0].entity_pose.to_transformation_matrix()
        local = np.linalg.solve(link_before, np.append(p, 1.0))
        motion = (link_after @ local)[:3] - p
        distance = float(np.linalg.norm(motion))
        intended = -n if attempt.task == "push" else n
        cosine = float(motion @ intended / distance) if distance > 1e-6 else None
        extra = dict(
            joint=joint.name if q_index is not None else None,
            joint_delta=q_after - q_before,
            direction_cosine=cosine,
            point_motion=distance,
            grasp_opening=opening,
            final_opening=final_opening,
        )
        if monitor.first is not None:
            c = monitor.first
            return done(
                0,
                c.reason,
                contact={"robot_link": c.robot_link, "other": c.other, "point": c.point, "time": c.time},
                **extra,
            )
        if not self._stable():
            return done(0, "unstable_sim", **extra)
        if attempt.task == "pull" and (opening is None or opening <= GRASP_MIN_OPENING):
            return done(0, "grasp_fail", **extra)
        limits = joint.get_limits() if q_index is not None else None
        span = float(limits[0][1] - limits[0][0]) if limits is not None and len(limits) else np.inf
        if abs(q_after - q_before) <= min(MOVE_THRESHOLD, 0.5 * span):
            return done(0, "no_motion", **extra)
        if cosine is None or cosine <= 0.5:
            return done(0, "wrong_direction", **extra)
        return done(1, "success", **extra)

    def _straight(
        self, a: np.ndarray, b: np.ndarray, rotation: np.ndarray, grip: float, monitor: ContactMonitor
    ) -> None:
        """Move the TCP along the segment a->b with per-step IK; stops at a violation or IK failure."""
        steps = max(1, int(np.ceil(np.linalg.norm(b - a) / CARTESIAN_STEP)))
        q = self.qpos()
        q[self.robot.finger_index] = FINGERS_CLOSED if grip == GRIP_CLOSED else FINGERS_OPEN
        waypoints = []
        for k in range(1, steps + 1):
            result = self.robot.ik(pose_from(a + (b - a) * (k / steps), rotation), q, None)
            if result.qpos is None:
                break  # out of reach from here on: the motion stops where the arm can go
            q = result.qpos
            waypoints.append(q)
        if waypoints:
            self._follow(waypoints, grip, monitor)
        self._last_q = q

    def _start_configuration(
        self,
        start_tcp: np.ndarray,
        p: np.ndarray,
        n: np.ndarray,
        attempt: Attempt,
        rng: np.random.Generator,
        checker,
        fingers: np.ndarray,
    ) -> tuple[np.ndarray | None, np.ndarray | None, list[str]]:
        """(joint goal, TCP rotation, what blocked the others) of the start pose.

        Rolls come in groups of preference (a handle pull closes across the handle first); within
        the first group that has a collision-free solution, the one closest to the ready pose wins.
        With no collision-free solution anywhere, the third item lists what the solutions hit.
        """
        colliding: list[np.ndarray] = []
        for group in self._roll_groups(p, n, attempt):
            best = None
            for hint in group:
                rotation = look_rotation(-n, hint)
                target = pose_from(start_tcp, rotation)
                for q in self.robot.ik_solutions(target, rng, fingers=fingers):
                    if not checker.valid(q):
                        colliding.append(q)
                        continue
                    cost = self.robot.distance_to_ready(q)
                    if best is None or cost < best[0] - 1e-9:
                        best = (cost, q, rotation)
            if best is not None:
                return best[1], best[2], []
        # What blocked is asked only now that it is reported: a pure function of each solution, it
        # cost a full check of every colliding solution of the attempts that went on to a start pose.
        blocked = {name for q in colliding for name in checker_blocking(checker, q)}
        return None, None, sorted(blocked)

    def _roll_groups(self, p: np.ndarray, n: np.ndarray, attempt: Attempt) -> list[list[np.ndarray]]:
        """Finger closing directions to try, in groups of preference.

        A pull on a handle closes the fingers across the handle: perpendicular to the long axis
        of the handle piece nearest p (from the simulator's geometry, as a grasp planner would
        know it). Otherwise ROLLS evenly spaced rolls, horizontal first.
        """
        rolls = _rolls(n)
        if attempt.task != "pull" or not attempt.handle:
            return [rolls]
        axis = self._handle_axis(p, n, attempt.link)
        if axis is None:
            return [rolls]
        across = np.cross(n, axis)
        if np.linalg.norm(across) < 1e-6:
            return [rolls]
        return [[across / np.linalg.norm(across)], rolls]

    def _settle_fingers(self) -> None:
        """Keep closing until the fingers stop moving (pressed on a surface they may still be closing)."""
        fingers = self.robot.finger_index
        for _ in range(FINGER_SETTLE_STEPS):
            speed = np.abs(self.env.agent.robot.get_qvel().numpy().ravel()[fingers]).max()
            if speed < FINGER_REST_SPEED:
                return
            self._control(self._last_q, GRIP_CLOSED)

    def _opening(self) -> float:
        q = self.qpos()
        return float(sum(q[i] for i in self.robot.finger_index))

    def _stable(self) -> bool:
        vel = np.concatenate(
            [self.env.agent.robot.get_qvel().numpy().ravel(), self.env.target.get_qvel().numpy().ravel()]
        )
        pos = np.concatenate([self.qpos(), self.env.target.get_qpos().numpy().ravel()])
        return bool(np.all(np.isfinite(pos)) and np.all(np.abs(vel) < MAX_JOINT_SPEED))

    def _handle_axis(self, p: np.ndarray, n: np.ndarray, link_name: str) -> np.ndarray | None:
        """Long axis (perpendicular to n) of the handle pieces of the link within 8 cm of p."""
        geometry = self.world.model.links.get(link_name)
        if geometry is None or not any(geometry.handle):
            return None
        matrix = _link(self.env, link_name)._objs[0].entity_pose.to_transformation_matrix()
        near = []
        for part, is_handle in zip(geometry.parts, geometry.handle, strict=True):
            verts = part.vertices @ matrix[:3, :3].T + matrix[:3, 3]
            if is_handle and np.linalg.norm(verts - p, axis=1).min() < 0.08:
                near.append(verts)
        if not near:
            return None
        pts = np.concatenate(near)
        pts = pts - pts.mean(axis=0)
        pts -= np.outer(pts @ n, n)  # only the extent across the approach direction matters
        _, _, vt = np.linalg.svd(pts, full_matrices=False)
        return vt[0]


def _rigid():
    import sapien

    return sapien.physx.PhysxRigidDynamicComponent


def _rolls(n: np.ndarray) -> list[np.ndarray]:
    """ROLLS finger closing directions perpendicular to n, evenly over 180 degrees, horizontal first."""
    up = np.array([0.0, 0.0, 1.0])
    horizontal = np.cross(up, n)
    if np.linalg.norm(horizontal) < 1e-6:
        horizontal = np.array([0.0, 1.0, 0.0])
    horizontal /= np.linalg.norm(horizontal)
    vertical = np.cross(n, horizontal)
    angles = np.pi * np.arange(ROLLS) / ROLLS
    return [np.cos(a) * horizontal + np.sin(a) * vertical for a in angles]


def checker_blocking(checker, qpos: np.ndarray) -> list[str]:
    """What a configuration collides with, as far as the checker can tell."""
    if hasattr(checker, "blocking"):
        return checker.blocking(qpos)
    return ["cloud"]


def _link(env, name: str):
    for link in env.target.get_links():
        if link.name == name:
            return link
    raise KeyError(f"target has no link '{name}'")


def _active_index(env, joint_name: str) -> int | None:
    for i, joint in enumerate(env.target.get_active_joints()):
        if joint.name == joint_name:
            return i
    return None
