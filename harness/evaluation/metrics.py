"""The metrics of docs/PROTOCOL.md section 9: F-score and AP on a class-balanced set, SMA, bootstrap CIs."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

THRESHOLD = 0.5
"""A point is predicted positive iff its score exceeds this."""


def balance(labels: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices of a class-balanced subset: every minority example and as many majority ones.

    Released code: 2 x min(#pos, #neg) examples. The majority subset is drawn by ``rng``; the
    returned indices are sorted, so the subset is a deterministic function of labels and rng.
    """
    labels = np.asarray(labels)
    pos, neg = np.flatnonzero(labels == 1), np.flatnonzero(labels == 0)
    k = min(len(pos), len(neg))
    if k == 0:
        return np.zeros(0, dtype=np.int64)
    pick = [
        rng.choice(pos, k, replace=False) if len(pos) > k else pos,
        rng.choice(neg, k, replace=False) if len(neg) > k else neg,
    ]
    return np.sort(np.concatenate(pick)).astype(np.int64)


def f_score(labels: np.ndarray, scores: np.ndarray, threshold: float = THRESHOLD) -> float | None:
    """F1 of the positive class with predictions ``scores > threshold`` (0.5, the paper's); None for an
    empty set.

    Computed as scikit-learn's binary F1 with ``zero_division=0`` does (2 tp / (2 tp + fp + fn)),
    in numpy: the bootstraps call it tens of thousands of times, where scikit-learn's input
    validation costs a millisecond a call. tests/evaluation/test_metrics.py checks it against
    scikit-learn.
    """
    labels = np.asarray(labels)
    if labels.size == 0:
        return None
    predicted = np.asarray(scores) > threshold
    positive = labels == 1
    tp = int(np.count_nonzero(predicted & positive))
    denominator = (
        2 * tp + int(np.count_nonzero(predicted & ~positive)) + int(np.count_nonzero(~predicted & positive))
    )
    return 0.0 if denominator == 0 else float(2 * tp / denominator)


def average_precision(labels: np.ndarray, scores: np.ndarray) -> float | None:
    """Average precision as scikit-learn computes it; None when the set has no positive.

    sum over the distinct score thresholds, from the highest, of (recall gain) x precision, with
    tied scores forming one threshold (scikit-learn's ``_binary_clf_curve``: a stable descending
    sort). Written in numpy for the bootstraps' sake; checked against scikit-learn in the tests.
    """
    labels = np.asarray(labels)
    if labels.size == 0 or labels.sum() == 0:
        return None
    scores = np.asarray(scores, dtype=float)
    order = np.argsort(scores, kind="mergesort")[::-1]
    y = (labels[order] == 1).astype(np.float64)
    s = scores[order]
    last = np.r_[np.flatnonzero(np.diff(s)), y.size - 1]  # the last index of each distinct score
    tps = np.cumsum(y)[last]
    fps = 1 + last - tps
    precision = tps / (tps + fps)
    recall = tps / tps[-1]
    return float(np.sum(np.diff(np.r_[0.0, recall]) * precision))


def sma(successes: np.ndarray) -> float | None:
    """Sample Manipulation Accuracy: successful / total executed proposals."""
    successes = np.asarray(successes)
    return None if successes.size == 0 else float(successes.mean())


def bootstrap_ci(
    groups: np.ndarray,
    metric: Callable[[np.ndarray], float | None],
    *,
    n: int,
    rng: np.random.Generator,
    level: float = 0.95,
) -> list[float] | None:
    """Percentile bootstrap interval of ``metric`` over resampled groups (scenes).

    ``groups`` holds each example's group id; each resample draws groups with replacement and
    evaluates ``metric`` on the indices of the examples of the drawn groups (with repeats).
    """
    groups = np.asarray(groups)
    unique = np.unique(groups)
    if unique.size == 0:
        return None
    members = {g: np.flatnonzero(groups == g) for g in unique}
    values = []
    for _ in range(n):
        drawn = rng.choice(unique, size=unique.size, replace=True)
        index = np.concatenate([members[g] for g in drawn])
        value = metric(index)
        if value is not None:
            values.append(value)
    if not values:
        return None
    alpha = (1.0 - level) / 2.0
    return [float(np.quantile(values, alpha)), float(np.quantile(values, 1.0 - alpha))]


def rows_of(groups: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """A function from drawn group ids (with repeats) to the row indices of those groups."""
    groups = np.asarray(groups)
    members = {g: np.flatnonzero(groups == g) for g in np.unique(groups)}
    empty = np.zeros(0, dtype=np.int64)
    return lambda drawn: np.concatenate([members.get(g, empty) for g in drawn] or [empty])


def paired_bootstrap(
    groups: np.ndarray,
    metric_a: Callable[[np.ndarray], float | None],
    metric_b: Callable[[np.ndarray], float | None],
    *,
    n: int,
    rng: np.random.Generator,
    level: float = 0.95,
) -> dict[str, float | list[float] | bool | None]:
    """``metric_a - metric_b`` with a percentile interval, resampling the shared groups (scenes) jointly.

    Both metrics take the drawn group ids (with repeats), so each method can map them to its
    own rows (:func:`rows_of`): the same scenes are drawn for both in every resample, which is
    what makes the comparison paired. ``significant`` says whether the interval excludes 0.
    """
    unique = np.unique(np.asarray(groups))

    def value(drawn: np.ndarray) -> float | None:
        a, b = metric_a(drawn), metric_b(drawn)
        return None if a is None or b is None else float(a - b)

    delta = value(unique) if unique.size else None
    values = [v for v in (value(rng.choice(unique, size=unique.size)) for _ in range(n)) if v is not None]
    if delta is None or not values:
        return {"delta": delta, "ci": None, "significant": False}
    alpha = (1.0 - level) / 2.0
    ci = [float(np.quantile(values, alpha)), float(np.quantile(values, 1.0 - alpha))]
    return {"delta": delta, "ci": ci, "significant": bool(ci[0] > 0 or ci[1] < 0)}


def seed_bootstrap(
    groups: np.ndarray,
    per_seed: list[Callable[[np.ndarray], float | None]],
    *,
    n: int,
    rng: np.random.Generator,
    level: float = 0.95,
) -> dict[str, Any]:
    """The mean over training seeds of a metric, with a percentile interval over seeds and scenes.

    ``per_seed[s]`` is seed ``s``'s metric (or paired difference) of drawn group ids (with repeats,
    as :func:`paired_bootstrap`'s metrics take them). Every seed is scored on the same scenes, so
    seeds and scenes are crossed, not nested: each resample draws the seeds with replacement and
    one draw of the scenes with replacement that every drawn seed is read on, and takes the mean.
    Its spread then holds both the seed-to-seed spread (/ the number of seeds) and the scenes'
    (not divided by the number of seeds, since more seeds do not bring new scenes); drawing scenes
    anew for each seed would divide the latter too. With one seed no seed is drawn and this is the
    scene bootstrap, draw for draw. Coverage of the true mean, measured on synthetic values whose
    seed spread equals the scenes' (tests/evaluation/test_seed_bootstrap.py, 40 scenes): 91.5 % with
    8 seeds (nested draws: 87.5 %), 78 % with 3: a percentile bootstrap over few seeds is narrower
    than their t interval would be, so an interval over three seeds errs towards deciding.
    Returns ``mean``, ``ci``, ``seeds``, ``per_seed`` (each seed's value on every scene) and
    ``significant`` (the interval excludes 0).
    """
    unique = np.unique(np.asarray(groups))
    values_per_seed = [m(unique) if unique.size else None for m in per_seed]
    known = [v for v in values_per_seed if v is not None]
    out: dict[str, Any] = {
        "mean": float(np.mean(known)) if known and len(known) == len(per_seed) else None,
        "ci": None,
        "seeds": len(per_seed),
        "per_seed": [None if v is None else float(v) for v in values_per_seed],
        "significant": False,
    }
    if out["mean"] is None or not per_seed:
        return out
    values = []
    for _ in range(n):
        seeds = rng.integers(0, len(per_seed), size=len(per_seed)) if len(per_seed) > 1 else [0]
        drawn = rng.choice(unique, size=unique.size)
        got = [per_seed[s](drawn) for s in seeds]
        if all(v is not None for v in got):
            values.append(float(np.mean(got)))
    if values:
        alpha = (1.0 - level) / 2.0
        out["ci"] = [float(np.quantile(values, alpha)), float(np.quantile(values, 1.0 - alpha))]
        out["significant"] = bool(out["ci"][0] > 0 or out["ci"][1] < 0)
    return out


def seed_difference(
    groups: np.ndarray,
    per_seed_a: list[Callable[[np.ndarray], float | None]],
    per_seed_b: list[Callable[[np.ndarray], float | None]],
    *,
    paired_seeds: bool,
    n: int,
    rng: np.random.Generator,
    level: float = 0.95,
) -> dict[str, Any]:
    """The difference of two methods' means over their seeds, with an interval over seeds and scenes.

    ``paired_seeds``: both lists hold the same training seeds in the same order (the same split and
    batch order), so seed ``s`` of one is drawn with seed ``s`` of the other (the draws of
    :func:`seed_bootstrap` of the per-seed differences); otherwise each method's seeds are drawn
    on their own. One draw of the scenes serves both. With one seed each it is
    :func:`paired_bootstrap`, draw for draw. Returns ``delta``, ``ci``, ``significant``, ``seeds``
    (a's and b's counts) and ``p``: the two-sided bootstrap p-value of no difference (twice the
    smaller share of resampled differences on either side of 0, at most 1), for a correction over
    several comparisons (:func:`holm`).
    """
    ka, kb = len(per_seed_a), len(per_seed_b)
    if paired_seeds and ka != kb:
        raise ValueError("paired seeds need as many seeds on both sides")
    unique = np.unique(np.asarray(groups))

    def mean(fns: list[Callable], drawn: np.ndarray, seeds) -> float | None:
        got = [fns[s](drawn) for s in seeds]
        return None if any(v is None for v in got) else float(np.mean(got))

    def draw(k: int):
        return rng.integers(0, k, size=k) if k > 1 else [0]

    a = mean(per_seed_a, unique, range(ka)) if unique.size else None
    b = mean(per_seed_b, unique, range(kb)) if unique.size else None
    out: dict[str, Any] = {"delta": None if a is None or b is None else a - b, "ci": None,
                           "significant": False, "seeds": [ka, kb], "p": None}  # fmt: skip
    if out["delta"] is None:
        return out
    values = []
    for _ in range(n):
        sa = draw(ka)
        sb = sa if paired_seeds else draw(kb)
        drawn = rng.choice(unique, size=unique.size)
        x, z = mean(per_seed_a, drawn, sa), mean(per_seed_b, drawn, sb)
        if x is not None and z is not None:
            values.append(x - z)
    if values:
        alpha = (1.0 - level) / 2.0
        v = np.asarray(values)
        out["ci"] = [float(np.quantile(v, alpha)), float(np.quantile(v, 1.0 - alpha))]
        out["significant"] = bool(out["ci"][0] > 0 or out["ci"][1] < 0)
        out["p"] = float(min(1.0, 2 * min(np.mean(v <= 0), np.mean(v >= 0))))
    return out


def holm(p_values: list[float | None], alpha: float = 0.05) -> list[bool]:
    """Holm's step-down rule over a family of comparisons: which are significant at family-wise ``alpha``.

    The k-th smallest p-value (of m) is tested at alpha / (m - k + 1), stopping at the first that
    fails; a comparison without a p-value counts in m and is never significant.
    """
    m = len(p_values)
    order = sorted((p, i) for i, p in enumerate(p_values) if p is not None)
    out = [False] * m
    for k, (p, i) in enumerate(order):
        if p > alpha / (m - k):
            break
        out[i] = True
    return out
