"""Results, tables and their footers from per-scene results (no simulation: plain dicts in, files out)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from harness.evaluation import report, tables
from harness.scenario import load_scenario
from tests.conftest import ROOT, SCENARIOS, labelled_scene, smoke_variant


def _scene(index: int, rng: np.random.Generator, *, failed: str | None = None) -> dict:
    if failed:
        # As a frozen set's shard holds a scene that failed to draw: its spec keys are there, as None.
        empty = dict.fromkeys(("spec", "occluders", "occluder_categories"))
        return {"scene": index, "task": "push", "failed": failed, "methods": {}, **empty}
    methods = {
        "random": {
            "missing": None,
            "scores": rng.random(8).tolist(),
            "sma": [{"point": p, "label": p % 2, "reason": "success"} for p in (1, 3, 4, 5)],
        },
        "ours": {"missing": "checkpoints/ours_push.pt: truncated file", "meta": {}},
    }
    return labelled_scene(index, [k % 2 for k in range(8)], methods)


@pytest.fixture
def results():
    scenario = load_scenario(SCENARIOS / "smoke.yaml").model_copy(update={"scenes": 3})
    rng = np.random.default_rng(0)
    per_task = {"push": [_scene(0, rng), _scene(1, rng, failed="no valid scene in 20 draws"), _scene(2, rng)]}
    return report.aggregate(
        scenario, ("random", "ours"), per_task, checkpoints=ROOT / "checkpoints", seconds=1.0
    )


def test_failed_scenes_and_missing_methods_are_in_the_footer(results, tmp_path):
    assert results["scene_failures"]["push"] == [{"scene": 1, "reason": "no valid scene in 20 draws"}]
    tables.write_tables(results, tmp_path)
    text = (tmp_path / "sma.md").read_text()
    assert "push: 2 of 3 scenes; 1 failed: scene 1: no valid scene in 20 draws" in text
    assert "Ours (push) missing: checkpoints/ours_push.pt: truncated file" in text
    assert "push: 2 of 3 scenes" in (tmp_path / "affordance.md").read_text()


def test_a_report_of_an_unfinished_run_says_how_many_scenes_it_has(tmp_path):
    """``harness report`` on part of a run (one task not reached): counts in the footer, no crash."""
    scenario = load_scenario(SCENARIOS / "smoke.yaml").model_copy(update={"scenes": 3})
    rng = np.random.default_rng(0)
    per_task = {"push": [_scene(0, rng)], "pull": []}
    results = report.aggregate(scenario, ("random",), per_task, checkpoints=ROOT / "checkpoints", seconds=1.0)
    assert results["scenes_reported"] == {"push": 1, "pull": 0}
    preds = report.predictions(("random",), per_task, scenario)
    assert set(preds["task"]) == {"push"} and preds["label"].dtype.kind == "i"
    tables.write_tables(results, tmp_path)
    tables.write_plots(results, preds, tmp_path)
    text = (tmp_path / "sma.md").read_text()
    assert "push: 1 of 3 scenes; 2 not evaluated yet" in text
    assert "pull: 0 of 3 scenes; 3 not evaluated yet" in text
    assert (tmp_path / "pr_curves.png").is_file()


def test_sma_table_says_trials_and_distinct_points(results):
    m = results["metrics"]["random"]["push"]
    assert m["n_sma"] == 8 and m["n_sma_points"] == 8
    sma = tables.tables(results)["sma"]
    assert list(sma.columns) == ["method", "push", "push trials"]
    assert sma.loc[sma["method"] == "Random", "push trials"].item() == "8 (8 points)"


def test_headers_carry_no_absolute_path(results, tmp_path):
    tables.write_tables(results, tmp_path)
    header = (tmp_path / "affordance.md").read_text().split("\n\n")[0]
    assert str(ROOT) not in header and "Checkpoints: checkpoints" in header
    assert results["scenario"]["file"] == "scenarios/smoke.yaml"
    assert "procedural" in results["scenario"]["occluders"]


def _harness(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "harness", *args], cwd=ROOT, capture_output=True, text=True, timeout=300
    )


def test_empty_mesh_folder_exits_2_everywhere(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "readme.txt").write_text("no meshes")
    scenario = smoke_variant(tmp_path, "s", "occluders:\n  source: {directory: meshes}\n")
    for args in (("validate",), ("scene", "--index", "0"), ("run", "--quiet", "--out", str(tmp_path / "o"))):
        proc = _harness(args[0], str(scenario), *args[1:])
        assert proc.returncode == 2, (args, proc.stderr)
        assert "holds no occluder file" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_unreadable_mesh_folder_exits_2_from_validate_and_scene(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "broken.obj").write_text("this is not a mesh")
    scenario = smoke_variant(tmp_path, "s", "occluders:\n  source: {directory: meshes}\n")
    for args in (("validate",), ("scene", "--index", "0")):
        proc = _harness(args[0], str(scenario), *args[1:])
        assert proc.returncode == 2, (args, proc.stderr)
        assert "broken.obj" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_results_json_round_trips(results):
    assert json.loads(json.dumps(results))["metrics"]["ours"]["push"]["missing"]


def test_difference_table_shows_intervals_and_the_widest_half_width():
    def d(delta, lo, hi, vs):
        return {"delta": delta, "ci": [lo, hi], "significant": lo > 0 or hi < 0, "vs": vs}

    results = {
        "methods": ["a", "b"],
        "reference": "b",
        "metrics": {"a": {"push": {"title": "A"}}, "b": {"push": {"title": "B"}}},
        "differences": {
            "a": {"push": {"ap": d(-0.02, -0.05, 0.01, "b")}},
            "b": {"push": {"ap": d(0.02, 0.01, 0.03, "a")}},
        },
        "reference_differences": {"a": {"push": {"ap": d(-0.02, -0.06, 0.01, "b")}}, "b": {"push": {}}},
    }
    assert tables.half_widths(results) == pytest.approx({"push": 0.035})
    assert tables.resolution(results) == "push ±3.50"
    narrow = {**results, "reference_differences": {"a": {"push": {"ap": d(-0.02, -0.0504, 0.0104, "b")}}}}
    assert tables.resolution(narrow) == "push ±3.04"  # not ±3.0: the sets are sized to ±3
    table = tables.difference_table(results).set_index("method")
    assert table.loc["A", "push AP − B"] == "-2.00 [-6.0, +1.0] (±3.5)"
    assert table.loc["B", "push AP − best other"] == "+2.00 [+1.0, +3.0] (±1.0) * vs A"
    assert table.loc["B", "push AP − B"] == "–"


def test_scene_seconds_sum_every_scene_and_method_wherever_it_ran():
    a = labelled_scene(0, [1, 0], {"m": {"seconds": 2.5}, "n": {"seconds": 1.0}, "x": {"missing": "no"}})
    b = labelled_scene(1, [0, 1], {"m": {"seconds": 0.5}})
    a["timings"], b["timings"] = {"labels": 4.0}, {"rebuild": 1.5}
    assert report.scene_seconds({"push": [a, b], "pull": []}) == 9.5


def test_scene_machines_count_every_simulated_scene_result():
    a, b, c = (labelled_scene(k, [1, 0], {}) for k in range(3))
    a["machine"], b["machine"] = "x86_64 A, 2 cores", "x86_64 A, 2 cores"
    failed = {"scene": 3, "task": "push", "failed": "no room", "methods": {}}
    counts = report.scene_machines({"push": [a, b, c, failed]})
    assert counts == {"x86_64 A, 2 cores": 2, "unrecorded": 1}
    from harness.provenance import machine

    assert "cores" in machine() and machine() == machine()


def test_paired_widths_lists_every_pair_widest_first_and_half_widths_takes_the_first():
    """Half-widths by hand: (hi - lo) / 2 of each reported pair, both difference kinds, per task."""
    results = {
        "differences": {
            "a": {"push": {"ap": {"delta": 0.1, "ci": [0.0, 0.06], "vs": "b"}}},
            "b": {"push": {"ap": {"delta": -0.1, "ci": [-0.1, 0.0], "vs": "a"}}, "pull": {"ap": {}}},
        },
        "reference_differences": {"a": {"pull": {"ap": {"delta": 0.0, "ci": [-0.02, 0.02], "vs": "ours"}}}},
    }
    widths = tables.paired_widths(results)
    assert widths["push"] == [(pytest.approx(0.05), "b", "a"), (pytest.approx(0.03), "a", "b")]
    assert widths["pull"] == [(pytest.approx(0.02), "a", "ours")]
    assert tables.half_widths(results) == {"push": pytest.approx(0.05), "pull": pytest.approx(0.02)}


def test_failed_scenes_are_grouped_by_reason_without_their_own_name():
    reason = "no valid scene in 20 draws (reasons: robot_placement_failed); loosen occluders.count"
    failed = [
        {"scene": 15, "reason": f"scene test-250#15: {reason}"},
        {"scene": 142, "reason": "scene test-250#142: unstable"},
        {"scene": 207, "reason": f"scene test-250#207: {reason}"},
    ]
    results = {"scenario": {"scenes": 250}, "scene_failures": {"push": failed}, "methods": {}, "metrics": {}}
    (line,) = tables.footer(results)
    assert line == f"push: 247 of 250 scenes; 3 failed: scenes 15, 207: {reason}; scene 142: unstable"


def test_a_results_file_with_the_same_numbers_keeps_its_provenance(results, tmp_path):
    """Resuming or reporting a committed run again: equal numbers keep the file's commit, command
    and time (so its tables come out byte for byte); one changed number writes the new provenance."""
    made = {"git": "a" * 40, "command": "python -m harness run X", "created": "2026-01-01T00:00:00Z"}
    old = {**results, **made}
    (tmp_path / "results.json").write_text(json.dumps(old, indent=1))
    again = {**results, "git": "b" * 40, "command": "python -m harness run X --quiet", "seconds": 99.0}
    kept = report.with_kept_provenance(again, tmp_path)
    for key in report.PROVENANCE:
        assert kept[key] == old[key], key
    assert kept["metrics"] == results["metrics"]
    reordered = {key: again[key] for key in reversed(list(again))}
    assert list(report.with_kept_provenance(reordered, tmp_path)) == list(old)  # the file's key order
    changed = json.loads(json.dumps(again))
    changed["labels"]["push"]["labelled"] += 1
    assert report.with_kept_provenance(changed, tmp_path) is changed
    (tmp_path / "results.json").write_text("{ truncated")
    assert report.with_kept_provenance(again, tmp_path) is again


def test_the_calibrated_f_is_read_at_the_checkpoints_validation_threshold():
    """A checkpoint that keeps its validation threshold gets F at it beside F at 0.5; one without, none."""
    from harness.evaluation import metrics

    scenario = load_scenario(SCENARIOS / "smoke.yaml").model_copy(update={"scenes": 2})
    rng = np.random.default_rng(1)
    per_task = {"push": []}
    for index in range(2):
        scores = (rng.random(8) * 0.6).tolist()  # all below 0.5 for most points: F at 0.5 is low
        methods = {
            "random": {"missing": None, "scores": rng.random(8).tolist(), "sma": []},
            "ours": {
                "missing": None,
                "scores": scores,
                "sma": [],
                "meta": {"threshold": 0.2},
                "inputs": {"checkpoint": "checkpoints/ours_push.pt"},
            },
        }
        per_task["push"].append(labelled_scene(index, [k % 2 for k in range(8)], methods))
    results = report.aggregate(
        scenario, ("random", "ours"), per_task, checkpoints=ROOT / "checkpoints", seconds=1.0
    )
    preds = report.predictions(("ours",), per_task, scenario)
    bal = preds[preds["balanced"]]
    m = results["metrics"]["ours"]["push"]
    assert m["f_cal_threshold"] == 0.2
    assert m["f_cal"] == pytest.approx(metrics.f_score(bal["label"].to_numpy(), bal["score"].to_numpy(), 0.2))
    assert m["f_cal"] != m["f_score"] and m["f_cal_ci"] is not None
    assert results["metrics"]["random"]["push"]["f_cal"] is None
    table = tables.tables(results)["affordance"]
    assert list(table.columns) == ["method", "push", "push F at val. threshold"]
    assert table.loc[table["method"] == "Random", "push F at val. threshold"].item() == "–"
    assert "(at 0.20)" in table.loc[table["method"] == "Ours", "push F at val. threshold"].item()


def test_validation_threshold_is_the_scored_weights_last_epoch():
    from methods.learned import validation_threshold

    ckpt = {
        "history": [
            {"validation": {"last": {"best_f": {"threshold": 0.3}}, "swa": {"best_f": {"threshold": 0.4}}}}
        ]
    }
    assert validation_threshold(ckpt, "swa") == 0.4 and validation_threshold(ckpt, None) == 0.3
    assert validation_threshold({"history": [{"val_ap": 0.7}]}, "last") is None
