"""The command reference (docs/CLI.md), generated from the argument parser so that it cannot drift.

``python -m harness.cli.docs`` rewrites docs/CLI.md; tests/test_cli_docs.py checks that the
committed file is current.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from harness.cli.descriptions import DESCRIPTIONS
from harness.cli.parser import build_parser

EXTRA: dict[str, str] = {
    "Your own method": """\
Anywhere a method name is accepted (`--methods`, a scenario's `methods:`, `harness train`), an
import path `package.module:Class` works too, and installed packages can register methods under
the entry-point group `envaware_bench.methods`. `docs/ADDING_A_METHOD.md` takes you from zero to
a row in the tables with the example plugin in `examples/my_method/`.
""",
    "Figures of the world": """\
`python -m harness.world.figures --scenario scenarios/train.yaml scenarios/test.yaml
scenarios/novel.yaml --influence DIR...` writes `results/figures/world_views.png` (top and side
views with the robot, its reach and the occluders) and `results/figures/influence_map.png`
(where removing the occluders flips labels, from `influence --out` directories).
""",
}
"""Sections of docs/CLI.md that belong to no single subcommand."""

WIDTH = 100
"""Columns of the generated usage blocks (fixed, so the file does not depend on the terminal)."""
OUT = Path(__file__).resolve().parents[2] / "docs" / "CLI.md"


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommand parsers of ``parser``, in the order they were added."""
    for action in parser._actions:  # argparse keeps no public list of subparsers
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _options(parser: argparse.ArgumentParser) -> str:
    """``parser``'s usage and options as ``--help`` prints them, less the description."""
    description, parser.description = parser.description, None
    try:
        return parser.format_help().rstrip()
    finally:
        parser.description = description


def render() -> str:
    """docs/CLI.md: every subcommand's description and its usage, then the extra sections."""
    previous = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(WIDTH)
    try:
        parser = build_parser()
        lines = [
            "# Command reference",
            "",
            "Generated from the argument parser by `python -m harness.cli.docs` (a test checks that it is",
            "current). Every command is `envaware-bench COMMAND ...`, the same as `python -m harness COMMAND",
            "...`; bad input exits with code 2 and a message naming the file, the field and the fix.",
            "",
        ]
        for name, sub in _subparsers(parser).items():
            lines += [f"## `{name}`", "", DESCRIPTIONS[name], "", "```", _options(sub), "```", ""]
            for child_name, child in _subparsers(sub).items():
                lines += [f"### `{name} {child_name}`", "", "```", _options(child), "```", ""]
        for title, body in EXTRA.items():
            lines += [f"## {title}", "", body, ""]
        return "\n".join(lines).rstrip() + "\n"
    finally:
        if previous is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = previous


def main() -> None:
    """Rewrite docs/CLI.md."""
    OUT.write_text(render())
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
