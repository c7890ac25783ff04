"""Procedural trash cans: round or square, hollow, with an optional lid, swing flap or pedal."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import box, box_between, disc, rotation_axis, shell_revolution, solid_revolution, uniform


def _lid(rng: np.random.Generator, sections: int, phase: float, r: float, z: float) -> list[trimesh.Trimesh]:
    """A lid on top: flat, domed, or a swing-top hood."""
    kind = rng.choice(["flat", "dome", "swing"])
    if kind == "flat":
        # A flat lid with a grip bar across the middle.
        lid = disc(r * 1.03, z, z + 0.04 * r, sections, phase=phase)
        grip = box((0.5 * r, 0.08 * r, 0.08 * r), (0.0, 0.0, z + 0.08 * r))
        return [lid, grip]
    if kind == "dome":
        h = r * uniform(rng, 0.2, 0.45)
        prof = [(r * 1.03, z), (r * 1.03, z + 0.05 * r), (0.7 * r, z + 0.75 * h), (0.0, z + h)]
        return solid_revolution(prof, sections, phase=phase)
    # Swing top: a tall hood with a flap opening on the front (-y) side.
    h = r * uniform(rng, 0.5, 0.8)
    parts = solid_revolution([(r * 1.03, z), (r * 1.0, z + 0.3 * h), (0.6 * r, z + h)], sections, phase=phase)
    parts.append(
        box((0.9 * r, 0.03 * r, 0.35 * h), (0.0, -0.88 * r, z + 0.45 * h), rotation_axis((1, 0, 0), 0.4))
    )
    return parts


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one trash can (round bin, square bin, pedal bin)."""
    square = rng.random() < 0.4
    r = uniform(rng, 0.12, 0.2)
    height = r * (uniform(rng, 2.4, 3.4) if square else uniform(rng, 1.6, 2.8))
    t = r * uniform(rng, 0.025, 0.04)
    taper = uniform(rng, 0.8, 1.0)
    if square:
        sections, phase = 4, np.pi / 4
        # A square bin: a 4-sector shell whose sector edges sit at the corners.
        rb = r * taper
        parts = shell_revolution(
            [(rb * np.sqrt(2), 0.0), (r * np.sqrt(2), height)], t * np.sqrt(2), 4, phase=phase
        )
        parts.append(disc(rb * np.sqrt(2) - t, 0.0, 2 * t, 4, phase=phase))
        top_r = r * np.sqrt(2)
        # A lip band around the top of the walls.
        parts.extend(
            shell_revolution(
                [(top_r, 0.95 * height), (top_r + 1.5 * t, height)], 1.5 * t, 4, phase=phase, outward=True
            )
        )
        top_r += 1.5 * t
    else:
        sections, phase = int(rng.integers(16, 21)), 0.0
        prof = [(r * taper, 0.0), (r, height)]
        parts = shell_revolution(prof, t, sections)
        parts.append(disc(r * taper - 0.5 * t, 0.0, 2 * t, sections))
        # Bottom ring and top rim bands.
        parts.extend(
            shell_revolution(
                [(r * taper, 0.0), (r * taper + 0.4 * t, 0.06 * height)], t, sections, outward=True
            )
        )
        top_r = r
    has_lid = rng.random() < 0.65
    if has_lid:
        parts.extend(_lid(rng, sections, phase, top_r, height))
    elif not square:
        parts.extend(
            shell_revolution([(r, height - 0.05 * height), (r + t, height)], t, sections, outward=True)
        )
    if rng.random() < 0.3:
        # A foot pedal at the front bottom.
        front = -r * taper - 0.5 * t  # the round wall radius, or the square half-side, at the bottom
        parts.append(
            box_between(
                (0.0, front, 0.04 * height),
                (0.0, front - 0.35 * r, 0.02 * height),
                0.04 * r,
                0.5 * r,
                up=(0, 0, 1),
            )
        )
    return parts
