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
