"""The reference-data driver: a killed collection resumes on a fresh copy of its committed files.

The datasets here are reference-style (the driver's table, quotas that close) on smoke-sized
scenes: push quotas of 2 successes and 1 failure, so failures close first and later failure
anchors are skipped as over quota, the path that saves the reference collection most of its time.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from harness.data.collect import Tally, accept
from harness.data.dataset import Dataset, shard_meta
from harness.data.reference import REFERENCE, TABLE_START, selected, status
from harness.errors import HarnessError
from tests.conftest import ROOT, SCENARIOS

pytestmark = pytest.mark.sim

QUOTAS = {"push": (2, 1), "pull": (1, 2)}
"""(successes, failures) of the tiny reference scenarios."""


def _scenarios(directory: Path, *, scenes: int | None = None, push: tuple[int, int] = QUOTAS["push"]) -> Path:
    """train.yaml and train_multi.yaml in ``directory``: smoke scenes with tiny quotas."""
    directory.mkdir(parents=True, exist_ok=True)
    extra = f"  scenes: {scenes}\n" if scenes else ""
    for name in ("train", "train_multi"):
        (directory / f"{name}.yaml").write_text(
            f"include: {SCENARIOS / 'smoke.yaml'}\nname: {name}\ncollection:\n  anchors_per_scene: 2\n"
            f"  push: {{successes: {push[0]}, failures: {push[1]}}}\n"
            f"  pull: {{successes: {QUOTAS['pull'][0]}, failures: {QUOTAS['pull'][1]}}}\n{extra}"
        )
    return directory


def _command(root: Path, scenarios: Path) -> list[str]:
    return [
        sys.executable, "-m", "harness", "reference-data", "--root", str(root), "--scenarios", str(scenarios),
        "--only", "train_push", "--workers", "1", "--quiet",
    ]  # fmt: skip


def _records(directory: Path) -> pd.DataFrame:
    frame = Dataset(directory).records.drop(columns=["seconds"]).astype(object)
    return frame.where(frame.notna(), None)


@pytest.fixture(scope="module")
def scenarios(tmp_path_factory) -> Path:
    return _scenarios(tmp_path_factory.mktemp("reference") / "scenarios")


@pytest.fixture(scope="module")
def uninterrupted(scenarios, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("straight") / "reference"
    proc = subprocess.run(_command(root, scenarios), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return root


def test_quotas_met_and_readme_written(uninterrupted, scenarios):
    entry = selected(["train_push"])[0]
    state = status(entry, root=uninterrupted, scenarios=scenarios)
    assert state["complete"] and state["counts"]["successes"] == 2 and state["counts"]["failures"] == 1
    assert state["counts"]["over_quota"] >= 1  # the skipped path was taken
    # Every shard records its driver wall time (the status rounds the hours: a few seconds show 0.00).
    metas = [shard_meta(p) for p in sorted((uninterrupted / "train_push" / "shards").glob("*.parquet"))]
    assert metas and all(m["wall"] > 0 for m in metas) and state["wall_hours"] >= 0 and state["code_versions"]
    # ... and the code its worker loaded (which can be a later commit than the driver's).
    from harness.provenance import source_digest

    assert all(m["worker_code"]["source"] == source_digest() for m in metas)
    readme = (uninterrupted / "README.md").read_text()
    assert TABLE_START in readme and "| train_push |" in readme and "complete" in readme
    log = (uninterrupted / "train_push" / "collect.log").read_text().splitlines()
    assert log[0].split()[1] == "start" and log[-1].split()[1] == "stop"


def test_killed_mid_shard_resumes_on_a_fresh_copy(uninterrupted, scenarios, tmp_path):
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        _command(killed, scenarios), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    first = killed / "train_push" / "shards" / "shard-000000.parquet"
    deadline = time.time() + 300
    while time.time() < deadline and not first.exists():
        time.sleep(0.1)
    time.sleep(1.0)  # inside the next unit
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert first.exists()
    # What a commit holds: the manifest, the shards, the log and the README; no caches.
    fresh = tmp_path / "fresh"
    for name in ("manifest.json", "shards", "collect.log"):
        source = killed / "train_push" / name
        target = fresh / "train_push" / name
        if source.is_dir():
            shutil.copytree(source, target)
        elif source.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)
    done = len(list((fresh / "train_push" / "shards").glob("*.parquet")))
    again = subprocess.run(_command(fresh, scenarios), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    pd.testing.assert_frame_equal(_records(fresh / "train_push"), _records(uninterrupted / "train_push"))
    ours = json.loads((fresh / "train_push" / "manifest.json").read_text())["counts"]
    theirs = json.loads((uninterrupted / "train_push" / "manifest.json").read_text())["counts"]
    assert ours == theirs
    log = (fresh / "train_push" / "collect.log").read_text()
    assert f"at unit {done}," in log  # resumed after the committed shards, not from the start


def test_skipping_over_quota_anchors_keeps_the_records(uninterrupted, tmp_path):
    """The records equal those of quotas that never close, passed through the same acceptance."""
    units = json.loads((uninterrupted / "train_push" / "manifest.json").read_text())["units_done"]
    wide = _scenarios(tmp_path / "wide", scenes=units, push=(100, 100))
    out = tmp_path / "wide_push"
    proc = subprocess.run(
        [sys.executable, "-m", "harness", "collect", str(wide / "train.yaml"), "--task", "push",
         "--out", str(out), "--quiet"],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    everything = Dataset(out).records
    tally, kept = Tally(), []
    for unit, rows in everything.groupby("unit", sort=True):
        result = {"unit": unit, "scene_failed": None, "rows": rows.to_dict("records")}
        kept += accept(result, tally, successes=QUOTAS["push"][0], failures=QUOTAS["push"][1], limit=None)
    expected = pd.DataFrame(kept).drop(columns=["seconds"]).reset_index(drop=True).astype(object)
    expected = expected.where(expected.notna(), None)
    got = _records(uninterrupted / "train_push")
    pd.testing.assert_frame_equal(expected[got.columns], got)


def test_unknown_dataset_names_the_six():
    with pytest.raises(HarnessError, match="train_push_gripper"):
        selected(["train_push_griper"])
    assert [d.name for d in REFERENCE][:2] == ["train_push", "train_pull"]


def test_positive_check_and_stats(uninterrupted, tmp_path):
    """``stats --check-positives`` simulates positives; stats then prints agreement and influence."""
    copy = tmp_path / "copy"
    shutil.copytree(uninterrupted / "train_push", copy)
    proc = subprocess.run(
        [sys.executable, "-m", "harness", "stats", str(copy), "--check-positives", "2", "--json"],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    stats = json.loads(proc.stdout)
    check = json.loads((copy / "positive_check.json").read_text())
    assert check["checked"] == 2 and stats["positive_agreement"]["checked"] == 2
    assert 0.0 <= stats["positive_agreement"]["agreement"] <= 1.0
    assert stats["harness_failures"] == 0
    simulated = stats["records"] - stats["by_pair"]["positive"]
    assert sum(v["records"] for v in stats["influence_by_occluder_count"].values()) == simulated
    assert sum(v["records"] for v in stats["influence_by_target"].values()) == simulated


def test_a_shard_reads_back_as_written(tmp_path):
    """Shards carry only the unit's counts in their footer; the records read back unchanged."""
    from harness.data.dataset import read_shard, write_shard

    source = sorted((ROOT / "data" / "train_push" / "shards").glob("shard-*.parquet"))
    for path in source[:6]:
        frame = read_shard(path)
        rows = frame.drop(columns=["spec"]).to_dict("records")
        for row in rows:  # as collection hands them over: contacts as dicts, not their JSON
            row["contact"] = json.loads(row["contact"]) if isinstance(row["contact"], str) else None
        specs = dict(zip(frame["scene_key"], frame["spec"], strict=True))
        out = write_shard(tmp_path, int(path.stem.split("-")[1]), rows, specs, frame.attrs["unit_meta"])
        again = read_shard(out)
        pd.testing.assert_frame_equal(again, frame, check_exact=True)
        assert again.attrs["unit_meta"] == frame.attrs["unit_meta"]
        assert out.stat().st_size < path.stat().st_size
