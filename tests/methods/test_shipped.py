"""The shipped checkpoints (the embedded default of `harness run`) load and score in a fresh process.

One fresh process loads every checkpoint in turn (each is its own test below): a process per
checkpoint would spend most of its time importing torch.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from harness.evaluation.run import CHECKPOINTS
from methods.registry import METHODS
from tests.conftest import ROOT

LEARNED = [name for name, row in METHODS.items() if row.needs_training]

SCRIPT = """
import numpy as np, sys, traceback
from harness.evaluation.run import load_method
from harness.world.observation import Observation

def check(name, task, ckpts):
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
                      occluder=np.where(np.arange(n) < 2000, -1, 0).astype(np.int16),
                      link_names=("base", "door"))
    scores = method.score(obs, np.array([-0.8, 0.0, 0.0]), task, np.arange(0, 2000, 100))
    assert scores.shape == (20,) and np.all((scores >= 0) & (scores <= 1)), scores

ckpts, pairs = sys.argv[1], sys.argv[2:]
for pair in pairs:
    name, task = pair.split("/")
    try:
        check(name, task, ckpts)
        print("ok", name, task, flush=True)
    except Exception:
        print("failed", name, task, traceback.format_exc().replace(chr(10), " | "), flush=True)
"""

PAIRS = [(name, task) for name in LEARNED for task in ("push", "pull")]


@pytest.fixture(scope="module")
def loaded() -> subprocess.CompletedProcess:
    """One fresh process that loads and scores every shipped checkpoint (the repo's checkpoints/)."""
    return subprocess.run(
        [sys.executable, "-c", SCRIPT, str(CHECKPOINTS), *(f"{name}/{task}" for name, task in PAIRS)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.parametrize("task", ["push", "pull"])
@pytest.mark.parametrize("name", LEARNED)
def test_shipped_checkpoint_loads_and_scores(loaded, name, task):
    path = CHECKPOINTS / f"{name}_{task}.pt"
    if not path.is_file():
        pytest.fail(f"{path} is missing: the embedded default needs it (see checkpoints/README.md)")
    assert loaded.returncode == 0, loaded.stderr[-2000:]
    lines = [line for line in loaded.stdout.splitlines() if line.split(" ")[1:3] == [name, task]]
    assert lines == [f"ok {name} {task}"], lines or loaded.stdout[-2000:]
