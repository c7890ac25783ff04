"""The interval over training seeds and scenes (metrics.seed_bootstrap): its coverage, spread known."""

from __future__ import annotations

import numpy as np
import pytest

from harness.evaluation import metrics


def _experiment(rng, seeds: int, scenes: int, seed_sd: float, scene_sd: float = 0.05, noise_sd: float = 0.05):
    """Per-scene values of each seed: mu (0.5) + seed offset + scene effect (shared by all seeds) + noise."""
    a = rng.normal(0, seed_sd, size=seeds)
    b = rng.normal(0, scene_sd, size=scenes)
    x = 0.5 + a[:, None] + b[None, :] + rng.normal(0, noise_sd, size=(seeds, scenes))
    return [lambda drawn, row=row: float(row[drawn].mean()) for row in x]


def test_it_is_the_scene_bootstrap_with_one_seed():
    g = np.random.default_rng(0)
    x = g.normal(size=30)
    groups = np.arange(30)
    one = metrics.seed_bootstrap(groups, [lambda d: float(x[d].mean())], n=300, rng=np.random.default_rng(5))
    scene = metrics.bootstrap_ci(groups, lambda i: float(x[i].mean()), n=300, rng=np.random.default_rng(5))
    assert one["seeds"] == 1 and one["mean"] == float(x.mean()) and one["ci"] == scene


def test_it_widens_when_seeds_disagree():
    widths = {}
    for seed_sd in (0.0, 0.05):
        fns = _experiment(np.random.default_rng(1), seeds=5, scenes=60, seed_sd=seed_sd)
        r = metrics.seed_bootstrap(np.arange(60), fns, n=400, rng=np.random.default_rng(2))
        widths[seed_sd] = r["ci"][1] - r["ci"][0]
        assert len(r["per_seed"]) == 5 and r["mean"] == np.mean(r["per_seed"])
    assert widths[0.05] > 1.5 * widths[0.0]


def test_its_coverage_of_the_true_mean_is_about_nominal_when_the_seed_spread_is_known():
    """200 experiments of 8 seeds x 40 scenes with a between-seed sd equal to the scenes': the 95%
    interval holds the true mean (0.5) in 88-99% of them (91.5% measured; drawing scenes anew for
    each seed, nested rather than crossed, gave 87.5%)."""
    rng = np.random.default_rng(11)
    hits = 0
    for _ in range(200):
        fns = _experiment(rng, seeds=8, scenes=40, seed_sd=0.05)
        lo, hi = metrics.seed_bootstrap(np.arange(40), fns, n=300, rng=rng)["ci"]
        hits += lo <= 0.5 <= hi
    assert 0.88 <= hits / 200 <= 0.99, hits


def test_a_difference_of_one_seed_each_is_the_paired_scene_bootstrap():
    g = np.random.default_rng(3)
    x, z = g.normal(size=30), g.normal(size=30)
    groups = np.arange(30)
    fa, fb = (lambda d: float(x[d].mean())), (lambda d: float(z[d].mean()))
    for paired in (True, False):
        got = metrics.seed_difference(
            groups, [fa], [fb], paired_seeds=paired, n=300, rng=np.random.default_rng(4)
        )
        want = metrics.paired_bootstrap(groups, fa, fb, n=300, rng=np.random.default_rng(4))
        assert got["delta"] == pytest.approx(want["delta"]) and got["ci"] == pytest.approx(want["ci"])
        assert got["seeds"] == [1, 1]


def test_a_difference_over_seeds_widens_with_their_spread_and_pairs_what_it_is_told():
    a = _experiment(np.random.default_rng(1), seeds=4, scenes=60, seed_sd=0.05)
    b = _experiment(np.random.default_rng(2), seeds=2, scenes=60, seed_sd=0.05)
    flat = _experiment(np.random.default_rng(1), seeds=4, scenes=60, seed_sd=0.0)
    groups = np.arange(60)
    spread = metrics.seed_difference(groups, a, b, paired_seeds=False, n=400, rng=np.random.default_rng(5))
    calm = metrics.seed_difference(
        groups, flat, b[:1], paired_seeds=False, n=400, rng=np.random.default_rng(5)
    )
    assert spread["seeds"] == [4, 2] and spread["ci"][1] - spread["ci"][0] > calm["ci"][1] - calm["ci"][0]
    means = [np.mean([f(groups) for f in fns]) for fns in (a, b)]
    assert spread["delta"] == pytest.approx(means[0] - means[1])
    with pytest.raises(ValueError, match="as many seeds"):
        metrics.seed_difference(groups, a, b, paired_seeds=True, n=10, rng=np.random.default_rng(0))


def test_paired_seeds_draw_as_the_seed_bootstrap_of_the_per_seed_differences():
    a = _experiment(np.random.default_rng(1), seeds=3, scenes=40, seed_sd=0.05)
    b = _experiment(np.random.default_rng(2), seeds=3, scenes=40, seed_sd=0.05)
    groups = np.arange(40)
    got = metrics.seed_difference(groups, a, b, paired_seeds=True, n=200, rng=np.random.default_rng(9))
    diffs = [lambda d, fa=fa, fb=fb: fa(d) - fb(d) for fa, fb in zip(a, b, strict=True)]
    want = metrics.seed_bootstrap(groups, diffs, n=200, rng=np.random.default_rng(9))
    assert got["delta"] == pytest.approx(want["mean"]) and got["ci"] == pytest.approx(want["ci"])
    assert 0 <= got["p"] <= 1


def test_holm_steps_down_and_counts_comparisons_without_a_p_value():
    assert metrics.holm([0.01, 0.04, 0.03]) == [True, False, False]  # 0.01 <= 0.05/3; 0.03 > 0.05/2
    assert metrics.holm([0.001, 0.02, 0.04]) == [True, True, True]  # 0.05/3, 0.05/2, 0.05/1
    assert metrics.holm([0.02, None]) == [True, False] and metrics.holm([0.03, None]) == [False, False]
