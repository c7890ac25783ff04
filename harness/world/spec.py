"""Scene specifications: the JSON record that rebuilds exactly one scene.

A :class:`SceneSpec` holds asset ids, scales, poses, joint values, robot positions, the camera
and the seed; :func:`harness.world.sampling.draft_scene` draws one from a scenario and a scene
index, and :func:`harness.world.scene.build_world` builds it (settling it once, which fills in the
settled poses so a rebuild needs no second settling).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

SPEC_VERSION = 3
"""The world version. 3: occluders sized by reach and standing on stands, at most 16 convex pieces,
cameras drawn per scene, clouds quantised (host-independent), distinct labelled points; 2: target
scale, robots validated against the settled scene; 1: neither."""


@dataclass
class TargetPlacement:
    """The articulated target at the origin, front towards -x."""

    category: str
    """``cabinet`` or ``table`` (or the category of a user folder)."""
    shape_id: int
    """Shape id in the procedural library (-1 for a user folder)."""
    joint_positions: dict[str, float]
    """Initial position of every movable joint, by joint name."""
    folder: str | None = None
    """A PartNet-Mobility-style folder to load instead of the procedural shape."""
    scale: float = 1.0
    """Uniform scale of the procedural shape (every length; see ``target.scale`` of the scenario)."""


@dataclass
class OccluderPlacement:
    """One occluder standing on the ground."""

    category: str
    """Occluder category (snake_case)."""
    shape_id: int
    """Shape id within the category (for a mesh folder: the index within its category folder)."""
    scale: float
    """Bounding-box diagonal in metres (the normalised shape is scaled by this)."""
    position: list[float]
    """(x, y, z) of the shape's frame origin (bottom centre) in the world."""
    quaternion: list[float]
    """(w, x, y, z) orientation; a pure yaw until the scene settles."""
    source: str = "procedural"
    """``procedural`` or the mesh directory it was read from."""
    height: float = 1.0
    """Extra stretch of the scaled shape along z (1: the shape's own proportions)."""
    parts: str = ""
    """For a mesh-folder shape: where its convex parts came from (file elements as given, CoACD);
    empty (and left out of the JSON) for a procedural shape."""
    stand: float = 0.0
    """Height (m) of the box stand the object sits on (0: on the floor); the stand has the scaled
    shape's footprint and belongs to the occluder."""

    def scale_xyz(self) -> list[float]:
        """Per-axis scale of the normalised shape: ``scale`` across, ``scale * height`` up."""
        return [self.scale, self.scale, self.scale * self.height]


@dataclass
class CameraSpec:
    """Intrinsics and placement of the depth camera."""

    width: int
    """Pixels across."""
    height: int
    """Pixels down."""
    fov_deg: float
    """Vertical field of view, degrees."""
    near: float
    """Near clip, metres."""
    far: float
    """Far clip, metres."""
    eye: list[float]
    """Camera position in the world."""
    look_at: list[float]
    """Point the optical axis passes through."""
    points: int
    """Points kept after furthest-point sampling."""


@dataclass
class SceneSpec:
    """Everything needed to rebuild one scene, JSON-serialisable."""

    scenario: str
    """Scenario name."""
    scenario_version: int
    """Scenario version."""
    seed: int
    """Scenario seed."""
    index: int
    """Scene index within the scenario."""
    target: TargetPlacement
    """The target object."""
    occluders: list[OccluderPlacement]
    """Occluders kept in the scene."""
    robots: list[list[float]]
    """Robot base positions (x, y, z), each facing the target."""
    camera: CameraSpec
    """The depth camera."""
    draft: int = 0
    """Which draw of this index produced the scene (earlier draws were discarded)."""
    discarded: list[dict[str, Any]] = field(default_factory=list)
    """What was dropped on the way, each with its reason (occluders, whole draws)."""
    settled: bool = False
    """Whether ``occluders`` and ``target.joint_positions`` hold settled values."""
    version: int = SPEC_VERSION
    """Format version of this record."""

    def to_json(self) -> str:
        """Canonical JSON (sorted keys), so equal specs give equal bytes."""
        data = asdict(self)
        for o in data["occluders"]:
            if not o["parts"]:
                del o["parts"]  # procedural specs keep the bytes they had before the field existed
        return json.dumps(data, sort_keys=True, indent=1)

    @classmethod
    def from_json(cls, text: str) -> SceneSpec:
        """Parse :meth:`to_json` output."""
        data = json.loads(text)
        if data.get("version") != SPEC_VERSION:
            raise ValueError(f"scene spec version {data.get('version')} != {SPEC_VERSION}; rebuild it")
        data["target"] = TargetPlacement(**data["target"])
        data["occluders"] = [OccluderPlacement(**o) for o in data["occluders"]]
        data["camera"] = CameraSpec(**data["camera"])
        return cls(**data)

    def save(self, path: Path) -> None:
        """Write the JSON to ``path`` atomically."""
        from harness.io import write_atomic

        write_atomic(path, self.to_json().encode())

    @classmethod
    def load(cls, path: Path) -> SceneSpec:
        """Read a spec written by :meth:`save`."""
        return cls.from_json(Path(path).read_text())
