"""The small committed datasets (what the tests train on) read back and are checked."""

from __future__ import annotations

import pytest

from harness.data.dataset import Dataset
from harness.errors import HarnessError
from methods.data import _check_dataset, max_occluders
from tests.conftest import ROOT

DATA = ROOT / "data"


@pytest.mark.parametrize(
    "name",
    [
        "train_push",
        "train_pull",
        "train_push_gripper",
        "train_pull_gripper",
        "train_multi_push",
        "train_multi_pull",
    ],
)
def test_committed_dataset_reads(name):
    data = Dataset(DATA / name)
    assert len(list(data.triplets())) == 60
    assert data.manifest["gripper"] == name.endswith("gripper")
    # Every record carries its free-space label (the same attempt with every occluder removed).
    assert data.records["free_label"].isin([0, 1]).all()
    assert data.records["free_reason"].notna().all()


def test_occluder_count_decides_which_methods_may_train():
    one, multi = Dataset(DATA / "train_push"), Dataset(DATA / "train_multi_push")
    assert max_occluders(one) == 1 and max_occluders(multi) > 1
    with pytest.raises(HarnessError, match="multi-occluder"):
        _check_dataset(one, "o2o_m", "push")
    with pytest.raises(HarnessError, match="one-occluder"):
        _check_dataset(multi, "ours", "push")
    _check_dataset(multi, "o2o_m", "push")
    with pytest.raises(HarnessError, match="task"):
        _check_dataset(one, "ours", "pull")
