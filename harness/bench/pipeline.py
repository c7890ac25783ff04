"""``harness bench --only pipeline``: where a frozen scene's time goes, and the reference pipeline in hours.

Measured in one call, so every rate shares the machine's load (the load average is printed
with them): a harness run of ``scenes`` scenes of scenarios/novel.yaml (world 3) with all nine
methods on one worker gives each stage's seconds per scene and task (draft and settle, world
build and observation, each labelled attempt with and without the occluders, each method's
scoring, dense scoring, proposals and every SMA rollout); training samples per second per learned
method come from :func:`harness.bench.training.training_speed` (one thread, the paper's batch,
10 000-point clouds); the reference datasets' hours are read from their committed shards (`harness
reference-data --status`: hours spent, and hours left estimated from each dataset's yields).

The pipeline table multiplies these by the paper's quotas and the set sizes: the six datasets,
the learning curves (three methods x two tasks x two seeds, each to the largest budget; their
seed-0 snapshots are six of the checkpoints), the other eight checkpoints at the reference budget
(``results/reference/learning_curves`` once its curves are decided, else the largest budget they
measure), the 14 at the paper's schedule (for comparison),
freezing (labelling; a set beyond 250 scenes gets free-space labels on its first 250 only) and
running (scoring and SMA) a 250- and a 720-scene set, on 2 cores and
on a Ray cluster of N such machines. The cluster figure assumes every machine keeps the
per-worker rate measured here (units are independent scenes; Ray's scheduling was measured at
2.05x for 2 workers, results/BENCHMARKS.md "Collection"): an extrapolation, said so in the table.
"""

from __future__ import annotations

import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from harness.bench import markers
from methods.curves import BUDGET, DOUBLINGS, REFERENCE_METHODS, REFERENCE_SEEDS, REFERENCE_TASKS, STEP

SCENARIO = "scenarios/novel.yaml"
"""The scenario whose scenes are timed (world 3, test-like multi-occluder scenes; nothing is tuned on
the timings)."""
SET_SIZES = (250, 720)
"""Frozen-set sizes of the table (scenes)."""
FREE_SPACE_SCENES = 250
"""Scenes of a larger set that get free-space labels (``harness freeze --free-space-scenes``): a set
grows from its first 250 scenes, whose occluder influence it keeps, at a third of the cost."""
CLUSTER_MACHINES = (1, 4, 16)
"""Ray cluster sizes of the table (machines of 2 workers each)."""
CURVES = BUDGET
"""The learning curves' budget (``harness curves``; :data:`methods.curves.BUDGET`)."""
PROVISIONAL_BUDGET = STEP * 2 ** (DOUBLINGS - 1)
"""The curves' largest budget (:data:`methods.curves.DOUBLINGS`): every curve run trains this far, and
the reference budget is assumed to be it while the curves are undecided."""
PAPER_ITERATIONS = {"push": 16_000, "pull": 45_000}
"""The paper's schedule (100 balanced epochs) on the reference quotas (methods.training.PROFILES)."""
BATCH = 30
"""Samples per training batch (10 triplets)."""
WORKERS = 2


def time_split(out: Path, scenes: int) -> dict[str, Any]:
    """Seconds per scene and task of each stage, from a fresh 1-worker run of ``scenes`` novel scenes."""
    from harness.evaluation.layout import scene_cache
    from harness.evaluation.run import run

    scenario = out / "novel_timed.yaml"
    scenario.write_text(f"include: {Path(SCENARIO).resolve()}\nname: novel_timed\nscenes: {scenes}\n")
    t0 = time.perf_counter()
    run(str(scenario), out=out / "run", workers=1, progress=False, replays=0, gallery=0)
    wall = time.perf_counter() - t0
    rows = []
    for task in ("push", "pull"):
        for index in range(scenes):
            path = scene_cache(out / "run", task, index)
            if path.is_file():
                rows.append(json.loads(path.read_text()))
    stages: dict[str, list[float]] = {}
    attempts = {"with": [0.0, 0], "without": [0.0, 0]}
    methods: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        if r.get("failed"):
            continue
        t = r.get("timings", {})
        for key in ("spec_s", "world_s"):
            stages.setdefault(key, []).append(t.get(key, 0.0))
        attempts["with"][0] += t.get("attempts_s", 0.0)
        attempts["with"][1] += t.get("attempts", 0)
        attempts["without"][0] += t.get("free_s", 0.0)
        attempts["without"][1] += t.get("free_attempts", 0)
        stages.setdefault("label_s", []).append(t.get("attempts_s", 0.0) + t.get("free_s", 0.0))
        for name, entry in r.get("methods", {}).items():
            split = entry.get("timings")
            if not split:
                continue
            m = methods.setdefault(name, {"score_s": [], "dense_s": [], "propose_s": [], "rollout_s": []})
            for key in ("score_s", "dense_s", "propose_s"):
                m[key].append(split.get(key, 0.0))
            m["rollout_s"].extend(split.get("rollouts_s", []))
            m.setdefault("total_s", []).append(entry.get("seconds", 0.0))
    n = max(1, len(stages.get("spec_s", [])))
    return {
        "scenes": scenes,
        "scene_tasks": n,
        "wall_s": round(wall, 1),
        "per_scene_task": {k: round(sum(v) / n, 3) for k, v in stages.items()},
        "attempt_s": {
            k: {"mean": round(s / c, 3) if c else None, "per_scene_task": round(c / n, 1)}
            for k, (s, c) in attempts.items()
        },
        "methods": {
            name: {
                "score_s": round(statistics.fmean(m["score_s"]), 3) if m["score_s"] else 0.0,
                "dense_s": round(statistics.fmean(m["dense_s"]), 3) if m["dense_s"] else 0.0,
                "propose_s": round(statistics.fmean(m["propose_s"]), 3) if m["propose_s"] else 0.0,
                "rollout_mean_s": round(statistics.fmean(m["rollout_s"]), 3) if m["rollout_s"] else 0.0,
                "rollouts_per_scene_task": round(len(m["rollout_s"]) / n, 1),
                "total_s": round(sum(m.get("total_s", [])) / n, 3),
            }
            for name, m in methods.items()
        },
    }


def training_data(n: int = 10_000):
    """The synthetic data :func:`training_rates` times: batches laid out as a reference batch is.

    As many scenes as :func:`harness.bench.training.synthetic_training_data` makes by default (40): a
    batch of 10 triplets then draws 10 distinct scenes, so the backbone runs on the 20 clouds a
    reference batch has (anchor and negative share one, the positive has its own). Eight scenes gave
    14 clouds a batch and a rate 1.8x that of a batch of the reference data.
    """
    from harness.bench import training as method_bench

    return method_bench.synthetic_training_data(n=n)


def training_rates(compiled: bool, iterations: int = 3) -> dict[str, float]:
    """Training samples per second of each learned method at one thread (:func:`training_data`),
    ``compiled`` as a reference run trains: through ``torch.compile`` where a compiler is found."""
    from harness.bench import training as method_bench

    data = training_data()
    return {
        name: round(
            method_bench.training_speed(name, data, threads=1, iterations=iterations, compiled=compiled), 2
        )
        for name in method_bench.LEARNED
    }


def reference_budget() -> dict[str, Any]:
    """The reference training budget: the learning curves' when decided, else the provisional one."""
    if CURVES.is_file():
        curves = json.loads(CURVES.read_text())
        if curves.get("decided") and curves.get("reference_grid") and curves.get("budget_iterations"):
            return {"iterations": int(curves["budget_iterations"]), "source": str(CURVES)}
    return {
        "iterations": PROVISIONAL_BUDGET,
        "source": f"provisional: the largest budget the learning curves measure ({CURVES} not decided)",
    }


def pipeline(split: dict[str, Any], rates: dict[str, float], data: list[dict[str, Any]]) -> dict[str, Any]:
    """Hours of every stage on 2 workers, from the measured split, rates and dataset status."""
    per = split["per_scene_task"]
    freeze_s = per.get("spec_s", 0.0) + per.get("world_s", 0.0) + per.get("label_s", 0.0)
    free = split["attempt_s"]["without"]
    lean_s = freeze_s - (free["mean"] or 0.0) * free["per_scene_task"]  # no free-space labels
    run_s = per.get("world_s", 0.0) + sum(m["total_s"] for m in split["methods"].values())
    budget = reference_budget()
    checkpoints = [(m, t) for m in rates for t in ("push", "pull")]
    curves = [m for m in rates if m in REFERENCE_METHODS]
    others = [(m, t) for m, t in checkpoints if m not in curves]

    def train_hours(iterations_of, runs=checkpoints) -> float:
        # Two trainings at a time, one thread each, on the two cores.
        return sum(iterations_of(t) * BATCH / rates[m] for m, t in runs) / 3600 / WORKERS

    rows = [
        {
            "stage": f"data: {d['name']}",
            "work": f"{d['counts']['successes']}/{d['quotas']['successes']} + "
            f"{d['counts']['failures']}/{d['quotas']['failures']}",
            "hours": round(d["wall_hours"] + (d["hours_left"] or 0.0), 1),
            "basis": f"{d['wall_hours']:.1f} h spent, {_or_unknown(d['hours_left'])} h left "
            f"({d['estimate_from']})",
        }
        for d in data
    ]
    rows.append(
        {
            "stage": "training: learning curves",
            "work": f"{', '.join(curves)} x {', '.join(REFERENCE_TASKS)} x {REFERENCE_SEEDS} seeds, "
            f"{PROVISIONAL_BUDGET} iterations x 30 samples each",
            "hours": round(
                REFERENCE_SEEDS
                * train_hours(
                    lambda t: PROVISIONAL_BUDGET, [(m, t) for m in curves for t in REFERENCE_TASKS]
                ),
                1,
            ),
            "basis": "every curve run trains to the largest budget; its seed-0 snapshots at the budget are "
            f"{2 * len(curves)} of the {len(checkpoints)} checkpoints",
        }
    )
    rows.append(
        {
            "stage": f"training: the other {len(others)} checkpoints, reference budget",
            "work": f"{budget['iterations']} iterations x 30 samples each",
            "hours": round(train_hours(lambda t: budget["iterations"], others), 1),
            "basis": budget["source"],
        }
    )
    rows.append(
        {
            "stage": "training: 14 checkpoints, paper schedule",
            "work": f"push {PAPER_ITERATIONS['push']}, pull {PAPER_ITERATIONS['pull']} iterations",
            "hours": round(train_hours(lambda t: PAPER_ITERATIONS[t]), 1),
            "basis": "100 balanced epochs (methods.training.PROFILES['paper'])",
        }
    )
    for scenes in SET_SIZES:
        full = min(scenes, FREE_SPACE_SCENES)
        basis = f"{freeze_s:.1f} s per scene and task (draft, settle, labels with and without occluders)"
        if scenes > full:
            basis += (
                f"; the {scenes - full} beyond the first {full} without free-space labels "
                f"(`--free-space-scenes {full}`): {lean_s:.1f} s"
            )
        rows.append(
            {
                "stage": f"freeze a {scenes}-scene set",
                "work": f"{scenes} scenes x 2 tasks",
                "hours": round((full * freeze_s + (scenes - full) * lean_s) * 2 / 3600 / WORKERS, 1),
                "basis": basis,
            }
        )
        rows.append(
            {
                "stage": f"run the nine methods on the {scenes}-scene set",
                "work": f"{scenes} scenes x 2 tasks",
                "hours": round(scenes * 2 * run_s / 3600 / WORKERS, 1),
                "basis": f"{run_s:.1f} s per scene and task (world, scoring, dense scoring, SMA rollouts)",
            }
        )
    total = sum(r["hours"] * _reference_count(r["stage"]) for r in rows)
    return {"rows": rows, "total_hours_2_cores": round(total, 1), "budget": budget}


def _reference_count(stage: str) -> int:
    """How often the reference results take a stage: each dataset, the curves and the other checkpoints once,
    freezing and running a 720-scene set twice (test and novel), the rest not at all."""
    if (
        stage.startswith("data:")
        or stage == "training: learning curves"
        or stage.endswith("reference budget")
    ):
        return 1
    return 2 if "720-scene" in stage else 0


def _or_unknown(value) -> str:
    return "?" if value is None else str(value)


def bench_pipeline(scenes: int = 2) -> dict[str, Any]:
    """Measure the split and the rates in one call and compute the table."""
    import torch

    from harness.data import reference
    from harness.provenance import machine
    from methods.training import compiler_found

    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="envaware-pipeline-") as tmp:
        split = time_split(Path(tmp), scenes)
    compiled = compiler_found(torch.device("cpu"))
    rates = training_rates(compiled)
    data = [reference.status(entry) for entry in reference.REFERENCE]
    return {
        "machine": machine(),
        "load_average": [round(x, 2) for x in (*load_before, *os.getloadavg())],
        "niceness": os.nice(0),
        "split": split,
        "training_samples_per_second": rates,
        "training_compiled": compiled,
        "pipeline": pipeline(split, rates, data),
    }


def pipeline_markdown(r: dict[str, Any], command: str) -> str:
    """The pipeline section of BENCHMARKS.md (between its markers, so a full ``bench`` keeps it)."""
    begin, end = markers("pipeline")
    s = r["split"]
    per = s["per_scene_task"]
    la = r["load_average"]
    lines = [
        begin,
        "## Where a frozen scene's time goes, and the reference pipeline in hours (world 3)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {r['machine']}; load average {la[0]:.2f} before, {la[3]:.2f} after (1 min)"
        + (
            f", measured at niceness {r['niceness']} (the load's own niceness decides its share)"
            if "niceness" in r
            else ""
        )
        + f"; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        f"A fresh harness run of {s['scenes']} scenes of {SCENARIO} (push and pull, all nine methods, one "
        f"worker, {s['wall_s']:.0f} s): seconds per scene and task, mean of {s['scene_tasks']}.",
        "",
        "| stage | seconds |",
        "|---|---|",
        f"| draft and settle the scene | {per.get('spec_s', 0):.2f} |",
        f"| build the world and observe | {per.get('world_s', 0):.2f} |",
    ]
    for key, label in (("with", "with the occluders"), ("without", "without them (free space)")):
        a = s["attempt_s"][key]
        if a["mean"] is not None:
            lines.append(
                f"| labelled attempts {label}: {a['per_scene_task']} of {a['mean']:.3f} s | "
                f"{a['mean'] * a['per_scene_task']:.2f} |"
            )
    lines += ["", "| method | scoring the labelled points | dense scoring | proposals | SMA rollouts | all |",
              "|---|---|---|---|---|---|"]  # fmt: skip
    for name, m in s["methods"].items():
        lines.append(
            f"| {name} | {m['score_s']:.2f} | {m['dense_s']:.2f} | {m['propose_s']:.2f} | "
            f"{m['rollouts_per_scene_task']} of {m['rollout_mean_s']:.3f} s | {m['total_s']:.2f} |"
        )
    rates = ", ".join(f"{k} {v}" for k, v in r["training_samples_per_second"].items())
    p = r["pipeline"]
    lines += [
        "",
        "Training samples per second (one thread, synthetic 10 000-point clouds, the paper's batch on 20 "
        "clouds as a reference batch, "
        f"{'through torch.compile' if r.get('training_compiled') else 'eager'}): {rates}.",
        "",
        "| stage | work | hours on 2 cores | "
        + " | ".join(f"{n} machines" for n in CLUSTER_MACHINES[1:])
        + " | basis |",
        "|---|---|---|" + "---|" * (len(CLUSTER_MACHINES) - 1) + "---|",
    ]
    for row in p["rows"]:
        cluster = " | ".join(f"{row['hours'] / n:.1f}" for n in CLUSTER_MACHINES[1:])
        lines.append(f"| {row['stage']} | {row['work']} | {row['hours']:.1f} | {cluster} | {row['basis']} |")
    total = p["total_hours_2_cores"]
    cluster = " | ".join(f"**{total / n:.1f}**" for n in CLUSTER_MACHINES[1:])
    lines += [
        f"| **reference results** | the six datasets, the learning curves, the other checkpoints at the "
        f"reference budget, freezing and running two 720-scene sets (test and novel) | **{total:.1f}** | "
        f"{cluster} | |",
        "",
        "The reference row counts each 720-scene stage twice (test and novel). A cluster of N machines "
        "divides each stage by N at the per-worker rate measured here (independent scenes; not measured "
        "beyond one machine).",
        "",
        end,
    ]
    return "\n".join(lines)
