"""Procedural boxes: cardboard boxes open or closed, with flaps, lids, or a solid crate."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import box, rotation_axis, uniform


def _open_box(w: float, d: float, h: float, t: float) -> list[trimesh.Trimesh]:
    """A bottom and four walls of thickness ``t``, open at the top."""
    return [
        box((w, d, t), (0, 0, 0.5 * t)),
        box((t, d, h), (-0.5 * (w - t), 0, 0.5 * h)),
        box((t, d, h), (0.5 * (w - t), 0, 0.5 * h)),
        box((w - 2 * t, t, h), (0, -0.5 * (d - t), 0.5 * h)),
        box((w - 2 * t, t, h), (0, 0.5 * (d - t), 0.5 * h)),
    ]


def _flap(
    hinge: np.ndarray,
    along: np.ndarray,
    outward: np.ndarray,
    length: float,
    width: float,
    t: float,
    angle: float,
) -> trimesh.Trimesh:
    """A thin flap hinged on a top edge, turned ``angle`` outward: 0 is straight up, pi/2 flat out."""
    direction = np.cos(angle) * np.array([0.0, 0.0, 1.0]) + np.sin(angle) * outward
    normal = np.cross(along, direction)
    rot = np.column_stack([along, direction, normal])
    return box((width, length, t), hinge + 0.5 * length * direction, rot)


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one box."""
    w = uniform(rng, 0.2, 0.45)
    d = w * uniform(rng, 0.55, 1.0)
    h = w * uniform(rng, 0.4, 1.0)
    t = 0.012 * w / 0.3
    kind = rng.choice(["flaps", "open", "lid", "closed", "tray_lid"], p=[0.35, 0.15, 0.2, 0.15, 0.15])
    parts = _open_box(w, d, h, t)
    if kind == "closed":
        # A taped shut carton: the top closed by two flaps that meet in the middle, and a tape strip.
        for sign in (-1.0, 1.0):
            parts.append(box((w, 0.5 * d, t), (0, sign * 0.25 * d, h + 0.5 * t)))
        parts.append(box((0.15 * w, d + 0.004, 0.004), (0, 0, h + t + 0.002)))
        return parts
    if kind == "flaps":
        # Four top flaps: the long pair meets in the middle when shut, the short pair is half as deep.
        for sign in (-1.0, 1.0):
            angle = uniform(rng, 0.25, 1.9) if rng.random() < 0.85 else 0.0
            hinge = np.array([0.0, sign * 0.5 * (d - t), h])
            parts.append(
                _flap(hinge, np.array([1.0, 0, 0]), np.array([0, sign, 0.0]), 0.5 * d, w - 0.004, t, angle)
            )
            angle = uniform(rng, 0.25, 1.9)
            hinge = np.array([sign * 0.5 * (w - t), 0.0, h])
            parts.append(
                _flap(hinge, np.array([0, 1.0, 0]), np.array([sign, 0, 0.0]), 0.3 * d, d - 2 * t, t, angle)
            )
    elif kind in ("lid", "tray_lid"):
        # A shoebox lid: a top plate and a short skirt, slightly larger than the box.
        skirt = h * uniform(rng, 0.12, 0.3)
        lw, ld = w + 2.2 * t, d + 2.2 * t
        lid = [
            box((lw, ld, t), (0, 0, 0.5 * t + skirt - t)),
            box((t, ld, skirt), (-0.5 * (lw - t), 0, 0.5 * skirt)),
            box((t, ld, skirt), (0.5 * (lw - t), 0, 0.5 * skirt)),
            box((lw - 2 * t, t, skirt), (0, -0.5 * (ld - t), 0.5 * skirt)),
            box((lw - 2 * t, t, skirt), (0, 0.5 * (ld - t), 0.5 * skirt)),
        ]
        if kind == "lid":
            # Closed: the lid sits on the box with the skirt over the walls.
            offset = np.array([0.0, 0.0, h - skirt + t])
            lid = [trimesh.Trimesh(p.vertices + offset, p.faces, process=False) for p in lid]
        else:
            # Off: the lid lies upside down, leaning against one side of the box.
            tilt = rotation_axis([1.0, 0.0, 0.0], np.pi / 2 - uniform(rng, 0.15, 0.35))
            moved = []
            for p in lid:
                v = (p.vertices - [0, 0, skirt]) @ tilt.T
                v = v + [0.0, -0.5 * d - 1.5 * t - v[:, 1].max(), -v[:, 2].min()]
                moved.append(trimesh.Trimesh(v, p.faces, process=False))
            lid = moved
        parts.extend(lid)
    return parts
