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
    """Registry name."""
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
        """``n`` target point indices to try (SPEC.md section 6).

        Each proposal draws uniformly among the ``candidates`` (default: every observed target
        point) scored above ``threshold``, falling back to the best-scored point when none is.
        """
        if candidates is None:
            candidates = np.flatnonzero(obs.on_target)
        if candidates.size == 0:
            return np.zeros(0, dtype=np.int64)
        scores = self.score(obs, robot_position, task, candidates)
        confident = candidates[scores > threshold]
        if confident.size == 0:
            return np.full(n, candidates[int(np.argmax(scores))], dtype=np.int64)
        return rng.choice(confident, size=n, replace=True).astype(np.int64)

    def save(self, path: Path) -> None:
        """Write a checkpoint."""
        raise NotImplementedError(f"method '{self.name}' has no checkpoint")

    @classmethod
    def load(cls, path: Path) -> Method:
        """Read a checkpoint written by :meth:`save`."""
        raise NotImplementedError(f"method '{cls.name}' has no checkpoint")
