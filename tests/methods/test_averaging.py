"""The weight averages kept beside the last iterate (methods.averaging) and the weights the harness scores."""

from __future__ import annotations

import pytest
import torch

from harness.errors import HarnessError
from methods import checkpoints
from methods.checkpoints import export_weights, read_checkpoint, weights_of
from methods.training import TrainConfig, fit_data
from tests.methods.conftest import synthetic_data, tiny_model_config

CONFIG = TrainConfig(num_points=224, batch_triplets=2, epochs=2, iterations_per_epoch=4, ema_decay=0.5)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A finished two-epoch run of Ours on synthetic data, with a weights-only export of each weights."""
    out = tmp_path_factory.mktemp("avg") / "ours_push.pt"
    data = synthetic_data(n_scenes=3, per_scene=4)
    fit_data(
        "ours",
        data,
        task="push",
        out=out,
        train_config=CONFIG,
        model_config=tiny_model_config("ours"),
        progress=False,
    )
    return out


def _equal(a: dict, b: dict) -> bool:
    return all(torch.equal(a[k].float(), b[k].float()) for k in a)


def test_averages_are_produced_counted_and_differ_from_the_last_iterate(run):
    ckpt = read_checkpoint(run)
    averages = ckpt["state"]["averages"]
    assert averages["ema"]["count"] == 8  # every step of the two epochs
    assert averages["swa"]["count"] == 4 and averages["swa"]["from_iteration"] == 4  # the last epoch only
    last = ckpt["state"]["model"]
    for name in ("ema", "swa"):
        avg = averages[name]["model"]
        assert set(avg) == set(last)
        assert not _equal(avg, last), name
        # BatchNorm buffers are averaged too, not copied from the last iterate
        buffers = [k for k in last if k.endswith("running_mean")]
        assert buffers and any(not torch.equal(avg[k], last[k]) for k in buffers), name
    # each epoch validates every weights that has begun, with its F-maximising threshold
    first, second = ckpt["history"]
    assert set(first["validation"]) == {"last", "ema"} and set(second["validation"]) == {"last", "ema", "swa"}
    assert ckpt["machine"]["threads"] == second["threads"] >= 1 and "cores" in ckpt["machine"]["cpu"]


def test_averages_are_the_uniform_and_exponential_means_of_the_steps(tmp_path, monkeypatch):
    """The weights after every step, averaged by hand, equal the stored SWA (last epoch) and EMA."""
    from methods.averaging import WeightAverages

    steps = []
    real = WeightAverages.update

    def recording(self, net, iteration):
        steps.append({k: v.detach().clone() for k, v in net.state_dict().items()})
        real(self, net, iteration)

    monkeypatch.setattr(WeightAverages, "update", recording)
    out = tmp_path / "w2a_r_push.pt"
    data = synthetic_data(n_scenes=3, per_scene=4)
    fit_data(
        "w2a_r",
        data,
        task="push",
        out=out,
        train_config=CONFIG,
        model_config=tiny_model_config("w2a_r"),
        progress=False,
    )
    averages = read_checkpoint(out)["state"]["averages"]
    assert len(steps) == 8
    for key, value in averages["swa"]["model"].items():
        if torch.is_floating_point(value):
            torch.testing.assert_close(value, torch.stack([s[key] for s in steps[4:]]).mean(0))
    for key, value in averages["ema"]["model"].items():
        if torch.is_floating_point(value):
            ema = steps[0][key]
            for s in steps[1:]:
                ema = CONFIG.ema_decay * ema + (1 - CONFIG.ema_decay) * s[key]
            torch.testing.assert_close(value, ema)


def test_the_harness_scores_the_protocols_weights(run, tmp_path, monkeypatch):
    from methods.registry import method_class

    cls = method_class("ours")
    ckpt = read_checkpoint(run)
    assert checkpoints.SCORED_WEIGHTS in checkpoints.WEIGHTS
    for name in ("last", "ema", "swa"):
        monkeypatch.setattr(checkpoints, "SCORED_WEIGHTS", name)
        loaded = cls.load(run, task="push")
        assert _equal(loaded.net.state_dict(), weights_of(ckpt, name)), name
        assert loaded.checkpoint_meta["weights"] == name
    # an export with one weights chosen scores with those whatever the protocol says
    monkeypatch.setattr(checkpoints, "SCORED_WEIGHTS", "last")
    exported = export_weights(run, weights="swa", half=False, out=tmp_path / "swa" / "ours_push.pt")
    assert _equal(cls.load(exported).net.state_dict(), weights_of(ckpt, "swa"))
    assert read_checkpoint(exported)["weights"] == "swa"
    # an export that keeps everything keeps the averages, in float16
    whole = read_checkpoint(export_weights(run, out=tmp_path / "all.pt"))
    for name in ("ema", "swa"):
        assert all(
            v.dtype == torch.float16
            for v in whole["state"]["averages"][name]["model"].values()
            if torch.is_floating_point(v)
        )
    assert _equal(weights_of(whole, "ema"), {k: v.half() for k, v in weights_of(ckpt, "ema").items()})


def test_a_checkpoint_without_the_protocols_weights_is_refused_clearly(run, tmp_path, monkeypatch):
    from methods.registry import method_class

    ckpt = read_checkpoint(run)
    averages = ckpt["state"].pop("averages")
    old = tmp_path / "old.pt"
    torch.save(ckpt, old)
    monkeypatch.setattr(checkpoints, "SCORED_WEIGHTS", "ema")
    # Trained before the averages were kept (no averages at all): its last iterate, said so.
    legacy = method_class("ours").load(old)
    assert _equal(legacy.net.state_dict(), ckpt["state"]["model"])
    assert legacy.checkpoint_meta["weights"] == "last"
    # Averages, but not the protocol's: refused.
    ckpt["state"]["averages"] = {"swa": averages["swa"]}
    torch.save(ckpt, old)
    with pytest.raises(HarnessError, match="no 'ema' weights.*retrain it"):
        method_class("ours").load(old)
    with pytest.raises(HarnessError, match="unknown weights|allowed"):
        weights_of(ckpt, "best")
