"""A depth camera without a renderer: ray casting of the scene's collision meshes.

SAPIEN's camera needs a Vulkan device, which a CPU-only machine lacks, so each pixel's ray is
cast with trimesh + embree against the very convex pieces the physics uses, at their current
poses. The first hit per pixel is what a depth camera sees; its triangle gives the body, the
movable/handle flags and the surface normal. Back-projected hits are furthest-point sampled.
"""

from __future__ import annotations

from dataclasses import dataclass

import fpsample
import numpy as np
import trimesh

from harness.world.observation import (
    SEGMENT_OCCLUDER,
    SEGMENT_TARGET_BODY,
    SEGMENT_TARGET_HANDLE,
    SEGMENT_TARGET_MOVABLE,
    Observation,
)
from harness.world.spec import CameraSpec


@dataclass
class LabelledMesh:
    """One convex piece placed in the world with the labels its points inherit."""

    mesh: trimesh.Trimesh
    """The piece in world coordinates."""
    link: int = -1
    """Target link index, or -1."""
    occluder: int = -1
    """Occluder index, or -1."""
    movable: bool = False
    """Whether the piece belongs to a movable link."""
    handle: bool = False
    """Whether the piece is a handle."""


def camera_frame(spec: CameraSpec) -> np.ndarray:
    """(3, 3) rotation whose columns are the camera's right, down and forward axes in the world."""
    eye, target = np.asarray(spec.eye, float), np.asarray(spec.look_at, float)
    forward = target - eye
    forward /= np.linalg.norm(forward)
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:  # looking straight down or up
        right = np.array([0.0, -1.0, 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.stack([right, down, forward], axis=1)


def pixel_rays(spec: CameraSpec) -> tuple[np.ndarray, np.ndarray]:
    """Unit ray directions (H*W, 3) in the world, and the per-ray z-axis scale (cos of the off-axis angle).

    Pinhole model: square pixels, principal point at the image centre, vertical fov ``fov_deg``.
    """
    focal = (spec.height / 2.0) / np.tan(np.radians(spec.fov_deg) / 2.0)
    u = (np.arange(spec.width) + 0.5 - spec.width / 2.0) / focal
    v = (np.arange(spec.height) + 0.5 - spec.height / 2.0) / focal
    uu, vv = np.meshgrid(u, v)
    local = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)], axis=1)
    norms = np.linalg.norm(local, axis=1)
    dirs = (local / norms[:, None]) @ camera_frame(spec).T
    return dirs, 1.0 / norms


def ray_cast(meshes: list[LabelledMesh], spec: CameraSpec) -> dict[str, np.ndarray]:
    """Every pixel's first hit within [near, far]: xyz, normal and labels (unsampled)."""
    combined = trimesh.util.concatenate([m.mesh for m in meshes])
    owner = np.repeat(np.arange(len(meshes)), [len(m.mesh.faces) for m in meshes])
    dirs, axis_scale = pixel_rays(spec)
    origins = np.broadcast_to(np.asarray(spec.eye, float), dirs.shape)
    tri, ray, loc = combined.ray.intersects_id(origins, dirs, multiple_hits=False, return_locations=True)
    order = np.argsort(ray, kind="stable")  # embree returns hits in no fixed order
    tri, ray, loc = tri[order], ray[order], loc[order]
    depth = np.einsum("ij,ij->i", loc - spec.eye, dirs[ray]) * axis_scale[ray]
    keep = (depth >= spec.near) & (depth <= spec.far)
    tri, ray, loc = tri[keep], ray[keep], loc[keep]
    normals = combined.face_normals[tri]
    facing = np.einsum("ij,ij->i", normals, dirs[ray]) > 0
    normals[facing] *= -1.0  # the side the camera sees
    parts = owner[tri]
    link = np.array([m.link for m in meshes], np.int16)[parts]
    occluder = np.array([m.occluder for m in meshes], np.int16)[parts]
    movable = np.array([m.movable for m in meshes], bool)[parts]
    handle = np.array([m.handle for m in meshes], bool)[parts]
    segment = np.full(len(parts), SEGMENT_TARGET_BODY, np.int8)
    segment[movable] = SEGMENT_TARGET_MOVABLE
    segment[movable & handle] = SEGMENT_TARGET_HANDLE
    segment[occluder >= 0] = SEGMENT_OCCLUDER
    return {
        "xyz": loc,
        "normal": normals,
        "segment": segment,
        "link": link,
        "occluder": occluder,
        "pixel": ray,
    }


QUANTUM = 1e-4
"""Grid (m, and unit-normal components) that ray hits are rounded to before sampling."""


def quantise(values: np.ndarray) -> np.ndarray:
    """``values`` as integer multiples of :data:`QUANTUM` (float64 holding exact integers).

    Embree's ray hits differ in their last bits between hosts (AVX-512 or not), and furthest-point
    sampling turns such a difference into another cloud. On the grid both hosts hold the same
    integers (a hit would have to lie within 1e-16 m of a grid boundary to round apart), and the
    sampler's squared distances of integers are exact, so the cloud is the same on any x86-64 host.
    """
    return np.round(np.asarray(values, dtype=np.float64) / QUANTUM)


def sample(hits: dict[str, np.ndarray], spec: CameraSpec, link_names: tuple[str, ...]) -> Observation:
    """Furthest-point sample ray-cast hits to ``spec.points`` (all hits if there are fewer), on the grid."""
    grid = quantise(hits["xyz"])
    if len(grid) > spec.points:
        # Start from the first hit pixel: deterministic, unlike fpsample's random default start.
        idx = np.sort(fpsample.bucket_fps_kdline_sampling(grid, spec.points, h=7, start_idx=0))
    else:
        idx = np.arange(len(grid))
    return Observation(
        xyz=(grid[idx] * QUANTUM).astype(np.float32),
        normal=(quantise(hits["normal"][idx]) * QUANTUM).astype(np.float32),
        segment=hits["segment"][idx],
        link=hits["link"][idx],
        occluder=hits["occluder"][idx],
        link_names=link_names,
    )
