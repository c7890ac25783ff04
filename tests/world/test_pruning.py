"""The compiled bound tests give the pairs of the numpy expressions they replaced, in the same order."""

from __future__ import annotations

import numpy as np
import pytest

from harness.world import pruning


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def test_box_candidates_are_numpys_argwhere(rng):
    for n, m in ((17, 40), (17, 1), (3, 0), (0, 5)):
        centres = rng.uniform(-1.0, 1.0, (n, 3))
        reach = rng.uniform(0.05, 0.4, n)
        lo = rng.uniform(-1.0, 1.0, (m, 3))
        hi = lo + rng.uniform(0.0, 0.5, (m, 3))
        below = np.maximum(lo[None] - centres[:, None], 0.0)
        gap = np.linalg.norm(below + np.maximum(centres[:, None] - hi[None], 0.0), axis=2)
        expected = np.argwhere(gap <= reach[:, None]).reshape(-1, 2)
        got = pruning.box_candidates(centres, reach, lo, hi)
        assert np.array_equal(got, expected)
        if (n, m) == (17, 40):
            assert 0 < len(expected) < n * m  # neither no pair nor every pair


def test_a_sphere_inside_a_box_or_touching_it_is_a_candidate():
    lo, hi = np.zeros((1, 3)), np.ones((1, 3))
    centres = np.array([[0.5, 0.5, 0.5], [1.1, 0.5, 0.5], [1.3, 0.5, 0.5]])
    reach = np.array([0.01, 0.1 + 1e-12, 0.1])
    assert pruning.box_candidates(centres, reach, lo, hi).tolist() == [[0, 0], [1, 0]]


def test_close_pairs_are_numpys_flatnonzero(rng):
    centres = rng.uniform(-0.5, 0.5, (30, 3))
    a, b = rng.integers(0, 30, 200), rng.integers(0, 30, 200)
    reach = rng.uniform(0.1, 0.6, 200)
    expected = np.flatnonzero(np.linalg.norm(centres[a] - centres[b], axis=1) <= reach)
    got = pruning.close_pairs(centres, a, b, reach)
    assert 0 < len(got) < 200
    assert np.array_equal(got, expected)


def test_sphere_centres_are_the_link_frames_applied(rng):
    stacked = rng.normal(size=(15, 4, 4))
    rows = rng.integers(0, 15, 40)
    local = rng.normal(size=(40, 3))
    frames = stacked[rows]
    expected = np.einsum("nij,nj->ni", frames[:, :3, :3], local) + frames[:, :3, 3]
    assert np.allclose(pruning.sphere_centres(stacked, rows, local), expected, rtol=0.0, atol=1e-12)
