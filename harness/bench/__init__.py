"""``python -m harness bench``: throughput of every stage, written to results/BENCHMARKS.md.

Numbers are measured, never asserted in tests. Each function returns plain data; ``run``
prints a markdown report with the command and the machine. The package holds the driver of the
full benchmark and the helpers its sections share (this module), and one module per section that
``harness bench --only NAME`` makes on its own and splices into the file between its markers:

- :mod:`harness.bench.influence`: occluder influence of train, test and novel (``--only influence``);
- :mod:`harness.bench.agreement`: two label files of the fixed attempt list compared (``--only agreement``);
- :mod:`harness.bench.assets`: an outside mesh folder, first use, cache and ``assets prepare``
  (``--only assets``);
- :mod:`harness.bench.outside`: an outside occluder folder written from the novel shapes, against
  their own influence (``--only outside``);
- :mod:`harness.bench.world`: the settling rule (``--only settle``) and another commit's world
  against this checkout's (``--only world``);
- :mod:`harness.bench.pipeline`: where a frozen scene's time goes, and the reference pipeline in
  hours (``--only pipeline``);
- :mod:`harness.bench.dense`: dense scoring by another commit's code and by this checkout
  (``--only dense``);
- :mod:`harness.bench.training`: the learned methods' speed (training step eager and compiled,
  dense scoring, cached grouping against a naive one; ``--only training`` and the full report's
  Methods section).

Shared here: :func:`markers`, :func:`splice` and :func:`kept_sections` (a section between its
markers), and :func:`run_probe` and :func:`archive` (code of another commit, measured in a fresh
process in its own tree).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from harness import seeding
from harness.provenance import ROOT, machine


def _scenario(scenario):
    from harness.scenario import Scenario, load_scenario

    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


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
    from harness.errors import HarnessError
    from harness.interaction.points import DistinctPoints, attempt_at
    from harness.interaction.primitives import Interactor
    from harness.world.scene import build_world, scene_spec

    scenario = _scenario(scenario_path)
    reasons: Counter = Counter()
    stages: dict[str, list[float]] = {"ik": [], "plan": [], "approach": [], "execute": [], "total": []}
    labels = 0
    done = 0
    index = 0
    skipped = 0
    while done < n:
        try:
            spec = scene_spec(scenario, index)
        except HarnessError:  # no room for that many occluders in this scene: the next one
            index += 1
            skipped += 1
            if skipped > 500:
                raise
            continue
        world = build_world(spec, gripper=gripper)
        obs = world.observe()
        interactor = Interactor(world)
        drawer = DistinctPoints(obs, task, handle_fraction=scenario.collection.handle_fraction)
        for j in range(min(per_scene, n - done)):
            rng = seeding.rng(scenario.seed, f"bench/{task}", index, j)
            point = drawer.draw(rng)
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
        "scenes": index - skipped,
        "scenes_skipped": skipped,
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
        f"{task}_{k}occ": bench_interactions(_scenario("scenarios/train.yaml").with_occluders(k), task, n)
        for task in ("push", "pull")
        for k in (1, 5)
    }
    # Issue 4's acceptance figure: 200 random pushes over scenarios/train.yaml scenes.
    report["interaction"]["push_train_200"] = bench_interactions(
        "scenarios/train.yaml", "push", 8 if quick else 200
    )
    # 200 units (scenes of one anchor each): Ray's start-up (a few seconds per worker) is then a
    # small share of the time, and the worker count, not the start-up, is what is measured.
    units = 4 if quick else 200
    long_smoke = tmp / "smoke_long.yaml"
    long_smoke.write_text(
        f"include: {Path('scenarios/smoke.yaml').resolve()}\nname: smoke_long\n"
        f"collection:\n  scenes: {units}\n  anchors_per_scene: 1\n"
    )
    report["collection"] = [bench_collection(str(long_smoke), w, units, tmp / f"c{w}") for w in (1, 2)]
    report["collection_units"] = units
    try:
        from harness.bench import training as method_bench

        report["methods"] = method_bench.run(
            iterations=1 if quick else 2,
            threads=(1,) if quick else (1, 2),
            methods=("w2a",) if quick else method_bench.LEARNED,
        )
    except ImportError as exc:
        report["methods"] = {"error": f"methods benchmark unavailable: {exc}"}
    report["run_smoke"] = bench_run("scenarios/smoke.yaml", tmp / "run")
    return report


def markers(name: str) -> tuple[str, str]:
    """The begin and end markers of section ``name`` in BENCHMARKS.md."""
    return f"<!-- {name}:begin -->", f"<!-- {name}:end -->"


def section_head(name: str, title: str, command: str) -> list[str]:
    """The first lines of section ``name``: its begin marker, ``## title``, the command and the machine."""
    from harness.provenance import machine

    return [
        markers(name)[0],
        f"## {title}",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
    ]


def splice(text: str, name: str, section: str) -> str:
    """``text`` with its section ``name`` replaced by ``section`` (appended when it has none)."""
    begin, end = markers(name)
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        return head + section + tail
    return text.rstrip("\n") + "\n\n" + section + "\n"


def kept_sections(old: str, new: str) -> str:
    """``new`` with every ``--only`` section of ``old`` (any between markers) carried over: they are made
    separately, and the full benchmark does not remake them."""
    import re

    for name in re.findall(r"<!-- ([a-z_]+):begin -->", old):
        begin, end = markers(name)
        if begin in old and end in old:
            kept = old.split(begin, 1)[1].split(end, 1)[0]
            new = splice(new, name, begin + kept + end)
    return new


def run_probe(tree: Path, script: str, args: list[str], env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``script`` (``python -c``) in ``tree`` with that tree's code first on the path; its last
    stdout line, parsed as JSON. ``env`` adds to (or overrides) this process's environment."""
    import os

    proc = subprocess.run(
        [sys.executable, "-c", script, *args],
        cwd=tree,
        env={**os.environ, "PYTHONPATH": str(tree), **(env or {})},
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"probe {args} in {tree} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def archive(base: str, into: Path) -> Path:
    """The files of commit ``base`` of this repository, extracted under ``into`` (``git archive``)."""
    into.mkdir(parents=True, exist_ok=True)
    tar = subprocess.run(["git", "archive", base], cwd=ROOT, capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar.stdout, check=True)
    return into


def markdown(report: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md text of a report."""
    from harness.bench.training import methods_markdown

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
        f"## Collection (scenarios/smoke.yaml with {report.get('collection_units', '?')} scenes of one "
        "anchor each, push)",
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
        per_worker = ", ".join(
            f"{c['workers']} worker{'s' if c['workers'] > 1 else ''}: "
            f"{c['records_per_second'] / c['workers']:.2f} records/s per worker"
            for c in report["collection"]
        )
        lines.append(f"\nSpeed-up with 2 workers: {speedup:.2f}x (includes Ray start-up); {per_worker}.")
    lines += [
        "",
        *methods_markdown(report["methods"]),
        "## Harness run",
        "",
        f"`{report['run_smoke']['scenario']}` with random and rrt_ca: {report['run_smoke']['seconds']:.1f} s",
        "",
    ]
    return "\n".join(lines)
