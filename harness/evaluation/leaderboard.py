"""``harness leaderboard``: merge run directories of one benchmark into one table per task.

A benchmark is a scenario (its name, its contents' digest, its seed) on one world version
(:data:`~harness.world.spec.SPEC_VERSION`); runs of the same benchmark share scenes, labelled
points and seeds, so their methods can be compared *paired*: the difference of a method to the
best one is bootstrapped over scenes on the points (AP) and scenes (SMA) both were scored on.
Runs of different benchmarks go to different tables; a run that names the same scenario but
differs in digest, seed or world version is refused with the reason (its numbers are not
comparable).

Runs of one method that differ in its checkpoints' training seed (``harness run --checkpoints
checkpoints/seed1`` beside the default) are one row: the mean over the seeds, with a 95% interval
from a bootstrap over seeds and scenes (:func:`harness.evaluation.metrics.seed_bootstrap`), and its
differences pair by seed (where both rows hold the same seeds) and scene
(:func:`~harness.evaluation.metrics.seed_difference`). A row of one seed keeps the scene-only interval
and says so in its ``seeds`` column.

Inputs per run directory: ``results.json``, ``predictions.parquet`` and ``rollouts.parquet``
(all written by ``harness run``). Outputs: a Markdown file (default results/LEADERBOARD.md) and
CSV and LaTeX beside it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness import seeding
from harness.errors import HarnessError
from harness.evaluation import metrics

BOOTSTRAP = 1000
"""Resamples of the paired bootstrap."""


@dataclass
class Run:
    """One run directory, read."""

    directory: Path
    results: dict[str, Any]
    predictions: pd.DataFrame
    rollouts: pd.DataFrame

    @property
    def benchmark(self) -> tuple[str, str | None, int, int | None]:
        """(scenario name, scenario digest, seed, world version): what must match to compare."""
        sc = self.results["scenario"]
        return sc["name"], sc.get("digest"), sc["seed"], sc.get("world_version")


def read_run(directory: str | Path) -> Run:
    """A run directory's results, predictions and rollouts; HarnessError naming what is missing."""
    from harness.provenance import display_path

    d = Path(directory)
    path = d / "results.json"
    if not path.is_file():
        raise HarnessError(f"{d}: no results.json; it is not a run directory (make one with `harness run`)")
    results = json.loads(path.read_text())
    missing = [n for n in ("predictions.parquet", "rollouts.parquet") if not (d / n).is_file()]
    if missing:
        raise HarnessError(
            f"{d}: lacks {', '.join(missing)}; regenerate it with `python -m harness report {d}` "
            "(from its cache or archive) or rerun it"
        )
    return Run(
        directory=Path(display_path(d)),
        results=results,
        predictions=pd.read_parquet(d / "predictions.parquet"),
        rollouts=pd.read_parquet(d / "rollouts.parquet"),
    )


def group_runs(runs: list[Run]) -> dict[tuple, list[Run]]:
    """Runs by benchmark; HarnessError for a run that shares a scenario name but not its contents."""
    groups: dict[tuple, list[Run]] = {}
    for run in runs:
        name = run.benchmark[0]
        for key, members in groups.items():
            if key[0] == name and key != run.benchmark:
                what = [
                    f"{label} {a} vs {b}"
                    for label, a, b in zip(
                        ("name", "digest", "seed", "world version"), key, run.benchmark, strict=True
                    )
                    if a != b
                ]
                raise HarnessError(
                    f"{run.directory}: scenario '{name}' differs from {members[0].directory} "
                    f"({'; '.join(what)}): not the same benchmark, so not comparable; rerun both on one "
                    "scenario file, seed and world version"
                )
        groups.setdefault(run.benchmark, []).append(run)
    return groups


def train_seed(run: Run, name: str, task: str) -> int | None:
    """The training seed of the checkpoint ``run`` scored ``name`` with on ``task`` (None: no checkpoint)."""
    ck = (run.results.get("checkpoints", {}).get(name) or {}).get(task) or {}
    seed = ((ck.get("config") or {}).get("train") or {}).get("seed")
    return None if seed is None else int(seed)


def _rows(runs: list[Run], task: str) -> list[dict[str, Any]]:
    """One row per method with metrics, checkpoint budget and provenance: a method's runs of distinct
    training seeds merged into one row (``members``, one per seed), any other repeat a row of its own."""
    rows: list[dict[str, Any]] = []
    for row in _run_rows(runs, task):
        merge = next(
            (
                r
                for r in rows
                if r["name"] == row["name"]
                and row["seed"] is not None
                and all(m["seed"] is not None and m["seed"] != row["seed"] for m in r["members"])
            ),
            None,
        )
        if merge is None:
            rows.append({**row, "members": [row]})
        else:
            merge["members"].append(row)
    titles = {r["name"]: sum(x["name"] == r["name"] for x in rows) for r in rows}
    for r in rows:
        r["members"].sort(key=lambda m: m["seed"])
        if titles[r["name"]] > 1:  # the same method twice: each row names its runs
            r["method"] += " (" + ", ".join(str(m["run"].directory) for m in r["members"]) + ")"
        if len(r["members"]) > 1:
            r["metrics"] = _seed_metrics(r["members"], task)
    return rows


def _run_rows(runs: list[Run], task: str) -> list[dict[str, Any]]:
    """One row per (run, method) with metrics, checkpoint budget and provenance."""
    rows = []
    for run in runs:
        res = run.results
        for name in res["methods"]:
            m = res["metrics"][name].get(task)
            if m is None or m.get("missing"):
                continue
            ck = (res.get("checkpoints", {}).get(name) or {}).get(task) or {}
            info = ck.get("data_info") or {}
            rows.append(
                {
                    "key": (str(run.directory), name),
                    "method": m["title"] or name,
                    "name": name,
                    "seed": train_seed(run, name, task),
                    "run": run,
                    "metrics": m,
                    "iterations": ck.get("iterations"),
                    "checkpoint": ck.get("checkpoint"),
                    "samples": info.get("n_train"),
                    "data": ", ".join(Path(d).name for d in ck.get("data", []) or []) or "–",
                    "git": res.get("git", "?")[:12],
                }
            )
    return rows


def metric_fn(run: Run, name: str, task: str, metric: str) -> tuple[np.ndarray, Any] | None:
    """(scene of each row, the metric of drawn scenes) of ``name`` on ``task`` in ``run``: F-score and AP
    on the balanced labelled points, SMA pooled over the rollouts of the drawn scenes (the definitions
    of :func:`harness.evaluation.report.differences`); None when the method has no value there."""
    if metric == "sma":
        r = run.rollouts
        r = r[(r["method"] == name) & (r["task"] == task)]
        if r.empty:
            return None
        groups, wins = r["scene"].to_numpy(), r["label"].to_numpy(dtype=float)
        rows = metrics.rows_of(groups)
        return groups, lambda d: metrics.sma(wins[rows(d)])
    p = run.predictions
    p = p[(p["method"] == name) & (p["task"] == task) & p["balanced"]]
    if p.empty:
        return None
    groups, y, s = p["scene"].to_numpy(), p["label"].to_numpy(), p["score"].to_numpy(dtype=float)
    rows = metrics.rows_of(groups)
    if metric == "f_cal":  # F at the checkpoint's validation threshold, where its run recorded one
        threshold = ((run.results.get("checkpoints") or {}).get(name) or {}).get(task, {}).get("threshold")
        if threshold is None:
            return None
        return groups, lambda d: metrics.f_score(y[rows(d)], s[rows(d)], float(threshold))
    fn = metrics.f_score if metric == "f_score" else metrics.average_precision
    return groups, lambda d: fn(y[rows(d)], s[rows(d)])


def compare(
    side_a: list[tuple[int | None, Run]],
    side_b: list[tuple[int | None, Run]],
    a: str,
    b: str,
    task: str,
    metric: str,
    rng: np.random.Generator,
    *,
    n: int,
) -> dict[str, Any] | None:
    """``a - b`` in ``metric`` on ``task``: each side a list of (training seed, run that scored it).

    Over seeds and scenes (:func:`harness.evaluation.metrics.seed_difference`), seed paired with seed
    when both sides hold the same seeds, on the scenes both are defined on; with one run each, the
    paired scene bootstrap. None when either side has no value.
    """
    fa = [metric_fn(run, a, task, metric) for _, run in side_a]
    fb = [metric_fn(run, b, task, metric) for _, run in side_b]
    if not fa or not fb or any(f is None for f in fa + fb):
        return None
    shared = np.intersect1d(
        np.unique(np.concatenate([f[0] for f in fa])), np.unique(np.concatenate([f[0] for f in fb]))
    )
    if shared.size == 0:
        return None
    seeds_a, seeds_b = [k for k, _ in side_a], [k for k, _ in side_b]
    out = metrics.seed_difference(
        shared, [f[1] for f in fa], [f[1] for f in fb], paired_seeds=seeds_a == seeds_b, n=n, rng=rng
    )
    return {**out, "scenes": int(shared.size)} if out["delta"] is not None else None


def _seed_metrics(members: list[dict[str, Any]], task: str) -> dict[str, Any]:
    """A row's metrics over its seeds: the mean and the seed-and-scene interval of F, AP and SMA."""
    rng = seeding.rng(members[0]["run"].results["scenario"]["seed"], f"leaderboard/seeds/{task}")
    out = dict(members[0]["metrics"])
    for key, metric in (("f_score", "f_score"), ("ap", "ap"), ("sma", "sma"), ("f_cal", "f_cal")):
        found = [metric_fn(m["run"], m["name"], task, metric) for m in members]
        if any(f is None for f in found):
            out[key], out[f"{key}_ci"] = None, None
            continue
        groups = np.unique(np.concatenate([f[0] for f in found]))
        got = metrics.seed_bootstrap(groups, [f[1] for f in found], n=BOOTSTRAP, rng=rng)
        out[key], out[f"{key}_ci"], out[f"{key}_per_seed"] = got["mean"], got["ci"], got["per_seed"]
    out["n_sma"] = sum(int(m["metrics"].get("n_sma") or 0) for m in members)
    out["n_sma_points"] = sum(int(m["metrics"].get("n_sma_points") or 0) for m in members)
    return out


def _seeds_text(row: dict[str, Any]) -> str:
    seeds = [m["seed"] for m in row["members"]]
    if seeds == [None]:
        return "–"
    return f"{len(seeds)} ({', '.join(map(str, seeds))})" if len(seeds) > 1 else f"1 ({seeds[0]})"


def _paired(a: dict[str, Any], b: dict[str, Any], task: str, rng: np.random.Generator) -> dict[str, Any]:
    """Paired bootstrap over scenes of a - b in AP (shared balanced points) and SMA (shared scenes);
    over seeds and scenes when either row holds several seeds (:func:`_paired_seeds`)."""
    if len(a["members"]) > 1 or len(b["members"]) > 1:
        return _paired_seeds(a, b, task, rng)
    out: dict[str, Any] = {"ap": None, "sma": None}
    pa, pb = (r["run"].predictions for r in (a, b))
    sel_a = pa[(pa["method"] == a["name"]) & (pa["task"] == task) & pa["balanced"]]
    sel_b = pb[(pb["method"] == b["name"]) & (pb["task"] == task) & pb["balanced"]]
    joined = sel_a.merge(sel_b, on=["scene", "k"], suffixes=("_a", "_b"))
    if len(joined) and (joined["label_a"] == joined["label_b"]).all() and joined["label_a"].nunique() == 2:
        y = joined["label_a"].to_numpy()
        sa, sb = joined["score_a"].to_numpy(), joined["score_b"].to_numpy()

        def delta(i: np.ndarray) -> float | None:
            x, z = metrics.average_precision(y[i], sa[i]), metrics.average_precision(y[i], sb[i])
            return None if x is None or z is None else x - z

        ci = metrics.bootstrap_ci(joined["scene"].to_numpy(), delta, n=BOOTSTRAP, rng=rng)
        out["ap"] = {"delta": delta(np.arange(len(y))), "ci": ci, "points": int(len(y))}
    ra, rb = (r["run"].rollouts for r in (a, b))
    wa = ra[(ra["method"] == a["name"]) & (ra["task"] == task)].groupby("scene")["label"].mean()
    wb = rb[(rb["method"] == b["name"]) & (rb["task"] == task)].groupby("scene")["label"].mean()
    scenes = wa.index.intersection(wb.index)
    if len(scenes):
        diff = (wa[scenes] - wb[scenes]).to_numpy(dtype=float)
        ci = metrics.bootstrap_ci(np.arange(len(diff)), lambda i: float(diff[i].mean()), n=BOOTSTRAP, rng=rng)
        out["sma"] = {"delta": float(diff.mean()), "ci": ci, "scenes": int(len(scenes))}
    return out


def _paired_seeds(
    a: dict[str, Any], b: dict[str, Any], task: str, rng: np.random.Generator
) -> dict[str, Any]:
    """a - b over seeds and scenes: AP and SMA (:func:`compare`), seed paired with seed where both rows
    hold the same seeds."""
    sides = [[(m["seed"], m["run"]) for m in r["members"]] for r in (a, b)]
    return {
        metric: compare(*sides, a["name"], b["name"], task, metric, rng, n=BOOTSTRAP)
        for metric in ("ap", "sma")
    }


def _pct(value: float | None, ci: list[float] | None = None, *, sign: bool = False) -> str:
    if value is None:
        return "–"
    text = f"{100 * value:+.2f}" if sign else f"{100 * value:.2f}"
    if ci:
        text += (
            f" [{100 * ci[0]:+.1f}, {100 * ci[1]:+.1f}]"
            if sign
            else f" [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"
        )
    return text


def _diff_text(d: dict[str, Any] | None, vs: str) -> str:
    if d is None:
        return "–"
    mark = " *" if d["ci"] and (d["ci"][0] > 0 or d["ci"][1] < 0) else ""
    return f"{_pct(d['delta'], d['ci'], sign=True)}{mark} vs {vs}"


def table(runs: list[Run], task: str, seed: int) -> pd.DataFrame:
    """The leaderboard of one benchmark and task, best AP first (then SMA)."""
    rows = _rows(runs, task)
    if not rows:
        return pd.DataFrame()

    def rank(r: dict[str, Any]) -> tuple[float, float]:
        m = r["metrics"]
        return (m["ap"] if m["ap"] is not None else -1.0, m["sma"] if m["sma"] is not None else -1.0)

    rows.sort(key=rank, reverse=True)
    scored = [r for r in rows if r["metrics"]["ap"] is not None]
    by_sma = sorted(rows, key=lambda r: r["metrics"]["sma"] if r["metrics"]["sma"] is not None else -1.0)[
        ::-1
    ]
    rng = seeding.rng(seed, f"leaderboard/{task}")
    out = []
    for r in rows:
        m = r["metrics"]
        best_ap = next((b for b in scored if b is not r), None) if scored else None
        best_sma = next((b for b in by_sma if b is not r), None)
        ap_diff = _paired(r, best_ap, task, rng)["ap"] if best_ap and m["ap"] is not None else None
        sma_diff = _paired(r, best_sma, task, rng)["sma"] if best_sma and m["sma"] is not None else None
        out.append(
            {
                "method": r["method"],
                "seeds": _seeds_text(r),
                "F-score": _pct(m["f_score"], m["f_score_ci"]),
                "F at val. threshold": _pct(m.get("f_cal"), m.get("f_cal_ci"))
                if m.get("f_cal") is not None
                else "–",
                "AP": _pct(m["ap"], m["ap_ci"]),
                "AP vs best other": _diff_text(ap_diff, best_ap["method"]) if ap_diff else "–",
                "SMA": _pct(m["sma"], m["sma_ci"]),
                "SMA vs best other": _diff_text(sma_diff, best_sma["method"]) if sma_diff else "–",
                "SMA trials": f"{m.get('n_sma', 0)} ({m.get('n_sma_points', 0)} points)",
                "training": (
                    f"{r['iterations']} it, {r['samples']} samples"
                    if r["iterations"] is not None
                    else ("not reported" if r["checkpoint"] else "none (no checkpoint)")
                ),
                "data": r["data"],
                "git": r["git"],
            }
        )
    frame = pd.DataFrame(out)
    # The calibrated F (checkpoints that keep their validation threshold) only where some row has one.
    if len(frame) and (frame["F at val. threshold"] == "–").all():
        frame = frame.drop(columns="F at val. threshold")
    return frame


def leaderboard(directories: list[str | Path], out: str | Path) -> dict[str, Any]:
    """Read the runs, write the Markdown leaderboard to ``out`` (CSV and LaTeX beside it)."""
    from harness.evaluation.report import command_line

    if not directories:
        raise HarnessError("no run directory given: pass one or more `harness run --out` directories")
    runs = [read_run(d) for d in directories]
    groups = group_runs(runs)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    sections = [
        "# Leaderboard",
        "",
        f"Generated by `{command_line()}` from {', '.join(f'`{r.directory}`' for r in runs)}; "
        "never edited by hand.",
        "Values in %, 95% bootstrap intervals over scenes in brackets (over seeds and scenes for a row "
        "of several training seeds, whose values are the means over its seeds; *seeds* counts them and "
        "names them). *vs best other*: the paired "
        "difference to the best other row (AP: on the balanced labelled points both scored; SMA: "
        "per-scene success rates on the scenes both ran), bootstrapped over scenes; `*` marks an "
        "interval that excludes 0. Rows: best AP first. A method whose checkpoint was missing has no row. "
        "The intervals are drawn here, not copied from the runs, so they can differ from a run's "
        "differences.md in the last digit.",
    ]
    frames = []
    summary: dict[str, Any] = {"benchmarks": []}
    for (name, digest, seed, world), members in groups.items():
        tasks = sorted(
            {t for r in members for per in r.results["metrics"].values() for t in per},
            key=["push", "pull"].index,
        )
        sc = members[0].results["scenario"]
        sections += [
            "",
            f"## {name} (scenario {sc['file']} v{sc['version']}, digest {digest}, seed {seed}, "
            f"world version {world}, {sc['scenes']} scenes)",
        ]
        for task in tasks:
            frame = table(members, task, seed)
            if frame.empty:
                continue
            sections += ["", f"### {task}", "", frame.to_markdown(index=False)]
            frames.append(frame.assign(benchmark=name, task=task))
        summary["benchmarks"].append({"name": name, "digest": digest, "seed": seed, "runs": len(members)})
    out.write_text("\n".join(sections) + "\n")
    merged = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    merged.to_csv(out.with_suffix(".csv"), index=False)
    out.with_suffix(".tex").write_text(merged.to_latex(index=False, escape=True) if len(merged) else "")
    summary["out"] = str(out)
    return summary
