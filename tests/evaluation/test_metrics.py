"""Metrics: balanced sets, F-score and AP against sklearn, SMA, bootstrap intervals."""

from __future__ import annotations

import numpy as np
from sklearn.metrics import average_precision_score, f1_score

from harness.evaluation import metrics


def test_balance_is_two_times_minority_and_deterministic():
    labels = np.array([1] * 7 + [0] * 30)
    a = metrics.balance(labels, np.random.default_rng(3))
    b = metrics.balance(labels, np.random.default_rng(3))
    assert np.array_equal(a, b) and len(a) == 14 and labels[a].sum() == 7
    assert len(metrics.balance(np.ones(5), np.random.default_rng(0))) == 0


def test_f_score_and_ap_match_sklearn():
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 2, 200)
    scores = np.clip(labels * 0.3 + rng.random(200) * 0.7, 0, 1)
    assert np.isclose(metrics.f_score(labels, scores), f1_score(labels, scores > 0.5))
    assert np.isclose(metrics.average_precision(labels, scores), average_precision_score(labels, scores))
    assert metrics.average_precision(np.zeros(4), np.ones(4)) is None


def test_numpy_metrics_equal_sklearn_with_ties_and_edge_cases():
    """The numpy F1 and AP are scikit-learn's, to rounding, on tied, rounded and degenerate scores."""
    rng = np.random.default_rng(5)
    for trial in range(300):
        n = int(rng.integers(1, 60))
        labels = rng.integers(0, 2, n)
        scores = np.round(rng.random(n), int(rng.integers(0, 3)))  # 0-2 decimals: many ties
        if trial % 7 == 0:
            scores = np.full(n, 0.5)
        f = f1_score(labels, scores > 0.5, zero_division=0)
        assert abs(metrics.f_score(labels, scores) - f) < 1e-12, (labels, scores)
        if labels.sum():
            ap = average_precision_score(labels, scores)
            assert abs(metrics.average_precision(labels, scores) - ap) < 1e-12, (labels, scores)


def test_sma_and_bootstrap():
    wins = np.array([1, 0, 0, 1, 1, 0, 0, 0])
    groups = np.array([0, 0, 1, 1, 2, 2, 3, 3])
    assert metrics.sma(wins) == 3 / 8
    ci = metrics.bootstrap_ci(groups, lambda i: metrics.sma(wins[i]), n=500, rng=np.random.default_rng(1))
    assert 0.0 <= ci[0] <= 3 / 8 <= ci[1] <= 1.0
    same = metrics.bootstrap_ci(groups, lambda i: metrics.sma(wins[i]), n=500, rng=np.random.default_rng(1))
    assert ci == same
    constant = metrics.bootstrap_ci(groups, lambda i: 0.5, n=50, rng=np.random.default_rng(1))
    assert constant == [0.5, 0.5]
