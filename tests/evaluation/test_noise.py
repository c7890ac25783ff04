"""harness noise's arithmetic: the spread over runs, the runs a verdict needs, the tables."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from harness.evaluation.noise import run_metrics, runs_needed, spread, verdict_runs, write_tables


def _frame() -> pd.DataFrame:
    rows = []
    for method, aps in (("ours", [0.70, 0.77, 0.74, 0.73]), ("w2a_r", [0.74, 0.75, 0.73, 0.76])):
        for seed, ap in enumerate(aps):
            for weights, shift in (("last", 0.0), ("ema", 0.01)):
                rows.append(
                    {"run": f"{method}_push_s{seed}.{weights}", "method": method, "task": "push",
                     "seed": seed, "weights": weights, "threads": 1, "val_ap": 0.7, "set": "test",
                     "n_balanced": 100, "scenes": 10, "ap": ap + shift, "f": ap - 0.2, "best_f": ap,
                     "above_half": 0.3, "f_cal": ap - 0.1, "val_threshold": 0.3}
                )  # fmt: skip
    return pd.DataFrame(rows)


def test_spread_is_the_mean_sd_and_range_over_runs():
    table = spread(_frame())
    row = table[(table["method"] == "ours") & (table["weights"] == "last")].iloc[0]
    assert row["runs"] == 4 and row["seeds"] == "0,1,2,3"
    assert row["ap_mean"] == pytest.approx(0.735)
    assert row["ap_sd"] == pytest.approx(pd.Series([0.70, 0.77, 0.74, 0.73]).std(ddof=1))
    assert (row["ap_min"], row["ap_max"]) == (pytest.approx(0.70), pytest.approx(0.77))


def test_runs_needed_grows_with_the_spread_and_is_none_when_the_scenes_alone_are_too_wide():
    assert runs_needed(0.0, 0.0, 0.02) == 1
    n = runs_needed(0.03, 0.03, 0.025)
    assert n == math.ceil(1.96**2 * 2 * 0.03**2 / (0.03**2 - 0.025**2))
    assert runs_needed(0.01, 0.01, 0.025) < n
    assert runs_needed(0.03, 0.03, 0.03) is None and runs_needed(0.01, 0.01, 0.031) is None


def test_verdict_runs_pairs_every_measured_method_and_the_tables_are_written(tmp_path):
    table = spread(_frame())
    needs = verdict_runs(table, {"test": 0.025})
    assert set(needs["methods"]) == {"ours", "w2a_r", "ours vs w2a_r"}
    assert len(needs) == 6  # three pairs x two weights
    write_tables(_frame(), tmp_path, command="harness noise ...", seconds=1.0, scene_widths={"test": 0.025})
    text = (tmp_path / "noise.md").read_text()
    assert "## Runs a verdict needs" in text and "| test | last | 1 | ours vs w2a_r |" in text
    assert "F val. mean" in text and "| 0.300 |" in text  # the calibrated F and each run's threshold
    assert len(pd.read_csv(tmp_path / "runs.csv")) == 16 and len(pd.read_csv(tmp_path / "spread.csv")) == 4


def test_run_metrics_reads_f_at_half_and_the_best_f():
    import numpy as np

    labels = np.array([1, 1, 0, 0])
    scores = np.array([0.4, 0.9, 0.3, 0.2])
    m = run_metrics(labels, scores)
    assert m["ap"] == pytest.approx(1.0) and m["best_f"] == pytest.approx(1.0)
    assert m["f"] == pytest.approx(2 / 3) and m["above_half"] == pytest.approx(0.25)
    assert m["f_cal"] is None  # no validation threshold
    assert run_metrics(labels, scores, 0.35)["f_cal"] == pytest.approx(1.0)  # both positives above 0.35


def test_validation_ranks_are_the_spearman_correlation_over_runs():
    from harness.evaluation.noise import validation_ranks

    frame = _frame()
    frame["val_ap"] = frame["ap"]  # validation that ranks exactly as the set does
    ranks = validation_ranks(frame)
    row = ranks[(ranks["methods"] == "ours") & (ranks["weights"] == "last")].iloc[0]
    assert row["runs"] == 4 and row["spearman"] == pytest.approx(1.0)
    frame["val_ap"] = -frame["ap"]
    assert validation_ranks(frame)["spearman"].max() == pytest.approx(-1.0)


def test_runs_of_scores_the_weights_asked_for_and_names_an_unknown_one():
    from pathlib import Path

    from harness.errors import HarnessError
    from harness.evaluation.noise import runs_of

    ckpt = Path(__file__).resolve().parents[2] / "results/reference/noise/checkpoints/ours_push_s0.pt"
    assert [r.weights for r in runs_of([ckpt], "push")] == ["last", "ema", "swa"]
    assert [r.key for r in runs_of([ckpt], "push", ["last", "swa"])] == [
        "ours_push_s0.last",
        "ours_push_s0.swa",
    ]
    with pytest.raises(HarnessError, match="unknown weights 'average'"):
        runs_of([ckpt], "push", ["average"])
    with pytest.raises(HarnessError, match="a push checkpoint; pass pull checkpoints"):
        runs_of([ckpt], "pull")


def test_weights_compared_pools_the_methods_variances_against_the_last_iterate():
    from harness.evaluation.noise import weights_compared

    frame = _frame()
    frame.loc[frame["weights"] == "ema", "ap"] = frame.loc[frame["weights"] == "ema", "seed"] * 0.0 + 0.75
    compared = weights_compared(spread(frame)).set_index("weights")
    last_sd = pd.Series([0.70, 0.77, 0.74, 0.73]).std(ddof=1), pd.Series([0.74, 0.75, 0.73, 0.76]).std(ddof=1)
    assert compared.loc["last", "pooled_sd"] == pytest.approx(
        math.sqrt((last_sd[0] ** 2 + last_sd[1] ** 2) / 2)
    )
    assert compared.loc["last", "sd_ratio"] == pytest.approx(1.0)
    assert compared.loc["ema", "pooled_sd"] == pytest.approx(0.0) and compared.loc["ema", "sd_ratio"] == 0.0
    assert compared.loc["ema", "ap_mean_vs_last"] == pytest.approx(0.75 - (0.735 + 0.745) / 2)
