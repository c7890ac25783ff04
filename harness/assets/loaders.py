"""Loaders of articulated target folders: ours (see :mod:`harness.assets.targets`) and real PartNet-Mobility.

A folder holds ``mobility.urdf`` (or one other ``*.urdf``), the meshes it references (PartNet-Mobility:
``textured_objs/*.obj``) and, optionally, ``semantics.txt`` (``<link> <hinge|slider|free|heavy|static>
<label>`` per line), ``meta.json`` and ``result.json``. The URDF is parsed here with
``xml.etree`` (no SAPIEN needed): links, joints, the closed-state forward kinematics and every
collision element's geometry, each loaded as given (a real PartNet-Mobility collision mesh may be
non-convex; it is recorded as is, never decomposed here).

Handle pieces are recognised by, in order: a collision element's ``name`` containing ``handle``
(our convention); a visual of the same link with the same mesh file whose name contains
``handle`` (PartNet-Mobility's ``handle-3`` visual names); the mesh file's stem listed under a
``handle`` node of PartNet-Mobility's ``result.json``.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from harness.assets.types import LinkGeometry, TargetFolderError

MOVABLE_JOINT_TYPES = ("revolute", "prismatic", "continuous")
"""URDF joint types whose child link is a movable part."""


@dataclass
class JointInfo:
    """One URDF joint."""

    name: str
    type: str
    """URDF type: ``fixed``, ``revolute``, ``prismatic``, ``continuous``, ``floating``, ``planar``."""
    parent: str
    child: str
    lower: float
    """Lower limit (rad or m); 0 for fixed joints, -inf for continuous ones without a limit."""
    upper: float
    axis: np.ndarray
    """Unit axis in the joint frame (= the child link frame)."""
    origin: np.ndarray = field(default_factory=lambda: np.eye(4))
    """4x4 pose of the joint frame (= the child link frame at joint value 0) in the parent link frame."""

    @property
    def movable(self) -> bool:
        """Whether the joint moves its child (revolute, prismatic, continuous)."""
        return self.type in MOVABLE_JOINT_TYPES

    def motion(self, q: float) -> np.ndarray:
        """The 4x4 transform of the child frame relative to the joint frame at joint value ``q``."""
        if self.type in ("revolute", "continuous"):
            return trimesh.transformations.rotation_matrix(q, self.axis)
        if self.type == "prismatic":
            return trimesh.transformations.translation_matrix(self.axis * q)
        return np.eye(4)


@dataclass
class TargetModel:
    """An articulated target read from a folder: its links' collision geometry and its joints."""

    folder: Path
    urdf: Path
    category: str
    """From our meta.json, PartNet-Mobility's meta.json ``model_cat`` (lower case), or ``""``."""
    links: dict[str, LinkGeometry]
    """Every link with collision geometry; parts in the link frame (the frame SAPIEN gives the link)."""
    joints: dict[str, JointInfo]
    semantics: dict[str, str]
    """Link name -> semantic label from semantics.txt (``door``, ``drawer``, ``furniture_body``...)."""
    bounds: np.ndarray
    """(2, 3) bounds of all parts with every joint at 0 (the closed state for our targets)."""
    root: str = "base"
    """Name of the root link."""
    link_poses: dict[str, np.ndarray] = field(default_factory=dict)
    """4x4 pose of every link (with or without geometry) in the root frame with every joint at 0."""
    meta: dict = field(default_factory=dict)
    """The folder's meta.json, if any."""
    base_height: float = 0.0
    """Height of the root frame above the ground in a scene. Our targets stand at their origin (0);
    an outside folder is lifted by :func:`harness.assets.library.target_model` so its lowest point
    touches the ground, and ``bounds`` are then given in that lifted frame."""

    def movable_links(self) -> list[str]:
        """Names of the links with geometry whose parent joint moves, in URDF order."""
        return [name for name, link in self.links.items() if link.movable]

    def joint_of(self, link: str) -> JointInfo | None:
        """The parent joint of ``link`` (None for the root)."""
        for joint in self.joints.values():
            if joint.child == link:
                return joint
        return None

    def qpos_at_fraction(self, fraction: float) -> dict[str, float]:
        """Joint values at ``fraction`` of every movable joint's range (finite limits only)."""
        out = {}
        for name, j in self.joints.items():
            if j.movable and math.isfinite(j.lower) and math.isfinite(j.upper):
                out[name] = j.lower + fraction * (j.upper - j.lower)
        return out

    def link_transforms(self, qpos: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
        """4x4 pose of every link in the root frame; ``qpos`` maps joint names to values (default 0)."""
        return _forward_kinematics(self.root, self.joints, qpos or {})

    def movable_top(self) -> float:
        """Height above the ground of the highest point of the movable links (closed state)."""
        tops = [float(mesh.bounds[1][2]) for name, mesh, _ in self.world_parts() if self.links[name].movable]
        top = max(tops) if tops else float(self.bounds[1][2]) - self.base_height
        return top + self.base_height

    def world_parts(self, qpos: Mapping[str, float] | None = None) -> list[tuple[str, trimesh.Trimesh, bool]]:
        """(link, mesh in the root frame, is-handle) for every collision part at joint values ``qpos``."""
        poses = self.link_transforms(qpos)
        out = []
        for name, link in self.links.items():
            for part, handle in zip(link.parts, link.handle, strict=True):
                out.append((name, part.copy().apply_transform(poses[name]), handle))
        return out


# --------------------------------------------------------------------------------------------


def _floats(text: str | None, n: int, default: Iterable[float], what: str, where: str) -> np.ndarray:
    if text is None:
        return np.asarray(list(default), float)
    try:
        vals = [float(v) for v in text.split()]
    except ValueError as exc:
        raise TargetFolderError(f"{where}: bad {what} {text!r}") from exc
    if n == 3 and len(vals) == 1:
        vals = vals * 3
    if len(vals) != n:
        raise TargetFolderError(f"{where}: {what} {text!r} needs {n} numbers")
    return np.asarray(vals, float)


def _origin(elem: ET.Element | None, where: str) -> np.ndarray:
    if elem is None:
        return np.eye(4)
    node = elem.find("origin")
    if node is None:
        return np.eye(4)
    xyz = _floats(node.get("xyz"), 3, (0, 0, 0), "origin xyz", where)
    rpy = _floats(node.get("rpy"), 3, (0, 0, 0), "origin rpy", where)
    mat = trimesh.transformations.euler_matrix(*rpy, axes="sxyz")  # URDF: R = Rz(y) Ry(p) Rx(r)
    mat[:3, 3] = xyz
    return mat


def _resolve_mesh(filename: str, urdf: Path) -> Path:
    name = filename
    for prefix in ("file://", "package://"):
        if name.startswith(prefix):
            name = name[len(prefix) :]
    path = Path(name)
    if path.is_absolute():
        return path
    base = urdf.parent
    if filename.startswith("package://"):
        # Like ROS / SAPIEN: search the URDF's folder and its parents for the package-relative path.
        for d in (base, *base.parents):
            if (d / path).is_file():
                return d / path
    return base / path


def _load_mesh(path: Path, cache: dict[Path, trimesh.Trimesh]) -> trimesh.Trimesh:
    if path not in cache:
        mesh = trimesh.load(str(path), force="mesh", skip_materials=True)
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise TargetFolderError(f"{path}: no triangles in mesh file")
        cache[path] = mesh
    return cache[path].copy()


def _geometry(
    elem: ET.Element, urdf: Path, link: str, cache: dict[Path, trimesh.Trimesh]
) -> tuple[trimesh.Trimesh, str | None]:
    """The mesh of a <collision> / <visual> element in the link frame, and its mesh file (if any)."""
    where = f"{urdf}: link {link!r}"
    geo = elem.find("geometry")
    if geo is None or len(geo) == 0:
        raise TargetFolderError(f"{where}: <{elem.tag}> without <geometry>")
    shape = geo[0]
    tag = shape.tag
    fname = None
    if tag == "mesh":
        fname = shape.get("filename")
        if not fname:
            raise TargetFolderError(f"{where}: <mesh> without filename")
        path = _resolve_mesh(fname, urdf)
        if not path.is_file():
            raise FileNotFoundError(
                f"{where} references mesh {fname!r}, which is missing (looked for {path})"
            )
        mesh = _load_mesh(path, cache)
        scale = _floats(shape.get("scale"), 3, (1, 1, 1), "mesh scale", where)
        if not np.allclose(scale, 1.0):
            mesh.apply_scale(scale)
    elif tag == "box":
        mesh = trimesh.creation.box(extents=_floats(shape.get("size"), 3, (1, 1, 1), "box size", where))
    elif tag == "cylinder":
        r = _floats(shape.get("radius"), 1, (1,), "cylinder radius", where)[0]
        h = _floats(shape.get("length"), 1, (1,), "cylinder length", where)[0]
        mesh = trimesh.creation.cylinder(radius=r, height=h, sections=24)  # along z, as in URDF
    elif tag == "sphere":
        r = _floats(shape.get("radius"), 1, (1,), "sphere radius", where)[0]
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=r)
    elif tag == "capsule":
        r = _floats(shape.get("radius"), 1, (1,), "capsule radius", where)[0]
        h = _floats(shape.get("length"), 1, (1,), "capsule length", where)[0]
        mesh = trimesh.creation.capsule(height=h, radius=r)
    else:
        raise TargetFolderError(f"{where}: unsupported geometry <{tag}>")
    mesh.apply_transform(_origin(elem, where))
    return mesh, (str(_resolve_mesh(fname, urdf)) if fname else None)


def _forward_kinematics(
    root: str, joints: Mapping[str, JointInfo], qpos: Mapping[str, float]
) -> dict[str, np.ndarray]:
    children: dict[str, list[JointInfo]] = {}
    for j in joints.values():
        children.setdefault(j.parent, []).append(j)
    poses = {root: np.eye(4)}
    stack = [root]
    while stack:
        link = stack.pop()
        for j in children.get(link, []):
            poses[j.child] = poses[link] @ j.origin @ j.motion(float(qpos.get(j.name, 0.0)))
            stack.append(j.child)
    return poses


def _result_json_handles(folder: Path) -> set[str]:
    """Stems of the obj files under ``handle`` nodes of PartNet-Mobility's result.json (if present)."""
    path = folder / "result.json"
    if not path.is_file():
        return set()
    try:
        tree = json.loads(path.read_text())
    except (OSError, ValueError):
        return set()
    out: set[str] = set()

    def walk(node, inside: bool) -> None:
        if isinstance(node, list):
            for n in node:
                walk(n, inside)
            return
        if not isinstance(node, dict):
            return
        label = f"{node.get('name', '')} {node.get('text', '')}".lower()
        here = inside or "handle" in label
        if here:
            out.update(str(o) for o in node.get("objs", []))
        walk(node.get("children", []), here)

    walk(tree, False)
    return out


def read_semantics(path: Path) -> dict[str, tuple[str, str]]:
    """PartNet-Mobility semantics.txt: link name -> (joint word, label); {} if the file is absent."""
    out: dict[str, tuple[str, str]] = {}
    if not path.is_file():
        return out
    for n, line in enumerate(path.read_text().splitlines(), 1):
        words = line.split()
        if not words:
            continue
        if len(words) < 3:
            raise TargetFolderError(f"{path}:{n}: expected '<link> <joint word> <label>', got {line!r}")
        out[words[0]] = (words[1], " ".join(words[2:]))
    return out


def _find_urdf(folder: Path) -> Path:
    if folder.suffix == ".urdf" and folder.is_file():
        return folder
    if not folder.exists():
        raise FileNotFoundError(f"target folder {folder} does not exist")
    from harness.assets.mjcf import mjcf_folder, mjcf_of  # a layer above: it reads MJCF into this format

    mjcf = mjcf_of(folder)
    if mjcf is not None:  # an MJCF file (or a folder of one): its converted folder in the asset cache
        return mjcf_folder(mjcf) / "mobility.urdf"
    if not folder.is_dir():
        raise TargetFolderError(f"target folder {folder} is not a directory")
    if (folder / "mobility.urdf").is_file():
        return folder / "mobility.urdf"
    urdfs = sorted(folder.glob("*.urdf"))
    if len(urdfs) == 1:
        return urdfs[0]
    if not urdfs:
        raise FileNotFoundError(f"target folder {folder} holds no URDF (expected mobility.urdf)")
    raise TargetFolderError(
        f"target folder {folder} holds several URDFs and no mobility.urdf: {', '.join(u.name for u in urdfs)}"
    )


def load_target_folder(path: Path | str) -> TargetModel:
    """Read a target folder (ours or real PartNet-Mobility) into a :class:`TargetModel`.

    ``path`` is the folder, or a URDF file inside it, or an MJCF file (or a folder holding one), read
    through its converted folder (:mod:`harness.assets.mjcf`).

    Raises FileNotFoundError for a missing folder, URDF or mesh, and :class:`TargetFolderError`
    (a ValueError) for a malformed URDF (XML syntax, unknown links, cycles), each naming the file.
    """
    urdf = _find_urdf(Path(path))
    folder = urdf.parent
    try:
        robot = ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        raise TargetFolderError(f"{urdf}: XML syntax error at line {line}, column {col}: {exc}") from exc
    if robot.tag != "robot":
        raise TargetFolderError(f"{urdf}: root element is <{robot.tag}>, expected <robot>")

    link_elems: dict[str, ET.Element] = {}
    for el in robot.findall("link"):
        name = el.get("name")
        if not name:
            raise TargetFolderError(f"{urdf}: a <link> without a name")
        if name in link_elems:
            raise TargetFolderError(f"{urdf}: link {name!r} defined twice")
        link_elems[name] = el

    joints: dict[str, JointInfo] = {}
    parent_of: dict[str, str] = {}
    for el in robot.findall("joint"):
        name = el.get("name", "")
        where = f"{urdf}: joint {name!r}"
        jtype = el.get("type", "")
        p_el, c_el = el.find("parent"), el.find("child")
        if p_el is None or c_el is None:
            raise TargetFolderError(f"{where}: needs <parent> and <child>")
        parent, child = p_el.get("link", ""), c_el.get("link", "")
        for role, ln in (("parent", parent), ("child", child)):
            if ln not in link_elems:
                raise TargetFolderError(f"{where} refers to unknown {role} link {ln!r}")
        if child in parent_of:
            raise TargetFolderError(f"{where}: link {child!r} has two parent joints")
        parent_of[child] = parent
        axis = _floats(
            el.find("axis").get("xyz") if el.find("axis") is not None else None, 3, (1, 0, 0), "axis", where
        )
        norm = np.linalg.norm(axis)
        axis = axis / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
        lim = el.find("limit")
        lower = float(lim.get("lower", 0.0)) if lim is not None else 0.0
        upper = float(lim.get("upper", 0.0)) if lim is not None else 0.0
        if jtype == "continuous" and (lim is None or lower >= upper):
            lower, upper = -math.inf, math.inf
        if jtype in ("fixed", "floating", "planar"):
            lower = upper = 0.0
        joints[name] = JointInfo(
            name=name,
            type=jtype,
            parent=parent,
            child=child,
            lower=lower,
            upper=upper,
            axis=axis,
            origin=_origin(el, where),
        )

    roots = [ln for ln in link_elems if ln not in parent_of]
    if len(roots) != 1:
        raise TargetFolderError(f"{urdf}: expected one root link, found {roots or 'none (a cycle)'}")
    root = roots[0]
    poses = _forward_kinematics(root, joints, {})
    if len(poses) != len(link_elems):
        raise TargetFolderError(
            f"{urdf}: links not connected to the root {root!r}: {sorted(set(link_elems) - set(poses))}"
        )

    semantics_raw = read_semantics(folder / "semantics.txt")
    result_handles = _result_json_handles(folder)
    movable_children = {j.child for j in joints.values() if j.movable}
    cache: dict[Path, trimesh.Trimesh] = {}
    links: dict[str, LinkGeometry] = {}
    for name, el in link_elems.items():
        collisions = el.findall("collision")
        if not collisions:
            continue
        where = f"{urdf}: link {name!r}"
        handle_files = set()
        for vis in el.findall("visual"):
            if "handle" in (vis.get("name") or "").lower():
                m = vis.find("geometry/mesh")
                if m is not None and m.get("filename"):
                    handle_files.add(str(_resolve_mesh(m.get("filename"), urdf)))
        parts, flags = [], []
        for col in collisions:
            mesh, fname = _geometry(col, urdf, name, cache)
            is_handle = "handle" in (col.get("name") or "").lower()
            if fname is not None and not is_handle:
                is_handle = fname in handle_files or Path(fname).stem in result_handles
            parts.append(mesh)
            flags.append(is_handle)
        if not parts:
            raise TargetFolderError(f"{where}: no collision geometry")
        links[name] = LinkGeometry(
            name=name,
            parts=parts,
            handle=flags,
            movable=name in movable_children,
            semantic=semantics_raw.get(name, ("", ""))[1],
        )

    if links:
        pts = np.concatenate(
            [trimesh.transform_points(p.vertices, poses[n]) for n, link in links.items() for p in link.parts]
        )
        bounds = np.stack([pts.min(axis=0), pts.max(axis=0)])
    else:
        raise TargetFolderError(f"{urdf}: no link has collision geometry")

    meta: dict = {}
    category = ""
    if (folder / "meta.json").is_file():
        try:
            meta = json.loads((folder / "meta.json").read_text())
        except ValueError as exc:
            raise TargetFolderError(f"{folder / 'meta.json'}: not valid JSON: {exc}") from exc
        category = str(meta.get("category") or meta.get("model_cat") or "").lower()
    return TargetModel(
        folder=folder,
        urdf=urdf,
        category=category,
        links=links,
        joints=joints,
        semantics={k: v[1] for k, v in semantics_raw.items()},
        bounds=bounds,
        root=root,
        link_poses=poses,
        meta=meta,
    )
