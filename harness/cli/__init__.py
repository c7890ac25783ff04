"""The command line (``envaware-bench`` or ``python -m harness``): each subcommand calls one function.

- :mod:`harness.cli.parser`: the arguments of every subcommand;
- :mod:`harness.cli.commands` and :mod:`harness.cli.bench`: what each one does;
- :mod:`harness.cli.descriptions`: each one's long text, shared by ``--help`` and docs/CLI.md;
- :mod:`harness.cli.docs`: docs/CLI.md, generated (``python -m harness.cli.docs``).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from harness.cli.parser import build_parser
from harness.errors import HarnessError

__all__ = ["build_parser", "main"]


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
