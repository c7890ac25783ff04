"""Procedural articulated targets (cabinets and tables), written as PartNet-Mobility-style folders.

Every target is a pure function of ``(category, shape_id)``: the pair seeds a numpy generator
(``SeedSequence([crc32(category), shape_id])``), which draws the dimensions, the layout of doors
and drawers, and the handles. :func:`generate_target` writes the result in the layout of a
PartNet-Mobility model, so the loaders that read real PartNet-Mobility folders read ours too::

    <category>_<shape_id:03d>/
        mobility.urdf        base -> link_0 (the static body), link_1.. (doors, drawers)
        textured_objs/*.obj  one convex, watertight piece per file, in the object frame
        semantics.txt        ``link_0 heavy furniture_body``, ``link_1 hinge door``, ...
        meta.json            category, split, generator version, bounds, per-link facts

The frame: metres, z up, the object standing on z = 0, its closed-state bounding box (handles
included) centred at the origin in xy, its front facing -x (the camera and the robot stand on the
-x side). Doors turn about a vertical edge of their opening (or, for a flip-down door, about its
bottom edge) and open towards -x; drawers slide along -x. Every child link's origin lies on its
joint (the hinge axis, or the drawer front's centre) so that joint value 0 is the closed state and
the joint's range is ``[0, upper]``. ``left`` / ``right`` hinge sides are as seen by a viewer in
front of the object (looking along +x): left is +y.

Fronts are inset in their openings with a few millimetres of clearance, and the generator sweeps
every joint over its range checking for contact with the body and the other (closed) parts, so a
closed part never starts in collision and an opening part never enters the body.

The package: :mod:`~harness.assets.targets.catalog` (ids, splits, names),
:mod:`~harness.assets.targets.parts` (pieces, parts, handles, the collision sweep),
:mod:`~harness.assets.targets.furniture` (cabinets and tables) and
:mod:`~harness.assets.targets.folder` (the folder on disk); this module builds and caches them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from harness.assets.targets.catalog import (
    GENERATOR_VERSION,
    SPLIT_COUNTS,
    TARGET_CATEGORIES,
    TARGET_SPLITS,
    _check_category,
    _check_shape_id,
    num_target_shapes,
    target_name,
    target_rng,
    target_shape_ids,
    target_split_of,
)
from harness.assets.targets.folder import _folder_version, write_target
from harness.assets.targets.furniture import _MAKERS
from harness.assets.targets.parts import (
    FLIP_DOOR_FRICTION,
    HANDLE_DENSITY,
    JOINT_DAMPING,
    WOOD_DENSITY,
    Part,
    Piece,
    TargetSpec,
    _clamp_ranges,
    parts_collide,
)
from harness.io import replacing_dir

__all__ = [
    "FLIP_DOOR_FRICTION",
    "GENERATOR_VERSION",
    "HANDLE_DENSITY",
    "JOINT_DAMPING",
    "WOOD_DENSITY",
    "SPLIT_COUNTS",
    "TARGET_CATEGORIES",
    "TARGET_SPLITS",
    "Part",
    "Piece",
    "TargetSpec",
    "build_target",
    "default_cache_root",
    "generate_target",
    "num_target_shapes",
    "parts_collide",
    "target_folder",
    "target_name",
    "target_rng",
    "target_shape_ids",
    "target_split_of",
    "write_target",
]


# --------------------------------------------------------------------------------------------
# generation


def build_target(category: str, shape_id: int, scale: float = 1.0) -> TargetSpec:
    """Generate target ``shape_id`` of ``category`` in memory (no files): deterministic.

    ``scale`` multiplies every length (pieces, joint origins, drawer travel; hinge ranges are
    angles and stay): the same furniture, bigger or smaller, about its bottom centre.
    """
    if not scale > 0:
        raise ValueError(f"target scale must be > 0, got {scale}")
    category = _check_category(category)
    shape_id = _check_shape_id(category, shape_id)
    rng = target_rng(category, shape_id)
    parts, layout, dims = _MAKERS[category](rng)
    spec = TargetSpec(category=category, shape_id=shape_id, parts=parts, layout=layout, dims=dims)
    lo, hi = spec.bounds()
    shift = np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    move = trimesh.transformations.translation_matrix(shift)
    for part in parts:
        if part.movable:  # the body's link frame stays the object frame
            part.anchor = part.anchor + shift
        for p in part.pieces:
            p.mesh.apply_transform(move)
    _clamp_ranges(parts)
    if scale != 1.0:
        for part in parts:
            part.anchor = part.anchor * scale
            for p in part.pieces:
                p.mesh.apply_scale(scale)
            if part.joint_type == "prismatic":
                part.lower, part.upper = part.lower * scale, part.upper * scale
        spec.dims = {k: v * scale for k, v in spec.dims.items()}
        spec.scale = scale
    return spec


def generate_target(category: str, shape_id: int, out_dir: Path, scale: float = 1.0) -> Path:
    """Write target ``shape_id`` of ``category`` to ``out_dir/<category>_<shape_id:03d>/`` and return it
    (``..._x<scale>/`` for a scaled copy).

    An existing folder of the same generator version is returned as is. The folder is written
    into a temporary sibling and renamed into place, so concurrent or interrupted calls never
    leave a half-written folder behind.
    """
    name = target_name(category, shape_id, scale)
    out_dir = Path(out_dir)
    final = out_dir / name
    if _folder_version(final) == GENERATOR_VERSION:
        return final
    spec = build_target(category, shape_id, scale)
    with replacing_dir(final, complete=lambda p: _folder_version(p) == GENERATOR_VERSION) as tmp:
        write_target(spec, tmp)
    return final


def default_cache_root() -> Path:
    """``<asset cache root>/targets`` (:func:`harness.assets.cache.cache_root`)."""
    from harness.assets.cache import cache_root

    return cache_root() / "targets"


def target_folder(
    category: str, shape_id: int, cache_root: Path | None = None, *, scale: float = 1.0
) -> Path:
    """The folder of a target in the cache (``cache_root``, default :func:`default_cache_root`), made on
    demand (scaled by ``scale``)."""
    root = Path(cache_root) if cache_root is not None else default_cache_root()
    return generate_target(category, shape_id, root, scale)
