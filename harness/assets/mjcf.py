"""MJCF articulated targets: a MuJoCo model file becomes a PartNet-Mobility-style target folder.

``target.folders`` may name an MJCF file (``*.xml``, root ``<mujoco>``), or a folder holding one,
beside PartNet-Mobility folders. :func:`mjcf_folder` reads it and writes, once, into the asset
cache (keyed by the bytes of the file, every file it includes, its declarations and
:data:`MJCF_VERSION`) the folder every other target has: ``mobility.urdf``, one convex OBJ per
collision piece, ``semantics.txt`` and ``meta.json``. From there the target goes through the same
loaders, SAPIEN's URDF loader, scaling and labelling as any other (docs/PROTOCOL.md section 2).

What is read, and how (MuJoCo's XML reference semantics):

- ``<include>`` anywhere (recursively, paths relative to the main file); ``<compiler>`` ``angle``,
  ``eulerseq``, ``meshdir`` / ``assetdir``, ``autolimits``; ``<default>`` classes (nested classes
  inherit), ``class`` on elements and ``childclass`` on bodies; ``<frame>``.
- Bodies: ``pos`` and any orientation (``quat``, ``axisangle``, ``euler``, ``xyaxes``, ``zaxis``).
  A body on one ``hinge`` or ``slide`` joint is a movable link (a URDF revolute / prismatic joint
  at the joint's ``pos`` and ``axis``, with the file's ``range``); a body without a joint belongs
  to its parent's link; a ``freejoint`` body (a loose object) and ``ball`` joints are left out with
  a note; a body on several joints is an error.
- Collision geoms: every geom that can collide (MuJoCo: ``contype`` or ``conaffinity`` not 0; the
  kitchen models' collision geoms are ``contype="0" conaffinity="1"``). Boxes, spheres, capsules,
  cylinders and ellipsoids (``size`` or ``fromto``) become convex meshes; a ``mesh`` geom becomes
  the convex hull of its file (what MuJoCo collides). Planes, height fields and SDFs are left out
  with a note. Textures and materials are never read, so a missing texture is only noted.

The frame is the benchmark's (:mod:`harness.assets.targets`): the object is turned about z so that
its front faces -x, and each movable part's closed state is joint value 0 at the range's lower end
(a range such as a door's ``-1.57 0`` is read as ``0 1.57`` about the reversed axis). Which side is
the front, and which pieces are handles, follow the rule of docs/PROTOCOL.md section 2 (named in
the file, else declared in a ``targets.yaml`` beside it, else found by geometry).

Written by hand, not through ManiSkill3's ``mani_skill.utils.building.mjcf_loader``: at the
pinned version that loader creates SAPIEN render materials while it parses, so it cannot run on a
machine without a render device (every machine here), and it drops collision geoms with
``contype="0"`` that collide through ``conaffinity``, keeps no geom names on collision shapes
(handles are found by name), and expands includes only at the top level. What a target needs of
MJCF is bodies, joints and geoms; the rest of the format (actuators, tendons, contacts, solver
options) is ignored.
"""

from __future__ import annotations

import hashlib
import json
import math
import xml.etree.ElementTree as ET
from copy import deepcopy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from harness.assets.types import TargetFolderError

MJCF_VERSION = 1
"""Version of the conversion; a change makes every converted folder anew."""
DECLARATION_FILE = "targets.yaml"
"""Declarations beside MJCF files (per file name, or ``default`` for all): category, front, handles."""
HANDLE_WORDS = ("handle", "knob", "latch", "pull", "grip")
"""A geom or body whose name contains one of these words is a handle."""
HANDLE_PROUD_M = 0.01
"""Geometry rule: a handle piece stands at least this far proud of its part's front panel (the piece
with the largest frontal area: its bounding box's extent across the front)."""
HANDLE_AREA_SHARE = 0.25
"""Geometry rule: a handle piece's frontal area is at most this share of the front panel's."""
FRONTS = {"-x": (-1.0, 0.0), "+x": (1.0, 0.0), "-y": (0.0, -1.0), "+y": (0.0, 1.0)}
"""Horizontal directions a front may face in the file's frame."""
_SECTIONS = 24


def is_mjcf(path: Path | str) -> bool:
    """Whether ``path`` is an MJCF model file (an ``.xml`` whose root is ``<mujoco>``)."""
    path = Path(path)
    if path.suffix.lower() != ".xml" or not path.is_file():
        return False
    try:
        return ET.parse(path).getroot().tag == "mujoco"
    except ET.ParseError:
        return False


def mjcf_files(folder: Path | str) -> list[Path]:
    """The MJCF model files directly in ``folder`` (not the ``<mujocoinclude>`` pieces), sorted."""
    return sorted(p for p in Path(folder).glob("*.xml") if is_mjcf(p))


def mjcf_of(path: Path | str) -> Path | None:
    """The MJCF file a target path stands for: the file itself, or a folder's one MJCF file and no URDF
    (None for anything else: a PartNet-Mobility folder, a URDF). TargetFolderError for a folder
    holding several MJCF files (name the file instead)."""
    path = Path(path)
    if path.is_file():
        return path if is_mjcf(path) else None
    if not path.is_dir() or any(path.glob("*.urdf")):
        return None
    found = mjcf_files(path)
    if len(found) > 1:
        raise TargetFolderError(
            f"target folder {path} holds {len(found)} MJCF files ({', '.join(p.name for p in found)}); "
            "list each file in target.folders instead of the folder"
        )
    return found[0] if found else None


# --------------------------------------------------------------------------------------------
# reading


@dataclass
class Geom:
    """One collision geom, as a convex mesh in the frame of the body that holds it."""

    mesh: trimesh.Trimesh
    name: str
    """The geom's name, or ``<body>/<index>`` (the index among the body's collision geoms)."""
    body: str
    """The body the geom belongs to."""
    handle_by_name: bool = False


@dataclass
class Body:
    """One MJCF body: its pose in its parent body, its joint (if any) and its collision geoms."""

    name: str
    parent: str | None
    pose: np.ndarray
    """4x4 pose in the parent body's frame."""
    joint: dict[str, Any] | None = None
    """``type`` (hinge / slide), ``name``, ``pos``, ``axis`` (body frame), ``range`` (or None)."""
    geoms: list[Geom] = field(default_factory=list)


@dataclass
class MjcfModel:
    """What a target needs of an MJCF file: bodies (in tree order), the files read, and notes."""

    path: Path
    model: str
    bodies: dict[str, Body]
    files: list[Path]
    """The model file and every file it includes (their bytes key the converted folder)."""
    notes: list[str] = field(default_factory=list)
    """What was left out (textures, planes, loose objects...), one line each."""
    textures_missing: list[str] = field(default_factory=list)


def _floats(text: str | None, where: str, what: str) -> np.ndarray | None:
    if text is None:
        return None
    try:
        return np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        raise TargetFolderError(f"{where}: {what}={text!r} is not a list of numbers") from None


def _expand_includes(elem: ET.Element, base: Path, files: list[Path], depth: int = 0) -> None:
    """Replace every ``<include file>`` below ``elem`` by the included file's children (in place)."""
    if depth > 16:
        raise TargetFolderError(f"{base}: includes nested more than 16 deep (an include cycle?)")
    i = 0
    while i < len(elem):
        child = elem[i]
        if child.tag == "include":
            name = child.get("file")
            if not name:
                raise TargetFolderError(f"{files[0]}: an <include> without file")
            path = (base / name) if not Path(name).is_absolute() else Path(name)
            if not path.is_file():
                raise FileNotFoundError(
                    f"{files[0]}: includes {name!r}, which is missing (looked for {path})"
                )
            files.append(path)
            try:
                included = ET.parse(path).getroot()
            except ET.ParseError as exc:
                raise TargetFolderError(f"{path}: XML syntax error: {exc}") from exc
            _expand_includes(included, base, files, depth + 1)
            elem[i : i + 1] = list(included)
            i += len(included)
            continue
        _expand_includes(child, base, files, depth)
        i += 1


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(angle, axis)[:3, :3]


def _rotation(attrs: dict[str, str], compiler: dict[str, str], where: str) -> np.ndarray:
    """The 3x3 rotation of an element's orientation attributes (MuJoCo's rules; identity if none)."""
    degrees = compiler.get("angle", "degree").lower() != "radian"
    if "quat" in attrs:
        q = _floats(attrs["quat"], where, "quat")
        if q is None or len(q) != 4 or np.linalg.norm(q) < 1e-12:
            raise TargetFolderError(f"{where}: quat needs 4 numbers, not all 0")
        return trimesh.transformations.quaternion_matrix(q / np.linalg.norm(q))[:3, :3]
    if "axisangle" in attrs:
        v = _floats(attrs["axisangle"], where, "axisangle")
        if v is None or len(v) != 4:
            raise TargetFolderError(f"{where}: axisangle needs 4 numbers")
        return _axis_angle(v[:3] / np.linalg.norm(v[:3]), math.radians(v[3]) if degrees else v[3])
    if "euler" in attrs:
        v = _floats(attrs["euler"], where, "euler")
        if v is None or len(v) != 3:
            raise TargetFolderError(f"{where}: euler needs 3 numbers")
        seq = compiler.get("eulerseq", "xyz")
        rot = np.eye(3)
        for char, angle in zip(seq, v, strict=True):
            step = _axis_angle(
                np.eye(3)["xyz".index(char.lower())], math.radians(angle) if degrees else angle
            )
            # Lower case: about the rotated (moving) axis, post-multiplied; upper case: a fixed axis.
            rot = rot @ step if char.islower() else step @ rot
        return rot
    if "xyaxes" in attrs:
        v = _floats(attrs["xyaxes"], where, "xyaxes")
        if v is None or len(v) != 6:
            raise TargetFolderError(f"{where}: xyaxes needs 6 numbers")
        x = v[:3] / np.linalg.norm(v[:3])
        y = v[3:] - x * float(np.dot(x, v[3:]))
        y = y / np.linalg.norm(y)
        return np.stack([x, y, np.cross(x, y)], axis=1)
    if "zaxis" in attrs:
        z = _floats(attrs["zaxis"], where, "zaxis")
        if z is None or len(z) != 3:
            raise TargetFolderError(f"{where}: zaxis needs 3 numbers")
        z = z / np.linalg.norm(z)
        axis = np.cross([0.0, 0.0, 1.0], z)
        if np.linalg.norm(axis) < 1e-9:
            return np.eye(3) if z[2] > 0 else _axis_angle(np.array([1.0, 0.0, 0.0]), math.pi)
        return _axis_angle(axis / np.linalg.norm(axis), math.acos(float(np.clip(z[2], -1.0, 1.0))))
    return np.eye(3)


def _pose(attrs: dict[str, str], compiler: dict[str, str], where: str) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = _rotation(attrs, compiler, where)
    pos = _floats(attrs.get("pos"), where, "pos")
    if pos is not None:
        if len(pos) != 3:
            raise TargetFolderError(f"{where}: pos needs 3 numbers")
        out[:3, 3] = pos
    return out


class _Defaults:
    """MuJoCo default classes: ``classes[name][tag]`` is that class's attributes of element ``tag``."""

    def __init__(self, root: ET.Element):
        self.classes: dict[str, dict[str, dict[str, str]]] = {"main": {}}
        for node in root.findall("default"):
            self._read(node, "main", top=True)

    def _read(self, node: ET.Element, parent: str, top: bool = False) -> None:
        name = node.get("class", "main" if top else None)
        if name is None:
            raise TargetFolderError("a nested <default> without class")
        inherited = deepcopy(self.classes.get(parent, {})) if name != parent else self.classes[name]
        own = self.classes.setdefault(name, inherited)
        # A class's own attributes first, then its nested classes (which inherit them), whatever the order
        # in the file.
        for child in node:
            if child.tag != "default":
                own.setdefault(child.tag, {}).update(child.attrib)
        for child in node:
            if child.tag == "default":
                self._read(child, name)

    def attrs(self, elem: ET.Element, childclass: str) -> dict[str, str]:
        """``elem``'s attributes over those of its class (its own ``class``, else the body's childclass)."""
        name = elem.get("class", childclass)
        if name not in self.classes:
            raise TargetFolderError(f"<{elem.tag}> uses class {name!r}, which no <default> defines")
        return {**self.classes[name].get(elem.tag, {}), **elem.attrib}


def _handle_name(name: str) -> bool:
    return any(word in name.lower() for word in HANDLE_WORDS)


class _Reader:
    def __init__(self, path: Path):
        self.path = path
        self.files = [path]
        self.notes: list[str] = []
        self.missing: list[str] = []
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as exc:
            raise TargetFolderError(f"{path}: XML syntax error: {exc}") from exc
        if root.tag != "mujoco":
            raise TargetFolderError(f"{path}: root element is <{root.tag}>, expected <mujoco>")
        _expand_includes(root, path.parent, self.files)
        self.root = root
        self.compiler: dict[str, str] = {}
        for comp in root.iter("compiler"):
            self.compiler.update(comp.attrib)
        self.defaults = _Defaults(root)
        base = path.parent
        mesh_dir = self.compiler.get("meshdir", self.compiler.get("assetdir", ""))
        self.mesh_dir = base / mesh_dir if mesh_dir else base
        self.meshes: dict[str, dict[str, str]] = {}
        for asset in root.findall("asset"):
            for mesh in asset.findall("mesh"):
                attrs = self.defaults.attrs(mesh, mesh.get("class", "main"))
                file = attrs.get("file")
                if file is None:
                    continue  # vertex-only meshes are not read
                name = attrs.get("name") or Path(file).stem
                self.meshes[name] = attrs
            textures = asset.findall("texture")
            for tex in textures:
                tdir = self.compiler.get("texturedir", self.compiler.get("assetdir", ""))
                file = tex.get("file")
                if file and not ((base / tdir / file) if tdir else base / file).is_file():
                    self.missing.append(file)
        if self.missing:
            self.notes.append(
                f"{len(self.missing)} texture file(s) missing ({', '.join(sorted(set(self.missing))[:4])}): "
                "ignored, textures and materials are not read"
            )
        self.bodies: dict[str, Body] = {}
        self.counts: dict[str, int] = {}
        """Collision geoms read so far per MJCF body (static bodies included), for ``<body>/<index>``."""

    def read(self) -> MjcfModel:
        world = self.root.find("worldbody")
        if world is None:
            raise TargetFolderError(f"{self.path}: no <worldbody>")
        self.bodies["world"] = Body("world", None, np.eye(4))
        self._children(world, "world", np.eye(4), "main", "world")
        return MjcfModel(
            path=self.path,
            model=self.root.get("model") or self.path.stem,
            bodies=self.bodies,
            files=self.files,
            notes=self.notes,
            textures_missing=self.missing,
        )

    def _children(self, elem: ET.Element, link: str, frame: np.ndarray, childclass: str, body: str) -> None:
        """Read the geoms, frames and child bodies of ``elem`` (in MJCF body ``body``) into the link
        ``link``; ``frame``: ``elem``'s pose in that link's body frame."""
        for child in elem:
            if child.tag == "geom":
                self._geom(child, link, frame, childclass, body)
            elif child.tag == "frame":
                where = f"{self.path}: <frame> in {body!r}"
                pose = frame @ _pose(child.attrib, self.compiler, where)
                self._children(child, link, pose, child.get("childclass", childclass), body)
            elif child.tag == "body":
                self._body(child, link, frame, childclass)

    def _body(self, elem: ET.Element, link: str, frame: np.ndarray, childclass: str) -> None:
        childclass = elem.get("childclass", childclass)
        name = elem.get("name") or f"{link}_body{len(self.bodies)}"
        where = f"{self.path}: body {name!r}"
        pose = frame @ _pose(elem.attrib, self.compiler, where)
        if elem.find("freejoint") is not None or any(
            self.defaults.attrs(j, childclass).get("type") == "free" for j in elem.findall("joint")
        ):
            self.notes.append(f"body {name!r} is a loose object (a free joint): left out")
            return
        joints = [self.defaults.attrs(j, childclass) for j in elem.findall("joint")]
        joints = [j for j in joints if j.get("type", "hinge") != "ball"] if joints else joints
        if len(elem.findall("joint")) > len(joints):
            self.notes.append(f"body {name!r}: a ball joint is not a door or drawer: held fixed")
        if len(joints) > 1:
            raise TargetFolderError(
                f"{where} moves on {len(joints)} joints; a target part moves on one hinge or slide joint"
            )
        if not joints:
            self._children(elem, link, pose, childclass, name)
            return
        j = joints[0]
        jtype = j.get("type", "hinge")
        if jtype not in ("hinge", "slide"):
            raise TargetFolderError(f"{where}: joint type {jtype!r}; allowed for a target: hinge, slide")
        axis = _floats(j.get("axis"), where, "axis")
        axis = np.array([0.0, 0.0, 1.0]) if axis is None else axis
        if np.linalg.norm(axis) < 1e-9:
            raise TargetFolderError(f"{where}: joint axis is zero")
        rng = _floats(j.get("range"), where, "range")
        limited = j.get("limited", "auto")
        autolimits = self.compiler.get("autolimits", "true") == "true"
        has_limits = limited == "true" or (limited == "auto" and autolimits and rng is not None)
        if rng is not None and has_limits:
            if len(rng) != 2 or rng[0] >= rng[1]:
                raise TargetFolderError(f"{where}: joint range {j.get('range')!r} needs lower < upper")
            if jtype == "hinge" and self.compiler.get("angle", "degree").lower() != "radian":
                rng = np.radians(rng)
        elif jtype == "slide":
            raise TargetFolderError(
                f"{where}: a slide joint without a range; give it range='lower upper' (m)"
            )
        pos = _floats(j.get("pos"), where, "joint pos")
        self.bodies[name] = Body(
            name,
            link,
            pose,
            joint={
                "type": jtype,
                "name": j.get("name") or f"{name}_joint",
                "pos": np.zeros(3) if pos is None else pos,
                "axis": axis / np.linalg.norm(axis),
                "range": None if rng is None or not has_limits else [float(rng[0]), float(rng[1])],
            },
        )
        self._children(elem, name, np.eye(4), childclass, name)

    def _geom(self, elem: ET.Element, link: str, frame: np.ndarray, childclass: str, body: str) -> None:
        attrs = self.defaults.attrs(elem, childclass)
        if int(float(attrs.get("contype", 1))) == 0 and int(float(attrs.get("conaffinity", 1))) == 0:
            return  # visual only
        index = self.counts.get(body, 0)
        self.counts[body] = index + 1
        name = attrs.get("name") or f"{body}/{index}"
        where = f"{self.path}: geom {name!r}"
        gtype = attrs.get("type", "sphere")
        if "mesh" in attrs and "type" not in elem.attrib and gtype == "sphere":
            gtype = "mesh"
        size = _floats(attrs.get("size"), where, "size")
        pose = _pose(attrs, self.compiler, where)
        fromto = _floats(attrs.get("fromto"), where, "fromto")
        half = None
        if fromto is not None and gtype in ("capsule", "cylinder", "box", "ellipsoid"):
            if len(fromto) != 6:
                raise TargetFolderError(f"{where}: fromto needs 6 numbers")
            a, b = fromto[:3], fromto[3:]
            axis = b - a
            length = float(np.linalg.norm(axis))
            if length < 1e-9:
                raise TargetFolderError(f"{where}: fromto of zero length")
            pose = np.eye(4)
            pose[:3, 3] = (a + b) / 2
            z = axis / length
            turn = np.cross([0.0, 0.0, 1.0], z)
            if np.linalg.norm(turn) > 1e-9:
                pose[:3, :3] = _axis_angle(
                    turn / np.linalg.norm(turn), math.acos(float(np.clip(z[2], -1, 1)))
                )
            elif z[2] < 0:
                pose[:3, :3] = _axis_angle(np.array([1.0, 0.0, 0.0]), math.pi)
            half = length / 2
        need = {
            "sphere": 1,
            "capsule": 1 if half else 2,
            "cylinder": 1 if half else 2,
            "ellipsoid": 3,
            "box": 3,
        }
        if gtype in need and (size is None or len(size) < need[gtype]):
            raise TargetFolderError(f"{where}: a {gtype} needs size with {need[gtype]} number(s)")
        if gtype == "box":
            mesh = trimesh.creation.box(extents=2 * np.array([size[0], size[1], half or size[2]]))
        elif gtype == "sphere":
            mesh = trimesh.creation.icosphere(subdivisions=2, radius=size[0])
        elif gtype == "ellipsoid":
            mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
            mesh.apply_scale(size[:3])
        elif gtype == "cylinder":
            mesh = trimesh.creation.cylinder(radius=size[0], height=2 * (half or size[1]), sections=_SECTIONS)
        elif gtype == "capsule":
            mesh = trimesh.creation.capsule(
                height=2 * (half or size[1]), radius=size[0], count=[_SECTIONS, 8]
            )
        elif gtype == "mesh":
            mesh = self._mesh(attrs.get("mesh"), where)
            if mesh is None:
                return
        else:
            self.notes.append(f"geom {name!r}: a {gtype} cannot be a target piece: left out")
            return
        if abs(float(mesh.volume)) < 1e-9:
            self.notes.append(f"geom {name!r} encloses no volume: left out")
            return
        mesh.apply_transform(frame @ pose)
        self.bodies[link].geoms.append(
            Geom(mesh, name, body, handle_by_name=_handle_name(attrs.get("name") or ""))
        )

    def _mesh(self, name: str | None, where: str) -> trimesh.Trimesh | None:
        if not name or name not in self.meshes:
            raise TargetFolderError(f"{where}: mesh {name!r} is not declared in <asset>")
        attrs = self.meshes[name]
        file = Path(attrs["file"])
        path = file if file.is_absolute() else self.mesh_dir / file
        if not path.is_file():
            raise FileNotFoundError(f"{where}: mesh file {attrs['file']!r} is missing (looked for {path})")
        if path not in self.files:
            self.files.append(path)
        loaded = trimesh.load(path, force="mesh")
        scale = _floats(attrs.get("scale"), where, "mesh scale")
        if scale is not None:
            loaded.apply_scale(scale if len(scale) == 3 else scale[0])
        if len(loaded.vertices) < 4:
            self.notes.append(f"{where}: mesh {name!r} has fewer than 4 vertices: left out")
            return None
        return loaded.convex_hull  # MuJoCo collides a mesh geom by its convex hull


def read_mjcf(path: Path | str) -> MjcfModel:
    """Read an MJCF file's bodies, joints and collision geoms (module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"MJCF file {path} does not exist")
    return _Reader(path).read()


# --------------------------------------------------------------------------------------------
# declarations


def read_declarations(path: Path) -> dict[str, Any]:
    """The declarations of MJCF file ``path`` from ``targets.yaml`` beside it (``default`` under the file's
    own entry); {} without the file. TargetFolderError names the file and field for a bad entry."""
    import yaml

    decl_file = path.parent / DECLARATION_FILE
    if not decl_file.is_file():
        return {}
    try:
        data = yaml.safe_load(decl_file.read_text()) or {}
    except yaml.YAMLError as exc:
        raise TargetFolderError(f"{decl_file}: not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise TargetFolderError(f"{decl_file}: expected a mapping of file names (or default) to fields")
    out: dict[str, Any] = {}
    for key in ("default", path.name):
        entry = data.get(key) or {}
        if not isinstance(entry, dict):
            raise TargetFolderError(f"{decl_file}: {key}: expected a mapping of fields")
        unknown = set(entry) - {"category", "front", "handles"}
        if unknown:
            raise TargetFolderError(
                f"{decl_file}: {key}: unknown field(s) {sorted(unknown)}; allowed: category, front, handles"
            )
        if "front" in entry and entry["front"] not in FRONTS:
            raise TargetFolderError(
                f"{decl_file}: {key}.front: {entry['front']!r}; allowed: {', '.join(FRONTS)} (the side of "
                "the file's frame the doors and drawers face)"
            )
        if "handles" in entry and not (
            isinstance(entry["handles"], list) and all(isinstance(h, str) for h in entry["handles"])
        ):
            raise TargetFolderError(
                f"{decl_file}: {key}.handles: a list of geom or body names (or <body>/<index> for an unnamed "
                "geom, its index among the body's collision geoms)"
            )
        out.update(entry)
    return out


# --------------------------------------------------------------------------------------------
# conversion


@dataclass
class _Link:
    name: str
    body: Body
    world: np.ndarray
    """4x4 pose of the body in the model frame (before the front turn)."""
    pieces: list[Geom]
    handles: list[bool]
    handle_rule: str = ""


def _world_poses(model: MjcfModel) -> dict[str, np.ndarray]:
    out = {"world": np.eye(4)}
    for name, body in model.bodies.items():
        if body.parent is not None:
            out[name] = out[body.parent] @ body.pose
    return out


def _front(links: list[_Link], declared: str | None) -> tuple[str, str]:
    """(front, rule): the declared side, else the side the movable parts stand farthest beyond the body."""
    if declared:
        return declared, "declared"
    static = [g.mesh.vertices for link in links if link.body.joint is None for g in link.pieces]
    moving = [g.mesh.vertices for link in links if link.body.joint is not None for g in link.pieces]
    if not static or not moving:
        return "-x", "default (no static body or no movable part to compare)"
    body_pts, part_pts = np.concatenate(static)[:, :2], np.concatenate(moving)[:, :2]
    scores = {k: float((part_pts @ d).max() - (body_pts @ d).max()) for k, d in FRONTS.items()}
    return max(scores, key=lambda k: (scores[k], k == "-x")), "geometry"


def _turn(front: str) -> np.ndarray:
    """4x4 rotation about z that takes direction ``front`` to -x."""
    angle = {"-x": 0.0, "+x": math.pi, "-y": -math.pi / 2, "+y": math.pi / 2}[front]
    return trimesh.transformations.rotation_matrix(angle, [0.0, 0.0, 1.0])


def _geometric_handles(link: _Link) -> list[bool]:
    """Pieces of a movable link that are small across the front and stand proud of its front panel
    towards -x, over the panel's face."""
    if len(link.pieces) < 2:
        return [False] * len(link.pieces)
    extents = [g.mesh.extents for g in link.pieces]
    frontal = [float(e[1] * e[2]) for e in extents]
    panel = int(np.argmax(frontal))
    lo, hi = link.pieces[panel].mesh.bounds
    out = []
    for i, g in enumerate(link.pieces):
        b = g.mesh.bounds
        centre = b.mean(axis=0)
        over_face = lo[1] - 0.01 <= centre[1] <= hi[1] + 0.01 and lo[2] - 0.01 <= centre[2] <= hi[2] + 0.01
        proud = b[0][0] <= lo[0] - HANDLE_PROUD_M
        small = frontal[i] <= HANDLE_AREA_SHARE * frontal[panel]
        out.append(i != panel and over_face and proud and small)
    return out


def convert(model: MjcfModel, declarations: dict[str, Any]) -> dict[str, Any]:
    """The target folder's content of a read model: URDF parts, semantics and meta (in memory).

    Returns ``links`` (name -> dict of joint, pieces in the link frame, handle flags, rules) and
    ``meta``. TargetFolderError for a model without a movable part or without geometry.
    """
    poses = _world_poses(model)
    movable = [b for b in model.bodies.values() if b.joint is not None]
    if not movable:
        raise TargetFolderError(
            f"{model.path}: no body moves on a hinge or slide joint, so nothing can be pushed or pulled "
            "(a target needs at least one door or drawer: a <body> with a <joint type='hinge'|'slide'>)"
        )
    for b in movable:
        if model.bodies[b.parent].joint is not None:
            raise TargetFolderError(
                f"{model.path}: body {b.name!r} moves on body {b.parent!r}, which moves too; a target's "
                "doors and drawers hang on its fixed body (nested moving parts are not read)"
            )
    links = []
    for name, body in model.bodies.items():
        if body.parent is None or body.joint is not None:
            # Copies, so that the model read stays in its own frames.
            pieces = [
                Geom(g.mesh.copy().apply_transform(poses[name]), g.name, g.body, g.handle_by_name)
                for g in body.geoms
            ]
            links.append(_Link(name, body, poses[name], pieces, [False] * len(pieces)))
    if not any(link.pieces for link in links if link.body.joint is not None):
        raise TargetFolderError(f"{model.path}: no movable body has collision geometry")
    if not links[0].pieces:
        raise TargetFolderError(
            f"{model.path}: the fixed body has no collision geometry (nothing holds the parts)"
        )
    declared = [str(h) for h in declarations.get("handles", [])]
    known = {g.name for link in links for g in link.pieces} | {g.body for link in links for g in link.pieces}
    unknown = [h for h in declared if h not in known]
    if unknown:
        raise TargetFolderError(
            f"{model.path.parent / DECLARATION_FILE}: handles {unknown} name no collision geom or body of "
            f"{model.path.name} (names: {sorted(known)[:12]})"
        )
    front, front_rule = _front(links, declarations.get("front"))
    # Turned front to -x, then moved so the closed state's bounding box is centred in xy and stands on
    # z = 0: the frame of every procedural target, which the scene's layout (robot, occluders) assumes.
    turn = _turn(front)
    for link in links:
        for g in link.pieces:
            g.mesh.apply_transform(turn)
    lo, hi = trimesh.util.concatenate([g.mesh for link in links for g in link.pieces]).bounds
    shift = trimesh.transformations.translation_matrix([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    for link in links:
        for g in link.pieces:
            g.mesh.apply_transform(shift)
    turn = shift @ turn
    for link in links:
        if link.body.joint is None:
            continue
        by_name = [g.handle_by_name or _handle_name(g.body) and g.body != link.name for g in link.pieces]
        if any(by_name):
            link.handles, link.handle_rule = by_name, "named in the file"
            continue
        by_decl = [g.name in declared or g.body in declared for g in link.pieces]
        if any(by_decl):
            link.handles, link.handle_rule = by_decl, "declared"
            continue
        link.handles = _geometric_handles(link)
        link.handle_rule = "geometry" if any(link.handles) else "none found"
    # ``turn``: the 4x4 placement from the file's frame to the target's (turned, centred, on the ground).
    return {"links": links, "front": front, "front_rule": front_rule, "turn": turn}


def _closed_range(joint: dict[str, Any], axis: np.ndarray) -> tuple[np.ndarray, float, float, bool]:
    """(axis, lower, upper, flipped): a range whose lower end is the closed state 0 where the file's is
    ``[-a, 0]`` (the same motion about the reversed axis)."""
    rng = joint["range"]
    if rng is None:
        return axis, -math.inf, math.inf, False
    lo, hi = rng
    if hi <= 0.0 and lo < 0.0:
        return -axis, -hi, -lo, True
    return axis, lo, hi, False


def write_folder(model: MjcfModel, declarations: dict[str, Any], out: Path) -> None:
    """Write the converted target into ``out`` (an empty folder): URDF, OBJ pieces, semantics, meta."""
    from harness.assets.targets.folder import _fmt, _inertial, _obj_text, _vec
    from harness.assets.targets.parts import Piece

    content = convert(model, declarations)
    links, turn = content["links"], content["turn"]
    (out / "textured_objs").mkdir(parents=True, exist_ok=True)
    names = {link.name: f"link_{i}" for i, link in enumerate(links)}
    urdf = ['<?xml version="1.0"?>', f'<robot name="{model.model}">', '  <link name="base"/>']
    joints, semantics, meta_links = [], [], {}
    for i, link in enumerate(links):
        lname = names[link.name]
        if link.body.joint is None:
            anchor, axis = np.zeros(3), None
        else:
            j = link.body.joint
            frame = turn @ link.world
            anchor = trimesh.transform_points(j["pos"][None], frame)[0]
            axis = frame[:3, :3] @ j["axis"]
        urdf.append(f'  <link name="{lname}">')
        objs = []
        for k, (g, handle) in enumerate(zip(link.pieces, link.handles, strict=True)):
            kind = "handle" if handle else "piece"
            fname = f"textured_objs/{lname}_{kind}_{k}.obj"
            local = g.mesh.copy().apply_translation(-anchor)
            (out / fname).write_text(_obj_text(local))
            objs.append(fname)
            tag = f"{kind}-{k}"
            geo = f'<origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="{fname}"/></geometry>'
            urdf.append(f'    <visual name="{tag}">{geo}</visual>')
            urdf.append(f'    <collision name="{tag}">{geo}</collision>')
        pieces = [
            Piece(g.mesh, "handle" if h else "board") for g, h in zip(link.pieces, link.handles, strict=True)
        ]
        mass, com, inertia = _inertial(pieces, anchor)
        urdf.append(
            f'    <inertial><origin xyz="{_vec(com)}" rpy="0 0 0"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{inertia[0, 0]:.6g}" ixy="{inertia[0, 1]:.6g}" ixz="{inertia[0, 2]:.6g}" '
            f'iyy="{inertia[1, 1]:.6g}" iyz="{inertia[1, 2]:.6g}" izz="{inertia[2, 2]:.6g}"/></inertial>'
        )
        urdf.append("  </link>")
        info: dict[str, Any] = {"mjcf_body": link.name, "objs": objs}
        if axis is None:
            joints.append(
                f'  <joint name="joint_{i}" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/>'
                f'<parent link="base"/><child link="{lname}"/></joint>'
            )
            semantics.append(f"{lname} heavy furniture_body")
            info.update(kind="body", joint_type="fixed", semantic="furniture_body")
        else:
            j = link.body.joint
            axis, lower, upper, flipped = _closed_range(j, axis)
            jtype = "revolute" if j["type"] == "hinge" else "prismatic"
            if not math.isfinite(lower):
                jtype = "continuous" if jtype == "revolute" else jtype
            kind = _kind(jtype, axis)
            limit = ""
            if math.isfinite(lower):
                effort, vel = (100, 1.0) if jtype == "prismatic" else (100, 3.0)
                limit = (
                    f'<limit lower="{_fmt(lower)}" upper="{_fmt(upper)}" effort="{effort}" velocity="{vel}"/>'
                )
            joints.append(
                f'  <joint name="joint_{i}" type="{jtype}"><origin xyz="{_vec(anchor)}" rpy="0 0 0"/>'
                f'<parent link="link_0"/><child link="{lname}"/><axis xyz="{_vec(axis)}"/>{limit}</joint>'
            )
            semantic = "drawer" if kind == "drawer" else "door"
            semantics.append(f"{lname} {'hinge' if jtype != 'prismatic' else 'slider'} {semantic}")
            info.update(
                kind=kind,
                joint=f"joint_{i}",
                mjcf_joint=j["name"],
                joint_type=jtype,
                semantic=semantic,
                range=[round(lower, 6), round(upper, 6)] if math.isfinite(lower) else None,
                file_range=j["range"],
                range_flipped=flipped,
                axis=[round(float(a), 6) for a in axis],
                origin=[round(float(a), 6) for a in anchor],
                handle_rule=link.handle_rule,
                handle_objs=[f for f, h in zip(objs, link.handles, strict=True) if h],
            )
        meta_links[lname] = info
    urdf += joints
    urdf.append("</robot>")
    (out / "mobility.urdf").write_text("\n".join(urdf) + "\n")
    (out / "semantics.txt").write_text("\n".join(semantics) + "\n")
    meta = {
        "format": "mjcf",
        "mjcf_version": MJCF_VERSION,
        "source": str(model.path.resolve()),
        "model": model.model,
        "category": str(declarations.get("category") or model.model).lower(),
        "front": content["front"],
        "front_rule": content["front_rule"],
        "notes": model.notes,
        "links": meta_links,
    }
    (out / "meta.json").write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")


def _kind(jtype: str, axis: np.ndarray) -> str:
    """``door`` (a vertical hinge), ``flip_door`` (a horizontal one), ``drawer`` (sliding out along the
    front normal) or ``slide_door`` (sliding sideways or up)."""
    if jtype != "prismatic":
        return "door" if abs(axis[2]) > 0.7 else "flip_door"
    return "drawer" if abs(axis[0]) > 0.7 else "slide_door"


def _digest(model_path: Path, files: list[Path]) -> str:
    h = hashlib.sha256(f"mjcf v{MJCF_VERSION}".encode())
    for f in files:
        h.update(str(f.name).encode())
        h.update(f.read_bytes())
    decl = model_path.parent / DECLARATION_FILE
    if decl.is_file():
        h.update(decl.read_bytes())
    return h.hexdigest()[:16]


def mjcf_folder(path: Path | str, cache: Path | None = None) -> Path:
    """The converted target folder of MJCF file ``path`` in the asset cache (made once; module docstring).

    ``cache``: the root of converted folders (default ``<asset cache>/mjcf_targets``). Concurrent
    calls are safe: the folder is written whole and renamed into place.
    """
    from harness.assets.cache import cache_root
    from harness.io import replacing_dir

    path = Path(path)
    model = read_mjcf(path)
    declarations = read_declarations(path)
    root = Path(cache) if cache is not None else cache_root() / "mjcf_targets"
    final = root / f"{path.stem}_{_digest(path, model.files)}"
    if (final / "mobility.urdf").is_file():
        return final
    with replacing_dir(final, complete=lambda p: (p / "mobility.urdf").is_file()) as tmp:
        write_folder(model, declarations, tmp)
    return final
