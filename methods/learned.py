"""The base class of a learned method: a network, a checkpoint, dense scoring, fit, save, load.

Subclass :class:`LearnedMethod` with a ``name`` and a ``net_class`` (an
:class:`~methods.network.AffordanceNet`); the harness trains it with ``harness train`` (the
training loop of :mod:`methods.training`), saves it to ``<name>_<task>.pt``
(:mod:`methods.checkpoints`) and scores with :meth:`LearnedMethod.score`. The built-in learned
methods (W2A, W2A-R, O2O, O2O-M, Ours and its ablations) are exactly such subclasses.
"""

from __future__ import annotations

import zlib
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from harness.errors import HarnessError
from harness.world.observation import Observation
from methods.base import Method
from methods.checkpoints import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_VERSION,
    atomic_save,
    read_checkpoint,
    scored_weights,
    weights_of,
)
from methods.data import SceneBatch, make_cloud, sample_batch, scene_batch
from methods.network import AffordanceNet, FeatureTable, resolve_device


def _digest(obs: Observation) -> bytes:
    """A content key of an observation's points and target mask (for the scoring caches)."""
    digest = zlib.crc32(np.ascontiguousarray(obs.xyz, dtype=np.float32).tobytes()).to_bytes(4, "little")
    digest += zlib.crc32(np.ascontiguousarray(obs.on_target).tobytes()).to_bytes(4, "little")
    return digest + len(obs).to_bytes(8, "little")


def validation_threshold(ckpt: dict[str, Any], weights: str | None) -> float | None:
    """The score threshold that maximised F on the checkpoint's own validation split, for ``weights``, at
    its last epoch (the calibrated threshold; None for a checkpoint trained before it was kept)."""
    history = ckpt.get("history") or [{}]
    found = ((history[-1].get("validation") or {}).get(weights or "last") or {}).get("best_f") or {}
    threshold = found.get("threshold")
    return None if threshold is None else float(threshold)


class LearnedMethod(Method):
    """A :class:`Method` backed by an :class:`AffordanceNet` and a checkpoint."""

    net_class: ClassVar[type[AffordanceNet]]
    """The network this method trains and scores with."""
    needs_training = True
    needs_triplets: ClassVar[bool] = False
    """Whether training needs complete triplets (anchor, positive, negative) in the datasets."""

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
            "weights": c.get("scored_weights"),
            "threshold": validation_threshold(c, c.get("scored_weights")),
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
        from methods.training import train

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

    def context_reliance(
        self, obs: Observation, robots: np.ndarray | None, task: str, points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Logits of ``points`` as scored, and with the head's context feature made uniform.

        ``robots``: each point's R (rows, world frame), or None for a method without a robot. The
        context (:meth:`methods.network.AffordanceNet.context`: Ours' field feature, O2O's pooled
        robot-point feature, W2A-R's robot feature) of every point is replaced by its mean over
        ``points``, everything else kept: how far the scores move is how much the method reads it
        (``harness reliance``). None when the network has no context (W2A).
        """
        self._check_task(task)
        if getattr(self.net, "context_name", None) is None:
            return None
        points = np.asarray(points, dtype=np.int64).reshape(-1)
        if robots is None:
            robots = np.full((len(points), 3), np.nan)
        robots = np.asarray(robots, dtype=np.float64).reshape(len(points), 3)
        self.net.eval()
        scene, table, index = self._scene(obs)
        samples = sample_batch(scene, np.zeros(len(points), dtype=np.int64), index[points], robots)
        with torch.no_grad():
            prep = self.net.prepare(scene, samples)
            context = self.net.context(scene, samples, prep, table)
            scored = self.net.head(scene, samples, {**prep, "context": context}, table).logits
            uniform = context.mean(dim=0, keepdim=True).expand_as(context)
            replaced = self.net.head(scene, samples, {**prep, "context": uniform}, table).logits
        return scored.double().cpu().numpy(), replaced.double().cpu().numpy()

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
        from methods.training import TrainConfig

        header.setdefault("config", {"train": TrainConfig().to_dict(), "model": self.net.config})
        atomic_save({**header, "state": {"model": self.net.state_dict()}}, Path(path))

    @classmethod
    def load(
        cls,
        path: Path,
        *,
        task: str | None = None,
        device: str | torch.device = "auto",
        weights: str | None = None,
    ) -> LearnedMethod:
        """Read a checkpoint of this method (and of ``task`` when given); clear errors otherwise.

        ``weights`` (:data:`methods.checkpoints.WEIGHTS`) picks which of the checkpoint's weights to
        score with; None: the protocol's (:func:`methods.checkpoints.scored_weights`).
        """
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
        if weights is None:
            weights, chosen = scored_weights(ckpt, path)
        else:
            chosen = weights_of(ckpt, weights)
            if chosen is None:
                raise HarnessError(f"{path}: no '{weights}' weights in this checkpoint")
        try:
            net = cls.net_class.build(config, fresh=False)
            net.load_state_dict(chosen, strict=True)
        except HarnessError:
            raise
        except Exception as exc:
            raise HarnessError(
                f"{path}: checkpoint config does not fit '{cls.name}' as this code builds it "
                f"({type(exc).__name__}: {str(exc)[:300]}); retrain it"
            ) from None
        header = {k: v for k, v in ckpt.items() if k != "state"}
        header["scored_weights"] = weights
        return cls(net, task=ckpt.get("task"), checkpoint=header, device=device)
