"""RRT-CA: no learning; uniform target points, planned around the observed point cloud only."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from harness.world.observation import Observation
from methods.base import Method


class RRTCollisionAware(Method):
    """The planning baseline of the paper (docs/PROTOCOL.md section 8).

    It proposes points uniformly on the observed movable parts and reaches them with
    RRT-Connect avoiding the observed cloud (what a real robot knows), not the simulator's meshes.
    It scores nothing, so it has SMA only (no F-score / AP).
    """

    name = "rrt_ca"
    needs_training = False
    has_affordance = False
    planner: ClassVar[str] = "cloud"

    def score(
        self, obs: Observation, robot_position: np.ndarray | None, task: str, points: np.ndarray
    ) -> np.ndarray:
        """Not defined for a planner: raises."""
        raise NotImplementedError("rrt_ca has no affordance scores (SMA only)")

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
        """``n`` distinct points drawn uniformly on the observed movable parts (or the candidates)."""
        if candidates is None:
            candidates = np.flatnonzero(obs.movable)
        if candidates.size == 0:
            return np.zeros(0, dtype=np.int64)
        return rng.choice(candidates, size=min(n, candidates.size), replace=False).astype(np.int64)
