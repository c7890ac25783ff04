"""The occluder library: 12 procedural categories (docs/PROTOCOL.md section 2) and a loader of mesh folders.

Built-in shapes are generated on demand from ``(category, shape_id)``: the id seeds the category's
generator, so a shape never changes between runs or machines. Every shape comes back in the
normalised frame of :class:`~harness.assets.types.OccluderShape` (stands on z = 0, xy bounding-box
centre at the origin, bounding-box diagonal 1) as a list of convex, watertight parts.
"""

from __future__ import annotations

import difflib
import functools
import hashlib
import importlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from harness.assets.types import OccluderShape
from harness.io import write_atomic

SPLITS: tuple[str, ...] = ("train", "test", "novel")
"""Split names: train categories have ``train`` and ``test`` shapes, novel ones only ``novel``."""


@dataclass(frozen=True)
class CategoryInfo:
    """One occluder category of the library table."""

    name: str
    """Category name in snake_case (``trash_can``)."""
    module: str
    """Dotted name of the generator module (imported on first use)."""
    counts: dict[str, int]
    """Number of shapes per split (``train`` / ``test``, or ``novel``)."""
    novel: bool
    """Whether the category is held out of training (its shapes are in split ``novel``)."""

    def __hash__(self) -> int:
        return hash(self.name)

    @property
    def total(self) -> int:
        """Number of shapes over all splits."""
        return sum(self.counts.values())


def _info(name: str, train: int = 0, test: int = 0, novel: int = 0) -> CategoryInfo:
    counts = {"novel": novel} if novel else {"train": train, "test": test}
    return CategoryInfo(name=name, module=f"{__name__}.{name}", counts=counts, novel=bool(novel))


CATEGORIES: dict[str, CategoryInfo] = {
    info.name: info
    for info in (
        _info("basket", train=77, test=31),
        _info("bottle", train=16, test=4),
        _info("bowl", train=128, test=44),
        _info("box", train=17, test=5),
        _info("bucket", train=27, test=9),
        _info("chair", train=61, test=20),
        _info("pot", train=16, test=5),
        _info("trash_can", train=25, test=10),
        _info("dispenser", novel=9),
        _info("jar", novel=528),
        _info("kettle", novel=26),
        _info("folding_chair", novel=26),
    )
}
"""The library table: shape counts per category and split, as in docs/PROTOCOL.md section 2."""

TRAIN_CATEGORIES: tuple[str, ...] = tuple(n for n, c in CATEGORIES.items() if not c.novel)
"""The 8 categories with train / test shapes."""
NOVEL_CATEGORIES: tuple[str, ...] = tuple(n for n, c in CATEGORIES.items() if c.novel)
"""The 4 categories never seen in training."""


def _category(name: str) -> CategoryInfo:
    try:
        return CATEGORIES[name]
    except (KeyError, TypeError):
        close = difflib.get_close_matches(str(name), list(CATEGORIES), n=3)
        hint = f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
        raise ValueError(
            f"unknown occluder category {name!r}{hint}; allowed: {', '.join(CATEGORIES)}"
        ) from None


def shape_ids(category: str, split: str) -> range:
    """The shape ids of ``category`` in ``split`` (train ids first, then test ids; novel from 0)."""
    info = _category(category)
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; allowed: {', '.join(SPLITS)}")
    if split not in info.counts:
        have = ", ".join(info.counts)
        raise ValueError(f"category {category!r} has no {split!r} split (it has: {have})")
    start = 0
    for name, count in info.counts.items():
        if name == split:
            return range(start, start + count)
        start += count
    raise AssertionError("unreachable")


def split_of(category: str, shape_id: int) -> str:
    """The split that holds shape ``shape_id`` of ``category``."""
    info = _category(category)
    _check_id(info, shape_id)
    start = 0
    for name, count in info.counts.items():
        if shape_id < start + count:
            return name
        start += count
    raise AssertionError("unreachable")


def _check_id(info: CategoryInfo, shape_id: int) -> None:
    if isinstance(shape_id, bool) or not isinstance(shape_id, int | np.integer):
        raise ValueError(f"shape_id must be an integer, got {shape_id!r}")
    if not 0 <= shape_id < info.total:
        raise ValueError(
            f"shape_id {shape_id} out of range for category {info.name!r}: valid ids are 0..{info.total - 1}"
        )


def category_seed(category: str) -> int:
    """The stable integer that, with a shape id, seeds a category's generator (CRC-32 of the name)."""
    return zlib.crc32(category.encode("utf-8"))


def generator(category: str) -> Callable[[np.random.Generator], list[trimesh.Trimesh]]:
    """The ``generate(rng)`` function of a category's module (imported lazily)."""
    return importlib.import_module(_category(category).module).generate


def normalise_parts(parts: list[trimesh.Trimesh]) -> list[trimesh.Trimesh]:
    """New parts moved and uniformly scaled into the normalised frame.

    The frame: the bounding box of all parts has its xy centre at the origin and its bottom at
    z = 0, and its diagonal is 1.
    """
    if not parts:
        raise ValueError("a shape needs at least one part")
    lo = np.min([p.bounds[0] for p in parts], axis=0)
    hi = np.max([p.bounds[1] for p in parts], axis=0)
    diagonal = float(np.linalg.norm(hi - lo))
    if not np.isfinite(diagonal) or diagonal <= 0:
        raise ValueError("a shape with an empty or infinite bounding box cannot be normalised")
    shift = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]])
    out = []
    for p in parts:
        v = (np.asarray(p.vertices, dtype=float) - shift) / diagonal
        out.append(trimesh.Trimesh(vertices=v, faces=np.asarray(p.faces).copy(), process=False))
    # Pin the invariants exactly (the division can leave the bottom at -1e-17).
    lo = np.min([p.vertices.min(axis=0) for p in out], axis=0)
    for p in out:
        p.vertices[:, 2] -= lo[2]
    return out


@functools.lru_cache(maxsize=2048)
def _built(category: str, shape_id: int) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """Cached normalised parts as read-only (vertices, faces) arrays."""
    rng = np.random.default_rng(np.random.SeedSequence([category_seed(category), shape_id]))
    parts = normalise_parts(generator(category)(rng))
    out = []
    for p in parts:
        v = np.array(p.vertices, dtype=np.float64)
        f = np.array(p.faces, dtype=np.int64)
        v.flags.writeable = False
        f.flags.writeable = False
        out.append((v, f))
    return tuple(out)


def occluder_shape(category: str, shape_id: int) -> OccluderShape:
    """Built-in shape ``shape_id`` of ``category`` in the normalised frame (deterministic).

    Generation is cached; every call returns fresh part meshes, so a caller may move or scale them
    in place without changing the cache.
    """
    info = _category(category)
    _check_id(info, shape_id)
    parts = [
        trimesh.Trimesh(vertices=v.copy(), faces=f.copy(), process=False)
        for v, f in _built(info.name, int(shape_id))
    ]
    return OccluderShape(category=info.name, shape_id=int(shape_id), parts=parts)


def occluder_shapes(split: str, categories: tuple[str, ...] | None = None) -> list[OccluderShape]:
    """All built-in shapes of ``split`` (optionally of some categories), in table order."""
    names = categories if categories is not None else tuple(CATEGORIES)
    out = []
    for name in names:
        info = _category(name)
        if split in info.counts:
            out.extend(occluder_shape(name, i) for i in shape_ids(name, split))
    return out


# ----------------------------------------------------------------------------------------------
# User-supplied mesh folders
# ----------------------------------------------------------------------------------------------

MESH_EXTENSIONS: tuple[str, ...] = (".obj", ".stl", ".ply", ".glb")
"""Mesh file types loaded by :func:`load_mesh_directory` (besides ``.urdf``)."""
CACHE_DIRNAME = ".envaware_cache"
"""A cache folder name that older versions wrote inside mesh folders; its files are never sources."""
COACD_PARAMS: dict[str, float | int | str] = {
    "threshold": 0.08,
    "max_convex_hull": 32,
    "preprocess_mode": "auto",
    "resolution": 2000,
    "mcts_iterations": 100,
    "seed": 0,
}
"""CoACD settings for user meshes (part of the cache key)."""
_CACHE_VERSION = "occluder-coacd-v2"  # v2: per piece, in the source frame


def mesh_directory_files(path: str | os.PathLike[str]) -> list[Path]:
    """The occluder sources of a mesh folder, cheaply (no mesh is read): URDFs and standalone meshes.

    Files with the extensions in :data:`MESH_EXTENSIONS` and ``.urdf`` files are found recursively
    (sorted by path). A mesh that any URDF of the folder names, as collision *or* visual geometry,
    belongs to that URDF and is not a source of its own.
    """
    root = Path(path)
    if not root.is_dir():
        raise FileNotFoundError(f"occluder mesh folder {str(root)!r} does not exist or is not a folder")
    wanted = set(MESH_EXTENSIONS) | {".urdf"}
    files = sorted(
        p
        for p in root.rglob("*")
        if p.is_file() and p.suffix.lower() in wanted and CACHE_DIRNAME not in p.relative_to(root).parts
    )
    claimed: set[Path] = set()
    for urdf in (p for p in files if p.suffix.lower() == ".urdf"):
        claimed.update(_urdf_mesh_files(urdf))
    return [p for p in files if p.suffix.lower() == ".urdf" or p.resolve() not in claimed]


def shape_category(root: Path, source: Path) -> str:
    """A folder shape's category: the first folder below ``root`` that holds it (``custom`` at the top)."""
    rel = source.relative_to(root).parts
    return rel[0] if len(rel) > 1 else "custom"


def check_mesh_directory(path: str | os.PathLike[str]) -> tuple[list[Path], list[str]]:
    """(usable sources, problems) of a mesh folder: every file is read, none is decomposed.

    ``problems`` has one line per unusable file, naming it and why (what ``harness validate``
    lists); the loaders skip those files.
    """
    usable, problems = [], []
    for src in mesh_directory_files(path):
        try:
            source_pieces(src)
        except ValueError as err:
            problems.append(str(err))
            continue
        usable.append(src)
    return usable, problems


def index_mesh_directory(
    path: str | os.PathLike[str], *, skipped: list[str] | None = None
) -> list[tuple[str, int, Path]]:
    """(category, shape id, source file) of every usable shape of a mesh folder, decomposing none.

    A shape's category is :func:`shape_category`, and its id its index among the usable shapes
    of that category, in path order. Unusable files are left out, their reasons appended to
    ``skipped``. Raises ``FileNotFoundError`` if ``path`` is not a folder, ``ValueError`` if it
    holds no usable file.
    """
    root = Path(path)
    if not mesh_directory_files(root):
        raise ValueError(
            f"no occluder meshes in {str(root)!r}: looked for {', '.join(MESH_EXTENSIONS + ('.urdf',))} files"
        )
    usable, problems = check_mesh_directory(root)
    if skipped is not None:
        skipped.extend(problems)
    if not usable:
        raise ValueError(f"no usable occluder mesh in {str(root)!r}: " + "; ".join(problems))
    out, per_category = [], {}
    for src in usable:
        category = shape_category(root, src)
        out.append((category, per_category.get(category, 0), src))
        per_category[category] = per_category.get(category, 0) + 1
    return out


class ShapeUnusable(ValueError):
    """A folder shape whose decomposition failed or ran past its time limit (it is skipped)."""


DECOMPOSE_TIMEOUT = float(os.environ.get("ENVAWARE_DECOMPOSE_TIMEOUT", "300"))
"""Seconds one CoACD decomposition may take before its shape is skipped (``ENVAWARE_DECOMPOSE_TIMEOUT``)."""


def source_pieces(source: Path) -> list[tuple[trimesh.Trimesh, str]]:
    """The pieces a file says its shape is made of, in its own frame, each with where it came from.

    A URDF's ``<collision>`` elements (a link without any: its ``<visual>`` ones), each placed
    by the link and element origins and scaled by ``scale``: a primitive is one piece; a mesh
    file is split into its connected parts, the convention of V-HACD output and of SAPIEN's
    multiple-convex loader. A standalone mesh file is split the same way.
    """
    src = Path(source)
    out: list[tuple[trimesh.Trimesh, str]] = []
    if src.suffix.lower() != ".urdf":
        return _components(_load_mesh_file(src), src.name)
    for g in _parse_urdf(src):
        kind = g.element
        if g.filename is not None:
            mesh = _load_mesh_file(g.filename).copy()
            mesh.apply_scale(np.asarray(g.scale))
            mesh.apply_transform(g.transform)
            out += _components(mesh, f"{kind} mesh {g.filename.name}")
            continue
        if g.primitive == "box":
            mesh = trimesh.creation.box(extents=g.size)
        elif g.primitive == "cylinder":
            mesh = trimesh.creation.cylinder(radius=g.size[0], height=g.size[1], sections=24)
        else:
            mesh = trimesh.creation.icosphere(subdivisions=2, radius=g.size[0])
        mesh.apply_transform(g.transform)
        out.append((mesh, f"{kind} {g.primitive}"))
    return out


def _components(mesh: trimesh.Trimesh, label: str) -> list[tuple[trimesh.Trimesh, str]]:
    parts = mesh.split(only_watertight=False) if mesh.body_count > 1 else [mesh]
    if len(parts) == 1:
        return [(mesh, label)]
    return [(part, f"{label} part {k + 1}/{len(parts)}") for k, part in enumerate(parts)]


def load_mesh_shape(
    source: Path,
    category: str,
    shape_id: int,
    *,
    cache_dir: str | os.PathLike[str] | None = None,
    timeout: float | None = None,
    stats: dict | None = None,
) -> OccluderShape:
    """One shape of a mesh folder, its convex pieces normalised together (decompositions cached).

    The pieces are the file's own (:func:`source_pieces`): a convex one is kept as it is (its
    hull), only a non-convex one is split by CoACD, with a time limit of ``timeout`` seconds
    (default :data:`DECOMPOSE_TIMEOUT`). Decompositions are cached as ``.npz`` files in
    ``cache_dir`` (default ``$ENVAWARE_CACHE/coacd``; never inside the user's folder), keyed by
    the piece and the CoACD settings; a failure is cached too. Raises :class:`ShapeUnusable`
    when a piece cannot be decomposed. ``stats`` (if given) gets the counts of pieces kept,
    decomposed now and read from the cache, and the seconds spent.
    """
    t0 = time.perf_counter()
    src = Path(source)
    cache = _cache_directory(cache_dir)
    limit = DECOMPOSE_TIMEOUT if timeout is None else timeout
    counts = {"kept": 0, "decomposed": 0, "cached": 0}
    parts: list[trimesh.Trimesh] = []
    origins: list[str] = []
    for piece, label in source_pieces(src):
        if _is_convex(piece):
            parts.append(trimesh.convex.convex_hull(piece.vertices))
            origins.append(f"{label} (convex, as given)")
            counts["kept"] += 1
            continue
        what = str(src) if label.startswith(src.name) else f"{src} ({label})"
        hulls, fresh = _decompose_cached(piece, cache, limit, what)
        counts["decomposed" if fresh else "cached"] += 1
        parts += hulls
        origins += [f"{label} (CoACD piece {k + 1}/{len(hulls)})" for k in range(len(hulls))]
    if stats is not None:
        stats.update(counts, seconds=time.perf_counter() - t0, pieces=len(parts))
    lo = np.min([p.bounds[0] for p in parts], axis=0)
    hi = np.max([p.bounds[1] for p in parts], axis=0)
    return OccluderShape(
        category=category,
        shape_id=shape_id,
        parts=normalise_parts(parts),
        source=str(src),
        origins=origins,
        file_diagonal=float(np.linalg.norm(hi - lo)),
    )


def _is_convex(mesh: trimesh.Trimesh) -> bool:
    """A closed convex piece (an open or flat one is not: its hull would add volume it lacks)."""
    try:
        return bool(mesh.is_watertight and mesh.is_convex)
    except Exception:  # noqa: BLE001 - degenerate geometry: let CoACD (or the failure path) decide
        return False


def load_mesh_directory(
    path: str | os.PathLike[str],
    *,
    cache_dir: str | os.PathLike[str] | None = None,
    skipped: list[str] | None = None,
) -> list[OccluderShape]:
    """Every usable shape of a mesh folder (:func:`index_mesh_directory`), each decomposed
    (:func:`load_mesh_shape`). A scene decomposes only the shapes it draws
    (:mod:`harness.assets.library`); this loads them all."""
    return [
        load_mesh_shape(src, category, shape_id, cache_dir=cache_dir)
        for category, shape_id, src in index_mesh_directory(path, skipped=skipped)
    ]


def _load_mesh_file(file: Path) -> trimesh.Trimesh:
    """One mesh file as a single mesh; ``ValueError`` naming the file if it is unusable."""
    try:
        mesh = trimesh.load(file, force="mesh")
    except Exception as err:  # trimesh raises many kinds of errors for bad files
        raise ValueError(f"cannot load occluder mesh {str(file)!r}: {type(err).__name__}: {err}") from err
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"cannot load occluder mesh {str(file)!r}: it has no triangles")
    if not np.all(np.isfinite(mesh.vertices)):
        raise ValueError(f"cannot load occluder mesh {str(file)!r}: it has non-finite vertices")
    if float(np.linalg.norm(mesh.extents)) <= 0:
        raise ValueError(f"cannot load occluder mesh {str(file)!r}: its bounding box is empty")
    return mesh


@dataclass(frozen=True)
class _UrdfGeometry:
    """One collision (or visual) geometry of a URDF, placed in the root link frame."""

    transform: np.ndarray
    element: str = "collision"
    """``collision``, or ``visual`` for a link that has no collision element."""
    filename: Path | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    primitive: str = ""
    size: tuple[float, ...] = ()


def _origin(element: ET.Element | None) -> np.ndarray:
    """The 4 x 4 transform of a URDF ``<origin xyz rpy>`` element (identity when absent)."""
    matrix = np.eye(4)
    if element is None:
        return matrix
    xyz = [float(x) for x in element.get("xyz", "0 0 0").split()]
    rpy = [float(x) for x in element.get("rpy", "0 0 0").split()]
    matrix[:3, :3] = trimesh.transformations.euler_matrix(*rpy, axes="sxyz")[:3, :3]
    matrix[:3, 3] = xyz
    return matrix


def _parse_urdf(urdf: Path) -> list[_UrdfGeometry]:
    """The geometries of every link of a URDF at the zero joint configuration.

    A link's collision geometries are used; a link without any falls back to its visual ones.
    """
    try:
        tree = ET.parse(urdf)
    except (ET.ParseError, OSError) as err:
        raise ValueError(f"cannot load occluder URDF {str(urdf)!r}: {err}") from err
    robot = tree.getroot()
    links = {link.get("name", ""): link for link in robot.iter("link")}
    parent_of: dict[str, tuple[str, np.ndarray]] = {}
    for joint in robot.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            parent_of[child.get("link", "")] = (parent.get("link", ""), _origin(joint.find("origin")))

    @functools.cache
    def link_pose(name: str) -> np.ndarray:
        if name not in parent_of:
            return np.eye(4)
        parent, joint_origin = parent_of[name]
        return link_pose(parent) @ joint_origin

    geometries = []
    for name, link in links.items():
        kind = "collision" if link.findall("collision") else "visual"
        for element in link.findall(kind):
            geom = element.find("geometry")
            if geom is None or len(geom) == 0:
                continue
            pose = link_pose(name) @ _origin(element.find("origin"))
            shape = geom[0]
            if shape.tag == "mesh":
                filename = _resolve_urdf_filename(urdf, shape.get("filename", ""))
                scale = tuple(float(s) for s in shape.get("scale", "1 1 1").split())
                if len(scale) == 1:
                    scale = scale * 3
                geometries.append(_UrdfGeometry(pose, kind, filename=filename, scale=scale))  # type: ignore[arg-type]
            elif shape.tag == "box":
                size = tuple(float(s) for s in shape.get("size", "").split())
                geometries.append(_UrdfGeometry(pose, kind, primitive="box", size=size))
            elif shape.tag == "cylinder":
                size = (float(shape.get("radius", "0")), float(shape.get("length", "0")))
                geometries.append(_UrdfGeometry(pose, kind, primitive="cylinder", size=size))
            elif shape.tag == "sphere":
                geometries.append(
                    _UrdfGeometry(pose, kind, primitive="sphere", size=(float(shape.get("radius", "0")),))
                )
            else:
                raise ValueError(
                    f"cannot load occluder URDF {str(urdf)!r}: unsupported geometry <{shape.tag}>"
                )
    if not geometries:
        raise ValueError(f"cannot load occluder URDF {str(urdf)!r}: it has no collision or visual geometry")
    return geometries


def _urdf_mesh_files(urdf: Path) -> set[Path]:
    """Every mesh file a URDF names (collision and visual), resolved; unreadable URDFs name none."""
    try:
        robot = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError):
        return set()
    out = set()
    for mesh in robot.iter("mesh"):
        try:
            out.add(_resolve_urdf_filename(urdf, mesh.get("filename", "")).resolve())
        except ValueError:
            continue
    return out


def _resolve_urdf_filename(urdf: Path, filename: str) -> Path:
    """A URDF mesh filename as a path: relative to the URDF; ``package://pkg/`` and ``file://`` stripped."""
    if not filename:
        raise ValueError(f"cannot load occluder URDF {str(urdf)!r}: a <mesh> has no filename")
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    candidates = []
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        candidates += [urdf.parent / rest.split("/", 1)[-1], urdf.parent / rest]
    else:
        candidates.append(urdf.parent / filename)
    for c in candidates:
        if c.is_file():
            return c
    raise ValueError(f"cannot load occluder URDF {str(urdf)!r}: mesh file {filename!r} not found")


def _cache_directory(cache_dir: str | os.PathLike[str] | None) -> Path:
    """The folder for decomposition caches: ``cache_dir``, else ``<asset cache root>/coacd``.

    The default lives in the user's cache directory, never in the mesh folder: a user's folder
    may be read-only, shared or under version control.
    """
    from harness.assets.cache import cache_root

    out = Path(cache_dir) if cache_dir is not None else cache_root() / "coacd"
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as err:
        raise OSError(
            f"no writable cache folder for convex decompositions at {out} ({err}); set ENVAWARE_CACHE"
        ) from err
    return out


def _cache_key(mesh: trimesh.Trimesh) -> str:
    """A hash of a piece (vertices and faces) and of the decomposition settings."""
    h = hashlib.sha256(_CACHE_VERSION.encode())
    h.update(repr(sorted(COACD_PARAMS.items())).encode())
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return h.hexdigest()[:32]


def decomposition_cached(mesh: trimesh.Trimesh, cache: Path) -> str | None:
    """``"done"`` or ``"failed"`` when ``cache`` already holds the outcome of decomposing ``mesh``."""
    key = _cache_key(mesh)
    if (cache / f"{key}.npz").is_file():
        return "done"
    if (cache / f"{key}.failed.json").is_file():
        return "failed"
    return None


def _decompose_cached(
    mesh: trimesh.Trimesh, cache: Path, limit: float, what: str
) -> tuple[list[trimesh.Trimesh], bool]:
    """(convex hulls of ``mesh``, whether CoACD ran now): from the cache when seen before.

    A failure (an error or the time limit) is cached as ``<key>.failed.json`` and raised as
    :class:`ShapeUnusable`; ``harness assets prepare --retry-failed`` tries those again.
    """
    key = _cache_key(mesh)
    cache_file, failed_file = cache / f"{key}.npz", cache / f"{key}.failed.json"
    if cache_file.is_file():
        try:
            with np.load(cache_file) as data:
                n = int(data["count"])
                return [trimesh.Trimesh(data[f"v{i}"], data[f"f{i}"], process=False) for i in range(n)], False
        except (OSError, KeyError, ValueError):
            pass  # a broken cache entry is recomputed and overwritten
    if failed_file.is_file():
        reason = json.loads(failed_file.read_text()).get("reason", "failed before")
        raise ShapeUnusable(f"{what}: convex decomposition failed before ({reason})")
    try:
        hulls = _decompose(mesh, limit)
    except ShapeUnusable as err:
        write_atomic(failed_file, json.dumps({"reason": str(err), "limit_s": limit}).encode())
        raise ShapeUnusable(f"{what}: {err}") from None
    arrays: dict[str, np.ndarray] = {"count": np.array(len(hulls))}
    for i, p in enumerate(hulls):
        arrays[f"v{i}"] = np.asarray(p.vertices, dtype=np.float64)
        arrays[f"f{i}"] = np.asarray(p.faces, dtype=np.int64)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_atomic(cache_file, buffer.getvalue())
    return hulls, True


def _decompose(mesh: trimesh.Trimesh, limit: float) -> list[trimesh.Trimesh]:
    """Convex hulls of a non-convex piece by CoACD, in a child process killed after ``limit`` s."""
    with tempfile.TemporaryDirectory(prefix="envaware-coacd-") as tmp:
        src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(
            src,
            vertices=np.asarray(mesh.vertices, dtype=np.float64),
            faces=np.asarray(mesh.faces, dtype=np.int64),
            params=json.dumps(COACD_PARAMS),
        )
        try:
            proc = subprocess.run(
                [sys.executable, "-m", "harness.assets.coacd_job", str(src), str(dst)],
                capture_output=True,
                text=True,
                timeout=limit,
            )
        except subprocess.TimeoutExpired:
            raise ShapeUnusable(
                f"CoACD ran past the {limit:g} s limit (ENVAWARE_DECOMPOSE_TIMEOUT)"
            ) from None
        if proc.returncode != 0 or not dst.is_file():
            tail = (proc.stderr or "").strip().splitlines()[-1:] or [f"exit code {proc.returncode}"]
            raise ShapeUnusable(f"CoACD failed: {tail[0]}")
        with np.load(dst) as data:
            hull_vertices = [np.asarray(data[f"v{i}"]) for i in range(int(data["count"]))]
    hulls = []
    for vertices in hull_vertices:
        try:
            hulls.append(trimesh.convex.convex_hull(vertices))
        except Exception:  # noqa: BLE001 - qhull rejects a flat sliver; dropping it loses no volume
            continue
    if not hulls:
        hulls = [trimesh.convex.convex_hull(mesh.vertices)]
    return hulls
