"""Training, checkpoints and scoring shared by every learned method (SPEC.md section 5).

- :class:`AffordanceNet`: the torch module contract of a learned method (backbone features at
  the points a batch needs, then a method-specific head), and :class:`FeatureTable`, the
  per-point features it reads from (dense, or computed at query points only).
- :class:`LearnedMethod`: the :class:`~methods.base.Method` side: dense scoring of a scene in
  chunks, ``fit``, ``save`` and ``load`` with checks (method, task, architecture).
- :func:`train`: ``python -m harness train`` (dataset directories in, checkpoint file out),
  with the paper's optimiser (Adam lr 1e-3, weight decay 1e-5, lr x0.9 every 5000 iterations),
  per-epoch validation AP, a tqdm progress bar with ETA, an atomic checkpoint each epoch and
  resumption of an unfinished run of the same method / task / config.
- :data:`PROFILES`: the paper's scale and the CPU scale (see its docstring for the measurement).

Determinism: torch is seeded from the ``init`` seed stream, batches come from the
``epoch_order`` stream per epoch, so the same data and seed give the same weights on the CPU
(with the same thread count), and a resumed run equals an uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch import Tensor, nn

from harness.errors import HarnessError
from harness.provenance import code_version
from harness.seeding import int_seed
from harness.world.observation import Observation
from methods.backbone import PAPER_BACKBONE
from methods.base import Method
from methods.data import (
    SampleBatch,
    SceneBatch,
    TrainingData,
    collate,
    epoch_batches,
    make_cloud,
    sample_batch,
    scene_batch,
)

CHECKPOINT_FORMAT = "envaware-checkpoint"
CHECKPOINT_VERSION = 1
ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class TrainConfig:
    """How a method is trained (the model's own widths live in its model config)."""

    num_points: int = 10_000
    """Points per cloud (clouds are furthest-point resampled to exactly this many)."""
    batch_triplets: int = 10
    """Batch size in triplets (3 samples each); batches of plain samples hold 3x this many."""
    epochs: int = 100
    """Epochs to train."""
    iterations_per_epoch: int | None = None
    """None: an epoch is one pass over the class-balanced training data; a number: that many batches."""
    lr: float = 1e-3
    weight_decay: float = 1e-5
    lr_step: int = 5000
    """Iterations between learning-rate decays."""
    lr_gamma: float = 0.9
    val_fraction: float = 0.1
    """Share of the training scenes held out for the per-epoch validation AP."""
    seed: int = 0
    """Seed of every stream used in training (init, split, batch order)."""

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for checkpoints."""
        return dataclasses.asdict(self)


PROFILES: dict[str, TrainConfig] = {
    "paper": TrainConfig(num_points=10_000, batch_triplets=10, epochs=100, iterations_per_epoch=None),
    "cpu": TrainConfig(num_points=10_000, batch_triplets=10, epochs=4, iterations_per_epoch=120),
    "demo": TrainConfig(num_points=10_000, batch_triplets=10, epochs=1, iterations_per_epoch=40),
}
"""Training scales (``--profile``).

``paper``: the paper's scale: 10 000 points per cloud, batches of 10 triplets (30 samples), an
epoch is one pass over the class-balanced training data; 100 epochs (the paper does not state
its epoch count; our choice: ~16 000 iterations on the push data, ~45 000 on pull, where the
2 500 failures set the balanced size; three and nine lr decays).

``cpu``: what trains one method in about 30 minutes on the 2-core development machine, sized by
measurement. With the cached grouping and the last FP level evaluated at the target points
only, the backbone's cost hardly depends on the cloud size (its SA levels work on 1024 / 256 /
64 / 16 centroids whatever N is; dropping to 4096 points would save little), so the paper's
10 000 points and batch of 10 triplets are kept and only the number of iterations shrinks:
4 epochs of 120 iterations (480 iterations, 14 400 samples, ~2.7 balanced passes over the push
data). Measured with ``methods.bench.run()`` (synthetic 10 000-point scenes, one cloud per
scene and its positive, full training step), 1 thread on the shared 2-core machine, samples/s:
w2a 9.1, w2a_r 9.3, o2o 7.1, o2o_m 8.3, ours_no_of 12.6, ours_no_cl 12.2, ours 13.4 (2 threads:
15.9, 12.8, 9.3, 11.2, 21.8, 17.9, 18.6); on real data (data/train_push, 1 thread) ours 12.0,
o2o 8.7, w2a 11.3. So 14 400 samples take ~18-27 minutes for W2A and Ours and ~30-34 for O2O
on one thread, plus ~20 s of validation per epoch at the full data's 10 % split.
"""


def resolve_device(device: str | torch.device) -> torch.device:
    """``auto`` -> CUDA when available, else CPU; ``cuda`` without a GPU is an error."""
    name = str(device)
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise HarnessError("--device cuda asked for, but torch sees no CUDA device; use --device cpu or auto")
    if name not in ("cpu",) and not name.startswith("cuda"):
        raise HarnessError(f"unknown device '{name}'; allowed: auto, cpu, cuda")
    return torch.device(name)


# ---------------------------------------------------------------------------------------------
# The network contract


class FeatureTable:
    """Per-point backbone features addressed by (cloud slot, point index)."""

    def __init__(self, feats: Tensor, position: Tensor, *, identity: bool = False):
        self.feats = feats
        """(Q, F) rows."""
        self.position = position
        """(B, n) long: row of each (cloud, point) in ``feats``, -1 when not computed."""
        self.memo: dict[str, FeatureTable] = {}
        """Derived tables by name (see :meth:`mapped`)."""
        self.identity = identity
        """Dense table: the row of (cloud, point) is cloud * n + point (no lookup needed)."""

    @classmethod
    def dense(cls, feats: Tensor) -> FeatureTable:
        """From dense features (B, n, F)."""
        b, n, f = feats.shape
        pos = torch.arange(b * n, device=feats.device).view(b, n)
        return cls(feats.reshape(b * n, f), pos, identity=True)

    def __call__(self, cloud: Tensor, point: Tensor) -> Tensor:
        """Features of the given (cloud, point) pairs (any matching shapes) -> (..., F)."""
        if self.identity:
            return self.feats[cloud * self.position.shape[1] + point]
        return self.feats[self.position[cloud, point]]

    def mapped(self, fn: Callable[[Tensor], Tensor], key: str | None = None) -> FeatureTable:
        """A table of ``fn`` applied to every computed row (e.g. a linear layer).

        With ``key`` and outside autograd, the result is kept and reused (dense scoring calls the
        head once per chunk on the same table).
        """
        if key is not None and not torch.is_grad_enabled() and key in self.memo:
            return self.memo[key]
        table = FeatureTable(fn(self.feats), self.position, identity=self.identity)
        if key is not None and not torch.is_grad_enabled():
            self.memo[key] = table
        return table


@dataclass
class NetOutput:
    """What a network returns for a batch of samples."""

    logits: Tensor
    """(S,) affordance logits (sigmoid gives the score)."""
    embedding: Tensor | None = None
    """(S, D) the representation the triplet loss acts on (Ours: the field feature)."""


class MLP(nn.Sequential):
    """Linear layers with ReLU between them (none after the last)."""

    def __init__(self, widths: Sequence[int]):
        layers: list[nn.Module] = []
        for i, (a, b) in enumerate(zip(widths[:-1], widths[1:], strict=True)):
            layers.append(nn.Linear(a, b))
            if i < len(widths) - 2:
                layers.append(nn.ReLU(inplace=True))
        super().__init__(*layers)


class AffordanceNet(nn.Module):
    """Backbone features at the points a batch needs, then a method-specific head.

    Subclasses set ``backbone`` (a :class:`~methods.backbone.PointNet2Seg`) and implement
    :meth:`head`; they may override :meth:`prepare` (per-sample inputs computed from the clouds)
    and :meth:`needed_points` (which backbone features the head reads).
    """

    ARCH_VERSION: ClassVar[int] = 1
    """Bumped when a change makes older checkpoints of this network unusable."""
    uses_triplets: ClassVar[bool] = False
    """Whether batches are triplets and the loss has a triplet term."""
    score_chunk: ClassVar[int] = 4096
    """Target points per chunk in dense scoring (bounds memory)."""

    backbone: nn.Module

    def __init__(self, config: dict[str, Any]):
        super().__init__()
        self.config = dict(config)

    @classmethod
    def default_config(cls, method_name: str) -> dict[str, Any]:
        """The model config of a registered method using this network."""
        return {"backbone": PAPER_BACKBONE.to_dict()}

    @classmethod
    def build(cls, config: dict[str, Any], *, fresh: bool) -> AffordanceNet:
        """A network from its config; ``fresh=False`` when weights (and buffers) come from a checkpoint."""
        return cls(config)

    def prepare(self, scene: SceneBatch, samples: SampleBatch) -> dict[str, Any]:
        """Per-sample inputs derived from the clouds (nothing by default)."""
        return {}

    def needed_points(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any]
    ) -> tuple[Tensor, Tensor]:
        """(cloud, point) pairs whose backbone features the head reads (the target points by default)."""
        return samples.slot, samples.point

    def head(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> NetOutput:
        """Logits (and embedding) from the features."""
        raise NotImplementedError

    def features(self, scene: SceneBatch, query: tuple[Tensor, Tensor] | None = None) -> FeatureTable:
        """Backbone features, dense (``query=None``) or at the (deduplicated) query pairs."""
        if query is None:
            return FeatureTable.dense(self.backbone(scene.xyz, scene.grouping))
        cloud, point = (q.reshape(-1) for q in query)
        b, n = scene.xyz.shape[:2]
        keys = torch.unique(cloud * n + point)
        cloud, point = keys // n, keys % n
        feats = self.backbone(scene.xyz, scene.grouping, (cloud, point))
        position = torch.full((b, n), -1, dtype=torch.long, device=feats.device)
        position[cloud, point] = torch.arange(len(keys), device=feats.device)
        return FeatureTable(feats, position)

    def forward(
        self, scene: SceneBatch, samples: SampleBatch, table: FeatureTable | None = None
    ) -> NetOutput:
        """Logits for the samples; backbone features computed here unless ``table`` is given."""
        prep = self.prepare(scene, samples)
        if table is None:
            table = self.features(scene, self.needed_points(scene, samples, prep))
        return self.head(scene, samples, prep, table)

    def loss(self, out: NetOutput, samples: SampleBatch) -> tuple[Tensor, dict[str, float]]:
        """Training loss and its parts (BCE on logits by default)."""
        bce = nn.functional.binary_cross_entropy_with_logits(out.logits, samples.label)
        return bce, {"bce": float(bce.detach())}


# ---------------------------------------------------------------------------------------------
# Checkpoints


def _atomic_save(obj: dict[str, Any], path: Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The checkpoint dict at ``path``; HarnessError when missing or not a checkpoint of this harness."""
    path = Path(path)
    if not path.is_file():
        raise HarnessError(
            f"{path}: no such checkpoint; train one with `python -m harness train METHOD --task push|pull "
            f"--data DATASET_DIR --out {path}`"
        )
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for foreign or damaged files
        raise HarnessError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise HarnessError(f"{path}: not an envaware-bench checkpoint (no '{CHECKPOINT_FORMAT}' header)")
    if ckpt.get("format_version") != CHECKPOINT_VERSION:
        raise HarnessError(
            f"{path}: checkpoint format_version {ckpt.get('format_version')}, this code reads "
            f"{CHECKPOINT_VERSION}; "
            "retrain with this version"
        )
    return ckpt


def _config_key(ckpt: dict[str, Any]) -> dict[str, Any]:
    """What must match for a run to be resumed (everything but the epoch count)."""
    train = dict(ckpt["config"]["train"])
    train.pop("epochs", None)
    data = [{"dir": d["dir"], "manifest": d["manifest"]} for d in ckpt.get("data", [])]
    return {
        "method": ckpt["method"],
        "task": ckpt["task"],
        "train": train,
        "model": ckpt["config"]["model"],
        "arch_version": ckpt.get("arch_version"),
        "data": data,
    }


def _differences(found: dict[str, Any], expected: dict[str, Any]) -> list[str]:
    out = []
    for key in sorted(set(found) | set(expected)):
        a, b = found.get(key), expected.get(key)
        if a != b:
            if isinstance(a, dict) and isinstance(b, dict):
                out += [f"{key}.{d}" for d in _differences(a, b)]
            else:
                text_a, text_b = repr(a), repr(b)
                if len(text_a) > 80 or len(text_b) > 80:
                    out.append(f"{key} differs")
                else:
                    out.append(f"{key}: found {text_a}, expected {text_b}")
    return out


# ---------------------------------------------------------------------------------------------
# The Method side


def _digest(obs: Observation) -> bytes:
    """A content key of an observation's points and target mask (for the scoring caches)."""
    digest = zlib.crc32(np.ascontiguousarray(obs.xyz, dtype=np.float32).tobytes()).to_bytes(4, "little")
    digest += zlib.crc32(np.ascontiguousarray(obs.on_target).tobytes()).to_bytes(4, "little")
    return digest + len(obs).to_bytes(8, "little")


class LearnedMethod(Method):
    """A :class:`Method` backed by an :class:`AffordanceNet` and a checkpoint."""

    net_class: ClassVar[type[AffordanceNet]]
    needs_training = True

    def __init__(
        self,
        net: AffordanceNet | None = None,
        *,
        task: str | None = None,
        checkpoint: dict[str, Any] | None = None,
        device: str | torch.device = "auto",
    ):
        self.device = resolve_device(device)
        self.net = net.to(self.device).eval() if net is not None else None
        self.task = task
        self.checkpoint = checkpoint or {}
        """The checkpoint's header (everything but the weights)."""
        self.score_chunk = self.net_class.score_chunk
        self._feature_cache: tuple[bytes, SceneBatch, FeatureTable, np.ndarray] | None = None
        self._score_cache: tuple[tuple, np.ndarray] | None = None

    @classmethod
    def default_model_config(cls) -> dict[str, Any]:
        """Model config of this method."""
        return cls.net_class.default_config(cls.name)

    @property
    def checkpoint_meta(self) -> dict[str, Any]:
        """What the checkpoint says about itself (JSON-able; for result files and reports)."""
        c = self.checkpoint
        return {
            "method": c.get("method", self.name),
            "task": c.get("task", self.task),
            "profile": c.get("profile"),
            "code_version": c.get("code_version"),
            "epochs_done": c.get("epochs_done"),
            "epochs": c.get("epochs"),
            "finished": c.get("finished"),
            "val_ap": c.get("val_ap"),
            "data": [d.get("dir") for d in c.get("data", [])],
            "data_info": c.get("data_info"),
            "iterations": c.get("iteration"),
            "config": c.get("config"),
        }

    @property
    def num_points(self) -> int:
        """Points per cloud the network was trained with."""
        return int(self.checkpoint.get("config", {}).get("train", {}).get("num_points", 10_000))

    # -- training
    def fit(self, datasets: list[Path], *, task: str, **config: Any) -> dict[str, Any]:
        """Train with :func:`train` (keywords: out, profile, epochs, device, progress, seed), keep it."""
        out = config.pop("out", None)
        if out is None:
            raise HarnessError(f"{self.name}.fit needs out=PATH for its checkpoint")
        summary = train(self.name, task=task, data_dirs=datasets, out=out, **config)
        loaded = type(self).load(out, task=task, device=self.device)
        self.net, self.task, self.checkpoint = loaded.net, loaded.task, loaded.checkpoint
        self._feature_cache = self._score_cache = None
        return summary

    # -- scoring
    def _check_task(self, task: str) -> None:
        if self.net is None:
            raise HarnessError(f"method '{self.name}' has no weights: train it or load a checkpoint first")
        if self.task is not None and task != self.task:
            raise HarnessError(
                f"method '{self.name}' was trained for task '{self.task}' but is asked to score '{task}'; "
                f"load a {task} checkpoint"
            )

    def _robot(self, robot_position: np.ndarray | None) -> np.ndarray:
        if robot_position is None:
            if self.uses_robot:
                raise HarnessError(
                    f"method '{self.name}' needs the robot position R; got none (flying gripper?)"
                )
            return np.full(3, np.nan)
        return np.asarray(robot_position, dtype=np.float64).reshape(3)

    def _scene(self, obs: Observation) -> tuple[SceneBatch, FeatureTable, np.ndarray]:
        """The observation's cloud, its dense features and the map obs index -> cloud index (cached).

        Backbone features do not depend on R, so scoring one scene for several robot positions
        runs the backbone once.
        """
        digest = _digest(obs)
        if self._feature_cache is not None and self._feature_cache[0] == digest:
            return self._feature_cache[1:]
        config = self.net.backbone.config
        cloud, source = make_cloud("score", obs.xyz, obs.on_target, num_points=self.num_points, config=config)
        if len(source) == len(obs) and np.array_equal(source, np.arange(len(obs))):
            index = np.arange(len(obs), dtype=np.int64)
        else:  # resampled: each observed point reads the features of its nearest cloud point
            from scipy.spatial import cKDTree

            index = cKDTree(cloud.xyz).query(np.asarray(obs.xyz, dtype=np.float32), k=1)[1].astype(np.int64)
        scene = scene_batch([cloud], self.device)
        with torch.no_grad():
            table = self.net.features(scene)
        self._feature_cache = (digest, scene, table, index)
        return scene, table, index

    def score(
        self, obs: Observation, robot_position: np.ndarray | None, task: str, points: np.ndarray
    ) -> np.ndarray:
        """Scores of the points ``points`` of ``obs`` with the robot at R, all in one call, chunked."""
        self._check_task(task)
        points = np.asarray(points, dtype=np.int64).reshape(-1)
        if len(points) == 0:
            return np.zeros(0)
        robot = self._robot(robot_position)
        key = (_digest(obs), robot.tobytes(), zlib.crc32(points.tobytes()), len(points), self.score_chunk)
        if self._score_cache is not None and self._score_cache[0] == key:
            return self._score_cache[1].copy()  # propose() scores the same points again
        self.net.eval()
        scene, table, index = self._scene(obs)
        cloud_points = index[points]
        samples = sample_batch(
            scene, np.zeros(len(points), dtype=np.int64), cloud_points, np.tile(robot, (len(points), 1))
        )
        logits = []
        with torch.no_grad():
            for start in range(0, len(points), max(1, int(self.score_chunk))):
                chunk = samples.subset(slice(start, start + int(self.score_chunk)))
                logits.append(self.net(scene, chunk, table).logits)
        scores = torch.sigmoid(torch.cat(logits)).double().cpu().numpy()
        self._score_cache = (key, scores.copy())
        return scores

    # -- checkpoints
    def save(self, path: Path) -> None:
        """Write the weights with the header they were loaded or trained with."""
        if self.net is None:
            raise HarnessError(f"method '{self.name}' has no weights to save")
        header = {k: v for k, v in self.checkpoint.items() if k != "state"}
        header.setdefault("format", CHECKPOINT_FORMAT)
        header.setdefault("format_version", CHECKPOINT_VERSION)
        header.setdefault("method", self.name)
        header.setdefault("task", self.task)
        header.setdefault("arch_version", self.net_class.ARCH_VERSION)
        header.setdefault("config", {"train": TrainConfig().to_dict(), "model": self.net.config})
        _atomic_save({**header, "state": {"model": self.net.state_dict()}}, Path(path))

    @classmethod
    def load(
        cls, path: Path, *, task: str | None = None, device: str | torch.device = "auto"
    ) -> LearnedMethod:
        """Read a checkpoint of this method (and of ``task`` when given); clear errors otherwise."""
        ckpt = read_checkpoint(path)
        found = ckpt.get("method")
        if found != cls.name:
            raise HarnessError(
                f"{path}: checkpoint of method '{found}', expected '{cls.name}'; load it as '{found}' "
                f"or pass a '{cls.name}' checkpoint"
            )
        if task is not None and ckpt.get("task") != task:
            raise HarnessError(f"{path}: checkpoint trained for task '{ckpt.get('task')}', expected '{task}'")
        if ckpt.get("arch_version") != cls.net_class.ARCH_VERSION:
            raise HarnessError(
                f"{path}: checkpoint architecture version {ckpt.get('arch_version')}, this code builds "
                f"version {cls.net_class.ARCH_VERSION} of '{cls.name}'; retrain it"
            )
        config = ckpt.get("config", {}).get("model")
        try:
            net = cls.net_class.build(config, fresh=False)
            net.load_state_dict(ckpt["state"]["model"], strict=True)
        except Exception as exc:
            raise HarnessError(
                f"{path}: checkpoint config does not fit '{cls.name}' as this code builds it "
                f"({type(exc).__name__}: {str(exc)[:300]}); retrain it"
            ) from None
        header = {k: v for k, v in ckpt.items() if k != "state"}
        return cls(net, task=ckpt.get("task"), checkpoint=header, device=device)


# ---------------------------------------------------------------------------------------------
# Training loop


def predict_rows(
    net: AffordanceNet, data: TrainingData, rows: np.ndarray, device: torch.device, *, batch: int = 30
) -> np.ndarray:
    """Scores (sigmoid of logits) of the samples ``rows`` in evaluation mode."""
    was_training = net.training
    net.eval()
    out = []
    with torch.no_grad():
        for start in range(0, len(rows), batch):
            scene, samples = collate(data, rows[start : start + batch], device)
            out.append(torch.sigmoid(net(scene, samples).logits).cpu().numpy())
    net.train(was_training)
    return np.concatenate(out) if out else np.zeros(0)


def average_precision(labels: np.ndarray, scores: np.ndarray) -> float | None:
    """sklearn average precision, or None when the labels hold one class only."""
    from sklearn.metrics import average_precision_score

    labels = np.asarray(labels)
    if len(labels) == 0 or labels.min() == labels.max():
        return None
    return float(average_precision_score(labels > 0.5, scores))


def _seed_for(method_name: str, seed: int) -> int:
    return int_seed(seed, "init", zlib.crc32(method_name.encode()))


def fit_data(
    method_name: str,
    data: TrainingData,
    *,
    task: str,
    out: str | Path,
    train_config: TrainConfig,
    model_config: dict[str, Any] | None = None,
    profile: str = "custom",
    device: str | torch.device = "auto",
    progress: bool = True,
) -> dict[str, Any]:
    """Train ``method_name`` on prepared :class:`TrainingData`; checkpoint each epoch to ``out``.

    Resumes when ``out`` holds an unfinished run of the same method, task, configs and data;
    refuses (HarnessError) when it holds anything else. Returns the run's summary.
    """
    from methods.registry import canonical_name, method_class

    method_name = canonical_name(method_name)
    cls = method_class(method_name)
    if not issubclass(cls, LearnedMethod):
        raise HarnessError(f"method '{method_name}' does not train")
    dev = resolve_device(device)
    out = Path(out)
    model_config = dict(model_config or cls.default_model_config())
    tc = train_config
    header: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "format_version": CHECKPOINT_VERSION,
        "method": method_name,
        "task": task,
        "profile": profile,
        "arch_version": cls.net_class.ARCH_VERSION,
        "config": {"train": tc.to_dict(), "model": model_config},
        "data": data.info.get("data", []),
        "data_info": {k: v for k, v in data.info.items() if k != "data"},
        "code_version": code_version(),
        "epochs": tc.epochs,
    }
    state = None
    if out.exists():
        previous = read_checkpoint(out) if out.is_file() else None
        if previous is None:
            raise HarnessError(f"{out} exists and is not a file; pass another --out")
        diffs = _differences(_config_key(previous), _config_key(header))
        if diffs:
            status = "finished" if previous.get("finished") else "unfinished"
            raise HarnessError(
                f"{out} already holds a {status} run of '{previous.get('method')}' ({previous.get('task')}) "
                f"that differs from this one: {'; '.join(diffs[:6])}. Refusing to overwrite it: pass "
                "another --out or delete the file"
            )
        state = previous

    torch.manual_seed(_seed_for(method_name, tc.seed))
    net = cls.net_class.build(model_config, fresh=True).to(dev)
    optimiser = torch.optim.Adam(net.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
    scheduler = torch.optim.lr_scheduler.StepLR(optimiser, step_size=tc.lr_step, gamma=tc.lr_gamma)
    history: list[dict[str, Any]] = []
    iteration = 0
    start_epoch = 0
    resumed_from = None
    if state is not None:
        if state.get("exported"):
            raise HarnessError(
                f"{out} is an exported weights-only checkpoint ({state['exported']}); "
                "it cannot resume training: pass another --out"
            )
        net.load_state_dict(state["state"]["model"])
        optimiser.load_state_dict(state["state"]["optimizer"])
        scheduler.load_state_dict(state["state"]["scheduler"])
        history = list(state.get("history", []))
        iteration = int(state.get("iteration", 0))
        start_epoch = int(state.get("epochs_done", len(history)))
        resumed_from = start_epoch
        if start_epoch >= tc.epochs:
            _note(progress, f"{out}: run already finished ({start_epoch} epochs); nothing to train")
            return _summary(header, history, out, resumed_from, 0.0, 0, 0.0)
        _note(progress, f"{out}: resuming '{method_name}' at epoch {start_epoch + 1} of {tc.epochs}")

    # Every method draws whole triplets when the data has them, so all methods see the same
    # batches (and a triplet's anchor and negative share one backbone pass); plain samples otherwise.
    by_triplet = len(data.triplets) > 0
    if net.uses_triplets and not by_triplet:
        raise HarnessError(
            f"'{method_name}' needs complete triplets in the training split; the data has none"
        )

    def batches_of(epoch: int) -> list[np.ndarray]:
        return epoch_batches(
            data,
            triplets=by_triplet,
            batch_triplets=tc.batch_triplets,
            epoch=epoch,
            seed=tc.seed,
            iterations=tc.iterations_per_epoch,
        )

    per_epoch = len(batches_of(0)) if tc.iterations_per_epoch is None else tc.iterations_per_epoch
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=per_epoch * tc.epochs,
            initial=per_epoch * start_epoch,
            desc=f"train {method_name}",
            unit="it",
            file=sys.stderr,
            dynamic_ncols=True,
        )
    started = time.perf_counter()
    samples_seen = 0
    train_seconds = 0.0
    try:
        for epoch in range(start_epoch, tc.epochs):
            net.train()
            epoch_start = time.perf_counter()
            sums: dict[str, float] = {}
            batches = batches_of(epoch)
            for rows in batches:
                scene, samples = collate(data, rows, dev, triplets=by_triplet)
                output = net(scene, samples)
                loss, parts = net.loss(output, samples)
                optimiser.zero_grad(set_to_none=True)
                loss.backward()
                optimiser.step()
                scheduler.step()
                iteration += 1
                samples_seen += len(rows)
                parts["loss"] = float(loss.detach())
                for k, v in parts.items():
                    sums[k] = sums.get(k, 0.0) + v
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(epoch=epoch + 1, loss=f"{parts['loss']:.3f}")
            train_seconds += time.perf_counter() - epoch_start
            val_scores = predict_rows(net, data, data.val, dev)
            val_ap = average_precision(data.samples.label[data.val], val_scores)
            record = {
                "epoch": epoch + 1,
                "val_ap": val_ap,
                "iterations": len(batches),
                "seconds": round(time.perf_counter() - epoch_start, 3),
                **{f"train_{k}": v / max(1, len(batches)) for k, v in sums.items()},
            }
            history.append(record)
            if bar is not None:
                ap_text = "n/a" if val_ap is None else f"{val_ap:.3f}"
                bar.write(f"epoch {epoch + 1}/{tc.epochs}: loss {record['train_loss']:.4f}, val AP {ap_text}")
            ckpt = {
                **header,
                "epochs_done": epoch + 1,
                "finished": epoch + 1 >= tc.epochs,
                "iteration": iteration,
                "history": history,
                "val_ap": [h["val_ap"] for h in history],
                "state": {
                    "model": net.state_dict(),
                    "optimizer": optimiser.state_dict(),
                    "scheduler": scheduler.state_dict(),
                },
            }
            _atomic_save(ckpt, out)
    finally:
        if bar is not None:
            bar.close()
    seconds = time.perf_counter() - started
    return _summary(header, history, out, resumed_from, seconds, samples_seen, train_seconds)


def _note(progress: bool, text: str) -> None:
    if progress:
        print(text, file=sys.stderr)


def _summary(
    header: dict[str, Any],
    history: list[dict[str, Any]],
    out: Path,
    resumed_from: int | None,
    seconds: float,
    samples: int,
    train_seconds: float,
) -> dict[str, Any]:
    return {
        "method": header["method"],
        "task": header["task"],
        "profile": header["profile"],
        "out": str(out),
        "epochs_done": len(history),
        "epochs": header["epochs"],
        "val_ap": [h["val_ap"] for h in history],
        "history": history,
        "resumed_from": resumed_from,
        "seconds": round(seconds, 3),
        "samples_per_second": round(samples / train_seconds, 3) if train_seconds > 0 else None,
        "config": header["config"],
        "code_version": header["code_version"],
        "data": [d["dir"] for d in header["data"]],
        "data_info": header.get("data_info", {}),
    }


def export_weights(path: str | Path, *, half: bool = True) -> Path:
    """Shrink a finished checkpoint in place for shipping: weights only, optionally float16.

    The optimiser and scheduler state (two thirds of the file with Adam) are dropped, and float
    weights are stored in half precision (``load_state_dict`` casts them back to float32). The
    checkpoint keeps its metadata and records ``exported``; it can score but not resume training.
    """
    path = Path(path)
    ckpt = read_checkpoint(path)
    if not ckpt.get("finished"):
        raise HarnessError(f"{path}: training has not finished; export only finished checkpoints")
    model = ckpt["state"]["model"]
    if half:
        model = {k: v.half() if torch.is_floating_point(v) else v for k, v in model.items()}
    ckpt["state"] = {"model": model}
    ckpt["exported"] = {"dtype": "float16" if half else "float32", "optimizer": "dropped"}
    _atomic_save(ckpt, path)
    return path


def train(
    method_name: str,
    *,
    task: str,
    data_dirs: Sequence[str | Path],
    out: str | Path,
    profile: str = "cpu",
    epochs: int | None = None,
    device: str = "auto",
    progress: bool = True,
    seed: int | None = None,
) -> dict[str, Any]:
    """Train a learned method on dataset directories; write the checkpoint ``out`` (CLI ``harness train``).

    ``profile`` picks a :data:`PROFILES` entry; ``epochs`` and ``seed`` override it. Returns the
    summary (method, task, profile, config, data, code version, validation AP per epoch, ...).
    """
    from methods.registry import canonical_name, entry

    method_name = canonical_name(method_name)
    if not entry(method_name).needs_training:
        raise HarnessError(f"method '{method_name}' does not train")
    if task not in ("push", "pull"):
        raise HarnessError(f"unknown task '{task}'; allowed: pull, push")
    if profile not in PROFILES:
        from harness.errors import unknown

        raise HarnessError(unknown("profile", profile, PROFILES))
    tc = PROFILES[profile]
    if epochs is not None:
        if epochs < 1:
            raise HarnessError(f"--epochs must be at least 1, got {epochs}")
        tc = dataclasses.replace(tc, epochs=int(epochs))
    if seed is not None:
        tc = dataclasses.replace(tc, seed=int(seed))
    from methods.registry import method_class

    model_config = method_class(method_name).default_model_config()
    from methods.backbone import BackboneConfig
    from methods.data import load_training_data

    data = load_training_data(
        method_name,
        task=task,
        data_dirs=data_dirs,
        num_points=tc.num_points,
        config=BackboneConfig.from_dict(model_config["backbone"]),
        seed=tc.seed,
        val_fraction=tc.val_fraction,
        progress=progress,
    )
    return fit_data(
        method_name,
        data,
        task=task,
        out=out,
        train_config=tc,
        model_config=model_config,
        profile=profile,
        device=device,
        progress=progress,
    )


__all__ = [
    "PROFILES",
    "AffordanceNet",
    "FeatureTable",
    "LearnedMethod",
    "MLP",
    "NetOutput",
    "TrainConfig",
    "average_precision",
    "fit_data",
    "predict_rows",
    "read_checkpoint",
    "resolve_device",
    "train",
]
