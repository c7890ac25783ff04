"""Everything Rerun: entity paths, the recording stream, logging helpers, reading back for tests.

Entity paths form one hierarchy (Rerun's examples): ``world`` (static right-handed z-up
coordinates), ``world/scenes/<i>/cloud``, ``world/scenes/<i>/robots``, ``world/scenes/<i>/target``,
``world/scenes/<i>/interactions/<k>/...``, ``world/methods/<method>/...``. Timelines: ``scene``
(scene index) and ``sim_time`` (seconds of simulated time within an interaction).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.world.observation import SEGMENT_NAMES, Observation

SEGMENT_COLORS = np.array([[150, 150, 160], [60, 120, 230], [250, 200, 30], [230, 80, 60]], dtype=np.uint8)
"""Colours of the segment codes: target body grey, movable blue, handle yellow, occluder red."""


def scene_path(index: int) -> str:
    """Entity path of scene ``index``."""
    return f"world/scenes/{index}"


def open_recording(path: Path, *, application: str = "envaware-bench", blueprint=None):
    """A recording stream that writes to ``path`` (file sink opened before anything is logged)."""
    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(application, recording_id=f"{application}:{path.stem}")
    rec.save(str(path), default_blueprint=blueprint)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return rec


def log_observation(rec, index: int, obs: Observation, robots: list[list[float]] | None = None) -> None:
    """The cloud coloured by segment, normals of movable points, and robot base positions."""
    import rerun as rr

    base = scene_path(index)
    rec.set_time("scene", sequence=index)
    rec.log(f"{base}/cloud", rr.Points3D(obs.xyz, colors=SEGMENT_COLORS[obs.segment], radii=0.004))
    for code, name in enumerate(SEGMENT_NAMES):
        mask = obs.segment == code
        if mask.any():
            rec.log(
                f"{base}/segments/{name}",
                rr.Points3D(obs.xyz[mask], colors=SEGMENT_COLORS[code], radii=0.004),
            )
    if robots:
        pts = np.asarray(robots, dtype=np.float32)
        rec.log(
            f"{base}/robots",
            rr.Points3D(pts, colors=[40, 200, 90], radii=0.04, labels=[f"R{k}" for k in range(len(pts))]),
        )


def log_mesh(rec, path: str, mesh, color: list[int], *, static: bool = False) -> None:
    """Log a trimesh as a Rerun Mesh3D of one colour."""
    import rerun as rr

    rec.log(
        path,
        rr.Mesh3D(
            vertex_positions=mesh.vertices.astype(np.float32),
            triangle_indices=mesh.faces.astype(np.uint32),
            albedo_factor=color,
        ),
        static=static,
    )


def log_target_parts(rec, index: int, meshes) -> None:
    """The target's movable parts as meshes (one entity per link) and the occluders."""

    base = scene_path(index)
    groups: dict[str, list] = {}
    for m in meshes:
        if m.link >= 0 and m.movable:
            groups.setdefault(f"{base}/target/link_{m.link}", []).append(m.mesh)
        elif m.occluder >= 0:
            groups.setdefault(f"{base}/occluders/{m.occluder}", []).append(m.mesh)
    import trimesh

    for path, parts in groups.items():
        mesh = trimesh.util.concatenate(parts)
        color = [60, 120, 230] if "/target/" in path else [230, 80, 60]
        log_mesh(rec, path, mesh, color)


def entity_paths(path: Path) -> set[str]:
    """Every entity path logged in a recording file (the reader API lives here alone)."""
    from rerun.chunk import RrdReader

    return {str(chunk.entity_path) for chunk in RrdReader(str(path)).stream()}


def entity_columns(path: Path) -> dict[str, set[str]]:
    """Per entity path of a recording file, the names of its columns: timelines and components.

    ``"sim_time" in entity_columns(f)[p]`` says an entity was logged on the ``sim_time`` timeline;
    ``"Transform3D:translation"`` that it was moved.
    """
    from rerun.chunk import RrdReader

    out: dict[str, set[str]] = {}
    for chunk in RrdReader(str(path)).stream():
        out.setdefault(str(chunk.entity_path), set()).update(chunk.to_record_batch().schema.names)
    return out


class BodyLogger:
    """Logs rigid bodies (robot links, target links) as static meshes plus per-step transforms.

    The meshes go once under ``<base>/<name>``; each call logs every body's Transform3D on the
    ``sim_time`` timeline, so a viewer plays the interaction back.
    """

    def __init__(self, rec, base: str, bodies: list[tuple[str, object]], color: list[int]):
        import trimesh

        from harness.world.shapes import shape_mesh

        self.rec = rec
        self.bodies = []
        for name, component in bodies:
            meshes = [m for m in (shape_mesh(s) for s in component.get_collision_shapes()) if m is not None]
            if not meshes:
                continue
            path = f"{base}/{name}"
            mesh = trimesh.util.concatenate(meshes)
            log_mesh(rec, path, mesh, color, static=True)
            self.bodies.append((path, component))
        self.offset = 0.0

    def __call__(self, sim_time: float) -> None:
        """Log every body's current pose at ``sim_time`` (plus the logger's time offset)."""
        import rerun as rr

        self.rec.set_time("sim_time", duration=self.offset + sim_time)
        for path, component in self.bodies:
            pose = component.entity_pose
            w, x, y, z = (float(v) for v in pose.q)
            self.rec.log(
                path, rr.Transform3D(translation=pose.p, quaternion=rr.Quaternion(xyzw=[x, y, z, w]))
            )


REPLAY_PERIOD = 0.05
"""Seconds of simulated time between two saved frames of a captured rollout (20 frames/s)."""


def body_meshes(bodies: list[tuple[str, object]]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each body's collision shapes as one mesh in its own frame: name -> (vertices, faces)."""
    import trimesh

    from harness.world.shapes import shape_mesh

    out = {}
    for name, component in bodies:
        meshes = [m for m in (shape_mesh(s) for s in component.get_collision_shapes()) if m is not None]
        if meshes:
            mesh = trimesh.util.concatenate(meshes)
            out[name] = (mesh.vertices.astype(np.float32), mesh.faces.astype(np.int32))
    return out


class TrajectoryRecorder:
    """An Interactor observer that keeps the bodies' poses every :data:`REPLAY_PERIOD` of sim time.

    ``frames`` is a list of ``[t, [[x, y, z, qw, qx, qy, qz] per body]]`` (rounded to 0.1 mm /
    1e-4), enough to replay a rollout in a recording without a simulator.
    """

    def __init__(self, bodies: list[tuple[str, object]], period: float = REPLAY_PERIOD):
        self.bodies = bodies
        self.period = period
        self.frames: list[list] = []
        self._next = 0.0

    def __call__(self, sim_time: float) -> None:
        """Keep a frame when ``period`` has passed since the last one."""
        if sim_time + 1e-9 < self._next:
            return
        self._next = sim_time + self.period
        poses = []
        for _, component in self.bodies:
            pose = component.entity_pose
            poses.append([round(float(v), 4) for v in (*pose.p, *pose.q)])
        self.frames.append([round(sim_time, 4), poses])

    def to_dict(self) -> dict:
        """The captured rollout as JSON-able data: body names and frames."""
        return {"bodies": [name for name, _ in self.bodies], "frames": self.frames}


def log_replay(rec, base: str, replay: dict, meshes: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
    """A captured rollout (:class:`TrajectoryRecorder`) as static meshes plus transforms on ``sim_time``.

    Body names are ``robot/<link>`` (drawn light grey) or ``target/<link>`` (blue).
    """
    import rerun as rr

    names = [n for n in replay["bodies"] if n in meshes]
    for name in names:
        vertices, faces = meshes[name]
        color = [230, 230, 230] if name.startswith("robot/") else [60, 120, 230]
        rec.log(
            f"{base}/{name}",
            rr.Mesh3D(
                vertex_positions=vertices, triangle_indices=faces.astype(np.uint32), albedo_factor=color
            ),
            static=True,
        )
    index = {n: k for k, n in enumerate(replay["bodies"])}
    for t, poses in replay["frames"]:
        rec.set_time("sim_time", duration=float(t))
        for name in names:
            x, y, z, qw, qx, qy, qz = poses[index[name]]
            rec.log(
                f"{base}/{name}",
                rr.Transform3D(translation=[x, y, z], quaternion=rr.Quaternion(xyzw=[qx, qy, qz, qw])),
            )


def save_meshes(path: Path, meshes: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
    """Body meshes to one ``.npz`` (keys ``<name>|v`` and ``<name>|f``), written atomically."""
    from harness.io import replacing

    arrays = {}
    for name, (v, f) in meshes.items():
        arrays[f"{name}|v"], arrays[f"{name}|f"] = v, f
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path, ".npz") as tmp:
        np.savez_compressed(tmp, **arrays)


def load_meshes(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The meshes :func:`save_meshes` wrote."""
    with np.load(path) as data:
        names = sorted({k.rsplit("|", 1)[0] for k in data.files})
        return {n: (data[f"{n}|v"], data[f"{n}|f"]) for n in names}


def log_attempt(rec, base: str, record) -> None:
    """The target point, its normal (approach arrow), the outcome and the first forbidden contact."""
    import rerun as rr

    a = record.attempt
    color = [40, 200, 90] if record.label else [230, 60, 60]
    rec.log(
        f"{base}/point",
        rr.Points3D([a.point], colors=[color], radii=0.01, labels=[f"{a.task}: {record.reason}"]),
    )
    rec.log(
        f"{base}/normal",
        rr.Arrows3D(origins=[a.point], vectors=[np.asarray(a.normal) * 0.15], colors=[color]),
    )
    if record.contact and "point" in record.contact:
        rec.log(
            f"{base}/contact",
            rr.Points3D(
                [record.contact["point"]],
                colors=[[255, 0, 255]],
                radii=0.015,
                labels=[f"{record.contact['robot_link']} x {record.contact['other']}"],
            ),
        )
