"""The training loop of the learned methods (docs/PROTOCOL.md section 8) and its profiles.

- :func:`train`: ``python -m harness train`` (dataset directories in, checkpoint file out),
  with the paper's optimiser (Adam lr 1e-3, weight decay 1e-5, lr x0.9 every 5000 iterations),
  per-epoch validation AP, a tqdm progress bar with ETA, an atomic checkpoint each epoch and
  resumption of an unfinished run of the same method / task / config.
- :data:`PROFILES`: the paper's scale, the CPU scale, the reference (shipped) scale and the demo scale
  (see its docstring).

The network contract lives in :mod:`methods.network`, the learned-method base class in
:mod:`methods.learned`, checkpoint I/O in :mod:`methods.checkpoints`.

Determinism: torch is seeded from the ``init`` seed stream, batches come from the
``epoch_order`` stream per epoch, so the same data and seed give the same weights on the CPU
(with the same thread count and the same ``--compile`` decision, :func:`compile_wanted`), and a
resumed run equals an uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import sys
import time
import zlib
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from harness.errors import HarnessError
from harness.io import holding_out
from harness.provenance import code_version
from harness.seeding import int_seed
from methods.averaging import WeightAverages
from methods.checkpoints import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_VERSION,
    atomic_save,
    config_key,
    differences,
    read_checkpoint,
)
from methods.data import TrainingData, collate, epoch_batches
from methods.network import AffordanceNet, resolve_device


@dataclass(frozen=True)
class TrainConfig:
    """How a method is trained (the model's own widths live in its model config)."""

    num_points: int = 10_000
    """Points per cloud (clouds are furthest-point resampled to exactly this many)."""
    batch_triplets: int = 10
    """Batch size in triplets (3 samples each); batches of plain samples hold 3x this many."""
    epochs: int = 100
    """Epochs to train."""
    iterations_per_epoch: int | None = None
    """None: an epoch is one pass over the class-balanced training data; a number: that many batches."""
    lr: float = 1e-3
    weight_decay: float = 1e-5
    lr_step: int = 5000
    """Iterations between learning-rate decays."""
    lr_gamma: float = 0.9
    val_fraction: float = 0.1
    """Share of the training scenes held out for the per-epoch validation AP."""
    seed: int = 0
    """Seed of every stream used in training (init, split, batch order)."""
    ema_decay: float = 0.995
    """Decay of the exponential moving average of the weights kept beside the last iterate
    (:mod:`methods.averaging`; 0.995 weighs the last ~200 steps)."""
    swa_epochs: int = 1
    """Last epochs whose every step enters the uniform weight average (SWA) kept beside the last iterate."""

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for checkpoints."""
        return dataclasses.asdict(self)


PROFILES: dict[str, TrainConfig] = {
    "paper": TrainConfig(num_points=10_000, batch_triplets=10, epochs=100, iterations_per_epoch=None),
    "cpu": TrainConfig(num_points=10_000, batch_triplets=10, epochs=4, iterations_per_epoch=120),
    "reference": TrainConfig(num_points=10_000, batch_triplets=10, epochs=4, iterations_per_epoch=250),
    "demo": TrainConfig(num_points=10_000, batch_triplets=10, epochs=1, iterations_per_epoch=40),
}
"""Training scales (``--profile``).

``paper``: the paper's scale: 10 000 points per cloud, batches of 10 triplets (30 samples), an
epoch is one pass over the class-balanced training data; 100 epochs (the paper does not state
its epoch count; our choice: ~16 000 iterations on the push data, ~45 000 on pull, where the
2 500 failures set the balanced size; three and nine lr decays).

``cpu``: what trains one method in about 30 minutes on the 2-core development machine, sized by
measurement. With the cached grouping and the last FP level evaluated at the target points
only, the backbone's cost hardly depends on the cloud size (its SA levels work on 1024 / 256 /
64 / 16 centroids whatever N is; dropping to 4096 points would save little), so the paper's
10 000 points and batch of 10 triplets are kept and only the number of iterations shrinks:
4 epochs of 120 iterations (480 iterations, 14 400 samples, ~2.7 balanced passes over the push
data). Measured with ``harness.bench.training.run()`` (synthetic 10 000-point scenes, one cloud per
scene and its positive, full training step), 1 thread on the shared 2-core machine, samples/s:
w2a 9.1, w2a_r 9.3, o2o 7.1, o2o_m 8.3, ours_no_of 12.6, ours_no_cl 12.2, ours 13.4 (2 threads:
15.9, 12.8, 9.3, 11.2, 21.8, 17.9, 18.6); on real data (data/train_push, 1 thread) ours 12.0,
o2o 8.7, w2a 11.3. So 14 400 samples take ~18-27 minutes for W2A and Ours and ~30-34 for O2O
on one thread, plus ~20 s of validation per epoch at the full data's 10 % split.

``reference``: the shipped checkpoints: 4 epochs of 250 iterations (1 000 iterations, 30 000
samples), the paper's batch and optimiser, the budget the learning curves chose
(:mod:`methods.curves`, results/reference/learning_curves/): ours, w2a_r and o2o on push and pull,
two seeds, validation AP at 250, 500 and 1 000 iterations. The 250 -> 500 doubling is not flat
(w2a_r on pull gained 5.8 points on seed 0 and 12.5 on seed 1), so the rule takes the largest
budget measured, and 1 000 is the largest that fits the CPU: the next doubling, 2 000, would take
2-3.7 h per checkpoint on 2 cores, 15-26 h for the 14. It is far short of the paper's 100 epochs
(~16 000 iterations on push, ~45 000 on pull): the curves had not flattened where we stop (500 -> 1 000
still adds 2.3 to 12.6 points of mean validation AP, o2o push to ours pull). Validation APs are over
507-561 push and 837-840 pull samples of held-out training scenes; two seeds (another
initialisation, batch order and split) of one method differ by up to 15 points at one budget
(o2o on pull at 250: 0.158 and 0.309; at 1 000, o2o on push: 0.745 and 0.637), so the rule reads
the mean over seeds.
"""


SAVE_EVERY_S = 600.0
"""Seconds of training between saves of the state inside an epoch (and at every epoch's end): an
interrupted run loses at most this much. The resumed run skips the epoch's batches already done
(they depend on the seed and the epoch alone; nothing else in a step draws random numbers), so it
ends with the same weights, bit for bit, as a run never interrupted."""


COMPILE_MODES = ("auto", "on", "off")
"""``--compile`` values: whether a training step runs the network through ``torch.compile``."""

COMPILE_MIN_ITERATIONS = 200
"""Iterations left below which ``auto`` trains eagerly: compiling costs about 80-120 s once per
process (less from the inductor cache), which a run this short would not earn back."""


def compile_wanted(mode: str, device: torch.device, iterations_left: int) -> bool:
    """Whether a run of ``iterations_left`` steps on ``device`` compiles its network (mode: auto, on, off).

    ``torch.compile`` (TorchInductor) fuses each layer's BatchNorm, ReLU and their backward into
    generated kernels; the model, the data and the optimiser are the same, and the losses agree
    with eager training to float32 rounding (rounding that a long run amplifies like any change of
    kernels, such as another CPU generation's). Measured on the reference push data, one thread,
    the full step (``harness bench --only training``): about 0.6-0.95x the eager step's time.
    ``auto`` compiles runs of at least :data:`COMPILE_MIN_ITERATIONS` steps where a compiler is
    found: a C++ compiler on the CPU, Triton on CUDA.
    """
    check_compile_mode(mode)
    if mode != "auto":
        return mode == "on"
    return iterations_left >= COMPILE_MIN_ITERATIONS and compiler_found(device)


def check_compile_mode(mode: str) -> None:
    """HarnessError naming the allowed values unless ``mode`` is one of :data:`COMPILE_MODES`."""
    if mode not in COMPILE_MODES:
        from harness.errors import unknown

        raise HarnessError(unknown("--compile", mode, COMPILE_MODES))


def compiled(net: torch.nn.Module) -> torch.nn.Module:
    """``net`` through ``torch.compile`` as training runs it (dynamic shapes: batches' query counts vary)."""
    _quiet_scalar_graph_break()
    return torch.compile(net, dynamic=True)


def _quiet_scalar_graph_break() -> None:
    """Drop TorchDynamo's one warning about the graph break at Ours' shared-R test (``envaware._keys``).

    The field selection asks whether every query shares one R (``bool(...)`` of a tensor, so a
    graph break) to take a shortcut that only dense scoring, which runs eagerly, ever meets; in
    training the rest of the step compiles around it, and ``harness bench --only training`` times
    the step with it. Removing the break would change the compiled graphs and so the rounding of
    every checkpoint trained after it, mid-way through the training-noise and seed runs (docs/
    PROTOCOL.md section 8); the warning said nothing a user could act on, so it is filtered, not fixed.
    """
    import logging

    logger = logging.getLogger("torch._dynamo.variables.tensor")
    if not any(isinstance(f, _ScalarBreakFilter) for f in logger.filters):
        logger.addFilter(_ScalarBreakFilter())


class _ScalarBreakFilter:
    """A logging filter that drops the ``Graph break from `Tensor.item()``` record."""

    def filter(self, record) -> bool:  # noqa: D102 - logging's protocol
        return not str(record.msg).lstrip().startswith("Graph break from `Tensor.item()`")


def compiler_found(device: torch.device) -> bool:
    """Whether TorchInductor can build kernels for ``device`` here (C++ compiler; Triton on CUDA)."""
    import importlib.util
    import shutil

    if device.type == "cuda":
        return importlib.util.find_spec("triton") is not None
    return any(shutil.which(cc) for cc in ("g++", "c++", "clang++"))


def predict_rows(
    net: AffordanceNet, data: TrainingData, rows: np.ndarray, device: torch.device, *, batch: int = 30
) -> np.ndarray:
    """Scores (sigmoid of logits) of the samples ``rows`` in evaluation mode."""
    was_training = net.training
    net.eval()
    out = []
    with torch.no_grad():
        for start in range(0, len(rows), batch):
            scene, samples = collate(data, rows[start : start + batch], device)
            out.append(torch.sigmoid(net(scene, samples).logits).cpu().numpy())
    net.train(was_training)
    return np.concatenate(out) if out else np.zeros(0)


def average_precision(labels: np.ndarray, scores: np.ndarray) -> float | None:
    """sklearn average precision, or None when the labels hold one class only."""
    from sklearn.metrics import average_precision_score

    labels = np.asarray(labels)
    if len(labels) == 0 or labels.min() == labels.max():
        return None
    return float(average_precision_score(labels > 0.5, scores))


def best_f_threshold(labels: np.ndarray, scores: np.ndarray) -> dict[str, float] | None:
    """The score threshold that maximises F1 on ``labels`` (1 = success) and that F; None for one class.

    The threshold is the smallest score predicted positive at the best point of sklearn's
    precision-recall curve, so ``scores >= threshold`` reproduces that F.
    """
    from sklearn.metrics import precision_recall_curve

    labels = np.asarray(labels) > 0.5
    if len(labels) == 0 or labels.all() or not labels.any():
        return None
    precision, recall, thresholds = precision_recall_curve(labels, scores)
    f = 2 * precision[:-1] * recall[:-1] / np.maximum(precision[:-1] + recall[:-1], 1e-12)
    best = int(np.argmax(f))
    return {"threshold": float(thresholds[best]), "f": float(f[best])}


def training_machine() -> dict[str, Any]:
    """What a training run ran on: torch's intra-op thread count and the CPU (:func:`machine`).

    Float summation order follows the thread count, so the same seed on another thread count (or
    another CPU) is another run, not a copy (checkpoints/README.md).
    """
    from harness.provenance import machine

    return {"threads": torch.get_num_threads(), "cpu": machine(), "torch": str(torch.__version__)}


def _seed_for(method_name: str, seed: int) -> int:
    return int_seed(seed, "init", zlib.crc32(method_name.encode()))


@holding_out("training")
def fit_data(
    method_name: str,
    data: TrainingData,
    *,
    task: str,
    out: str | Path,
    train_config: TrainConfig,
    model_config: dict[str, Any] | None = None,
    profile: str = "custom",
    device: str | torch.device = "auto",
    progress: bool = True,
    snapshots: Collection[int] = (),
    compile_mode: str = "auto",
) -> dict[str, Any]:
    """Train ``method_name`` on prepared :class:`TrainingData`; checkpoint each epoch to ``out``.

    Resumes when ``out`` holds an unfinished run of the same method, task, configs and data;
    refuses (HarnessError) when it holds anything else. Returns the run's summary.

    ``snapshots``: epoch counts after which a finished run of that many epochs is also written,
    weights only, beside ``out`` (:func:`snapshot_path`). The learning-rate schedule counts
    iterations and each epoch's batches depend on the seed and the epoch alone, so the snapshot
    after ``e`` epochs holds the weights a run of ``e`` epochs would end with: a learning curve's
    run yields the checkpoint of every budget it passes.

    ``compile_mode``: :data:`COMPILE_MODES`, decided by :func:`compile_wanted`; each epoch's record
    says whether its steps ran compiled (``True``, ``False``, or ``"partly"`` for an epoch resumed
    under the other setting). It is not part of what a resumed run must match.

    While it trains, the run holds ``out`` (:func:`harness.io.holding_out`): a second process started
    on the same file stops with an error instead of interleaving its saves with this one's.
    """
    from methods.registry import canonical_name, method_class

    method_name = canonical_name(method_name)
    cls = method_class(method_name)
    # What the loop needs of a method is its network class (every methods.learned.LearnedMethod has
    # one); asking for that, not the base class, keeps this module below methods.learned.
    net_class = getattr(cls, "net_class", None)
    if not (isinstance(net_class, type) and issubclass(net_class, AffordanceNet)):
        raise HarnessError(f"method '{method_name}' does not train")
    dev = resolve_device(device)
    out = Path(out)
    model_config = dict(model_config or cls.default_model_config())
    tc = train_config
    header: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "format_version": CHECKPOINT_VERSION,
        "method": method_name,
        "task": task,
        "profile": profile,
        "arch_version": cls.net_class.ARCH_VERSION,
        "config": {"train": tc.to_dict(), "model": model_config},
        "data": data.info.get("data", []),
        "data_info": {k: v for k, v in data.info.items() if k != "data"},
        "code_version": code_version(),
        "epochs": tc.epochs,
        "machine": training_machine(),
    }
    state = None
    if out.exists():
        previous = read_checkpoint(out) if out.is_file() else None
        if previous is None:
            raise HarnessError(f"{out} exists and is not a file; pass another --out")
        diffs = differences(config_key(previous), config_key(header))
        if diffs:
            status = "finished" if previous.get("finished") else "unfinished"
            raise HarnessError(
                f"{out} already holds a {status} run of '{previous.get('method')}' ({previous.get('task')}) "
                f"that differs from this one: {'; '.join(diffs[:6])}. Refusing to overwrite it: pass "
                "another --out or delete the file"
            )
        state = previous

    torch.manual_seed(_seed_for(method_name, tc.seed))
    net = cls.net_class.build(model_config, fresh=True).to(dev)
    optimiser = torch.optim.Adam(net.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
    scheduler = torch.optim.lr_scheduler.StepLR(optimiser, step_size=tc.lr_step, gamma=tc.lr_gamma)
    history: list[dict[str, Any]] = []
    iteration = 0
    start_epoch = 0
    # A state saved inside an epoch: its batches done, their loss sums and seconds (see SAVE_EVERY_S).
    skip, carried = 0, {"sums": {}, "seconds": 0.0}
    resumed_from = None
    if state is not None:
        if state.get("exported"):
            raise HarnessError(
                f"{out} is an exported weights-only checkpoint ({state['exported']}); "
                "it cannot resume training: pass another --out"
            )
        net.load_state_dict(state["state"]["model"])
        optimiser.load_state_dict(state["state"]["optimizer"])
        scheduler.load_state_dict(state["state"]["scheduler"])
        history = list(state.get("history", []))
        iteration = int(state.get("iteration", 0))
        start_epoch = int(state.get("epochs_done", len(history)))
        resumed_from = start_epoch
        partial = state.get("epoch_progress")
        if partial is not None and int(partial["epoch"]) == start_epoch:
            skip, carried = int(partial["done"]), dict(partial)
        if start_epoch >= tc.epochs:
            _note(progress, f"{out}: run already finished ({start_epoch} epochs); nothing to train")
            return _summary(header, history, out, resumed_from, 0.0, 0, 0.0)
        within = f", batch {skip + 1}" if skip else ""
        _note(progress, f"{out}: resuming '{method_name}' at epoch {start_epoch + 1} of {tc.epochs}{within}")

    # Every method draws whole triplets when the data has them, so all methods see the same
    # batches (and a triplet's anchor and negative share one backbone pass); plain samples otherwise.
    by_triplet = len(data.triplets) > 0
    if net.uses_triplets and not by_triplet:
        raise HarnessError(
            f"'{method_name}' needs complete triplets in the training split; the data has none"
        )

    def batches_of(epoch: int) -> list[np.ndarray]:
        return epoch_batches(
            data,
            triplets=by_triplet,
            batch_triplets=tc.batch_triplets,
            epoch=epoch,
            seed=tc.seed,
            iterations=tc.iterations_per_epoch,
        )

    per_epoch = len(batches_of(0)) if tc.iterations_per_epoch is None else tc.iterations_per_epoch
    averages = WeightAverages(
        net, ema_decay=tc.ema_decay, swa_from_iteration=per_epoch * max(0, tc.epochs - tc.swa_epochs)
    )
    if state is not None:
        averages.load_state_dict(state["state"]["averages"])
    machine_now = header["machine"]
    _note(progress, f"training on {machine_now['threads']} torch thread(s), {machine_now['cpu']}")
    is_compiled = compile_wanted(compile_mode, dev, per_epoch * (tc.epochs - start_epoch) - skip)
    step_net: torch.nn.Module = compiled(net) if is_compiled else net
    first_step = True

    def backward(rows: np.ndarray) -> tuple[torch.Tensor, dict[str, float]]:
        """Forward, loss and backward of one batch (the optimiser steps outside)."""
        scene, samples = collate(data, rows, dev, triplets=by_triplet)
        output = step_net(scene, samples)
        loss, parts = net.loss(output, samples)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        return loss, parts

    def first_backward(rows: np.ndarray) -> tuple[torch.Tensor, dict[str, float]]:
        """:func:`backward`, where a failure to compile falls back to eager (``auto``) before any update."""
        nonlocal step_net, is_compiled
        if not is_compiled:
            return backward(rows)
        buffers = {k: b.detach().clone() for k, b in net.named_buffers()}
        try:
            return backward(rows)
        except Exception as exc:  # what fails to compile varies by backend; the step is redone eagerly
            if compile_mode == "on":
                raise HarnessError(f"torch.compile failed ({exc!r}); pass --compile off") from exc
            with torch.no_grad():
                for k, b in net.named_buffers():
                    b.copy_(buffers[k])  # BatchNorm statistics the failed forward may have moved
            _note(progress, f"torch.compile failed ({type(exc).__name__}); training eagerly")
            step_net, is_compiled = net, False
            return backward(rows)

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=per_epoch * tc.epochs,
            initial=per_epoch * start_epoch + skip,
            desc=f"train {method_name}",
            unit="it",
            file=sys.stderr,
            dynamic_ncols=True,
        )
    started = time.perf_counter()
    samples_seen = 0
    train_seconds = 0.0
    last_save = time.perf_counter()

    def state_now(**extra: Any) -> dict[str, Any]:
        return {
            **header,
            "iteration": iteration,
            "history": history,
            "val_ap": [h["val_ap"] for h in history],
            **extra,
            "state": {
                "model": net.state_dict(),
                "optimizer": optimiser.state_dict(),
                "scheduler": scheduler.state_dict(),
                "averages": averages.state_dict(),
            },
        }

    try:
        for epoch in range(start_epoch, tc.epochs):
            net.train()
            epoch_start = time.perf_counter()
            resumed = epoch == start_epoch and skip > 0
            sums: dict[str, float] = dict(carried["sums"]) if resumed else {}
            before = float(carried["seconds"]) if resumed else 0.0
            # How the epoch's batches before a stop ran (saved without the flag: by code that never compiled).
            earlier = carried.get("compiled", False) if resumed else None
            batches = batches_of(epoch)
            for done, rows in enumerate(batches):
                if resumed and done < skip:
                    continue  # trained before the interruption (the batches depend on seed and epoch only)
                loss, parts = (first_backward if first_step else backward)(rows)
                first_step = False
                optimiser.step()
                scheduler.step()
                iteration += 1
                averages.update(net, iteration)
                samples_seen += len(rows)
                parts["loss"] = float(loss.detach())
                for k, v in parts.items():
                    sums[k] = sums.get(k, 0.0) + v
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(epoch=epoch + 1, loss=f"{parts['loss']:.3f}")
                if done + 1 < len(batches) and time.perf_counter() - last_save >= SAVE_EVERY_S:
                    progress_now = {
                        "epoch": epoch,
                        "done": done + 1,
                        "sums": sums,
                        "seconds": before + time.perf_counter() - epoch_start,
                        "compiled": is_compiled if earlier in (None, is_compiled) else "partly",
                    }
                    atomic_save(
                        state_now(epochs_done=epoch, finished=False, epoch_progress=progress_now), out
                    )
                    last_save = time.perf_counter()
            train_seconds += time.perf_counter() - epoch_start
            val_labels = data.samples.label[data.val]
            val_scores = predict_rows(net, data, data.val, dev)
            val_ap = average_precision(val_labels, val_scores)
            # The averages are validated too: which weights rank best, and each one's F-maximising
            # threshold on the held-out training scenes (never a benchmark scene).
            validation = {"last": {"ap": val_ap, "best_f": best_f_threshold(val_labels, val_scores)}}
            for name, count in averages.counts().items():
                if count:
                    scores = predict_rows(averages.models[name].module, data, data.val, dev)
                    validation[name] = {
                        "ap": average_precision(val_labels, scores),
                        "best_f": best_f_threshold(val_labels, scores),
                    }
            record = {
                "epoch": epoch + 1,
                "val_ap": val_ap,
                "iterations": len(batches),
                "seconds": round(before + time.perf_counter() - epoch_start, 3),
                "code_version": code_version(),  # a resumed run's epochs may come from several commits
                "compiled": is_compiled if earlier in (None, is_compiled) else "partly",
                "threads": torch.get_num_threads(),
                "validation": validation,
                **{f"train_{k}": v / max(1, len(batches)) for k, v in sums.items()},
            }
            history.append(record)
            if bar is not None:
                aps = ", ".join(
                    f"{name} {'n/a' if v['ap'] is None else format(v['ap'], '.3f')}"
                    for name, v in validation.items()
                )
                bar.write(f"epoch {epoch + 1}/{tc.epochs}: loss {record['train_loss']:.4f}, val AP {aps}")
            ckpt = state_now(epochs_done=epoch + 1, finished=epoch + 1 >= tc.epochs)
            atomic_save(ckpt, out)
            last_save = time.perf_counter()
            if epoch + 1 in snapshots:
                _write_snapshot(ckpt, out, tc, epoch + 1)
    finally:
        if bar is not None:
            bar.close()
    seconds = time.perf_counter() - started
    return _summary(header, history, out, resumed_from, seconds, samples_seen, train_seconds)


def snapshot_path(out: str | Path, epochs: int) -> Path:
    """Where :func:`fit_data` writes the snapshot of run ``out`` after ``epochs`` epochs."""
    out = Path(out)
    return out.with_name(f"{out.stem}.e{epochs}{out.suffix}")


def _write_snapshot(ckpt: dict[str, Any], out: Path, tc: TrainConfig, epochs: int) -> None:
    """The run after ``epochs`` epochs as a finished run of that many (its config says so), weights only.

    It keeps the EMA (which a run of ``epochs`` epochs would end with too) but not the SWA, whose
    window is the planned run's last epochs, not the snapshot's.
    """
    train = {**ckpt["config"]["train"], "epochs": epochs}
    snapshot = {
        **{k: v for k, v in ckpt.items() if k != "state"},
        "config": {**ckpt["config"], "train": train},
        "epochs": epochs,
        "finished": True,
        "state": {"model": ckpt["state"]["model"], "averages": {"ema": ckpt["state"]["averages"]["ema"]}},
        # Weights only, so it can score but never resume (train refuses an exported checkpoint).
        "exported": {"dtype": "float32", "optimizer": "dropped"},
        "snapshot_of": {"run": out.name, "epochs_planned": tc.epochs},
    }
    atomic_save(snapshot, snapshot_path(out, epochs))


def _note(progress: bool, text: str) -> None:
    if progress:
        print(text, file=sys.stderr)


def _summary(
    header: dict[str, Any],
    history: list[dict[str, Any]],
    out: Path,
    resumed_from: int | None,
    seconds: float,
    samples: int,
    train_seconds: float,
) -> dict[str, Any]:
    return {
        "method": header["method"],
        "task": header["task"],
        "profile": header["profile"],
        "out": str(out),
        "epochs_done": len(history),
        "epochs": header["epochs"],
        "val_ap": [h["val_ap"] for h in history],
        "history": history,
        "resumed_from": resumed_from,
        "seconds": round(seconds, 3),
        "samples_per_second": round(samples / train_seconds, 3) if train_seconds > 0 else None,
        "config": header["config"],
        "code_version": header["code_version"],
        "data": [d["dir"] for d in header["data"]],
        "data_info": header.get("data_info", {}),
    }


def shipped_as(
    path: str | Path,
    method_name: str,
    *,
    task: str,
    data_dir: str | Path,
    profile: str,
    epochs: int | None = None,
    iterations: int | None = None,
) -> str | None:
    """Why ``path`` is not yet the finished checkpoint this training would ship; None when it is.

    It is when it holds a finished run of ``method_name`` on ``task`` under ``profile`` (its config
    as :func:`train` would build it, with the same overrides) on ``data_dir`` as its manifest stands
    now. scripts/device_train.sh skips such a checkpoint, so a sitting on a fresh clone trains only
    what earlier sittings have not committed.
    """
    from harness.data.dataset import Dataset
    from harness.provenance import display_path

    path = Path(path)
    if not path.is_file():
        return "no checkpoint"
    ckpt = read_checkpoint(path)
    tc = PROFILES[profile]
    if epochs is not None:
        tc = dataclasses.replace(tc, epochs=int(epochs))
    if iterations is not None:
        tc = dataclasses.replace(tc, iterations_per_epoch=int(iterations))
    data = [{"dir": display_path(data_dir), "manifest": Dataset(data_dir).manifest}]
    for what, found, wanted in (
        ("finished", bool(ckpt.get("finished")), True),
        ("method", ckpt.get("method"), method_name),
        ("task", ckpt.get("task"), task),
        ("profile", ckpt.get("profile"), profile),
        ("training config", ckpt.get("config", {}).get("train"), tc.to_dict()),
        ("data", ckpt.get("data"), data),
    ):
        if found != wanted:
            return f"{what} differs"
    return None


def train(
    method_name: str,
    *,
    task: str,
    data_dirs: Sequence[str | Path],
    out: str | Path,
    profile: str = "cpu",
    epochs: int | None = None,
    device: str = "auto",
    progress: bool = True,
    seed: int | None = None,
    iterations: int | None = None,
    snapshots: Collection[int] = (),
    compile_mode: str = "auto",
) -> dict[str, Any]:
    """Train a learned method on dataset directories; write the checkpoint ``out`` (CLI ``harness train``).

    ``profile`` picks a :data:`PROFILES` entry; ``epochs``, ``iterations`` (batches per epoch) and
    ``seed`` override it; ``snapshots`` and ``compile_mode`` as in :func:`fit_data`. Returns the summary
    (method, task, profile, config, data, code version, validation AP per epoch, ...).
    """
    from methods.registry import canonical_name, entry

    method_name = canonical_name(method_name)
    if not entry(method_name).needs_training:
        raise HarnessError(f"method '{method_name}' does not train")
    if task not in ("push", "pull"):
        raise HarnessError(f"unknown task '{task}'; allowed: pull, push")
    if profile not in PROFILES:
        from harness.errors import unknown

        raise HarnessError(unknown("profile", profile, PROFILES))
    check_compile_mode(compile_mode)
    tc = PROFILES[profile]
    if epochs is not None:
        if epochs < 1:
            raise HarnessError(f"--epochs must be at least 1, got {epochs}")
        tc = dataclasses.replace(tc, epochs=int(epochs))
    if iterations is not None:
        if iterations < 1:
            raise HarnessError(f"--iterations must be at least 1, got {iterations}")
        tc = dataclasses.replace(tc, iterations_per_epoch=int(iterations))
    if seed is not None:
        tc = dataclasses.replace(tc, seed=int(seed))
    from methods.registry import method_class

    model_config = method_class(method_name).default_model_config()
    from methods.backbone import BackboneConfig
    from methods.data import load_training_data

    data = load_training_data(
        method_name,
        task=task,
        data_dirs=data_dirs,
        num_points=tc.num_points,
        config=BackboneConfig.from_dict(model_config["backbone"]),
        seed=tc.seed,
        val_fraction=tc.val_fraction,
        progress=progress,
    )
    return fit_data(
        method_name,
        data,
        task=task,
        out=out,
        train_config=tc,
        model_config=model_config,
        profile=profile,
        device=device,
        progress=progress,
        snapshots=snapshots,
        compile_mode=compile_mode,
    )
