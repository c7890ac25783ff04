"""Procedural buckets: a tapered hollow open wall, a bottom, a rolled rim and a handle arc."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import arc_tube, box, disc, shell_revolution, uniform


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one bucket (metal pail or plastic bucket)."""
    top_r = uniform(rng, 0.1, 0.16)
    bottom_r = top_r * uniform(rng, 0.7, 0.92)
    height = top_r * uniform(rng, 1.3, 2.1)
    t = top_r * uniform(rng, 0.025, 0.045)
    sectors = int(rng.integers(14, 19))
    profile = [(bottom_r, 0.0), (0.5 * (bottom_r + top_r), 0.5 * height), (top_r, height)]
    if rng.random() < 0.5:
        profile = [profile[0], profile[2]]
    parts = shell_revolution(profile, t, sectors)
    parts.append(disc(bottom_r - 0.5 * t, 0.0, 2.0 * t, sectors))
    # Rolled rim: a short band just outside the top of the wall.
    rim = t * uniform(rng, 1.0, 2.0)
    parts.extend(
        shell_revolution([(top_r, height - 3 * t), (top_r + rim, height)], rim, sectors, outward=True)
    )
    if rng.random() < 0.3:
        # A reinforcing band half-way up (plastic buckets).
        z = height * uniform(rng, 0.35, 0.6)
        r = bottom_r + (top_r - bottom_r) * z / height
        parts.extend(shell_revolution([(r, z - 2 * t), (r + 0.01 * height, z)], t, 12, outward=True))
    # Ears on two opposite sides and a wire handle arc between them.
    ear_z = height * uniform(rng, 0.8, 0.92)
    ear_r = bottom_r + (top_r - bottom_r) * ear_z / height + rim
    for s in (-1.0, 1.0):
        parts.append(box((1.5 * t, 0.18 * top_r, 0.18 * top_r), (s * ear_r, 0.0, ear_z)))
    wire = max(0.5 * t, 0.006)
    up = uniform(rng, 0.0, 1.0) < 0.7
    if up:
        # Handle standing up: a half circle (stretched) above the rim.
        rise = ear_r * uniform(rng, 0.7, 1.0)
        parts.extend(arc_tube((0, 0, ear_z), ear_r, wire, 0.0, np.pi, 10, (1, 0, 0), (0, 0, rise / ear_r), 8))
    else:
        # Handle folded down against the side of the bucket.
        tilt = uniform(rng, 0.5, 1.2)
        v = np.array([0.0, np.sin(tilt), np.cos(tilt)])
        parts.extend(arc_tube((0, 0, ear_z), ear_r, wire, 0.0, np.pi, 10, (1, 0, 0), v * 1.02, 8))
    return parts
