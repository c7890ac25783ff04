"""The pipeline table of ``harness bench --only pipeline``: hours from measured rates (no simulation)."""

from __future__ import annotations

import pytest

from harness.bench import pipeline as bp


def _split() -> dict:
    return {
        "scenes": 2,
        "scene_tasks": 4,
        "wall_s": 100.0,
        "per_scene_task": {"spec_s": 4.0, "world_s": 1.0, "label_s": 20.0},
        "attempt_s": {
            "with": {"mean": 0.5, "per_scene_task": 30.0},
            "without": {"mean": 0.3, "per_scene_task": 30.0},
        },
        "methods": {
            "ours": {
                "score_s": 0.5,
                "dense_s": 2.0,
                "propose_s": 0.1,
                "rollout_mean_s": 0.4,
                "rollouts_per_scene_task": 10.0,
                "total_s": 6.6,
            },  # fmt: skip
            "random": {
                "score_s": 0.0,
                "dense_s": 0.0,
                "propose_s": 0.0,
                "rollout_mean_s": 0.4,
                "rollouts_per_scene_task": 10.0,
                "total_s": 3.4,
            },  # fmt: skip
        },
    }


def _dataset(name: str, spent: float, left: float | None) -> dict:
    return {
        "name": name,
        "counts": {"successes": 10, "failures": 20},
        "quotas": {"successes": 900, "failures": 900},
        "wall_hours": spent,
        "hours_left": left,
        "estimate_from": "this dataset",
    }


def test_hours_follow_rates_quotas_and_set_sizes(monkeypatch, tmp_path):
    monkeypatch.setattr(bp, "CURVES", tmp_path / "none.json")  # undecided: the provisional budget
    rates = {"ours": 15.0, "o2o": 10.0, "w2a": 12.0}
    result = bp.pipeline(
        _split(), rates, [_dataset("train_push", 2.0, 1.0), _dataset("train_pull", 0.0, 3.0)]
    )
    rows = {r["stage"]: r for r in result["rows"]}
    assert rows["data: train_push"]["hours"] == 3.0 and rows["data: train_pull"]["hours"] == 3.0
    # Two trainings at a time. The curves (ours, o2o here) train 2 seeds x 2 tasks x 1000 iterations
    # (the largest budget they measure); the other checkpoints (w2a) 2 tasks at the budget (the same
    # 1000 while undecided).
    b = bp.PROVISIONAL_BUDGET
    assert b == 1000
    curves = (b * 30 / 15 + b * 30 / 10) * 2 * 2 / 3600 / 2
    assert rows["training: learning curves"]["hours"] == pytest.approx(curves, abs=0.05)
    others = b * 30 / 12 * 2 / 3600 / 2
    assert rows["training: the other 2 checkpoints, reference budget"]["hours"] == pytest.approx(
        others, abs=0.05
    )
    # Freezing: draft, world and labels (25 s) per scene and task, less the free-space attempts
    # (30 of 0.3 s) beyond the first 250 scenes; running: world and methods (11 s).
    assert rows["freeze a 250-scene set"]["hours"] == pytest.approx(250 * 2 * 25 / 3600 / 2, abs=0.05)
    lean = 250 * 25 + 470 * (25 - 30 * 0.3)
    assert rows["freeze a 720-scene set"]["hours"] == pytest.approx(lean * 2 / 3600 / 2, abs=0.05)
    assert "--free-space-scenes 250" in rows["freeze a 720-scene set"]["basis"]
    assert rows["run the nine methods on the 720-scene set"]["hours"] == pytest.approx(
        720 * 2 * 11 / 3600 / 2, abs=0.05
    )
    reference = 6.0 + rows["training: learning curves"]["hours"]
    reference += rows["training: the other 2 checkpoints, reference budget"]["hours"]
    reference += 2 * (
        rows["freeze a 720-scene set"]["hours"] + rows["run the nine methods on the 720-scene set"]["hours"]
    )
    assert result["total_hours_2_cores"] == pytest.approx(reference, abs=0.15)
    assert "provisional" in result["budget"]["source"]


def test_a_decided_curve_sets_the_budget(monkeypatch, tmp_path):
    curves = tmp_path / "learning_curves.json"
    curves.write_text('{"decided": true, "reference_grid": true, "budget_iterations": 1000}')
    monkeypatch.setattr(bp, "CURVES", curves)
    assert bp.reference_budget() == {"iterations": 1000, "source": str(curves)}
    # Decided on part of the grid (one task, one seed): not the reference budget.
    curves.write_text('{"decided": true, "reference_grid": false, "budget_iterations": 1000}')
    assert bp.reference_budget()["source"].startswith("provisional")


def test_the_section_names_every_stage_and_the_load(monkeypatch, tmp_path):
    monkeypatch.setattr(bp, "CURVES", tmp_path / "none.json")
    split = _split()
    report = {
        "machine": "x86_64 test",
        "load_average": [1.0, 1.0, 1.0, 2.0, 1.0, 1.0],
        "split": split,
        "training_samples_per_second": {"ours": 15.0},
        "pipeline": bp.pipeline(split, {"ours": 15.0}, [_dataset("train_push", 2.0, None)]),
    }
    text = bp.pipeline_markdown(report, "python -m harness bench --only pipeline --scenes 2")
    needles = ("draft and settle", "without them (free space)", "| ours |", "freeze a 250-scene set")
    needles += ("4 machines", "**reference results**", "load average 1.00 before, 2.00 after", "? h left")
    for needle in needles:
        assert needle in text, needle
    # Between its markers: a full `harness bench` rewrite carries it over.
    from harness.bench import kept_sections

    assert text.startswith("<!-- pipeline:begin -->") and text.endswith("<!-- pipeline:end -->")
    assert text in kept_sections("# Benchmarks\n\n" + text + "\n", "# Benchmarks\n\nnew sections\n")


def test_timed_batches_have_the_clouds_of_a_reference_batch():
    """10 triplets a batch on 10 distinct scenes: 20 clouds (anchor and negative share one), as in the
    reference data; fewer clouds would time a cheaper step than the reference training's."""
    import numpy as np

    from methods.data import epoch_batches

    data = bp.training_data(n=2048)
    batches = epoch_batches(data, triplets=True, batch_triplets=10, epoch=0, seed=0, iterations=5)
    assert [len(np.unique(data.samples.cloud[rows])) for rows in batches] == [20] * 5
