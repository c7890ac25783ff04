"""Every learned method fits a toy problem, round-trips through a checkpoint and refuses the wrong one."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import label_of, synthetic_data, synthetic_observation, synthetic_robot, tiny_model_config

from harness.errors import HarnessError
from methods.registry import method_class
from methods.training import TrainConfig, average_precision, fit_data, predict_rows

LEARNED = ("w2a", "w2a_r", "o2o", "o2o_m", "ours_no_of", "ours_no_cl", "ours")
ROOT = Path(__file__).resolve().parents[2]
FIT = TrainConfig(num_points=224, batch_triplets=4, epochs=1, iterations_per_epoch=150, lr=3e-3)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """Each method trained once on its toy data: {name: (checkpoint, data, summary)}."""
    import methods.o2o as o2o

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(o2o, "robot_surface_points", lambda n=64: synthetic_robot(n))
        folder = tmp_path_factory.mktemp("checkpoints")
        for name in LEARNED:
            data = synthetic_data(robot=name != "w2a")
            path = folder / f"{name}.pt"
            summary = fit_data(
                name,
                data,
                task="push",
                out=path,
                train_config=FIT,
                model_config=tiny_model_config(name),
                progress=False,
            )
            out[name] = (path, data, summary)
    torch.set_num_threads(threads)
    return out


@pytest.mark.parametrize("name", LEARNED)
def test_method_fits_a_separable_toy_problem(trained, name):
    path, data, summary = trained[name]
    # The last iterate: the toy run has one epoch, so its SWA averages the first, unfitted steps too.
    method = method_class(name).load(path, task="push", device="cpu", weights="last")
    scores = predict_rows(method.net, data, data.train, torch.device("cpu"))
    assert average_precision(data.samples.label[data.train], scores) >= 0.95
    assert summary["epochs_done"] == 1 and summary["method"] == name


@pytest.mark.parametrize("name", ["w2a_r", "ours"])
def test_score_agrees_with_training_samples(trained, name):
    """Method.score on an Observation gives the network's prediction for those points."""
    path, data, _ = trained[name]
    method = method_class(name).load(path)
    obs = synthetic_observation(100)
    robot = np.array([-2.5, 0.4, 0.0])
    points = np.flatnonzero(obs.movable)
    scores = method.score(obs, robot, "push", points)
    labels = np.array([label_of(obs.xyz[p], robot) for p in points])
    assert scores.shape == points.shape and (scores >= 0).all() and (scores <= 1).all()
    assert average_precision(labels, scores) >= 0.9


def test_fresh_process_loads_saved_checkpoints_with_identical_scores(trained, tmp_path):
    obs = synthetic_observation(100)
    obs_other_size = synthetic_observation(101, extra=True)  # 256 points: resampled to 224
    obs.save(tmp_path / "obs.npz")
    obs_other_size.save(tmp_path / "obs2.npz")
    robot = [-2.5, 0.3, 0.0]
    expected = {}
    for name in LEARNED:
        method = method_class(name).load(trained[name][0])
        method.save(tmp_path / f"{name}.pt")  # save() of a loaded method round-trips too
        r = None if name == "w2a" else np.array(robot)
        expected[name] = [
            method.score(obs, r, "push", np.arange(len(obs))),
            method.score(obs_other_size, r, "push", np.arange(len(obs_other_size))),
        ]
    script = f"""
import json, sys, numpy as np, torch
torch.set_num_threads(1)
from harness.world.observation import Observation
from methods.registry import method_class
obs = [Observation.load({str(tmp_path / "obs.npz")!r}), Observation.load({str(tmp_path / "obs2.npz")!r})]
for name in {list(LEARNED)!r}:
    m = method_class(name).load({str(tmp_path)!r} + '/' + name + '.pt', task='push')
    r = None if name == 'w2a' else np.array({robot!r})
    for i, o in enumerate(obs):
        np.save({str(tmp_path)!r} + f'/{{name}}_{{i}}.npy', m.score(o, r, 'push', np.arange(len(o))))
print(json.dumps('ok'))
"""
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout.strip().splitlines()[-1]) == "ok"
    for name in LEARNED:
        for i in range(2):
            np.testing.assert_array_equal(
                np.load(tmp_path / f"{name}_{i}.npy"), expected[name][i], err_msg=name
            )


def test_loading_another_methods_or_tasks_checkpoint_is_refused(trained, tmp_path):
    path = trained["o2o"][0]
    with pytest.raises(HarnessError, match="checkpoint of method 'o2o', expected 'ours'"):
        method_class("ours").load(path)
    with pytest.raises(HarnessError, match="trained for task 'push', expected 'pull'"):
        method_class("o2o").load(path, task="pull")
    method = method_class("o2o").load(path)
    obs = synthetic_observation(100)
    with pytest.raises(HarnessError, match="trained for task 'push'"):
        method.score(obs, np.array([-2.5, 0.0, 0.0]), "pull", np.arange(5))
    with pytest.raises(HarnessError, match="needs the robot position"):
        method.score(obs, None, "push", np.arange(5))
    with pytest.raises(HarnessError, match="no such checkpoint.*harness train"):
        method_class("ours").load(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(HarnessError, match="not a readable checkpoint"):
        method_class("ours").load(tmp_path / "junk.pt")


def test_incompatible_config_is_refused(trained, tmp_path):
    ckpt = torch.load(trained["w2a_r"][0], weights_only=True)
    ckpt["config"]["model"]["hidden"] = 7
    torch.save(ckpt, tmp_path / "bad.pt")
    with pytest.raises(HarnessError, match="config does not fit 'w2a_r'"):
        method_class("w2a_r").load(tmp_path / "bad.pt")
    ckpt["arch_version"] = 99
    torch.save(ckpt, tmp_path / "bad.pt")
    with pytest.raises(HarnessError, match="architecture version 99"):
        method_class("w2a_r").load(tmp_path / "bad.pt")


@pytest.mark.parametrize("name", ["w2a_r", "o2o", "ours"])
def test_chunked_dense_scoring_equals_unchunked(trained, name):
    method = method_class(name).load(trained[name][0])
    obs = synthetic_observation(103)
    robot = np.array([-2.5, -0.2, 0.0])
    points = np.arange(len(obs))
    method.score_chunk = 10_000
    whole = method.score(obs, robot, "push", points)
    method.score_chunk = 7
    chunked = method.score(obs, robot, "push", points)
    np.testing.assert_allclose(chunked, whole, rtol=0, atol=1e-6)


def test_same_data_and_seed_give_the_same_weights_and_resuming_does_not_restart(tmp_path):
    data = synthetic_data(n_scenes=3, per_scene=4)
    config = TrainConfig(num_points=224, batch_triplets=4, epochs=2, iterations_per_epoch=5)
    model = tiny_model_config("w2a_r")
    straight = fit_data(
        "w2a_r",
        data,
        task="push",
        out=tmp_path / "a.pt",
        train_config=config,
        model_config=model,
        progress=False,
    )
    import dataclasses

    first = fit_data(
        "w2a_r",
        data,
        task="push",
        out=tmp_path / "b.pt",
        train_config=dataclasses.replace(config, epochs=1),
        model_config=model,
        progress=False,
    )
    assert first["epochs_done"] == 1 and torch.load(tmp_path / "b.pt", weights_only=True)["finished"]
    resumed = fit_data(
        "w2a_r",
        data,
        task="push",
        out=tmp_path / "b.pt",
        train_config=config,
        model_config=model,
        progress=False,
    )
    assert resumed["resumed_from"] == 1 and resumed["epochs_done"] == 2 and straight["epochs_done"] == 2
    a = torch.load(tmp_path / "a.pt", weights_only=True)
    b = torch.load(tmp_path / "b.pt", weights_only=True)
    assert [h["epoch"] for h in b["history"]] == [1, 2]
    for key, value in a["state"]["model"].items():
        assert torch.equal(value, b["state"]["model"][key]), key
    again = fit_data(
        "w2a_r",
        data,
        task="push",
        out=tmp_path / "b.pt",
        train_config=config,
        model_config=model,
        progress=False,
    )
    assert again["epochs_done"] == 2 and again["samples_per_second"] is None  # finished: nothing trained
    with pytest.raises(HarnessError, match="differs from this one: .*lr"):
        fit_data(
            "w2a_r",
            data,
            task="push",
            out=tmp_path / "b.pt",
            train_config=dataclasses.replace(config, lr=0.5),
            model_config=model,
            progress=False,
        )
    with pytest.raises(HarnessError, match="'w2a_r'.*method: found 'w2a_r', expected 'ours'"):
        fit_data(
            "ours",
            data,
            task="push",
            out=tmp_path / "b.pt",
            train_config=config,
            model_config=tiny_model_config("ours"),
            progress=False,
        )


def test_a_run_killed_inside_an_epoch_resumes_there_with_the_same_weights(tmp_path, monkeypatch):
    """Saved every batch (SAVE_EVERY_S = 0) and killed in the middle of epoch 2, the run resumes at
    that batch and ends as the run never interrupted: the same weights, losses and validation AP."""
    from methods import training

    data = synthetic_data(n_scenes=3, per_scene=4)
    config = TrainConfig(num_points=224, batch_triplets=2, epochs=2, iterations_per_epoch=5)
    model = tiny_model_config("ours")
    kwargs = dict(task="push", train_config=config, model_config=model, progress=False)
    straight = fit_data("ours", data, out=tmp_path / "a.pt", **kwargs)
    monkeypatch.setattr(training, "SAVE_EVERY_S", 0.0)
    real = training.collate
    calls = []

    validation = -(-len(data.val) // 30)  # predict_rows' batches of 30

    def killed(*args, **kw):
        calls.append(1)
        # epoch 1's 5 batches and its validation (of the last iterate and the EMA), then epoch 2's third batch
        if len(calls) == 5 + 2 * validation + 3:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(training, "collate", killed)
    with pytest.raises(KeyboardInterrupt):
        fit_data("ours", data, out=tmp_path / "b.pt", **kwargs)
    saved = torch.load(tmp_path / "b.pt", weights_only=True)
    assert saved["epochs_done"] == 1 and saved["epoch_progress"]["done"] == 2 and not saved["finished"]
    monkeypatch.setattr(training, "collate", real)
    resumed = fit_data("ours", data, out=tmp_path / "b.pt", **kwargs)
    assert resumed["resumed_from"] == 1 and resumed["epochs_done"] == 2
    a = torch.load(tmp_path / "a.pt", weights_only=True)
    b = torch.load(tmp_path / "b.pt", weights_only=True)
    assert "epoch_progress" not in b and b["iteration"] == a["iteration"] == 10
    for key, value in a["state"]["model"].items():
        assert torch.equal(value, b["state"]["model"][key]), key
    for name in ("ema", "swa"):  # the averages survive the interruption unchanged too
        assert a["state"]["averages"][name]["count"] == b["state"]["averages"][name]["count"] > 0
        for key, value in a["state"]["averages"][name]["model"].items():
            assert torch.equal(value, b["state"]["averages"][name]["model"][key]), (name, key)
    for ha, hb in zip(a["history"], b["history"], strict=True):
        assert {k: v for k, v in ha.items() if k != "seconds"} == {
            k: v for k, v in hb.items() if k != "seconds"
        }
    assert straight["epochs_done"] == 2


def test_brute_force_and_kdtree_neighbours_of_the_robot_agree():
    """O2O's GPU 3-NN (cdist + topk) and its CPU KD-tree give the same neighbours and weights."""
    from methods.data import scene_batch
    from methods.o2o import _knn_kdtree, _knn_torch

    data = synthetic_data(n_scenes=2, per_scene=1)
    scene = scene_batch(data.clouds[:2], "cpu")
    moved = np.random.default_rng(0).uniform(-1, 1, size=(5, 40, 3)).astype(np.float32)
    slot = np.array([0, 1, 0, 1, 1])
    index, weight = _knn_kdtree(scene, slot, moved)
    t_index, t_weight = _knn_torch(scene, slot, torch.from_numpy(moved), budget=40 * 224 * 2)
    assert np.array_equal(np.sort(index, axis=-1), np.sort(t_index.numpy(), axis=-1))
    np.testing.assert_allclose(np.sort(weight, axis=-1), np.sort(t_weight.numpy(), axis=-1), atol=1e-5)


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
@pytest.mark.parametrize("name", LEARNED)
def test_cuda_scores_match_cpu_scores(trained, name):
    path = trained[name][0]
    obs = synthetic_observation(104)
    robot = None if name == "w2a" else np.array([-2.5, 0.2, 0.0])
    cpu = method_class(name).load(path, device="cpu").score(obs, robot, "push", np.arange(len(obs)))
    gpu = method_class(name).load(path, device="cuda").score(obs, robot, "push", np.arange(len(obs)))
    np.testing.assert_allclose(gpu, cpu, atol=1e-4)


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_training_runs_on_cuda(tmp_path, fake_robot):
    data = synthetic_data(n_scenes=3, per_scene=4)
    for name in ("ours", "o2o"):
        summary = fit_data(
            name,
            data,
            task="push",
            out=tmp_path / f"{name}.pt",
            device="cuda",
            train_config=TrainConfig(num_points=224, batch_triplets=4, epochs=1, iterations_per_epoch=3),
            model_config=tiny_model_config(name),
            progress=False,
        )
        assert summary["epochs_done"] == 1


def test_a_second_training_of_the_same_file_stops_before_touching_it(tmp_path):
    data = synthetic_data(n_scenes=3, per_scene=4)
    config = TrainConfig(num_points=224, batch_triplets=2, epochs=1, iterations_per_epoch=2)
    kwargs = dict(task="push", train_config=config, model_config=tiny_model_config("w2a_r"), progress=False)
    out = tmp_path / "run.pt"
    fit_data("w2a_r", data, out=out, **kwargs)
    before = out.read_bytes()
    from harness.io import held

    with held(out, "training"), pytest.raises(HarnessError, match="another process"):
        fit_data("w2a_r", data, out=out, **kwargs)
    assert out.read_bytes() == before
    assert torch.load(out, weights_only=True)["finished"]


@pytest.mark.parametrize("name", ["w2a_r", "o2o", "ours", "ours_no_of"])
def test_context_reliance_scores_as_score_does_and_moves_when_the_context_is_made_uniform(trained, name):
    """The diagnostic's first pass is exactly Method.score; its second changes only the context feature."""
    import methods.o2o as o2o

    path, _, _ = trained[name]
    method = method_class(name).load(path)
    obs = synthetic_observation(100)
    points = np.flatnonzero(obs.movable)[:40]
    robots = np.tile([-2.5, 0.4, 0.0], (len(points), 1))
    robots[20:] = [-2.5, -0.4, 0.0]  # two placements: W2A-R's robot feature differs between them
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(o2o, "robot_surface_points", lambda n=64: synthetic_robot(n))
        scored, uniform = method.context_reliance(obs, robots, "push", points)
        for rows in (slice(0, 20), slice(20, 40)):
            expected = method.score(obs, robots[rows][0], "push", points[rows])
            np.testing.assert_allclose(1 / (1 + np.exp(-scored[rows])), expected, rtol=1e-5, atol=1e-6)
    assert scored.shape == uniform.shape == points.shape
    assert np.abs(uniform - scored).mean() > 1e-4  # the context matters to a trained head
    # with one point the mean is the point's own context: nothing moves
    one = method.context_reliance(obs, robots[:1], "push", points[:1])
    np.testing.assert_allclose(one[0], one[1], rtol=1e-6, atol=1e-6)


def test_a_method_that_reads_no_context_has_no_reliance(trained):
    path, _, _ = trained["w2a"]
    obs = synthetic_observation(100)
    assert method_class("w2a").load(path).context_reliance(obs, None, "push", np.arange(5)) is None
