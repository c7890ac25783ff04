"""Convex building blocks shared by the procedural occluder generators.

Every helper returns convex, watertight :class:`trimesh.Trimesh` pieces (convex hulls of point sets),
so a generator's output can go straight to physics and ray casting. Units are arbitrary (the library
normalises each shape); z is up and surfaces of revolution turn about the z axis.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh

ArrayLike = Sequence[float] | np.ndarray

_EPS = 1e-9


def hull(points: np.ndarray) -> trimesh.Trimesh:
    """The convex hull of a (n, 3) point set as a watertight mesh.

    Raises ``ValueError`` on a degenerate (flat or empty) point set, which would otherwise give a
    zero-volume piece that physics cannot use.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) < 4:
        raise ValueError(f"a convex piece needs at least 4 points, got {len(pts)}")
    span = pts.max(axis=0) - pts.min(axis=0)
    if np.sort(span)[0] < 1e-7 * max(float(span.max()), 1e-12):
        raise ValueError(f"degenerate (flat) convex piece, extent {span}")
    mesh = trimesh.convex.convex_hull(pts)
    if mesh.volume <= 0:
        raise ValueError("degenerate convex piece with non-positive volume")
    return mesh


def circle(
    radius: float, z: float, sections: int, center: ArrayLike = (0.0, 0.0), phase: float = 0.0
) -> np.ndarray:
    """``sections`` points on a horizontal circle (a polygon: 4 sections make a square)."""
    a = phase + np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    return np.column_stack(
        [center[0] + radius * np.cos(a), center[1] + radius * np.sin(a), np.full(sections, float(z))]
    )


def box(
    extents: ArrayLike, center: ArrayLike = (0.0, 0.0, 0.0), rotation: np.ndarray | None = None
) -> trimesh.Trimesh:
    """An axis-aligned box of full ``extents`` centred at ``center``, optionally rotated about its centre.

    ``rotation`` is a 3 x 3 matrix applied before the translation.
    """
    half = 0.5 * np.asarray(extents, dtype=float)
    corners = (
        np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float) * half
    )
    if rotation is not None:
        corners = corners @ np.asarray(rotation, dtype=float).T
    return hull(corners + np.asarray(center, dtype=float))


def box_between(
    p0: ArrayLike, p1: ArrayLike, width: float, depth: float, up: ArrayLike = (0.0, 0.0, 1.0)
) -> trimesh.Trimesh:
    """A square-ish bar from ``p0`` to ``p1`` with cross-section ``width`` x ``depth``.

    ``width`` runs along the direction of ``up`` projected off the bar axis (or any perpendicular
    when the bar is parallel to ``up``).
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    u, v = _perpendicular_frame(p1 - p0, np.asarray(up, dtype=float))
    offsets = [su * 0.5 * width * u + sv * 0.5 * depth * v for su in (-1, 1) for sv in (-1, 1)]
    return hull(np.array([p + o for p in (p0, p1) for o in offsets]))


def _perpendicular_frame(axis: np.ndarray, hint: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to ``axis`` and to each other (the first near ``hint``)."""
    axis = axis / max(np.linalg.norm(axis), _EPS)
    if hint is None or abs(float(np.dot(hint, axis))) > 0.99 * np.linalg.norm(hint):
        hint = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = hint - np.dot(hint, axis) * axis
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def ring_points(center: np.ndarray, axis: np.ndarray, radius: float, sections: int) -> np.ndarray:
    """``sections`` points on a circle of ``radius`` around ``center`` in the plane normal to ``axis``."""
    u, v = _perpendicular_frame(np.asarray(axis, dtype=float))
    a = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    return center + radius * (np.outer(np.cos(a), u) + np.outer(np.sin(a), v))


def cylinder_between(
    p0: ArrayLike, p1: ArrayLike, radius: float, sections: int = 10, radius1: float | None = None
) -> trimesh.Trimesh:
    """A (possibly tapered) round rod from ``p0`` to ``p1``; ``radius1`` is the radius at ``p1``."""
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    axis = p1 - p0
    r1 = radius if radius1 is None else radius1
    return hull(np.vstack([ring_points(p0, axis, radius, sections), ring_points(p1, axis, r1, sections)]))


def tube(points: ArrayLike, radius: float | ArrayLike, sections: int = 8) -> list[trimesh.Trimesh]:
    """A bent tube along a polyline: one convex piece per segment, joints mitred so pieces meet.

    Each joint's cross-section lies in the plane normal to the mean of its two segment directions, so
    neighbouring pieces share that ring and the tube has no gaps on the outside of a bend. ``radius``
    may be one value or one per polyline point (a tapered spout).
    """
    pts = np.asarray(points, dtype=float)
    radii = np.broadcast_to(np.asarray(radius, dtype=float), (len(pts),))
    seg = np.diff(pts, axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    normals = np.vstack([seg[:1], seg[:-1] + seg[1:], seg[-1:]])
    # One fixed reference direction for every ring, so consecutive rings are not twisted.
    ref = np.cross(seg[0], [0.0, 0.0, 1.0])
    if np.linalg.norm(ref) < 1e-6:
        ref = np.cross(seg[0], [1.0, 0.0, 0.0])
    rings = []
    for p, n, r in zip(pts, normals, radii, strict=True):
        n = n / np.linalg.norm(n)
        u = ref - np.dot(ref, n) * n
        if np.linalg.norm(u) < 1e-6:
            u, _ = _perpendicular_frame(n)
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        a = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
        rings.append(p + r * (np.outer(np.cos(a), u) + np.outer(np.sin(a), v)))
    return [hull(np.vstack([rings[i], rings[i + 1]])) for i in range(len(rings) - 1)]


def arc_points(
    center: ArrayLike, radius: float, angle0: float, angle1: float, n: int, u: ArrayLike, v: ArrayLike
) -> np.ndarray:
    """``n + 1`` points on the arc ``center + radius (cos a u + sin a v)`` for a from angle0 to angle1."""
    a = np.linspace(angle0, angle1, n + 1)
    return np.asarray(center, dtype=float) + radius * (
        np.outer(np.cos(a), np.asarray(u, dtype=float)) + np.outer(np.sin(a), np.asarray(v, dtype=float))
    )


def arc_tube(
    center: ArrayLike,
    radius: float,
    tube_radius: float,
    angle0: float,
    angle1: float,
    n: int = 8,
    u: ArrayLike = (1.0, 0.0, 0.0),
    v: ArrayLike = (0.0, 0.0, 1.0),
    sections: int = 8,
) -> list[trimesh.Trimesh]:
    """A torus-like handle arc of ``n`` short convex segments in the plane spanned by ``u`` and ``v``."""
    return tube(arc_points(center, radius, angle0, angle1, n, u, v), tube_radius, sections)


def solid_revolution(
    profile: ArrayLike, sections: int = 20, center: ArrayLike = (0.0, 0.0), phase: float = 0.0
) -> list[trimesh.Trimesh]:
    """A solid of revolution: one frustum-like hull per segment of a (radius, height) profile.

    The profile runs bottom to top; a segment with no height (a step) is covered by its neighbours,
    so it is skipped. With ``sections = 4`` the solid has a square cross-section.
    """
    prof = np.asarray(profile, dtype=float)
    parts = []
    for (r0, z0), (r1, z1) in zip(prof[:-1], prof[1:], strict=True):
        if abs(z1 - z0) < _EPS or max(r0, r1) < _EPS:
            continue
        pts = [
            circle(r, z, sections, center, phase) if r > _EPS else np.array([[center[0], center[1], z]])
            for r, z in ((r0, z0), (r1, z1))
        ]
        parts.append(hull(np.vstack(pts)))
    return parts


def shell_revolution(
    profile: ArrayLike,
    thickness: float,
    sectors: int = 16,
    center: ArrayLike = (0.0, 0.0),
    phase: float = 0.0,
    sector_fill: float = 1.0,
    outward: bool = False,
) -> list[trimesh.Trimesh]:
    """A thin open wall of revolution (bowl, bucket, pot wall) as sector x segment convex pieces.

    The (radius, height) profile is the outer surface (or the inner one with ``outward``); the wall
    is offset by ``thickness`` along the profile normal, so it keeps its thickness where the profile
    is nearly flat. Each piece is the hull of one angular sector of one profile segment's inner and
    outer points, which keeps the inside hollow and open. ``sector_fill < 1`` leaves gaps between
    the sectors (slats of a basket).
    """
    prof = np.asarray(profile, dtype=float)
    seg = np.diff(prof, axis=0)
    seg /= np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), _EPS)
    # Inward normal of a segment going up the wall: rotate (dr, dz) by +90 degrees -> (-dz, dr).
    seg_normals = np.column_stack([-seg[:, 1], seg[:, 0]])
    vertex_normals = np.vstack([seg_normals[:1], seg_normals[:-1] + seg_normals[1:], seg_normals[-1:]])
    vertex_normals /= np.linalg.norm(vertex_normals, axis=1, keepdims=True)
    # Mitre: keep the wall thickness constant at a bent profile vertex.
    cosines = np.ones(len(prof))
    cosines[1:-1] = np.clip(np.sum(vertex_normals[1:-1] * seg_normals[:-1], axis=1), 0.5, 1.0)
    offset = prof + (-1.0 if outward else 1.0) * thickness * vertex_normals / cosines[:, None]
    offset[:, 0] = np.maximum(offset[:, 0], 0.0)
    step = 2.0 * np.pi / sectors
    parts = []
    for k in range(sectors):
        a0 = phase + k * step
        a1 = a0 + step * sector_fill
        cs = np.array([[np.cos(a0), np.sin(a0)], [np.cos(a1), np.sin(a1)]])
        for i in range(len(prof) - 1):
            pts = []
            for r, z in (prof[i], prof[i + 1], offset[i], offset[i + 1]):
                for c, s in cs:
                    pts.append([center[0] + r * c, center[1] + r * s, z])
            parts.append(hull(np.array(pts)))
    return parts


def rotation_z(angle: float) -> np.ndarray:
    """The 3 x 3 rotation by ``angle`` about z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_axis(axis: ArrayLike, angle: float) -> np.ndarray:
    """The 3 x 3 rotation by ``angle`` about a unit ``axis`` through the origin."""
    return trimesh.transformations.rotation_matrix(angle, np.asarray(axis, dtype=float))[:3, :3]


def transformed(
    parts: list[trimesh.Trimesh], rotation: np.ndarray | None = None, translation: ArrayLike = (0.0, 0.0, 0.0)
) -> list[trimesh.Trimesh]:
    """New pieces: ``parts`` rotated (3 x 3, about the origin) and then translated."""
    out = []
    for p in parts:
        v = np.asarray(p.vertices, dtype=float)
        if rotation is not None:
            v = v @ np.asarray(rotation, dtype=float).T
        out.append(
            trimesh.Trimesh(
                vertices=v + np.asarray(translation, dtype=float), faces=p.faces.copy(), process=False
            )
        )
    return out


def smooth_profile(control: ArrayLike, n: int) -> np.ndarray:
    """``n`` points on a Catmull-Rom spline through (radius, height) control points, ends included."""
    ctrl = np.asarray(control, dtype=float)
    ext = np.vstack([2 * ctrl[0] - ctrl[1], ctrl, 2 * ctrl[-1] - ctrl[-2]])
    segments = len(ctrl) - 1
    out = []
    for t in np.linspace(0.0, segments, n):
        i = min(int(t), segments - 1)
        f = t - i
        p0, p1, p2, p3 = ext[i], ext[i + 1], ext[i + 2], ext[i + 3]
        out.append(
            0.5
            * (
                2 * p1
                + (-p0 + p2) * f
                + (2 * p0 - 5 * p1 + 4 * p2 - p3) * f**2
                + (-p0 + 3 * p1 - 3 * p2 + p3) * f**3
            )
        )
    return np.array(out)


def disc(
    radius: float,
    z0: float,
    z1: float,
    sections: int = 20,
    center: ArrayLike = (0.0, 0.0),
    phase: float = 0.0,
) -> trimesh.Trimesh:
    """A solid upright cylinder (a polygonal prism) from height ``z0`` to ``z1``."""
    return hull(
        np.vstack([circle(radius, z0, sections, center, phase), circle(radius, z1, sections, center, phase)])
    )


def uniform(rng: np.random.Generator, low: float, high: float) -> float:
    """One float drawn uniformly from [low, high) (a plain ``float``, for readable generators)."""
    return float(rng.uniform(low, high))
