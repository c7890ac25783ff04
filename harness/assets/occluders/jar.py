"""Procedural jars: a wide body with rounded shoulders, a short neck and a lid (screw cap or knob lid)."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import disc, smooth_profile, solid_revolution, uniform


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one jar (mason jar, honey jar, cookie jar, spice jar)."""
    square = rng.random() < 0.2
    sections = 4 if square else int(rng.integers(16, 25))
    phase = np.pi / 4 if square else 0.0
    r = uniform(rng, 0.04, 0.09)
    height = r * uniform(rng, 1.0, 2.6)
    neck_r = r * uniform(rng, 0.62, 0.9)
    shoulder = height * uniform(rng, 0.08, 0.25)
    belly = uniform(rng, 1.02, 1.1) if rng.random() < 0.4 else 1.0
    bevel = min(0.06 * height, 0.15 * r)
    # Straight (or slightly bellied) sides on a small bevel, then a rounded shoulder into the neck.
    side_top = height - shoulder
    body = [(r * 0.9, 0.0), (r, bevel)]
    if belly > 1.0:
        body.append((r * belly, 0.5 * (bevel + side_top)))
    round_ = uniform(rng, 0.6, 0.9)
    shoulder_mid = (neck_r + round_ * (r - neck_r), side_top + 0.6 * shoulder)
    profile = body + [tuple(p) for p in smooth_profile([(r, side_top), shoulder_mid, (neck_r, height)], 4)]
    parts = solid_revolution(profile, sections, phase=phase)
    neck_h = height * uniform(rng, 0.04, 0.1)
    if square:
        # The profile's radii are the square's corner radii; the round neck fits inside its sides.
        neck_r *= np.sqrt(0.5)
    parts.append(disc(neck_r * 0.97, height - 0.01 * r, height + neck_h, 20))
    top = height + neck_h
    style = rng.choice(["screw", "screw", "knob", "dome"])
    lid_r = neck_r * uniform(rng, 1.04, 1.12)
    if style == "screw":
        lid_h = r * uniform(rng, 0.2, 0.45)
        parts.append(disc(lid_r, top - 0.4 * lid_h, top + 0.6 * lid_h, 24))
    elif style == "knob":
        lid_h = 0.08 * r
        parts.append(disc(lid_r, top - 0.02 * r, top + lid_h, 24))
        kr = r * uniform(rng, 0.12, 0.22)
        parts.append(disc(0.5 * kr, top + lid_h, top + lid_h + 0.12 * r, 12))
        parts.extend(
            solid_revolution(
                [
                    (kr, top + lid_h + 0.12 * r),
                    (kr, top + lid_h + 0.18 * r),
                    (0.5 * kr, top + lid_h + 0.24 * r),
                ],
                12,
            )
        )
    else:
        dome = r * uniform(rng, 0.15, 0.4)
        parts.extend(
            solid_revolution(
                [
                    (lid_r, top - 0.02 * r),
                    (lid_r, top + 0.06 * r),
                    (0.65 * lid_r, top + 0.06 * r + 0.7 * dome),
                    (0.0, top + 0.06 * r + dome),
                ],
                20,
            )
        )
    return parts
