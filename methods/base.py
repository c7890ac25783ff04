"""The interface every method implements: train from a dataset, score points given R, propose."""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from harness.world.observation import Observation


class Method(ABC):
    """An affordance method: per-point scores a(p | R, S) in [0, 1] and interaction proposals.

    Subclasses set the class attributes and implement :meth:`score`; learned methods also
    implement :meth:`fit`, :meth:`save` and :meth:`load`.
    """

    name: ClassVar[str]
    """Registry name: a short identifier; checkpoints are found as ``<name>_<task>.pt``."""
    title: ClassVar[str | None] = None
    """The method's name in the tables (default: ``name``; built-ins take theirs from the registry)."""
    data: ClassVar[str] = "one_occluder"
    """Training data it expects: ``one_occluder``, ``multi_occluder``, ``gripper`` or ``none``."""
    needs_training: ClassVar[bool] = True
    """Whether :meth:`fit` (or a checkpoint) must come before :meth:`score`."""
    uses_robot: ClassVar[bool] = True
    """Whether scores depend on the robot position R (False for Where2Act's flying gripper)."""
    has_affordance: ClassVar[bool] = True
    """Whether the method scores points at all (RRT-CA only proposes: no F-score / AP)."""
    planner: ClassVar[str] = "oracle"
    """Geometry its proposals are planned around in SMA: ``oracle`` meshes or the observed ``cloud``."""

    def fit(self, datasets: list[Path], *, task: str, **config: Any) -> dict[str, Any]:
        """Train on the datasets for ``task``; returns a summary (losses, validation AP)."""
        raise NotImplementedError(f"method '{self.name}' does not train")

    @abstractmethod
    def score(
        self, obs: Observation, robot_position: np.ndarray | None, task: str, points: np.ndarray
    ) -> np.ndarray:
        """Scores in [0, 1] for the observation's points with indices ``points`` ((M,) int)."""

    def propose(
        self,
        obs: Observation,
        robot_position: np.ndarray | None,
        task: str,
        rng: np.random.Generator,
        *,
        n: int,
        threshold: float,
        candidates: np.ndarray | None = None,
    ) -> np.ndarray:
        """``n`` distinct target point indices to try (docs/PROTOCOL.md section 9).

        Proposals are drawn without replacement: uniformly among the ``candidates`` (default:
        every observed movable-part point) scored above ``threshold``, then, when fewer than ``n`` are,
        the best-scored remaining candidates in order of score. ``n`` proposals are therefore
        ``min(n, len(candidates))`` different points: a method never spends two trials on one point.
        """
        if candidates is None:
            candidates = np.flatnonzero(obs.movable)
        candidates = np.asarray(candidates, dtype=np.int64)
        if candidates.size == 0:
            return np.zeros(0, dtype=np.int64)
        scores = np.asarray(self.score(obs, robot_position, task, candidates), dtype=float)
        return distinct_proposals(candidates, scores, rng, n=n, threshold=threshold)

    def save(self, path: Path) -> None:
        """Write a checkpoint."""
        raise NotImplementedError(f"method '{self.name}' has no checkpoint")

    @classmethod
    def load(cls, path: Path) -> Method:
        """Read a checkpoint written by :meth:`save`."""
        raise NotImplementedError(f"method '{cls.name}' has no checkpoint")


def distinct_proposals(
    candidates: np.ndarray, scores: np.ndarray, rng: np.random.Generator, *, n: int, threshold: float
) -> np.ndarray:
    """``min(n, len(candidates))`` different candidates: the confident ones first, then the best.

    Confident candidates (score above ``threshold``) are drawn uniformly without replacement;
    if fewer than ``n`` are confident, the rest are the highest-scored of the others (ties
    broken by candidate order, so the result is deterministic given ``rng``).
    """
    confident = np.flatnonzero(scores > threshold)
    take = min(n, confident.size)
    picked = rng.choice(confident, size=take, replace=False) if take else np.zeros(0, dtype=np.int64)
    if take < n:
        rest = np.flatnonzero(scores <= threshold)
        order = rest[np.argsort(-scores[rest], kind="stable")]
        picked = np.concatenate([picked, order[: n - take]])
    return candidates[picked.astype(np.int64)]
