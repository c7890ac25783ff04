"""Drawing target points for interactions from an observation (collection, `interact`, labels, SMA)."""

from __future__ import annotations

import numpy as np

from harness.interaction.record import Attempt
from harness.world.observation import Observation


def draw_point(obs: Observation, task: str, rng: np.random.Generator, *, handle_fraction: float = 0.5) -> int:
    """Index of a random point on a movable link; for pull, on a handle with ``handle_fraction``.

    Returns -1 when the observation shows no movable point.
    """
    movable = np.flatnonzero(obs.movable)
    if movable.size == 0:
        return -1
    if task == "pull" and rng.random() < handle_fraction:
        handles = np.flatnonzero(obs.handle)
        if handles.size:
            return int(rng.choice(handles))
    return int(rng.choice(movable))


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
