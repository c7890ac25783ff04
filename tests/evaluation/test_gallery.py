"""The gallery's view matches the cloud: points on known pixel rays project to those pixels."""

from __future__ import annotations

import numpy as np

from harness.evaluation.gallery import drawing_order, project
from harness.world.camera import pixel_rays
from harness.world.spec import CameraSpec


def test_points_on_pixel_rays_project_to_their_pixels():
    camera = CameraSpec(
        width=64, height=48, fov_deg=40.0, near=0.1, far=10.0, eye=[-2.0, 0.3, 1.2], look_at=[0.0, 0.0, 0.4],
        points=100,
    )  # fmt: skip
    dirs, _ = pixel_rays(camera)
    pixels = [(0, 0), (10, 20), (63, 47), (31, 24), (5, 40)]
    eye = np.asarray(camera.eye)
    points = np.array(
        [eye + (1.0 + 0.3 * k) * dirs[row * camera.width + col] for k, (col, row) in enumerate(pixels)]
    )
    uv, depth = project(camera, points)
    assert (depth > 0).all()
    np.testing.assert_allclose(uv, np.array(pixels, dtype=float) + 0.5, atol=1e-9)
    # The pixel each point falls in is the one its ray came from.
    assert [tuple(int(v) for v in np.floor(p)) for p in uv] == pixels


def test_behind_the_camera_has_negative_depth():
    camera = CameraSpec(
        width=32,
        height=32,
        fov_deg=30.0,
        near=0.1,
        far=5.0,
        eye=[0.0, 0.0, 1.0],
        look_at=[1.0, 0.0, 1.0],
        points=10,
    )
    _, depth = project(camera, np.array([[-1.0, 0.0, 1.0], [2.0, 0.0, 1.0]]))
    assert depth[0] < 0 < depth[1]


def test_drawing_order_keeps_ties_in_point_order_and_ignores_last_digit_noise():
    """A flat face across the camera has equal depths: NumPy's default sort orders such ties by its
    CPU-chosen SIMD kernel, so another host drew other pictures. The gallery's order is stable and
    the same when every key moves by an ulp (what another BLAS kernel's projection does)."""
    rng = np.random.default_rng(0)
    keys = np.repeat(np.linspace(0.5, 4.0, 200), 50)[rng.permutation(10_000)]  # depths in metres
    order = drawing_order(keys)
    assert (np.diff(keys[order]) >= 0).all()
    for value in np.unique(keys)[:20]:
        tied = order[keys[order] == value]
        assert (np.diff(tied) > 0).all()  # ties in point order
    nudged = np.nextafter(keys, np.where(rng.random(keys.size) < 0.5, np.inf, -np.inf))
    assert (drawing_order(nudged) == order).all()
