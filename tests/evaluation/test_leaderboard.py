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


def _write_run(out, seed: int, names: tuple[str, ...], train_seed: int | None = None):
    """A run of 8 synthetic scenes; ``train_seed``: W2A's scores come from a checkpoint of that seed."""
    scenario = load_scenario(SCENARIOS / "smoke.yaml").model_copy(
        update={"scenes": 8, "seed": seed, "task": "push"}
    )
    rng = np.random.default_rng(seed if train_seed is None else 100 + train_seed)
    per_task = {"push": [_scene(i, rng) for i in range(8)]}
    for scene in per_task["push"]:
        scene["methods"] = {n: scene["methods"][n] for n in names}
        if train_seed is not None and "w2a" in names:
            scene["methods"]["w2a"]["inputs"] = {"checkpoint": f"seed{train_seed}/w2a_push.pt", "sha256": "x"}
            scene["methods"]["w2a"]["meta"] = {"config": {"train": {"seed": train_seed}}}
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
    assert "-" in random_row.split("|")[5]
    assert random_row.split("|")[2].strip() == "–"  # no checkpoint, no training seed
    assert (tmp_path / "LEADERBOARD.csv").is_file() and (tmp_path / "LEADERBOARD.tex").is_file()


def test_another_seed_of_the_same_scenario_is_refused(tmp_path):
    a = _write_run(tmp_path / "a", 7, ("random",))
    b = _write_run(tmp_path / "b", 8, ("w2a",))
    with pytest.raises(HarnessError, match="seed 7 vs 8.*not the same benchmark"):
        leaderboard([a, b], tmp_path / "L.md")


def test_a_directory_without_results_is_named(tmp_path):
    with pytest.raises(HarnessError, match="no results.json"):
        leaderboard([tmp_path], tmp_path / "L.md")


def test_runs_of_one_method_with_other_training_seeds_are_one_row_over_seeds(tmp_path):
    """Three runs of W2A's seeds 0-2 (and Random in the first): one W2A row, the mean of its seeds'
    values with an interval over seeds and scenes, and Random's difference to it over both."""
    import json

    runs = [_write_run(tmp_path / "s0", 7, ("random", "w2a"), train_seed=0)]
    runs += [_write_run(tmp_path / f"s{k}", 7, ("w2a",), train_seed=k) for k in (1, 2)]
    out = tmp_path / "LEADERBOARD.md"
    leaderboard(runs, out)
    rows = [
        line.split("|") for line in out.read_text().splitlines() if line.startswith(("| W2A", "| Random"))
    ]
    assert [r[1].strip() for r in rows] == ["W2A", "Random"]  # one row per method, no run names
    assert rows[0][2].strip() == "3 (0, 1, 2)" and rows[1][2].strip() == "–"
    aps = [json.loads((r / "results.json").read_text())["metrics"]["w2a"]["push"]["ap"] for r in runs]
    assert rows[0][4].strip().startswith(f"{100 * np.mean(aps):.2f} [")
    assert " * vs W2A" in rows[1][5]


def test_the_same_seed_twice_stays_two_rows_named_by_their_runs(tmp_path):
    runs = [_write_run(tmp_path / d, 7, ("w2a",), train_seed=0) for d in ("a", "b")]
    out = tmp_path / "LEADERBOARD.md"
    leaderboard(runs, out)
    rows = [line for line in out.read_text().splitlines() if line.startswith("| W2A")]
    assert len(rows) == 2 and all("1 (0)" in r for r in rows)
    assert any(str(tmp_path / "a") in r or "/a)" in r for r in rows)
