"""Procedural kettles: a body, a spout, a top or side handle, and a lid with a knob."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import arc_tube, box, disc, hull, smooth_profile, solid_revolution, tube, uniform


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one kettle (stove-top kettle with a spout, or an electric jug kettle)."""
    electric = rng.random() < 0.35
    r = uniform(rng, 0.08, 0.12)
    parts: list[trimesh.Trimesh] = []
    if electric:
        height = r * uniform(rng, 1.6, 2.2)
        top_r = r * uniform(rng, 0.75, 0.95)
        parts.append(disc(r * 1.08, 0.0, 0.12 * r, 20))
        profile = [(r, 0.12 * r), (0.5 * (r + top_r), 0.5 * height), (top_r, height)]
        lid_r = top_r * 0.95
    else:
        height = r * uniform(rng, 1.0, 1.5)
        top_r = r * uniform(rng, 0.4, 0.6)
        bulge = uniform(rng, 1.0, 1.1)
        control = [
            (r * 0.9, 0.0),
            (r * bulge, 0.3 * height),
            (0.5 * (r + top_r) * 1.05, 0.75 * height),
            (top_r, height),
        ]
        profile = [tuple(p) for p in smooth_profile(control, 6)]
        lid_r = top_r * 1.02
    parts.extend(solid_revolution(profile, 20))
    # Lid and knob.
    dome = r * uniform(rng, 0.08, 0.2)
    parts.extend(
        solid_revolution([(lid_r, height), (0.7 * lid_r, height + 0.7 * dome), (0.0, height + dome)], 20)
    )
    knob_top = height + dome + r * uniform(rng, 0.1, 0.2)
    parts.append(disc(r * 0.06, height + 0.5 * dome, knob_top - 0.04 * r, 10))
    parts.extend(
        solid_revolution(
            [(r * 0.1, knob_top - 0.06 * r), (r * 0.13, knob_top - 0.03 * r), (r * 0.06, knob_top)], 12
        )
    )
    # Spout on the -x side.
    if electric:
        # A short pouring lip at the top.
        lip = [
            [-top_r * 0.8, -0.25 * r, height - 0.25 * r],
            [-top_r * 0.8, 0.25 * r, height - 0.25 * r],
            [-top_r * 0.8, -0.25 * r, height],
            [-top_r * 0.8, 0.25 * r, height],
            [-top_r - 0.25 * r, -0.1 * r, height],
            [-top_r - 0.25 * r, 0.1 * r, height],
            [-top_r - 0.25 * r, -0.1 * r, height - 0.04 * r],
            [-top_r - 0.25 * r, 0.1 * r, height - 0.04 * r],
        ]
        parts.append(hull(np.array(lip)))
    else:
        length = r * uniform(rng, 0.5, 0.8)
        rise = uniform(rng, 0.9, 1.4)
        z0 = height * uniform(rng, 0.2, 0.35)
        start = np.array([-0.7 * r, 0.0, z0])
        pts = []
        for f in np.linspace(0.0, 1.0, 5):
            # A gentle S: out first, then up.
            pts.append(start + [-(r * 0.35 + length) * np.sin(0.5 * np.pi * f), 0.0, rise * length * f**1.3])
        radii = np.linspace(0.2 * r, 0.09 * r, 5)
        parts.extend(tube(np.array(pts), radii, 10))
    # Handle on the +x side (side handle) or arched over the top.
    handle_r = 0.06 * r
    if electric or rng.random() < 0.4:
        side_x = max(p[0] for p in profile) - 0.1 * r
        z0, z1 = (0.25 * height, 0.9 * height)
        reach = r * uniform(rng, 0.45, 0.65)
        centre = (side_x, 0.0, 0.5 * (z0 + z1))
        half = 0.5 * (z1 - z0)
        parts.extend(
            arc_tube(
                centre, half, handle_r * 1.5, -0.5 * np.pi, 0.5 * np.pi, 8, (reach / half, 0, 0), (0, 0, 1), 8
            )
        )
    else:
        span = top_r * uniform(rng, 1.1, 1.5)
        rise = r * uniform(rng, 0.5, 0.9)
        base_z = height * 0.92
        for s in (-1.0, 1.0):
            parts.append(box((0.12 * r, 0.12 * r, 0.15 * r), (s * span * 0.92, 0.0, base_z)))
        parts.extend(
            arc_tube(
                (0.0, 0.0, base_z), span, handle_r * 1.4, 0.0, np.pi, 10, (1, 0, 0), (0, 0, rise / span), 8
            )
        )
    return parts
