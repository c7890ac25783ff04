"""Drawing a scene specification from a scenario (pure numpy: no simulation here).

What is randomised, each from its own seed stream ``(scenario seed, purpose, scene index, draft)``:
- ``target``: the target category and shape;
- ``joints``: each movable joint's start (docs/PROTOCOL.md section 2: 50% uniform in range, else
  90% nearly closed within 10% of the range, else fully closed);
- ``occluders``: their count, shapes, scales, yaws and positions in the band in front of the
  target (no two xy boxes overlap; up to ``placement_retries`` tries each);
- ``robot``: the base positions in front of the target, redrawn while inside an occluder's box.
A draft that cannot be completed (too few occluders placed, no free robot position) is
discarded with its reason and the next draft of the same index is drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness import seeding
from harness.assets import library
from harness.assets.occluders import ShapeUnusable
from harness.scenario import Scenario
from harness.world.spec import CameraSpec, OccluderPlacement, SceneSpec, TargetPlacement

ROBOT_BASE_RADIUS = 0.11
"""Half-extent of the Panda's base link in the ground plane; occluder boxes are inflated by it."""


class DraftDiscarded(Exception):
    """A draft of a scene that cannot be completed; ``reason`` says why."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True)
class Box2D:
    """An axis-aligned box in the ground plane."""

    x0: float
    x1: float
    y0: float
    y1: float

    def overlaps(self, other: Box2D) -> bool:
        """Whether the interiors intersect."""
        return self.x0 < other.x1 and other.x0 < self.x1 and self.y0 < other.y1 and other.y0 < self.y1

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether (x, y) lies inside the box grown by ``margin``."""
        return self.x0 - margin <= x <= self.x1 + margin and self.y0 - margin <= y <= self.y1 + margin


def yaw_quaternion(yaw: float) -> list[float]:
    """(w, x, y, z) of a rotation by ``yaw`` radians about +z."""
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def footprint(vertices: np.ndarray, yaw: float) -> tuple[float, float, float, float]:
    """xy bounds (x0, x1, y0, y1) of vertices rotated by ``yaw`` about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    x = c * vertices[:, 0] - s * vertices[:, 1]
    y = s * vertices[:, 0] + c * vertices[:, 1]
    return float(x.min()), float(x.max()), float(y.min()), float(y.max())


def occluder_box(placement: OccluderPlacement) -> Box2D:
    """The xy box of a placed occluder (from its yaw; settled tilts are ignored)."""
    shape = library.occluder_shape(placement.category, placement.shape_id, placement.source)
    w, _, _, z = placement.quaternion
    yaw = 2.0 * math.atan2(z, w)
    verts = np.concatenate([p.vertices for p in shape.parts]) * placement.scale
    x0, x1, y0, y1 = footprint(verts, yaw)
    px, py = placement.position[:2]
    return Box2D(px + x0, px + x1, py + y0, py + y1)


def _draw(bounds: tuple[float, float], rng: np.random.Generator) -> float:
    """A uniform draw in ``bounds`` (no draw for a single value, so other draws keep their place)."""
    lo, hi = bounds
    return float(rng.uniform(lo, hi)) if hi > lo else float(lo)


def camera_spec(scenario: Scenario, centre: np.ndarray, rng: np.random.Generator) -> CameraSpec:
    """The camera looking at ``centre`` from the scenario's distance, elevation and azimuth.

    Elevation and azimuth ranges are drawn from ``rng`` (the scene's ``camera`` stream).
    """
    cam = scenario.camera
    el, az = math.radians(_draw(cam.elevation_deg, rng)), math.radians(_draw(cam.azimuth_deg, rng))
    direction = np.array([-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), math.sin(el)])
    eye = centre + cam.distance * direction
    return CameraSpec(
        width=cam.width,
        height=cam.height,
        fov_deg=cam.fov_deg,
        near=cam.near,
        far=cam.far,
        eye=[float(v) for v in eye],
        look_at=[float(v) for v in centre],
        points=cam.points,
    )


def _placed(
    category: str,
    shape_id: int,
    scale: float,
    yaw: float,
    source: str,
    bounds: tuple[float, float, float, float],
    cx: float,
    cy: float,
    height: float = 1.0,
    parts: str = "",
    stand: float = 0.0,
) -> tuple[OccluderPlacement, Box2D]:
    """The placement whose footprint (``bounds`` about the shape origin) is centred at (cx, cy)."""
    x0, x1, y0, y1 = bounds
    ox, oy = cx - (x0 + x1) / 2.0, cy - (y0 + y1) / 2.0
    placement = OccluderPlacement(
        category=category,
        shape_id=int(shape_id),
        scale=scale,
        position=[ox, oy, 0.001],
        quaternion=yaw_quaternion(yaw),
        source=source,
        height=height,
        parts=parts,
        stand=stand,
    )
    return placement, Box2D(ox + x0, ox + x1, oy + y0, oy + y1)


def pick_occluder(candidates: list[tuple[str, int]], pick: str, rng: np.random.Generator) -> tuple[str, int]:
    """One (category, shape id) of ``candidates``: uniform over shapes, or over categories then shapes."""
    if pick == "category":
        categories = sorted({c for c, _ in candidates})
        category = categories[int(rng.integers(len(categories)))]
        candidates = [c for c in candidates if c[0] == category]
    return candidates[int(rng.integers(len(candidates)))]


def draw_size(
    cfg, category: str, shape, reach_top: float, rng: np.random.Generator
) -> tuple[float, float, float]:
    """(scale, z stretch, stand height) of one occluder of ``shape`` (docs/PROTOCOL.md section 2).

    ``size: scale``: the bounding-box diagonal from the category's scale range. ``size: reach``: the
    occluder's top is drawn at ``reach`` x ``reach_top`` (the top of the target's movable parts). A
    floor object takes that height, within its category's real heights (``height_m``) and its scale
    range (so a flat shape is not blown up to a giant); an object of ``stands`` draws its own size
    from its scale range and sits on a box stand making up the rest. Shapes keep their proportions.
    """
    if shape.file_diagonal is not None and cfg.size != "scale":
        return _draw_file_size(cfg, shape, reach_top, rng)
    s_lo, s_hi = cfg.scale_range(category)
    if cfg.size in ("scale", "file"):
        return float(rng.uniform(s_lo, s_hi)), _draw(cfg.height, rng), 0.0
    bounds = shape.bounds()
    unit_height = float(bounds[1][2] - bounds[0][2])
    top = _draw(cfg.reach, rng) * reach_top
    if category in cfg.stands:
        scale = _draw((s_lo, s_hi), rng)
        return scale, _draw(cfg.height, rng), round(max(0.0, top - scale * unit_height), 4)
    h_lo, h_hi = cfg.height_range(category)
    scale = min(max(min(max(top, h_lo), h_hi) / unit_height, s_lo), s_hi)
    return scale, _draw(cfg.height, rng), 0.0


def _draw_file_size(cfg, shape, reach_top: float, rng: np.random.Generator) -> tuple[float, float, float]:
    """(scale, z stretch, stand height) of an outside folder's shape (``size: reach`` or ``file``).

    ``file``: the size the file gives it. ``reach``: like a procedural shape, its top is drawn at
    ``reach`` x ``reach_top``; the shape is scaled uniformly so that its top lands there, clipped to
    its declared height range (``DirectorySource.sizing``), not to a scale range: a file's units say
    nothing about how large the object is meant to be. A tabletop object (``stands``) keeps its own
    height (the file's, clipped to the range) and stands on a box making up the rest.
    """
    if cfg.size == "file":
        return float(shape.file_diagonal), _draw(cfg.height, rng), 0.0
    bounds = shape.bounds()
    unit_height = float(bounds[1][2] - bounds[0][2])
    top = _draw(cfg.reach, rng) * reach_top
    sizing = cfg.source.sizing(shape.source)
    lo, hi = sizing.height_m or (0.0, float("inf"))
    if sizing.stands:
        own = min(max(float(shape.file_diagonal) * unit_height, lo), hi)
        return own / unit_height, _draw(cfg.height, rng), round(max(0.0, top - own), 4)
    return min(max(top, lo), hi) / unit_height, _draw(cfg.height, rng), 0.0


def draw_joint_positions(model, scenario: Scenario, rng: np.random.Generator) -> dict[str, float]:
    """Initial joint positions of the target's movable joints (docs/PROTOCOL.md section 2)."""
    init = scenario.target.joint_init
    out: dict[str, float] = {}
    for name in sorted(model.joints):
        joint = model.joints[name]
        if joint.type not in ("revolute", "prismatic", "continuous"):
            continue
        lo, hi = float(joint.lower), float(joint.upper)
        if not (np.isfinite(lo) and np.isfinite(hi)):  # a continuous joint (a knob, a screw lid)
            lo, hi = 0.0, 2.0 * np.pi
        u, v, w = rng.random(3)
        if u < init.random_fraction:
            value = lo + w * (hi - lo)
        elif v < init.nearly_closed_fraction:
            value = lo + w * init.nearly_closed_extent * (hi - lo)
        else:
            value = lo
        out[name] = float(value)
    return out


def draft_scene(scenario: Scenario, index: int, draft: int = 0) -> SceneSpec:
    """Draw draft ``draft`` of scene ``index``; raises :class:`DraftDiscarded` if it cannot be completed."""
    seed = scenario.seed
    t_rng = seeding.rng(seed, "target", index, draft)
    cfg = scenario.target
    category = cfg.categories[int(t_rng.integers(len(cfg.categories)))]
    folder = None
    if cfg.folders:
        # An outside folder: cycled scene by scene (scaled by target.scale); its category is its own.
        k = (index + draft) % len(cfg.folders)
        folder, shape_id = str(cfg.folders[k]), -1
        category = library.target_model("", -1, folder).category or "custom"
    elif cfg.shape_ids:
        shape_id = int(cfg.shape_ids[(index + draft) % len(cfg.shape_ids)])
    else:
        from harness.assets.targets import target_shape_ids

        ids = target_shape_ids(category, cfg.split)
        shape_id = int(ids[int(t_rng.integers(len(ids)))])
    lo_s, hi_s = cfg.scale
    # Quantised to 0.05 so a scale range makes a handful of cached target folders, not one per scene.
    scale = round(round(float(t_rng.uniform(lo_s, hi_s)) / 0.05) * 0.05, 3) if hi_s > lo_s else float(lo_s)
    model = library.target_model(category, shape_id, folder, scale)
    joints = draw_joint_positions(model, scenario, seeding.rng(seed, "joints", index, draft))
    lo, hi = np.asarray(model.bounds, dtype=float)
    min_x = float(lo[0])
    half_width = float(hi[1] - lo[1]) / 2.0
    y_mid = float(hi[1] + lo[1]) / 2.0

    occ_rng = seeding.rng(seed, "occluders", index, draft)
    cmin, cmax = scenario.occluders.count_range()
    if scenario.occluders.exact_count:
        # Drawn once per scene, not per draft: a redrawn draft keeps its count, so every count in the
        # range is equally likely however often large counts fail to fit.
        count = int(seeding.rng(seed, "occluder_count", index).integers(cmin, cmax + 1))
    else:
        count = int(occ_rng.integers(cmin, cmax + 1))
    occluders, discarded = _place_occluders(
        scenario,
        occ_rng,
        count,
        min_x=min_x,
        half_width=half_width,
        y_mid=y_mid,
        reach_top=model.movable_top(),
    )
    need = count if scenario.occluders.exact_count else cmin
    if len(occluders) < need:
        raise DraftDiscarded("occluder_placement_failed", f"placed {len(occluders)} of {need}")
    boxes = [occluder_box(o) for o in occluders]
    robots = _place_robots(
        scenario,
        seeding.rng(seed, "robot", index, draft),
        boxes,
        min_x=min_x,
        half_width=half_width,
        y_mid=y_mid,
    )
    return SceneSpec(
        scenario=scenario.name,
        scenario_version=scenario.version,
        seed=seed,
        index=index,
        draft=draft,
        target=TargetPlacement(
            category=category, shape_id=shape_id, joint_positions=joints, scale=scale, folder=folder
        ),
        occluders=occluders,
        robots=robots,
        camera=camera_spec(scenario, (lo + hi) / 2.0, seeding.rng(seed, "camera", index, draft)),
        discarded=discarded,
    )


def _place_occluders(
    scenario: Scenario,
    rng: np.random.Generator,
    count: int,
    *,
    min_x: float,
    half_width: float,
    y_mid: float,
    reach_top: float,
) -> tuple[list[OccluderPlacement], list[dict]]:
    cfg = scenario.occluders
    source = "procedural" if cfg.source == "procedural" else str(cfg.source.directory)
    candidates = library.occluder_candidates(source=source, categories=cfg.category_list(), split=cfg.split)
    placed: list[OccluderPlacement] = []
    boxes: list[Box2D] = []
    discarded: list[dict] = []
    for slot in range(count):
        category, shape_id = pick_occluder(candidates, cfg.pick, rng)
        try:
            shape = library.occluder_shape(category, shape_id, source)
        except ShapeUnusable as err:  # a folder shape CoACD could not split in time: skipped
            discarded.append(
                {
                    "what": "occluder",
                    "slot": slot,
                    "category": category,
                    "shape_id": int(shape_id),
                    "reason": "shape_unusable",
                    "detail": str(err),
                }
            )
            continue
        verts = np.concatenate([p.vertices for p in shape.parts])
        scale, height, stand = draw_size(cfg, category, shape, reach_top, rng)
        for _ in range(cfg.placement_retries):
            yaw = math.radians(float(rng.uniform(*cfg.yaw_deg)))
            x0, x1, y0, y1 = footprint(verts * scale, yaw)
            half_depth = (x1 - x0) / 2.0
            # Released code: centre x in [1.01, 1.1] x (min_x - half depth), i.e. just in front.
            cx = float(rng.uniform(*cfg.band)) * (min_x - half_depth)
            cy = y_mid + float(rng.uniform(-1.0, 1.0)) * cfg.lateral * half_width
            placement, box = _placed(
                category,
                shape_id,
                scale,
                yaw,
                source,
                (x0, x1, y0, y1),
                cx,
                cy,
                height,
                shape.origin_summary(),
                stand,
            )
            if any(box.overlaps(b) for b in boxes):
                continue
            boxes.append(box)
            placed.append(placement)
            break
        else:
            discarded.append(
                {
                    "what": "occluder",
                    "slot": slot,
                    "category": category,
                    "shape_id": int(shape_id),
                    "reason": "no_room",
                }
            )
    return placed, discarded


def _place_robots(
    scenario: Scenario,
    rng: np.random.Generator,
    boxes: list[Box2D],
    *,
    min_x: float,
    half_width: float,
    y_mid: float,
) -> list[list[float]]:
    cfg = scenario.robot
    if cfg.positions is not None:
        for x, y in cfg.positions:
            if any(b.contains(x, y, ROBOT_BASE_RADIUS) for b in boxes):
                raise DraftDiscarded("robot_in_occluder", f"explicit robot position ({x}, {y})")
        return [[float(x), float(y), 0.0] for x, y in cfg.positions]
    robots = []
    for _ in range(cfg.per_scene):
        position = draw_robot_position(scenario, rng, boxes, min_x=min_x, half_width=half_width, y_mid=y_mid)
        if position is None:
            raise DraftDiscarded("robot_placement_failed", f"{cfg.redraw_retries} draws inside occluders")
        robots.append(position)
    return robots


def draw_robot_position(
    scenario: Scenario,
    rng: np.random.Generator,
    boxes: list[Box2D],
    *,
    min_x: float,
    half_width: float,
    y_mid: float,
) -> list[float] | None:
    """A robot base position in the scenario's ranges outside every occluder box (None after the retries).

    x is ``x_range`` x the target's front (min x), plus ``standoff`` metres further out.
    """
    cfg = scenario.robot
    for _ in range(cfg.redraw_retries):
        x = float(rng.uniform(*cfg.x_range)) * min_x - float(rng.uniform(*cfg.standoff))
        y = y_mid + float(rng.uniform(*cfg.y_range)) * half_width
        if not any(b.contains(x, y, ROBOT_BASE_RADIUS) for b in boxes):
            return [x, y, 0.0]
    return None


def target_frame(spec: SceneSpec) -> tuple[float, float, float]:
    """(min x, half width, y centre) of the spec's target in its closed state."""
    model = library.target_model(
        spec.target.category, spec.target.shape_id, spec.target.folder, spec.target.scale
    )
    lo, hi = np.asarray(model.bounds, dtype=float)
    return float(lo[0]), float(hi[1] - lo[1]) / 2.0, float(hi[1] + lo[1]) / 2.0


def add_uninfluential_occluder(
    spec: SceneSpec, scenario: Scenario, rng: np.random.Generator
) -> SceneSpec | None:
    """A copy of ``spec`` with one more occluder standing where it cannot matter (the positive pair).

    Released code: beside the target, outside its y-extent, x in ``collection.positive_band`` x
    (target min x - occluder half depth). The occluder must not overlap the others nor stand on a
    robot position. Returns None when no place is found within ``placement_retries`` tries.
    """
    import copy

    cfg = scenario.occluders
    min_x, half_width, y_mid = target_frame(spec)
    source = "procedural" if cfg.source == "procedural" else str(cfg.source.directory)
    candidates = library.occluder_candidates(source=source, categories=cfg.category_list(), split=cfg.split)
    boxes = [occluder_box(o) for o in spec.occluders]
    model = library.target_model(
        spec.target.category, spec.target.shape_id, spec.target.folder, spec.target.scale
    )
    reach_top = model.movable_top()
    for _ in range(cfg.placement_retries):
        category, shape_id = pick_occluder(candidates, cfg.pick, rng)
        try:
            shape = library.occluder_shape(category, shape_id, source)
        except ShapeUnusable:  # a folder shape CoACD could not split in time: another try
            continue
        scale, height, stand = draw_size(cfg, category, shape, reach_top, rng)
        yaw = math.radians(float(rng.uniform(*cfg.yaw_deg)))
        x0, x1, y0, y1 = footprint(np.concatenate([p.vertices for p in shape.parts]) * scale, yaw)
        cx = float(rng.uniform(*scenario.collection.positive_band)) * (min_x - (x1 - x0) / 2.0)
        side = 1.0 if rng.random() < 0.5 else -1.0
        cy = y_mid + side * (half_width + (y1 - y0) / 2.0 + float(rng.uniform(0.0, 0.3)))
        placement, box = _placed(
            category,
            shape_id,
            scale,
            yaw,
            source,
            (x0, x1, y0, y1),
            cx,
            cy,
            height,
            shape.origin_summary(),
            stand,
        )
        if any(box.overlaps(b) for b in boxes):
            continue
        if any(box.contains(x, y, ROBOT_BASE_RADIUS) for x, y, _ in spec.robots):
            continue
        out = copy.deepcopy(spec)
        out.occluders.append(placement)
        out.settled = False
        return out
    return None
