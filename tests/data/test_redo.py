"""Collecting a harness failure's unit again under fixed code replaces it, and nothing else."""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest

from harness.data.collect import Tally, _replay, redo_harness_failures
from harness.data.dataset import Dataset, read_shard
from harness.errors import HarnessError
from tests.conftest import ROOT

pytestmark = pytest.mark.sim


@pytest.fixture
def small_pull(tmp_path):
    """data/train_pull: its unit 12 holds a start_missed negative (made before the second plan)."""
    out = tmp_path / "train_pull"
    shutil.copytree(ROOT / "data" / "train_pull", out)
    return out


def _records(path) -> pd.DataFrame:
    records = Dataset(path).records.drop(columns=["seconds", "point", "normal", "robot"], errors="ignore")
    return records.sort_values(["item", "pair"]).reset_index(drop=True)


def test_the_failure_is_replaced_and_every_other_record_kept(small_pull):
    before = _records(small_pull)
    result = redo_harness_failures(small_pull, ROOT / "scenarios" / "train.yaml")
    [unit] = result["units"]
    assert unit["unit"] == 12 and not unit["problems"]
    assert [(r["item"], r["pair"], r["was"]) for r in unit["replaced"]] == [(49, "negative", "start_missed")]
    after = _records(small_pull)
    changed = (before != after) & ~(before.isna() & after.isna())
    rows = changed.any(axis=1)
    assert after.loc[rows, "item"].tolist() == [49] and after.loc[rows, "pair"].tolist() == ["negative"]
    outcome = {"reason", "free_reason", "contact", "sim_steps"}
    assert set(changed.columns[changed.loc[rows].iloc[0]]) <= outcome
    assert after.loc[rows, "reason"].iloc[0] == "approach_blocked"
    manifest = json.loads((small_pull / "manifest.json").read_text())
    assert "start_missed" not in manifest["counts"]["reasons"]
    recount = Tally()
    for shard in sorted((small_pull / "shards").glob("shard-*.parquet")):
        _replay(read_shard(shard), recount)
    assert manifest["counts"] == recount.as_dict()  # the moved reasons are what the shards say
    assert (
        manifest["counts"]["successes"]
        == json.loads((ROOT / "data" / "train_pull" / "manifest.json").read_text())["counts"]["successes"]
    )
    meta = read_shard(small_pull / "shards" / "shard-000012.parquet").attrs["unit_meta"]
    assert meta["redone"]["items"][0]["now"] == "approach_blocked"
    assert redo_harness_failures(small_pull)["units"] == []  # nothing left to do (scenario from the manifest)


def test_a_unit_whose_other_records_differ_is_left_alone(small_pull):
    shard = small_pull / "shards" / "shard-000012.parquet"
    frame = read_shard(shard)
    meta = frame.attrs["unit_meta"]
    frame = frame.copy()
    first = frame.index[frame["reason"] != "start_missed"][0]
    frame.loc[first, "joint_delta"] = frame.loc[first, "joint_delta"] + 1.0  # not what the code makes
    from harness.data.dataset import write_shard

    rows = frame.drop(columns=["spec"]).to_dict("records")
    for r in rows:
        r["contact"] = None if not isinstance(r["contact"], str) else json.loads(r["contact"])
    write_shard(small_pull, 12, rows, dict(zip(frame["scene_key"], frame["spec"], strict=True)), meta)
    tampered = shard.read_bytes()
    [unit] = redo_harness_failures(small_pull, ROOT / "scenarios" / "train.yaml")["units"]
    assert any("joint_delta" in p for p in unit["problems"])
    assert shard.read_bytes() == tampered  # nothing written


def test_a_folder_without_a_manifest_is_named(tmp_path):
    with pytest.raises(HarnessError, match="not a dataset"):
        redo_harness_failures(tmp_path)
