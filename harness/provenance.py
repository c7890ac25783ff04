"""Where a result came from: the code version and the package versions recorded with it."""

from __future__ import annotations

import subprocess
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("torch", "sapien", "mani-skill", "ompl", "rerun-sdk", "numpy", "scikit-learn", "ray")


def code_version() -> str:
    """``git rev-parse HEAD`` of the harness checkout, or ``unknown`` outside one."""
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def package_versions() -> dict[str, str]:
    """Installed versions of the stack's main packages."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


def display_path(path: str | Path) -> str:
    """A path as results quote it: relative to the repository when inside it, else absolute.

    Committed tables must not carry the absolute path of the machine that made them.
    """
    p = Path(path).resolve()
    try:
        return str(p.relative_to(ROOT))
    except ValueError:
        return str(p)


def resolve_display_path(text: str | Path) -> Path:
    """The path a :func:`display_path` string names (relative ones are below the repository)."""
    p = Path(text)
    return p if p.is_absolute() else ROOT / p
