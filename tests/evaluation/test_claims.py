"""The paper's claims: comparisons decided by paired intervals, verdicts, the paper's numbers, the file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.errors import HarnessError
from harness.evaluation import claims, tables
from harness.evaluation.leaderboard import Run

ROOT = Path(__file__).resolve().parents[2]
NAMES = ("w2a", "w2a_r", "o2o", "o2o_m", "ours_no_of", "ours_no_cl", "ours", "rrt_ca")


def _run(skill: dict[str, float], scenes: int = 30, seed: int = 5) -> Run:
    """A synthetic run: each method's scores separate the labels by ``skill`` (0: noise), and its
    rollouts succeed with probability ``skill``; the same labels and scenes for every method."""
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 2, size=(scenes, 20))
    preds, rolls = [], []
    for name, s in skill.items():
        noise = np.random.default_rng([ord(ch) for ch in name]).random((scenes, 20))
        for task in claims.TASKS:
            for scene in range(scenes):
                if name != "rrt_ca":
                    for k in range(20):
                        score = (1 - s) * noise[scene, k] + s * labels[scene, k]
                        preds.append((name, task, scene, k, score, int(labels[scene, k]), True))
                wins = np.random.default_rng([scene, len(name)]).random(4) < s
                rolls += [(name, task, scene, k, int(w)) for k, w in enumerate(wins)]
    p = pd.DataFrame(preds, columns=["method", "task", "scene", "k", "score", "label", "balanced"])
    r = pd.DataFrame(rolls, columns=["method", "task", "scene", "k", "label"])
    metrics = {n: {t: {"title": n} for t in claims.TASKS} for n in skill}
    results = {"scenario": {"seed": seed}, "methods": list(skill), "metrics": metrics}
    return Run(directory=Path("synthetic"), results=results, predictions=p, rollouts=r)


def _seeded(run: Run, seed: int, names: tuple[str, ...] | None = None) -> Run:
    """``run`` as a run of training seed ``seed``'s checkpoints (of ``names``; every learned method)."""
    keep = [n for n in run.results["methods"] if names is None or n in names]
    ck = {n: {t: {"config": {"train": {"seed": seed}}} for t in claims.TASKS} for n in keep if n != "rrt_ca"}
    results = {**run.results, "methods": keep, "checkpoints": ck}
    p, r = run.predictions, run.rollouts
    return Run(Path(f"seed{seed}"), results, p[p["method"].isin(keep)], r[r["method"].isin(keep)])


def _by_key(checked: dict) -> dict:
    return {c["key"]: c for c in checked["claims"]}


def test_a_method_far_ahead_confirms_and_far_behind_contradicts():
    ahead = _run({n: (0.9 if n == "ours" else 0.1) for n in NAMES})
    found = _by_key(claims.check({"novel": ahead, "test": ahead}, {"novel": 200, "test": 200}))
    assert found["ours_best_novel"]["verdict"] == "confirmed"
    assert (
        found["ours_best_novel"]["counts"]["confirmed"] == 24 == found["ours_best_novel"]["paper_direction"]
    )
    assert found["contrastive_learning"]["verdict"] == "confirmed"
    behind = _run({n: (0.1 if n == "ours" else 0.9) for n in NAMES})
    found = _by_key(claims.check({"novel": behind}, {"novel": 200}))
    assert (
        found["ours_best_novel"]["verdict"] == "contradicted"
        and found["ours_best_novel"]["paper_direction"] == 0
    )
    # the test split was not given: its comparisons are not run, and no claim resting on it is confirmed
    assert found["contrastive_learning"]["counts"]["not run"] == 6


def test_equal_methods_are_undecided_and_the_check_repeats():
    same = _run({n: 0.5 for n in NAMES})
    checked = claims.check({"novel": same}, {"novel": 200})
    for c in checked["claims"]:
        assert c["verdict"] in {"undecided", "not run"}, c["key"]
    # the same run, the same intervals: each comparison draws from its own seeded stream
    assert claims.check({"novel": same}, {"novel": 200}) == checked


def test_verdict_rules():
    assert claims.verdict_of({"delta": 0.1, "ci": [0.01, 0.2]}) == "confirmed"
    assert claims.verdict_of({"delta": -0.1, "ci": [-0.2, -0.01]}) == "contradicted"
    assert claims.verdict_of({"delta": 0.0, "ci": [0.0, 0.0]}) == "undecided"
    assert claims.verdict_of(None) == "not run"
    assert claims.claim_verdict(["confirmed", "not run"]) == "undecided"
    assert claims.claim_verdict(["confirmed", "contradicted", "undecided"]) == "contradicted"
    assert claims.claim_verdict(["not run"]) == "not run"


def test_the_paper_numbers_are_its_tables():
    # the paper's Table 2: Ours 76.11 / 83.58, W2A 62.80 / 47.07 on novel push; Table 1: push 43.52, 23.65
    c = claims.Comparison("ours", "w2a", "f_score", "push", "novel")
    assert c.paper_delta() == pytest.approx(13.31)
    assert claims.Comparison("ours", "w2a", "ap", "push", "novel").paper_delta() == pytest.approx(36.51)
    assert claims.Comparison("ours", "rrt_ca", "sma", "push", "test").paper_delta() == pytest.approx(19.87)
    assert claims.Comparison("rrt_ca", "w2a", "ap", "push", "test").paper_delta() is None
    # every claim holds in the paper's own numbers (where the paper has one)
    for claim in claims.CLAIMS:
        for comparison in claim.comparisons:
            delta = comparison.paper_delta()
            assert delta is None or delta > 0, (claim.key, comparison)


def test_scenes_needed_shrink_as_one_over_sqrt_n():
    assert tables.scenes_for(0.06, 100) == 400
    assert tables.scenes_for(0.01, 100) == 100
    wide = {"low": -0.07, "high": 0.05}  # half-width 0.06 on push, 0.02 on pull
    narrow = {"low": -0.01, "high": 0.03}
    results = {
        "scenario": {"scenes": 100},
        "differences": {
            "ours": {
                "push": {"ap": {"ci": list(wide.values())}},
                "pull": {"ap": {"ci": list(narrow.values())}},
            }
        },
    }
    assert tables.sizing(results) == "push: about 400 scenes for ±3"


def test_unknown_split_is_refused():
    with pytest.raises(HarnessError, match="unknown split"):
        claims.check({"val": _run({"ours": 0.5})}, {"val": 10})


def test_the_committed_novel_run_gives_a_reproduction_file(tmp_path):
    out = tmp_path / "REPRODUCTION.md"
    checked = claims.write({"novel": ROOT / "results" / "novel"}, out, "test")
    text = out.read_text()
    assert "## The claims" in text and "novel categories" in text
    assert "| `data/reference/train_push` | scenarios/train.yaml, push, Panda at R" in text  # its manifest
    assert "Budget (results/reference/learning_curves/learning_curves.json" in text  # the curves' choice
    stored = json.loads((tmp_path / "claims.json").read_text())
    assert stored == json.loads(json.dumps(checked))
    for claim in stored["claims"]:
        assert sum(claim["counts"].values()) == len(claim["comparisons"])


def test_runs_of_several_seeds_decide_over_seeds_and_say_what_each_seed_alone_decides():
    """Seeds 0 and 1 put Ours far ahead, seed 2 far behind: the claim over seeds is no longer
    confirmed, and each seed alone says which way it went."""
    ahead = {n: (0.9 if n == "ours" else 0.1) for n in NAMES}
    behind = {n: (0.1 if n == "ours" else 0.9) for n in NAMES}
    learned = tuple(n for n in NAMES if n != "rrt_ca")
    runs = [_seeded(_run(ahead), 0), _seeded(_run(ahead), 1, learned), _seeded(_run(behind), 2, learned)]
    found = _by_key(claims.check({"novel": runs}, {"novel": 50}))
    claim = found["ours_best_novel"]
    assert claim["per_seed_verdicts"] == {"0": "confirmed", "1": "confirmed", "2": "contradicted"}
    assert claim["verdict"] != "confirmed"
    every = [c for k in found.values() for c in k["comparisons"]]
    vs_rrt = next(c for c in every if c["a"] == "ours" and c["b"] == "rrt_ca" and c["split"] == "novel")
    assert vs_rrt["seeds"] == [[0, 1, 2], [None]] and [s["seed"] for s in vs_rrt["per_seed"]] == [0, 1, 2]
    one = next(c for c in claim["comparisons"] if c["b"] == "w2a" and c["metric"] == "ap")
    assert one["seeds"] == [[0, 1, 2], [0, 1, 2]]
    mean = np.mean([s["delta"] for s in one["per_seed"]])
    assert one["delta"] == pytest.approx(mean)  # the mean over seeds of the per-seed differences
    # a single run of each split is decided as before: no per-seed verdicts
    single = _by_key(claims.check({"novel": runs[0]}, {"novel": 50}))["ours_best_novel"]
    assert single["verdict"] == "confirmed" and single["per_seed_verdicts"] == {}


def test_holms_correction_only_ever_weakens_a_verdict():
    for skill in ({n: (0.9 if n == "ours" else 0.1) for n in NAMES}, {n: 0.5 for n in NAMES}):
        for claim in claims.check({"novel": _run(skill)}, {"novel": 50})["claims"]:
            if claim["verdict"] == "undecided":
                assert claim["holm_verdict"] in ("undecided", "contradicted", "not run")
            if claim["holm_verdict"] == "confirmed":
                assert claim["verdict"] == "confirmed"
    strong = _by_key(claims.check({"novel": _run({n: (0.9 if n == "ours" else 0.1) for n in NAMES})},
                                  {"novel": 50}))  # fmt: skip
    assert strong["ours_best_novel"]["holm_verdict"] == "confirmed"  # far apart: survives the correction


def test_f_comparisons_are_also_read_at_the_calibrated_thresholds():
    """With thresholds kept in the checkpoints, each F comparison is decided again at them and the file
    says whether that agrees; without thresholds there is no such column."""
    run = _run({n: (0.9 if n == "ours" else 0.1) for n in NAMES})
    plain = claims.check({"novel": run}, {"novel": 100})
    assert all(f["calibrated"] is None for c in plain["claims"] for f in c["comparisons"])
    ck = {n: {t: {"threshold": 0.5} for t in claims.TASKS} for n in NAMES if n != "rrt_ca"}
    ck["ours"] = {t: {"threshold": 0.999} for t in claims.TASKS}  # Ours calls nothing a success there
    calibrated = Run(run.directory, {**run.results, "checkpoints": ck}, run.predictions, run.rollouts)
    checked = claims.check({"novel": calibrated}, {"novel": 100})
    rows = [f for c in checked["claims"] for f in c["comparisons"] if f["delta"] is not None]
    assert all(
        (f["calibrated"] is not None) == (f["metric"] == "f_score") for f in rows if f["b"] != "rrt_ca"
    )
    f_rows = [f for f in rows if f["metric"] == "f_score" and f["a"] == "ours" and f["b"] != "rrt_ca"]
    assert f_rows and all(f["verdict"] == "confirmed" for f in f_rows)
    assert all(f["calibrated"]["verdict"] == "contradicted" for f in f_rows)
    assert claims._calibrated_cell(f_rows[0]).endswith("differs: contradicted")
    ap_row = next(f for f in rows if f["metric"] == "ap")
    assert claims._calibrated_cell(ap_row) == "–"
