"""A target in memory: its parts (links) and their convex pieces, the boards and handles they are
made of, and the sweep that keeps every joint range free of collisions."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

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

_SWEEP_STEPS = 12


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
