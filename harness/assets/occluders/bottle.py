"""Procedural bottles: a body, a curved shoulder, a neck and a cap (round or square section)."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import disc, smooth_profile, solid_revolution, uniform


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one bottle (wine, water, soda or a square spirits bottle)."""
    square = rng.random() < 0.25
    sections = 4 if square else int(rng.integers(16, 25))
    phase = np.pi / 4 if square else 0.0
    r = uniform(rng, 0.035, 0.055)
    body_h = uniform(rng, 0.12, 0.22)
    neck_r = r * uniform(rng, 0.25, 0.4)
    shoulder_h = uniform(rng, 0.02, 0.08)
    neck_h = uniform(rng, 0.025, 0.07)
    waist = uniform(rng, 0.85, 1.0) if rng.random() < 0.4 else 1.0
    # Body with a small bevel at the base and an optional waist (soda bottles).
    body = [(r * 0.9, 0.0), (r, 0.01), (r * waist, 0.55 * body_h), (r, body_h)]
    shoulder = smooth_profile(
        [(r, body_h), (0.55 * (r + neck_r), body_h + 0.6 * shoulder_h), (neck_r, body_h + shoulder_h)], 4
    )
    top = body_h + shoulder_h + neck_h
    profile = body + [tuple(p) for p in shoulder[1:]]
    parts = solid_revolution(profile, sections, phase=phase)
    parts.append(disc(neck_r, body_h + shoulder_h - 0.002, top, 16))
    lip_r = neck_r * uniform(rng, 1.05, 1.2)
    parts.append(disc(lip_r, top - 0.006, top, 16))
    if rng.random() < 0.8:
        cap_r = neck_r * uniform(rng, 1.08, 1.3)
        cap_h = uniform(rng, 0.012, 0.03)
        parts.append(disc(cap_r, top - 0.4 * cap_h, top + 0.6 * cap_h, 16))
    return parts
