"""Drawing target points: every labelled point of a scene is a distinct cloud point."""

from __future__ import annotations

import numpy as np

from harness.interaction.points import DistinctPoints, draw_point
from harness.world.observation import (
    SEGMENT_OCCLUDER,
    SEGMENT_TARGET_BODY,
    SEGMENT_TARGET_HANDLE,
    SEGMENT_TARGET_MOVABLE,
    Observation,
)


def _obs(movable: int, handles: int) -> Observation:
    segment = np.array(
        [SEGMENT_TARGET_BODY] * 5
        + [SEGMENT_TARGET_MOVABLE] * movable
        + [SEGMENT_TARGET_HANDLE] * handles
        + [SEGMENT_OCCLUDER] * 5,
        np.int8,
    )
    n = len(segment)
    return Observation(
        xyz=np.zeros((n, 3), np.float32),
        normal=np.zeros((n, 3), np.float32),
        segment=segment,
        link=np.zeros(n, np.int16),
        occluder=np.full(n, -1, np.int16),
        link_names=("door",),
    )


def test_points_never_repeat_and_handles_run_short():
    obs = _obs(movable=20, handles=3)
    drawer = DistinctPoints(obs, "pull", handle_fraction=1.0)
    picks = [drawer.draw(np.random.default_rng(j)) for j in range(10)]
    assert len(set(picks)) == 10
    assert all(obs.movable[p] for p in picks)
    assert sum(obs.handle[p] for p in picks) == 3  # every handle point, then the others
    assert drawer.shortfall == 7


def test_points_run_out_instead_of_repeating():
    obs = _obs(movable=2, handles=1)
    drawer = DistinctPoints(obs, "push")
    picks = [drawer.draw(np.random.default_rng(j)) for j in range(5)]
    assert sorted(p for p in picks if p >= 0) == [5, 6, 7] and picks.count(-1) == 2
    assert drawer.shortfall == 0  # push never asks for a handle


def test_a_mask_restricts_the_draw_and_still_excludes_taken_points():
    obs = _obs(movable=4, handles=0)
    drawer = DistinctPoints(obs, "push")
    only = np.zeros(len(obs.xyz), bool)
    only[[5, 6]] = True
    assert {drawer.draw(np.random.default_rng(k), among=only) for k in range(2)} == {5, 6}
    assert drawer.draw(np.random.default_rng(9), among=only) == -1


def test_a_single_draw_matches_the_first_distinct_draw():
    """With nothing taken yet, the distinct drawer asks the generator for what draw_point asks."""
    obs = _obs(movable=30, handles=4)
    for seed in range(20):
        first = DistinctPoints(obs, "pull").draw(np.random.default_rng(seed))
        assert first == draw_point(obs, "pull", np.random.default_rng(seed))
