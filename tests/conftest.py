"""Shared fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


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
