"""The shipped checkpoints (the embedded default of `harness run`) load and score in a fresh process."""

from __future__ import annotations

import subprocess
import sys

import pytest

from harness.evaluation.run import CHECKPOINTS
from methods.registry import METHODS
from tests.conftest import ROOT

LEARNED = [name for name, row in METHODS.items() if row.needs_training]

SCRIPT = """
import numpy as np, sys
from harness.evaluation.run import load_method
from harness.world.observation import Observation
name, task, ckpts = sys.argv[1:4]
method, meta, missing = load_method(name, task, ckpts)
assert missing is None, missing
assert meta["method"] == name and meta["task"] == task, meta
rng = np.random.default_rng(0)
n = 3000
xyz = rng.uniform(-0.5, 0.5, (n, 3)).astype(np.float32)
xyz[:, 2] += 0.5
obs = Observation(xyz=xyz, normal=np.tile(np.float32([[-1, 0, 0]]), (n, 1)),
                  segment=np.where(np.arange(n) < 2000, 1, 3).astype(np.int8),
                  link=np.where(np.arange(n) < 2000, 1, -1).astype(np.int16),
                  occluder=np.where(np.arange(n) < 2000, -1, 0).astype(np.int16), link_names=("base", "door"))
scores = method.score(obs, np.array([-0.8, 0.0, 0.0]), task, np.arange(0, 2000, 100))
assert scores.shape == (20,) and np.all((scores >= 0) & (scores <= 1)), scores
print("ok", name, task)
"""


@pytest.mark.parametrize("task", ["push", "pull"])
@pytest.mark.parametrize("name", LEARNED)
def test_shipped_checkpoint_loads_and_scores(name, task):
    path = CHECKPOINTS / f"{name}_{task}.pt"
    if not path.is_file():
        pytest.fail(f"{path} is missing: the embedded default needs it (see checkpoints/README.md)")
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, name, task, str(CHECKPOINTS)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert f"ok {name} {task}" in out.stdout
