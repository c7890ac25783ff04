"""Procedural pump dispensers (soap, lotion): a body, a collar, a pump stem, a head and a nozzle."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import cylinder_between, disc, smooth_profile, solid_revolution, uniform


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one pump dispenser."""
    shape = rng.choice(["round", "square", "oval"])
    r = uniform(rng, 0.035, 0.055)
    body_h = r * uniform(rng, 2.0, 3.5)
    sections = 4 if shape == "square" else 20
    phase = np.pi / 4 if shape == "square" else 0.0
    neck_r = r * uniform(rng, 0.35, 0.5)
    shoulder = r * uniform(rng, 0.3, 0.8)
    control = [(r, body_h - shoulder), (0.7 * r + 0.3 * neck_r, body_h - 0.25 * shoulder), (neck_r, body_h)]
    profile = [(0.92 * r, 0.0), (r, 0.04 * body_h)] + [tuple(p) for p in smooth_profile(control, 4)]
    parts = solid_revolution(profile, sections, phase=phase)
    if shape == "oval":
        # Squash the round body into an oval bottle (a flat lotion bottle).
        squash = uniform(rng, 0.5, 0.75)
        parts = [trimesh.Trimesh(p.vertices * [1.0, squash, 1.0], p.faces, process=False) for p in parts]
    # Screw collar, pump stem, pump head and a nozzle pointing out to +x.
    collar_h = r * uniform(rng, 0.3, 0.5)
    collar_r = neck_r * uniform(rng, 1.1, 1.3)
    top = body_h + collar_h
    parts.append(disc(collar_r, body_h - 0.01 * r, top, 16))
    stem_h = r * uniform(rng, 0.4, 0.9)
    stem_r = neck_r * 0.35
    parts.append(disc(stem_r, top - 0.01 * r, top + stem_h, 12))
    head_r = neck_r * uniform(rng, 0.7, 1.0)
    head_h = r * uniform(rng, 0.35, 0.55)
    head_z = top + stem_h
    parts.append(disc(head_r, head_z, head_z + head_h, 16))
    length = r * uniform(rng, 0.8, 1.3)
    nozzle_z = head_z + 0.6 * head_h
    droop = uniform(rng, 0.0, 0.3) * length
    nozzle_r = 0.22 * head_h + 0.005 * r
    parts.append(
        cylinder_between(
            (0.5 * head_r, 0, nozzle_z), (head_r + length, 0, nozzle_z - droop), nozzle_r, 10, 0.8 * nozzle_r
        )
    )
    return parts
