"""Procedural folding chairs: tubular X-crossed or A-frame legs, a thin seat and a thin backrest."""

from __future__ import annotations

import numpy as np
import trimesh

from ._geometry import box, box_between, cylinder_between, uniform


def generate(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """The convex parts of one folding chair (seen from the side its legs make an X or an A)."""
    w = uniform(rng, 0.4, 0.5)
    d = w * uniform(rng, 0.85, 1.05)
    seat_z = uniform(rng, 0.42, 0.48)
    tube_r = uniform(rng, 0.01, 0.016)
    seat_t = uniform(rng, 0.012, 0.025)
    back_h = uniform(rng, 0.3, 0.42)
    back_tilt = uniform(rng, 0.08, 0.2)
    x_side = 0.5 * w
    parts: list[trimesh.Trimesh] = []
    crossed = rng.random() < 0.5
    # The backrest frame is +y. Per side (x = +-x_side) two legs in the yz plane.
    post_y = 0.5 * d - 0.02
    back_top = np.array([0.0, post_y + back_tilt * back_h, seat_z + back_h])
    for s in (-1.0, 1.0):
        x = s * x_side
        if crossed:
            # X frame: the rear leg runs from the front foot up to the back post; the front leg
            # from the rear foot up to the front of the seat. They cross under the seat.
            front_foot = np.array([x, -0.55 * d, 0.0])
            rear_foot = np.array([x, 0.5 * d, 0.0])
            seat_front = np.array([x, -0.5 * d, seat_z - seat_t])
            post_base = np.array([x, post_y, seat_z])
            parts.append(cylinder_between(front_foot, post_base, tube_r, 10))
            parts.append(cylinder_between(rear_foot, seat_front, tube_r, 10))
        else:
            # A frame: the back legs continue into the backrest posts; the front legs splay forward.
            rear_foot = np.array([x, 0.5 * d + 0.12 * d, 0.0])
            post_base = np.array([x, post_y, seat_z])
            front_foot = np.array([x, -0.6 * d, 0.0])
            seat_front = np.array([x, -0.3 * d, seat_z - seat_t])
            parts.append(cylinder_between(rear_foot, post_base, tube_r, 10))
            parts.append(cylinder_between(front_foot, seat_front, tube_r, 10))
            # A short brace from the front leg to the rear leg.
            brace_z = 0.4 * seat_z
            f = brace_z / seat_z
            parts.append(
                cylinder_between(
                    front_foot + f * (seat_front - front_foot),
                    rear_foot + f * (post_base - rear_foot),
                    0.7 * tube_r,
                    8,
                )
            )
        # Backrest post, tilted back.
        post_top = np.array([x, back_top[1], back_top[2]])
        parts.append(cylinder_between(post_base, post_top, tube_r, 10))
        # Seat side rail.
        parts.append(
            cylinder_between(
                [x, -0.5 * d, seat_z - seat_t - tube_r],
                [x, 0.5 * d, seat_z - seat_t - tube_r],
                0.8 * tube_r,
                8,
            )
        )
    # Foot bars joining the two sides at the front and rear feet.
    for y in (-0.55 * d if crossed else -0.6 * d, 0.5 * d if crossed else 0.62 * d):
        parts.append(cylinder_between([-x_side, y, tube_r], [x_side, y, tube_r], tube_r, 10))
    # Thin seat and thin backrest panel near the top of the posts.
    parts.append(box((w - 2 * tube_r, d, seat_t), (0.0, 0.0, seat_z - 0.5 * seat_t)))
    panel_h = back_h * uniform(rng, 0.3, 0.5)
    panel_mid = back_top - np.array([0.0, 0.0, 0.5 * panel_h]) - [0.0, back_tilt * 0.5 * panel_h, 0.0]
    axis = np.array([0.0, back_tilt, 1.0]) / np.hypot(back_tilt, 1.0)
    parts.append(
        box_between(
            panel_mid - 0.5 * panel_h * axis,
            panel_mid + 0.5 * panel_h * axis,
            0.02,
            w + 2 * tube_r,
            up=(0.0, 1.0, 0.0),
        )
    )
    if rng.random() < 0.4:
        # A cross bar between the posts under the panel.
        z = seat_z + 0.3 * back_h
        y = post_y + back_tilt * (z - seat_z)
        parts.append(cylinder_between([-x_side, y, z], [x_side, y, z], 0.8 * tube_r, 8))
    return parts
