"""`harness checkpoints`: what each checkpoint of a folder is, read from its own metadata."""

from __future__ import annotations

import json
import subprocess
import sys

import torch

from methods.checkpoints import CHECKPOINT_FORMAT, CHECKPOINT_VERSION, atomic_save, describe
from tests.conftest import ROOT


def _checkpoint(path, **extra):
    """A small checkpoint in the harness's format: two epochs of 250 batches of 10 triplets."""
    ckpt = {
        "format": CHECKPOINT_FORMAT,
        "format_version": CHECKPOINT_VERSION,
        "method": "ours",
        "task": "push",
        "profile": "cpu",
        "config": {"train": {"batch_triplets": 10, "iterations_per_epoch": 250}, "model": {}},
        "data": [{"dir": "data/reference/train_push", "manifest": {}}],
        "data_info": {"n_val": 507},
        "code_version": "0123456789abcdef",
        "epochs_done": 2,
        "history": [
            {"epoch": 1, "iterations": 250, "seconds": 1800.0, "val_ap": 0.6, "compiled": True},
            {"epoch": 2, "iterations": 250, "seconds": 1800.0, "val_ap": 0.7, "compiled": True},
        ],
        "val_ap": [0.6, 0.7],
        "finished": True,
        "state": {"model": {"w": torch.zeros(2)}},
        **extra,
    }
    atomic_save(ckpt, path)
    return path


def test_describe_counts_iterations_samples_and_hours(tmp_path):
    row = describe(_checkpoint(tmp_path / "ours_push.pt", trained_as={"profile": "cpu"}, profile="reference"))
    assert row["iterations"] == 500 and row["samples_seen"] == 500 * 30
    assert row["hours"] == 1.0 and row["compiled"] is True
    assert row["val_ap"] == 0.7 and row["val_samples"] == 507
    assert row["profile"] == "reference (trained as cpu)" and row["epochs"] == "2 x 250"
    assert row["data"] == "data/reference/train_push" and row["code_version"] == "0123456789ab"
    assert row["dtype"] == "float32, with optimiser"


def test_the_command_lists_good_files_and_names_a_bad_one(tmp_path):
    _checkpoint(tmp_path / "ours_push.pt")
    (tmp_path / "ours_pull.pt").write_bytes(b"not a checkpoint")
    proc = subprocess.run(
        [sys.executable, "-m", "harness", "checkpoints", str(tmp_path), "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "ours_pull.pt: not a readable checkpoint" in proc.stderr
    rows = json.loads(proc.stdout)
    assert [r["file"] for r in rows] == ["ours_push.pt"]
    missing = subprocess.run(
        [sys.executable, "-m", "harness", "checkpoints", str(tmp_path / "nowhere")],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert missing.returncode != 0 and "no such folder" in missing.stderr
