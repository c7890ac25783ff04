"""The observed point cloud with its per-point labels (plain data, cacheable, saved as cloud.npz)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

# Segment code table of ``Observation.segment`` (also written into cloud.npz as ``segment_names``).
SEGMENT_TARGET_BODY = 0
"""A point on the target's static part (carcass, table top, legs)."""
SEGMENT_TARGET_MOVABLE = 1
"""A point on a movable link (door, drawer) of the target, not on its handle."""
SEGMENT_TARGET_HANDLE = 2
"""A point on a handle of a movable link."""
SEGMENT_OCCLUDER = 3
"""A point on an occluder."""
SEGMENT_NAMES = ("target_body", "target_movable", "target_handle", "occluder")


@dataclass
class Observation:
    """A partial scene point cloud as the camera sees it, ground and background removed.

    Every array has one row per point; the frame is the world frame (target at the origin, its
    front towards -x, z up).
    """

    xyz: np.ndarray
    """(N, 3) float32 point positions."""
    normal: np.ndarray
    """(N, 3) float32 outward unit surface normals (facing the camera side of the surface)."""
    segment: np.ndarray
    """(N,) int8 segment codes, see SEGMENT_NAMES."""
    link: np.ndarray
    """(N,) int16 index of the target link hit (into ``link_names``), -1 for occluder points."""
    occluder: np.ndarray
    """(N,) int16 index of the occluder hit, -1 for target points."""
    link_names: tuple[str, ...] = ()
    """Names of the target's links, indexed by ``link``."""

    @property
    def on_target(self) -> np.ndarray:
        """Mask of target points (any link of the target object)."""
        return self.link >= 0

    @property
    def movable(self) -> np.ndarray:
        """Mask of points on a movable link (handle included)."""
        return (self.segment == SEGMENT_TARGET_MOVABLE) | (self.segment == SEGMENT_TARGET_HANDLE)

    @property
    def handle(self) -> np.ndarray:
        """Mask of handle points."""
        return self.segment == SEGMENT_TARGET_HANDLE

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    def save(self, path: Path) -> None:
        """Write the cloud as an uncompressed, byte-reproducible ``.npz``."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "link_names"}
        arrays["link_names"] = np.array(self.link_names, dtype=np.str_)
        arrays["segment_names"] = np.array(SEGMENT_NAMES, dtype=np.str_)
        from harness.io import replacing

        with replacing(path, ".npz") as tmp:
            np.savez(tmp, **arrays)

    @classmethod
    def load(cls, path: Path) -> Observation:
        """Read a cloud written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            return cls(
                xyz=data["xyz"],
                normal=data["normal"],
                segment=data["segment"],
                link=data["link"],
                occluder=data["occluder"],
                link_names=tuple(str(s) for s in data["link_names"]),
            )
