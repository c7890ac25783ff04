"""Shared fixtures."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
COLLECT_LIMIT = 6
"""Units (anchors with their pairs) of the small push collection the collection tests share."""


def smoke_variant(directory: Path, name: str, overrides: str) -> Path:
    """Write ``directory/<name>.yaml``: scenarios/smoke.yaml with the YAML lines ``overrides`` on top.

    The tests that need a cut-down or altered smoke scenario (fewer scenes, one task, another
    occluder source) write it through this instead of each spelling out the include.
    """
    path = directory / f"{name}.yaml"
    path.write_text(f"include: {SCENARIOS / 'smoke.yaml'}\n{overrides}")
    return path


@pytest.fixture
def write_yaml(tmp_path: Path):
    """Write a YAML text to a file in tmp_path and return its path."""

    def _write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return _write


def labelled_scene(index: int, labels: list[int], methods: dict) -> dict:
    """A per-scene evaluation result as ``harness run`` caches it (one occluder, no simulation)."""
    return {
        "scene": index,
        "task": "push",
        "failed": None,
        "occluders": 1,
        "occluder_categories": ["jar"],
        "labels": [
            {"point": k, "label": y, "reason": "success" if y else "no_motion", "robot": 0}
            for k, y in enumerate(labels)
        ],
        "methods": methods,
    }


def collect_command(scenario: Path, out: Path, *extra: str) -> list[str]:
    """``harness collect`` of push units of ``scenario`` into ``out``, stopped after COLLECT_LIMIT."""
    return [
        sys.executable, "-m", "harness", "collect", str(scenario), "--task", "push", "--out", str(out),
        "--limit", str(COLLECT_LIMIT), "--quiet", *extra,
    ]  # fmt: skip


@pytest.fixture(scope="session")
def tiny(tmp_path_factory) -> Path:
    """A scenario like smoke.yaml with two anchors per scene (more, faster units)."""
    return smoke_variant(
        tmp_path_factory.mktemp("scn"), "tiny", "name: tiny\ncollection:\n  anchors_per_scene: 2\n"
    )


@pytest.fixture(scope="session")
def straight(tiny, tmp_path_factory) -> Path:
    """One inline collection of ``tiny``, the reference the resumed, 2-worker and cluster ones must equal.

    Session-scoped: tests/data and tests/test_cluster.py compare against the same one instead of
    simulating it twice. Tests only read it.
    """
    out = tmp_path_factory.mktemp("straight") / "ds"
    proc = subprocess.run(collect_command(tiny, out), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return out
