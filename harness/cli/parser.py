"""The argument parser: every subcommand, its options, and the function it calls.

Each subcommand's long text (its ``--help`` description and its section of docs/CLI.md) is in
:mod:`harness.cli.descriptions`.
"""

from __future__ import annotations

import argparse

from harness.cli.bench import cmd_bench
from harness.cli.commands import (
    cmd_assets,
    cmd_checkpoints,
    cmd_claims,
    cmd_collect,
    cmd_curves,
    cmd_freeze,
    cmd_influence,
    cmd_interact,
    cmd_leaderboard,
    cmd_methods,
    cmd_noise,
    cmd_recheck,
    cmd_reference_data,
    cmd_reliance,
    cmd_report,
    cmd_run,
    cmd_scenarios,
    cmd_scene,
    cmd_stats,
    cmd_train,
    cmd_train_set,
    cmd_validate,
)
from harness.cli.descriptions import DESCRIPTIONS
from methods.curves import DOUBLINGS, STEP

BENCH_SECTIONS = (
    "influence",
    "agreement",
    "assets",
    "settle",
    "world",
    "outside",
    "mjcf",
    "pipeline",
    "dense",
    "training",
)
"""``bench --only`` names: the sections of results/BENCHMARKS.md made one at a time (between markers)."""


def build_parser(prog: str = "python -m harness") -> argparse.ArgumentParser:
    """The argument parser with every subcommand; ``prog`` is how usage lines name the program."""
    parser = argparse.ArgumentParser(
        prog=prog,
        description="envaware-bench: environment-aware affordance under occlusion",
    )
    parser.add_argument("--version", action="version", version=f"envaware-bench {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("validate", help="check scenario files and frozen sets")
    p.add_argument("files", nargs="+", help="scenario YAML files or frozen sets' directories")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("scenarios", help="list the shipped scenarios (a name works wherever a file does)")
    p.add_argument("--json", action="store_true", help="print a JSON list")
    p.set_defaults(func=cmd_scenarios)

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
    q = asub.add_parser(
        "prepare",
        help="decompose every shape of a mesh folder ahead of time (resumable); on targets, report each",
    )
    q.add_argument(
        "path",
        help="a mesh folder, or a scenario whose occluders come from one; or targets: an MJCF file, a "
        "PartNet-Mobility folder, a folder of either, or a scenario with target.folders",
    )
    q.add_argument(
        "--scenario",
        help="targets: the scenario whose robot ranges and target.scale the report uses (default "
        "the scenario given as path, else scenarios/test.yaml)",
    )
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
    q = asub.add_parser(
        "fetch",
        help="download a public asset set that the benchmark measures (franka-kitchen: MJCF furniture)",
    )
    q.add_argument("set", choices=["franka-kitchen"], help="the set")
    q.add_argument("--dest", default="data/external/franka_kitchen", help="where to put it")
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

    p = sub.add_parser(
        "reference-data", help="collect what is missing of the six reference datasets (resumable)"
    )
    p.add_argument("--root", default="data/reference", help="where the six datasets live")
    p.add_argument("--scenarios", default="scenarios", help="the folder of train.yaml and train_multi.yaml")
    p.add_argument("--only", action="append", help="only this dataset (repeatable); default all six in order")
    p.add_argument("--workers", type=int, help="Ray workers (default 2; with an address, the cluster's CPUs)")
    p.add_argument("--address", help="Ray cluster address (default $RAY_ADDRESS)")
    p.add_argument("--status", action="store_true", help="only print the status and rewrite the README table")
    p.add_argument(
        "--pilot",
        action="store_true",
        help="collect each dataset's first 60 anchors under ROOT/pilot/ (the rates the estimates use)",
    )
    p.add_argument("--json", action="store_true", help="with --status: print JSON")
    p.add_argument(
        "--redo-failures",
        action="store_true",
        help="collect again, under this code, the units whose records blame the harness (every other record "
        "must come out the same)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_reference_data)

    p = sub.add_parser("stats", help="counts of a dataset")
    p.add_argument("dir", help="dataset directory")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--repair", action="store_true", help="skip corrupt shards (named in the output)")
    p.add_argument(
        "--check-positives",
        type=int,
        metavar="N",
        help="simulate N seeded positives (the anchor's attempt in its positive's scene) and keep the "
        "agreement in DIR/positive_check.json",
    )
    p.add_argument("--workers", type=int, default=1, help="--check-positives: local Ray workers")
    p.add_argument("--address", help="--check-positives: Ray cluster address")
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
        default="cpu",
        help="training scale: a methods.training.PROFILES name (reference: the shipped checkpoints' "
        "1 000 iterations, chosen by the learning curves; cpu; demo; paper)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of initialisation, split and batch order")
    p.add_argument("--epochs", type=int, help="epochs (default: the profile's)")
    p.add_argument(
        "--iterations", type=int, help="batches per epoch (default: the profile's; paper: one balanced pass)"
    )
    p.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto")
    _compile_argument(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser(
        "train-set", help="train methods x tasks x seeds as independent resumable jobs, and export each"
    )
    p.add_argument(
        "--methods", required=True, help="comma list of learned methods (learned: every built-in one)"
    )
    p.add_argument("--tasks", default="push,pull", help="comma list")
    p.add_argument("--seeds", required=True, help="comma list of training seeds, e.g. 1,2")
    p.add_argument("--data", default="data/reference", help="the folder of the six datasets")
    p.add_argument(
        "--export",
        default="checkpoints",
        help="a folder (seed 0 in it, seed K in seedK/) or a template naming {method}, {task} and {seed}",
    )
    p.add_argument("--runs", default="runs/train_set", help="the jobs' resumable training states (ignored)")
    p.add_argument("--profile", default="reference", help="training scale (methods.training.PROFILES)")
    p.add_argument("--epochs", type=int, help="epochs (default: the profile's)")
    p.add_argument("--iterations", type=int, help="batches per epoch (default: the profile's)")
    p.add_argument("--workers", type=int, default=2, help="jobs at a time on this machine (Ray)")
    p.add_argument("--address", help="Ray cluster address: a job per cluster slot of --threads cores")
    p.add_argument("--threads", type=int, default=1, help="torch threads (and cores) per job")
    p.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto")
    _compile_argument(p)
    p.add_argument("--quiet", action="store_true", help="no line per finished job")
    p.set_defaults(func=cmd_train_set)

    p = sub.add_parser("checkpoints", help="what each checkpoint of a folder is and how it was made")
    p.add_argument("dir", nargs="?", default="checkpoints", help="a folder of <method>_<task>.pt files")
    p.add_argument("--json", action="store_true", help="print a JSON list")
    p.add_argument(
        "--export", metavar="FILE", help="write a weights-only float16 copy of this training checkpoint"
    )
    p.add_argument(
        "--weights", choices=["last", "ema", "swa"], help="--export: keep these weights alone (default: all)"
    )
    p.add_argument("--out", help="--export: the file to write")
    p.set_defaults(func=cmd_checkpoints)

    p = sub.add_parser(
        "noise", help="training noise: runs of one method scored on frozen sets' labelled points"
    )
    p.add_argument("checkpoints", nargs="+", help="training checkpoint files (one per run)")
    p.add_argument("--task", choices=["push", "pull"], required=True)
    p.add_argument("--sets", nargs="+", default=["benchmarks/test", "benchmarks/novel"], help="frozen sets")
    p.add_argument("--out", default="results/reference/noise", help="folder of the tables")
    p.add_argument(
        "--weights",
        default="last,ema,swa",
        help="comma-separated weights of each checkpoint to score (default every one: last,ema,swa)",
    )
    p.add_argument("--workers", type=int, default=1, help="processes (Ray) that score scenes")
    p.add_argument("--scenes", type=int, help="only the first N scenes of each set (a quick look)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_noise)

    p = sub.add_parser(
        "reliance", help="how far learned methods' scores move when their environment input is made uniform"
    )
    p.add_argument("dir", help="a run directory of a frozen set (harness run benchmarks/...)")
    p.add_argument("--scenes", type=int, help="only the first N scenes of each task (the file says so)")
    p.add_argument("--workers", type=int, default=1, help="processes (Ray) that score scenes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_reliance)

    p = sub.add_parser("curves", help="learning curves: validation AP against samples seen, and the budget")
    p.add_argument("--data", default="data/reference", help="the folder of the six datasets")
    p.add_argument("--methods", default="ours,w2a_r,o2o", help="comma list of learned methods")
    p.add_argument("--tasks", default="push,pull", help="comma list")
    p.add_argument("--seeds", default="0,1", help="comma list of training seeds")
    p.add_argument("--step", type=int, default=STEP, help="batches per epoch: the first budget")
    p.add_argument(
        "--doublings",
        type=int,
        default=DOUBLINGS,
        help="budgets step, 2 step, ... (this many; default %(default)s)",
    )
    p.add_argument("--out", default="results/reference/learning_curves", help="table, plot and runs")
    p.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _compile_argument(p)
    p.add_argument(
        "--write-only",
        action="store_true",
        help="train nothing: rewrite the table, plot and budget from the runs so far (to commit progress)",
    )
    p.add_argument(
        "--export",
        metavar="DIR",
        help="train nothing: copy the seed-0 runs at the decided budget to DIR as reference checkpoints "
        "(weights only, float16)",
    )
    p.set_defaults(func=cmd_curves)

    p = sub.add_parser("run", help="evaluate methods on a scenario (the main job)")
    p.add_argument("scenario", help="scenario YAML file, or a frozen set's directory (harness freeze)")
    p.add_argument(
        "--methods",
        help="comma-separated method names, installed plugins or import paths, or `learned` (every "
        "built-in method that needs a checkpoint) or `all` (default: the scenario's)",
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
    p.add_argument(
        "--gallery",
        type=int,
        default=4,
        help="scenes drawn in index.html's gallery (chosen by the seed; 0: none)",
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
    p.add_argument(
        "--free-space-scenes",
        type=int,
        metavar="N",
        help="free-space labels (the occluder influence) only for scenes below index N; scenes labelled "
        "now at or above it cost a third (default: every scene)",
    )
    p.set_defaults(func=cmd_freeze)

    p = sub.add_parser("leaderboard", help="merge run directories of one benchmark into one table per task")
    p.add_argument("dirs", nargs="+", help="run directories (harness run --out)")
    p.add_argument("--out", default="results/LEADERBOARD.md", help="Markdown file (CSV and LaTeX beside it)")
    p.set_defaults(func=cmd_leaderboard)

    p = sub.add_parser("claims", help="the paper's claims checked on test and novel runs; REPRODUCTION.md")
    p.add_argument(
        "--test",
        nargs="+",
        help="run directory of the test split (harness run --out); more than one: one per training seed, "
        "the first holding every method",
    )
    p.add_argument("--novel", nargs="+", help="run directory (or one per training seed) of the novel split")
    p.add_argument(
        "--out", default="results/reference/REPRODUCTION.md", help="Markdown file (claims.json beside it)"
    )
    p.set_defaults(func=cmd_claims)

    p = sub.add_parser("recheck", help="simulate some scenes of a run again and compare with its results")
    p.add_argument("dir", help="run output directory (its cache or committed archive is compared)")
    p.add_argument("--scenes", help="comma-separated scene indices (default: --sample of them, seeded)")
    p.add_argument("--sample", type=int, default=4, help="scenes drawn from the scenario's seed")
    p.add_argument("--workers", type=int, default=1, help="local Ray workers (1: inline)")
    p.add_argument("--address", help="Ray cluster address")
    p.set_defaults(func=cmd_recheck)

    p = sub.add_parser(
        "report",
        help="regenerate tables, plots, index.html, the gallery and the recording of a run directory",
    )
    p.add_argument("dir", help="run output directory")
    p.add_argument("--replays", type=int, default=1, help="captured rollouts per method in the recording")
    p.add_argument("--gallery", type=int, help="scenes in the gallery (default: the run's)")
    p.add_argument(
        "--recording",
        action="store_true",
        help="write only DIR/recording.rrd, from the saved data (a clone of a committed run has none)",
    )
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("bench", help="measure every stage; writes results/BENCHMARKS.md")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--quick", action="store_true", help="small samples, nothing written (a smoke check)")
    p.add_argument(
        "--only",
        choices=BENCH_SECTIONS,
        help="only one section, spliced into the file: influence (train, test, novel x push, pull), "
        "agreement (the fixed attempt list, labelled; compared with --before), assets (an outside "
        "mesh folder, --folder), settle (the settling rule against the released 5 000 steps) or world "
        "(scene and attempt cost of commit --base against this checkout) or outside (push influence "
        "with an outside occluder folder against the same scenes' own occluders; --folder, or one written) "
        "or pipeline (a frozen scene's time split on --scenes novel scenes, and the reference pipeline "
        "in hours) or dense (dense scoring of one 10 000-point scene by commit --base against this checkout) "
        "or training (each learned method's training step, eager and through torch.compile, --threads) "
        "or mjcf (the Franka Kitchen's MJCF furniture, fetched with pip, against test.yaml's procedural "
        "cabinets: influence, free-space success and harness failures, push and pull)",
    )
    p.add_argument(
        "--scenario", default="scenarios/train_multi.yaml", help="--only settle/world: the scenario measured"
    )
    p.add_argument(
        "--scenes", type=int, help="--only settle/world/pipeline: scenes measured (default 100; pipeline: 2)"
    )
    p.add_argument(
        "--base", help="--only world/dense: the commit whose world or scoring is compared (git archive)"
    )
    p.add_argument(
        "--repeats",
        type=int,
        default=2,
        help="--only dense: fresh processes per side, method and threads; --only training: timed steps",
    )
    p.add_argument(
        "--threads",
        default="2",
        help="--only dense/training: comma-separated torch thread counts (default 2)",
    )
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
    p.add_argument(
        "--after",
        help="--only agreement: a label file of the changed code, labelled beside --before (same load): "
        "compared without labelling again",
    )
    p.set_defaults(func=cmd_bench)

    for name, command in sub.choices.items():
        command.description = DESCRIPTIONS[name]
        command.formatter_class = argparse.RawDescriptionHelpFormatter
    return parser


def _version() -> str:
    """The installed distribution's version (``unknown`` when run from an uninstalled tree)."""
    from importlib import metadata

    try:
        return metadata.version("envaware-bench")
    except metadata.PackageNotFoundError:
        return "unknown"


def _compile_argument(p: argparse.ArgumentParser) -> None:
    """``--compile`` of the commands that train (methods.training.compile_wanted decides ``auto``)."""
    p.add_argument(
        "--compile",
        choices=["auto", "on", "off"],
        default="auto",
        help="run the training step through torch.compile (same model, 0.6-0.95x the time; auto: "
        "runs of 200+ iterations where a C++ compiler, or Triton on CUDA, is found)",
    )
