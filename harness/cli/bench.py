"""``bench``: measure a stage and splice its section into results/BENCHMARKS.md."""

from __future__ import annotations

import argparse
import json

from harness.errors import HarnessError


def cmd_bench(args: argparse.Namespace) -> int:
    """Measure every stage and write results/BENCHMARKS.md (and print JSON with --json)."""
    from pathlib import Path

    if args.only == "influence":
        from harness.bench import influence

        summaries = influence.bench_influence(workers=args.workers, quick=args.quick)
        command = f"python -m harness bench --only influence --workers {args.workers}"
        section = influence.influence_markdown(summaries, command + (" --quick" if args.quick else ""))
        if not args.quick:
            _splice_benchmarks("influence", section)
        print(json.dumps(summaries, default=str) if args.json else section)
        return 0
    if args.only == "agreement":
        return _bench_agreement(args)
    if args.only in ("settle", "world"):
        from harness.bench import world as bench_world

        args.scenes = args.scenes or 100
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
    if args.only == "training":
        import os

        import torch

        from harness.bench import training as method_bench

        threads, load = _threads(args), os.getloadavg()
        methods = ("w2a_r",) if args.quick else method_bench.LEARNED
        result = method_bench.training_comparison(methods, threads, iterations=args.repeats)
        result.update(
            torch=torch.__version__,
            iterations=args.repeats,
            load_average=[round(x, 2) for x in (*load[:1], *os.getloadavg()[:1])],
        )
        command = f"python -m harness bench --only training --threads {args.threads} --repeats {args.repeats}"
        command += " --quick" if args.quick else ""
        section = method_bench.training_markdown(result, command)
        if not args.quick:
            _splice_benchmarks("training", section)
        print(json.dumps(result, default=str) if args.json else section)
        return 0
    if args.only == "dense":
        from harness.bench import dense as bench_dense

        if not args.base:
            raise HarnessError("--only dense needs --base COMMIT (the code whose dense scoring is compared)")
        threads = _threads(args)
        result = bench_dense.bench_dense(args.base, threads=threads, repeats=args.repeats)
        command = (
            f"python -m harness bench --only dense --base {args.base} --threads {args.threads} "
            f"--repeats {args.repeats}"
        )
        section = bench_dense.dense_markdown(result, command)
        if not args.quick:
            _splice_benchmarks("dense", section)
        print(json.dumps(result, default=str) if args.json else section)
        return 0
    if args.only == "pipeline":
        from harness.bench import pipeline as bench_pipeline

        scenes = args.scenes or 2
        result = bench_pipeline.bench_pipeline(scenes)
        command = f"python -m harness bench --only pipeline --scenes {scenes}"
        section = bench_pipeline.pipeline_markdown(result, command)
        if not args.quick:
            _splice_benchmarks("pipeline", section)
        print(json.dumps(result, default=str) if args.json else section)
        return 0
    if args.only == "outside":
        from harness.bench import outside

        result = outside.bench_outside(args.folder, workers=args.workers)
        command = "python -m harness bench --only outside" + (
            f" --folder {args.folder}" if args.folder else ""
        )
        command += f" --workers {args.workers}"
        section = outside.outside_markdown(result, command)
        _splice_benchmarks("outside", section)
        print(json.dumps(result, default=str) if args.json else section)
        return 0
    if args.only == "mjcf":
        from harness.bench import mjcf

        result = mjcf.bench_mjcf(workers=args.workers)
        command = f"python -m harness bench --only mjcf --workers {args.workers}"
        section = mjcf.mjcf_markdown(result, command)
        _splice_benchmarks("mjcf", section)
        print(json.dumps(result, default=str) if args.json else section)
        return 0
    if args.only == "assets":
        if not args.folder:
            raise HarnessError("--only assets needs --folder PATH (an outside mesh folder)")
        from harness.bench import assets

        result = assets.bench_assets(args.folder, workers=args.workers)
        command = f"python -m harness bench --only assets --folder {args.folder} --workers {args.workers}"
        section = assets.assets_markdown(result, command)
        _splice_benchmarks("assets", section)
        print(json.dumps(result, default=str) if args.json else section)
        return 0
    from harness import bench

    report = bench.run(quick=args.quick)
    command = "python -m harness bench" + (" --quick" if args.quick else "")
    text = bench.markdown(report, command)
    if not args.quick:
        Path("results").mkdir(exist_ok=True)
        target = Path("results/BENCHMARKS.md")
        target.write_text(bench.kept_sections(target.read_text() if target.is_file() else "", text))
    print(json.dumps(report, default=str) if args.json else text)
    return 0


def _threads(args: argparse.Namespace) -> tuple[int, ...]:
    """``--threads`` as integers, and ``--repeats`` checked (both of --only dense and training)."""
    try:
        threads = tuple(int(t) for t in str(args.threads).split(","))
    except ValueError as exc:
        raise HarnessError(f"--threads {args.threads}: give comma-separated integers, e.g. 1,2") from exc
    if args.repeats < 1:
        raise HarnessError(f"--repeats {args.repeats}: give at least 1")
    return threads


def _splice_benchmarks(name: str, section: str) -> None:
    from pathlib import Path

    from harness import bench

    target = Path("results/BENCHMARKS.md")
    target.parent.mkdir(exist_ok=True)
    target.write_text(bench.splice(target.read_text() if target.is_file() else "", name, section))


def _bench_agreement(args: argparse.Namespace) -> int:
    """Label the fixed attempt list; with --before, compare labels and times and write the section."""
    from pathlib import Path

    from harness.bench import agreement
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
    if args.after:
        # Labels written by another process (the same list labelled beside the "before" run, so
        # both saw the same machine load): compared as they are, nothing labelled here.
        if before is None:
            raise HarnessError("--after FILE compares two label files: give --before FILE too")
        try:
            after = json.loads(Path(args.after).read_text())
        except (OSError, ValueError) as exc:
            raise HarnessError(f"--after {args.after}: cannot read a label file ({exc})") from exc
        command = f"python -m harness bench --only agreement --before {args.before} --after {args.after}"
    else:
        after = label_attempts(args.n, workers=args.workers)
        out = Path(args.out or f"results/agreement/labels-{args.n}-{after['code'][:12]}.json")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(after, indent=1))
        print(f"labels of {len(after['rows'])} attempts written to {out} ({after['seconds']} s)")
        command = (
            f"python -m harness bench --only agreement --n {args.n} --workers {args.workers} "
            f"--before {args.before}"
        )
    if before is None:
        return 0
    if before.get("n") != after.get("n"):
        raise HarnessError(
            f"the label files list {before.get('n')} and {after.get('n')} attempts: not one list"
        )
    result = compare(before, after)
    section = agreement.agreement_markdown(before, after, command, side_by_side=bool(args.after))
    if not args.quick:
        _splice_benchmarks("agreement", section)
    print(json.dumps(result, default=str) if args.json else section)
    return 0 if not result["label_differences"] else 1
