"""The method registry: names, aliases, did-you-mean, lazy import."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from harness.errors import HarnessError
from harness.world.observation import Observation
from methods import registry
from tests.conftest import ROOT

NAMES = ["w2a", "w2a_r", "o2o", "o2o_m", "ours_no_of", "ours_no_cl", "ours", "rrt_ca", "random"]


def test_nine_names():
    assert list(registry.METHODS) == NAMES


def test_aliases_and_did_you_mean():
    assert registry.canonical_name("W2A-R") == "w2a_r"
    with pytest.raises(HarnessError, match="did you mean 'ours'"):
        registry.canonical_name("ourss")


def test_cli_methods_lists_all_without_torch():
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from harness.cli import main; main(['methods']);print('torch' in sys.modules)",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=True,
    )
    lines = out.stdout.strip().splitlines()
    assert [line.split()[0] for line in lines[:-1]] == NAMES
    assert lines[-1] == "False"


def _obs(n: int = 50) -> Observation:
    rng = np.random.default_rng(0)
    return Observation(
        xyz=rng.normal(size=(n, 3)).astype(np.float32),
        normal=np.tile(np.array([[-1, 0, 0]], np.float32), (n, 1)),
        segment=np.ones(n, np.int8),
        link=np.zeros(n, np.int16),
        occluder=np.full(n, -1, np.int16),
        link_names=("door",),
    )


def test_random_method_scores_and_proposes():
    cls = registry.method_class("random")
    method = cls()
    obs = _obs()
    points = np.arange(len(obs))
    s1 = method.score(obs, None, "push", points)
    assert s1.shape == (50,) and np.all((0 <= s1) & (s1 <= 1))
    assert np.array_equal(s1, method.score(obs, np.zeros(3), "push", points))
    props = method.propose(obs, None, "push", np.random.default_rng(1), n=5, threshold=0.5)
    assert props.shape == (5,) and np.all(s1[props] > 0.5)
    best = method.propose(obs, None, "push", np.random.default_rng(1), n=2, threshold=1.0)
    assert np.all(best == np.argmax(s1))
