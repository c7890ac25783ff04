"""Drawing target points for interactions from an observation (collection, `interact`, labels, SMA)."""

from __future__ import annotations

import numpy as np

from harness.interaction.record import Attempt
from harness.world.observation import Observation


class DistinctPoints:
    """Draws the target points of one scene and task, each cloud point at most once.

    For pull, a draw asks for a handle with probability ``handle_fraction`` (the paper's "half the
    interactions on the handles"); when every visible handle point is taken it falls back to another
    movable point and counts a handle shortfall. The generator is asked for the same draws in the
    same order as when points could repeat, so a scene with plenty of points draws what it drew.
    """

    def __init__(self, obs: Observation, task: str, *, handle_fraction: float = 0.5):
        self.obs = obs
        self.task = task
        self.handle_fraction = handle_fraction
        self.used = np.zeros(len(obs.xyz), dtype=bool)
        self.shortfall = 0
        """Draws that asked for a handle and found none left."""
        self.last_shortfall = False
        """Whether the latest draw was one of them."""

    def draw(self, rng: np.random.Generator, *, among: np.ndarray | None = None) -> int:
        """A point not drawn before (on a movable link, or within the mask ``among``); -1 if none is left."""
        self.last_shortfall = False
        pool = (self.obs.movable if among is None else among) & ~self.used
        movable = np.flatnonzero(pool)
        if movable.size == 0:
            return -1
        point = -1
        if among is None and self.task == "pull" and rng.random() < self.handle_fraction:
            handles = np.flatnonzero(self.obs.handle & ~self.used)
            if handles.size:
                point = int(rng.choice(handles))
            else:
                self.shortfall += 1
                self.last_shortfall = True
        if point < 0:
            point = int(rng.choice(movable))
        self.used[point] = True
        return point


def draw_point(obs: Observation, task: str, rng: np.random.Generator, *, handle_fraction: float = 0.5) -> int:
    """Index of a random point on a movable link; for pull, on a handle with ``handle_fraction``.

    One draw on its own (``harness interact``); a scene's several points come from
    :class:`DistinctPoints`. Returns -1 when the observation shows no movable point.
    """
    return DistinctPoints(obs, task, handle_fraction=handle_fraction).draw(rng)


def attempt_at(
    obs: Observation, index: int, *, task: str, robot: list[float] | None, seed: int, planner: str = "oracle"
) -> Attempt:
    """The Attempt of pushing / pulling observation point ``index``."""
    return Attempt(
        task=task,
        point=[float(v) for v in obs.xyz[index]],
        normal=[float(v) for v in obs.normal[index]],
        link=obs.link_names[int(obs.link[index])],
        robot=None if robot is None else [float(v) for v in robot],
        planner=planner,
        seed=int(seed),
        handle=bool(obs.handle[index]),
    )


def proposal_candidates(obs, count: int) -> np.ndarray:
    """The points every method scores for SMA: a furthest-point subset of the movable parts.

    Movable-part points only (doors, drawers and their handles), as the released evaluation
    scores them: it zeroes predictions off movable links, learned methods never see body points
    in training, and a uniform proposer would otherwise spend about half its trials on the
    static body. Deterministic (furthest-point sampling from the first movable point).
    """
    import fpsample

    target = np.flatnonzero(obs.movable)
    if len(target) <= count:
        return target
    pick = fpsample.bucket_fps_kdline_sampling(obs.xyz[target].astype(np.float64), count, h=5, start_idx=0)
    return np.sort(target[pick])
