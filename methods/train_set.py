"""A set of trainings (methods x tasks x seeds) as independent, resumable jobs: ``harness train-set``.

Each job is one ordinary :func:`methods.training.train` of one method, task and seed on one thread,
into its own training state ``RUNS/<method>_<task>_s<seed>.pt`` (resumable, never committed), and
ends by exporting its checkpoint weights-only in float16 (its last iterate and the protocol's average,
:data:`methods.checkpoints.SCORED_WEIGHTS`) with its log (the summary ``harness
train`` prints) to where the seed layout puts it (:func:`export_path`): seed 0 into the checkpoint
folder itself, seed ``K`` into ``<folder>/seed<K>/``, each ``<method>_<task>.pt`` beside
``<method>_<task>.log``. A job whose export is there and was trained as asked is skipped, so a
second call after an interruption trains only what is missing and resumes every started run where
it stopped.

Jobs fan out like collection and runs (:class:`harness.parallel.OrderedRunner`): ``workers`` local
processes, one job and one thread each, or the jobs of a Ray cluster (``address``). Every job
exports as it finishes, so what is done survives whatever stops the rest.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.errors import HarnessError

RUNS = Path("runs/train_set")
"""Where the jobs' training states live (ignored by git)."""
LAYOUT_FIELDS = ("method", "task", "seed")
"""The fields an ``--export`` template may name (``{method}``, ``{task}``, ``{seed}``)."""


@dataclass(frozen=True)
class Job:
    """One training of the set."""

    method: str
    """Registry name of a learned method."""
    task: str
    """push or pull."""
    seed: int
    """Training seed (initialisation, split and batch order)."""

    @property
    def name(self) -> str:
        """``<method>_<task>_s<seed>``: the job's training state and progress line."""
        return f"{self.method}_{self.task}_s{self.seed}"


def jobs_of(methods: Sequence[str], tasks: Sequence[str], seeds: Sequence[int]) -> list[Job]:
    """Every (method, task, seed) in that order; HarnessError for a method that does not train."""
    from methods.registry import canonical_name, entry

    out = []
    for method in methods:
        name = canonical_name(method)
        if not entry(name).needs_training:
            raise HarnessError(f"--methods: '{name}' does not train (it needs no checkpoint); leave it out")
        for task in tasks:
            if task not in ("push", "pull"):
                raise HarnessError(f"--tasks: unknown task '{task}'; allowed: pull, push")
            out += [Job(name, task, int(seed)) for seed in seeds]
    if len(set(out)) != len(out):
        raise HarnessError("--methods, --tasks and --seeds name the same training twice")
    return out


def export_path(job: Job, export: str | Path) -> Path:
    """Where ``job``'s checkpoint goes: a template naming LAYOUT_FIELDS, or the seed layout of a folder.

    A folder ``D`` puts seed 0 at ``D/<method>_<task>.pt`` (the default checkpoints) and seed ``K`` at
    ``D/seed<K>/<method>_<task>.pt``; a template such as ``noise/{method}_{task}_s{seed}.pt`` is filled in.
    """
    text = str(export)
    if "{" in text:
        try:
            path = Path(text.format(**dataclasses.asdict(job)))
        except (KeyError, IndexError, ValueError) as exc:
            raise HarnessError(
                f"--export {text!r}: a template may name only {{method}}, {{task}} and {{seed}} ({exc})"
            ) from exc
        if path.suffix != ".pt":
            raise HarnessError(f"--export {text!r}: a template must end in .pt")
        return path
    folder = Path(text) if job.seed == 0 else Path(text) / f"seed{job.seed}"
    return folder / f"{job.method}_{job.task}.pt"


def _wanted_config(job: Job, profile: str, epochs: int | None, iterations: int | None) -> dict[str, Any]:
    from methods.training import PROFILES

    if profile not in PROFILES:
        from harness.errors import unknown

        raise HarnessError(unknown("profile", profile, PROFILES))
    tc = dataclasses.replace(PROFILES[profile], seed=job.seed)
    if epochs is not None:
        tc = dataclasses.replace(tc, epochs=int(epochs))
    if iterations is not None:
        tc = dataclasses.replace(tc, iterations_per_epoch=int(iterations))
    return tc.to_dict()


def exported(job: Job, target: Path, wanted: dict[str, Any]) -> bool:
    """Whether ``target`` holds ``job`` trained as ``wanted`` (False when absent); HarnessError when it
    holds another training, which a job never overwrites."""
    if not target.is_file():
        return False
    from methods.checkpoints import read_checkpoint

    ckpt = read_checkpoint(target)
    found = (ckpt.get("method"), ckpt.get("task"), ckpt.get("config", {}).get("train"))
    if found != (job.method, job.task, wanted):
        diff = {k: (found[2].get(k) if found[2] else None, v) for k, v in wanted.items()
                if not found[2] or found[2].get(k) != v}  # fmt: skip
        raise HarnessError(
            f"{target}: holds {found[0]} {found[1]} trained otherwise ({diff or 'another method or task'}, "
            "found vs asked); move it away or pass another --export"
        )
    return True


def train_job(
    jobs: tuple[Job, ...],
    data_root: str,
    runs: str,
    export: str,
    profile: str,
    epochs: int | None,
    iterations: int | None,
    threads: int,
    compile_mode: str,
    device: str,
    index: int,
) -> dict[str, Any]:
    """Train (or resume) job ``index`` on ``threads`` threads and export it; returns what it did."""
    import torch

    from methods.checkpoints import SCORED_WEIGHTS, export_weights
    from methods.curves import dataset_for
    from methods.training import train

    job = jobs[index]
    target = export_path(job, export)
    wanted = _wanted_config(job, profile, epochs, iterations)
    if exported(job, target, wanted):
        return {"job": job.name, "export": str(target), "state": "exported before"}
    torch.set_num_threads(threads)
    run = Path(runs) / f"{job.name}.pt"
    run.parent.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    summary = train(
        job.method,
        task=job.task,
        data_dirs=[dataset_for(job.method, job.task, data_root)],
        out=run,
        profile=profile,
        epochs=epochs,
        iterations=iterations,
        seed=job.seed,
        device=device,
        progress=False,
        compile_mode=compile_mode,
    )
    target.parent.mkdir(parents=True, exist_ok=True)
    # The last iterate and the protocol's average (methods.checkpoints.SCORED_WEIGHTS), not the others.
    export_weights(run, out=target, averages=tuple(w for w in (SCORED_WEIGHTS,) if w != "last"))
    from harness.io import write_atomic

    write_atomic(target.with_suffix(".log"), (json.dumps(summary, default=str) + "\n").encode())
    return {
        "job": job.name,
        "export": str(target),
        "state": "trained",
        "val_ap": summary.get("val_ap"),
        "seconds": round(time.perf_counter() - started, 1),
    }


def train_set(
    *,
    methods: Sequence[str],
    tasks: Sequence[str],
    seeds: Sequence[int],
    data_root: str | Path = "data/reference",
    export: str | Path = "checkpoints",
    runs: str | Path = RUNS,
    profile: str = "reference",
    epochs: int | None = None,
    iterations: int | None = None,
    workers: int = 2,
    address: str | None = None,
    threads: int = 1,
    compile_mode: str = "auto",
    device: str = "auto",
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Train every job of ``methods`` x ``tasks`` x ``seeds`` that is not exported yet (module docstring).

    Returns one record per job in job order: ``state`` is ``trained``, ``exported before`` or
    ``failed`` (with the error; the other jobs go on). HarnessError before anything trains when a
    dataset is missing, a name is unknown or an export holds another training.
    """
    from harness.parallel import OrderedRunner
    from methods.curves import dataset_for

    jobs = tuple(jobs_of(methods, tasks, seeds))
    if threads < 1:
        raise HarnessError(f"--threads must be at least 1, got {threads}")
    for job in jobs:
        data = dataset_for(job.method, job.task, data_root)
        if not (data / "manifest.json").is_file():
            raise HarnessError(
                f"{data}: no dataset for {job.method} {job.task} (no manifest.json); collect it first "
                "(make reference-data) or pass --data with the folder that holds the six datasets"
            )
        exported(job, export_path(job, export), _wanted_config(job, profile, epochs, iterations))
    targets = [export_path(job, export) for job in jobs]
    if len(set(targets)) != len(targets):
        raise HarnessError(f"--export {export}: two jobs would write one file; name {{seed}} in the template")
    args = (jobs, str(data_root), str(runs), str(export), profile, epochs, iterations, threads,
            compile_mode, device)  # fmt: skip
    runner = OrderedRunner(
        train_job, args, workers=min(workers, len(jobs)) or 1, address=address, cpus=threads
    )
    records = []
    try:
        for index, result, _failures in runner.results(list(range(len(jobs)))):
            if result is None:
                result = {"job": jobs[index].name, "state": "failed", "error": runner.errors.get(index)}
            records.append(result)
            if progress:
                print(json.dumps(result), flush=True)
    finally:
        runner.close()
    return records
