"""``harness recheck``'s comparison: exact for everything but network scores, which get a tolerance."""

from __future__ import annotations

import copy

import numpy as np

from harness.evaluation.recheck import DENSE_QUANTUM, SCORE_TOLERANCE, compare, differences


def _scene() -> dict:
    return {
        "scene": 3,
        "labels": [{"point": 12, "label": 1, "reason": "success", "xyz": [0.1, 0.2, 0.3]}],
        "methods": {
            "ours": {
                "scores": [0.8176319599151611, 0.5, 0.0008045508293434978],
                "dense": [0.9522, 0.9479],
                "sma": [{"point": 12, "label": 1, "reason": "success", "steps": 2110}],
                "seconds": 3.6,
            }
        },
        "machine": "x86_64 AMD EPYC, 2 cores",
    }


def _ulp_up(x: float) -> float:
    return float(np.nextafter(np.float32(x), np.float32(2.0)))


def test_the_same_result_is_identical_bit_for_bit():
    comparison = compare(_scene(), _scene())
    assert comparison.status == "identical" and comparison.largest == 0.0


def test_scores_one_ulp_apart_are_identical_within_tolerance():
    fresh = _scene()
    scores = fresh["methods"]["ours"]["scores"]
    scores[:] = [_ulp_up(s) for s in scores]
    fresh["methods"]["ours"]["dense"][0] = round(0.9522 + DENSE_QUANTUM, 4)  # a rounding step moved
    fresh["machine"], fresh["methods"]["ours"]["seconds"] = "another host", 9.9
    comparison = compare(_scene(), fresh)
    assert comparison.status == "identical within tolerance", comparison
    assert 0.0 < comparison.largest <= DENSE_QUANTUM * 1.5
    assert comparison.largest_at == "/methods/ours/dense/0"
    assert differences(_scene(), fresh)  # the exact comparison still sees them


def test_a_score_beyond_the_tolerance_differs():
    fresh = _scene()
    fresh["methods"]["ours"]["scores"][1] += 10 * SCORE_TOLERANCE
    comparison = compare(_scene(), fresh)
    assert comparison.status == "DIFFERS"
    assert comparison.differs[0].startswith("/methods/ours/scores/1:")


def test_labels_rollouts_and_coordinates_get_no_tolerance():
    for edit in (
        lambda s: s["labels"][0].__setitem__("label", 0),
        lambda s: s["labels"][0].__setitem__("xyz", [0.1, 0.2, _ulp_up(0.3)]),
        lambda s: s["methods"]["ours"]["sma"][0].__setitem__("steps", 2111),
        lambda s: s["methods"]["ours"]["sma"][0].__setitem__("reason", "no_motion"),
        lambda s: s["methods"]["ours"].pop("dense"),
    ):
        fresh = copy.deepcopy(_scene())
        edit(fresh)
        assert compare(_scene(), fresh).status == "DIFFERS", fresh


def test_later_code_and_fields_the_run_predates_are_reported_not_differences():
    kept = _scene()
    kept["inputs"] = {"code": "23f541415aadda1a", "scenario": "novel"}
    fresh = copy.deepcopy(kept)
    fresh["inputs"]["code"] = "f2025258d8f71e0a"
    fresh["visible_share"] = 0.7
    comparison = compare(kept, fresh)
    assert comparison.status == "identical"
    assert comparison.later == [
        '/inputs/code: "23f541415aadda1a" in the run, "f2025258d8f71e0a" now',
        "/visible_share: new since the run",
    ]
    # What the run kept must still be there, and the same, whatever the code.
    del fresh["labels"]
    assert compare(kept, fresh).status == "DIFFERS"
    fresh = copy.deepcopy(kept)
    fresh["inputs"]["scenario"] = "test"
    assert compare(kept, fresh).status == "DIFFERS"
    # The exact comparison (same code, same seed) still counts both.
    assert len(differences(kept, {**kept, "visible_share": 0.7})) == 1
