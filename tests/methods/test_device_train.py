"""scripts/device_train.sh, dry-run on the CPU at a tiny budget: the GPU machine's script, step by step."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from harness.bench.training import synthetic_observation
from methods.checkpoints import read_checkpoint
from methods.registry import method_class
from tests.conftest import ROOT

pytestmark = pytest.mark.integration


def _script(tmp_path, **env) -> subprocess.CompletedProcess:
    variables = {
        "PY": sys.executable,
        "DEVICE": "cpu",
        "PROFILE": "demo",
        "ITERATIONS": "1",
        "DATA": str(ROOT / "data"),
        "OUT": str(tmp_path / "out"),
        "STATE": str(tmp_path / "state"),
        "METHODS": "ours",
        "TASKS": "push",
        **env,
    }
    return subprocess.run(
        ["bash", "scripts/device_train.sh"], cwd=ROOT, capture_output=True, text=True, timeout=600,
        env={**os.environ, **variables},
    )  # fmt: skip


def test_dry_run_trains_exports_and_resumes(tmp_path):
    """Trains into a resumable state (harness train's resume is tested in test_methods) and ships
    weights-only float16 that score."""
    proc = _script(tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "device cpu" in proc.stdout and "done ours_push" in proc.stdout
    shipped = read_checkpoint(tmp_path / "out" / "ours_push.pt")
    state = read_checkpoint(tmp_path / "state" / "ours_push.pt")
    # the last iterate and both averages, until the protocol picks one (docs/PROTOCOL.md section 8)
    assert shipped["exported"]["dtype"] == "float16" and set(shipped["state"]) == {"model", "averages"}
    assert "optimizer" in state["state"] and state["finished"]
    assert shipped["config"]["train"]["iterations_per_epoch"] == 1
    method = method_class("ours").load(tmp_path / "out" / "ours_push.pt", device="cpu")
    obs = synthetic_observation(3, n=2000)
    scores = method.score(obs, np.array([-2.5, 0.2, 0.0]), "push", np.arange(20))
    assert scores.shape == (20,) and np.all((scores >= 0) & (scores <= 1))
    # A fresh clone (no training state) keeps the shipped checkpoint of this very training ...
    import shutil

    shutil.rmtree(tmp_path / "state")
    before = (tmp_path / "out" / "ours_push.pt").read_bytes()
    again = _script(tmp_path)
    assert again.returncode == 0 and "have ours_push" in again.stdout, again.stdout + again.stderr
    assert (tmp_path / "out" / "ours_push.pt").read_bytes() == before
    assert not list((tmp_path / "state").glob("*.pt"))
    # ... and trains one of another budget.
    other = _script(tmp_path, ITERATIONS="2")
    assert other.returncode == 0 and "done ours_push" in other.stdout, other.stdout + other.stderr
    assert read_checkpoint(tmp_path / "out" / "ours_push.pt")["config"]["train"]["iterations_per_epoch"] == 2


def test_a_missing_dataset_stops_before_any_training(tmp_path):
    proc = _script(tmp_path, DATA=str(tmp_path / "nowhere"))
    assert proc.returncode == 2
    assert "missing dataset" in proc.stderr and "train_push" in proc.stderr
    assert "make reference-data" in proc.stderr
    assert not (tmp_path / "out").exists()
