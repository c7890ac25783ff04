"""docs/CLI.md is generated from the argument parser; the committed file must be current."""

from __future__ import annotations

from harness.cli import build_parser
from harness.cli.descriptions import DESCRIPTIONS
from harness.cli.docs import OUT, _subparsers, render


def test_every_subcommand_has_a_description():
    assert set(_subparsers(build_parser())) == set(DESCRIPTIONS)


def test_committed_reference_is_current():
    assert OUT.read_text() == render(), "docs/CLI.md is stale: run python -m harness.cli.docs"


def test_console_script_is_the_cli():
    import tomllib

    from tests.conftest import ROOT

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"envaware-bench": "harness.cli:main"}
