"""The leaderboard: runs of one benchmark merged, paired differences, other benchmarks refused."""

from __future__ import annotations

import numpy as np
import pytest

from harness.errors import HarnessError
from harness.evaluation import report
from harness.evaluation.leaderboard import leaderboard
from harness.scenario import load_scenario
from tests.conftest import ROOT, SCENARIOS, labelled_scene


def _scene(index: int, rng: np.random.Generator) -> dict:
    y = np.array([k % 2 for k in range(10)], dtype=float)
    methods = {
        "random": {
            "scores": rng.random(10).tolist(),
            "sma": [{"point": p, "label": int(rng.random() < 0.2), "reason": "x"} for p in range(4)],
        },
        "w2a": {  # a method that ranks the labelled points almost perfectly
            "scores": np.clip(0.8 * y + 0.2 * rng.random(10), 0, 1).tolist(),
            "sma": [{"point": p, "label": int(rng.random() < 0.9), "reason": "x"} for p in range(4)],
        },
    }
    return labelled_scene(index, [int(v) for v in y], methods)


def _write_run(out, seed: int, names: tuple[str, ...]):
    scenario = load_scenario(SCENARIOS / "smoke.yaml").model_copy(
        update={"scenes": 8, "seed": seed, "task": "push"}
    )
    rng = np.random.default_rng(seed)
    per_task = {"push": [_scene(i, rng) for i in range(8)]}
    for scene in per_task["push"]:
        scene["methods"] = {n: scene["methods"][n] for n in names}
    results = report.aggregate(scenario, names, per_task, checkpoints=ROOT / "checkpoints", seconds=0.0)
    out.mkdir()
    report.write_all(results, per_task, out, rerun=False, scenario=scenario)
    return out


def test_runs_of_one_benchmark_merge_with_paired_differences(tmp_path):
    a = _write_run(tmp_path / "a", 7, ("random",))
    b = _write_run(tmp_path / "b", 7, ("w2a",))
    out = tmp_path / "LEADERBOARD.md"
    leaderboard([a, b], out)
    text = out.read_text()
    lines = [line for line in text.splitlines() if line.startswith("| W2A") or line.startswith("| Random")]
    assert lines[0].startswith("| W2A") and len(lines) == 2  # best AP first
    random_row = lines[1]
    assert "vs W2A" in random_row and " * vs W2A" in random_row  # significantly behind, paired
    assert "-" in random_row.split("|")[4]
    assert (tmp_path / "LEADERBOARD.csv").is_file() and (tmp_path / "LEADERBOARD.tex").is_file()


def test_another_seed_of_the_same_scenario_is_refused(tmp_path):
    a = _write_run(tmp_path / "a", 7, ("random",))
    b = _write_run(tmp_path / "b", 8, ("w2a",))
    with pytest.raises(HarnessError, match="seed 7 vs 8.*not the same benchmark"):
        leaderboard([a, b], tmp_path / "L.md")


def test_a_directory_without_results_is_named(tmp_path):
    with pytest.raises(HarnessError, match="no results.json"):
        leaderboard([tmp_path], tmp_path / "L.md")
