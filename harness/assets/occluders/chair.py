"""Procedural chairs: four legs, a seat, a backrest, optional arms and stretcher rails."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import box, box_between, cylinder_between, uniform


def _bar(p0: np.ndarray, p1: np.ndarray, thick: float, round_: bool) -> trimesh.Trimesh:
    return cylinder_between(p0, p1, 0.5 * thick, 10) if round_ else box_between(p0, p1, thick, thick)


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one chair (dining, kitchen, office-style or armchair)."""
    w = uniform(rng, 0.4, 0.55)
    d = w * uniform(rng, 0.85, 1.15)
    seat_z = uniform(rng, 0.4, 0.5)
    seat_t = uniform(rng, 0.025, 0.07)
    back_h = uniform(rng, 0.3, 0.55)
    leg = uniform(rng, 0.025, 0.05)
    round_legs = rng.random() < 0.4
    splay = uniform(rng, 0.0, 0.04) if rng.random() < 0.5 else 0.0
    back_tilt = uniform(rng, 0.0, 0.12)
    parts = [box((w, d, seat_t), (0, 0, seat_z - 0.5 * seat_t))]
    inset = 0.5 * leg + 0.01
    legs_top = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            top = np.array([sx * (0.5 * w - inset), sy * (0.5 * d - inset), seat_z - seat_t])
            foot = top + np.array([sx * splay, sy * splay, -top[2]])
            parts.append(_bar(foot, top, leg, round_legs))
            legs_top.append((sx, sy, top, foot))
    if rng.random() < 0.5:
        # Stretcher rails between the legs, a third of the way up.
        f = uniform(rng, 0.2, 0.4)
        pts = {(sx, sy): foot + f * (top - foot) for sx, sy, top, foot in legs_top}
        pairs = [((-1, -1), (-1, 1)), ((1, -1), (1, 1))]
        if rng.random() < 0.6:
            pairs += [((-1, -1), (1, -1)), ((-1, 1), (1, 1))]
        else:
            mid0 = 0.5 * (pts[(-1, -1)] + pts[(-1, 1)])
            mid1 = 0.5 * (pts[(1, -1)] + pts[(1, 1)])
            parts.append(_bar(mid0, mid1, 0.6 * leg, round_legs))
        for a, b in pairs:
            parts.append(_bar(pts[a], pts[b], 0.6 * leg, round_legs))
    # Backrest on the +y side: two posts tilted back, then a panel or slats.
    back_y = 0.5 * d - inset
    lean = np.array([0.0, back_tilt * back_h, back_h])
    post_x = 0.5 * w - inset
    for sx in (-1, 1):
        base = np.array([sx * post_x, back_y, seat_z - 0.5 * seat_t])
        parts.append(_bar(base, base + lean, leg, round_legs))
    style = rng.choice(["panel", "slats", "rails"])
    inner_w = 2 * post_x - leg
    tilt_axis = np.array([0.0, back_tilt, 1.0]) / np.hypot(back_tilt, 1.0)
    if style == "panel":
        z0 = uniform(rng, 0.15, 0.4)
        a = np.array([0.0, back_y, seat_z]) + z0 * lean
        b = np.array([0.0, back_y, seat_z]) + lean
        parts.append(box_between(a, b, 0.025, inner_w + leg, up=(0.0, 1.0, 0.0)))
    elif style == "slats":
        n = int(rng.integers(3, 7))
        z_top = np.array([0.0, back_y, seat_z - 0.5 * seat_t]) + lean
        parts.append(
            box_between(
                z_top - [0.5 * inner_w, 0, 0],
                z_top + [0.5 * inner_w, 0, 0],
                0.12 * back_h,
                0.025,
                up=tilt_axis,
            )
        )
        low = np.array([0.0, back_y, seat_z]) + 0.15 * lean
        parts.append(
            box_between(low - [0.5 * inner_w, 0, 0], low + [0.5 * inner_w, 0, 0], 0.05, 0.02, up=tilt_axis)
        )
        for i in range(n):
            x = -0.5 * inner_w + (i + 0.5) * inner_w / n
            parts.append(
                box_between(low + [x, 0, 0], z_top + [x, 0, 0], 0.018, 0.5 * inner_w / n, up=(0.0, 1.0, 0.0))
            )
    else:
        n = int(rng.integers(2, 5))
        for i in range(n):
            f = 0.35 + 0.65 * (i + 1) / n
            c = np.array([0.0, back_y, seat_z - 0.5 * seat_t]) + f * lean
            parts.append(
                box_between(c - [0.5 * inner_w, 0, 0], c + [0.5 * inner_w, 0, 0], 0.06, 0.02, up=tilt_axis)
            )
    if rng.random() < 0.3:
        # Arms: a front post on each side and an armrest back to the backrest post.
        arm_h = uniform(rng, 0.18, 0.26)
        for sx in (-1, 1):
            x = sx * (0.5 * w - inset)
            front = np.array([x, -0.5 * d + inset + 0.02, seat_z])
            parts.append(_bar(front, front + [0, 0, arm_h], 0.8 * leg, round_legs))
            rear = np.array([x, back_y + back_tilt * arm_h, seat_z + arm_h])
            parts.append(box_between(front + [0, -0.03, arm_h], rear, 0.03, 0.06))
    return parts
