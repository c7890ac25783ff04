"""Collection really simulates, resumes after a kill without loss or duplicates, and ignores scheduling."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.data.dataset import Dataset
from harness.data.stats import dataset_stats
from harness.errors import HarnessError
from tests.conftest import COLLECT_LIMIT, ROOT, SCENARIOS, collect_command

pytestmark = pytest.mark.sim


def _collect(scenario: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        collect_command(scenario, out, *extra),
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )


def _records(out: Path) -> pd.DataFrame:
    return Dataset(out).records.drop(columns=["seconds"])


def test_dataset_has_anchors_with_both_pairs(straight):
    stats = dataset_stats(straight)
    assert stats["anchors"] == COLLECT_LIMIT
    assert stats["by_pair"] == {"anchor": COLLECT_LIMIT, "positive": COLLECT_LIMIT, "negative": COLLECT_LIMIT}
    data = Dataset(straight)
    for anchor, positive, negative in data.triplets():
        assert positive.label == anchor.label and np.array_equal(positive.point, anchor.point)
        assert positive.scene_key != anchor.scene_key and negative.scene_key == anchor.scene_key
        assert negative.link != anchor.link and np.array_equal(negative.robot, anchor.robot)
        assert (
            len(json.loads(data.specs[positive.scene_key])["occluders"])
            == len(json.loads(data.specs[anchor.scene_key])["occluders"]) + 1
        )


def test_killed_and_resumed_gives_identical_records(tiny, straight, tmp_path):
    out = tmp_path / "ds"
    proc = subprocess.Popen(
        collect_command(tiny, out),
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 300
    while time.time() < deadline and not (out / "shards" / "shard-000000.parquet").exists():
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    shards = len(list((out / "shards").glob("shard-*.parquet")))
    assert shards >= 1
    again = _collect(tiny, out)
    assert again.returncode == 0, again.stderr
    pd.testing.assert_frame_equal(_records(out), _records(straight))


def test_two_workers_give_identical_records(tiny, straight, tmp_path):
    out = tmp_path / "ds2"
    proc = _collect(tiny, out, "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    pd.testing.assert_frame_equal(_records(out), _records(straight))


def test_refuses_other_scenario_and_names_corrupt_shard(straight, tmp_path):
    import shutil

    from harness.data.collect import collect

    with pytest.raises(HarnessError, match="another collection"):
        collect(SCENARIOS / "novel.yaml", task="push", out=straight, limit=1, progress=False)
    broken = tmp_path / "broken"
    shutil.copytree(straight, broken)
    shard = sorted((broken / "shards").glob("*.parquet"))[0]
    shard.write_bytes(shard.read_bytes()[: len(shard.read_bytes()) // 2])
    with pytest.raises(HarnessError, match=shard.name):
        Dataset(broken)
    repaired = Dataset(broken, repair=True)
    assert [p.path.name for p in repaired.problems] == [shard.name]
    out = subprocess.run(
        [sys.executable, "-m", "harness", "stats", str(broken)], cwd=ROOT, capture_output=True, text=True
    )
    assert out.returncode == 2 and shard.name in out.stderr and "--repair" in out.stderr
    assert "harness collect" in out.stderr


def test_stats_json_shape(straight):
    out = subprocess.run(
        [sys.executable, "-m", "harness", "stats", str(straight), "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    stats = json.loads(out.stdout)
    assert {"records", "anchors", "by_label", "by_reason", "by_pair", "dropped"} <= set(stats)
    assert stats["records"] == 3 * COLLECT_LIMIT
