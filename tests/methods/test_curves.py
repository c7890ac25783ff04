"""Learning curves (``harness curves``): the budget rule, and a tiny real run end to end."""

from __future__ import annotations

import csv
import json
import shutil

import pytest

from harness.errors import HarnessError
from methods.curves import FLAT_GAIN, choose_budget, learning_curves, write_outputs
from tests.conftest import ROOT


def _rows(curve: dict[str, list[float]], step: int = 250) -> list[dict]:
    """Rows of one seed per method at the doublings step, 2 step, ..."""
    return [
        {"method": m, "task": "push", "seed": 0, "iterations": step * 2**i, "val_ap": ap}
        for m, aps in curve.items()
        for i, ap in enumerate(aps)
    ]


def test_the_budget_is_the_end_of_the_first_doubling_that_moved_no_method():
    rows = _rows({"ours": [0.60, 0.70, 0.705, 0.71], "o2o": [0.50, 0.55, 0.555, 0.56]})
    budget = choose_budget(rows, step=250, doublings=4)
    assert budget["flattened"] and budget["budget_iterations"] == 1000
    assert budget["gain_per_doubling"]["ours/push"]["250->500"] == pytest.approx(0.10)


def test_one_method_still_learning_keeps_the_budget_growing():
    rows = _rows({"ours": [0.60, 0.60 + FLAT_GAIN / 2, 0.61, 0.612], "o2o": [0.5, 0.55, 0.60, 0.65]})
    budget = choose_budget(rows, step=250, doublings=4)
    assert not budget["flattened"] and budget["budget_iterations"] == 2000  # the largest measured


@pytest.mark.integration
def test_a_tiny_run_writes_table_plot_and_budget_and_resumes(tmp_path, monkeypatch):
    """Two epochs of one batch on the demo data (whose split is far below the 300 a real curve needs)."""
    out = tmp_path / "curves"
    kwargs = dict(methods=["ours"], tasks=["push"], seeds=[0], data_root=ROOT / "data", out=out, step=1)
    kwargs["runs"] = tmp_path / "runs"
    with pytest.raises(HarnessError, match="validation samples"):
        learning_curves(doublings=2, progress=False, **kwargs)
    budget = learning_curves(doublings=2, progress=False, min_validation=1, **kwargs)
    assert budget["decided"] and budget["runs_finished"] == "1 of 1"
    assert not budget["reference_grid"]  # one method, task and seed: that grid's budget, not the reference
    rows = list(csv.DictReader(open(out / "learning_curves.csv")))
    assert [int(r["iterations"]) for r in rows] == [1, 2]
    assert [int(r["samples_seen"]) for r in rows] == [30, 60]
    from harness.provenance import code_version

    assert {r["code_version"] for r in rows} == {code_version()}  # each epoch names its commit
    assert (out / "learning_curves.png").stat().st_size > 0
    assert json.loads((out / "learning_curves.json").read_text())["budget_iterations"] in (1, 2)
    # The seed-0 snapshot the rule can choose (the second doubling on) is kept, in float16, for commit.
    from methods.checkpoints import read_checkpoint

    assert not (out / "snapshots" / "ours_push_s0.e1.pt").exists()
    assert read_checkpoint(out / "snapshots" / "ours_push_s0.e2.pt")["exported"]["dtype"] == "float16"
    _exports_the_decided_budget(out, tmp_path, monkeypatch)
    # --write-only trains nothing: the outputs of a larger grid come from the run as it stands.
    partial = learning_curves(doublings=3, progress=False, min_validation=1, write_only=True, **kwargs)
    assert [int(r["iterations"]) for r in csv.DictReader(open(out / "learning_curves.csv"))] == [1, 2]
    assert partial["budgets"] == [1, 2, 4] and not partial["decided"]
    # One more doubling extends the same run (epoch 3 and 4 only).
    budget = learning_curves(doublings=3, progress=False, min_validation=1, **kwargs)
    rows = list(csv.DictReader(open(out / "learning_curves.csv")))
    assert [int(r["iterations"]) for r in rows] == [1, 2, 3, 4] and budget["budgets"] == [1, 2, 4]
    # Every doubling left a snapshot that is the checkpoint of a run of that budget, bit for bit.
    import torch

    from methods.checkpoints import read_checkpoint
    from methods.training import snapshot_path, train

    run = tmp_path / "runs" / "ours_push_s0.pt"
    assert all(snapshot_path(run, e).is_file() for e in (1, 2, 4))
    snap = read_checkpoint(snapshot_path(run, 2))
    assert snap["finished"] and snap["config"]["train"]["epochs"] == 2 and "optimizer" not in snap["state"]
    fresh = tmp_path / "fresh.pt"
    train("ours", task="push", data_dirs=[ROOT / "data" / "train_push"], out=fresh, epochs=2, iterations=1,
          seed=0, progress=False)  # fmt: skip
    mine = read_checkpoint(fresh)
    assert mine["config"] == snap["config"]
    assert [h["val_ap"] for h in mine["history"]] == [h["val_ap"] for h in snap["history"]]
    with pytest.raises(HarnessError, match="exported weights-only"):  # a snapshot never resumes
        train("ours", task="push", data_dirs=[ROOT / "data" / "train_push"], out=snapshot_path(run, 2),
              epochs=3, iterations=1, seed=0, progress=False)  # fmt: skip
    model = mine["state"]["model"]
    assert model.keys() == snap["state"]["model"].keys()
    assert all(torch.equal(model[k], snap["state"]["model"][k]) for k in model)
    # On another machine (no training state), the committed table keeps the curve.
    shutil.rmtree(tmp_path / "runs")
    again = write_outputs(
        out, tmp_path / "runs", methods=["ours"], tasks=["push"], seeds=[0], step=1, doublings=3
    )
    assert list(csv.DictReader(open(out / "learning_curves.csv"))) == rows and again["decided"]
    # ... and a fresh clone exports from the kept snapshots alone.
    import dataclasses

    from methods import training
    from methods.curves import REFERENCE_PROFILE, export_reference

    epochs = again["budget_iterations"]
    profile = dataclasses.replace(training.PROFILES["cpu"], epochs=epochs, iterations_per_epoch=1)
    monkeypatch.setitem(training.PROFILES, REFERENCE_PROFILE, profile)
    [path] = export_reference(out, tmp_path / "clone", runs=tmp_path / "runs", methods=("ours",),
                              tasks=("push",), min_seeds=1)  # fmt: skip
    kept = read_checkpoint(out / "snapshots" / f"ours_push_s0.e{epochs}.pt")["state"]["model"]
    assert all(torch.equal(read_checkpoint(path)["state"]["model"][k], v) for k, v in kept.items())


def test_a_grid_rewrites_only_its_own_rows_of_the_table(tmp_path):
    """Two processes train different grids into one table: each keeps the other's rows."""
    out = tmp_path / "curves"
    out.mkdir()
    fields = "method,task,seed,iterations,samples_seen,val_ap,val_samples,epoch_seconds,code_version"
    (out / "learning_curves.csv").write_text(
        f"{fields}\no2o,push,0,1,30,0.5,400,1.0,abc\nours,pull,1,1,30,0.25,400,1.0,abc\n"
    )
    budget = write_outputs(out, tmp_path / "runs", methods=["ours"], tasks=["pull"], seeds=[1], step=1,
                           doublings=2)  # fmt: skip
    rows = list(csv.DictReader(open(out / "learning_curves.csv")))
    assert sorted((r["method"], r["task"], r["seed"]) for r in rows) == [
        ("o2o", "push", "0"),
        ("ours", "pull", "1"),
    ]
    assert list(budget["mean_val_ap"]) == ["ours/pull"]  # the budget reads its own grid alone


def _exports_the_decided_budget(out, tmp_path, monkeypatch):
    """The seed-0 snapshot at the decided budget ships as a reference checkpoint once the profile says so."""
    import dataclasses

    import torch

    from methods import training
    from methods.checkpoints import read_checkpoint
    from methods.curves import REFERENCE_PROFILE, export_reference
    from methods.registry import method_class

    shipped = tmp_path / "shipped"
    runs = tmp_path / "runs"
    with pytest.raises(HarnessError, match="decided on ours, w2a_r, o2o x push, pull with at least 2 seeds"):
        export_reference(out, shipped, runs=runs)  # one method, task and seed decide no reference budget
    small = dict(runs=runs, methods=("ours",), tasks=("push",), min_seeds=1)  # stands for the reference grid
    undefined = {k: v for k, v in training.PROFILES.items() if k != REFERENCE_PROFILE}
    monkeypatch.setattr(training, "PROFILES", undefined)
    with pytest.raises(HarnessError, match="no 'reference' entry"):
        export_reference(out, shipped, **small)
    budget = json.loads((out / "learning_curves.json").read_text())
    epochs = budget["budget_iterations"] // budget["step"]
    as_trained = dataclasses.replace(training.PROFILES["cpu"], epochs=epochs, iterations_per_epoch=1)
    profiles = {**training.PROFILES, REFERENCE_PROFILE: dataclasses.replace(as_trained, epochs=epochs + 1)}
    monkeypatch.setattr(training, "PROFILES", profiles)
    with pytest.raises(HarnessError, match="trained with"):  # a profile that is not what was trained
        export_reference(out, shipped, **small)
    monkeypatch.setitem(profiles, REFERENCE_PROFILE, as_trained)
    [path] = export_reference(out, shipped, **small)
    assert path == shipped / "ours_push.pt"
    ckpt = read_checkpoint(path)
    assert ckpt["profile"] == REFERENCE_PROFILE and ckpt["trained_as"]["profile"] == "cpu"
    assert ckpt["exported"]["dtype"] == "float16" and "optimizer" not in ckpt["state"]
    log = json.loads((shipped / "ours_push.log").read_text())  # the history ships beside it
    assert log["val_ap"] == ckpt["val_ap"] and log["trained_as"] == ckpt["trained_as"]
    snap = read_checkpoint(training.snapshot_path(runs / "ours_push_s0.pt", epochs))
    for k, v in snap["state"]["model"].items():
        assert torch.equal(ckpt["state"]["model"][k], v.half() if torch.is_floating_point(v) else v)
    method_class("ours").load(
        path, task="push", device="cpu"
    )  # it loads: the harness loads it as any shipped checkpoint


def test_a_missing_dataset_is_named_before_anything_trains(tmp_path):
    with pytest.raises(HarnessError, match="train_pull.*make reference-data"):
        learning_curves(
            methods=["ours"], tasks=["pull"], seeds=[0], data_root=tmp_path, out=tmp_path / "c", runs=tmp_path
        )


def test_only_the_whole_grid_decides_the_reference_budget(tmp_path):
    """Every run of a grid finished decides that grid; the reference needs ours, w2a_r, o2o x push, pull
    x two seeds (a sitting that finished the push curves of seed 0 has not decided it)."""
    grid = dict(methods=["ours", "w2a_r", "o2o"], step=1, doublings=2)
    part = write_outputs(tmp_path / "a", tmp_path / "runs", tasks=["push"], seeds=[0], **grid)
    whole = write_outputs(tmp_path / "b", tmp_path / "runs", tasks=["push", "pull"], seeds=[0, 1], **grid)
    assert not part["reference_grid"] and whole["reference_grid"]


def test_the_reference_profile_is_the_committed_budget():
    """PROFILES['reference'] trains exactly the budget the committed reference curves decided."""
    from methods.curves import BUDGET, REFERENCE_PROFILE
    from methods.training import PROFILES

    budget = json.loads((ROOT / BUDGET).read_text())
    if not (budget.get("decided") and budget.get("reference_grid")):
        pytest.skip(f"{BUDGET}: the reference grid is not finished ({budget.get('runs_finished')} runs)")
    profile = PROFILES[REFERENCE_PROFILE]
    assert profile.iterations_per_epoch == budget["step"]
    assert profile.epochs * profile.iterations_per_epoch == budget["budget_iterations"]
