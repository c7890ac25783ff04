"""The command line (``envaware-bench`` or ``python -m harness``): each subcommand calls one function.

- :mod:`harness.cli.parser`: the arguments of every subcommand;
- :mod:`harness.cli.commands` and :mod:`harness.cli.bench`: what each one does;
- :mod:`harness.cli.descriptions`: each one's long text, shared by ``--help`` and docs/CLI.md;
- :mod:`harness.cli.docs`: docs/CLI.md, generated (``python -m harness.cli.docs``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from harness.cli.parser import build_parser
from harness.errors import HarnessError

__all__ = ["build_parser", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code (2 for bad input)."""
    called = Path(sys.argv[0]).name
    args = build_parser("envaware-bench" if called == "envaware-bench" else "python -m harness").parse_args(
        argv
    )
    _shipped_names(args)
    try:
        return int(args.func(args) or 0)
    except HarnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def _shipped_names(args: argparse.Namespace) -> None:
    """Scenario arguments that name no file here but a shipped scenario become that file's path.

    Done once, here, so that every command (and every worker, which gets the resolved path) sees
    a file path.
    """
    from harness.shipped import find_scenario

    def resolve(value: str) -> str:
        if Path(value).exists():
            return value
        found = find_scenario(value)
        return str(found) if found is not None else value

    if isinstance(getattr(args, "scenario", None), str):
        args.scenario = resolve(args.scenario)
    if args.command == "validate":
        args.files = [resolve(f) for f in args.files]
