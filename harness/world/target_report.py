"""What an outside target file or folder becomes: ``harness assets prepare`` on a target.

Per file (an MJCF file, or a PartNet-Mobility folder): its links, joints and ranges, the handles
found and by which rule (docs/PROTOCOL.md section 2), the movable surface, its size after
``target.scale``, and how much of its movable surface the Panda can reach from the scenario's
robot ranges, with the scale that would bring it within reach when it is not.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

REACH_SAMPLES = 2000
"""Points sampled on the movable surface for the reach share (a fixed seed)."""
REACH_GRID = 3
"""Robot positions per range axis (x and y) over which the reach share is averaged."""
REACH_OK = 0.5
"""A target whose mean reach share is below this gets a scale to try."""
HAND_TCP_M = 0.1034
"""The Panda hand's fingertip centre beyond its flange (Franka's datasheet): the reach to a point is
the flange's reach (:data:`harness.world.figures.PANDA_REACH`) plus this."""


def _movable_points(model, n: int) -> np.ndarray:
    import trimesh

    parts = [mesh for name, mesh, _ in model.world_parts() if model.links[name].movable]
    if not parts:
        return np.zeros((0, 3))
    joined = trimesh.util.concatenate(parts)
    points, _ = trimesh.sample.sample_surface(joined, n, seed=0)
    return np.asarray(points) + np.array([0.0, 0.0, model.base_height])


def reach_share(points: np.ndarray, bounds: np.ndarray, scenario) -> dict[str, float]:
    """Mean, min and max over a grid of the scenario's robot positions of the share of ``points``
    (the movable surface, in the scene frame) within the Panda's fingertip reach of its shoulder."""
    from harness.world.figures import PANDA_REACH, SHOULDER_HEIGHT

    if not len(points):
        return {"share": 0.0, "min": 0.0, "max": 0.0}
    lo, hi = bounds
    min_x, half_width, y_mid = float(lo[0]), float(hi[1] - lo[1]) / 2, float(hi[1] + lo[1]) / 2
    cfg = scenario.robot
    if cfg.positions is not None:
        bases = [(float(x), float(y)) for x, y in cfg.positions]
    else:
        xs = np.linspace(*cfg.x_range, REACH_GRID) * min_x - float(np.mean(cfg.standoff))
        ys = y_mid + np.linspace(*cfg.y_range, REACH_GRID) * half_width
        bases = [(float(x), float(y)) for x in xs for y in ys]
    shares = []
    for x, y in bases:
        d = np.linalg.norm(points - np.array([x, y, SHOULDER_HEIGHT]), axis=1)
        shares.append(float(np.mean(d <= PANDA_REACH + HAND_TCP_M)))
    return {"share": float(np.mean(shares)), "min": float(min(shares)), "max": float(max(shares))}


MIN_CLEARANCE_M = 0.25
"""The closest a suggested robot range puts the base's centre to the target's front (m)."""


def _closer_robot(points: np.ndarray, bounds: np.ndarray, scenario) -> list[str]:
    """A ``robot.x_range`` (same width, same standoff) that brings the reach share to :data:`REACH_OK`
    while the base stays :data:`MIN_CLEARANCE_M` clear of the front; [] when none does."""
    cfg = scenario.robot
    if cfg.positions is not None:
        return []
    lo, hi = cfg.x_range
    min_x = float(bounds[0][0])
    for start in np.round(np.arange(lo - 0.1, 1.0, -0.1), 2):
        stop = round(float(start) + hi - lo, 2)
        clearance = (float(start) - 1.0) * abs(min_x) + float(cfg.standoff[0])
        if clearance < MIN_CLEARANCE_M:
            break
        trial = scenario.model_copy(
            update={"robot": cfg.model_copy(update={"x_range": (float(start), stop)})}
        )
        if reach_share(points, bounds, trial)["share"] >= REACH_OK:
            return [f"robot.x_range: [{start:g}, {stop:g}]"]
    return []


def target_report(path: str | Path, scenario=None, scale: float | None = None) -> dict[str, Any]:
    """The report of one target (module docstring); ``scenario``: whose robot ranges and ``target.scale``
    apply (default scenarios/test.yaml's); ``scale`` overrides the scenario's (its lower end)."""
    from harness.assets.library import target_model
    from harness.scenario import load_scenario
    from harness.shipped import shipped_dir

    scenario = scenario or load_scenario(shipped_dir("scenarios") / "test.yaml")
    scale = float(scale if scale is not None else scenario.target.scale[0])
    model = target_model("", -1, str(Path(path).resolve()), scale)
    meta = model.meta or {}
    links_meta = meta.get("links", {})
    parts = []
    for name in model.movable_links():
        joint = model.joint_of(name)
        info = links_meta.get(name, {})
        link = model.links[name]
        parts.append(
            {
                "link": name,
                "kind": info.get("kind") or link.semantic or joint.type,
                "joint": joint.type,
                "range": [float(joint.lower), float(joint.upper)],
                "handles": int(sum(link.handle)),
                "handle_rule": info.get("handle_rule") or ("named" if any(link.handle) else "none"),
                "area_m2": float(sum(p.area for p in link.parts)),
            }
        )
    points = _movable_points(model, REACH_SAMPLES)
    reach = reach_share(points, model.bounds, scenario)
    fix = None
    if reach["share"] < REACH_OK:
        fixes = []
        for s in np.round(np.arange(scale - 0.05, 0.19, -0.05), 2):
            # A target scaled by f about its origin and stood on the ground again is these points and
            # bounds times f (the lift scales with it): no scaled copy of the folder is written to try.
            f = float(s) / scale
            if reach_share(points * f, model.bounds * f, scenario)["share"] >= REACH_OK:
                fixes.append(f"target.scale: [{s:g}, {s:g}]")
                break
        fixes += _closer_robot(points, model.bounds, scenario)
        fix = (
            f"set {' or '.join(fixes)} (a reach share of at least {REACH_OK:.0%} there)"
            if fixes
            else "scale the target down (target.scale) or bring the robot closer (robot.x_range, standoff)"
        )
    return {
        "file": str(path),
        "format": meta.get("format", "partnet-mobility"),
        "category": model.category or "custom",
        "scale": scale,
        "front": meta.get("front"),
        "front_rule": meta.get("front_rule"),
        "parts": parts,
        "size_m": [float(v) for v in (model.bounds[1] - model.bounds[0])],
        "movable_area_m2": float(sum(p["area_m2"] for p in parts)),
        "movable_top_m": float(model.movable_top()),
        "reach": reach,
        "fix": fix,
        "notes": list(meta.get("notes", [])),
    }


def report_lines(r: dict[str, Any]) -> list[str]:
    """The report as printed lines."""
    size = " x ".join(f"{v:.2f}" for v in r["size_m"])
    front = f", front {r['front']} of the file turned to -x ({r['front_rule']})" if r.get("front") else ""
    out = [
        f"{r['file']}: {r['format']} target '{r['category']}', {len(r['parts'])} movable part(s){front}; "
        f"size at scale {r['scale']:g}: {size} m, movable top {r['movable_top_m']:.2f} m, movable surface "
        f"{r['movable_area_m2']:.3f} m^2"
    ]
    for p in r["parts"]:
        out.append(
            f"  {p['link']}: {p['kind']} ({p['joint']}, range {p['range'][0]:.3g} to {p['range'][1]:.3g}), "
            f"{p['handles']} handle piece(s) ({p['handle_rule']}), surface {p['area_m2']:.3f} m^2"
        )
    reach = r["reach"]
    out.append(
        f"  within the Panda's reach from the scenario's robot ranges: {reach['share']:.0%} of the movable "
        f"surface on average ({reach['min']:.0%}-{reach['max']:.0%} over the range)"
        + (f"; fix: {r['fix']}" if r["fix"] else "")
    )
    out += [f"  note: {n}" for n in r["notes"]]
    return out


def target_paths(path: str | Path) -> list[Path] | None:
    """The targets a path names for ``assets prepare``: an MJCF file, a PartNet-Mobility folder, a folder
    of MJCF files or of PartNet-Mobility folders, or a scenario's ``target.folders``; None when the path
    is none of these (an occluder mesh folder, a scenario without target folders)."""
    from harness.assets.mjcf import is_mjcf, mjcf_files

    p = Path(path)
    if p.is_file() and p.suffix.lower() in (".yaml", ".yml"):
        from harness.scenario import load_scenario

        return list(load_scenario(p).target.folders or []) or None
    if p.is_file():
        return [p] if is_mjcf(p) else None
    if not p.is_dir():
        return None
    if (p / "mobility.urdf").is_file():
        return [p]
    found = mjcf_files(p) + sorted(d for d in p.iterdir() if d.is_dir() and (d / "mobility.urdf").is_file())
    return found or None
