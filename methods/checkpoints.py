"""Checkpoint files of the learned methods: format, atomic writes, reading with checks, export.

A checkpoint is a ``torch.save`` dict: ``format`` / ``format_version`` (:data:`CHECKPOINT_FORMAT`,
:data:`CHECKPOINT_VERSION`), ``method``, ``task``, ``profile``, ``arch_version``, ``config``
(``train`` and ``model``), ``data`` (dataset directories and manifests), ``data_info``,
``code_version``, progress (``epochs_done``, ``iteration``, ``finished``, ``val_ap``) and
``state`` (the weights, plus optimiser state until :func:`export_weights`). The harness finds
it as ``<checkpoints dir>/<method>_<task>.pt``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from harness.errors import HarnessError
from harness.io import replacing

CHECKPOINT_FORMAT = "envaware-checkpoint"
CHECKPOINT_VERSION = 1


def atomic_save(obj: dict[str, Any], path: Path) -> None:
    """``torch.save`` to a temporary file, then rename: a reader never sees half a checkpoint."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        torch.save(obj, tmp)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The checkpoint dict at ``path``; HarnessError when missing or not a checkpoint of this harness."""
    path = Path(path)
    if not path.is_file():
        raise HarnessError(
            f"{path}: no such checkpoint; train one with `python -m harness train METHOD --task push|pull "
            f"--data DATASET_DIR --out {path}`"
        )
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for foreign or damaged files
        raise HarnessError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise HarnessError(f"{path}: not an envaware-bench checkpoint (no '{CHECKPOINT_FORMAT}' header)")
    if ckpt.get("format_version") != CHECKPOINT_VERSION:
        raise HarnessError(
            f"{path}: checkpoint format_version {ckpt.get('format_version')}, this code reads "
            f"{CHECKPOINT_VERSION}; "
            "retrain with this version"
        )
    return ckpt


def config_key(ckpt: dict[str, Any]) -> dict[str, Any]:
    """What must match for a run to be resumed (everything but the epoch count)."""
    train = dict(ckpt["config"]["train"])
    train.pop("epochs", None)
    data = [{"dir": d["dir"], "manifest": d["manifest"]} for d in ckpt.get("data", [])]
    return {
        "method": ckpt["method"],
        "task": ckpt["task"],
        "train": train,
        "model": ckpt["config"]["model"],
        "arch_version": ckpt.get("arch_version"),
        "data": data,
    }


def differences(found: dict[str, Any], expected: dict[str, Any]) -> list[str]:
    """The keys (dotted) in which two nested dicts differ, with both values when short."""
    out = []
    for key in sorted(set(found) | set(expected)):
        a, b = found.get(key), expected.get(key)
        if a != b:
            if isinstance(a, dict) and isinstance(b, dict):
                out += [f"{key}.{d}" for d in differences(a, b)]
            else:
                text_a, text_b = repr(a), repr(b)
                if len(text_a) > 80 or len(text_b) > 80:
                    out.append(f"{key} differs")
                else:
                    out.append(f"{key}: found {text_a}, expected {text_b}")
    return out


SCORED_WEIGHTS = "swa"
"""Which of a training checkpoint's weights the harness scores with (docs/PROTOCOL.md section 8): the
uniform average of the last epoch's steps, adopted on the training-noise study's numbers
(results/reference/noise/); a checkpoint trained before the averages were kept scores with its last
iterate (:func:`scored_weights`)."""

WEIGHTS = ("last", "ema", "swa")
"""The weights a checkpoint may hold: the last iterate and the averages of :mod:`methods.averaging`."""


def weights_of(ckpt: dict[str, Any], name: str) -> dict[str, torch.Tensor] | None:
    """The state dict of weights ``name`` (:data:`WEIGHTS`) in ``ckpt``, or None when it has none."""
    if name not in WEIGHTS:
        from harness.errors import unknown

        raise HarnessError(unknown("weights", name, WEIGHTS))
    state = ckpt.get("state", {})
    if ckpt.get("weights"):  # exported with one weights chosen: that one is the model
        return state["model"] if ckpt["weights"] == name else None
    if name == "last":
        return state.get("model")
    return (state.get("averages") or {}).get(name, {}).get("model")


def scored_weights(ckpt: dict[str, Any], path: str | Path) -> tuple[str, dict[str, torch.Tensor]]:
    """(name, state dict) of the weights the harness scores ``ckpt`` with.

    A checkpoint exported with one weights chosen (``weights`` in its header) scores with those;
    any other with :data:`SCORED_WEIGHTS`. One trained before the averages were kept (no averages at
    all: the shipped checkpoints of the first protocol) scores with its last iterate, as it always did,
    and its metadata says so (``weights: last``); one that keeps averages but not the protocol's is
    refused with a HarnessError.
    """
    name = ckpt.get("weights") or SCORED_WEIGHTS
    if not ckpt.get("weights") and not (ckpt.get("state") or {}).get("averages"):
        name = "last"
    found = weights_of(ckpt, name)
    if found is None:
        raise HarnessError(
            f"{path}: no '{name}' weights in this checkpoint (the protocol scores with '{SCORED_WEIGHTS}', "
            "and it keeps other averages only: an unfinished training, whose SWA begins with its last "
            "epoch, or a mid-run snapshot): finish or retrain it with `harness train`, or export the "
            "weights to score (`harness checkpoints --export FILE --weights last --out OUT`)"
        )
    return name, found


def export_weights(
    path: str | Path,
    *,
    half: bool = True,
    weights: str | None = None,
    out: str | Path | None = None,
    averages: tuple[str, ...] | None = None,
) -> Path:
    """Shrink a finished checkpoint for shipping: weights only, optionally float16; returns the file.

    The optimiser and scheduler state (two thirds of the file with Adam) are dropped, and float
    weights are stored in half precision (``load_state_dict`` casts them back to float32). The
    checkpoint keeps its metadata and records ``exported``; it can score but not resume training.
    ``weights`` None keeps the last iterate and the averages named in ``averages`` (None: every one);
    a name of :data:`WEIGHTS` keeps those weights alone, as the model, and records ``weights`` (what
    :func:`scored_weights` then scores). ``out`` None rewrites ``path`` in place.
    """
    path = Path(path)
    ckpt = read_checkpoint(path)
    if not ckpt.get("finished"):
        raise HarnessError(f"{path}: training has not finished; export only finished checkpoints")

    def cast(model: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {k: v.half() if half and torch.is_floating_point(v) else v for k, v in model.items()}

    if weights is None:
        state: dict[str, Any] = {"model": cast(ckpt["state"]["model"])}
        kept = {
            n: a
            for n, a in (ckpt["state"].get("averages") or {}).items()
            if averages is None or n in averages
        }
        if kept:
            state["averages"] = {n: {**a, "model": cast(a["model"])} for n, a in kept.items()}
    else:
        chosen = weights_of(ckpt, weights)
        if chosen is None:
            raise HarnessError(
                f"{path}: no '{weights}' weights to export (allowed here: "
                f"{', '.join(w for w in WEIGHTS if weights_of(ckpt, w) is not None)})"
            )
        state = {"model": cast(chosen)}
        ckpt["weights"] = weights
    ckpt["state"] = state
    ckpt["exported"] = {"dtype": "float16" if half else "float32", "optimizer": "dropped"}
    target = Path(out) if out is not None else path
    atomic_save(ckpt, target)
    return target


def describe(path: str | Path) -> dict[str, Any]:
    """What one checkpoint is and how it was made: a flat row for ``harness checkpoints``.

    Method, task, profile (and, for one exported from a learning curve, the profile it trained
    under), iterations, samples seen (iterations x the batch's 3 x triplets), training wall time
    (the sum of its epochs' seconds), the last validation AP and its sample count, the datasets,
    the code version, the stored precision, the weights it holds (:data:`WEIGHTS`), the torch thread
    count it trained on (None before it was recorded) and the file's sha256. HarnessError for a file that
    is not a checkpoint of this harness (:func:`read_checkpoint`).
    """
    import hashlib

    path = Path(path)
    ckpt = read_checkpoint(path)
    train = ckpt.get("config", {}).get("train", {})
    history = ckpt.get("history") or []
    iterations = sum(int(h.get("iterations") or 0) for h in history) or ckpt.get("iteration")
    batch = 3 * int(train.get("batch_triplets") or 0)
    val = ckpt.get("val_ap") or [h.get("val_ap") for h in history]
    trained_as = (ckpt.get("trained_as") or {}).get("profile")
    return {
        "file": path.name,
        "method": ckpt.get("method"),
        "task": ckpt.get("task"),
        "profile": f"{ckpt.get('profile')}" + (f" (trained as {trained_as})" if trained_as else ""),
        "epochs": f"{ckpt.get('epochs_done', len(history))} x {train.get('iterations_per_epoch') or 'pass'}",
        "iterations": iterations,
        "samples_seen": iterations * batch if iterations else None,
        "hours": round(sum(float(h.get("seconds") or 0.0) for h in history) / 3600, 2),
        "compiled": any(h.get("compiled") for h in history),
        "val_ap": round(val[-1], 4) if val and val[-1] is not None else None,
        "val_samples": (ckpt.get("data_info") or {}).get("n_val"),
        "data": ", ".join(d["dir"] for d in ckpt.get("data", [])),
        "code_version": str(ckpt.get("code_version", ""))[:12],
        "dtype": (ckpt.get("exported") or {}).get("dtype", "float32, with optimiser"),
        "weights": "+".join(w for w in WEIGHTS if weights_of(ckpt, w) is not None),
        "threads": (ckpt.get("machine") or {}).get("threads"),
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest()[:12],
    }
