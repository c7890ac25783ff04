"""What each subcommand does: parse nothing, call one function of the library, print (``bench`` aside).

Heavy imports (torch, SAPIEN, ManiSkill) happen inside the commands that need them, so
``validate`` and ``methods`` start fast. The arguments are defined in :mod:`harness.cli.parser`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from harness.errors import HarnessError


def cmd_scenarios(args: argparse.Namespace) -> int:
    """List the shipped scenarios: name, scenes, tasks, occluders and the first line of the description."""
    from harness.scenario import load_scenario
    from harness.shipped import scenario_names, shipped_dir

    rows = []
    for name in scenario_names():
        scenario = load_scenario(shipped_dir("scenarios") / f"{name}.yaml")
        rows.append(
            {
                "name": name,
                "scenes": scenario.scenes,
                "task": scenario.task,
                "occluders": scenario.occluders.describe(),
                "description": " ".join(scenario.description.split()),
            }
        )
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(
        f"shipped scenarios (in {shipped_dir('scenarios')}); name one wherever a scenario file is asked for:"
    )
    for r in rows:
        text = r["description"] if len(r["description"]) <= 90 else r["description"][:87] + "..."
        print(f"  {r['name']:<12} {r['scenes']:>5} scenes  {r['task']:<4}  {text}")
    return 0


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
    from harness.scenario import mesh_folder_of

    if getattr(args, "assets_action", None) == "prepare":
        return _assets_prepare(args)
    if getattr(args, "assets_action", None) == "fetch":
        from harness.bench.mjcf import fetch_kitchen

        scenario = fetch_kitchen(args.dest)
        print(f"{args.set}: {scenario.parent}, scenario {scenario} (`assets prepare` on it: each file)")
        return 0
    occluders = {name: dict(info.counts) for name, info in CATEGORIES.items()}
    targets = {name: dict(counts) for name, counts in SPLIT_COUNTS.items()}
    folders = [folder_counts(mesh_folder_of(f)) for f in args.folder or []]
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
    from harness.scenario import mesh_folder_of
    from harness.world.target_report import target_paths

    targets = target_paths(args.path)
    if targets is not None:
        return _targets_report(args, targets)

    summary = prepare(
        mesh_folder_of(args.path),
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


def _targets_report(args: argparse.Namespace, targets: list) -> int:
    """``assets prepare`` on targets: each file's links, handles, size and reach
    (:mod:`harness.world.target_report`)."""
    from harness.assets.loaders import TargetFolderError
    from harness.scenario import load_scenario
    from harness.world.target_report import report_lines, target_report

    scenario_file = args.scenario or (args.path if str(args.path).endswith((".yaml", ".yml")) else None)
    from harness.shipped import shipped_dir

    scenario = load_scenario(scenario_file or shipped_dir("scenarios") / "test.yaml")
    reports, failed = [], 0
    for path in targets:
        try:
            reports.append(target_report(path, scenario))
        except (TargetFolderError, OSError) as exc:
            failed += 1
            reports.append({"file": str(path), "error": str(exc)})
    if args.json:
        print(json.dumps(reports))
    else:
        print(f"robot ranges and target.scale of {scenario_file or 'scenarios/test.yaml'}")
        for r in reports:
            if "error" in r:
                print(f"{r['file']}: cannot be a target: {r['error']}", file=sys.stderr)
            else:
                print("\n".join(report_lines(r)))
    return 2 if failed else 0


def _benchmark_scene(path: str, index: int):
    """(Scenario, SceneSpec, World or None) of scene ``index`` of a scenario file or frozen set.

    A frozen set's scene is its stored, checksummed spec (built, not sampled and settled again;
    the world is None and is built by the caller); a scenario's is sampled and settled here.
    """
    from harness.evaluation.frozen import frozen_scene, is_frozen_set, load_benchmark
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
    for source, v in (summary.get("by_source") or {}).items():
        top = v["top_m"] or {}
        print(
            f"  occluders from {source}: {v['occluders']} in {v['scenes']} scenes, tops "
            f"{top.get('min')}-{top.get('max')} m (mean {top.get('mean')}), hidden share of the movable "
            f"surface {v['hidden_share']}"
        )
    if "positive_agreement" in summary:
        print(f"  positive pair agreement {summary['positive_agreement']}")
    return 0


def cmd_reference_data(args: argparse.Namespace) -> int:
    """Collect what is missing of the reference datasets, or print where they stand."""
    from pathlib import Path

    from harness.data import reference

    root, scenarios = Path(args.root), Path(args.scenarios)
    address = args.address or os.environ.get("RAY_ADDRESS") or None
    workers = args.workers
    if workers is None:
        workers = _cluster_cpus(address) if address else 2
    entries = reference.selected(args.only)
    if args.redo_failures:
        from harness.data.collect import redo_harness_failures

        problems = 0
        for entry in entries:
            folder = root / entry.name
            if not (folder / "manifest.json").is_file():
                continue
            result = redo_harness_failures(folder, scenarios / entry.scenario)
            for unit in result["units"]:
                what = ", ".join(f"item {r['item']} {r['pair']} {r['was']}/{r['free_was']} -> "
                                 f"{r['now']}/{r['free_now']}" for r in unit["replaced"])  # fmt: skip
                state = "kept as it was: " + "; ".join(unit["problems"]) if unit["problems"] else "replaced"
                print(f"{entry.name} unit {unit['unit']}: {what} ({state})")
                problems += bool(unit["problems"])
            if not result["units"]:
                print(f"{entry.name}: no harness failures")
        reference.write_readme(root, scenarios=scenarios, workers=workers)
        return 1 if problems else 0
    if args.pilot:
        pilots = reference.collect_pilots(
            root=root,
            scenarios=scenarios,
            only=args.only,
            workers=workers,
            address=address,
            progress=not args.quiet,
        )
        for p in pilots:
            print(
                f"{p['name']}: {p['records']} records in {p['units']} units, {p['wall_s']} s wall "
                f"({p['records_per_s']} records/s on {workers} workers); records equal data/{p['name']}: "
                f"{p['same_as_demo_data']}"
            )
        reference.write_readme(root, scenarios=scenarios, workers=workers)
        return 0 if all(p["same_as_demo_data"] is not False for p in pilots) else 1
    if args.status:
        rows = [reference.status(e, root=root, scenarios=scenarios) for e in entries]
        if (root / "README.md").is_file() or root.is_dir():
            reference.write_readme(root, scenarios=scenarios)
        if args.json:
            print(json.dumps(rows, indent=1))
        else:
            print(reference.status_table(rows))
        return 0
    rows = reference.collect_reference(
        root=root,
        scenarios=scenarios,
        only=args.only,
        workers=workers,
        address=address,
        progress=not args.quiet,
    )
    print(reference.status_table(rows))
    return 0


def _cluster_cpus(address: str) -> int:
    """The CPUs of the Ray cluster at ``address`` (the pieces to keep in flight)."""
    import ray

    ray.init(address=address, log_to_driver=False)
    try:
        return max(1, int(ray.cluster_resources().get("CPU", 1)))
    finally:
        ray.shutdown()


def cmd_stats(args: argparse.Namespace) -> int:
    """Print the counts of a dataset."""
    from harness.data.stats import dataset_stats

    if args.check_positives:
        from harness.data.positives import check_positives

        check_positives(args.dir, sample=args.check_positives, workers=args.workers, address=args.address)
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
        print(f"  {name:<28} " + ", ".join(f"{k}: {v}" for k, v in stats[name].items()))
    for name in ("influence_by_target", "influence_by_occluder_count"):
        print(
            f"  {name:<28} "
            + ", ".join(f"{k}: {v['influence']} of {v['records']}" for k, v in stats[name].items())
        )
    print(f"  {'harness_failures':<28} {stats['harness_failures']} (with and without the occluders)")
    agreement = stats["positive_agreement"]
    if agreement is None:
        print(f"  {'positive_agreement':<28} not checked (--check-positives N simulates N positives)")
    else:
        print(
            f"  {'positive_agreement':<28} {agreement['agreement']} ({agreement['agree']} of "
            f"{agreement['checked']} sampled positives keep their anchor's label; "
            f"code {agreement['code_version'][:7]})"
        )
    if stats["skipped_shards"]:
        print("  skipped (corrupt)       " + ", ".join(stats["skipped_shards"]))
    return 0


def _grid(args: argparse.Namespace) -> dict[str, list]:
    """``--methods`` (``learned``: every built-in learned method), ``--tasks`` and ``--seeds`` (comma
    lists) as the lists a training grid takes."""
    from methods.registry import METHODS

    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError as exc:
        raise HarnessError(f"--seeds {args.seeds!r}: a comma list of integers, e.g. 0,1") from exc
    methods: list[str] = []
    for m in (m.strip() for m in args.methods.split(",") if m.strip()):
        methods += [n for n in METHODS if METHODS[n].needs_training] if m == "learned" else [m]
    return {
        "methods": methods,
        "tasks": [t.strip() for t in args.tasks.split(",") if t.strip()],
        "seeds": seeds,
    }


def cmd_curves(args: argparse.Namespace) -> int:
    """Learning curves of learned methods on the reference data, and the budget they choose."""
    from methods.curves import export_reference, learning_curves

    if args.export:
        for path in export_reference(args.out, args.export):
            print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
        return 0
    budget = learning_curves(
        **_grid(args),
        data_root=args.data,
        out=args.out,
        step=args.step,
        doublings=args.doublings,
        device=args.device,
        progress=not args.quiet,
        write_only=args.write_only,
        compile_mode=args.compile,
    )
    print(json.dumps(budget, indent=1))
    return 0


def cmd_checkpoints(args: argparse.Namespace) -> int:
    """Print what each checkpoint in a folder is (``methods.checkpoints.describe``) as a Markdown table."""
    from pathlib import Path

    from methods.checkpoints import describe, export_weights

    if args.export:
        if not args.out:
            raise HarnessError("--export needs --out FILE (the weights-only copy to write)")
        print(export_weights(args.export, weights=args.weights, out=args.out))
        return 0
    folder = Path(args.dir)
    if not folder.is_dir():
        raise HarnessError(f"{folder}: no such folder; give a folder of <method>_<task>.pt files")
    rows, failed = [], 0
    for path in sorted(folder.glob("*.pt")):
        try:
            rows.append(describe(path))
        except HarnessError as exc:
            failed += 1
            print(f"error: {exc}", file=sys.stderr)
    if args.json:
        print(json.dumps(rows))
    elif rows:
        keys = list(rows[0])
        print("| " + " | ".join(k.replace("_", " ") for k in keys) + " |")
        print("|" + "---|" * len(keys))
        for row in rows:
            print("| " + " | ".join("–" if row[k] is None else str(row[k]) for k in keys) + " |")
    else:
        print(f"{folder}: no .pt files")
    return 2 if failed else 0


def cmd_noise(args: argparse.Namespace) -> int:
    """Score training checkpoints on frozen sets' labelled points; write the noise tables."""
    import shlex

    from harness.evaluation.noise import noise

    command = "python -m harness noise " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    frame = noise(
        args.checkpoints,
        sets=args.sets,
        task=args.task,
        out=args.out,
        workers=args.workers,
        scenes=args.scenes,
        weights=[w.strip() for w in args.weights.split(",") if w.strip()],
        command=command,
        progress=not args.quiet,
    )
    print(frame.to_string(index=False))
    return 0


def cmd_reliance(args: argparse.Namespace) -> int:
    """Field reliance of a run's learned methods; written to the run and its results.json and page."""
    import shlex

    from harness.evaluation.reliance import reliance
    from harness.evaluation.report import regenerate

    command = "python -m harness reliance " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    summary = reliance(
        args.dir, scenes=args.scenes, workers=args.workers, command=command, progress=not args.quiet
    )
    regenerate(args.dir)
    for name, tasks in summary["methods"].items():
        for task, row in tasks.items():
            numbers = ", ".join(f"{k} {v:.3f}" for k, v in row.items() if isinstance(v, float))
            print(
                f"{name} {task}: {row.get('context') or 'no context'}" + (f": {numbers}" if numbers else "")
            )
    print(f"wrote {args.dir}/reliance.json; results.json and index.html carry it")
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
        summary = train(
            name,
            task=args.task,
            data_dirs=args.data,
            out=args.out,
            seed=args.seed,
            iterations=args.iterations,
            compile_mode=args.compile,
            **options,
        )
    else:
        if args.iterations is not None:
            raise HarnessError(f"--iterations: method '{name}' trains itself; it takes --epochs only")
        if args.compile != "auto":
            raise HarnessError(f"--compile: method '{name}' trains itself; leave --compile at auto")
        method = cls()
        summary = method.fit(
            [Path(d) for d in args.data], task=args.task, out=args.out, seed=args.seed, **options
        )
        if not Path(args.out).is_file():
            method.save(Path(args.out))
    print(json.dumps(summary, default=str))
    return 0


def cmd_train_set(args: argparse.Namespace) -> int:
    """Train a set of checkpoints (methods x tasks x seeds) as independent resumable jobs."""
    from methods.train_set import train_set

    records = train_set(
        **_grid(args),
        data_root=args.data,
        export=args.export,
        runs=args.runs,
        profile=args.profile,
        epochs=args.epochs,
        iterations=args.iterations,
        workers=args.workers,
        address=args.address or os.environ.get("RAY_ADDRESS") or None,
        threads=args.threads,
        compile_mode=args.compile,
        device=args.device,
        progress=not args.quiet,
    )
    failed = [r["job"] for r in records if r["state"] == "failed"]
    done = sum(r["state"] != "failed" for r in records)
    tail = f"; failed: {', '.join(failed)}" if failed else ""
    print(f"{done} of {len(records)} trainings exported{tail}")
    return 1 if failed else 0


def cmd_run(args: argparse.Namespace) -> int:
    """The main job: evaluate methods on a scenario and write results, tables, plots, recording."""
    from pathlib import Path

    from harness.evaluation.run import run
    from harness.provenance import code_version

    code_version()  # read now (it is cached): a commit made while the run works is not the code it loaded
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
        gallery=args.gallery,
    )
    out = args.out or f"results/{results['scenario']['name']}"
    from harness.evaluation.tables import footer, tables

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
    written = json.loads((Path(out) / "results.json").read_text())
    if written.get("created") != results["created"]:
        print(
            f"the numbers equal those {out} already held: its files keep their provenance "
            f"(git {str(written.get('git'))[:12]}, made {written.get('created')} "
            f"by `{written.get('command')}`)"
        )
    return 0


def cmd_claims(args: argparse.Namespace) -> int:
    """Check the paper's claims on the given runs and write REPRODUCTION.md."""
    from harness.evaluation.claims import write
    from harness.evaluation.report import command_line

    runs = {split: d for split, d in (("test", args.test), ("novel", args.novel)) if d}
    checked = write(runs, args.out, command_line())
    for claim in checked["claims"]:
        n = claim["counts"]
        counts = ", ".join(f"{n[v]} {v}" for v in n)
        print(f"{claim['verdict']:>12}  {claim['key']} ({counts})")
    print(f"wrote {args.out} and claims.json beside it")
    return 0


def cmd_recheck(args: argparse.Namespace) -> int:
    """Simulate scenes of a run again from nothing and compare them with the run's own results."""
    from harness.evaluation.recheck import SCORE_TOLERANCE, recheck

    scenes = [int(k) for k in args.scenes.split(",")] if args.scenes else None
    report = recheck(args.dir, scenes=scenes, sample=args.sample, workers=args.workers, address=args.address)
    counts = {"identical": 0, "identical within tolerance": 0, "DIFFERS": 0}
    for task, found in report.items():
        for index, comparison in found.items():
            counts[comparison.status] += 1
            line = f"{task} scene {index}: {comparison.status}"
            if comparison.status == "identical within tolerance":
                line += f" (largest score difference {comparison.largest:.1e} at {comparison.largest_at})"
            print(line)
            for difference in comparison.differs:
                print(f"    {difference}")
            for newer in comparison.later:
                print(f"    later code: {newer}")
    checked = sum(counts.values())
    same = checked - counts["DIFFERS"]
    print(
        f"{same} of {checked} scene results identical to the run's ({counts['identical']} bit for bit, "
        f"{counts['identical within tolerance']} with network scores within {SCORE_TOLERANCE:g}; labels, "
        "reasons and rollouts exact)"
    )
    return 1 if counts["DIFFERS"] else 0


def cmd_report(args: argparse.Namespace) -> int:
    """Regenerate tables and plots of a run directory from its saved raw data."""
    from harness.evaluation.report import regenerate
    from harness.evaluation.tables import tables

    results = regenerate(args.dir, replays=args.replays, gallery=args.gallery, recording_only=args.recording)
    if args.recording:
        print(f"wrote {args.dir}/recording.rrd (open it with `rerun {args.dir}/recording.rrd`)")
        return 0
    for name, frame in tables(results).items():
        print(f"\n{name}:\n{frame.to_string(index=False)}")
    return 0


def cmd_freeze(args: argparse.Namespace) -> int:
    """Label a scenario once into a frozen benchmark set (resumable)."""
    from harness.evaluation.frozen import freeze

    manifest = freeze(
        args.scenario,
        args.out,
        workers=args.workers,
        address=args.address,
        progress=not args.quiet,
        free_space_scenes=args.free_space_scenes,
    )
    for task, counts in manifest["counts"].items():
        print(
            f"{task}: {counts['scenes']} scenes ({counts['failed_scenes']} failed), {counts['labelled']} "
            f"labelled points, {counts['positives']} positive, free-space labels on "
            f"{counts['free_space_scenes']} scenes"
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
