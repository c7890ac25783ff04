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

SEGMENT_COLORS = np.array(
    [[150, 150, 160], [60, 120, 230], [250, 200, 30], [230, 80, 60]], dtype=np.uint8
)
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
            rec.log(f"{base}/segments/{name}", rr.Points3D(obs.xyz[mask], colors=SEGMENT_COLORS[code],
                                                           radii=0.004))
    if robots:
        pts = np.asarray(robots, dtype=np.float32)
        rec.log(f"{base}/robots", rr.Points3D(pts, colors=[40, 200, 90], radii=0.04,
                                               labels=[f"R{k}" for k in range(len(pts))]))


def log_target_parts(rec, index: int, meshes) -> None:
    """The target's movable parts as meshes (one entity per link) and the occluders."""
    import rerun as rr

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
        rec.log(path, rr.Mesh3D(vertex_positions=mesh.vertices.astype(np.float32),
                                triangle_indices=mesh.faces.astype(np.uint32), albedo_factor=color))


def entity_paths(path: Path) -> set[str]:
    """Every entity path logged in a recording file (the reader API lives here alone)."""
    from rerun.chunk import RrdReader

    return {str(chunk.entity_path) for chunk in RrdReader(str(path)).stream()}
