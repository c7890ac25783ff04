"""Training samples of the learned methods: clouds, target points, R, labels, triplets and batches.

From dataset directories (``harness collect``) to what the networks eat:

- :func:`load_training_data` checks the datasets against the method and the task, rebuilds every
  scene's cloud (``Dataset.observation``), resamples it to the profile's point count, computes or
  reads its cached :class:`~methods.backbone.Grouping` (``cache/clouds/<key>.grouping-*.npz``
  next to the clouds), maps each record's target point to the cloud (``nearest_point``) and
  carves a validation split from the training data by scene, with the ``validation_split`` seed
  stream (test scenarios are never touched here).
- :func:`epoch_batches` gives the sample indices of each batch of an epoch: class-balanced by
  oversampling the minority class (docs/PROTOCOL.md section 8, "minority class oversampled"), shuffled
  by the ``epoch_order`` seed stream. When the data has complete triplets, every method draws
  whole triplets (anchor, positive, negative; balanced on the anchor's label), so all methods
  see the same batches; the baselines then use the three as plain labelled samples (BCE only),
  the triplet methods add the triplet term. Without triplets (baselines only), batches are
  plain labelled samples balanced on their own labels.
- :func:`collate` stacks a batch's clouds and samples as tensors (:class:`SceneBatch`,
  :class:`SampleBatch`); a triplet's anchor and negative share their cloud, so a batch of 10
  triplets runs the backbone on about 20 clouds, not 30.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from harness.errors import HarnessError
from harness.provenance import display_path
from harness.seeding import rng
from methods.backbone import (
    PAPER_BACKBONE,
    BackboneConfig,
    Grouping,
    GroupingBatch,
    bbox_centre,
    furthest_point_sampling,
    precompute_grouping,
    stack_groupings,
)

ROLE_ANCHOR, ROLE_POSITIVE, ROLE_NEGATIVE = 0, 1, 2
ROLES = {"anchor": ROLE_ANCHOR, "positive": ROLE_POSITIVE, "negative": ROLE_NEGATIVE}


@dataclass
class Cloud:
    """One observed scene as the networks see it: resampled points, target mask, grouping."""

    key: str
    """Scene key (or any name for synthetic clouds)."""
    xyz: np.ndarray
    """(n, 3) float32 points in the world frame."""
    on_target: np.ndarray
    """(n,) bool: the point lies on the target object (the occlusion field ignores these)."""
    grouping: Grouping
    """Sampling and grouping of ``xyz`` for the backbone."""
    centre: np.ndarray = field(init=False)
    """(3,) float64 bounding-box centre: origin of the network frame."""

    def __post_init__(self) -> None:
        self.centre = bbox_centre(self.xyz)


def resample_indices(n_points: int, xyz: np.ndarray, n: int) -> np.ndarray:
    """Indices that bring a cloud of ``n_points`` to exactly ``n`` points, deterministically.

    More points: furthest point sampling from point 0. Fewer: every point, then again from the
    start (cyclic repeat), so clouds of one profile can be batched together.
    """
    if n_points == n:
        return np.arange(n, dtype=np.int64)
    if n_points > n:
        return furthest_point_sampling(xyz, n)
    return np.resize(np.arange(n_points, dtype=np.int64), n)


def make_cloud(
    key: str,
    xyz: np.ndarray,
    on_target: np.ndarray,
    *,
    num_points: int | None = None,
    config: BackboneConfig = PAPER_BACKBONE,
    cache: Path | None = None,
) -> tuple[Cloud, np.ndarray]:
    """A :class:`Cloud` of ``num_points`` (None: keep all) and the source index of each of its points.

    ``cache`` names an ``.npz`` holding the grouping (and the resampling) of this very cloud;
    it is read when its signature matches and written otherwise.
    """
    xyz = np.ascontiguousarray(xyz, dtype=np.float32)
    n = len(xyz) if num_points is None else int(num_points)
    signature = f"{config.signature()}:n{n}:N{len(xyz)}"
    grouping = None
    source = None
    if cache is not None and cache.is_file():
        try:
            grouping = Grouping.load(cache)
            with np.load(cache, allow_pickle=False) as data:
                source = data["source_index"] if "source_index" in data.files else None
            if grouping.signature != signature or source is None:
                grouping = None
        except (OSError, ValueError, KeyError):
            grouping = None  # a damaged cache file is recomputed
    if grouping is None:
        source = resample_indices(len(xyz), xyz, n)
        grouping = precompute_grouping(xyz[source], config)
        grouping.signature = signature
        if cache is not None:
            cache.parent.mkdir(parents=True, exist_ok=True)
            grouping.save(cache, source_index=source)
    return Cloud(key, xyz[source], np.asarray(on_target, dtype=bool)[source], grouping), source


@dataclass
class SampleTable:
    """Every labelled sample: which cloud, which target point, R, label, triplet membership."""

    cloud: np.ndarray
    """(S,) int index into the cloud list."""
    point: np.ndarray
    """(S,) int index of the target point in its cloud."""
    robot: np.ndarray
    """(S, 3) float64 robot base position R in the world frame (NaN for the flying gripper)."""
    label: np.ndarray
    """(S,) float32 0/1."""
    triplet: np.ndarray
    """(S,) int triplet id (-1 when the sample is no member of a complete triplet)."""
    role: np.ndarray
    """(S,) int8 ROLE_ANCHOR / ROLE_POSITIVE / ROLE_NEGATIVE."""
    group: np.ndarray
    """(S,) int scene group used for the train/validation split (samples of one scene stay together)."""

    def __len__(self) -> int:
        return int(len(self.label))

    @classmethod
    def concat(cls, tables: Sequence[SampleTable]) -> SampleTable:
        """Rows of several tables in order."""
        return cls(
            **{name: np.concatenate([getattr(t, name) for t in tables]) for name in cls.__dataclass_fields__}
        )


@dataclass
class TrainingData:
    """Clouds, samples and the split, ready for :func:`epoch_batches` and :func:`collate`."""

    clouds: list[Cloud]
    samples: SampleTable
    train: np.ndarray
    """Sample indices of the training split."""
    val: np.ndarray
    """Sample indices of the validation split."""
    triplets: np.ndarray
    """(T, 3) sample indices (anchor, positive, negative) of the training split's triplets."""
    info: dict[str, Any] = field(default_factory=dict)
    """Provenance: data dirs and manifests, counts, notes."""


def triplet_rows(samples: SampleTable, subset: np.ndarray) -> np.ndarray:
    """(T, 3) rows (anchor, positive, negative) of the complete triplets among ``subset``."""
    subset = np.asarray(subset)
    ids = samples.triplet[subset]
    out = []
    for t in np.unique(ids[ids >= 0]):
        members = subset[ids == t]
        roles = samples.role[members]
        row = [members[roles == r] for r in (ROLE_ANCHOR, ROLE_POSITIVE, ROLE_NEGATIVE)]
        if all(len(r) == 1 for r in row):
            out.append([int(r[0]) for r in row])
    return np.array(out, dtype=np.int64).reshape(-1, 3)


def split_groups(groups: np.ndarray, *, seed: int, val_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """(train, val) sample indices, whole scene groups to one side, drawn by the seed stream."""
    unique = np.unique(groups)
    n_val = int(round(val_fraction * len(unique))) if len(unique) >= 2 else 0
    if val_fraction > 0 and len(unique) >= 2:
        n_val = min(max(n_val, 1), len(unique) - 1)
    order = rng(seed, "validation_split").permutation(len(unique))
    val_groups = unique[order[:n_val]]
    is_val = np.isin(groups, val_groups)
    return np.flatnonzero(~is_val), np.flatnonzero(is_val)


def split(
    clouds: list[Cloud],
    samples: SampleTable,
    *,
    seed: int,
    val_fraction: float,
    info: dict[str, Any] | None = None,
) -> TrainingData:
    """A :class:`TrainingData` with the validation split carved by :func:`split_groups`."""
    train, val = split_groups(samples.group, seed=seed, val_fraction=val_fraction)
    return TrainingData(clouds, samples, train, val, triplet_rows(samples, train), dict(info or {}))


def _balanced(items: np.ndarray, labels: np.ndarray, generator: np.random.Generator) -> np.ndarray:
    """``items`` with the minority label oversampled to the majority's count (whole copies, then a draw)."""
    pos, neg = items[labels > 0.5], items[labels <= 0.5]
    if len(pos) == 0 or len(neg) == 0:
        return items
    small, large = (pos, neg) if len(pos) < len(neg) else (neg, pos)
    copies, rest = divmod(len(large) - len(small), len(small))
    extra = [small] * copies + [generator.choice(small, size=rest, replace=False)]
    return np.concatenate([large, small, *extra])


def epoch_batches(
    data: TrainingData,
    *,
    triplets: bool,
    batch_triplets: int,
    epoch: int,
    seed: int,
    iterations: int | None = None,
) -> list[np.ndarray]:
    """Sample indices of every batch of ``epoch``.

    Triplet mode: batches of ``batch_triplets`` triplets, laid out as all anchors, then their
    positives, then their negatives; balanced on the anchor's label. Plain mode: batches of
    ``3 * batch_triplets`` training samples, balanced on their labels. ``iterations=None`` is
    one pass over the balanced list (the last incomplete batch dropped unless it is the only
    one); a number draws that many batches from successive balanced shuffles. Everything comes
    from the ``epoch_order`` seed stream at ``epoch``, so a resumed run repeats it exactly.
    """
    if triplets:
        units = np.arange(len(data.triplets))
        labels = data.samples.label[data.triplets[:, 0]] if len(units) else np.zeros(0)
        size = batch_triplets
    else:
        units = data.train
        labels = data.samples.label[units]
        size = 3 * batch_triplets
    if len(units) == 0:
        raise HarnessError("no training samples left after the validation split; collect more data")
    size = min(size, len(units)) if iterations is None else size

    def shuffled(round_: int) -> np.ndarray:
        generator = rng(seed, "epoch_order", epoch, round_)
        pool = _balanced(units, labels, generator)
        return pool[generator.permutation(len(pool))]

    if iterations is None:
        order = shuffled(0)
        count = max(1, len(order) // size)
    else:
        rounds, order = 0, np.zeros(0, dtype=np.int64)
        while len(order) < iterations * size:
            order = np.concatenate([order, shuffled(rounds)])
            rounds += 1
        count = iterations
    batches = []
    for b in range(count):
        chosen = order[b * size : (b + 1) * size]
        if triplets:
            rows = data.triplets[chosen]
            batches.append(np.concatenate([rows[:, 0], rows[:, 1], rows[:, 2]]))
        else:
            batches.append(np.asarray(chosen, dtype=np.int64))
    return batches


@dataclass
class SceneBatch:
    """The distinct clouds of a batch as tensors, in the network frame (bounding-box centred)."""

    xyz: Tensor
    """(B, n, 3) float32 points minus each cloud's bounding-box centre."""
    on_target: Tensor
    """(B, n) bool."""
    grouping: GroupingBatch
    centre: np.ndarray
    """(B, 3) float64 centres (world = network frame + centre)."""
    xyz_np: list[np.ndarray]
    """The same points as numpy float32 arrays (for KD-tree queries on the CPU)."""
    trees: dict[int, Any] = field(default_factory=dict, repr=False)
    """KD-trees of the clouds (pykdtree, float64), built on first use (:meth:`kdtree`)."""

    def kdtree(self, slot: int):
        """A KD-tree of cloud ``slot`` (network frame, float64 like scipy's), built once.

        A pykdtree ``KDTree``: O2O's millions of 3-NN queries are several times faster than with
        scipy's cKDTree, with the same neighbours (tests/methods/test_fast_eval.py).
        """
        if slot not in self.trees:
            from pykdtree.kdtree import KDTree

            self.trees[slot] = KDTree(np.asarray(self.xyz_np[slot], dtype=np.float64))
        return self.trees[slot]

    @property
    def device(self) -> torch.device:
        """Device of the tensors."""
        return self.xyz.device


@dataclass
class SampleBatch:
    """The samples of a batch: target point, R, label, triplet layout."""

    slot: Tensor
    """(S,) long: which cloud of the :class:`SceneBatch`."""
    point: Tensor
    """(S,) long: target point index in that cloud."""
    target: Tensor
    """(S, 3) float32 target point p in the network frame."""
    robot: Tensor
    """(S, 3) float32 R in the network frame (zeros for the flying gripper)."""
    robot_world: np.ndarray
    """(S, 3) float64 R in the world frame (NaN for the flying gripper)."""
    label: Tensor
    """(S,) float32 (zeros when unknown, e.g. when scoring)."""
    triplets: Tensor
    """(T, 3) long rows (anchor, positive, negative) into the samples; (0, 3) when none."""

    def __len__(self) -> int:
        return int(self.slot.shape[0])

    def subset(self, rows: slice) -> SampleBatch:
        """A contiguous slice of the samples (no triplets), for chunked scoring."""
        return SampleBatch(
            slot=self.slot[rows],
            point=self.point[rows],
            target=self.target[rows],
            robot=self.robot[rows],
            robot_world=self.robot_world[rows],
            label=self.label[rows],
            triplets=torch.zeros((0, 3), dtype=torch.long, device=self.slot.device),
        )


def scene_batch(clouds: Sequence[Cloud], device: torch.device | str) -> SceneBatch:
    """Stack clouds of one size into a :class:`SceneBatch` on ``device``."""
    centre = np.stack([c.centre for c in clouds])
    xyz_np = [(c.xyz - c.centre).astype(np.float32) for c in clouds]
    return SceneBatch(
        xyz=torch.from_numpy(np.stack(xyz_np)).to(device),
        on_target=torch.from_numpy(np.stack([c.on_target for c in clouds])).to(device),
        grouping=stack_groupings([c.grouping for c in clouds], device),
        centre=centre,
        xyz_np=xyz_np,
    )


def sample_batch(
    scene: SceneBatch,
    slot: np.ndarray,
    point: np.ndarray,
    robot_world: np.ndarray,
    label: np.ndarray | None = None,
    triplets: np.ndarray | None = None,
) -> SampleBatch:
    """A :class:`SampleBatch` for samples on the clouds of ``scene``."""
    device = scene.device
    slot = np.asarray(slot, dtype=np.int64)
    point = np.asarray(point, dtype=np.int64)
    robot_world = np.asarray(robot_world, dtype=np.float64).reshape(-1, 3)
    target = (
        np.stack([scene.xyz_np[s][p] for s, p in zip(slot, point, strict=True)])
        if len(slot)
        else np.zeros((0, 3))
    )
    robot = np.nan_to_num(robot_world - scene.centre[slot], nan=0.0)
    label = np.zeros(len(slot), dtype=np.float32) if label is None else np.asarray(label, dtype=np.float32)
    triplets = np.zeros((0, 3), dtype=np.int64) if triplets is None else np.asarray(triplets, dtype=np.int64)
    return SampleBatch(
        slot=torch.from_numpy(slot).to(device),
        point=torch.from_numpy(point).to(device),
        target=torch.from_numpy(np.asarray(target, dtype=np.float32)).to(device),
        robot=torch.from_numpy(robot.astype(np.float32)).to(device),
        robot_world=robot_world,
        label=torch.from_numpy(label).to(device),
        triplets=torch.from_numpy(triplets.reshape(-1, 3)).to(device),
    )


def collate(
    data: TrainingData, rows: np.ndarray, device: torch.device | str, *, triplets: bool = False
) -> tuple[SceneBatch, SampleBatch]:
    """Tensors of the samples ``rows`` (triplet layout: anchors, positives, negatives, in order)."""
    rows = np.asarray(rows, dtype=np.int64)
    cloud_ids, slot = np.unique(data.samples.cloud[rows], return_inverse=True)
    scene = scene_batch([data.clouds[i] for i in cloud_ids], device)
    layout = None
    if triplets:
        t = len(rows) // 3
        layout = np.stack([np.arange(t), np.arange(t) + t, np.arange(t) + 2 * t], axis=1)
    samples = sample_batch(
        scene, slot, data.samples.point[rows], data.samples.robot[rows], data.samples.label[rows], layout
    )
    return scene, samples


# ---------------------------------------------------------------------------------------------
# From dataset directories


def _check_dataset(ds: Any, method_name: str, task: str) -> None:
    """HarnessError when a dataset cannot train ``method_name`` for ``task`` (names found and expected)."""
    from methods.registry import entry

    row = entry(method_name)
    where = ds.directory
    if ds.task != task:
        raise HarnessError(
            f"{where}: dataset task is '{ds.task}' but training was asked for --task {task}; "
            f"pass --task {ds.task} or a {task} dataset"
        )
    gripper = bool(ds.manifest.get("gripper", False))
    if row.data == "gripper" and not gripper:
        raise HarnessError(
            f"{where}: '{method_name}' trains on flying-gripper data (manifest \"gripper\": true) but this "
            'dataset was collected with the Panda at R ("gripper": false); collect it with --gripper'
        )
    if row.data != "gripper" and gripper:
        raise HarnessError(
            f"{where}: '{method_name}' trains on robot data (the Panda at R) but this dataset was collected "
            "with the flying gripper (manifest \"gripper\": true); only 'w2a' trains on gripper data"
        )
    most = max_occluders(ds)
    if most is None:
        return  # specs that do not describe their occluders (hand-made datasets): nothing to check
    if row.data == "multi_occluder" and most <= 1:
        raise HarnessError(
            f"{where}: '{method_name}' trains on multi-occluder scenes but this dataset's anchor scenes "
            f"have at most {most} occluder; collect it from a multi-occluder scenario "
            "(scenarios/train_multi.yaml)"
        )
    if row.data == "one_occluder" and most > 1:
        raise HarnessError(
            f"{where}: '{method_name}' trains on one-occluder scenes (docs/PROTOCOL.md section 7) but "
            f"this dataset has anchor scenes with {most} occluders; use a one-occluder dataset "
            "(scenarios/train.yaml)"
        )


def max_occluders(ds: Any) -> int | None:
    """The most occluders in any anchor scene of a dataset (positives add one by design).

    None when the specs do not list occluders.
    """
    import json

    anchors = ds.records[ds.records["pair"] == "anchor"]
    specs = [json.loads(ds.specs[k]) for k in set(anchors["scene_key"])]
    if not specs or any("occluders" not in spec for spec in specs):
        return None
    return max(len(spec["occluders"]) for spec in specs)


def _build_clouds(
    ds: Any, keys: Iterable[str], *, num_points: int, config: BackboneConfig
) -> dict[str, Cloud]:
    """Each scene's resampled, grouped cloud, through the dataset's cache (``cache/clouds/``).

    Processes that load one dataset at once (two trainings started together) share the building:
    a scene whose cache another process is building now (:func:`harness.io.claimed`) is left for
    the end, by when it is usually there to read, so each process builds about its share and none
    builds one twice. The clouds do not depend on who built them.
    """
    from harness.io import claimed

    def build(key: str) -> Cloud:
        obs = ds.observation(key)
        cache = ds.directory / "cache" / "clouds" / f"{key}.grouping-n{num_points}.npz"
        return make_cloud(key, obs.xyz, obs.on_target, num_points=num_points, config=config, cache=cache)[0]

    out: dict[str, Cloud] = {}
    later: list[str] = []
    for key in keys:
        with claimed(ds.directory / "cache" / "clouds" / f"{key}.npz") as mine:
            if mine:
                out[key] = build(key)
            else:
                later.append(key)
    for key in later:
        with claimed(ds.directory / "cache" / "clouds" / f"{key}.npz", wait=True):
            out[key] = build(key)
    return out


def load_training_data(
    method_name: str,
    *,
    task: str,
    data_dirs: Sequence[str | Path],
    num_points: int,
    config: BackboneConfig = PAPER_BACKBONE,
    seed: int = 0,
    val_fraction: float = 0.1,
    progress: bool = True,
) -> TrainingData:
    """Training samples of ``method_name`` for ``task`` from dataset directories (module docstring).

    Triplet methods (ours, ours_no_of, ours_no_cl) use every complete triplet; the baselines use
    every record of the complete triplets as a plain labelled sample (docs/PROTOCOL.md section 7: the
    baselines train on the anchors and their pairs too), or every record when a dataset has no
    complete triplet at all (noted in ``info["notes"]``).
    """
    from harness.data.dataset import Dataset, nearest_point
    from methods.registry import canonical_name, entry

    method_name = canonical_name(method_name)
    if not data_dirs:
        raise HarnessError("no --data given: name at least one dataset directory")
    uses_robot = entry(method_name).data != "gripper"
    from methods.registry import method_class

    needs_triplets = bool(getattr(method_class(method_name), "needs_triplets", False))
    clouds: list[Cloud] = []
    cloud_index: dict[tuple[int, str], int] = {}
    tables: list[SampleTable] = []
    info: dict[str, Any] = {"data": [], "notes": []}
    group_offset = 0
    triplet_offset = 0
    for d, directory in enumerate(data_dirs):
        ds = Dataset(directory)
        _check_dataset(ds, method_name, task)
        # Relative to the repository when inside it: checkpoints are committed and shared.
        info["data"].append({"dir": display_path(directory), "manifest": ds.manifest})
        frame = ds.complete()
        if len(frame) == 0:
            anchors = int((ds.records["pair"] == "anchor").sum()) if len(ds.records) else 0
            if needs_triplets:
                raise HarnessError(
                    f"{directory}: no complete triplets (an anchor with both its positive and its negative "
                    f"pair); found {len(ds.records)} records, {anchors} anchors. '{method_name}' needs "
                    "triplets for its contrastive loss: collect with pairs enabled"
                )
            frame = ds.records.reset_index(drop=True)
            info["notes"].append(f"{directory}: no complete triplets; training on all {len(frame)} records")
        if len(frame) == 0:
            raise HarnessError(f"{directory}: the dataset holds no records; collect it first")
        if uses_robot:
            missing = int(frame["robot"].isna().sum())
            if missing:
                raise HarnessError(
                    f"{directory}: {missing} of {len(frame)} records have no robot position R, which "
                    f"'{method_name}' needs; was it collected with the flying gripper?"
                )
        keys = sorted(set(frame["scene_key"]))
        iterator = keys
        if progress:
            from tqdm import tqdm

            iterator = tqdm(keys, desc=f"clouds {Path(directory).name}", unit="scene", leave=False)
        built = _build_clouds(ds, iterator, num_points=num_points, config=config)
        for key in keys:
            cloud_index[(d, key)] = len(clouds)
            clouds.append(built[key])
        cloud = np.array([cloud_index[(d, k)] for k in frame["scene_key"]], dtype=np.int64)
        point = np.array(
            [nearest_point(_as_obs(clouds[c]), p) for c, p in zip(cloud, frame["point"], strict=True)],
            dtype=np.int64,
        )
        robot = np.array(
            [[np.nan] * 3 if r is None or not uses_robot else list(r) for r in frame["robot"]],
            dtype=np.float64,
        ).reshape(-1, 3)
        units = frame["unit"].to_numpy()
        unit_ids, group = np.unique(units, return_inverse=True)
        complete = frame["complete"].to_numpy(dtype=bool)
        item_key = frame["unit"].astype(str) + "/" + frame["item"].astype(str)
        _, item_id = np.unique(item_key.to_numpy(), return_inverse=True)
        triplet = np.where(complete, item_id + triplet_offset, -1)
        tables.append(
            SampleTable(
                cloud=cloud,
                point=point,
                robot=robot,
                label=frame["label"].to_numpy(dtype=np.float32),
                triplet=triplet.astype(np.int64),
                role=np.array([ROLES.get(p, ROLE_ANCHOR) for p in frame["pair"]], dtype=np.int8),
                group=(group + group_offset).astype(np.int64),
            )
        )
        group_offset += len(unit_ids)
        triplet_offset += int(item_id.max()) + 1 if len(item_id) else 0
    samples = SampleTable.concat(tables)
    data = split(clouds, samples, seed=seed, val_fraction=val_fraction, info=info)
    if needs_triplets and len(data.triplets) == 0:
        raise HarnessError(
            f"no complete triplet is left for training after the validation split ({len(samples)} samples); "
            "collect more data"
        )
    data.info.update(
        n_samples=len(samples),
        n_clouds=len(clouds),
        n_train=len(data.train),
        n_val=len(data.val),
        n_train_triplets=len(data.triplets),
        positives=int(samples.label.sum()),
    )
    return data


class _CloudView:
    """The bits of an Observation that ``nearest_point`` reads."""

    def __init__(self, xyz: np.ndarray):
        self.xyz = xyz


def _as_obs(cloud: Cloud) -> Any:
    return _CloudView(cloud.xyz)
