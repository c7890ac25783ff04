"""`--address`: a real Ray head on loopback runs a harness run like the inline path.

The head is the session's ``ray_head`` (tests/conftest.py). The inline reference is the session's
smoke run: scene 0 of a one-scene variant (the same scene: a scene is drawn from the seed and its
index alone) must come back from the cluster exactly as the inline run simulated it.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.evaluation.recheck import IGNORED
from tests.conftest import harness_run, smoke_variant

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def one_scene(tmp_path_factory) -> Path:
    """smoke.yaml with one scene: push and pull still give the two workers a scene each."""
    return smoke_variant(tmp_path_factory.mktemp("scn"), "one_scene", "name: one_scene\nscenes: 1\n")


def _scene(out: Path, task: str) -> dict:
    """Scene 0's result for ``task`` less what depends on the process (timings, machine) or names the
    scenario (the spec's ``scenario`` label)."""
    scene = json.loads((out / "cache" / task / "scene_0000.json").read_text())
    scene["spec"].pop("scenario")
    methods = {
        name: {k: v for k, v in scene["methods"][name].items() if k not in IGNORED}
        for name in ("random", "rrt_ca")
    }
    return {"spec": scene["spec"], "labels": scene["labels"], "inputs": scene["inputs"], "methods": methods}


def test_harness_run_through_address_equals_inline(ray_head, one_scene, smoke_runs, tmp_path):
    out = tmp_path / "remote"
    empty = tmp_path / "no_checkpoints"
    empty.mkdir()
    proc = harness_run(one_scene, out, empty, "random,rrt_ca", "--address", ray_head, "--workers", "2")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (out / "predictions.parquet").is_file()
    for task in ("push", "pull"):
        assert _scene(out, task) == _scene(smoke_runs[0], task), task
