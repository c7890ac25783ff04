"""Procedural cooking pots: a hollow body with a rim, side handles or a long handle, optional lid."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import (
    arc_tube,
    box_between,
    cylinder_between,
    disc,
    shell_revolution,
    solid_revolution,
    uniform,
)


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one pot (stock pot, casserole, or saucepan with a long handle)."""
    r = uniform(rng, 0.08, 0.14)
    saucepan = rng.random() < 0.35
    height = r * (uniform(rng, 0.6, 1.0) if saucepan else uniform(rng, 0.7, 1.5))
    t = r * uniform(rng, 0.03, 0.045)
    sectors = int(rng.integers(12, 17))
    corner = r * uniform(rng, 0.05, 0.2)
    # Outer wall: a rounded bottom edge then straight (or slightly flared) up to the rim.
    flare = uniform(rng, 1.0, 1.08)
    profile = [(r - corner, 0.0), (r, corner), (r * flare, height)]
    parts = shell_revolution(profile, t, sectors)
    parts.append(disc(r - corner + 0.5 * t, 0.0, 1.5 * t, sectors))
    # Rim: a thin band turned outward.
    rim_r = r * flare
    parts.extend(
        shell_revolution([(rim_r, height - 2 * t), (rim_r + 1.5 * t, height)], 1.5 * t, sectors, outward=True)
    )
    if saucepan:
        # A long straight handle on one side, rising slightly.
        length = r * uniform(rng, 1.3, 2.0)
        z = height * uniform(rng, 0.7, 0.9)
        start = np.array([rim_r - t, 0.0, z])
        end = start + [length, 0.0, length * uniform(rng, 0.05, 0.3)]
        if rng.random() < 0.5:
            parts.append(box_between(start, end, 0.09 * r, 0.18 * r, up=(0.0, 0.0, 1.0)))
        else:
            parts.append(cylinder_between(start, end, 0.08 * r, 10, radius1=0.1 * r))
    else:
        loops = rng.random() < 0.5
        z = height * uniform(rng, 0.72, 0.9)
        for s in (-1.0, 1.0):
            if loops:
                # Loop handles: a half ring standing out of the wall.
                loop = r * uniform(rng, 0.2, 0.3)
                parts.extend(
                    arc_tube(
                        (s * (rim_r - t), 0, z),
                        loop,
                        0.5 * t + 0.02 * r,
                        -0.5 * np.pi,
                        0.5 * np.pi,
                        6,
                        (s, 0, 0),
                        (0, 1, 0),
                        6,
                    )
                )
            else:
                # Lug handles: a short flat bar sticking out of the wall.
                out = r * uniform(rng, 0.2, 0.35)
                parts.append(
                    box_between((s * (rim_r - t), 0, z), (s * (rim_r + out), 0, z), 0.1 * r, 0.5 * r)
                )
    if rng.random() < 0.55:
        # A lid resting on the rim: a low dome and a knob.
        dome = r * uniform(rng, 0.08, 0.25)
        lid_r = rim_r + 0.5 * t
        profile = [
            (lid_r, height),
            (lid_r, height + 0.02 * r),
            (0.6 * lid_r, height + 0.7 * dome),
            (0.0, height + dome),
        ]
        parts.extend(solid_revolution(profile, sectors))
        knob_r = r * uniform(rng, 0.08, 0.15)
        top = height + dome
        parts.append(disc(0.5 * knob_r, top - 0.01 * r, top + 0.12 * r, 10))
        parts.append(disc(knob_r, top + 0.1 * r, top + 0.16 * r, 12))
    return parts
