"""What the package ships besides code: the scenarios and the checkpoints, from a checkout or a wheel.

In a checkout they are the top-level ``scenarios/`` and ``checkpoints/`` folders, the one
source. A wheel carries copies of them under ``harness/_shipped/`` (setup.py's build step copies
them at build time, so the repository holds no second copy). Scenarios resolve by name
(``novel`` or ``novel.yaml``) wherever a scenario file is expected, and in ``include:``.
"""

from __future__ import annotations

import os
from pathlib import Path

from harness.errors import did_you_mean
from harness.provenance import ROOT

PACKAGED = Path(__file__).resolve().parent / "_shipped"
"""Where a wheel keeps its copies of scenarios/ and checkpoints/."""
CHECKPOINTS_ENV_VAR = "ENVAWARE_CHECKPOINTS"
"""The environment variable naming a checkpoints folder (``--checkpoints`` overrides it)."""


def in_checkout() -> bool:
    """Whether this code runs from a source checkout (its pyproject.toml and scenarios/ beside it)."""
    return (ROOT / "pyproject.toml").is_file() and (ROOT / "scenarios").is_dir()


def shipped_dir(kind: str) -> Path:
    """The folder of shipped ``scenarios`` or ``checkpoints``: the checkout's, else the wheel's."""
    return ROOT / kind if in_checkout() else PACKAGED / kind


def scenario_names() -> list[str]:
    """Names of the shipped scenarios (file stems), sorted."""
    return sorted(p.stem for p in shipped_dir("scenarios").glob("*.yaml"))


def find_scenario(name: str | Path) -> Path | None:
    """The shipped scenario a bare name (``novel``, ``novel.yaml``) names, or None.

    Anything with a folder in it is a path, never a name.
    """
    text = str(name)
    if not text or "/" in text or os.sep in text:
        return None
    stem = text[:-5] if text.endswith(".yaml") else text
    path = shipped_dir("scenarios") / f"{stem}.yaml"
    return path if path.is_file() else None


def unknown_scenario_hint(name: str | Path) -> str:
    """The tail of a "no such scenario" error: the shipped names (and the closest one)."""
    stem = Path(str(name)).name.removesuffix(".yaml")
    names = scenario_names()
    return f"; shipped scenarios: {', '.join(names)}{did_you_mean(stem, names)}" if names else ""


def default_checkpoints() -> Path:
    """The checkpoints ``harness run`` loads by default: ``$ENVAWARE_CHECKPOINTS``, else the shipped ones."""
    env = os.environ.get(CHECKPOINTS_ENV_VAR)
    return Path(env).expanduser() if env else shipped_dir("checkpoints")
