"""``python -m harness bench``: throughput of every stage, written to results/BENCHMARKS.md.

Numbers are measured, never asserted in tests. Each function returns plain data; ``run``
prints a markdown report with the command and the machine.
"""

from __future__ import annotations

import json
import statistics
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from harness import seeding
from harness.provenance import machine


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


def markers(name: str) -> tuple[str, str]:
    """The begin and end markers of section ``name`` in BENCHMARKS.md."""
    return f"<!-- {name}:begin -->", f"<!-- {name}:end -->"


INFLUENCE_BEGIN, INFLUENCE_END = markers("influence")
TRAINING_BEGIN, TRAINING_END = markers("training")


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
    lines += [
        "",
        "By target kind (influence, attempts), occluder count (influence, attempts; scenes per count), "
        "visible share of the movable surface, handle shortfall (attempts whose scene had fewer distinct "
        "handle points than its quota), reasons (with occluders) and influence by category:",
        "",
    ]
    for s in summaries:
        reasons = ", ".join(f"{k} {v}" for k, v in s["by_reason"].items())
        counts = ", ".join(
            f"{k}: {v['influence']} ({v['attempts']})" for k, v in s["by_occluder_count"].items()
        )
        targets = ", ".join(f"{k}: {v['influence']} ({v['attempts']})" for k, v in s["by_target"].items())
        per_count = ", ".join(f"{k}: {v}" for k, v in s.get("scenes_by_occluder_count", {}).items())
        cats = ", ".join(f"{k}: {v['influence']}" for k, v in s["by_category"].items())
        lines.append(
            f"- {s['scenario']} {s['task']}: by target {targets}; by count {counts}; scenes per count "
            f"{per_count}; visible share {s.get('visible_share')}; handle shortfall "
            f"{s.get('handle_shortfall', 0)}; {reasons}; by category {cats}"
        )
    lines += ["", INFLUENCE_END]
    return "\n".join(lines)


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


def _copy_sources(src: Path, dst: Path, shapes: int | None) -> int:
    """Copy the first ``shapes`` shapes of a mesh folder (a URDF with its folder, or a mesh file)."""
    import shutil

    from harness.assets.occluders import mesh_directory_files

    files = mesh_directory_files(src)[:shapes]
    for f in files:
        rel = f.relative_to(src)
        if f.suffix.lower() == ".urdf":
            shutil.copytree(f.parent, dst / rel.parent, dirs_exist_ok=True)
        else:
            (dst / rel.parent).mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, dst / rel)
    return len(files)


_SCENE_TIMER = """
import json, sys, time
t0 = time.perf_counter()
from harness.assets import library
from harness.scenario import load_scenario
from harness.world.scene import scene_spec
spent = [0.0]
def timed(fn):
    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - t
    return wrapper
library.occluder_shape = timed(library.occluder_shape)
library.occluder_candidates = timed(library.occluder_candidates)
scenario = load_scenario(sys.argv[1])
t1 = time.perf_counter()
spec, world = scene_spec(scenario, 0, keep_world=True)
world.observe()
print(json.dumps({"imports_s": t1 - t0, "scene_s": time.perf_counter() - t1, "assets_s": spent[0],
                  "drafts": spec.draft + 1, "settle_steps": world.timings.settle_steps}))
"""


def _timed_scene(scenario: Path | str, cache: Path) -> dict[str, float]:
    """Scene 0 of ``scenario`` in a fresh process: seconds in all, in the occluder library, drafts."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "ENVAWARE_CACHE": str(cache)}
    out = subprocess.run(
        [sys.executable, "-c", _SCENE_TIMER, str(scenario)], env=env, capture_output=True, text=True
    )
    if out.returncode != 0:
        raise RuntimeError(f"scene 0 of {scenario} failed: {out.stderr[-1000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_assets(folder: str, *, shapes: int = 60, workers: int = 2) -> dict[str, Any]:
    """An outside mesh folder: scene 0 on first use and from the cache, and ``assets prepare``.

    Scene 0 of novel.yaml with its occluders from the folder's first ``shapes`` shapes is built by
    ``harness scene`` in a fresh process three times: with an empty decomposition cache, again
    with the cache it left, and with the procedural occluders (the baseline); each time includes
    the process start-up. Then ``assets prepare`` decomposes the subset and the whole folder,
    each into an empty cache, on ``workers`` workers.
    """
    import os
    import shutil
    import tempfile

    from harness.assets.prepare import prepare

    src = Path(folder)
    tmp = Path(tempfile.mkdtemp(prefix="envaware-assets-"))
    try:
        subset = tmp / "folder"
        copied = _copy_sources(src, subset, shapes)
        scenario = tmp / "outside.yaml"
        scenario.write_text(
            f"include: {Path('scenarios/novel.yaml').resolve()}\nname: outside_folder\n"
            f"occluders:\n  source: {{directory: {subset}}}\n"
        )
        out: dict[str, Any] = {"folder": str(src), "shapes": copied, "workers": workers}
        out["scene_first_use"] = _timed_scene(scenario, tmp / "cache_scene")
        out["scene_cached"] = _timed_scene(scenario, tmp / "cache_scene")
        out["scene_procedural"] = _timed_scene("scenarios/novel.yaml", tmp / "cache_procedural")
        previous = os.environ.get("ENVAWARE_CACHE")
        try:
            os.environ["ENVAWARE_CACHE"] = str(tmp / "cache_prepare")
            out["prepare_subset"] = prepare(subset, workers=workers, progress=False)
            os.environ["ENVAWARE_CACHE"] = str(tmp / "cache_prepare_all")
            out["prepare_all"] = prepare(src, workers=workers, progress=False)
        finally:
            if previous is None:
                os.environ.pop("ENVAWARE_CACHE", None)
            else:
                os.environ["ENVAWARE_CACHE"] = previous
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def assets_markdown(r: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_assets`."""
    begin, end = markers("assets")
    lines = [
        begin,
        "## An outside occluder folder (scene 0 on first use, from the cache, and `assets prepare`)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        f"Scene 0 of scenarios/novel.yaml with its occluders from the first {r['shapes']} shapes of the "
        "folder, drawn, settled and observed in a fresh process; *occluder library* is the time spent "
        "indexing the folder and loading (decomposing) the drawn shapes, the rest is the scene itself "
        "(drafts that do not come to rest are settled again).",
        "",
        "| scene 0 | seconds (after imports) | occluder library | drafts | settle steps (kept draft) |",
        "|---|---|---|---|---|",
        *[
            f"| {name} | {t['scene_s']:.1f} | {t['assets_s']:.1f} | {t['drafts']} | {t['settle_steps']} |"
            for name, t in (
                ("outside folder, first use (empty cache)", r["scene_first_use"]),
                ("outside folder, from the cache", r["scene_cached"]),
                ("procedural occluders (the same scenario)", r["scene_procedural"]),
            )
        ],
        "",
        "| `assets prepare` (empty cache) | shapes | seconds | shapes/s | decomposed | convex as given "
        "| failed | unusable files |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, p in (("first shapes", r["prepare_subset"]), ("whole folder", r["prepare_all"])):
        c = p["counts"]
        rate = p["shapes"] / p["seconds"] if p["seconds"] else float("nan")
        lines.append(
            f"| {name}, {r['workers']} workers | {p['shapes']} | {p['seconds']:.1f} | {rate:.1f} | "
            f"{c['decomposed']} | {c['convex']} | {c['failed']} | {len(p['unusable_files'])} |"
        )
    return "\n".join([*lines, "", end])


AGREEMENT_BEGIN, AGREEMENT_END = markers("agreement")


def agreement_markdown(
    before: dict[str, Any], after: dict[str, Any], command: str, *, side_by_side: bool = False
) -> str:
    """The BENCHMARKS.md section comparing two label files of the fixed attempt list (labels, time).

    ``side_by_side``: the two files were labelled at the same time on this machine (``--after``),
    so their seconds saw the same load.
    """
    from harness.interaction.agreement import compare

    c = compare(before, after)
    lines = [
        AGREEMENT_BEGIN,
        "## Interactions before and after a change of the interaction code (the same fixed attempts, labels "
        "compared)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.  ",
        f"Before: code {before.get('code', '?')}; after: code {after.get('code', '?')}; "
        f"{before.get('workers', '?')} and {after.get('workers', '?')} workers, one attempt at a time "
        "per worker, so the seconds are per core."
        + (
            " Both lists were labelled at the same time, side by side, so their seconds saw the same "
            "load (compare ratios, not seconds, with other sections)."
            if side_by_side
            else ""
        ),
        "",
        f"Labels: {c['attempts']} attempts, agreement {c['label_agreement']:.4f} "
        f"({len(c['label_differences'])} differ); reasons: agreement {c['reason_agreement']:.4f} "
        f"({len(c['reason_differences'])} differ).",
        "",
        "| case | attempts | mean s before | mean s after | after / before | PhysX alone before | after "
        "(the floor) | the rest before | after | mean physics steps before | after |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    key = lambda r: (r["case"], r["scene"], r["j"])  # noqa: E731
    old = {key(r): r for r in before["rows"]}
    new = {key(r): r for r in after["rows"]}
    cases = sorted({k[0] for k in old} & {k[0] for k in new}, key=lambda x: (x.split("_")[1], x))
    for case in [*cases, "all"]:
        ks = [k for k in old if k in new and (case == "all" or k[0] == case)]
        if not ks:
            continue
        sb = statistics.fmean(old[k]["seconds"] for k in ks)
        sa = statistics.fmean(new[k]["seconds"] for k in ks)
        stb = statistics.fmean(old[k]["sim_steps"] for k in ks)
        sta = statistics.fmean(new[k]["sim_steps"] for k in ks)
        floors = []
        for rows in (old, new):
            values = [rows[k].get("physics_seconds") for k in ks]
            floors.append(statistics.fmean(values) if all(v is not None for v in values) else None)
        shown = [("-" if f is None else f"{f:.3f}") for f in floors]
        rest = [("-" if f is None else f"{total - f:.3f}") for f, total in zip(floors, (sb, sa), strict=True)]
        lines.append(
            f"| {case} | {len(ks)} | {sb:.3f} | {sa:.3f} | {sa / sb:.2f} | {shown[0]} | {shown[1]} "
            f"| {rest[0]} | {rest[1]} | {stb:.0f} | {sta:.0f} |"
        )
    lines += [
        "",
        "*PhysX alone* is the time inside the physics steps of the attempt (the protocol's 500 Hz and 20 "
        "solver iterations, about a thousand steps an attempt). Without changing what is simulated, no "
        "attempt is cheaper than that: going lower takes fewer steps or fewer contact points (coarser "
        "occluder pieces, a faster approach, PCM or sleeping), which can change outcomes and so is a "
        "change of the world version, checked by occluder influence, not a speed-up. The rest of "
        "each attempt (control, contact checks, planning, IK) is what a "
        "label-preserving speed-up can still remove.",
    ]
    for title, diffs in (("Label", c["label_differences"]), ("Reason", c["reason_differences"])):
        if diffs:
            shown = ", ".join(
                f"{d['case']} scene {d['scene']} #{d['j']}: {d['before']} -> {d['after']}" for d in diffs
            )
            lines += ["", f"{title} differences: {shown}."]
    lines += ["", AGREEMENT_END]
    return "\n".join(lines)


def methods_markdown(m: dict[str, Any]) -> list[str]:
    """The Methods section: training speed, and dense scoring before and after the speed-up."""
    if "error" in m:
        return ["## Methods", "", m["error"], ""]
    g = m["grouping"]
    lines = [
        "## Methods",
        "",
        f"Device {m['device']}, torch {m['torch']}; synthetic scenes of 10 000 points. Backbone forward + "
        f"backward on {g['clouds']} clouds: cached grouping {g['cached_s']} s, naive {g['naive_s']} s "
        f"({g['speedup']}x); grouping precompute {g['precompute_grouping_s_per_cloud']} s per cloud. "
        f"Peak RSS {m['max_rss_mib']} MiB.",
        "",
    ]
    lines += training_table(m)
    dense = m["dense_scoring"]
    threads = list(next(iter(dense.values())).keys())
    lines += [
        "",
        "Dense scoring of every point of one 10 000-point scene, one call: the evaluation path from "
        "before the speed-up (`methods.backbone.reference_eval`) and today's, the same weights, in "
        "the same run; the last column is the largest difference between their scores.",
        "",
        "| method | "
        + " | ".join(f"before {t}t | after {t}t | ratio {t}t" for t in threads)
        + " | max diff |",
        "|---|" + "---|---|---|" * len(threads) + "---|",
    ]
    for name, row in dense.items():
        cells = " | ".join(
            f"{row[t]['before_s']:.2f} s | {row[t]['after_s']:.2f} s | {row[t]['ratio']:.2f}x"
            for t in threads
        )
        diff = max(row[t]["max_score_difference"] for t in threads)
        lines.append(f"| {name} | {cells} | {diff:.1e} |")
    return [*lines, ""]


def training_table(m: dict[str, Any]) -> list[str]:
    """Training samples/s per method and thread count, eager and compiled side by side when measured."""
    lines: list[str] = []
    speeds = m["training_samples_per_s"]
    compiled = m.get("training_samples_per_s_compiled") or {}
    threads = list(next(iter(speeds.values())).keys())
    if compiled:
        lines += [
            "Training samples per second, eager and through `torch.compile` (what `harness train` uses "
            "where a C++ compiler is found), measured one after the other in this run, compiling "
            "excluded; the ratio is compiled over eager step time:",
            "",
            "| method | " + " | ".join(f"eager {t}t | compiled {t}t | ratio {t}t" for t in threads) + " |",
            "|---|" + "---|---|---|" * len(threads),
        ]
        for name, v in speeds.items():
            c = compiled[name]
            cells = " | ".join(f"{v[t]} | {c[t]} | {v[t] / c[t]:.2f}x" for t in threads)
            lines.append(f"| {name} | {cells} |")
    else:
        lines += [
            "Training samples per second (eager; no C++ compiler found for `torch.compile`):",
            "",
            "| method | " + " | ".join(f"{t} thread{'s' if t != '1' else ''}" for t in threads) + " |",
            "|---|" + "---|" * len(threads),
        ]
        lines += [f"| {n} | " + " | ".join(str(v[t]) for t in threads) + " |" for n, v in speeds.items()]
    return lines


def training_markdown(m: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of ``--only training``: the training step, eager and compiled."""
    lines = [
        TRAINING_BEGIN,
        "## Training step: eager and torch.compile",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; torch {m['torch']}; load average {m['load_average']} (before, after); "
        f"generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        f"Synthetic training data of 10 000-point clouds, the paper's batch (10 triplets, 30 samples), "
        f"{m['iterations']} timed steps per cell after the warm-up.",
        "",
        *training_table(m),
        "",
        TRAINING_END,
    ]
    return "\n".join(lines)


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


OUTSIDE_SCENES, OUTSIDE_POINTS, OUTSIDE_SHAPES = 12, 10, 60
"""``bench --only outside``: scenes and labelled push points of novel.yaml, and shapes in the folder."""
STAND_HEIGHTS_M = (0.1, 0.3)
"""Declared real heights of the written folder's tabletop categories (a kitchen's jars and kettles)."""


def write_outside_folder(out: Path, shapes: int = OUTSIDE_SHAPES, seed: int = 0) -> Path:
    """An outside occluder folder the way a user's comes, and a scenario of novel.yaml that uses it.

    The shapes are the benchmark's own novel-split shapes, drawn uniformly over every novel shape
    (as ``pick: shape`` draws them), written as URDF files 10-25 cm tall (a collision mesh per
    convex part), one folder per category
    with an ``occluders.yaml`` that declares what a user would know of such objects: the floor
    categories' real heights, and that jars and kettles stand on something. So the folder poses
    the problem of its procedural twin exactly when the size rule applies to outside shapes.
    """

    from harness.assets.occluders import NOVEL_CATEGORIES, occluder_shape, shape_ids
    from harness.scenario import DEFAULT_HEIGHTS_M, DEFAULT_STANDS

    out = Path(out)
    everything = [(c, i) for c in NOVEL_CATEGORIES for i in shape_ids(c, "novel")]
    rng = seeding.rng(seed, "outside_folder")
    picked = sorted(rng.choice(len(everything), size=min(shapes, len(everything)), replace=False).tolist())
    for k in picked:
        category, shape_id = everything[k]
        shape = occluder_shape(category, shape_id)
        unit = float(shape.bounds()[1][2] - shape.bounds()[0][2])
        factor = float(rng.uniform(0.10, 0.25)) / unit
        # A URDF with one collision mesh per convex part (as V-HACD output comes): the pieces are
        # used as given, as the procedural shape's are, and none goes through CoACD.
        name = f"{category}_{shape_id:04d}"
        parts = out / category / name
        parts.mkdir(parents=True, exist_ok=True)
        elements = []
        for j, part in enumerate(shape.parts):
            mesh = part.copy()
            mesh.apply_scale(factor)
            mesh.export(parts / f"part_{j:02d}.obj")
            elements.append(
                f'    <collision><geometry><mesh filename="{name}/part_{j:02d}.obj"/></geometry></collision>'
            )
        (out / category / f"{name}.urdf").write_text(
            f'<?xml version="1.0"?>\n<robot name="{name}">\n  <link name="base">\n'
            + "\n".join(elements)
            + "\n  </link>\n</robot>\n"
        )
    for category in sorted({everything[k][0] for k in picked}):
        lo, hi = STAND_HEIGHTS_M if category in DEFAULT_STANDS else DEFAULT_HEIGHTS_M[category]
        stands = "stands: true\n" if category in DEFAULT_STANDS else ""
        (out / category / "occluders.yaml").write_text(f"height_m: [{lo}, {hi}]\n{stands}")
    scenario = out / "novel_outside.yaml"
    scenario.write_text(
        f"include: {Path('scenarios/novel.yaml').resolve()}\nname: novel_outside\n"
        "occluders:\n  source:\n    directory: .\n"
    )
    return scenario


def bench_outside(folder: str | None, *, workers: int = 2) -> dict[str, Any]:
    """Push influence of novel.yaml's first scenes with an outside folder's occluders and with its own.

    ``folder``: a folder holding ``novel_outside.yaml`` (as :func:`write_outside_folder` writes it);
    written under runs/ when None. Both runs cache per scene under runs/bench-outside/, so an
    interrupted call resumes.
    """
    from harness.evaluation.influence import influence

    root = Path(folder) if folder else Path("runs") / "bench-outside" / "folder"
    scenario = root / "novel_outside.yaml"
    if not scenario.is_file():
        scenario = write_outside_folder(root)
    shapes = {c.name: len(list(c.glob("*.urdf"))) for c in sorted(root.iterdir()) if c.is_dir()}
    out = {"folder": str(root), "shapes": shapes}
    for name, path in (("outside", scenario), ("procedural", Path("scenarios/novel.yaml"))):
        out[name] = influence(
            path,
            task="push",
            scenes=OUTSIDE_SCENES,
            points=OUTSIDE_POINTS,
            workers=workers,
            out=Path("runs") / "bench-outside" / name,
            progress=False,
        )
    return out


def outside_markdown(r: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_outside`."""
    begin, end = markers("outside")
    lines = [
        begin,
        "## Outside occluders under the size rule (push influence, the same scenes with either occluders)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        f"The outside folder: {sum(r['shapes'].values())} shapes "
        f"({', '.join(f'{k} {v}' for k, v in r['shapes'].items())}), the benchmark's novel shapes drawn "
        "uniformly and written as URDF files 10-25 cm tall (one collision mesh per convex part, used as "
        "given), each category folder with an occluders.yaml "
        "of its real heights (jars and kettles: tabletop objects on a stand); `harness.bench."
        "write_outside_folder`. Scenes and points: the first "
        f"{OUTSIDE_SCENES} scenes of scenarios/novel.yaml, {OUTSIDE_POINTS} labelled push points each.",
        "",
        "| occluders | scenes | attempts | influence | success->failure | free-space success | harness "
        "failures | occluder tops (m, min / mean / max) | hidden share of the movable surface | seconds |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in ("outside", "procedural"):
        s = r[name]
        for source, v in (s.get("by_source") or {}).items():
            top = v["top_m"] or {}
            lines.append(
                f"| {name} ({source}) | {s['scenes']} | {s['attempts']} | {s['influence']} | "
                f"{s['success_to_failure']} | {s['free_success']} | {s['harness_failures']} | "
                f"{top.get('min')} / {top.get('mean')} / {top.get('max')} | {v['hidden_share']} | "
                f"{s['seconds']} |"
            )
    gap = None
    if r["outside"]["influence"] is not None and r["procedural"]["influence"] is not None:
        gap = round(abs(r["outside"]["influence"] - r["procedural"]["influence"]), 4)
    lines += ["", f"Influence difference (outside - procedural, absolute): {gap}.", "", end]
    return "\n".join(lines)
