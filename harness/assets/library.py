"""One door to every asset a scene needs: targets and occluders by id, procedural or from disk.

The world code asks this module, never the generators directly, so a user folder (a real
PartNet-Mobility object, a directory of meshes) and a procedural shape are the same to it.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numpy as np
import trimesh

from harness.assets.types import OccluderShape


@functools.lru_cache(maxsize=256)
def target_model(category: str, shape_id: int, folder: str | None = None, scale: float = 1.0):
    """The :class:`~harness.assets.loaders.TargetModel` of a procedural id (scaled) or a user folder."""
    from harness.assets.loaders import load_target_folder
    from harness.assets.targets import target_folder

    if folder and scale != 1.0:
        raise ValueError(
            f"{folder}: a user target folder cannot be scaled (scale {scale}); set target.scale 1"
        )
    if not folder:
        return load_target_folder(target_folder(category, shape_id, scale=scale))
    model = load_target_folder(Path(folder))
    # An outside object's frame may be centred on it (PartNet-Mobility's is): stand it on the ground.
    lift = -float(model.bounds[0][2])
    model.base_height = lift
    model.bounds = model.bounds + np.array([0.0, 0.0, lift])
    return model


@functools.lru_cache(maxsize=16)
def _directory_index(directory: str) -> dict[tuple[str, int], Path]:
    """A mesh folder's usable shapes by (category, per-category id); an unusable folder raises.

    Indexing reads every file (to list the unusable ones, once, on stderr) but decomposes none:
    a shape is decomposed when a scene first draws it (:func:`_directory_shape`).
    """
    import sys

    from harness.assets.occluders import index_mesh_directory
    from harness.errors import HarnessError

    skipped: list[str] = []
    try:
        index = index_mesh_directory(Path(directory), skipped=skipped)
    except (OSError, ValueError) as err:
        raise HarnessError(
            f"occluders.source.directory {directory}: {err}; fix or remove the files, or point the "
            "scenario at another folder"
        ) from None
    if skipped:
        print(f"warning: {directory}: skipped {len(skipped)} unusable file(s):", file=sys.stderr)
        for line in skipped:
            print(f"  {line}", file=sys.stderr)
    return {(category, shape_id): src for category, shape_id, src in index}


@functools.lru_cache(maxsize=256)
def _directory_shape(directory: str, category: str, shape_id: int) -> OccluderShape:
    from harness.assets.occluders import load_mesh_shape

    return load_mesh_shape(_directory_index(directory)[(category, shape_id)], category, shape_id)


def occluder_candidates(*, source: str, categories: list[str], split: str) -> list[tuple[str, int]]:
    """Every (category, shape_id) a scene may draw, in a fixed order.

    For a mesh directory the category is the folder that holds the mesh and the shape id its
    index within that category, in path order (scenario categories do not filter it).
    """
    if source != "procedural":
        return list(_directory_index(source))
    from harness.assets.occluders import shape_ids

    return [(c, i) for c in categories for i in shape_ids(c, split)]


def occluder_shape(category: str, shape_id: int, source: str = "procedural") -> OccluderShape:
    """The normalised occluder shape of a placement (a mesh folder's is decomposed on first use)."""
    if source != "procedural":
        index = _directory_index(source)
        if (category, shape_id) not in index:
            from harness.errors import HarnessError

            raise HarnessError(
                f"{source}: no occluder {category}#{shape_id} in the mesh folder (it has "
                f"{len(index)} shapes); the folder changed since the scene was drawn: draw it again"
            )
        return _directory_shape(source, category, shape_id)
    from harness.assets.occluders import occluder_shape as procedural

    return procedural(category, shape_id)


def cache_root() -> Path:
    """Root of the on-disk asset cache (``$ENVAWARE_CACHE`` or ``~/.cache/envaware``)."""
    import os

    return Path(os.environ.get("ENVAWARE_CACHE", Path.home() / ".cache" / "envaware"))


def occluder_part_files(shape: OccluderShape) -> list[Path]:
    """The shape's convex parts as OBJ files (SAPIEN builds convex shapes from files), cached.

    Files are keyed by a hash of the vertices, so a changed generator never reuses stale parts.
    """
    digest = hashlib.sha1()
    for part in shape.parts:
        digest.update(np.ascontiguousarray(part.vertices, dtype=np.float64).tobytes())
    folder = cache_root() / "occluder_parts" / f"{shape.category}_{shape.shape_id}_{digest.hexdigest()[:12]}"
    files = [folder / f"part_{k:03d}.obj" for k in range(len(shape.parts))]
    if all(f.exists() for f in files):
        return files
    folder.mkdir(parents=True, exist_ok=True)
    for part, path in zip(shape.parts, files, strict=True):
        tmp = path.with_suffix(".tmp")
        tmp.write_text(trimesh.exchange.obj.export_obj(part, include_normals=False, include_texture=False))
        tmp.replace(path)
    return files
