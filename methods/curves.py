"""Learning curves: validation AP against samples seen, to choose the training budget by measurement.

``harness curves`` trains each (method, task, seed) once, in epochs of ``step`` batches of the
paper's size (30 samples; Adam 1e-3, the paper's decay), up to ``step x 2**(doublings - 1)``
batches, and reads the validation AP after every epoch. Validation is the training data's own
split by scene (``val_fraction`` of the scenes, never a test or novel scene). The budgets that
matter are the doublings (``step``, ``2 step``, ``4 step``, ...); the reference budget is the end
of the first doubling that added less than :data:`FLAT_GAIN` AP for every method (mean over
seeds): trained that far, the last doubling no longer moved any method. When none flattens, it
is the largest budget measured.

Every run is an ordinary resumable training (``methods.training.train``) into
``runs/curves/<method>_<task>_s<seed>.pt`` (a training state with its optimiser: tens of MB,
never committed): an interrupted sitting continues where it stopped on the same machine, and a
later call with more ``doublings`` extends the same runs. At every doubling the run also leaves a
weights-only snapshot (``<run>.e<epochs>.pt``, :func:`methods.training.snapshot_path`): the
checkpoint a run of that budget would end with, so the seed-0 curves of the chosen budget are
already reference checkpoints. The seed-0 snapshots at the budgets the rule can choose are kept
in float16 under ``OUT/snapshots/`` (:func:`keep_snapshots`) and committed with the table: a
later sitting on a fresh clone exports from them. The
table (``OUT/learning_curves.csv``), the plot (``.png``) and the budget (``.json``) are
rewritten after every run, from the runs on this machine and, for a curve whose run is not here
(another machine made it), the rows the committed table already holds. The budget says
``decided`` once every run of its grid has finished, and ``reference_grid`` when that grid holds
the reference one (:data:`REFERENCE_METHODS` x :data:`REFERENCE_TASKS` x at least
:data:`REFERENCE_SEEDS` seeds); only both make it the reference budget (``--export``, the
pipeline's hours and REPRODUCTION.md read it so).
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from harness.errors import HarnessError

FLAT_GAIN = 0.01
"""A doubling that adds less validation AP than this (1 point) has flattened."""
MIN_VALIDATION = 300
"""Fewest validation samples a curve may rest on (with 60, AP moved by +-0.1 from epoch to epoch)."""
REFERENCE_METHODS = ("ours", "w2a_r", "o2o")
REFERENCE_TASKS = ("push", "pull")
REFERENCE_SEEDS = 2
"""The grid the reference budget is decided on: these methods and tasks, at least this many seeds
(a budget decided on a smaller grid is that grid's, not the reference one: ``reference_grid``)."""
STEP = 250
"""Batches per curve epoch: the first budget; the budgets are its doublings."""
DOUBLINGS = 3
"""Budgets measured: 250, 500 and 1 000 batches. 1 000 is the largest doubling that fits both limits
a reference checkpoint has: one trains within a sitting of three hours two at a time (one thread
each), and all 14 within about 12 hours on two cores. Measured on this machine (learning_curves.csv,
one thread beside a second job, compiled): o2o took 1 061-1 672 s per 250 batches and w2a_r
847-1 174 s, so 2 000 batches take 2.0-3.7 h (more than a sitting holds once the set-up and the
cloud cache are paid) and 14 such checkpoints 15-26 h; 1 000 batches take 1.0-1.9 h, and 14 of them
7-13 h. A doubling past the largest budget that fits cannot change the choice, so it is not
measured (an earlier run to 2 000 of ours and w2a_r push seed 0 is in the table's history)."""
DATASET = {"w2a": "train_{task}_gripper", "o2o_m": "train_multi_{task}"}
"""Dataset folder of a method, by name; every other method trains on ``train_{task}``."""


def covers_reference(
    grid_methods: Sequence[str],
    grid_tasks: Sequence[str],
    grid_seeds: Sequence[int],
    *,
    methods: Sequence[str] = REFERENCE_METHODS,
    tasks: Sequence[str] = REFERENCE_TASKS,
    min_seeds: int = REFERENCE_SEEDS,
) -> bool:
    """Whether a curve grid holds the one the reference budget is decided on (``methods`` x ``tasks``
    x at least ``min_seeds`` seeds; the defaults are the reference's)."""
    enough_seeds = len(set(grid_seeds)) >= min_seeds
    return set(methods) <= set(grid_methods) and set(tasks) <= set(grid_tasks) and enough_seeds


def dataset_for(method: str, task: str, data_root: str | Path) -> Path:
    """The dataset a method trains on for ``task`` under ``data_root`` (the reference layout)."""
    return Path(data_root) / DATASET.get(method, "train_{task}").format(task=task)


BUDGET = Path("results/reference/learning_curves/learning_curves.json")
"""The reference curves' budget file (``harness curves``' default ``--out`` and its JSON), from the
repository root."""
RUNS = Path("runs/curves")
"""Where the curves' training states live (ignored by git)."""


def run_path(method: str, task: str, seed: int, runs: str | Path = RUNS) -> Path:
    """The resumable training run of one curve."""
    return Path(runs) / f"{method}_{task}_s{seed}.pt"


def learning_curves(
    *,
    methods: Sequence[str],
    tasks: Sequence[str],
    seeds: Sequence[int],
    data_root: str | Path,
    out: str | Path,
    step: int = STEP,
    doublings: int = DOUBLINGS,
    profile: str = "cpu",
    device: str = "auto",
    progress: bool = True,
    min_validation: int = MIN_VALIDATION,
    runs: str | Path = RUNS,
    write_only: bool = False,
    compile_mode: str = "auto",
) -> dict[str, Any]:
    """Train (or resume) every curve, then write the table, plot and budget; returns the budget summary.

    ``min_validation``: the fewest validation samples accepted (the tests' tiny data lower it);
    ``runs``: the folder of the training states; ``write_only`` trains nothing and writes the
    outputs from the runs as they stand (a run still training contributes its finished epochs);
    ``compile_mode`` as in :func:`methods.training.fit_data`.
    """
    from methods.training import train

    if step < 1 or doublings < 2:
        raise HarnessError(f"--step must be >= 1 and --doublings >= 2 (got {step}, {doublings})")
    out = Path(out)
    grid = dict(methods=methods, tasks=tasks, seeds=seeds, step=step, doublings=doublings)
    if write_only:
        for task in tasks:
            for method in methods:
                run = run_path(method, task, EXPORT_SEED, runs)
                if EXPORT_SEED in seeds and run.is_file():
                    keep_snapshots(run, out, step=step, doublings=doublings)
        return write_outputs(out, runs, **grid)
    epochs = 2 ** (doublings - 1)
    for task in tasks:
        for method in methods:
            data = dataset_for(method, task, data_root)
            if not (data / "manifest.json").is_file():
                raise HarnessError(
                    f"{data}: no dataset for {method} {task} (no manifest.json); collect it first "
                    "(make reference-data) or pass --data with the folder that holds it"
                )
    for task in tasks:
        for method in methods:
            for seed in seeds:
                path = run_path(method, task, seed, runs)
                path.parent.mkdir(parents=True, exist_ok=True)
                started = time.perf_counter()
                summary = train(
                    method,
                    task=task,
                    data_dirs=[dataset_for(method, task, data_root)],
                    out=path,
                    profile=profile,
                    epochs=epochs,
                    iterations=step,
                    seed=seed,
                    device=device,
                    progress=progress,
                    snapshots={2**i for i in range(doublings)},
                    compile_mode=compile_mode,
                )
                n_val = int(summary["data_info"].get("n_val", 0))
                if n_val < min_validation:
                    raise HarnessError(
                        f"{path}: only {n_val} validation samples (at least {min_validation}): a curve on "
                        "so few decides nothing; collect more data or raise val_fraction"
                    )
                if progress:
                    print(f"{path.name}: val AP {summary['val_ap']} ({time.perf_counter() - started:.0f} s)")
                if seed == EXPORT_SEED:
                    keep_snapshots(path, out, step=step, doublings=doublings)
                write_outputs(out, runs, **grid)
    return write_outputs(out, runs, **grid)


EXPORT_SEED = 0
"""The seed whose runs ship as the reference checkpoints (:func:`export_reference`)."""


def kept_snapshot(out: str | Path, run: str | Path, epochs: int) -> Path:
    """Where :func:`keep_snapshots` keeps run ``run``'s snapshot after ``epochs`` epochs, under ``out``."""
    from methods.training import snapshot_path

    return Path(out) / "snapshots" / snapshot_path(run, epochs).name


def keep_snapshots(run: Path, out: str | Path, *, step: int, doublings: int) -> list[Path]:
    """Copy a finished run's snapshots at the budgets the rule can choose into ``OUT/snapshots/``.

    Weights only, in float16 (``export_weights``): the files a decided budget is exported from.
    They are committed with the table, because the training states under ``runs/`` are not and a
    later sitting (a fresh clone) exports. The rule's earliest choice is the second doubling, so
    the first is not kept.
    """

    from methods.checkpoints import export_weights
    from methods.training import snapshot_path

    kept = []
    for i in range(1, doublings):
        epochs = 2**i
        source = snapshot_path(run, epochs)
        if not source.is_file():
            continue
        target = kept_snapshot(out, run, epochs)
        kept.append(export_weights(source, out=target))
    return kept


def curve_rows(out: str | Path, runs: str | Path, *, methods, tasks, seeds) -> list[dict[str, Any]]:
    """One row per (method, task, seed, epoch): from the run when it is here, else from the table."""
    from methods.checkpoints import read_checkpoint

    kept: dict[tuple[str, str, int], list[dict[str, Any]]] = {}
    for row in _table_rows(out):
        kept.setdefault((row["method"], row["task"], row["seed"]), []).append(row)
    rows = []
    for task in tasks:
        for method in methods:
            for seed in seeds:
                path = run_path(method, task, seed, runs)
                if not path.is_file():
                    rows.extend(kept.get((method, task, seed), []))
                    continue
                ckpt = read_checkpoint(path)
                batch = 3 * int(ckpt["config"]["train"]["batch_triplets"])
                done = 0
                for h in ckpt.get("history", []):
                    done += int(h["iterations"])
                    rows.append(
                        {
                            "method": method,
                            "task": task,
                            "seed": seed,
                            "iterations": done,
                            "samples_seen": done * batch,
                            "val_ap": h["val_ap"],
                            "val_samples": ckpt["data_info"].get("n_val"),
                            "epoch_seconds": h["seconds"],
                            # The epoch's own commit; runs made before epochs kept one, the run's.
                            "code_version": h.get("code_version", ckpt.get("code_version")),
                        }
                    )
    return rows


def _table_rows(out: str | Path) -> list[dict[str, Any]]:
    """The rows of the committed ``OUT/learning_curves.csv`` (none when there is no table)."""
    table = Path(out) / "learning_curves.csv"
    if not table.is_file():
        return []
    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        for key in ("seed", "iterations", "samples_seen"):
            row[key] = int(row[key])
        row["val_ap"] = float(row["val_ap"]) if row["val_ap"] not in ("", "None") else None
    return rows


def choose_budget(rows: list[dict[str, Any]], *, step: int, doublings: int) -> dict[str, Any]:
    """The reference budget from the curve rows: the end of the first doubling that every method
    gained less than FLAT_GAIN from (else the largest budget measured for every method)."""
    import numpy as np

    budgets = [step * 2**i for i in range(doublings)]
    mean: dict[tuple[str, str], dict[int, float]] = {}
    for key in sorted({(r["method"], r["task"]) for r in rows}):
        at = {}
        for b in budgets:
            values = [r["val_ap"] for r in rows if (r["method"], r["task"]) == key and r["iterations"] == b]
            if values and all(v is not None for v in values):
                at[b] = float(np.mean(values))
        mean[key] = at
    pairs = list(zip(budgets, budgets[1:], strict=False))
    gains = {
        f"{m}/{t}": {f"{a}->{b}": round(at[b] - at[a], 4) for a, b in pairs if a in at and b in at}
        for (m, t), at in mean.items()
    }
    chosen = None
    for a, b in pairs:
        complete = all(a in at and b in at for at in mean.values()) and mean
        if complete and all(at[b] - at[a] < FLAT_GAIN for at in mean.values()):
            chosen = b
            break
    measured = [b for b in budgets if mean and all(b in at for at in mean.values())]
    return {
        "budgets": budgets,
        "mean_val_ap": {
            f"{m}/{t}": {str(b): round(v, 4) for b, v in at.items()} for (m, t), at in mean.items()
        },
        "gain_per_doubling": gains,
        "flat_gain": FLAT_GAIN,
        "flattened": chosen is not None,
        "budget_iterations": chosen if chosen is not None else (measured[-1] if measured else None),
    }


def write_outputs(
    out: str | Path, runs: str | Path, *, methods, tasks, seeds, step: int, doublings: int
) -> dict[str, Any]:
    """Rewrite learning_curves.csv, .png and .json under ``out`` (see :func:`curve_rows`)."""
    out = Path(out)
    rows = curve_rows(out, runs, methods=methods, tasks=tasks, seeds=seeds)
    out.mkdir(parents=True, exist_ok=True)
    # Curves of another grid (another process trains them into the same table) keep their rows;
    # the budget below reads this grid's alone.
    grid = {(m, t, s) for m in methods for t in tasks for s in seeds}
    others = [r for r in _table_rows(out) if (r["method"], r["task"], r["seed"]) not in grid]
    fields = ["method", "task", "seed", "iterations", "samples_seen", "val_ap", "val_samples",
              "epoch_seconds", "code_version"]  # fmt: skip
    with open(out / "learning_curves.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows + others)
    budget = choose_budget(rows, step=step, doublings=doublings)
    expected = len(methods) * len(tasks) * len(seeds)
    finished = {
        (r["method"], r["task"], r["seed"]) for r in rows if r["iterations"] >= step * 2 ** (doublings - 1)
    }
    budget |= {
        "step": step,
        "doublings": doublings,
        "methods": list(methods),
        "tasks": list(tasks),
        "seeds": list(seeds),
        "runs_finished": f"{len(finished)} of {expected}",
        "decided": len(finished) == expected,
        "reference_grid": covers_reference(methods, tasks, seeds),
    }
    (out / "learning_curves.json").write_text(json.dumps(budget, indent=1) + "\n")
    _plot(
        rows,
        tasks,
        out / "learning_curves.png",
        budgets=budget["budgets"],
        chosen=budget["budget_iterations"],
        decided=budget["decided"],
    )
    return budget


REFERENCE_PROFILE = "reference"
"""The :data:`methods.training.PROFILES` entry of the reference checkpoints: defined once the
curves have chosen the budget, as that budget in epochs of ``step`` batches."""


def export_reference(
    out: str | Path,
    checkpoints: str | Path,
    *,
    runs: str | Path = RUNS,
    seed: int = EXPORT_SEED,
    methods: Sequence[str] = REFERENCE_METHODS,
    tasks: Sequence[str] = REFERENCE_TASKS,
    min_seeds: int = REFERENCE_SEEDS,
) -> list[Path]:
    """Ship the seed-``seed`` runs of a decided budget as reference checkpoints in ``checkpoints``.

    Each (method, task) of the curves' grid has left a weights-only snapshot at every doubling
    (:func:`methods.training.snapshot_path`); the one at the chosen budget is the checkpoint a
    training of that budget ends with, bit for bit. It is copied to
    ``checkpoints/<method>_<task>.pt`` in float16 (``export_weights``), with its history in
    ``<method>_<task>.log`` (:func:`_write_log`), named profile
    :data:`REFERENCE_PROFILE` once its training config equals that profile's (``trained_as``
    keeps the profile it was trained under). The budget must have been decided on ``methods`` x
    ``tasks`` x at least ``min_seeds`` seeds (:func:`covers_reference`; the reference: ours, w2a_r,
    o2o x both tasks x two seeds; one budget for all).
    HarnessError, naming the fix, when it was not, when the profile is not defined or differs, or
    when a snapshot is missing.
    """
    import dataclasses

    from methods.checkpoints import atomic_save, export_weights, read_checkpoint
    from methods.training import PROFILES, snapshot_path

    path = Path(out) / "learning_curves.json"
    if not path.is_file():
        raise HarnessError(f"{path}: no budget; run `harness curves` first")
    budget = json.loads(path.read_text())
    if not budget.get("decided"):
        raise HarnessError(
            f"{path}: the budget is not decided ({budget.get('runs_finished')} runs finished); finish the "
            "curves (`harness curves` with the same grid) before exporting"
        )
    if "methods" not in budget or "tasks" not in budget:
        raise HarnessError(
            f"{path}: written by an older harness (no grid); rewrite it with `harness curves --write-only` "
            "and the grid of the curves"
        )
    grid = (budget["methods"], budget["tasks"], budget["seeds"])
    if not covers_reference(*grid, methods=methods, tasks=tasks, min_seeds=min_seeds):
        raise HarnessError(
            f"{path}: decided on methods {budget['methods']}, tasks {budget['tasks']} and seeds "
            f"{budget['seeds']}; the reference budget is decided on {', '.join(methods)} x "
            f"{', '.join(tasks)} with at least {min_seeds} seeds: rewrite it with `harness curves "
            "--write-only` and the whole grid once those runs are done"
        )
    iterations, step = int(budget["budget_iterations"]), int(budget["step"])
    epochs = iterations // step
    if REFERENCE_PROFILE not in PROFILES:
        raise HarnessError(
            f"methods.training.PROFILES has no '{REFERENCE_PROFILE}' entry: define it as the budget of "
            f"{path} (epochs={epochs}, iterations_per_epoch={step}, the rest as the profile the curves "
            "trained with) and say in its docstring why, then export"
        )
    wanted = PROFILES[REFERENCE_PROFILE]
    written = []
    for task in budget["tasks"]:
        for method in budget["methods"]:
            run = run_path(method, task, seed, runs)
            snap = kept_snapshot(out, run, epochs)
            if not snap.is_file():
                snap = snapshot_path(run, epochs)
            if not snap.is_file():
                raise HarnessError(
                    f"{kept_snapshot(out, run, epochs)}: no snapshot of {method} {task} seed {seed} at "
                    f"{iterations} iterations (nor {snap}); `harness curves` keeps the seed-{EXPORT_SEED} "
                    "snapshots there when a run finishes: rerun that curve"
                )
            ckpt = read_checkpoint(snap)
            trained = ckpt["config"]["train"]
            expected = dataclasses.replace(wanted, seed=seed).to_dict()
            if trained != expected:
                diff = {k: (trained.get(k), v) for k, v in expected.items() if trained.get(k) != v}
                raise HarnessError(
                    f"{snap}: trained with {diff} (found, expected) against profile '{REFERENCE_PROFILE}'; "
                    "the profile must be the config the curves trained with at the chosen budget"
                )
            target = Path(checkpoints) / f"{method}_{task}.pt"
            target.parent.mkdir(parents=True, exist_ok=True)
            ckpt["trained_as"] = {"profile": ckpt.get("profile"), "run": snap.name, "budget": str(path)}
            ckpt["profile"] = REFERENCE_PROFILE
            atomic_save(ckpt, target)
            # A learning curve reads, and its budget is chosen on, the last iterate: that is what the
            # export scores (a snapshot mid-run holds no SWA of its own budget's last epoch).
            written.append(export_weights(target, weights="last"))
            _write_log(ckpt, target)
    return written


LOG_KEYS = ("method", "task", "profile", "trained_as", "epochs_done", "val_ap", "history", "config",
            "code_version", "data", "data_info")  # fmt: skip
"""What an exported checkpoint's ``.log`` keeps of it: the fields ``harness train``'s summary has."""


def _write_log(ckpt: dict[str, Any], target: Path) -> None:
    """``<method>_<task>.log`` beside an exported checkpoint: its training history as JSON, like the log
    ``harness train`` leaves beside the checkpoints it trains (scripts/device_train.sh), plus its source."""
    log = {k: ckpt[k] for k in LOG_KEYS if k in ckpt}
    log["seconds"] = round(sum(float(h.get("seconds") or 0.0) for h in ckpt.get("history", [])), 3)
    target.with_suffix(".log").write_text(json.dumps(log) + "\n")


def _plot(
    rows: list[dict[str, Any]],
    tasks: Sequence[str],
    path: Path,
    *,
    budgets: Sequence[int] = (),
    chosen: int | None = None,
    decided: bool = False,
) -> None:
    """Validation AP against samples seen per task; dotted lines at the doubling budgets (the
    chosen one solid), labelled in iterations."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, len(tasks), figsize=(5.5 * len(tasks), 4), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for k, method in enumerate(sorted({r["method"] for r in rows if r["task"] == task})):
            mine = [
                r for r in rows if r["task"] == task and r["method"] == method and r["val_ap"] is not None
            ]
            colour = f"C{k}"
            for seed in sorted({r["seed"] for r in mine}):
                pts = sorted((r["samples_seen"], r["val_ap"]) for r in mine if r["seed"] == seed)
                ax.plot(*zip(*pts, strict=True), color=colour, alpha=0.35, lw=1)
            by_x: dict[int, list[float]] = {}
            for r in mine:
                by_x.setdefault(r["samples_seen"], []).append(r["val_ap"])
            xs = sorted(by_x)
            ax.plot(xs, [np.mean(by_x[x]) for x in xs], color=colour, lw=2, marker="o", ms=3, label=method)
        per_iteration = next((r["samples_seen"] // r["iterations"] for r in rows if r["iterations"]), 30)
        for b in budgets:
            x = b * per_iteration
            ax.axvline(x, color="0.5", lw=1 if b == chosen else 0.6, ls="-" if b == chosen else ":")
            text = f"{b} it" + ("" if b != chosen else " (budget)" if decided else " (so far)")
            ax.annotate(text, (x, 1), xycoords=("data", "axes fraction"), fontsize=7, color="0.4",
                        ha="center", va="bottom")  # fmt: skip
        ax.set_xscale("log", base=2)
        ax.set_xlabel("training samples seen")
        ax.set_ylabel("validation AP")
        ax.set_title(f"{task}: mean over seeds (thin: each seed)", pad=14)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
