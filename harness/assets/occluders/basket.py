"""Procedural baskets: a woven-looking wall of slats with gaps, bands, a bottom and handle(s)."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import arc_tube, box, disc, shell_revolution, uniform


def _round(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """A round (slightly flared) basket: vertical slats with gaps held by horizontal bands."""
    bottom_r = uniform(rng, 0.09, 0.15)
    top_r = bottom_r * uniform(rng, 1.0, 1.35)
    height = bottom_r * uniform(rng, 0.7, 1.6)
    t = bottom_r * 0.05
    slats = int(rng.integers(14, 23))
    fill = uniform(rng, 0.45, 0.7)
    parts = shell_revolution([(bottom_r, 0.0), (top_r, height)], t, slats, sector_fill=fill)
    parts.append(disc(bottom_r, 0.0, 1.5 * t, 16))
    bands = int(rng.integers(1, 4))
    band_h = height * uniform(rng, 0.05, 0.1)
    for k in range(bands):
        z = height * (k + 1) / (bands + 1) if k < bands - 1 or bands == 1 else height * k / bands
        z = min(z, height - 1.5 * band_h)
        r0 = bottom_r + (top_r - bottom_r) * z / height
        r1 = bottom_r + (top_r - bottom_r) * (z + band_h) / height
        parts.extend(shell_revolution([(r0 + t, z), (r1 + t, z + band_h)], t, 10))
    # The rim band always closes the top.
    parts.extend(
        shell_revolution([(top_r - 0.2 * t, height - band_h), (top_r + 0.8 * t, height)], 1.5 * t, 12)
    )
    parts.extend(_handles(rng, top_r, height, t))
    return parts


def _rect(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """A rectangular basket: a frame of posts and rails with vertical slats on each side."""
    w = uniform(rng, 0.22, 0.4)
    d = w * uniform(rng, 0.55, 0.9)
    height = w * uniform(rng, 0.35, 0.7)
    t = 0.012 * w / 0.3
    parts = [box((w, d, 1.5 * t), (0, 0, 0.75 * t))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(box((2 * t, 2 * t, height), (sx * (0.5 * w - t), sy * (0.5 * d - t), 0.5 * height)))
    rails = int(rng.integers(1, 3))
    for k in range(rails + 1):
        z = height - t if k == 0 else height * k / (rails + 1)
        parts.append(box((w, t, 2 * t), (0, -0.5 * d + 0.5 * t, z)))
        parts.append(box((w, t, 2 * t), (0, 0.5 * d - 0.5 * t, z)))
        parts.append(box((t, d, 2 * t), (-0.5 * w + 0.5 * t, 0, z)))
        parts.append(box((t, d, 2 * t), (0.5 * w - 0.5 * t, 0, z)))
    gap = uniform(rng, 1.2, 2.5)
    slat_w = 0.06 * w
    for length, across, side_axis in ((w, d, 0), (d, w, 1)):
        n = max(2, int(length / (slat_w * (1 + gap))))
        for i in range(n):
            c = -0.5 * length + (i + 0.5) * length / n
            for s in (-1, 1):
                center = (
                    [c, s * (0.5 * across - 0.5 * t), 0.5 * height]
                    if side_axis == 0
                    else [s * (0.5 * across - 0.5 * t), c, 0.5 * height]
                )
                ext = (slat_w, t, height) if side_axis == 0 else (t, slat_w, height)
                parts.append(box(ext, center))
    if rng.random() < 0.6:
        # Cut-out style grips: two short bars above the short sides.
        for s in (-1, 1):
            parts.append(box((1.5 * t, 0.4 * d, 2 * t), (s * (0.5 * w - 0.75 * t), 0, height + 0.04 * w)))
            for sy in (-1, 1):
                parts.append(
                    box(
                        (1.5 * t, 1.5 * t, 0.04 * w + t),
                        (s * (0.5 * w - 0.75 * t), sy * 0.2 * d, height + 0.02 * w),
                    )
                )
    else:
        parts.extend(
            arc_tube(
                (0, 0, height),
                0.5 * w - t,
                1.2 * t,
                0.0,
                np.pi,
                10,
                (1, 0, 0),
                (0, 0, uniform(rng, 0.6, 1.0)),
                8,
            )
        )
    return parts


def _handles(rng: np.random.Generator, r: float, height: float, t: float) -> list[trimesh.Trimesh]:
    """One tall arch over the top (picnic basket) or two small side loops."""
    if rng.random() < 0.55:
        rise = uniform(rng, 0.7, 1.2)
        return arc_tube((0, 0, height), r, 1.5 * t, 0.0, np.pi, 10, (1, 0, 0), (0, 0, rise), 8)
    parts = []
    loop = 0.3 * r
    for s in (-1.0, 1.0):
        parts.extend(
            arc_tube(
                (s * r, 0, height - loop),
                loop,
                1.2 * t,
                -0.5 * np.pi,
                0.5 * np.pi,
                6,
                (s, 0, 0),
                (0, 0, 1),
                6,
            )
        )
    return parts


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one basket (round woven or rectangular slatted)."""
    return _round(rng) if rng.random() < 0.6 else _rect(rng)
