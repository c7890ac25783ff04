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
"""

from __future__ import annotations

import difflib
import json
import math
import os
import shutil
import tempfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

GENERATOR_VERSION = 2
"""Bumped whenever the geometry of any shape changes; cached folders of another version are rebuilt."""

TARGET_CATEGORIES: tuple[str, ...] = ("cabinet", "table")
"""The procedural target categories."""

TARGET_SPLITS: tuple[str, ...] = ("train", "test")
"""Split names; within a category, ids ``0 .. ntrain-1`` are train, the following ones test."""

SPLIT_COUNTS: dict[str, dict[str, int]] = {
    "cabinet": {"train": 40, "test": 20},
    "table": {"train": 20, "test": 10},
}
"""Number of shapes per category and split."""

CACHE_ENV_VAR = "ENVAWARE_CACHE"
"""Environment variable naming the cache root (default ``~/.cache/envaware``)."""

WOOD_DENSITY = 600.0
"""kg / m^3 of boards, fronts and legs."""
HANDLE_DENSITY = 2700.0
"""kg / m^3 of handles (aluminium)."""
JOINT_DAMPING = 10.0
"""Damping of every door and drawer joint (docs/PROTOCOL.md section 2; stiffness 0)."""
FLIP_DOOR_FRICTION = 0.5
"""Joint friction that holds a flip-down door where it is put (gravity opens it otherwise).

SAPIEN 3.0.3's URDF loader reads ``<dynamics friction>`` but never applies it (PhysX keeps its
default coefficient 0.05), so a scene builder must call ``joint.set_friction`` with the value that
meta.json lists per link (``joint_friction``).
"""

_DOOR_RANGE = (1.4, 1.9)
_FLIP_RANGE = (1.3, math.pi / 2)
_DRAWER_RANGE_FRAC = (0.6, 0.9)
_SWEEP_STEPS = 12


# --------------------------------------------------------------------------------------------
# ids and splits


def _check_category(category: str) -> str:
    if category in TARGET_CATEGORIES:
        return category
    close = difflib.get_close_matches(str(category), TARGET_CATEGORIES, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise ValueError(f"unknown target category {category!r}{hint} (known: {', '.join(TARGET_CATEGORIES)})")


def num_target_shapes(category: str) -> int:
    """Number of shapes of ``category`` over all splits."""
    return sum(SPLIT_COUNTS[_check_category(category)].values())


def target_shape_ids(category: str, split: str) -> range:
    """The shape ids of ``category`` in ``split`` (``train`` or ``test``)."""
    counts = SPLIT_COUNTS[_check_category(category)]
    if split not in TARGET_SPLITS:
        close = difflib.get_close_matches(str(split), TARGET_SPLITS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown split {split!r}{hint} (known: {', '.join(TARGET_SPLITS)})")
    ntrain = counts["train"]
    return range(0, ntrain) if split == "train" else range(ntrain, ntrain + counts["test"])


def _check_shape_id(category: str, shape_id: int) -> int:
    total = num_target_shapes(category)
    if isinstance(shape_id, bool) or not isinstance(shape_id, int | np.integer) or not 0 <= shape_id < total:
        raise ValueError(f"{category} shape id {shape_id!r} out of range: valid ids are 0..{total - 1}")
    return int(shape_id)


def target_split_of(category: str, shape_id: int) -> str:
    """The split (``train`` / ``test``) that shape ``shape_id`` of ``category`` belongs to."""
    shape_id = _check_shape_id(_check_category(category), shape_id)
    return "train" if shape_id < SPLIT_COUNTS[category]["train"] else "test"


def target_name(category: str, shape_id: int, scale: float = 1.0) -> str:
    """The folder name of a target: ``<category>_<shape_id:03d>`` (plus ``_x<scale>`` when scaled)."""
    name = f"{_check_category(category)}_{_check_shape_id(category, shape_id):03d}"
    return name if scale == 1.0 else f"{name}_x{scale:.3f}"


def target_rng(category: str, shape_id: int) -> np.random.Generator:
    """The generator that draws every random choice of one target."""
    seq = np.random.SeedSequence([zlib.crc32(category.encode()), int(shape_id)])
    return np.random.default_rng(seq)


# --------------------------------------------------------------------------------------------
# the in-memory description of a target


@dataclass
class Piece:
    """One convex collision piece, in the object frame of the closed target."""

    mesh: trimesh.Trimesh
    kind: str
    """``board``, ``top``, ``leg``, ``front``, ``box``, ``handle``..."""

    @property
    def handle(self) -> bool:
        """Whether the piece is part of a handle."""
        return self.kind == "handle"


@dataclass
class Part:
    """One link of the target: the static body, a door, a flip-down door or a drawer."""

    kind: str
    """``body``, ``door``, ``flip_door`` or ``drawer``."""
    pieces: list[Piece] = field(default_factory=list)
    joint_type: str = "fixed"
    """URDF joint type of the link's parent joint: ``fixed``, ``revolute`` or ``prismatic``."""
    anchor: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """The joint's point (on the hinge axis / drawer front centre) in the object frame; the link origin."""
    axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    """Joint axis (object frame = link frame orientation); positive motion opens."""
    lower: float = 0.0
    upper: float = 0.0
    hinge_side: str | None = None
    """``left`` / ``right`` (viewer's) for doors, ``bottom`` for flip-down doors, None otherwise."""

    @property
    def movable(self) -> bool:
        """Whether the part moves (a door or a drawer)."""
        return self.joint_type != "fixed"

    @property
    def friction(self) -> float:
        """Joint friction coefficient meant for this part's joint."""
        return FLIP_DOOR_FRICTION if self.kind == "flip_door" else 0.0

    @property
    def semantic(self) -> str:
        """PartNet-Mobility semantic label."""
        return {"body": "furniture_body", "drawer": "drawer"}.get(self.kind, "door")

    @property
    def semantic_joint(self) -> str:
        """PartNet-Mobility joint word of semantics.txt (``hinge``, ``slider``, ``heavy``)."""
        return {"revolute": "hinge", "prismatic": "slider"}.get(self.joint_type, "heavy")

    def motion(self, q: float) -> np.ndarray:
        """The 4x4 transform (object frame) that moves the closed part to joint value ``q``."""
        if self.joint_type == "revolute":
            rot = trimesh.transformations.rotation_matrix(q, self.axis, point=self.anchor)
            return rot
        if self.joint_type == "prismatic":
            return trimesh.transformations.translation_matrix(self.axis * q)
        return np.eye(4)


@dataclass
class TargetSpec:
    """A generated target before it is written: its parts and a summary of its layout."""

    category: str
    shape_id: int
    parts: list[Part]
    """``parts[0]`` is the body (``link_0``); the others are ``link_1`` ...."""
    layout: str
    """Name of the layout template (``dresser``, ``kitchen``, ...)."""
    dims: dict[str, float]
    """Main dimensions drawn (width, depth, height...)."""
    scale: float = 1.0
    """Uniform scale applied to the generated shape (1: the generator's real-world sizes)."""

    def bounds(self) -> np.ndarray:
        """Closed-state (2, 3) bounds of every piece."""
        pts = np.concatenate([p.mesh.vertices for part in self.parts for p in part.pieces])
        return np.stack([pts.min(axis=0), pts.max(axis=0)])


# --------------------------------------------------------------------------------------------
# primitives


def _box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> trimesh.Trimesh:
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    if np.any(hi_a - lo_a <= 1e-6):
        raise AssertionError(f"degenerate box {lo} {hi}")  # a generator bug, never user input
    return trimesh.creation.box(
        extents=hi_a - lo_a, transform=trimesh.transformations.translation_matrix((lo_a + hi_a) / 2)
    )


def _cylinder(
    p0: tuple[float, float, float], p1: tuple[float, float, float], radius: float, sections: int = 12
) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, segment=np.array([p0, p1], float), sections=sections)


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _pick(rng: np.random.Generator, options: list | tuple, p: list[float] | None = None):
    if p is not None:
        p = np.asarray(p, float) / np.sum(p)
    return options[int(rng.choice(len(options), p=p))]


# --------------------------------------------------------------------------------------------
# handles


@dataclass
class _HandleStyle:
    kind: str  # bar | u_pull | knob
    protrusion: float
    bar_radius: float
    section: float
    overhang: float
    knob_radius: float
    stem_radius: float
    head_length: float
    length_door: float
    length_drawer: float
    edge_inset: float

    @staticmethod
    def draw(rng: np.random.Generator) -> _HandleStyle:
        p = _u(rng, 0.02, 0.04)
        return _HandleStyle(
            kind=_pick(rng, ("bar", "u_pull", "knob"), [0.4, 0.35, 0.25]),
            protrusion=p,
            bar_radius=_u(rng, 0.005, min(0.009, p / 4)),
            section=_u(rng, 0.008, 0.013),
            overhang=_u(rng, 0.01, 0.025),
            knob_radius=_u(rng, 0.012, 0.02),
            stem_radius=_u(rng, 0.005, 0.008),
            head_length=_u(rng, 0.008, 0.014),
            length_door=_u(rng, 0.1, 0.3),
            length_drawer=_u(rng, 0.08, 0.24),
            edge_inset=_u(rng, 0.035, 0.055),
        )


def _handle_pieces(
    style: _HandleStyle, xf: float, cy: float, cz: float, along: str, length: float
) -> list[Piece]:
    """A handle on a front whose face is the plane x = xf, centred at (cy, cz), protruding to -x."""
    p = style.protrusion
    back = xf + 0.002  # sink the feet 2 mm into the front so the handle visibly attaches
    out = xf - p
    meshes: list[trimesh.Trimesh] = []
    if style.kind == "knob":
        meshes.append(_cylinder((back, cy, cz), (out + style.head_length, cy, cz), style.stem_radius))
        meshes.append(_cylinder((out + style.head_length, cy, cz), (out, cy, cz), style.knob_radius, 16))
        return [Piece(m, "handle") for m in meshes]
    d = np.array([0.0, 1.0, 0.0]) if along == "y" else np.array([0.0, 0.0, 1.0])
    centre = np.array([0.0, cy, cz])
    if style.kind == "bar":
        r = style.bar_radius
        xb = out + r
        a = centre - d * length / 2
        b = centre + d * length / 2
        meshes.append(_cylinder((xb, *a[1:]), (xb, *b[1:]), r))
        for s in (-1, 1):
            c = centre + s * d * (length / 2 - style.overhang)
            meshes.append(_cylinder((back, *c[1:]), (xb, *c[1:]), 0.7 * r))
    else:  # u_pull: two square legs at the ends and a square cross bar
        s_ = style.section
        half = np.where(d > 0, length / 2, s_ / 2)
        lo = centre - half
        hi = centre + half
        meshes.append(_box((out, lo[1], lo[2]), (out + s_, hi[1], hi[2])))
        for sgn in (-1, 1):
            c = centre + sgn * d * (length / 2 - s_ / 2)
            lo_leg = (out + s_ - 0.001, c[1] - s_ / 2, c[2] - s_ / 2)
            meshes.append(_box(lo_leg, (back, c[1] + s_ / 2, c[2] + s_ / 2)))
    return [Piece(m, "handle") for m in meshes]


# --------------------------------------------------------------------------------------------
# cases: a box of boards whose front is divided into cells holding doors and drawers


@dataclass
class _Leaf:
    kind: str  # drawer | door | double_door | flip_door | open
    hinge: str = "left"


@dataclass
class _Split:
    axis: str  # "y" (children from -y to +y) or "z" (children bottom to top)
    sizes: list[float]
    children: list[_Split | _Leaf]


@dataclass
class _Style:
    board: float
    front: float
    gap: float
    handle: _HandleStyle
    drawer_depth: float
    drawer_wall: float
    shelves: bool


class _CaseBuilder:
    """Builds the boards of one case into the body and its fronts into new parts."""

    def __init__(self, rng: np.random.Generator, style: _Style, body: Part, parts: list[Part]):
        self.rng, self.style, self.body, self.parts = rng, style, body, parts

    def build(
        self,
        x0: float,
        x1: float,
        y0: float,
        y1: float,
        z0: float,
        z1: float,
        layout: _Split | _Leaf,
        *,
        top: bool = True,
        bottom: bool = True,
    ) -> None:
        """A case occupying [x0, x1] x [y0, y1] x [z0, z1], front at x = x0."""
        t = self.style.board
        self.x0, self.xb = x0, x1 - t  # xb: front face of the back board
        add = self.body.pieces.append
        add(Piece(_box((x1 - t, y0, z0), (x1, y1, z1)), "board"))
        add(Piece(_box((x0, y0, z0), (x1 - t, y0 + t, z1)), "board"))
        add(Piece(_box((x0, y1 - t, z0), (x1 - t, y1, z1)), "board"))
        cz0, cz1 = z0, z1
        if bottom:
            add(Piece(_box((x0, y0 + t, z0), (x1 - t, y1 - t, z0 + t)), "board"))
            cz0 = z0 + t
        if top:
            add(Piece(_box((x0, y0 + t, z1 - t), (x1 - t, y1 - t, z1)), "board"))
            cz1 = z1 - t
        self._fill(layout, y0 + t, y1 - t, cz0, cz1)

    def _fill(self, node: _Split | _Leaf, y0: float, y1: float, z0: float, z1: float) -> None:
        if isinstance(node, _Leaf):
            self._leaf(node, y0, y1, z0, z1)
            return
        t = self.style.board
        n = len(node.children)
        lo, hi = (y0, y1) if node.axis == "y" else (z0, z1)
        avail = hi - lo - (n - 1) * t
        sizes = np.asarray(node.sizes, float)
        sizes = sizes / sizes.sum() * avail
        c = lo
        for i, child in enumerate(node.children):
            a, b = c, c + sizes[i]
            if node.axis == "y":
                self._fill(child, a, b, z0, z1)
                if i < n - 1:
                    self.body.pieces.append(Piece(_box((self.x0, b, z0), (self.xb, b + t, z1)), "board"))
            else:
                self._fill(child, y0, y1, a, b)
                if i < n - 1:
                    self.body.pieces.append(Piece(_box((self.x0, y0, b), (self.xb, y1, b + t)), "board"))
            c = b + t

    # -- leaves

    def _leaf(self, leaf: _Leaf, y0: float, y1: float, z0: float, z1: float) -> None:
        g = self.style.gap
        if leaf.kind == "drawer":
            self._drawer(y0, y1, z0, z1)
        elif leaf.kind == "door":
            self._door(y0 + g, y1 - g, z0 + g, z1 - g, leaf.hinge)
        elif leaf.kind == "double_door":
            ym = (y0 + y1) / 2
            self._door(y0 + g, ym - g, z0 + g, z1 - g, "right")
            self._door(ym + g, y1 - g, z0 + g, z1 - g, "left")
        elif leaf.kind == "flip_door":
            self._flip_door(y0 + g, y1 - g, z0 + g, z1 - g)
        if leaf.kind in ("door", "double_door", "open") and self.style.shelves and z1 - z0 > 0.32:
            # A shelf set back behind the door's swept volume (a door never reaches past x0 + front).
            zs = (z0 + z1) / 2 - self.style.board / 2
            xs = self.x0 + self.style.front + 0.02
            self.body.pieces.append(
                Piece(_box((xs, y0, zs), (self.xb, y1, zs + 0.8 * self.style.board)), "board")
            )

    def _door(self, y0: float, y1: float, z0: float, z1: float, hinge: str) -> None:
        st, x0 = self.style, self.x0
        part = Part(kind="door", joint_type="revolute", hinge_side=hinge)
        part.pieces.append(Piece(_box((x0, y0, z0), (x0 + st.front, y1, z1)), "front"))
        # Right hinge (viewer's right, -y edge): the door spans +y from the axis, +z opens it outwards.
        if hinge == "right":
            part.anchor = np.array([x0, y0, z0])
            part.axis = np.array([0.0, 0.0, 1.0])
        else:
            part.anchor = np.array([x0, y1, z0])
            part.axis = np.array([0.0, 0.0, -1.0])
        part.upper = _u(self.rng, *_DOOR_RANGE)
        h, w = z1 - z0, y1 - y0
        hs = st.handle
        inset = min(hs.edge_inset, 0.3 * w)
        cy = y1 - inset if hinge == "right" else y0 + inset
        if hs.kind == "knob":
            length = 0.0
        else:
            length = min(hs.length_door, 0.6 * h)
        frac = self.rng.uniform(0.45, 0.8)
        margin = length / 2 + 0.03
        cz = float(np.clip(z0 + frac * h, z0 + margin, z1 - margin))
        part.pieces += _handle_pieces(hs, x0, cy, cz, "z", length)
        self.parts.append(part)

    def _flip_door(self, y0: float, y1: float, z0: float, z1: float) -> None:
        st, x0 = self.style, self.x0
        part = Part(kind="flip_door", joint_type="revolute", hinge_side="bottom")
        part.pieces.append(Piece(_box((x0, y0, z0), (x0 + st.front, y1, z1)), "front"))
        # About -y, a door standing on its bottom edge tips its top edge towards -x.
        part.anchor = np.array([x0, (y0 + y1) / 2, z0])
        part.axis = np.array([0.0, -1.0, 0.0])
        part.upper = _u(self.rng, *_FLIP_RANGE)
        hs = st.handle
        length = 0.0 if hs.kind == "knob" else min(hs.length_drawer, 0.6 * (y1 - y0))
        cz = z1 - max(hs.edge_inset, hs.knob_radius + 0.015)
        part.pieces += _handle_pieces(hs, x0, (y0 + y1) / 2, cz, "y", length)
        self.parts.append(part)

    def _drawer(self, y0: float, y1: float, z0: float, z1: float) -> None:
        st, x0, g = self.style, self.x0, self.style.gap
        part = Part(kind="drawer", joint_type="prismatic", axis=np.array([-1.0, 0.0, 0.0]))
        fy0, fy1, fz0, fz1 = y0 + g, y1 - g, z0 + g, z1 - g
        part.pieces.append(Piece(_box((x0, fy0, fz0), (x0 + st.front, fy1, fz1)), "front"))
        # The box: bottom, two sides and a back behind the front, clear of the opening on all sides.
        bx0 = x0 + st.front - 0.001
        avail = self.xb - 0.01 - bx0
        depth = max(0.1, st.drawer_depth * avail)
        bx1 = bx0 + depth
        by0, by1 = fy0 + 0.004, fy1 - 0.004
        bz0 = fz0 + 0.003
        bz1 = bz0 + self.rng.uniform(0.65, 0.9) * (fz1 - 0.003 - bz0)
        w = st.drawer_wall
        part.pieces.append(Piece(_box((bx0, by0, bz0), (bx1, by1, bz0 + w)), "box"))
        part.pieces.append(Piece(_box((bx0, by0, bz0 + w), (bx1, by0 + w, bz1)), "box"))
        part.pieces.append(Piece(_box((bx0, by1 - w, bz0 + w), (bx1, by1, bz1)), "box"))
        part.pieces.append(Piece(_box((bx1 - w, by0 + w, bz0 + w), (bx1, by1 - w, bz1)), "box"))
        part.anchor = np.array([x0, (fy0 + fy1) / 2, (fz0 + fz1) / 2])
        part.upper = _u(self.rng, *_DRAWER_RANGE_FRAC) * depth
        hs = st.handle
        fw, fh = fy1 - fy0, fz1 - fz0
        cy, cz = (fy0 + fy1) / 2, (fz0 + fz1) / 2
        if fh > 0.25:  # tall drawers carry their handle in the upper part
            cz = fz1 - min(0.3 * fh, 0.1)
        if hs.kind == "knob":
            ys = [cy - fw / 4, cy + fw / 4] if fw > 0.5 else [cy]
            for yk in ys:
                part.pieces += _handle_pieces(hs, x0, yk, cz, "y", 0.0)
        else:
            part.pieces += _handle_pieces(hs, x0, cy, cz, "y", min(hs.length_drawer, 0.6 * fw))
        self.parts.append(part)


def _draw_style(rng: np.random.Generator, *, drawer_depth: tuple[float, float]) -> _Style:
    return _Style(
        board=_u(rng, 0.015, 0.02),
        front=_u(rng, 0.015, 0.022),
        gap=_u(rng, 0.003, 0.005),
        handle=_HandleStyle.draw(rng),
        drawer_depth=_u(rng, *drawer_depth),
        drawer_wall=0.01,
        shelves=bool(rng.random() < 0.6),
    )


# --------------------------------------------------------------------------------------------
# layouts


def _equalish(rng: np.random.Generator, n: int, spread: float = 0.15) -> list[float]:
    return list(1.0 + rng.uniform(-spread, spread, size=n))


def _doors_leaf(rng: np.random.Generator, width: float, *, outer: str | None = None) -> _Leaf:
    """One door or a double door for an opening of ``width``; ``outer`` forces the hinge side."""
    if width > 0.5 and (width > 0.75 or rng.random() < 0.6):
        return _Leaf("double_door")
    return _Leaf("door", hinge=outer or _pick(rng, ("left", "right")))


def _drawer_row(rng: np.random.Generator, width: float) -> _Split | _Leaf:
    n = 1
    if width > 0.55 and rng.random() < 0.5:
        n = 2
    if width > 0.85 and rng.random() < 0.3:
        n = 3
    if n == 1:
        return _Leaf("drawer")
    return _Split("y", _equalish(rng, n, 0.05), [_Leaf("drawer") for _ in range(n)])


def _cabinet_layout(rng: np.random.Generator, iw: float, ih: float) -> tuple[str, _Split | _Leaf]:
    """A layout template for an opening area of inner width ``iw`` and inner height ``ih``."""
    options = ["dresser", "doors", "kitchen", "nightstand"]
    weights = [0.25, 0.25, 0.25, 0.15]
    if iw > 0.6 and ih > 0.45:
        options.append("columns")
        weights.append(0.2)
    if ih > 0.45:
        options.append("flip")
        weights.append(0.15)
    kind = _pick(rng, options, weights)
    if kind == "dresser":
        n = int(np.clip(round(ih / _u(rng, 0.15, 0.25)), 1, 5))
        grad = _u(rng, 0.0, 0.35)
        sizes = [1.0 + grad * (n - 1 - i) / max(1, n - 1) for i in range(n)]
        rows = [
            _drawer_row(rng, iw) if i == n - 1 or rng.random() < 0.3 else _Leaf("drawer") for i in range(n)
        ]
        return kind, _Split("z", sizes, rows) if n > 1 else rows[0]
    if kind == "doors":
        if ih > 0.7 and rng.random() < 0.4:
            return kind, _Split("z", _equalish(rng, 2), [_doors_leaf(rng, iw), _doors_leaf(rng, iw)])
        if iw > 0.7 and rng.random() < 0.5:
            return kind, _Split("y", [1, 1], [_Leaf("door", "right"), _Leaf("door", "left")])
        return kind, _doors_leaf(rng, iw)
    if kind == "kitchen":
        top = min(_u(rng, 0.12, 0.2), 0.4 * ih)
        return kind, _Split("z", [ih - top, top], [_doors_leaf(rng, iw), _drawer_row(rng, iw)])
    if kind == "nightstand":
        top = min(_u(rng, 0.12, 0.2), 0.45 * ih)
        lower = _pick(rng, (_Leaf("door", _pick(rng, ("left", "right"))), _Leaf("drawer"), _Leaf("open")))
        if ih - top < 0.2 and lower.kind == "door":
            lower = _Leaf("drawer")
        return kind, _Split("z", [ih - top, top], [lower, _Leaf("drawer")])
    if kind == "columns":
        f = _u(rng, 0.4, 0.6)
        n = int(np.clip(round(ih / _u(rng, 0.15, 0.25)), 2, 4))
        stack = _Split("z", _equalish(rng, n, 0.1), [_Leaf("drawer") for _ in range(n)])
        if rng.random() < 0.5:
            return kind, _Split("y", [f, 1 - f], [_Leaf("door", "right"), stack])
        return kind, _Split("y", [f, 1 - f], [stack, _Leaf("door", "left")])
    # flip: a flip-down door above doors or drawers
    top = min(_u(rng, 0.18, 0.4), 0.5 * ih)
    lower = _doors_leaf(rng, iw) if rng.random() < 0.5 else _drawer_row(rng, iw)
    return kind, _Split("z", [ih - top, top], [lower, _Leaf("flip_door")])


# --------------------------------------------------------------------------------------------
# categories


def _make_cabinet(rng: np.random.Generator) -> tuple[list[Part], str, dict[str, float]]:
    width, depth, height = _u(rng, 0.45, 1.0), _u(rng, 0.35, 0.55), _u(rng, 0.4, 1.0)
    style = _draw_style(rng, drawer_depth=(0.8, 0.97))
    body = Part(kind="body")
    parts: list[Part] = [body]
    x_front, x_back = -depth / 2, depth / 2
    y0, y1 = -width / 2, width / 2
    base = _pick(rng, ("none", "plinth", "feet"), [0.3, 0.45, 0.25])
    zp = 0.0
    if base == "plinth":
        zp = _u(rng, 0.04, 0.1)
        recess = _u(rng, 0.02, 0.05)
        plinth = _box((x_front + recess, y0 + 0.01, 0.0), (x_back - 0.01, y1 - 0.01, zp))
        body.pieces.append(Piece(plinth, "plinth"))
    elif base == "feet":
        zp = _u(rng, 0.03, 0.1)
        r = _u(rng, 0.015, 0.025)
        for fx in (x_front + r + 0.01, x_back - r - 0.01):
            for fy in (y0 + r + 0.01, y1 - r - 0.01):
                body.pieces.append(Piece(_cylinder((fx, fy, 0.0), (fx, fy, zp), r, 16), "foot"))
    z_top = height
    counter = rng.random() < 0.35
    x_case = x_front
    if counter:
        tc = _u(rng, 0.02, 0.035)
        overhang = _u(rng, 0.0, 0.015)
        z_top = height - tc
        x_case = x_front + overhang
        body.pieces.append(Piece(_box((x_front, y0, z_top), (x_back, y1, height)), "top"))
    t = style.board
    iw, ih = width - 2 * t, (z_top - zp) - 2 * t
    layout_name, layout = _cabinet_layout(rng, iw, ih)
    _CaseBuilder(rng, style, body, parts).build(x_case, x_back, y0, y1, zp, z_top, layout)
    dims = {"width": width, "depth": depth, "height": height, "plinth": zp}
    return parts, layout_name, dims


def _make_table(rng: np.random.Generator) -> tuple[list[Part], str, dict[str, float]]:
    width, depth, height = _u(rng, 0.8, 1.3), _u(rng, 0.5, 0.8), _u(rng, 0.55, 0.8)
    style = _draw_style(rng, drawer_depth=(0.6, 0.95))
    body = Part(kind="body")
    parts: list[Part] = [body]
    tt = _u(rng, 0.025, 0.04)
    ls = _u(rng, 0.04, 0.065)
    li = _u(rng, 0.0, 0.015)  # top overhang past the legs (less than the handle protrusion)
    z_under = height - tt
    body.pieces.append(Piece(_box((-depth / 2, -width / 2, z_under), (depth / 2, width / 2, height)), "top"))
    round_legs = rng.random() < 0.35
    xs = (-depth / 2 + li, depth / 2 - li - ls)
    ys = (-width / 2 + li, width / 2 - li - ls)
    for lx in xs:
        for ly in ys:
            if round_legs:
                c = (lx + ls / 2, ly + ls / 2)
                body.pieces.append(Piece(_cylinder((*c, 0.0), (*c, z_under), ls / 2, 16), "leg"))
            else:
                body.pieces.append(Piece(_box((lx, ly, 0.0), (lx + ls, ly + ls, z_under)), "leg"))
    # Aprons between the legs (back and sides); the front carries the drawer case.
    ta = 0.018
    hz = _u(rng, 0.12, 0.17)  # height of the drawer zone under the top
    ha = _u(rng, 0.06, hz)
    za = z_under - ha
    inner_y0, inner_y1 = -width / 2 + li + ls, width / 2 - li - ls
    inner_x0, inner_x1 = -depth / 2 + li + ls, depth / 2 - li - ls
    xo = depth / 2 - li - 0.005
    body.pieces.append(Piece(_box((xo - ta, inner_y0, za), (xo, inner_y1, z_under)), "board"))
    for sgn in (-1, 1):
        yo = sgn * (width / 2 - li - 0.005)
        ya, yb = sorted((yo, yo - sgn * ta))
        body.pieces.append(Piece(_box((inner_x0, ya, za), (inner_x1, yb, z_under)), "board"))
    x_front = -depth / 2 + li
    x_back = xo - ta
    pedestal = width > 0.9 and rng.random() < 0.45
    case_y0, case_y1 = inner_y0, inner_y1
    if not pedestal and rng.random() < 0.5:
        cw = (inner_y1 - inner_y0) * _u(rng, 0.5, 0.85)
        case_y0, case_y1 = -cw / 2, cw / 2
        for a, b in ((inner_y0, case_y0), (case_y1, inner_y1)):
            body.pieces.append(Piece(_box((x_front, a, za), (x_front + ta, b, z_under)), "board"))
    cw = case_y1 - case_y0
    n = int(np.clip(rng.integers(1, 4), 1, max(1, int(cw // 0.3))))
    drawers: _Split | _Leaf = _Leaf("drawer")
    if n > 1:
        drawers = _Split("y", _equalish(rng, n, 0.05), [_Leaf("drawer") for _ in range(n)])
    builder = _CaseBuilder(rng, style, body, parts)
    builder.build(x_front, x_back, case_y0, case_y1, z_under - hz, z_under, drawers, top=False)
    layout_name = f"table_{n}drawer"
    if pedestal:
        side = _pick(rng, ("left", "right"))
        pw = min(_u(rng, 0.3, 0.45), 0.5 * (inner_y1 - inner_y0))
        py0, py1 = (inner_y1 - pw, inner_y1) if side == "left" else (inner_y0, inner_y0 + pw)
        zb = _u(rng, 0.0, 0.05)
        p_ih = (z_under - hz - zb) - 2 * style.board
        door = _Leaf("door", hinge=side if rng.random() < 0.7 else ("right" if side == "left" else "left"))
        lay: _Split | _Leaf = door
        if p_ih > 0.4 and rng.random() < 0.35:
            lay = _Split("z", [p_ih - 0.14, 0.14], [door, _Leaf("drawer")])
        builder.build(x_front, x_back, py0, py1, zb, z_under - hz, lay)
        layout_name += f"_pedestal_{side}"
    dims = {"width": width, "depth": depth, "height": height, "top": tt, "leg": ls}
    return parts, layout_name, dims


_MAKERS = {"cabinet": _make_cabinet, "table": _make_table}


# --------------------------------------------------------------------------------------------
# collision sweep


def _fcl_objects(meshes: list[trimesh.Trimesh]):
    import fcl

    objs = []
    for m in meshes:
        faces = np.hstack([np.full((len(m.faces), 1), 3), m.faces]).astype(np.int64).ravel()
        objs.append(fcl.CollisionObject(fcl.Convex(np.asarray(m.vertices, float), len(m.faces), faces)))
    return objs


def parts_collide(moving: list[trimesh.Trimesh], others: list[trimesh.Trimesh]) -> bool:
    """Whether any convex mesh of ``moving`` touches any of ``others`` (exact convex tests, python-fcl)."""
    import fcl

    if not moving or not others:
        return False
    lo = np.stack([m.bounds[0] for m in others])
    hi = np.stack([m.bounds[1] for m in others])
    fcl_others: dict[int, object] = {}
    for m, obj in zip(moving, _fcl_objects(moving), strict=True):
        cand = np.nonzero(np.all(lo <= m.bounds[1], axis=1) & np.all(hi >= m.bounds[0], axis=1))[0]
        for j in cand:
            if j not in fcl_others:
                fcl_others[j] = _fcl_objects([others[j]])[0]
            if fcl.collide(obj, fcl_others[j], fcl.CollisionRequest(), fcl.CollisionResult()):
                return True
    return False


def _clamp_ranges(parts: list[Part]) -> None:
    """Sweep each joint over its range against the rest (closed); cut the range before any contact."""
    for i, part in enumerate(parts):
        if not part.movable:
            continue
        others = [p.mesh for j, o in enumerate(parts) if j != i for p in o.pieces]
        closed = [p.mesh for p in part.pieces]
        if parts_collide(closed, others):
            raise AssertionError(f"generator bug: closed {part.kind} {i} touches another part")
        safe = 0.0
        for k in range(1, _SWEEP_STEPS + 1):
            q = part.upper if k == _SWEEP_STEPS else part.upper * k / _SWEEP_STEPS
            moved = [m.copy().apply_transform(part.motion(q)) for m in closed]
            if parts_collide(moved, others):
                break
            safe = q
        if safe < part.upper:
            if safe <= 0.0:
                raise AssertionError(f"generator bug: {part.kind} {i} collides as soon as it opens")
            part.upper = safe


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


def _fmt(x: float) -> str:
    s = f"{x:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _vec(v) -> str:
    return " ".join(_fmt(float(x)) for x in v)


def _obj_text(mesh: trimesh.Trimesh) -> str:
    lines = [f"v {_fmt(v[0])} {_fmt(v[1])} {_fmt(v[2])}" for v in mesh.vertices]
    lines += [f"f {f[0] + 1} {f[1] + 1} {f[2] + 1}" for f in mesh.faces]
    return "\n".join(lines) + "\n"


def _inertial(pieces: list[Piece], origin: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass (link frame) and inertia tensor about it, from the convex pieces."""
    masses, coms, inertias = [], [], []
    for p in pieces:
        rho = HANDLE_DENSITY if p.handle else WOOD_DENSITY
        mp = p.mesh.mass_properties
        masses.append(rho * mp["volume"])
        coms.append(mp["center_mass"])
        inertias.append(rho * mp["inertia"])
    m = np.asarray(masses)
    total = float(m.sum())
    com = (m[:, None] * np.asarray(coms)).sum(axis=0) / total
    inertia = np.zeros((3, 3))
    for mi, ci, ii in zip(m, coms, inertias, strict=True):
        d = np.asarray(ci) - com
        inertia += ii + mi * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return total, com - origin, inertia


def _urdf_text(spec: TargetSpec, objs: dict[int, list[str]]) -> str:
    name = target_name(spec.category, spec.shape_id, spec.scale)
    out = ['<?xml version="1.0"?>', f'<robot name="{name}">', '  <link name="base"/>']
    for i, part in enumerate(spec.parts):
        link = f"link_{i}"
        org = part.anchor
        out.append(f'  <link name="{link}">')
        for fname in objs[i]:
            stem = Path(fname).stem
            tag = stem[len(link) + 1 :].replace("_", "-")  # e.g. handle-3, front-0
            geo = f'<origin xyz="{_vec(-org)}" rpy="0 0 0"/><geometry><mesh filename="{fname}"/></geometry>'
            out.append(f'    <visual name="{tag}">{geo}</visual>')
            out.append(f'    <collision name="{tag}">{geo}</collision>')
        mass, com, inertia = _inertial(part.pieces, org)
        out.append(
            f'    <inertial><origin xyz="{_vec(com)}" rpy="0 0 0"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{inertia[0, 0]:.6g}" ixy="{inertia[0, 1]:.6g}" ixz="{inertia[0, 2]:.6g}" '
            f'iyy="{inertia[1, 1]:.6g}" iyz="{inertia[1, 2]:.6g}" izz="{inertia[2, 2]:.6g}"/></inertial>'
        )
        out.append("  </link>")
    for i, part in enumerate(spec.parts):
        parent = "base" if i == 0 else "link_0"
        jtype = part.joint_type
        out.append(f'  <joint name="joint_{i}" type="{jtype}">')
        out.append(f'    <origin xyz="{_vec(part.anchor)}" rpy="0 0 0"/>')
        out.append(f'    <parent link="{parent}"/>')
        out.append(f'    <child link="link_{i}"/>')
        if part.movable:
            out.append(f'    <axis xyz="{_vec(part.axis)}"/>')
            effort, vel = (100, 1.0) if jtype == "prismatic" else (100, 3.0)
            out.append(
                f'    <limit lower="{_fmt(part.lower)}" upper="{_fmt(part.upper)}" '
                f'effort="{effort}" velocity="{vel}"/>'
            )
            out.append(f'    <dynamics damping="{_fmt(JOINT_DAMPING)}" friction="{_fmt(part.friction)}"/>')
        out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"


def _meta(spec: TargetSpec, objs: dict[int, list[str]]) -> dict:
    bounds = spec.bounds()
    links = {}
    for i, part in enumerate(spec.parts):
        links[f"link_{i}"] = {
            "kind": part.kind,
            "joint": f"joint_{i}",
            "joint_type": part.joint_type,
            "semantic_joint": part.semantic_joint,
            "semantic": part.semantic,
            "range": [round(part.lower, 6), round(part.upper, 6)],
            "axis": [round(float(a), 6) for a in part.axis] if part.movable else None,
            "origin": [round(float(a), 6) for a in part.anchor],
            "hinge_side": part.hinge_side,
            "joint_damping": JOINT_DAMPING if part.movable else 0.0,
            "joint_friction": part.friction,
            "objs": objs[i],
            "handle_objs": [f for f, p in zip(objs[i], part.pieces, strict=True) if p.handle],
        }
    return {
        "format": "partnet-mobility",
        "generator": "envaware procedural targets",
        "generator_version": GENERATOR_VERSION,
        "category": spec.category,
        "shape_id": spec.shape_id,
        "scale": spec.scale,
        "split": target_split_of(spec.category, spec.shape_id),
        "layout": spec.layout,
        "dims": {k: round(v, 6) for k, v in spec.dims.items()},
        "bounds": [[round(float(x), 6) for x in row] for row in bounds],
        "links": links,
    }


def write_target(spec: TargetSpec, folder: Path) -> None:
    """Write ``spec`` into the (new, empty or absent) ``folder`` in PartNet-Mobility layout."""
    folder = Path(folder)
    (folder / "textured_objs").mkdir(parents=True, exist_ok=True)
    objs: dict[int, list[str]] = {}
    for i, part in enumerate(spec.parts):
        counters: dict[str, int] = {}
        objs[i] = []
        for piece in part.pieces:
            k = counters.get(piece.kind, 0)
            counters[piece.kind] = k + 1
            fname = f"textured_objs/link_{i}_{piece.kind}_{k}.obj"
            (folder / fname).write_text(_obj_text(piece.mesh))
            objs[i].append(fname)
    (folder / "mobility.urdf").write_text(_urdf_text(spec, objs))
    sem = [f"link_{i} {p.semantic_joint} {p.semantic}" for i, p in enumerate(spec.parts)]
    (folder / "semantics.txt").write_text("\n".join(sem) + "\n")
    (folder / "meta.json").write_text(json.dumps(_meta(spec, objs), indent=1, sort_keys=True) + "\n")


def _folder_version(folder: Path) -> int | None:
    try:
        return int(json.loads((folder / "meta.json").read_text())["generator_version"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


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
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.tmp-", dir=out_dir))
    try:
        write_target(spec, tmp)
        if final.exists() and _folder_version(final) != GENERATOR_VERSION:
            # An old version (or debris): move it aside first; a rename onto a non-empty dir fails.
            trash = Path(tempfile.mkdtemp(prefix=f".{name}.old-", dir=out_dir))
            try:
                os.rename(final, trash / name)
            except FileNotFoundError:
                pass  # another process moved it first
            shutil.rmtree(trash, ignore_errors=True)
        try:
            os.rename(tmp, final)
        except OSError:
            # Another writer won the race; its folder is as good as ours.
            if _folder_version(final) != GENERATOR_VERSION:
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final


def default_cache_root() -> Path:
    """``$ENVAWARE_CACHE/targets`` if the variable is set, else ``~/.cache/envaware/targets``."""
    env = os.environ.get(CACHE_ENV_VAR)
    root = Path(env).expanduser() if env else Path.home() / ".cache" / "envaware"
    return root / "targets"


def target_folder(
    category: str, shape_id: int, cache_root: Path | None = None, *, scale: float = 1.0
) -> Path:
    """The folder of a target in the cache (``cache_root``, default :func:`default_cache_root`), made on
    demand (scaled by ``scale``)."""
    root = Path(cache_root) if cache_root is not None else default_cache_root()
    return generate_target(category, shape_id, root, scale)
