"""The command line: each subcommand parses its arguments, calls one function, and prints.

Heavy imports (torch, SAPIEN, ManiSkill) happen inside the subcommands that need them, so
``validate`` and ``methods`` start fast.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

from harness.errors import HarnessError

Command = Callable[[argparse.Namespace], int]


def cmd_validate(args: argparse.Namespace) -> int:
    """Validate scenario files and frozen sets (every shard checked); print one line per file."""
    from harness.evaluation.frozen import is_frozen_set, verify
    from harness.scenario import load_scenario

    failed = 0
    for path in args.files:
        try:
            if is_frozen_set(path):
                scenario, manifest = verify(path)
                print(
                    f"{path}: ok (frozen set of {manifest['scenario_file']}, "
                    f"{len(manifest['shards'])} shards verified, world version {manifest['world_version']}, "
                    f"seed {scenario.seed})"
                )
                continue
            scenario = load_scenario(path)
        except HarnessError as exc:
            print(str(exc), file=sys.stderr)
            failed += 1
            continue
        occ = scenario.occluders
        problems: list[str] = []
        if not isinstance(occ.source, str):
            from harness.assets.occluders import check_mesh_directory

            usable, problems = check_mesh_directory(occ.source.directory)
            if not usable:
                print(
                    f"{path}: occluders.source.directory: no usable file in {occ.source.directory}:",
                    file=sys.stderr,
                )
                for line in problems:
                    print(f"  {line}", file=sys.stderr)
                failed += 1
                continue
        print(
            f"{path}: ok ({scenario.name} v{scenario.version}, task {scenario.task}, "
            f"{scenario.scenes} scenes, occluders {occ.describe()}, seed {scenario.seed})"
        )
        if problems:
            print(f"{path}: warning: {len(problems)} unusable occluder file(s) skipped:", file=sys.stderr)
            for line in problems:
                print(f"  {line}", file=sys.stderr)
    return 2 if failed else 0


def cmd_methods(args: argparse.Namespace) -> int:
    """List the built-in methods and the installed plugins (entry points), with their source."""
    from methods.registry import METHODS, plugin_rows

    plugins, errors = plugin_rows()
    rows = [*METHODS.values(), *plugins]
    if args.json:
        keys = ("name", "title", "family", "needs_training", "data", "paper", "source", "target")
        print(json.dumps([{k: getattr(m, k) for k in keys} for m in rows]))
    else:
        print(f"{'table title':<12} {'name':<11} {'training':<15} {'data':<20} {'source':<10} what it is")
        for m in rows:
            training = "needs training" if m.needs_training else "no training"
            source = "built-in" if m.source == "built-in" else m.target
            print(f"{m.title:<12} {m.name:<11} {training:<15} data={m.data:<15} {source:<10} {m.paper}")
            if m.source != "built-in":
                print(f"{'':<12} {'':<11} ({m.source})")
    for line in errors:
        print(f"error: {line}", file=sys.stderr)
    return 2 if errors else 0


def cmd_assets(args: argparse.Namespace) -> int:
    """Print the asset library's categories x splits with shape counts (the paper's Table 1),
    and the shapes of each ``--folder`` (a mesh folder or a scenario using one)."""
    from harness.assets.occluders import CATEGORIES, SPLITS
    from harness.assets.prepare import folder_counts
    from harness.assets.targets import SPLIT_COUNTS, TARGET_SPLITS

    if getattr(args, "assets_action", None) == "prepare":
        return _assets_prepare(args)
    occluders = {name: dict(info.counts) for name, info in CATEGORIES.items()}
    targets = {name: dict(counts) for name, counts in SPLIT_COUNTS.items()}
    folders = [folder_counts(f) for f in args.folder or []]
    if args.json:
        print(json.dumps({"occluders": occluders, "targets": targets, "folders": folders}))
        return 0
    for f in folders:
        d = f["decomposition"]
        items = list(f["by_category"].items())
        cats = ", ".join(f"{c} {n}" for c, n in items[:8]) + (
            f", +{len(items) - 8} more" if len(items) > 8 else ""
        )
        print(
            f"mesh folder {f['folder']}: {f['shapes']} shapes in {len(items)} categories ({cats}); "
            f"ready {d['ready']} (nothing left to decompose), pending {d['pending']}, failed {d['failed']}; "
            f"{len(f['unusable_files'])} unusable file(s)"
        )
        for line in f["unusable_files"]:
            print(f"  unusable: {line}")
    if folders:
        print()
    print(f"{'occluder category':<18}" + "".join(f"{s:>8}" for s in SPLITS) + f"{'total':>8}")
    for name, counts in occluders.items():
        print(
            f"{name:<18}"
            + "".join(f"{counts.get(s, 0) or '-':>8}" for s in SPLITS)
            + f"{sum(counts.values()):>8}"
        )
    totals = [sum(c.get(s, 0) for c in occluders.values()) for s in SPLITS]
    print(f"{'all':<18}" + "".join(f"{t:>8}" for t in totals) + f"{sum(totals):>8}")
    print()
    print(f"{'target category':<18}" + "".join(f"{s:>8}" for s in TARGET_SPLITS) + f"{'total':>8}")
    for name, counts in targets.items():
        print(
            f"{name:<18}" + "".join(f"{counts[s]:>8}" for s in TARGET_SPLITS) + f"{sum(counts.values()):>8}"
        )
    return 0


def _assets_prepare(args: argparse.Namespace) -> int:
    from harness.assets.prepare import prepare

    summary = prepare(
        args.path,
        workers=args.workers,
        address=args.address,
        timeout=args.timeout,
        retry_failed=args.retry_failed,
        progress=not args.quiet,
    )
    if args.json:
        print(json.dumps(summary))
    else:
        c = summary["counts"]
        print(
            f"{summary['folder']}: {summary['shapes']} shapes in {summary['seconds']} s: decomposed now "
            f"{c['decomposed']}, from the cache {c['cached']}, convex as given {c['convex']}, "
            f"failed {c['failed']}"
        )
        for f in summary["failures"]:
            print(f"  failed (skipped by every scene): {f['reason']}")
        for line in summary["unusable_files"]:
            print(f"  unusable file (skipped): {line}")
    return 0


def _benchmark_scene(path: str, index: int):
    """(Scenario, SceneSpec, World or None) of scene ``index`` of a scenario file or frozen set.

    A frozen set's scene is its stored, checksummed spec (built, not sampled and settled again;
    the world is None and is built by the caller); a scenario's is sampled and settled here.
    """
    from harness.evaluation.frozen import frozen_scene, is_frozen_set
    from harness.evaluation.run import load_benchmark
    from harness.world.scene import scene_spec
    from harness.world.spec import SceneSpec

    scenario = load_benchmark(path)
    if not is_frozen_set(path):
        spec, world = scene_spec(scenario, index, keep_world=True)
        return scenario, spec, world
    if not 0 <= index < scenario.scenes:
        raise HarnessError(
            f"{path}: scene index {index} out of range: this frozen set has {scenario.scenes} scenes; "
            f"valid --index 0..{scenario.scenes - 1}"
        )
    stored = frozen_scene(path, scenario.tasks()[0], index)
    if stored.get("failed"):
        raise HarnessError(f"{path}: scene {index} failed when it was frozen: {stored['failed']}")
    return scenario, SceneSpec.from_json(json.dumps(stored["spec"])), None


def cmd_scene(args: argparse.Namespace) -> int:
    """Build, settle and observe one scene; print a summary; optionally save and record it."""
    from pathlib import Path

    import numpy as np

    from harness.world.observation import SEGMENT_NAMES
    from harness.world.scene import build_world

    scenario, spec, world = _benchmark_scene(args.scenario, args.index)
    if world is None:
        world = build_world(spec)
    obs = world.observe()
    t = world.timings
    print(f"scene {scenario.name}#{args.index} (draft {spec.draft}, seed {spec.seed})")
    print(
        f"  target    {spec.target.category} #{spec.target.shape_id}: "
        + ", ".join(f"{k}={v:.3f}" for k, v in spec.target.joint_positions.items())
    )
    print(
        f"  occluders {len(spec.occluders)}: "
        + ", ".join(
            f"{o.category}#{o.shape_id} (scale {o.scale:.2f}"
            + (f", on a {o.stand:.2f} m stand)" if o.stand else ")")
            for o in spec.occluders
        )
    )
    print("  robots    " + ", ".join(f"({x:.3f}, {y:.3f})" for x, y, _ in spec.robots))
    counts = np.bincount(obs.segment, minlength=len(SEGMENT_NAMES))
    print(
        f"  points    {len(obs)}: "
        + ", ".join(f"{n} {c}" for n, c in zip(SEGMENT_NAMES, counts, strict=True))
    )
    if spec.discarded:
        reasons = sorted({d["reason"] for d in spec.discarded})
        print(f"  discarded {len(spec.discarded)} on the way: {', '.join(reasons)}")
    print(
        f"  seconds   build {t.build:.3f}, settle {t.settle:.3f} ({t.settle_steps} steps), "
        f"ray cast {t.ray_cast:.3f}, sampling {t.sampling:.3f}"
    )
    if args.save:
        out = Path(args.save)
        out.mkdir(parents=True, exist_ok=True)
        spec.save(out / "scene.json")
        obs.save(out / "cloud.npz")
        print(f"  saved     {out / 'scene.json'}, {out / 'cloud.npz'}")
    if args.rerun:
        from harness import recording

        rec = recording.open_recording(Path(args.rerun))
        recording.log_observation(rec, args.index, obs, spec.robots)
        recording.log_target_parts(rec, args.index, world.labelled_meshes())
        rec.flush()
        print(f"  recording {args.rerun}")
    world.close()
    return 0


def cmd_interact(args: argparse.Namespace) -> int:
    """Run K interactions at random target points of one scene; one line (or JSON object) each."""
    from pathlib import Path

    from harness import seeding
    from harness.interaction.points import attempt_at, draw_point
    from harness.interaction.primitives import Interactor
    from harness.world.scene import build_world

    scenario, spec, world = _benchmark_scene(args.scenario, args.index)
    if world is not None:
        world.close()  # the settled world has the Panda; interact builds its own robot (or gripper)
    world = build_world(spec, gripper=args.gripper)
    obs = world.observe()
    interactor = Interactor(world)
    rec = None
    if args.rerun:
        from harness import recording

        rec = recording.open_recording(Path(args.rerun))
        recording.log_observation(rec, args.index, obs, spec.robots)
        robot_bodies = [(link.name, link._objs[0]) for link in world.env.agent.robot.get_links()]
        target_bodies = [(link.name, link._objs[0]) for link in world.env.target.get_links()]
        loggers = [
            recording.BodyLogger(rec, "world/robot", robot_bodies, [230, 230, 230]),
            recording.BodyLogger(rec, "world/target", target_bodies, [60, 120, 230]),
        ]
        interactor.observers.extend(loggers)
    for k in range(args.n):
        rng = seeding.rng(scenario.seed, f"interact/{args.task}", args.index, k)
        point = draw_point(obs, args.task, rng, handle_fraction=scenario.evaluation.handle_fraction)
        if point < 0:
            raise HarnessError(f"scene {scenario.name}#{args.index} shows no movable point to {args.task}")
        robot = None if args.gripper else spec.robots[k % len(spec.robots)]
        attempt = attempt_at(
            obs,
            point,
            task=args.task,
            robot=robot,
            seed=seeding.int_seed(scenario.seed, f"attempt/{args.task}", args.index, k),
        )
        if rec is not None:
            for logger in loggers:
                logger.offset = 10.0 * k  # each attempt gets its own 10 s stretch of sim_time
        record = interactor.run(attempt)
        if rec is not None:
            recording.log_attempt(rec, f"world/interactions/{k}", record)
        if args.json:
            row = {
                "index": k,
                "point": attempt.point,
                "normal": attempt.normal,
                "link": attempt.link,
                "handle": attempt.handle,
                "robot": attempt.robot,
                "label": record.label,
                "reason": record.reason,
                "joint_delta": record.joint_delta,
                "direction_cosine": record.direction_cosine,
                "contact": record.contact,
                "sim_steps": record.sim_steps,
                "seconds": record.timings.get("total"),
                "timings": record.timings,
            }
            print(json.dumps(row), flush=True)
        else:
            x, y, z = attempt.point
            print(
                f"{k:>3} {args.task} ({x:+.3f}, {y:+.3f}, {z:+.3f}) {attempt.link:<8} "
                f"{'handle' if attempt.handle else '      '} label {record.label} {record.reason:<18} "
                f"dq {record.joint_delta:+.3f}  {record.timings.get('total', 0):.2f}s",
                flush=True,
            )
    if rec is not None:
        rec.flush()
    world.close()
    return 0


def cmd_collect(args: argparse.Namespace) -> int:
    """Collect a dataset with contrastive pairs until the quotas are met (resumable)."""
    from harness.data.collect import collect

    result = collect(
        args.scenario,
        task=args.task,
        out=args.out,
        workers=args.workers,
        address=args.address,
        limit=args.limit,
        gripper=args.gripper,
        repair=args.repair,
        progress=not args.quiet,
    )
    c = result["counts"]
    state = "complete" if result["complete"] else "incomplete (scenario scenes exhausted)"
    print(
        f"{args.out}: {c['successes']} successes + {c['failures']} failures, {c['records']} records, "
        f"{c['dropped']} anchors dropped (no pair), {result['units_done']} scenes, "
        f"{result['seconds']:.1f}s; {state}"
    )
    return 0


def cmd_influence(args: argparse.Namespace) -> int:
    """Occluder influence: the labelled attempts replayed with every occluder removed."""
    from harness.evaluation.influence import influence

    summary = influence(
        args.scenario,
        task=args.task,
        scenes=args.scenes,
        workers=args.workers,
        address=args.address,
        out=args.out,
        positives=args.positives,
        points=args.points,
        progress=not args.quiet and not args.json,
    )
    if args.json:
        print(json.dumps(summary, sort_keys=True))
        return 0
    print(
        f"{summary['scenario']} {summary['task']}: {summary['attempts']} attempts in "
        f"{summary['scenes']} scenes "
        f"({len(summary['failed_scenes'])} failed), {summary['seconds']} s"
    )
    print(
        f"  influence {summary['influence']} (success->failure {summary['success_to_failure']}, "
        f"failure->success {summary['failure_to_success']}); harness_failures {summary['harness_failures']}"
    )
    print(f"  success {summary['success']} (free space {summary['free_success']})")
    print(f"  by_reason {summary['by_reason']}")
    print(f"  free-space by_reason {summary['by_free_reason']}")
    for key in ("by_occluder_count", "by_category"):
        print(
            f"  {key}: "
            + ", ".join(f"{k}: {v['influence']} ({v['attempts']})" for k, v in summary[key].items())
        )
    if "positive_agreement" in summary:
        print(f"  positive pair agreement {summary['positive_agreement']}")
    return 0


def cmd_stats(args: argparse.Namespace) -> int:
    """Print the counts of a dataset."""
    from harness.data.stats import dataset_stats

    stats = dataset_stats(args.dir, repair=args.repair)
    if args.json:
        print(json.dumps(stats))
        return 0
    print(
        f"{args.dir}: scenario {stats['scenario']} seed {stats['seed']} task {stats['task']}, "
        f"{stats['records']} records, {stats['anchors']} anchors, {stats['dropped']} dropped, "
        f"occluder influence {stats['influence']} (simulated records whose free-space label differs)"
    )
    for name in ("anchors_by_label", "by_label", "by_pair", "by_reason", "by_occluder_category"):
        print(f"  {name:<22} " + ", ".join(f"{k}: {v}" for k, v in stats[name].items()))
    if stats["skipped_shards"]:
        print("  skipped (corrupt)       " + ", ".join(stats["skipped_shards"]))
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    """Train a method on datasets; checkpoint every epoch, resume when interrupted.

    A :class:`~methods.learned.LearnedMethod` (every built-in) runs the harness's training loop;
    any other trainable method (a plugin) gets ``fit(datasets, task=..., out=..., ...)`` and
    must leave its checkpoint at ``--out`` (``save`` is called if it did not).
    """
    from pathlib import Path

    from methods.learned import LearnedMethod
    from methods.registry import canonical_name, entry, method_class
    from methods.training import train

    name = canonical_name(args.method)
    if not entry(name).needs_training:
        raise HarnessError(f"method '{name}' does not train (it needs no checkpoint)")
    cls = method_class(name)
    options = dict(profile=args.profile, epochs=args.epochs, device=args.device, progress=not args.quiet)
    if issubclass(cls, LearnedMethod):
        summary = train(name, task=args.task, data_dirs=args.data, out=args.out, seed=args.seed, **options)
    else:
        method = cls()
        summary = method.fit(
            [Path(d) for d in args.data], task=args.task, out=args.out, seed=args.seed, **options
        )
        if not Path(args.out).is_file():
            method.save(Path(args.out))
    print(json.dumps(summary, default=str))
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    """The main job: evaluate methods on a scenario and write results, tables, plots, recording."""
    from harness.evaluation.run import run

    methods = args.methods.split(",") if args.methods else None
    rerun = False if args.no_rerun else args.rerun
    results = run(
        args.scenario,
        methods=methods,
        checkpoints=args.checkpoints,
        out=args.out,
        rerun=rerun,
        workers=args.workers,
        address=args.address,
        progress=not args.quiet,
        replays=args.replays,
    )
    out = args.out or f"results/{results['scenario']['name']}"
    from harness.evaluation.report import footer, tables

    for name, frame in tables(results).items():
        print(f"\n{name}:\n{frame.to_string(index=False)}")
    print()
    for line in footer(results):
        print(line)
    print(
        f"\nwrote {out}/results.json, tables, plots"
        + ("" if rerun is False else " and the recording")
        + f" in {results['seconds']:.0f}s"
    )
    return 0


def cmd_recheck(args: argparse.Namespace) -> int:
    """Simulate scenes of a run again from nothing and compare them with the run's own results."""
    from harness.evaluation.recheck import recheck

    scenes = [int(k) for k in args.scenes.split(",")] if args.scenes else None
    report = recheck(args.dir, scenes=scenes, sample=args.sample, workers=args.workers, address=args.address)
    differing = 0
    for task, found in report.items():
        for index, diffs in found.items():
            differing += bool(diffs)
            print(f"{task} scene {index}: " + ("identical" if not diffs else "DIFFERS"))
            for line in diffs:
                print(f"    {line}")
    checked = sum(len(found) for found in report.values())
    print(f"{checked - differing} of {checked} scene results identical to the run's")
    return 1 if differing else 0


def cmd_report(args: argparse.Namespace) -> int:
    """Regenerate tables and plots of a run directory from its saved raw data."""
    from harness.evaluation.report import regenerate, tables

    results = regenerate(args.dir, replays=args.replays)
    for name, frame in tables(results).items():
        print(f"\n{name}:\n{frame.to_string(index=False)}")
    return 0


def cmd_freeze(args: argparse.Namespace) -> int:
    """Label a scenario once into a frozen benchmark set (resumable)."""
    from harness.evaluation.frozen import freeze

    manifest = freeze(
        args.scenario, args.out, workers=args.workers, address=args.address, progress=not args.quiet
    )
    for task, counts in manifest["counts"].items():
        print(
            f"{task}: {counts['scenes']} scenes ({counts['failed_scenes']} failed), {counts['labelled']} "
            f"labelled points, {counts['positives']} positive"
        )
    print(
        f"wrote {args.out}/manifest.json and {len(manifest['shards'])} shards in {manifest['seconds']:.0f}s"
    )
    return 0


def cmd_leaderboard(args: argparse.Namespace) -> int:
    """Merge run directories of one benchmark into the leaderboard tables."""
    from harness.evaluation.leaderboard import leaderboard

    summary = leaderboard(args.dirs, args.out)
    print(open(summary["out"]).read())
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Measure every stage and write results/BENCHMARKS.md (and print JSON with --json)."""
    from pathlib import Path

    from harness import bench

    if args.only == "influence":
        summaries = bench.bench_influence(workers=args.workers, quick=args.quick)
        command = f"python -m harness bench --only influence --workers {args.workers}"
        section = bench.influence_markdown(summaries, command + (" --quick" if args.quick else ""))
        if not args.quick:
            _splice_benchmarks("influence", section)
        print(json.dumps(summaries, default=str) if args.json else section)
        return 0
    if args.only == "agreement":
        return _bench_agreement(args)
    if args.only in ("settle", "world"):
        from harness import bench_world

        if args.only == "settle":
            result = bench_world.bench_settle(args.scenario, args.scenes)
            command = (
                f"python -m harness bench --only settle --scenario {args.scenario} --scenes {args.scenes}"
            )
            section = bench_world.settle_markdown(result, command)
        else:
            result = bench_world.bench_world(
                args.base, scenario=args.scenario, scenes=args.scenes, attempts=args.n
            )
            command = (
                f"python -m harness bench --only world --base {args.base} --scenario {args.scenario} "
                f"--scenes {args.scenes} --n {args.n}"
            )
            section = bench_world.world_markdown(result, command)
        if not args.quick:
            _splice_benchmarks(args.only, section)
        print(json.dumps(result, default=str) if args.json else section)
        return 0
    if args.only == "assets":
        if not args.folder:
            raise HarnessError("--only assets needs --folder PATH (an outside mesh folder)")
        result = bench.bench_assets(args.folder, workers=args.workers)
        command = f"python -m harness bench --only assets --folder {args.folder} --workers {args.workers}"
        section = bench.assets_markdown(result, command)
        _splice_benchmarks("assets", section)
        print(json.dumps(result, default=str) if args.json else section)
        return 0
    report = bench.run(quick=args.quick)
    command = "python -m harness bench" + (" --quick" if args.quick else "")
    text = bench.markdown(report, command)
    if not args.quick:
        Path("results").mkdir(exist_ok=True)
        target = Path("results/BENCHMARKS.md")
        target.write_text(bench.kept_sections(target.read_text() if target.is_file() else "", text))
    print(json.dumps(report, default=str) if args.json else text)
    return 0


def _splice_benchmarks(name: str, section: str) -> None:
    from pathlib import Path

    from harness import bench

    target = Path("results/BENCHMARKS.md")
    target.parent.mkdir(exist_ok=True)
    target.write_text(bench.splice(target.read_text() if target.is_file() else "", name, section))


def _bench_agreement(args: argparse.Namespace) -> int:
    """Label the fixed attempt list; with --before, compare labels and times and write the section."""
    from pathlib import Path

    from harness import bench
    from harness.interaction.agreement import compare, label_attempts

    before = None
    if args.before:
        path = Path(args.before)
        try:
            before = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise HarnessError(
                f"--before {path}: cannot read a label file ({exc}); write one with --out"
            ) from exc
    after = label_attempts(args.n, workers=args.workers)
    out = Path(args.out or f"results/agreement/labels-{args.n}-{after['code'][:12]}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(after, indent=1))
    print(f"labels of {len(after['rows'])} attempts written to {out} ({after['seconds']} s)")
    if before is None:
        return 0
    result = compare(before, after)
    command = (
        f"python -m harness bench --only agreement --n {args.n} --workers {args.workers} "
        f"--before {args.before}"
    )
    section = bench.agreement_markdown(before, after, command)
    if not args.quick:
        _splice_benchmarks("agreement", section)
    print(json.dumps(result, default=str) if args.json else section)
    return 0 if not result["label_differences"] else 1


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="python -m harness",
        description="envaware-bench: environment-aware affordance under occlusion",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("validate", help="check scenario files and frozen sets")
    p.add_argument("files", nargs="+", help="scenario YAML files or frozen sets' directories")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("methods", help="list the registered methods")
    p.add_argument("--json", action="store_true", help="print a JSON list")
    p.set_defaults(func=cmd_methods)

    p = sub.add_parser(
        "assets", help="the asset library's categories and shape counts; prepare a mesh folder"
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--folder",
        action="append",
        help="also count the shapes of this mesh folder (or of the folder a scenario uses); repeatable",
    )
    p.set_defaults(func=cmd_assets)
    asub = p.add_subparsers(dest="assets_action")
    q = asub.add_parser("prepare", help="decompose every shape of a mesh folder ahead of time (resumable)")
    q.add_argument("path", help="a mesh folder, or a scenario whose occluders come from one")
    q.add_argument("--workers", type=int, default=1, help="local Ray workers (1: inline)")
    q.add_argument("--address", help="Ray cluster address")
    q.add_argument(
        "--timeout",
        type=float,
        help="seconds one decomposition may take before its shape is skipped (default 300, or "
        "ENVAWARE_DECOMPOSE_TIMEOUT)",
    )
    q.add_argument("--retry-failed", action="store_true", help="try the shapes that failed before again")
    q.add_argument("--json", action="store_true", help="print the summary as JSON")
    q.add_argument("--quiet", action="store_true", help="no progress bar")
    q.set_defaults(func=cmd_assets)

    p = sub.add_parser("scene", help="build, settle and observe one scene")
    p.add_argument("scenario", help="scenario YAML file, or a frozen set's directory")
    p.add_argument("--index", type=int, default=0, help="scene index")
    p.add_argument("--save", metavar="DIR", help="write DIR/scene.json and DIR/cloud.npz")
    p.add_argument("--rerun", metavar="FILE.rrd", help="write a Rerun recording")
    p.set_defaults(func=cmd_scene)

    p = sub.add_parser("interact", help="simulate interactions at random target points of a scene")
    p.add_argument("scenario", help="scenario YAML file, or a frozen set's directory")
    p.add_argument("--index", type=int, default=0, help="scene index")
    p.add_argument("--task", choices=["push", "pull"], required=True)
    p.add_argument("--n", type=int, default=5, help="number of interactions")
    p.add_argument("--gripper", action="store_true", help="Where2Act's flying gripper instead of the Panda")
    p.add_argument("--rerun", metavar="FILE.rrd", help="write a Rerun recording")
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    p.set_defaults(func=cmd_interact)

    p = sub.add_parser("collect", help="collect a dataset of interactions with contrastive pairs")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--task", choices=["push", "pull"], required=True)
    p.add_argument("--out", required=True, help="dataset directory (created, or resumed)")
    p.add_argument("--workers", type=int, default=1, help="local Ray workers (1: run inline)")
    p.add_argument("--address", help="Ray cluster address")
    p.add_argument("--limit", type=int, help="stop after this many accepted anchors")
    p.add_argument("--gripper", action="store_true", help="Where2Act's flying gripper (W2A's data)")
    p.add_argument("--repair", action="store_true", help="drop a corrupt shard and collect its unit again")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_collect)

    p = sub.add_parser("influence", help="occluder influence: labels replayed with the occluders removed")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--task", choices=["push", "pull"], required=True)
    p.add_argument("--scenes", type=int, help="first N scenes (default: the scenario's scenes)")
    p.add_argument("--workers", type=int, default=1, help="local Ray workers (1: run inline)")
    p.add_argument("--address", help="Ray cluster address")
    p.add_argument("--out", help="cache directory (default runs/influence/<scenario>; resumes)")
    p.add_argument(
        "--positives", action="store_true", help="also re-simulate with the positive pair's occluder"
    )
    p.add_argument("--points", type=int, help="first K labelled points per scene (default: the scenario's)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_influence)

    p = sub.add_parser("stats", help="counts of a dataset")
    p.add_argument("dir", help="dataset directory")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--repair", action="store_true", help="skip corrupt shards (named in the output)")
    p.set_defaults(func=cmd_stats)

    p = sub.add_parser("train", help="train a learned method on datasets")
    p.add_argument(
        "method", help="registry name, installed plugin or import path package.module:Class (see `methods`)"
    )
    p.add_argument("--task", choices=["push", "pull"], required=True)
    p.add_argument("--data", action="append", required=True, help="dataset directory (repeatable)")
    p.add_argument("--out", required=True, help="checkpoint file")
    p.add_argument(
        "--profile",
        choices=["cpu", "paper", "demo"],
        default="cpu",
        help="training scale (methods.training.PROFILES)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of initialisation, split and batch order")
    p.add_argument("--epochs", type=int, help="epochs (default: the profile's)")
    p.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("run", help="evaluate methods on a scenario (the main job)")
    p.add_argument("scenario", help="scenario YAML file, or a frozen set's directory (harness freeze)")
    p.add_argument(
        "--methods",
        help="comma-separated method names, installed plugins or import paths (default: the scenario's)",
    )
    p.add_argument("--checkpoints", help="checkpoint directory (default: the shipped checkpoints/)")
    p.add_argument("--out", help="output directory (default: results/<scenario name>/)")
    p.add_argument("--rerun", metavar="FILE.rrd", help="recording path (default: OUT/recording.rrd)")
    p.add_argument("--no-rerun", action="store_true", help="write no recording")
    p.add_argument(
        "--replays",
        type=int,
        default=1,
        help="rollouts per method and scene whose trajectory is kept, and per method in the recording",
    )
    p.add_argument("--workers", type=int, default=1, help="local Ray workers (1: inline)")
    p.add_argument("--address", help="Ray cluster address")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("freeze", help="label a scenario once into a frozen benchmark set (resumable)")
    p.add_argument("scenario", help="scenario YAML")
    p.add_argument(
        "--out", required=True, help="the set's directory (e.g. benchmarks/novel); resumed if present"
    )
    p.add_argument("--workers", type=int, default=1, help="local Ray workers")
    p.add_argument("--address", help="Ray cluster address")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_freeze)

    p = sub.add_parser("leaderboard", help="merge run directories of one benchmark into one table per task")
    p.add_argument("dirs", nargs="+", help="run directories (harness run --out)")
    p.add_argument("--out", default="results/LEADERBOARD.md", help="Markdown file (CSV and LaTeX beside it)")
    p.set_defaults(func=cmd_leaderboard)

    p = sub.add_parser("recheck", help="simulate some scenes of a run again and compare with its results")
    p.add_argument("dir", help="run output directory (its cache or committed archive is compared)")
    p.add_argument("--scenes", help="comma-separated scene indices (default: --sample of them, seeded)")
    p.add_argument("--sample", type=int, default=4, help="scenes drawn from the scenario's seed")
    p.add_argument("--workers", type=int, default=1, help="local Ray workers (1: inline)")
    p.add_argument("--address", help="Ray cluster address")
    p.set_defaults(func=cmd_recheck)

    p = sub.add_parser("report", help="regenerate tables, plots and the recording of a run directory")
    p.add_argument("dir", help="run output directory")
    p.add_argument("--replays", type=int, default=1, help="captured rollouts per method in the recording")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("bench", help="measure every stage; writes results/BENCHMARKS.md")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--quick", action="store_true", help="small samples, nothing written (a smoke check)")
    p.add_argument(
        "--only",
        choices=["influence", "agreement", "assets", "settle", "world"],
        help="only one section, spliced into the file: influence (train, test, novel x push, pull), "
        "agreement (the fixed attempt list, labelled; compared with --before), assets (an outside "
        "mesh folder, --folder), settle (the settling rule against the released 5 000 steps) or world "
        "(scene and attempt cost of commit --base against this checkout)",
    )
    p.add_argument(
        "--scenario", default="scenarios/train_multi.yaml", help="--only settle/world: the scenario measured"
    )
    p.add_argument("--scenes", type=int, default=100, help="--only settle/world: scenes measured")
    p.add_argument("--base", help="--only world: the commit whose world is compared (git archive)")
    p.add_argument("--folder", help="--only assets: the outside mesh folder to measure")
    p.add_argument("--workers", type=int, default=2, help="Ray workers for --only influence/agreement")
    p.add_argument(
        "--n",
        type=int,
        default=300,
        help="--only agreement: attempts in the fixed list; --only world: attempts",
    )
    p.add_argument("--out", help="--only agreement: the label file to write (default results/agreement/)")
    p.add_argument(
        "--before",
        help="--only agreement: a label file written before a change; labels must agree (exit 1 if not)",
    )
    p.set_defaults(func=cmd_bench)

    from harness.cli_docs import DESCRIPTIONS

    for name, command in sub.choices.items():
        command.description = DESCRIPTIONS[name]
        command.formatter_class = argparse.RawDescriptionHelpFormatter
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code (2 for bad input)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except HarnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
