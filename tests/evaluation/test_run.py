"""The harness run end to end on the smoke scenario (random and RRT-CA: no checkpoints needed)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import average_precision_score, f1_score

from harness.recording import entity_paths
from tests.conftest import ROOT

pytestmark = pytest.mark.sim

METHODS = "random,rrt_ca,ours"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    outs = []
    empty = tmp_path_factory.mktemp("no_checkpoints")  # shared: the missing reasons name it
    for k in range(2):
        out = tmp_path_factory.mktemp(f"run{k}")
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "harness",
                "run",
                "scenarios/smoke.yaml",
                "--methods",
                METHODS,
                "--checkpoints",
                str(empty),
                "--out",
                str(out),
                "--quiet",
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=900,
        )
        assert proc.returncode == 0, proc.stderr[-3000:]
        outs.append(out)
    return outs


def test_outputs_exist(runs):
    out = runs[0]
    for name in (
        "results.json",
        "affordance.md",
        "affordance.csv",
        "affordance.tex",
        "sma.md",
        "sma.csv",
        "sma.tex",
        "predictions.parquet",
        "recording.rrd",
        "pr_curves.png",
        "sma.png",
    ):
        assert (out / name).is_file(), name


def test_same_scenario_twice_gives_identical_metrics(runs):
    a, b = (json.loads((out / "results.json").read_text()) for out in runs)
    assert a["metrics"] == b["metrics"]
    assert a["labels"] == b["labels"]


def test_metrics_recomputed_from_predictions(runs):
    out = runs[0]
    results = json.loads((out / "results.json").read_text())
    preds = pd.read_parquet(out / "predictions.parquet")
    for task in ("push", "pull"):
        sel = preds[(preds["method"] == "random") & (preds["task"] == task) & preds["balanced"]]
        m = results["metrics"]["random"][task]
        assert len(sel) == m["n_balanced"]
        assert np.isclose(f1_score(sel["label"], sel["score"] > 0.5, zero_division=0), m["f_score"])
        if sel["label"].sum():
            assert np.isclose(average_precision_score(sel["label"], sel["score"]), m["ap"])
        assert 0.0 <= m["sma"] <= 1.0 and m["sma_ci"][0] <= m["sma"] <= m["sma_ci"][1]
    rrt = results["metrics"]["rrt_ca"]["push"]
    assert rrt["f_score"] is None and rrt["ap"] is None and rrt["sma"] is not None


def test_missing_checkpoint_is_reported_and_others_run(runs):
    results = json.loads((runs[0] / "results.json").read_text())
    ours = results["metrics"]["ours"]["push"]
    assert ours["missing"] and ("checkpoint" in ours["missing"] or "importable" in ours["missing"])
    assert ours["sma"] is None
    assert "missing" in (runs[0] / "affordance.md").read_text()


def test_recording_has_every_method(runs):
    paths = entity_paths(runs[0] / "recording.rrd")
    assert "/world/scene/cloud" in paths
    for method in ("random", "rrt_ca"):
        assert any(p.startswith(f"/world/methods/{method}/") for p in paths), method
    assert any(p.startswith("/world/replay/random/push/robot/") for p in paths)


def test_report_regenerates_tables(runs):
    out = runs[0]
    before = (out / "sma.csv").read_text()
    (out / "sma.csv").unlink()
    proc = subprocess.run(
        [sys.executable, "-m", "harness", "report", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert (out / "sma.csv").read_text() == before


def test_results_carry_occluder_influence(runs):
    results = json.loads((runs[0] / "results.json").read_text())
    for task in ("push", "pull"):
        inf = results["influence"][task]
        assert inf["attempts"] == results["labels"][task]["labelled"]
        assert inf["harness_failures"] == 0
        assert 0.0 <= inf["influence"] <= 1.0
