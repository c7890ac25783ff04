"""The scenario language: strict YAML files that say which scenes to build and what to measure.

A scenario names the target objects, the occluders (how many, which categories and shape split,
where they stand), where the robot stands, the camera, the evaluation sizes and the methods. Every
field has a default (the protocol's, docs/PROTOCOL.md), so a scenario only says what differs. ``include:``
inherits from another scenario file (paths relative to the including file); mappings merge
key by key, everything else is replaced.

Errors name the file, the field path and what is allowed, with "did you mean" for near misses.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from harness.errors import HarnessError, ScenarioError, did_you_mean, unknown

Task = Literal["push", "pull"]
TASKS: tuple[Task, ...] = ("push", "pull")

UnitFraction = Annotated[float, Field(ge=0.0, le=1.0)]
PositiveInt = Annotated[int, Field(gt=0)]
NonNegativeInt = Annotated[int, Field(ge=0)]


class StrictModel(BaseModel):
    """Base of every scenario section: unknown keys are errors, with a "did you mean"."""

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True, frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _unknown_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            allowed = set(cls.model_fields)
            for key in data:
                if key not in allowed:
                    raise ValueError(unknown("key", key, allowed))
        return data


def _range(value: Any, *, name: str, low: float | None = None) -> tuple[float, float]:
    """Validate a [min, max] pair (a scalar means [v, v])."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = (value, value)
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        raise ValueError(f"{name} must be a number or [min, max] (two numbers), got {value!r}")
    lo, hi = value
    if lo > hi:
        raise ValueError(f"{name} range [{lo}, {hi}] has min > max; write [min, max]")
    if low is not None and lo < low:
        raise ValueError(f"{name} range [{lo}, {hi}] goes below {low}")
    return (lo, hi)


class JointInit(StrictModel):
    """How each joint of the target starts (released code of the paper)."""

    random_fraction: UnitFraction = 0.5
    """Probability that a joint starts uniformly anywhere in its range."""
    nearly_closed_fraction: UnitFraction = 0.9
    """Of the remaining joints, the probability of starting nearly closed (else fully closed)."""
    nearly_closed_extent: UnitFraction = 0.1
    """'Nearly closed' means uniformly within this fraction of the range from closed."""


class TargetConfig(StrictModel):
    """The articulated target objects: cabinets and tables with doors and drawers."""

    categories: list[str] = ["cabinet", "table"]
    """Target categories to draw from."""
    split: Literal["train", "test"] = "train"
    """Shape split of the target objects."""
    joint_init: JointInit = Field(default_factory=JointInit)
    """Initial joint state distribution."""
    scale: tuple[float, float] = (1.0, 1.0)
    """Uniform scale range of the procedural targets (1: the generator's real-world furniture sizes);
    drawn per scene, rounded to 0.05."""
    shape_ids: list[NonNegativeInt] | None = None
    """Explicit shape ids to cycle through (default: every id of the split, drawn at random)."""
    folders: list[Path] | None = None
    """PartNet-Mobility-style folders (``mobility.urdf``, optional ``semantics.txt``) or MuJoCo MJCF files
    (``*.xml``, read by :mod:`harness.assets.mjcf`) to use as the
    targets instead of the procedural library, cycled through scene by scene; a relative path is
    relative to the scenario file that names it. ``categories``, ``split`` and ``shape_ids`` are
    then not used; ``scale`` scales the folder's object (PartNet-Mobility objects come in a
    normalised size, often too large for the Panda's reach), and the object is stood on the ground."""

    @field_validator("folders")
    @classmethod
    def _folders(cls, value: list[Path] | None) -> list[Path] | None:
        if value is None:
            return None
        if not value:
            raise ValueError("target.folders is empty; list at least one folder or leave the field out")
        from harness.assets.loaders import TargetFolderError, load_target_folder

        out = []
        for path in value:
            if not path.is_dir() and not (path.is_file() and path.suffix.lower() == ".xml"):
                raise ValueError(
                    f"target folder '{path}' does not exist; point it at a PartNet-Mobility folder "
                    "or an MJCF file"
                )
            try:
                model = load_target_folder(path)
            except (TargetFolderError, OSError, ValueError) as err:
                raise ValueError(f"target folder '{path}' cannot be used: {err}") from None
            if not any(j.movable for j in model.joints.values()):
                raise ValueError(f"target folder '{path}' has no movable joint to push or pull")
            out.append(path.resolve())
        return out

    @field_validator("scale", mode="before")
    @classmethod
    def _scale(cls, value: Any) -> Any:
        lo, hi = _range(value, name="target scale", low=0.0)
        if lo <= 0:
            raise ValueError(f"target scale range [{lo}, {hi}] must be above 0")
        return (lo, hi)

    @field_validator("categories")
    @classmethod
    def _known(cls, value: list[str]) -> list[str]:
        from harness.assets.targets import TARGET_CATEGORIES

        if not value:
            raise ValueError("at least one target category is needed")
        for name in value:
            if name not in TARGET_CATEGORIES:
                raise ValueError(unknown("target category", name, TARGET_CATEGORIES))
        return value


class FileSizing(StrictModel):
    """How the shapes of an outside mesh folder (or one file of it) are sized under ``size: reach``."""

    height_m: tuple[float, float] | None = None
    """The real height range (m) of the objects: the drawn top is clipped to it (None: not clipped,
    the object is scaled to wherever the reach rule puts its top)."""
    stands: bool | None = None
    """Tabletop objects (cups, bottles): each keeps its own height (the file's, clipped to
    ``height_m``) and a box stand with its footprint lifts its top to the drawn height."""

    @field_validator("height_m", mode="before")
    @classmethod
    def _height(cls, value: Any) -> Any:
        return None if value is None else _range(value, name="height_m", low=0.0)


FOLDER_SIZING_FILE = "occluders.yaml"
"""An outside mesh folder's own sizing declaration: FileSizing fields, and ``files:`` per file."""


class DirectorySource(StrictModel):
    """Occluders read from a directory of meshes (.obj .stl .ply .glb) or URDFs."""

    directory: Path
    """The directory; a relative path is relative to the scenario file that names it."""
    height_m: tuple[float, float] | None = None
    """With ``size: reach``: the real height range (m) of the folder's objects (default: the folder's
    occluders.yaml, else not clipped)."""
    stands: bool | None = None
    """With ``size: reach``: the folder's objects are tabletop objects on a box stand (default: the
    folder's occluders.yaml, else false)."""
    files: dict[str, FileSizing] = {}
    """Per file (its path relative to ``directory``): sizing that replaces the folder's. A folder
    (or any folder below it) may declare the same in an ``occluders.yaml`` of its own:
    ``height_m``, ``stands`` and ``files: {NAME: {height_m, stands}}``, names relative to it."""

    @field_validator("height_m", mode="before")
    @classmethod
    def _height(cls, value: Any) -> Any:
        return None if value is None else _range(value, name="height_m", low=0.0)

    def sizing(self, source_file: str) -> FileSizing:
        """The sizing of one shape file, each field from the first layer that sets it: this source's
        entry for the file, this source's folder-wide fields, then every occluders.yaml from the
        file's own folder up to ``directory`` (its entry for the file, then its folder-wide fields)."""
        root = Path(self.directory).resolve()
        path = Path(source_file).resolve()
        try:
            rel = path.relative_to(root).as_posix()
        except ValueError:
            rel, path = path.name, root / path.name
        layers: list[FileSizing | None] = [
            self.files.get(rel),
            FileSizing(height_m=self.height_m, stands=self.stands),
        ]
        folder = path.parent
        while True:
            declared = _folder_sizing(str(folder))
            layers += [declared["files"].get(path.relative_to(folder).as_posix()), declared["folder"]]
            if folder == root or root not in folder.parents:
                break
            folder = folder.parent
        height = next((layer.height_m for layer in layers if layer is not None and layer.height_m), None)
        stands = next(
            (layer.stands for layer in layers if layer is not None and layer.stands is not None), False
        )
        return FileSizing(height_m=height, stands=stands)

    @field_validator("directory")
    @classmethod
    def _exists(cls, path: Path) -> Path:
        from harness.assets.occluders import MESH_EXTENSIONS, mesh_directory_files

        if not path.is_dir():
            raise ValueError(f"mesh directory '{path}' does not exist; point it at a folder of meshes")
        try:
            found = mesh_directory_files(path)
        except OSError as err:
            raise ValueError(f"mesh directory '{path}' cannot be read: {err}") from None
        if not found:
            raise ValueError(
                f"mesh directory '{path}' holds no occluder file (looked for "
                f"{', '.join((*MESH_EXTENSIONS, '.urdf'))}); put meshes or URDFs in it"
            )
        return path.resolve()


@functools.lru_cache(maxsize=32)
def _folder_sizing(directory: str) -> dict[str, Any]:
    """A folder's occluders.yaml: ``{"folder": FileSizing, "files": {rel: FileSizing}}`` (read once)."""
    path = Path(directory) / FOLDER_SIZING_FILE
    if not path.is_file():
        return {"folder": FileSizing(), "files": {}}
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        files = {
            str(k): FileSizing.model_validate(v or {}) for k, v in (data.pop("files", None) or {}).items()
        }
        return {"folder": FileSizing.model_validate(data), "files": files}
    except (yaml.YAMLError, ValidationError, AttributeError, TypeError) as exc:
        raise ScenarioError(
            f"{path}: not a valid sizing file ({exc}); it holds height_m: [min, max], stands: true|false "
            "and files: {RELATIVE/PATH: {height_m: ..., stands: ...}}"
        ) from None


DEFAULT_HEIGHTS_M: dict[str, tuple[float, float]] = {
    "basket": (0.30, 0.60),
    "box": (0.25, 0.80),
    "bucket": (0.28, 0.45),
    "chair": (0.80, 1.00),
    "trash_can": (0.40, 0.80),
    "dispenser": (0.60, 1.10),
    "folding_chair": (0.75, 0.95),
}
"""Real heights (m) of the floor-standing occluder categories: a laundry basket, a stack of moving
boxes, a bucket, a desk chair (backrest), a bin, a water dispenser. Used by ``size: reach``."""

DEFAULT_STANDS: tuple[str, ...] = ("bottle", "bowl", "pot", "jar", "kettle")
"""Categories that sit on a stool or crate rather than on the floor (``size: reach``)."""


class OccluderConfig(StrictModel):
    """The occluders standing between the robot and the target."""

    count: NonNegativeInt | tuple[NonNegativeInt, NonNegativeInt] = 1
    """Occluders per scene: an integer, or [min, max] drawn uniformly per scene."""
    categories: list[str] | None = None
    """Occluder categories (default: the 8 train categories, or the 4 novel ones for split novel)."""
    split: Literal["train", "test", "novel"] = "train"
    """Shape split: train / test shapes of the train categories, or the novel categories."""
    band: tuple[float, float] = (1.01, 1.1)
    """x band in front of the target, as multiples of (target min x - occluder half depth)."""
    lateral: Annotated[float, Field(gt=0)] = 1.05
    """Occluder y within this multiple of the target's half width."""
    yaw_deg: tuple[float, float] = (0.0, 0.0)
    """Random yaw range of each occluder, degrees."""
    scale: tuple[float, float] = (0.35, 0.35)
    """Scale range (bounding-box diagonal in metres of the normalised shape)."""
    height: tuple[float, float] = (1.0, 1.0)
    """Range of an extra z stretch of each occluder after scaling (1: the shape's own proportions)."""
    scale_by_category: dict[str, tuple[float, float]] = {"chair": (0.50, 0.58), "folding_chair": (0.50, 0.58)}
    """Per-category scale ranges that replace ``scale``."""
    source: Literal["procedural"] | DirectorySource = "procedural"
    """``procedural`` (the built-in library) or ``{directory: PATH}``."""
    placement_retries: PositiveInt = 100
    """Tries to place each occluder without overlap before giving up on it."""
    pick: Literal["category", "shape"] = "shape"
    """How an occluder's shape is drawn: ``shape`` uniformly over every shape of the categories (a
    category weighs as many shapes as it has), ``category`` a category uniformly, then one of its shapes."""
    size: Literal["scale", "reach", "file"] = "scale"
    """How an occluder is sized: ``scale`` draws its bounding-box diagonal from ``scale`` /
    ``scale_by_category`` (the released code); ``reach`` draws the height of its top as ``reach`` x
    the top of the target's movable parts, within the category's ``height_m`` (docs/PROTOCOL.md
    section 2), the shape keeping its proportions; an outside folder's shapes are scaled to that
    top whatever their file size, within the folder's declared heights (``source.height_m``,
    ``source.stands``, or the folder's occluders.yaml). ``file``: an outside folder's shapes keep
    the size their files give them (procedural shapes: as ``scale``)."""
    reach: tuple[float, float] = (0.6, 1.1)
    """With ``size: reach``: the occluder's top, as multiples of the highest point of the target's
    movable parts (doors, drawers, handles) in the closed state. The object's scale stays within its
    category's scale range, so a flat shape may end lower than drawn."""
    height_m: dict[str, tuple[float, float]] = Field(default_factory=lambda: dict(DEFAULT_HEIGHTS_M))
    """With ``size: reach``: the real height range in metres of each floor-standing category; the drawn
    top is clipped to it. Categories left out keep the defaults; ``stands`` categories do not use it."""
    stands: list[str] = Field(default_factory=lambda: list(DEFAULT_STANDS))
    """With ``size: reach``: categories of objects that sit on something (a stool, a crate): the
    object's size is drawn from its scale range and a box stand with its footprint lifts its top to
    the drawn height. The rest stand on the floor."""
    exact_count: bool = False
    """Whether a scene must keep every occluder its count asks for: a draft that cannot place them
    all, or loses one that touches the target at load, is redrawn (the count is drawn once per scene,
    so each count is equally likely). False: the released code's rule (placed ones kept, touching
    ones removed)."""

    @field_validator("count", mode="before")
    @classmethod
    def _count(cls, value: Any) -> Any:
        if isinstance(value, list | tuple):
            if len(value) != 2 or not all(isinstance(v, int) for v in value):
                raise ValueError(f"count must be an integer or [min, max] of integers, got {value}")
            _range(value, name="count", low=0)
            return tuple(value)
        return value

    @field_validator("band", "yaw_deg", "scale", "height", "reach", mode="before")
    @classmethod
    def _ranges(cls, value: Any, info: ValidationInfo) -> Any:
        return _range(value, name=info.field_name, low=0.0 if info.field_name != "yaw_deg" else None)

    @field_validator("height_m", mode="before")
    @classmethod
    def _heights(cls, value: Any) -> Any:
        if not isinstance(value, dict):
            raise ValueError(f"height_m must map category -> [min, max] metres, got {value!r}")
        given = {k: _range(v, name=f"height_m.{k}", low=0.0) for k, v in value.items()}
        return {**DEFAULT_HEIGHTS_M, **given}

    @model_validator(mode="after")
    def _categories(self) -> OccluderConfig:
        if self.categories is None:
            return self
        from harness.assets.occluders import CATEGORIES

        if not self.categories:
            raise ValueError("categories: at least one occluder category is needed")
        for i, name in enumerate(self.categories):
            if name not in CATEGORIES:
                raise ValueError(f"categories[{i}]: " + unknown("occluder category", name, CATEGORIES))
            if isinstance(self.source, DirectorySource):
                continue
            info = CATEGORIES[name]
            if self.split not in info.counts:
                raise ValueError(
                    f"categories[{i}]: '{name}' has no '{self.split}' split "
                    f"(it has {', '.join(info.counts)}); pick another split or category"
                )
        for field_name in ("scale_by_category", "height_m"):
            for name in getattr(self, field_name):
                if name not in CATEGORIES:
                    raise ValueError(f"{field_name}: " + unknown("occluder category", name, CATEGORIES))
        for i, name in enumerate(self.stands):
            if name not in CATEGORIES:
                raise ValueError(f"stands[{i}]: " + unknown("occluder category", name, CATEGORIES))
        return self

    def category_list(self) -> list[str]:
        """The categories in use (the defaults resolved by split)."""
        from harness.assets.occluders import NOVEL_CATEGORIES, TRAIN_CATEGORIES

        if self.categories is not None:
            return list(self.categories)
        return list(NOVEL_CATEGORIES if self.split == "novel" else TRAIN_CATEGORIES)

    def count_range(self) -> tuple[int, int]:
        """(min, max) occluders per scene."""
        return (self.count, self.count) if isinstance(self.count, int) else self.count

    def height_range(self, category: str) -> tuple[float, float]:
        """The real height range (m) of ``category`` under ``size: reach`` (mesh-folder categories: any)."""
        return self.height_m.get(category, (0.0, float("inf")))

    def scale_range(self, category: str) -> tuple[float, float]:
        """The scale range that applies to ``category``."""
        return self.scale_by_category.get(category, self.scale)

    def describe(self) -> str:
        """Where the occluders come from, in words (validate, results.json and table headers)."""
        lo, hi = self.count_range()
        count = f"{lo}" if lo == hi else f"{lo}-{hi}"
        if isinstance(self.source, DirectorySource):
            from harness.provenance import display_path

            rule = {"reach": "sized by reach", "file": "at file size", "scale": "sized by scale"}[self.size]
            return f"{count} per scene from mesh folder {display_path(self.source.directory)}, {rule}"
        return f"{count} per scene, procedural {','.join(self.category_list())} [{self.split}]"


class RobotConfig(StrictModel):
    """Where the Panda's base stands (released code: in front of the target, facing it)."""

    x_range: tuple[float, float] = (2.3, 2.6)
    """Base x as multiples of the target's min x (its front face, negative)."""
    y_range: tuple[float, float] = (-0.75, 0.75)
    """Base y as multiples of the target's half width."""
    standoff: tuple[float, float] = (0.0, 0.0)
    """Extra distance (m) in front of the ``x_range`` position, drawn uniformly (released code: 0)."""
    per_scene: PositiveInt = 1
    """Robot positions drawn per scene."""
    positions: list[tuple[float, float]] | None = None
    """Explicit (x, y) base positions in metres; replaces the ranges."""
    redraw_retries: PositiveInt = 100
    """Redraws of a position that falls inside an occluder's box before the scene is discarded."""

    @field_validator("x_range", "y_range", "standoff", mode="before")
    @classmethod
    def _ranges(cls, value: Any, info: ValidationInfo) -> Any:
        return _range(value, name=info.field_name)


class CameraConfig(StrictModel):
    """The depth camera (ray cast; docs/PROTOCOL.md section 2)."""

    width: PositiveInt = 448
    """Image width in pixels."""
    height: PositiveInt = 448
    """Image height in pixels."""
    fov_deg: Annotated[float, Field(gt=0, lt=180)] = 35.0
    """Vertical field of view, degrees."""
    near: Annotated[float, Field(gt=0)] = 0.1
    """Near clipping distance, metres."""
    far: Annotated[float, Field(gt=0)] = 100.0
    """Far clipping distance, metres."""
    distance: Annotated[float, Field(gt=0)] = 5.0
    """Distance from the camera to the target's centre, metres."""
    elevation_deg: tuple[float, float] = (18.0, 18.0)
    """Elevation above the horizontal, degrees: a number, or [min, max] drawn per scene (released
    code: pi/10; Where2Act drew it in 30-60)."""
    azimuth_deg: tuple[float, float] = (0.0, 0.0)
    """Azimuth around z, degrees: a number, or [min, max] drawn per scene; 0 puts the camera on the
    -x side, looking at +x."""
    points: PositiveInt = 10000
    """Points kept by furthest-point sampling."""

    @field_validator("elevation_deg", "azimuth_deg", mode="before")
    @classmethod
    def _angles(cls, value: Any, info: ValidationInfo) -> Any:
        lo, hi = _range(value, name=info.field_name)
        if info.field_name == "elevation_deg" and not -90.0 < lo <= hi < 90.0:
            raise ValueError(f"elevation_deg [{lo}, {hi}] must lie within (-90, 90) degrees")
        return (lo, hi)

    @model_validator(mode="after")
    def _clip(self) -> CameraConfig:
        if self.near >= self.far:
            raise ValueError(f"near ({self.near}) must be smaller than far ({self.far})")
        return self


class EvaluationConfig(StrictModel):
    """How much each scene contributes to the metrics (docs/PROTOCOL.md section 9)."""

    points_per_scene: PositiveInt = 40
    """Labelled target points per scene and task for F-score / AP (before class balancing)."""
    handle_fraction: UnitFraction = 0.5
    """Fraction of labelled pull points drawn on handles (docs/PROTOCOL.md section 3)."""
    sma_proposals_per_scene: NonNegativeInt = 4
    """SMA interactions per scene, method and task."""
    proposal_points: PositiveInt = 512
    """Points scored per scene for SMA proposals and the recorded heatmap: a furthest-point subset
    of the observed movable-part points, the same for every method (dense O2O scoring of all
    ~9 000 target points costs over a minute per scene on a CPU)."""
    confidence_threshold: UnitFraction = 0.5
    """SMA draws among points scored above this (falls back to the best point)."""
    bootstrap: PositiveInt = 1000
    """Bootstrap resamples over scenes for the 95% confidence intervals."""


class Quota(StrictModel):
    """How many anchors of each label a dataset collects."""

    successes: NonNegativeInt
    """Anchors with label 1."""
    failures: NonNegativeInt
    """Anchors with label 0."""


class CollectionConfig(StrictModel):
    """Data collection (docs/PROTOCOL.md section 7): quotas, pull handle share, contrastive pairs."""

    push: Quota = Field(default_factory=lambda: Quota(successes=900, failures=900))
    """Push quotas (paper: 900 + 900)."""
    pull: Quota = Field(default_factory=lambda: Quota(successes=300, failures=2500))
    """Pull quotas (paper: 300 + 2500)."""
    handle_fraction: UnitFraction = 0.5
    """Fraction of pull anchors drawn on handle points."""
    anchors_per_scene: PositiveInt = 4
    """Anchors drawn in each scene before moving to the next."""
    scenes: PositiveInt | None = None
    """Scenes available to collection (default: the scenario's ``scenes``)."""
    positive_band: tuple[float, float] = (1.01, 1.4)
    """x band of the positive's extra occluder, as multiples of (target min x - its half depth)."""

    @field_validator("positive_band", mode="before")
    @classmethod
    def _band(cls, value: Any) -> Any:
        return _range(value, name="positive_band", low=0.0)

    def quota(self, task: str) -> Quota:
        """The quotas of ``task``."""
        return self.push if task == "push" else self.pull


class Scenario(StrictModel):
    """One benchmark scenario: the scenes to build and what to measure on them."""

    name: str
    """Short identifier; results go to results/<name>/."""
    version: PositiveInt = 1
    """Bumped when the scenario's meaning changes; recorded with every result."""
    description: str = ""
    """What the scenario measures, in a sentence or two."""
    task: Literal["push", "pull", "both"] = "both"
    """Which interaction tasks to evaluate."""
    seed: NonNegativeInt = 0
    """The one seed every scene, robot placement, interaction and proposal derives from."""
    scenes: PositiveInt = 10
    """Number of scenes."""
    target: TargetConfig = Field(default_factory=TargetConfig)
    """The articulated target objects."""
    occluders: OccluderConfig = Field(default_factory=OccluderConfig)
    """The occluders."""
    robot: RobotConfig = Field(default_factory=RobotConfig)
    """Robot base placements."""
    camera: CameraConfig = Field(default_factory=CameraConfig)
    """The depth camera."""
    evaluation: EvaluationConfig = Field(default_factory=EvaluationConfig)
    """Evaluation sizes and thresholds."""
    collection: CollectionConfig = Field(default_factory=CollectionConfig)
    """Data collection quotas and pairs."""
    methods: Literal["all", "learned"] | list[str] = "all"
    """Methods to run: ``all`` (the built-in ones), ``learned`` (the built-in ones that score with a
    checkpoint: a run of another seed's checkpoints) or a list of registry names, entry-point names
    of installed plugins, or import paths ``package.module:Class``."""
    source_file: Path | None = Field(default=None, exclude=True)
    """The file the scenario was read from (set by the loader, not written in YAML)."""

    @field_validator("methods")
    @classmethod
    def _methods(cls, value: Any) -> Any:
        from methods.registry import canonical_name, is_import_path

        if value in ("all", "learned"):
            return value
        try:
            # Import paths (plugins) are resolved when the run starts, not when the file is read:
            # validating a scenario never imports user code.
            return [name.strip() if is_import_path(name) else canonical_name(name) for name in value]
        except HarnessError as exc:
            raise ValueError(str(exc)) from None

    def digest(self) -> str:
        """A hash of everything that decides the scenario's scenes, labels and rollouts.

        The method list, the description and the file's location decide none of them, so
        they are left out: adding a method to a scenario keeps its cached labels.
        """
        import hashlib

        exclude: dict[str, Any] = {"source_file": True, "methods": True, "description": True}
        if self.target.folders is None:
            # Left out while unused, so the digests of scenarios (and frozen sets) made before the
            # field existed stay what they were.
            exclude["target"] = {"folders"}
        body = self.model_dump_json(exclude=exclude)
        return hashlib.sha256(body.encode()).hexdigest()[:16]

    def scene_digest(self) -> str:
        """:meth:`digest` without the number of scenes and the name: what decides any one scene.

        Scene ``i`` is drawn from the seed and ``i`` alone, and the name only labels the specs
        (``SceneSpec.scenario``), so a scenario grown to more scenes (under another name) keeps
        the cached and frozen scenes it had.
        """
        return self.model_copy(update={"scenes": 1, "name": ""}).digest()

    def with_occluders(self, count: int) -> Scenario:
        """This scenario with exactly ``count`` occluders in every scene (the benchmark variants)."""
        return self.model_copy(update={"occluders": self.occluders.model_copy(update={"count": count})})

    def tasks(self) -> tuple[Task, ...]:
        """The tasks as a tuple."""
        return TASKS if self.task == "both" else (self.task,)

    def method_names(self) -> list[str]:
        """The methods as listed (``all``: every built-in; ``learned``: those that need a checkpoint);
        import paths are resolved by the run."""
        from methods.registry import METHODS, entry

        if self.methods == "learned":
            return [name for name in METHODS if entry(name).needs_training]
        return list(METHODS) if self.methods == "all" else list(self.methods)


def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        from harness.shipped import unknown_scenario_hint

        raise ScenarioError(f"{path}: no such scenario file{unknown_scenario_hint(path)}") from None
    except IsADirectoryError:
        # Where a scenario or a frozen set is accepted, a directory that is no set ends here.
        raise ScenarioError(
            f"{path}: a directory, not a scenario file; give a scenario file. Where a command also takes "
            "a frozen set's directory, the set needs its manifest.json (this one has none, or no valid "
            "one): a set whose freeze has not finished gets it when `harness freeze SCENARIO --out DIR` "
            "completes, so rerun that command to resume it"
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        problem = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError(f"{where}: YAML syntax error: {problem}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: a scenario must be a mapping of keys, got {type(data).__name__}")
    return data


def _merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _resolve(path: Path, stack: tuple[Path, ...]) -> dict[str, Any]:
    path = path.resolve()
    if path in stack:
        chain = " -> ".join(str(p) for p in (*stack, path))
        raise ScenarioError(f"{stack[-1]}: include: cycle {chain}; remove one of the includes")
    data = _read_yaml(path)
    source = (data.get("occluders") or {}).get("source") if isinstance(data.get("occluders"), dict) else None
    if isinstance(source, dict) and isinstance(source.get("directory"), str):
        # Relative mesh directories are relative to the file that names them, not to the includer.
        source["directory"] = str(path.parent / source["directory"])
    target = data.get("target")
    if isinstance(target, dict) and isinstance(target.get("folders"), list):
        target["folders"] = [str(path.parent / f) if isinstance(f, str) else f for f in target["folders"]]
    parent = data.pop("include", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ScenarioError(f"{path}: include: must be a file path, got {parent!r}")
    from harness.shipped import find_scenario, unknown_scenario_hint

    parent_path = path.parent / parent
    if not parent_path.is_file():
        parent_path = find_scenario(parent) or parent_path
    if not parent_path.is_file():
        raise ScenarioError(
            f"{path}: include: '{parent}' not found (looked at {path.parent / parent}, and among the "
            f"shipped scenarios){unknown_scenario_hint(parent)}"
        )
    return _merge(_resolve(parent_path, (*stack, path)), data)


def _field_path(loc: tuple[Any, ...]) -> str:
    parts: list[str] = []
    for item in loc:
        if isinstance(item, int):
            parts.append(f"[{item}]")
        elif item in ("function-after", "function-before", "function-wrap") or "[" in str(item):
            continue
        elif str(item) in ("int", "tuple[int,int]", "literal['procedural']", "DirectorySource"):
            continue
        else:
            parts.append(("." if parts else "") + str(item))
    return "".join(parts) or "(top level)"


def _format(path: Path, exc: ValidationError) -> str:
    lines = []
    seen: set[str] = set()
    wheres = [_field_path(tuple(err["loc"])) for err in exc.errors()]
    for err in exc.errors():
        where = _field_path(tuple(err["loc"]))
        if (
            where == "occluders.source"
            and err["type"] == "literal_error"
            and sum(w == where or w.startswith("occluders.source.") for w in wheres) > 1
        ):
            continue  # the folder branch has its own error; "not 'procedural'" would only confuse
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = f"unknown key '{err['loc'][-1]}'"
        elif err["type"] == "literal_error":
            msg = f"got {err.get('input')!r}; {msg}{did_you_mean(err.get('input'), _expected(err))}"
        if where == "occluders.source" and err["type"] in ("literal_error", "model_type", "dict_type"):
            # A union of a literal and a folder model: pydantic reports one error per branch.
            msg = (
                f"got {err.get('input')!r}; write `source: procedural` (the built-in library) or "
                "`source: {directory: PATH}` (a folder of meshes or URDFs)"
            )
        line = f"{path}: {where}: {msg}"
        if line not in seen:
            seen.add(line)
            lines.append(line)
    return "\n".join(lines)


def _expected(err: Any) -> list[str]:
    expected = (err.get("ctx") or {}).get("expected", "")
    return [part.strip(" '\"") for part in expected.replace(" or ", ",").split(",") if part.strip()]


def load_scenario(path: str | Path) -> Scenario:
    """Read, resolve ``include:`` and validate one scenario file; raises :class:`ScenarioError`.

    ``path`` may also be the name of a shipped scenario (``novel``, ``smoke.yaml``) when no file
    of that name is here: :mod:`harness.shipped`.
    """
    from harness.shipped import find_scenario

    path = Path(path)
    if not path.exists():
        path = find_scenario(path) or path
    data = _resolve(path, ())
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_format(path, exc)) from None
    except Exception as exc:  # a registry or library lookup raised outside pydantic's wrapping
        raise ScenarioError(f"{path}: {exc}") from None
    return scenario.model_copy(update={"source_file": path})


def mesh_folder_of(path: str | Path) -> Path:
    """The occluder mesh folder a path names: the folder itself, or the one a scenario file draws from."""
    p = Path(path)
    if p.is_dir():
        return p
    if p.suffix.lower() in (".yaml", ".yml") and p.is_file():
        scenario = load_scenario(p)
        source = scenario.occluders.source
        if source == "procedural":
            raise HarnessError(
                f"{p}: occluders.source is procedural, so there is no mesh folder to prepare; "
                "give a scenario with `source: {directory: PATH}` or the folder itself"
            )
        return Path(source.directory)
    raise HarnessError(f"{p}: neither a mesh folder nor a scenario file; give one of them")
