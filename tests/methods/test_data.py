"""From dataset directories to training samples: checks, triplets, balance, split, cached groupings."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from conftest import label_of, synthetic_data, synthetic_observation, tiny_model_config

from harness.data.dataset import FORMAT_VERSION, spec_key, write_shard
from harness.errors import HarnessError
from methods import data as data_module
from methods.data import ROLE_ANCHOR, ROLE_NEGATIVE, ROLE_POSITIVE, epoch_batches, load_training_data


def make_dataset(directory, *, task="push", gripper=False, complete=True, units=4, items=3, seed=0):
    """A dataset directory like `harness collect` writes, with its clouds already in the cache."""
    g = np.random.default_rng(seed)
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "manifest.json").write_text(
        json.dumps(
            {"format_version": FORMAT_VERSION, "task": task, "gripper": gripper, "scenario": "synthetic"}
        )
    )
    for unit in range(units):
        specs, rows = {}, []
        scenes = {}
        for extra in (False, True):
            spec = json.dumps({"unit": unit, "extra": extra})
            key = spec_key(spec)
            obs = synthetic_observation(300 + unit, extra=extra)
            (directory / "cache" / "clouds").mkdir(parents=True, exist_ok=True)
            obs.save(directory / "cache" / "clouds" / f"{key}.npz")
            specs[key] = spec
            scenes[extra] = (key, obs)
        key, obs = scenes[False]
        movable = np.flatnonzero(obs.movable)
        for item in range(items):
            robot = None if gripper else [-2.5, float(g.uniform(-0.6, 0.6)), 0.0]
            p = int(g.choice(movable))
            q = int(g.choice(movable[obs.link[movable] != obs.link[p]]))
            pairs = [("anchor", key, p), ("positive", scenes[True][0], p), ("negative", key, q)]
            for pair, scene_key, point in pairs if complete else pairs[:1]:
                label = label_of(obs.xyz[point], None if robot is None else np.array(robot))
                rows.append(
                    {
                        "unit": unit,
                        "item": item,
                        "pair": pair,
                        "complete": complete,
                        "scene_key": scene_key,
                        "task": task,
                        "point": obs.xyz[point].tolist(),
                        "normal": [-1.0, 0.0, 0.0],
                        "link": int(obs.link[point]),
                        "handle": False,
                        "robot": robot,
                        "gripper": gripper,
                        "seed": 0,
                        "label": int(label),
                        "reason": "success" if label else "no_motion",
                        "joint_delta": 0.0,
                        "direction_cosine": 1.0,
                        "contact": None,
                        "sim_steps": 1,
                        "seconds": 0.1,
                    }
                )
        write_shard(directory, unit, rows, specs)
    return directory


def _load(name, dirs, **kw):
    from conftest import TINY_BACKBONE

    return load_training_data(
        name,
        task=kw.pop("task", "push"),
        data_dirs=dirs,
        num_points=224,
        config=TINY_BACKBONE,
        progress=False,
        **kw,
    )


def test_dataset_becomes_triplets_with_points_on_the_clouds(tmp_path):
    directory = make_dataset(tmp_path / "d")
    data = _load("ours", [directory], val_fraction=0.25)
    assert len(data.samples) == 36 and len(data.clouds) == 8
    assert set(np.unique(data.samples.group[data.val])).isdisjoint(data.samples.group[data.train])
    assert len(np.unique(data.samples.group[data.val])) == 1
    assert len(data.triplets) == 9
    roles = data.samples.role[data.triplets]
    assert (roles == [ROLE_ANCHOR, ROLE_POSITIVE, ROLE_NEGATIVE]).all()
    anchor, positive, negative = data.triplets.T
    xyz = [data.clouds[c].xyz[p] for c, p in zip(data.samples.cloud, data.samples.point, strict=True)]
    assert np.allclose(np.take(xyz, anchor, axis=0), np.take(xyz, positive, axis=0))
    assert (data.samples.cloud[anchor] == data.samples.cloud[negative]).all()
    assert (data.samples.cloud[anchor] != data.samples.cloud[positive]).all()
    assert data.info["data"][0]["manifest"]["task"] == "push"
    # each record's target point is a point of its (resampled) cloud
    from harness.data.dataset import Dataset

    records = Dataset(directory).complete()
    for i in range(len(records)):
        cloud = data.clouds[data.samples.cloud[i]]
        assert np.allclose(cloud.xyz[data.samples.point[i]], records["point"][i], atol=1e-6)
    assert len(list((directory / "cache" / "clouds").glob("*.grouping-n224.npz"))) == 8


def test_cached_groupings_are_reused(tmp_path, monkeypatch):
    directory = make_dataset(tmp_path / "d", units=2)
    first = _load("w2a_r", [directory])

    def fail(*args, **kwargs):
        raise AssertionError("grouping recomputed although cached")

    monkeypatch.setattr(data_module, "precompute_grouping", fail)
    second = _load("w2a_r", [directory])
    for a, b in zip(first.clouds, second.clouds, strict=True):
        assert np.array_equal(a.xyz, b.xyz)
        assert all(
            np.array_equal(x, y) for x, y in zip(a.grouping.neighbours, b.grouping.neighbours, strict=True)
        )


def test_mismatched_task_and_robot_kind_are_refused(tmp_path):
    push = make_dataset(tmp_path / "push")
    gripper = make_dataset(tmp_path / "gripper", gripper=True, units=2)
    with pytest.raises(HarnessError, match="dataset task is 'push' but training was asked for --task pull"):
        _load("ours", [push], task="pull")
    with pytest.raises(HarnessError, match="'w2a' trains on flying-gripper data"):
        _load("w2a", [push])
    with pytest.raises(HarnessError, match="'o2o' trains on robot data.*flying gripper"):
        _load("o2o", [gripper])
    data = _load("w2a", [gripper])
    assert np.isnan(data.samples.robot).all()


def test_triplet_methods_need_complete_triplets_but_baselines_do_not(tmp_path):
    anchors = make_dataset(tmp_path / "anchors", complete=False)
    with pytest.raises(
        HarnessError, match="no complete triplets.*found 12 records, 12 anchors.*'ours_no_cl'"
    ):
        _load("ours_no_cl", [anchors])
    data = _load("w2a_r", [anchors])
    assert len(data.samples) == 12 and len(data.triplets) == 0
    assert any("no complete triplets" in note for note in data.info["notes"])


def test_batches_are_class_balanced_triplets_drawn_by_the_seed_stream():
    data = synthetic_data(n_scenes=6, per_scene=8)
    anchors = data.samples.label[data.triplets[:, 0]]
    assert anchors.mean() != 0.5  # the toy data is unbalanced, so balancing has work to do
    batches = epoch_batches(data, triplets=True, batch_triplets=4, epoch=0, seed=0)
    rows = np.concatenate(batches)
    t = 4
    for batch in batches:
        a, p, n = batch[:t], batch[t : 2 * t], batch[2 * t :]
        assert (data.samples.triplet[a] == data.samples.triplet[p]).all()
        assert (data.samples.triplet[a] == data.samples.triplet[n]).all()
        assert (data.samples.role[a] == ROLE_ANCHOR).all()
    drawn = np.concatenate([b[:t] for b in batches])
    labels = data.samples.label[drawn]
    majority = max(int((anchors > 0.5).sum()), int((anchors <= 0.5).sum()))
    assert abs(labels.sum() - (len(labels) - labels.sum())) <= t  # balanced up to the dropped last batch
    assert len(drawn) >= 2 * majority - t
    again = np.concatenate(epoch_batches(data, triplets=True, batch_triplets=4, epoch=0, seed=0))
    other = np.concatenate(epoch_batches(data, triplets=True, batch_triplets=4, epoch=1, seed=0))
    assert np.array_equal(rows, again) and not np.array_equal(rows, other)
    fixed = epoch_batches(data, triplets=False, batch_triplets=4, epoch=0, seed=0, iterations=50)
    assert len(fixed) == 50 and all(len(b) == 12 for b in fixed)


def test_train_from_dataset_dirs_records_its_provenance(tmp_path, monkeypatch):
    from methods import training
    from methods.registry import method_class
    from methods.where2act import Where2ActRobot

    directory = make_dataset(tmp_path / "d")
    tiny = tiny_model_config("w2a_r")
    monkeypatch.setattr(Where2ActRobot, "default_model_config", classmethod(lambda cls: tiny))
    monkeypatch.setitem(
        training.PROFILES,
        "cpu",
        training.TrainConfig(
            num_points=224, batch_triplets=2, epochs=2, iterations_per_epoch=3, val_fraction=0.25
        ),
    )
    monkeypatch.setattr(data_module, "PAPER_BACKBONE", None)  # the model config's backbone must be used
    out = tmp_path / "w2a_r.pt"
    summary = training.train("w2a-r", task="push", data_dirs=[directory], out=out, progress=False)
    assert summary["epochs_done"] == 2 and len(summary["val_ap"]) == 2
    ckpt = torch.load(out, weights_only=True)
    assert ckpt["method"] == "w2a_r" and ckpt["task"] == "push" and ckpt["profile"] == "cpu"
    assert (
        ckpt["data"][0]["dir"] == str(directory.resolve())
        and ckpt["data"][0]["manifest"]["scenario"] == "synthetic"
    )
    assert ckpt["config"]["train"]["num_points"] == 224 and ckpt["config"]["model"] == tiny
    assert ckpt["code_version"] and ckpt["finished"] and len(ckpt["val_ap"]) == 2
    method = method_class("w2a_r").load(out, task="push")
    obs = synthetic_observation(300)
    assert method.score(obs, np.array([-2.5, 0.1, 0.0]), "push", np.arange(10)).shape == (10,)
    with pytest.raises(HarnessError, match="unknown profile 'gpu'"):
        training.train("w2a_r", task="push", data_dirs=[directory], out=out, profile="gpu", progress=False)
