"""Training through torch.compile: the same seed gives the same weights, close to eager training;
a failure to compile falls back to eager before any update (auto) or stops the run (on)."""

from __future__ import annotations

import pytest
import torch
from conftest import synthetic_data, tiny_model_config

from harness.errors import HarnessError
from methods import training
from methods.training import COMPILE_MIN_ITERATIONS, TrainConfig, compile_wanted, compiler_found, fit_data

CONFIG = TrainConfig(num_points=224, batch_triplets=2, epochs=1, iterations_per_epoch=3)


def _fit(data, out, mode: str) -> dict:
    fit_data(
        "w2a_r",
        data,
        task="push",
        out=out,
        train_config=CONFIG,
        model_config=tiny_model_config("w2a_r"),
        progress=False,
        compile_mode=mode,
    )
    return torch.load(out, weights_only=True)


def test_auto_compiles_long_runs_only_and_an_unknown_mode_is_named():
    cpu = torch.device("cpu")
    assert not compile_wanted("auto", cpu, COMPILE_MIN_ITERATIONS - 1)
    assert compile_wanted("auto", cpu, COMPILE_MIN_ITERATIONS) == compiler_found(cpu)
    assert compile_wanted("on", cpu, 1) and not compile_wanted("off", cpu, 10**6)
    with pytest.raises(HarnessError, match="--compile 'fast'; allowed: auto, off, on"):
        compile_wanted("fast", cpu, 10)


@pytest.mark.integration
@pytest.mark.skipif(not compiler_found(torch.device("cpu")), reason="no C++ compiler for TorchInductor")
def test_compiled_training_is_deterministic_and_agrees_with_eager(tmp_path):
    data = synthetic_data(n_scenes=3, per_scene=4)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        eager = _fit(data, tmp_path / "eager.pt", "off")
        first = _fit(data, tmp_path / "a.pt", "on")
        second = _fit(data, tmp_path / "b.pt", "on")
    finally:
        torch.set_num_threads(threads)
    assert [h["compiled"] for h in first["history"]] == [True]
    assert [h["compiled"] for h in eager["history"]] == [False]
    for key, value in first["state"]["model"].items():
        assert torch.equal(value, second["state"]["model"][key]), key
    assert first["history"][0]["train_loss"] == pytest.approx(eager["history"][0]["train_loss"], rel=1e-3)


@pytest.mark.integration
@pytest.mark.skipif(not compiler_found(torch.device("cpu")), reason="no C++ compiler for TorchInductor")
@pytest.mark.parametrize("name", ["w2a_r", "ours"])
def test_a_compiled_step_computes_the_eager_loss_and_gradients(name):
    """The same weights and batch: loss and every gradient equal to float32 rounding. (Weights after
    a few Adam steps are not compared: Adam turns a rounding-sized gradient into a full step.)"""
    from methods.data import collate, epoch_batches
    from methods.registry import method_class

    data = synthetic_data(n_scenes=3, per_scene=4)
    rows = epoch_batches(data, triplets=True, batch_triplets=2, epoch=0, seed=0, iterations=1)[0]
    torch.manual_seed(0)
    net = method_class(name).net_class.build(tiny_model_config(name), fresh=True).train()
    state = {k: v.clone() for k, v in net.state_dict().items()}

    def step(module):
        net.load_state_dict(state)
        net.zero_grad(set_to_none=True)
        scene, samples = collate(data, rows, torch.device("cpu"), triplets=True)
        loss, _ = net.loss(module(scene, samples), samples)
        loss.backward()
        return float(loss.detach()), {
            k: p.grad.clone() for k, p in net.named_parameters() if p.grad is not None
        }

    loss_eager, grads_eager = step(net)
    loss_compiled, grads_compiled = step(training.compiled(net))
    assert loss_compiled == pytest.approx(loss_eager, rel=1e-5)
    assert grads_compiled.keys() == grads_eager.keys()
    for key, grad in grads_eager.items():
        torch.testing.assert_close(
            grads_compiled[key], grad, rtol=1e-3, atol=max(1e-5 * grad.abs().max().item(), 1e-7)
        )


class _Broken(torch.nn.Module):
    """What torch.compile returns in these tests: moves BatchNorm statistics, then fails."""

    def __init__(self, net: torch.nn.Module):
        super().__init__()
        self.net = net

    def forward(self, *args, **kwargs):
        self.net(*args, **kwargs)  # a graph before the failing one ran: its statistics moved
        raise RuntimeError("backend compiler failed")


def test_a_failure_to_compile_trains_eagerly_from_the_same_state_or_stops(tmp_path, monkeypatch):
    data = synthetic_data(n_scenes=3, per_scene=4)
    eager = _fit(data, tmp_path / "eager.pt", "off")
    monkeypatch.setattr(torch, "compile", lambda net, **kw: _Broken(net))
    monkeypatch.setattr(training, "COMPILE_MIN_ITERATIONS", 1)
    monkeypatch.setattr(training, "compiler_found", lambda device: True)
    fallen_back = _fit(data, tmp_path / "auto.pt", "auto")
    assert [h["compiled"] for h in fallen_back["history"]] == [False]
    for key, value in eager["state"]["model"].items():
        assert torch.equal(value, fallen_back["state"]["model"][key]), key
    with pytest.raises(HarnessError, match="torch.compile failed.*--compile off"):
        _fit(data, tmp_path / "on.pt", "on")
    assert not (tmp_path / "on.pt").exists()


def test_the_methods_section_shows_eager_and_compiled_side_by_side():
    from harness.bench.training import methods_markdown, training_markdown

    section = {
        "device": "cpu",
        "torch": torch.__version__,
        "max_rss_mib": 1.0,
        "grouping": {"clouds": 2, "cached_s": 0.3, "naive_s": 1.5, "speedup": 5.0},
        "training_samples_per_s": {"ours": {"1": 10.0, "2": 16.0}},
        "training_samples_per_s_compiled": {"ours": {"1": 12.5, "2": 20.0}},
        "dense_scoring": {
            "ours": {"1": {"before_s": 1.0, "after_s": 0.5, "ratio": 2.0, "max_score_difference": 0.0}}
        },
    }
    section["grouping"]["precompute_grouping_s_per_cloud"] = 0.1
    text = "\n".join(methods_markdown(section))
    assert "| ours | 10.0 | 12.5 | 0.80x | 16.0 | 20.0 | 0.80x |" in text
    section.update(iterations=4, load_average=[1.0, 1.1])
    spliced = training_markdown(section, "python -m harness bench --only training")
    assert spliced.startswith("<!-- training:begin -->") and spliced.endswith("<!-- training:end -->")
    assert "| ours | 10.0 | 12.5 | 0.80x | 16.0 | 20.0 | 0.80x |" in spliced
    del section["training_samples_per_s_compiled"]
    assert "| ours | 10.0 | 16.0 |" in "\n".join(methods_markdown(section))


def test_an_epoch_resumed_under_the_other_setting_says_partly(tmp_path, monkeypatch):
    """Stopped inside epoch 1 eager, resumed compiled: epoch 1 ran 'partly' compiled, epoch 2 all of it.
    (torch.compile is the identity here: what is tested is the record, not the compiler.)"""
    data = synthetic_data(n_scenes=3, per_scene=4)
    config = TrainConfig(num_points=224, batch_triplets=2, epochs=2, iterations_per_epoch=4)
    kwargs = dict(task="push", train_config=config, model_config=tiny_model_config("w2a_r"), progress=False)
    monkeypatch.setattr(training, "SAVE_EVERY_S", 0.0)
    real, calls = training.collate, []

    def stopped(*args, **kw):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(training, "collate", stopped)
    with pytest.raises(KeyboardInterrupt):
        fit_data("w2a_r", data, out=tmp_path / "run.pt", compile_mode="off", **kwargs)
    state = torch.load(tmp_path / "run.pt", weights_only=True)
    assert state["epoch_progress"]["compiled"] is False
    del state["epoch_progress"]["compiled"]  # as the code before the flag saved it: it never compiled
    torch.save(state, tmp_path / "run.pt")
    monkeypatch.setattr(training, "collate", real)
    monkeypatch.setattr(torch, "compile", lambda net, **kw: net)
    summary = fit_data("w2a_r", data, out=tmp_path / "run.pt", compile_mode="on", **kwargs)
    assert [h["compiled"] for h in summary["history"]] == ["partly", True]


def test_the_scalar_graph_break_warning_is_dropped_and_other_warnings_are_kept(caplog):
    """training.compiled filters Dynamo's warning about Ours' shared-R test; nothing else."""
    import logging

    training._quiet_scalar_graph_break()
    training._quiet_scalar_graph_break()  # installed once however often it is called
    log = logging.getLogger("torch._dynamo.variables.tensor")
    assert sum(isinstance(f, training._ScalarBreakFilter) for f in log.filters) == 1
    with caplog.at_level(logging.WARNING):
        log.warning("Graph break from `Tensor.item()`, consider setting:\n    torch._dynamo.config...")
        log.warning("some other warning")
    assert [r.getMessage() for r in caplog.records] == ["some other warning"]
