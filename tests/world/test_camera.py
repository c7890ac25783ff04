"""The ray-cast camera: geometry lands where it should, labels and normals follow the hit piece."""

from __future__ import annotations

import numpy as np
import trimesh

from harness.world import camera
from harness.world.observation import SEGMENT_OCCLUDER, SEGMENT_TARGET_HANDLE, SEGMENT_TARGET_MOVABLE
from harness.world.spec import CameraSpec


def _spec(**kw) -> CameraSpec:
    base = dict(
        width=96,
        height=96,
        fov_deg=35.0,
        near=0.1,
        far=100.0,
        eye=[-5.0, 0.0, 0.0],
        look_at=[0.0, 0.0, 0.0],
        points=500,
    )
    base.update(kw)
    return CameraSpec(**base)


def test_box_front_face_lands_where_geometry_says():
    box = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    hits = camera.ray_cast([camera.LabelledMesh(box, link=0, movable=True)], _spec())
    assert len(hits["xyz"]) > 0
    assert np.allclose(hits["xyz"][:, 0], -0.5, atol=1e-6)  # the face towards the camera
    assert np.all(np.abs(hits["xyz"][:, 1:]) <= 0.5 + 1e-6)
    assert np.allclose(hits["normal"], [-1.0, 0.0, 0.0], atol=1e-6)
    # The face spans 1 m at 4.5 m: its pixel count follows the pinhole projection.
    focal = (96 / 2) / np.tan(np.radians(35.0) / 2)
    expected = (focal * 1.0 / 4.5) ** 2
    assert abs(len(hits["xyz"]) - expected) / expected < 0.08
    assert np.all(hits["segment"] == SEGMENT_TARGET_MOVABLE)


def test_pixel_rays_cover_the_fov():
    spec = _spec(width=64, height=48)
    dirs, _ = camera.pixel_rays(spec)
    assert dirs.shape == (64 * 48, 3)
    assert np.allclose(np.linalg.norm(dirs, axis=1), 1.0)
    vertical = np.degrees(np.arcsin(np.abs(dirs[:, 2]).max())) * 2
    assert abs(vertical - 35.0) < 35.0 / 48 * 1.5  # within about a pixel of the fov


def test_occlusion_and_labels():
    front = trimesh.creation.box(extents=[0.2, 0.4, 0.4])
    front.apply_translation([-1.0, 0.0, 0.0])
    back = trimesh.creation.box(extents=[0.2, 2.0, 2.0])
    meshes = [
        camera.LabelledMesh(front, occluder=0),
        camera.LabelledMesh(back, link=1, movable=True, handle=True),
    ]
    hits = camera.ray_cast(meshes, _spec())
    occ = hits["occluder"] == 0
    assert occ.any() and (~occ).any()
    assert np.allclose(hits["xyz"][occ, 0], -1.1, atol=1e-6)
    assert np.all(hits["segment"][occ] == SEGMENT_OCCLUDER)
    assert np.all(hits["segment"][~occ] == SEGMENT_TARGET_HANDLE)
    assert np.all(hits["link"][~occ] == 1) and np.all(hits["link"][occ] == -1)
    # No point of the back box is hidden behind the front box.
    hidden = (np.abs(hits["xyz"][:, 1]) < 0.15) & (np.abs(hits["xyz"][:, 2]) < 0.15)
    assert np.all(occ[hidden])


def test_near_far_clip_and_sampling_is_deterministic():
    box = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    assert len(camera.ray_cast([camera.LabelledMesh(box)], _spec(far=4.0))["xyz"]) == 0
    spec = _spec(points=300)
    hits = camera.ray_cast([camera.LabelledMesh(box)], spec)
    a = camera.sample(hits, spec, ())
    b = camera.sample(camera.ray_cast([camera.LabelledMesh(box)], spec), spec, ())
    assert len(a) == 300 and np.array_equal(a.xyz, b.xyz)
