"""``python -m harness bench``: throughput of every stage, written to results/BENCHMARKS.md.

Numbers are measured, never asserted in tests. Each function returns plain data; ``run``
prints a markdown report with the command and the machine.
"""

from __future__ import annotations

import json
import platform
import statistics
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from harness import seeding


def machine() -> str:
    """A one-line description of this machine."""
    import os

    python = f"{platform.python_implementation()} {platform.python_version()}"
    return f"{platform.machine()} {os.cpu_count()} cores, {python}"


def _scenario(scenario):
    from harness.scenario import Scenario, load_scenario

    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def with_occluders(scenario_path: str, count: int):
    """The scenario with exactly ``count`` occluders per scene (benchmark variants)."""
    s = _scenario(scenario_path)
    return s.model_copy(update={"occluders": s.occluders.model_copy(update={"count": count})})


def bench_scenes(scenario_path, n: int) -> dict[str, Any]:
    """Median seconds to draw, build, settle and observe a scene, with the breakdown."""
    from harness.world.scene import scene_spec

    scenario = _scenario(scenario_path)
    rows = []
    for index in range(n):
        t0 = time.perf_counter()
        spec, world = scene_spec(scenario, index, keep_world=True)
        t_spec = time.perf_counter() - t0
        world.observe()
        t = world.timings
        rows.append(
            {
                "total": time.perf_counter() - t0,
                "spec": t_spec,
                "build": t.build,
                "settle": t.settle,
                "ray_cast": t.ray_cast,
                "sampling": t.sampling,
                "drafts": spec.draft + 1,
            }
        )
        world.close()
    return {k: statistics.median(r[k] for r in rows) for k in rows[0]} | {"scenes": n}


def bench_interactions(
    scenario_path, task: str, n: int, *, per_scene: int = 4, gripper: bool = False
) -> dict[str, Any]:
    """Run ``n`` random interactions over the scenario's scenes: success rate, reasons, timings."""
    from harness.interaction.points import attempt_at, draw_point
    from harness.interaction.primitives import Interactor
    from harness.world.scene import build_world, scene_spec

    scenario = _scenario(scenario_path)
    reasons: Counter = Counter()
    stages: dict[str, list[float]] = {"ik": [], "plan": [], "approach": [], "execute": [], "total": []}
    labels = 0
    done = 0
    index = 0
    while done < n:
        spec = scene_spec(scenario, index)
        world = build_world(spec, gripper=gripper)
        obs = world.observe()
        interactor = Interactor(world)
        for j in range(min(per_scene, n - done)):
            rng = seeding.rng(scenario.seed, f"bench/{task}", index, j)
            point = draw_point(obs, task, rng, handle_fraction=scenario.collection.handle_fraction)
            if point < 0:
                continue
            robot = None if gripper else spec.robots[j % len(spec.robots)]
            record = interactor.run(
                attempt_at(
                    obs,
                    point,
                    task=task,
                    robot=robot,
                    seed=seeding.int_seed(scenario.seed, f"bench/{task}/a", index, j),
                )
            )
            reasons[record.reason] += 1
            labels += record.label
            for key in stages:
                stages[key].append(record.timings.get(key, 0.0))
            done += 1
        world.close()
        index += 1
    return {
        "interactions": done,
        "scenes": index,
        "success_rate": labels / max(done, 1),
        "reasons": dict(reasons.most_common()),
        "median_seconds": {k: statistics.median(v) for k, v in stages.items()},
        "mean_seconds": {k: float(np.mean(v)) for k, v in stages.items()},
    }


def bench_collection(scenario_path: str, workers: int, limit: int, out: Path) -> dict[str, Any]:
    """Records per second of ``harness collect`` with ``workers`` workers (fresh directory)."""
    import shutil

    from harness.data.collect import collect

    if out.exists():
        shutil.rmtree(out)
    t0 = time.perf_counter()
    result = collect(scenario_path, task="push", out=out, workers=workers, limit=limit, progress=False)
    seconds = time.perf_counter() - t0
    records = result["counts"]["records"]
    return {
        "workers": workers,
        "records": records,
        "seconds": seconds,
        "records_per_second": records / seconds,
        "units": result["units_done"],
    }


def bench_run(scenario_path: str, out: Path) -> dict[str, Any]:
    """Wall time of ``harness run`` on a scenario with the methods that need no checkpoint."""
    import shutil

    from harness.evaluation.run import run

    if out.exists():
        shutil.rmtree(out)
    t0 = time.perf_counter()
    run(scenario_path, methods=["random", "rrt_ca"], out=out, progress=False)
    return {"scenario": scenario_path, "seconds": time.perf_counter() - t0}


def run(*, quick: bool = False) -> dict[str, Any]:
    """Every stage's figures (``quick`` shrinks the sample sizes for a smoke check)."""
    import tempfile

    n = 4 if quick else 20
    tmp = Path(tempfile.mkdtemp(prefix="envaware-bench-"))
    report: dict[str, Any] = {"machine": machine(), "quick": quick}
    report["scene_novel"] = bench_scenes("scenarios/novel.yaml", 3 if quick else 10)
    report["interaction"] = {
        f"{task}_{k}occ": bench_interactions(with_occluders("scenarios/train.yaml", k), task, n)
        for task in ("push", "pull")
        for k in (1, 5)
    }
    # Issue 4's acceptance figure: 200 random pushes over scenarios/train.yaml scenes.
    report["interaction"]["push_train_200"] = bench_interactions(
        "scenarios/train.yaml", "push", 8 if quick else 200
    )
    # Enough units that Ray's start-up (a few seconds per worker) is a small share of the time.
    report["collection"] = [
        bench_collection("scenarios/smoke.yaml", w, 4 if quick else 80, tmp / f"c{w}") for w in (1, 2)
    ]
    try:
        from methods import bench as method_bench

        report["methods"] = method_bench.run(
            iterations=1 if quick else 2,
            threads=(1,) if quick else (1, 2),
            methods=("w2a",) if quick else method_bench.LEARNED,
        )
    except ImportError as exc:
        report["methods"] = {"error": f"methods benchmark unavailable: {exc}"}
    report["run_smoke"] = bench_run("scenarios/smoke.yaml", tmp / "run")
    return report


INFLUENCE_CASES = (
    ("scenarios/train.yaml", 20, True),
    ("scenarios/test.yaml", 20, False),
    ("scenarios/novel.yaml", 20, False),
)
"""(scenario, scenes, positives) of the influence table; each scene labels INFLUENCE_POINTS points
per task. The positive pair's agreement is a property of the training data: train only."""
INFLUENCE_POINTS = 10
INFLUENCE_BEGIN, INFLUENCE_END = "<!-- influence:begin -->", "<!-- influence:end -->"


def bench_influence(*, workers: int = 2, quick: bool = False) -> list[dict[str, Any]]:
    """Occluder influence of train, test and novel, push and pull (``harness influence`` summaries)."""
    from harness.evaluation.influence import influence

    # A fixed folder (ignored by git), so an interrupted call resumes and the influence map can
    # be drawn from it: python -m harness.world.figures --influence runs/bench-influence/*
    out = Path("runs") / ("bench-influence-quick" if quick else "bench-influence")
    summaries = []
    for scenario, scenes, positives in INFLUENCE_CASES:
        for task in ("push", "pull"):
            summary = influence(
                scenario,
                task=task,
                scenes=2 if quick else scenes,
                points=3 if quick else INFLUENCE_POINTS,
                workers=workers,
                out=out / Path(scenario).stem,
                positives=positives,
                progress=False,
            )
            summary["file"] = scenario
            summaries.append(summary)
    return summaries


def influence_markdown(summaries: list[dict[str, Any]], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_influence` (between its begin/end markers)."""
    lines = [
        INFLUENCE_BEGIN,
        "## Occluder influence (Panda at R, oracle planner; every occluder removed and replayed)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        "| scenario | task | scenes | attempts | influence | success->failure | failure->success "
        "| success | free-space success | harness failures | positive-pair agreement | seconds |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        agree = s.get("positive_agreement") or {}
        lines.append(
            f"| {s['file']} (seed {s['seed']}) | {s['task']} | {s['scenes']} | {s['attempts']} | "
            f"{s['influence']} | {s['success_to_failure']} | {s['failure_to_success']} | {s['success']} | "
            f"{s['free_success']} | {s['harness_failures']} | "
            f"{(str(agree.get('agreement')) + ' (' + str(agree.get('attempts')) + ')') if agree else '-'} | "
            f"{s['seconds']} |"
        )
    lines += ["", "Reasons (with occluders) and influence by occluder count and category:", ""]
    for s in summaries:
        reasons = ", ".join(f"{k} {v}" for k, v in s["by_reason"].items())
        counts = ", ".join(
            f"{k}: {v['influence']} ({v['attempts']})" for k, v in s["by_occluder_count"].items()
        )
        cats = ", ".join(f"{k}: {v['influence']}" for k, v in s["by_category"].items())
        lines.append(f"- {s['scenario']} {s['task']}: {reasons}; by count {counts}; by category {cats}")
    lines += ["", INFLUENCE_END]
    return "\n".join(lines)


def splice_influence(text: str, section: str) -> str:
    """``text`` with its influence section replaced by ``section`` (appended when it has none)."""
    if INFLUENCE_BEGIN in text and INFLUENCE_END in text:
        head, rest = text.split(INFLUENCE_BEGIN, 1)
        _, tail = rest.split(INFLUENCE_END, 1)
        return head + section + tail
    return text.rstrip("\n") + "\n\n" + section + "\n"


def markdown(report: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md text of a report."""
    lines = [
        "# Benchmarks",
        "",
        f"Command: `{command}`  ",
        f"Machine: {report['machine']}  ",
        f"Generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by harness.bench.",
        "",
    ]
    s = report["scene_novel"]
    lines += [
        "## Scenes (scenarios/novel.yaml, median over scenes)",
        "",
        "| total | spec (draft+settle) | build | settle | ray cast | sampling | drafts |",
        "|---|---|---|---|---|---|---|",
        f"| {s['total']:.3f} s | {s['spec']:.3f} s | {s['build']:.3f} s | {s['settle']:.3f} s | "
        f"{s['ray_cast']:.3f} s | {s['sampling']:.3f} s | {s['drafts']:.1f} |",
        "",
    ]
    lines += [
        "## Interactions (scenarios/train.yaml scenes, Panda at R, oracle planner)",
        "",
        "| case | n | success | median total | mean total | mean ik | mean plan | mean approach "
        "| mean execute "
        "| reasons |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case, r in report["interaction"].items():
        m, med = r["mean_seconds"], r["median_seconds"]
        reasons = ", ".join(f"{k} {v}" for k, v in r["reasons"].items())
        lines.append(
            f"| {case} | {r['interactions']} | {100 * r['success_rate']:.0f}% | {med['total']:.3f} s | "
            f"{m['total']:.3f} s | {m['ik']:.3f} s | {m['plan']:.3f} s | {m['approach']:.3f} s | "
            f"{m['execute']:.3f} s | {reasons} |"
        )
    lines += [
        "",
        "## Collection (scenarios/smoke.yaml, push)",
        "",
        "| workers | records | seconds | records/s |",
        "|---|---|---|---|",
    ]
    for c in report["collection"]:
        lines.append(
            f"| {c['workers']} | {c['records']} | {c['seconds']:.1f} | {c['records_per_second']:.2f} |"
        )
    if len(report["collection"]) == 2 and report["collection"][0]["records_per_second"]:
        speedup = (
            report["collection"][1]["records_per_second"] / report["collection"][0]["records_per_second"]
        )
        lines.append(f"\nSpeed-up with 2 workers: {speedup:.2f}x (includes Ray start-up).")
    lines += [
        "",
        "## Methods",
        "",
        "```",
        json.dumps(report["methods"], indent=1, default=str),
        "```",
        "",
        "## Harness run",
        "",
        f"`{report['run_smoke']['scenario']}` with random and rrt_ca: {report['run_smoke']['seconds']:.1f} s",
        "",
    ]
    return "\n".join(lines)
