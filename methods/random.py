"""The floor: uniform random scores, independent of the scene and of R."""

from __future__ import annotations

import zlib

import numpy as np

from harness.world.observation import Observation
from methods.base import Method


class RandomScores(Method):
    """Scores drawn uniformly in [0, 1]; a lower bound in every table and a test double for the harness.

    The scores are a deterministic function of the queried points' coordinates, so the same
    observation always gets the same scores.
    """

    name = "random"
    needs_training = False
    uses_robot = False

    def score(
        self, obs: Observation, robot_position: np.ndarray | None, task: str, points: np.ndarray
    ) -> np.ndarray:
        """Uniform scores seeded by the bytes of the queried points and the task."""
        xyz = np.ascontiguousarray(obs.xyz[points], dtype=np.float32)
        seed = zlib.crc32(xyz.tobytes() + task.encode())
        return np.random.default_rng(seed).random(len(points))
