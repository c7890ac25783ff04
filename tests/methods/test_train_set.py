"""``harness train-set``: methods x tasks x seeds as resumable jobs, each exported where its seed goes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from harness.errors import HarnessError
from methods.train_set import Job, export_path, jobs_of, train_set
from tests.conftest import ROOT


def test_the_seed_layout_puts_seed_zero_in_the_folder_and_every_other_seed_in_its_own():
    assert export_path(Job("ours", "push", 0), "ck").as_posix() == "ck/ours_push.pt"
    assert export_path(Job("ours", "pull", 2), "ck").as_posix() == "ck/seed2/ours_pull.pt"
    template = "noise/{method}_{task}_s{seed}.pt"
    assert export_path(Job("w2a_r", "push", 3), template).as_posix() == "noise/w2a_r_push_s3.pt"
    with pytest.raises(HarnessError, match="only {method}, {task} and {seed}"):
        export_path(Job("ours", "push", 0), "x/{run}.pt")
    with pytest.raises(HarnessError, match="end in .pt"):
        export_path(Job("ours", "push", 0), "x/{method}")


def test_jobs_name_learned_methods_known_tasks_and_no_training_twice():
    jobs = jobs_of(["ours", "w2a_r"], ["push"], [1, 2])
    assert [j.name for j in jobs] == ["ours_push_s1", "ours_push_s2", "w2a_r_push_s1", "w2a_r_push_s2"]
    with pytest.raises(HarnessError, match="'random' does not train"):
        jobs_of(["random"], ["push"], [0])
    with pytest.raises(HarnessError, match="unknown task 'open'"):
        jobs_of(["ours"], ["open"], [0])
    with pytest.raises(HarnessError, match="same training twice"):
        jobs_of(["ours"], ["push"], [1, 1])


def test_a_missing_dataset_is_named_before_anything_trains(tmp_path):
    with pytest.raises(HarnessError, match="no dataset for o2o push"):
        train_set(methods=["o2o"], tasks=["push"], seeds=[0], data_root=tmp_path, export=tmp_path / "ck",
                  runs=tmp_path / "runs", workers=1, progress=False)  # fmt: skip


@pytest.mark.integration
def test_a_tiny_set_trains_exports_and_a_second_call_trains_nothing(tmp_path):
    """Two seeds of Ours push on the demo data, one batch each, inline; then the same call again."""
    kwargs = dict(methods=["ours"], tasks=["push"], seeds=[0, 1], data_root=ROOT / "data",
                  export=tmp_path / "ck", runs=tmp_path / "runs", profile="demo", epochs=1,
                  iterations=1, workers=1, compile_mode="off", progress=False)  # fmt: skip
    records = train_set(**kwargs)
    assert [r["state"] for r in records] == ["trained", "trained"]
    from methods.checkpoints import read_checkpoint

    for seed, path in ((0, tmp_path / "ck/ours_push.pt"), (1, tmp_path / "ck/seed1/ours_push.pt")):
        ckpt = read_checkpoint(path)
        assert ckpt["exported"]["dtype"] == "float16" and ckpt["config"]["train"]["seed"] == seed
        assert ckpt["machine"]["threads"] == 1  # one thread per job
        log = json.loads(path.with_suffix(".log").read_text())
        assert log["method"] == "ours" and log["task"] == "push"
    again = train_set(**kwargs)
    assert [r["state"] for r in again] == ["exported before", "exported before"]
    # an export that holds another training is refused before anything trains, and kept
    before = (tmp_path / "ck/seed1/ours_push.pt").read_bytes()
    with pytest.raises(HarnessError, match="trained otherwise"):
        train_set(**{**kwargs, "iterations": 2})
    assert (tmp_path / "ck/seed1/ours_push.pt").read_bytes() == before


def test_the_command_line_reports_each_job():
    out = subprocess.run(
        [sys.executable, "-m", "harness", "train-set", "--methods", "ours", "--seeds", "x"],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert out.returncode != 0 and "--seeds 'x': a comma list of integers" in out.stderr
