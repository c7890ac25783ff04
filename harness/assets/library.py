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

from harness.assets.cache import cache_root
from harness.assets.types import OccluderShape
from harness.io import replacing, replacing_dir


@functools.lru_cache(maxsize=256)
def target_model(category: str, shape_id: int, folder: str | None = None, scale: float = 1.0):
    """The :class:`~harness.assets.loaders.TargetModel` of a procedural id (scaled) or a user folder."""
    from harness.assets.loaders import load_target_folder
    from harness.assets.targets import target_folder

    if not folder:
        return load_target_folder(target_folder(category, shape_id, scale=scale))
    model = load_target_folder(Path(folder) if scale == 1.0 else scaled_folder(Path(folder), scale))
    # An outside object's frame may be centred on it (PartNet-Mobility's is): stand it on the ground.
    lift = -float(model.bounds[0][2])
    model.base_height = lift
    model.bounds = model.bounds + np.array([0.0, 0.0, lift])
    return model


def scaled_folder(folder: Path, scale: float) -> Path:
    """A copy of an outside target folder scaled uniformly by ``scale`` (cached, made once).

    Everything with a length is multiplied: joint and element origins, mesh ``scale`` attributes,
    primitive sizes and prismatic limits (revolute limits are angles and stay). The meshes are not
    copied: the scaled URDF names the originals by absolute path. The copy lives in the asset
    cache, keyed by the folder's URDF bytes and the scale; the user's folder is never written.
    """
    import shutil
    import xml.etree.ElementTree as ET

    from harness.assets.loaders import _find_urdf, _resolve_mesh

    urdf = _find_urdf(folder)
    text = urdf.read_bytes()
    key = hashlib.sha1(text + repr(float(scale)).encode()).hexdigest()[:12]
    out = cache_root() / "scaled_targets" / f"{folder.name}_x{scale:g}_{key}"
    if (out / urdf.name).is_file():
        return out
    root = ET.fromstring(text)

    def times(value: str | None) -> str | None:
        if value is None:
            return None
        return " ".join(repr(float(v) * scale) for v in value.split())

    for origin in root.iter("origin"):
        origin.set("xyz", times(origin.get("xyz", "0 0 0")))
    for mesh in root.iter("mesh"):
        mesh.set("filename", str(_resolve_mesh(mesh.get("filename", ""), urdf).resolve()))
        mesh.set("scale", times(mesh.get("scale", "1 1 1")))
    for box in root.iter("box"):
        box.set("size", times(box.get("size")))
    for tag in ("cylinder", "sphere", "capsule"):
        for prim in root.iter(tag):
            for attr in ("radius", "length"):
                if prim.get(attr) is not None:
                    prim.set(attr, times(prim.get(attr)))
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if joint.get("type") == "prismatic" and limit is not None:
            for attr in ("lower", "upper"):
                if limit.get(attr) is not None:
                    limit.set(attr, times(limit.get(attr)))
    with replacing_dir(out, complete=lambda p: (p / urdf.name).is_file()) as tmp:
        for extra in ("meta.json", "semantics.txt", "result.json", "mobility_v2.json"):
            if (urdf.parent / extra).is_file():  # an MJCF file's converted folder, else the folder
                shutil.copy2(urdf.parent / extra, tmp / extra)
        (tmp / urdf.name).write_bytes(ET.tostring(root, encoding="utf-8", xml_declaration=True))
    return out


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
    """The normalised occluder shape of a placement, at most ``coarsen.MAX_PIECES`` convex pieces.

    A mesh folder's shape is decomposed on first use; every shape with more pieces is merged down
    (:func:`harness.assets.coarsen.merge_pieces`, cached on disk), and the camera, the physics and
    the planner all use the merged pieces.
    """
    import dataclasses

    fine = fine_occluder_shape(category, shape_id, source)
    parts = [
        trimesh.Trimesh(vertices=v.copy(), faces=f.copy(), process=False) for v, f in _coarse_parts(fine)
    ]
    return dataclasses.replace(fine, parts=parts)


def _coarse_parts(shape: OccluderShape) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    from harness.assets.coarsen import MAX_PIECES, merge_pieces

    digest = hashlib.sha1(repr(MAX_PIECES).encode())
    for part in shape.parts:
        digest.update(np.ascontiguousarray(part.vertices, dtype=np.float64).tobytes())
    key = digest.hexdigest()[:16]
    if key in _COARSE:
        return _COARSE[key]
    path = cache_root() / "coarse_occluders" / f"{shape.category}_{shape.shape_id}_{key}.npz"
    out = None
    if path.is_file():
        try:
            with np.load(path) as data:
                n = int(data["n"])
                out = tuple((data[f"v{k}"], data[f"f{k}"]) for k in range(n))
        except (OSError, ValueError, KeyError):  # a torn or foreign file: made again below
            out = None
    if out is None:
        merged = merge_pieces(shape.parts, MAX_PIECES)
        out = tuple((np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)) for m in merged)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {"n": np.array(len(out))}
        for k, (v, f) in enumerate(out):
            arrays[f"v{k}"], arrays[f"f{k}"] = v, f
        with replacing(path, ".npz") as tmp:
            np.savez(tmp, **arrays)
    _COARSE[key] = out
    return out


_COARSE: dict[str, tuple[tuple[np.ndarray, np.ndarray], ...]] = {}
"""Merged pieces by the digest of the fine ones (this process's copy of the disk cache)."""


def fine_occluder_shape(category: str, shape_id: int, source: str = "procedural") -> OccluderShape:
    """The occluder shape with every convex piece its generator or file gives (before merging)."""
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
        with replacing(path) as tmp:
            tmp.write_text(
                trimesh.exchange.obj.export_obj(part, include_normals=False, include_texture=False)
            )
    return files
