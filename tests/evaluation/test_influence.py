"""``harness influence``: labels replayed without occluders, its JSON keys, resume, and the summary."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from harness.evaluation.influence import summarize
from tests.conftest import ROOT

KEYS = {
    "attempts",
    "influence",
    "success_to_failure",
    "failure_to_success",
    "harness_failures",
    "success",
    "free_success",
    "by_reason",
    "by_free_reason",
    "by_occluder_count",
    "by_category",
    "scenes",
    "failed_scenes",
    "scenario",
    "task",
    "seed",
    "points_per_scene",
    "seconds",
}


def _row(label: int, free: int, reason: str = "success", free_reason: str = "success") -> dict:
    return {"label": label, "free_label": free, "reason": reason, "free_reason": free_reason}


def test_summary_counts_flips_by_direction_count_and_category():
    scenes = [
        {
            "scene": 0,
            "failed": None,
            "occluders": ["box"],
            "rows": [_row(1, 1), _row(0, 1, "occluder_collision")],
        },
        {
            "scene": 1,
            "failed": None,
            "occluders": ["box", "chair"],
            "rows": [_row(1, 0, "success", "ik_fail")],
        },
        {
            "scene": 2,
            "failed": None,
            "occluders": ["chair"],
            "rows": [_row(0, 0, "start_missed", "start_missed")],
        },
        {"scene": 3, "failed": "no valid scene", "rows": []},
    ]
    s = summarize(scenes)
    assert s["attempts"] == 4 and s["influence"] == 0.5
    assert s["success_to_failure"] == 0.25 and s["failure_to_success"] == 0.25
    assert s["harness_failures"] == 2  # start_missed with and without occluders
    assert s["by_occluder_count"]["1"] == {"attempts": 3, "influence": round(1 / 3, 4)}
    assert s["by_category"]["chair"] == {"attempts": 2, "influence": 0.5}
    assert s["failed_scenes"] == [{"scene": 3, "reason": "no valid scene"}]


@pytest.mark.sim
def test_influence_json_keys_and_resume(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "harness",
        "influence",
        "scenarios/smoke.yaml",
        "--task",
        "push",
        "--scenes",
        "1",
        "--points",
        "4",
        "--out",
        str(tmp_path),
        "--json",
    ]
    first = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    summary = json.loads(first.stdout)
    assert KEYS <= set(summary)
    assert summary["attempts"] == 4 and summary["harness_failures"] == 0
    cached = sorted(tmp_path.rglob("scene_*.json"))
    assert len(cached) == 1
    rows = json.loads(cached[0].read_text())["rows"]
    assert all({"label", "free_label", "reason", "free_reason", "xyz"} <= set(r) for r in rows)
    # A second call reads the cache: same figures, nothing simulated again.
    second = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    again = json.loads(second.stdout)
    for key in KEYS - {"seconds"}:
        assert again[key] == summary[key]


def test_too_many_scenes_is_a_clear_error(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness",
            "influence",
            "scenarios/smoke.yaml",
            "--task",
            "push",
            "--scenes",
            "99",
            "--out",
            str(tmp_path),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "--scenes 99" in proc.stderr


def test_cache_of_another_scenario_is_refused(tmp_path):
    from harness.errors import HarnessError
    from harness.evaluation.influence import _check_cache
    from harness.scenario import load_scenario

    smoke = load_scenario(ROOT / "scenarios" / "smoke.yaml")
    _check_cache(tmp_path, smoke)
    _check_cache(tmp_path, smoke)  # same inputs: reused
    other = smoke.model_copy(update={"seed": smoke.seed + 1})
    with pytest.raises(HarnessError, match="another scenario"):
        _check_cache(tmp_path, other)
