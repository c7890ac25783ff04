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
    """Validate scenario files; print one line per file."""
    from harness.scenario import load_scenario

    failed = 0
    for path in args.files:
        try:
            scenario = load_scenario(path)
        except HarnessError as exc:
            print(str(exc), file=sys.stderr)
            failed += 1
            continue
        occ = scenario.occluders
        print(
            f"{path}: ok ({scenario.name} v{scenario.version}, task {scenario.task}, "
            f"{scenario.scenes} scenes, occluders {occ.count_range()} of "
            f"{','.join(occ.category_list())} [{occ.split}], seed {scenario.seed})"
        )
    return 2 if failed else 0


def cmd_methods(args: argparse.Namespace) -> int:
    """List the registered methods."""
    from methods.registry import METHODS

    if args.json:
        rows = [
            {"name": m.name, "title": m.title, "family": m.family, "needs_training": m.needs_training,
             "data": m.data}
            for m in METHODS.values()
        ]
        print(json.dumps(rows))
        return 0
    for m in METHODS.values():
        training = "needs training" if m.needs_training else "no training"
        print(f"{m.name:<11} {m.title:<12} family={m.family:<9} {training:<15} data={m.data}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="python -m harness",
        description="envaware-bench: environment-aware affordance under occlusion",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("validate", help="check scenario files")
    p.add_argument("files", nargs="+", help="scenario YAML files")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("methods", help="list the registered methods")
    p.add_argument("--json", action="store_true", help="print a JSON list")
    p.set_defaults(func=cmd_methods)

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
