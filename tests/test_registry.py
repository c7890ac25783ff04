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
    rows = lines[1:-1]  # a header line, then one line per method: its table title first
    assert len(rows) == len(NAMES)
    for line, name in zip(rows, NAMES, strict=True):
        row = registry.METHODS[name]
        assert line.startswith(row.title) and f" {name} " in line and row.paper in line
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
    assert props.shape == (5,) and np.all(s1[props] > 0.5) and len(set(props.tolist())) == 5
    best = method.propose(obs, None, "push", np.random.default_rng(1), n=2, threshold=1.0)
    assert best.tolist() == np.argsort(-s1)[:2].tolist()


def test_proposals_are_distinct_points():
    """Confident points first (without replacement), then the best-scored others; never a repeat."""
    from methods.base import distinct_proposals

    cands = np.array([10, 11, 12, 13, 14, 15])
    scores = np.array([0.9, 0.1, 0.8, 0.3, 0.2, 0.4])
    got = distinct_proposals(cands, scores, np.random.default_rng(0), n=4, threshold=0.5)
    assert sorted(got[:2].tolist()) == [10, 12] and got[2:].tolist() == [15, 13]
    everything = distinct_proposals(cands, scores, np.random.default_rng(0), n=20, threshold=0.5)
    assert sorted(everything.tolist()) == cands.tolist()
    rrt = registry.method_class("rrt_ca")()
    picks = rrt.propose(_obs(), None, "push", np.random.default_rng(0), n=80, threshold=0.5)
    assert len(picks) == len(set(picks.tolist())) == 50


def test_the_keywords_all_and_learned_stand_for_the_built_in_methods_and_those_with_checkpoints():
    from methods.registry import METHODS, resolve_methods

    learned, errors = resolve_methods(["learned"])
    assert not errors and learned == [n for n in METHODS if METHODS[n].needs_training]
    assert "random" not in learned and "rrt_ca" not in learned and "ours" in learned
    assert resolve_methods(["all", "ours"])[0] == list(METHODS)  # no method twice
