"""Plain-data shapes shared by every asset generator and loader."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh


@dataclass
class OccluderShape:
    """One occluder shape in its normalised frame.

    The frame: z up, the shape stands on z = 0, its xy bounding-box centre at the origin, and its
    bounding-box diagonal equals 1 (ShapeNet's normalisation); a scene scales it (`occluders.scale`,
    docs/PROTOCOL.md section 2).
    """

    category: str
    """Category name in snake_case (``trash_can``)."""
    shape_id: int
    """Index of the shape within its category (its split follows from the library table)."""
    parts: list[trimesh.Trimesh]
    """Convex collision pieces; their union is the shape (what the camera sees and physics uses)."""
    source: str = "procedural"
    """Where the shape came from: ``procedural`` or the path of the mesh / URDF file."""
    origins: list[str] = field(default_factory=list)
    """Per part, for a file's shape: which element of the file it is and whether CoACD made it."""
    file_diagonal: float | None = None
    """For a file's shape: its bounding-box diagonal (m) at the file's own size, before normalising
    (None for a procedural shape)."""

    def origin_summary(self) -> str:
        """One line on where the parts came from (``""`` for a procedural shape)."""
        if not self.origins:
            return ""
        kept = sum("as given" in o for o in self.origins)
        made = len(self.origins) - kept
        return f"{len(self.origins)} parts: {kept} as the file gives them, {made} from CoACD"

    def bounds(self) -> np.ndarray:
        """The (2, 3) axis-aligned bounds of all parts."""
        return trimesh.util.concatenate(self.parts).bounds

    def mesh(self) -> trimesh.Trimesh:
        """All parts concatenated into one mesh (for pictures and ray casting)."""
        return trimesh.util.concatenate(self.parts)


@dataclass
class LinkGeometry:
    """Collision geometry of one articulation link, in the link's own frame."""

    name: str
    """URDF link name."""
    parts: list[trimesh.Trimesh]
    """Convex collision pieces of the link, in link frame."""
    handle: list[bool] = field(default_factory=list)
    """Per part: whether the piece belongs to a handle."""
    movable: bool = False
    """Whether the link hangs from a revolute or prismatic joint (a door or a drawer)."""
    semantic: str = ""
    """PartNet-Mobility semantic label of the link (``door``, ``drawer``, ``base``...)."""


class TargetFolderError(ValueError):
    """A target folder, its URDF or an MJCF file is malformed (the message names the file)."""
