"""Procedural bowls: an open hollow shell on a foot ring (rice bowls, salad bowls, soup plates)."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import disc, shell_revolution, smooth_profile, uniform


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one bowl."""
    rim_r = uniform(rng, 0.07, 0.14)
    height = rim_r * uniform(rng, 0.35, 0.85)
    base_r = rim_r * uniform(rng, 0.3, 0.55)
    thickness = rim_r * uniform(rng, 0.03, 0.06)
    foot_h = height * uniform(rng, 0.05, 0.14)
    belly = uniform(rng, 0.0, 1.0)
    sectors = int(rng.integers(14, 19))
    # Outer wall from the base edge up to the rim: from a cone (belly 0) to a rounded bowl (belly 1).
    mid_r = base_r + (rim_r - base_r) * (0.5 + 0.35 * belly)
    control = [(base_r, foot_h), (mid_r, foot_h + 0.45 * (height - foot_h)), (rim_r, height)]
    profile = smooth_profile(control, 4)
    parts = shell_revolution(profile, thickness, sectors)
    # The bottom inside the wall's foot, and a foot ring (solid disc under it, slightly narrower).
    parts.append(disc(base_r + 0.5 * thickness, foot_h, foot_h + 1.2 * thickness, sectors))
    foot_r = base_r * uniform(rng, 0.75, 0.95)
    parts.extend(
        shell_revolution(
            [(foot_r, 0.0), (foot_r * 1.04, foot_h + 0.5 * thickness)], thickness, sectors // 2 + 2
        )
    )
    if rng.random() < 0.3:
        # A flat rolled rim lip.
        lip = thickness * uniform(rng, 1.0, 2.5)
        parts.extend(
            shell_revolution([(rim_r - thickness, height - thickness), (rim_r + lip, height)], thickness, 12)
        )
    return parts
