"""Training noise: how far training runs of one method land apart on the frozen sets' labelled points.

``harness noise CHECKPOINT ... --sets benchmarks/test benchmarks/novel --task push --out DIR``
scores every weights each checkpoint holds (its last iterate and the averages of
:mod:`methods.averaging`) on every labelled point of the frozen sets, exactly as ``harness run``
scores them (:func:`harness.evaluation.run.labelled_scores`, the same clouds and robots), but
without the SMA rollouts and the dense scores, which cost most of a run. AP and F-score are read
on the run's class-balanced subset (:func:`harness.evaluation.labelled.labelled_points`, same seed,
so the very points of the reference tables). Written to ``DIR``:

- ``runs.csv``: one row per checkpoint, weights and set: seed, thread count, AP, F at 0.5, F at the
  weights' own validation threshold, the best F over thresholds, the share of scores above 0.5, the
  validation AP and threshold of those weights;
- ``spread.csv``: per method, weights, thread count and set: the number of runs, mean, between-run
  standard deviation (ddof 1) and range of AP and F;
- ``noise.md``: both tables, with the command, commit and time that made them.

Each scene's scores are cached per run under ``DIR/cache/`` (ignored by git) keyed by the
checkpoint's sha256, so an interrupted scoring resumes and a retrained checkpoint is scored anew.
Scenes fan out over ``--workers`` processes like a run's.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness.errors import HarnessError

SET_COLUMNS = ("method", "task", "weights", "threads", "set")


@dataclass(frozen=True)
class Run:
    """One training checkpoint scored with one of its weights."""

    path: str
    """The checkpoint file."""
    weights: str
    """Which weights of it (:data:`methods.checkpoints.WEIGHTS`)."""
    sha256: str
    """The file's sha256: the key of its cached scores."""

    @property
    def key(self) -> str:
        """The run's name in the cache and the tables: ``<file stem>.<weights>``."""
        return f"{Path(self.path).stem}.{self.weights}"


def runs_of(paths: list[str | Path], task: str, weights: list[str] | None = None) -> list[Run]:
    """Every (checkpoint, weights) pair the checkpoints hold, of ``weights`` (default all); HarnessError
    for another task's file or an unknown weights name."""
    from harness.errors import unknown
    from methods.checkpoints import WEIGHTS, read_checkpoint, weights_of

    wanted = list(WEIGHTS) if weights is None else weights
    bad = [w for w in wanted if w not in WEIGHTS]
    if bad:
        raise HarnessError(unknown("weights", bad[0], WEIGHTS))

    runs = []
    for path in paths:
        ckpt = read_checkpoint(path)
        if ckpt.get("task") != task:
            raise HarnessError(f"{path}: a {ckpt.get('task')} checkpoint; pass {task} checkpoints or --task")
        sha = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        runs += [Run(str(path), w, sha) for w in WEIGHTS if w in wanted and weights_of(ckpt, w) is not None]
    keys = [r.key for r in runs]
    if len(set(keys)) != len(keys):
        raise HarnessError(
            "two checkpoints share a file name; give each run its own name (<method>_<task>_s<seed>)"
        )
    return runs


@functools.lru_cache(maxsize=8)
def _method(path: str, weights: str, sha256: str, task: str):
    from methods.checkpoints import read_checkpoint
    from methods.registry import method_class

    return method_class(read_checkpoint(path)["method"]).load(Path(path), task=task, weights=weights)


def score_file(out: Path, run: Run, benchmark: str, task: str, index: int) -> Path:
    """Where scene ``index``'s scores of ``run`` on ``benchmark`` are cached."""
    return out / "cache" / "scores" / run.key / f"{Path(benchmark).name}-{task}" / f"{index:04d}.json"


def score_scene(
    benchmark: str, task: str, runs: tuple[Run, ...], out: str, index: int
) -> dict[str, list[float] | None]:
    """Each run's scores of scene ``index``'s labelled points (None for a scene that failed to freeze)."""
    from harness.evaluation.frozen import frozen_cloud, frozen_scene
    from harness.evaluation.run import labelled_scores
    from harness.io import write_atomic
    from harness.world.spec import SceneSpec

    result = frozen_scene(benchmark, task, index)
    if result.get("failed"):
        return {r.key: None for r in runs}
    scores: dict[str, list[float] | None] = {}
    obs = None
    for run in runs:
        path = score_file(Path(out), run, benchmark, task, index)
        if path.is_file():
            cached = json.loads(path.read_text())
            if cached.get("sha256") == run.sha256:
                scores[run.key] = cached["scores"]
                continue
        if obs is None:
            obs = frozen_cloud(result["spec"])
        spec = SceneSpec.from_json(json.dumps(result["spec"]))
        values = labelled_scores(
            _method(run.path, run.weights, run.sha256, task), obs, spec, result["labels"], task
        )
        scores[run.key] = [float(v) for v in values]
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json.dumps({"sha256": run.sha256, "scores": scores[run.key]}).encode())
    return scores


def run_metrics(
    labels: np.ndarray, scores: np.ndarray, threshold: float | None = None
) -> dict[str, float | None]:
    """AP, F at 0.5, F at ``threshold`` (the weights' own validation threshold; None without one), the best
    F over thresholds and the share of scores above 0.5 of one balanced set."""
    from harness.evaluation import metrics
    from methods.training import best_f_threshold

    best = best_f_threshold(labels, scores)
    return {
        "ap": metrics.average_precision(labels, scores),
        "f": metrics.f_score(labels, scores),
        "f_cal": None if threshold is None else metrics.f_score(labels, scores, threshold),
        "best_f": None if best is None else best["f"],
        "above_half": float(np.mean(scores > metrics.THRESHOLD)) if len(scores) else None,
    }


def _run_info(run: Run) -> dict[str, Any]:
    from methods.checkpoints import read_checkpoint

    ckpt = read_checkpoint(run.path)
    history = ckpt.get("history") or [{}]
    validation = (history[-1].get("validation") or {}).get(run.weights) or {}
    machine = ckpt.get("machine") or {}
    return {
        "run": run.key,
        "method": ckpt.get("method"),
        "task": ckpt.get("task"),
        "seed": ckpt.get("config", {}).get("train", {}).get("seed"),
        "weights": run.weights,
        "threads": machine.get("threads", history[-1].get("threads")),
        "val_ap": validation.get("ap", ckpt.get("val_ap", [None])[-1] if run.weights == "last" else None),
        "val_threshold": (validation.get("best_f") or {}).get("threshold"),
    }


def noise(
    checkpoints: list[str | Path],
    *,
    sets: list[str | Path],
    task: str,
    out: str | Path,
    workers: int = 1,
    scenes: int | None = None,
    weights: list[str] | None = None,
    reference_runs: str | Path = "results/reference",
    command: str = "",
    progress: bool = True,
) -> pd.DataFrame:
    """Score ``checkpoints`` on ``sets`` (module docstring); write the tables to ``out``; return the runs.

    ``scenes``: only the first that many scenes of each set (a quick look; the tables say how many).
    ``weights``: which weights of each checkpoint to score (default every one it holds).
    ``reference_runs``: the folder of each set's reference run (``<folder>/<set name>/results.json``),
    whose widest scene-only paired AP half-width enters the runs a verdict needs.
    """
    from harness.evaluation.frozen import is_frozen_set, load_benchmark
    from harness.evaluation.labelled import labelled_points
    from harness.parallel import OrderedRunner

    out = Path(out)
    runs = runs_of(list(checkpoints), task, weights)
    if not runs:
        raise HarnessError("no checkpoints given: pass the training checkpoints to score")
    started = time.perf_counter()
    rows = []
    for benchmark in map(str, sets):
        if not is_frozen_set(benchmark):
            raise HarnessError(f"{benchmark}: not a frozen set; pass a folder made by `harness freeze`")
        scenario = load_benchmark(benchmark)
        runner = OrderedRunner(
            score_scene, (str(Path(benchmark).resolve()), task, tuple(runs), str(out)), workers=workers
        )
        done, per_run = [], {r.key: [] for r in runs}
        items = list(range(scenario.scenes if scenes is None else min(scenes, scenario.scenes)))
        iterator = runner.results(items)
        if progress:
            from tqdm import tqdm

            iterator = tqdm(iterator, total=len(items), desc=f"score {Path(benchmark).name}", unit="scene")
        from harness.evaluation.frozen import frozen_scene

        for index, scores, _failures in iterator:
            if scores is None:
                raise HarnessError(
                    f"{benchmark}: scene {index} could not be scored: {runner.errors.get(index)}"
                )
            frozen = frozen_scene(benchmark, task, index)
            if frozen.get("failed"):
                continue
            done.append({"scene": index, "labels": frozen["labels"], "occluders": frozen.get("occluders", 0)})
            for key, values in scores.items():
                per_run[key].append(values)
        labelled = labelled_points(done, scenario.seed, task)
        balanced = labelled[labelled["balanced"]]
        y = balanced["label"].to_numpy()
        for run in runs:
            flat = np.array([v for scene in per_run[run.key] for v in scene], dtype=float)
            picked = flat[balanced.index.to_numpy()]
            info = _run_info(run)
            rows.append(
                {
                    **info,
                    "set": Path(benchmark).name,
                    "n_balanced": len(y),
                    "scenes": len(done),
                    **run_metrics(y, picked, info["val_threshold"]),
                }
            )
    frame = pd.DataFrame(rows)
    widths = {}
    for benchmark in map(str, sets):
        reference = Path(reference_runs) / Path(benchmark).name / "results.json"
        if reference.is_file():
            from harness.evaluation.tables import half_widths

            found = half_widths(json.loads(reference.read_text())).get(task)
            if found is not None:
                widths[Path(benchmark).name] = found
    write_tables(frame, out, command=command, seconds=time.perf_counter() - started, scene_widths=widths)
    return frame


def spread(frame: pd.DataFrame) -> pd.DataFrame:
    """Per method, task, weights, thread count and set: runs, mean, between-run sd and range of AP and F."""
    out = []
    for key, group in frame.groupby(list(SET_COLUMNS), sort=True, dropna=False):
        row = dict(zip(SET_COLUMNS, key, strict=True))
        row["runs"] = len(group)
        row["seeds"] = ",".join(str(s) for s in sorted(group["seed"]))
        for metric in ("ap", "f", "f_cal", "best_f"):
            values = group[metric].to_numpy(dtype=float)
            row[f"{metric}_mean"] = float(values.mean())
            row[f"{metric}_sd"] = float(values.std(ddof=1)) if len(values) > 1 else None
            row[f"{metric}_min"] = float(values.min())
            row[f"{metric}_max"] = float(values.max())
        out.append(row)
    return pd.DataFrame(out)


TARGET_HALF_WIDTH = 0.03
"""The paired AP half-width a verdict is to reach (3 points, the frozen sets' design resolution)."""


def runs_needed(
    sd_a: float, sd_b: float, scene_half_width: float, target: float = TARGET_HALF_WIDTH
) -> int | None:
    """Runs per method for a paired AP difference of two methods' means to reach a 95% half-width ``target``.

    The difference of the means over n runs each has two parts of variance: the scenes' (what the
    scene bootstrap measures with one run each, ``scene_half_width`` / 1.96, the same labelled
    points whatever n) and the runs' ((sd_a^2 + sd_b^2) / n, from the between-run standard
    deviations). n = ceil(1.96^2 (sd_a^2 + sd_b^2) / (target^2 - scene_half_width^2)); None when the
    scenes alone are already as wide as ``target`` (no number of runs helps: more scenes would).
    """
    import math

    room = target**2 - scene_half_width**2
    if room <= 0:
        return None
    return max(1, math.ceil(1.96**2 * (sd_a**2 + sd_b**2) / room))


def weights_compared(table: pd.DataFrame) -> pd.DataFrame:
    """Per set and thread count, each weights against the last iterate over the methods measured with
    several runs: the pooled between-run AP sd (sqrt of the mean of the methods' variances), its ratio
    to the last iterate's, and the mean AP (over methods) minus the last iterate's."""
    rows = []
    measured = table[table["ap_sd"].notna()]
    for (set_name, threads), group in measured.groupby(["set", "threads"], sort=True):
        last = group[group["weights"] == "last"]
        if last.empty:
            continue
        last_sd = float(np.sqrt(np.mean(last["ap_sd"].to_numpy(dtype=float) ** 2)))
        for weights, part in group.groupby("weights", sort=False):
            same = part[part["method"].isin(last["method"])]
            pooled = float(np.sqrt(np.mean(same["ap_sd"].to_numpy(dtype=float) ** 2)))
            base = last.set_index("method").loc[same["method"], "ap_mean"].to_numpy(dtype=float)
            rows.append(
                {
                    "set": set_name,
                    "threads": threads,
                    "weights": weights,
                    "methods": ",".join(sorted(same["method"])),
                    "pooled_sd": pooled,
                    "sd_ratio": pooled / last_sd if last_sd > 0 else None,
                    "ap_mean_vs_last": float(np.mean(same["ap_mean"].to_numpy(dtype=float) - base)),
                }
            )
    return pd.DataFrame(rows)


def verdict_runs(table: pd.DataFrame, scene_widths: dict[str, float]) -> pd.DataFrame:
    """Per set, weights and thread count, for every pair of methods measured (a method with itself: two
    methods of its spread): the runs per method a paired AP interval of +-3 points needs
    (:func:`runs_needed`), with the set's scene-only half-width (``scene_widths``, from its reference run)."""
    rows = []
    for (set_name, weights, threads), group in table.groupby(["set", "weights", "threads"], sort=True):
        if set_name not in scene_widths:
            continue
        h = scene_widths[set_name]
        measured = [r for r in group.itertuples(index=False) if r.ap_sd is not None and not pd.isna(r.ap_sd)]
        for i, a in enumerate(measured):
            for b in measured[i:]:
                rows.append(
                    {
                        "set": set_name,
                        "weights": weights,
                        "threads": threads,
                        "methods": a.method if a.method == b.method else f"{a.method} vs {b.method}",
                        "sd_a": a.ap_sd,
                        "sd_b": b.ap_sd,
                        "scene_half_width": h,
                        "runs": runs_needed(a.ap_sd, b.ap_sd, h),
                    }
                )
    return pd.DataFrame(rows)


def validation_ranks(frame: pd.DataFrame) -> pd.DataFrame:
    """Per set and weights, over the runs of each method and over all runs: the Spearman rank correlation
    of the runs' validation AP (held-out training scenes) and their AP on the set. An epoch or a
    threshold chosen on validation carries over to the frozen sets only as far as this ranks alike."""
    rows = []
    for (set_name, weights), group in frame.groupby(["set", "weights"], sort=True):
        for method, part in [("all", group), *group.groupby("method", sort=True)]:
            part = part.dropna(subset=["val_ap", "ap"])
            varied = len(part) >= 3 and part["val_ap"].nunique() > 1 and part["ap"].nunique() > 1
            rho = part["val_ap"].corr(part["ap"], method="spearman") if varied else None
            rows.append(
                {"set": set_name, "weights": weights, "methods": method, "runs": len(part), "spearman": rho}
            )
    return pd.DataFrame(rows)


def write_tables(
    frame: pd.DataFrame,
    out: Path,
    *,
    command: str,
    seconds: float,
    scene_widths: dict[str, float] | None = None,
) -> None:
    """runs.csv, spread.csv and noise.md under ``out`` (module docstring); ``scene_widths``: per set, the
    widest scene-only paired AP half-width of its reference run, for the runs a verdict needs."""
    from harness.io import write_atomic
    from harness.provenance import code_version, machine

    out.mkdir(parents=True, exist_ok=True)
    frame = frame.sort_values(["method", "weights", "set", "threads", "seed"]).reset_index(drop=True)
    table = spread(frame)
    write_atomic(out / "runs.csv", frame.to_csv(index=False, float_format="%.6f").encode())
    write_atomic(out / "spread.csv", table.to_csv(index=False, float_format="%.6f").encode())

    def pct(v: Any) -> str:
        return "" if v is None or (isinstance(v, float) and np.isnan(v)) else f"{100 * v:.2f}"

    lines = [
        "# Training noise on the frozen sets' labelled points",
        "",
        f"Generated by `{command or 'harness noise'}` at commit {code_version()[:12]}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, in {seconds:.0f} s on {machine()}.",
        "AP and F (at 0.5) in points on each set's class-balanced labelled points (those of the reference "
        "tables); F val.: F at the threshold that maximised F on the run's own validation split (those "
        "weights, the last epoch; held-out training scenes, never a benchmark scene); best F: the best F "
        "over all thresholds on the set itself; above 0.5: share of scores above 0.5. "
        "sd: between-run standard deviation (ddof 1).",
        "",
        "## Spread over runs",
        "",
        "| method | task | weights | threads | set | runs | seeds | AP mean | AP sd | AP range "
        "| F mean | F sd | F range | F val. mean | F val. sd | best F mean |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table.itertuples(index=False):
        lines.append(
            f"| {r.method} | {r.task} | {r.weights} | {r.threads} | {r.set} | {r.runs} | {r.seeds} | "
            f"{pct(r.ap_mean)} | {pct(r.ap_sd)} | {pct(r.ap_min)}-{pct(r.ap_max)} | {pct(r.f_mean)} | "
            f"{pct(r.f_sd)} | {pct(r.f_min)}-{pct(r.f_max)} | {pct(r.f_cal_mean)} | {pct(r.f_cal_sd)} | "
            f"{pct(r.best_f_mean)} |"
        )
    compared = weights_compared(table)
    if len(compared):
        lines += [
            "",
            "## Weights compared",
            "",
            "Pooled over the methods with several runs: the between-run AP sd (square root of the mean of "
            "their variances), its ratio to the last iterate's, and the mean AP minus the last iterate's.",
            "",
            "| set | threads | weights | methods | pooled AP sd | ratio to last | AP mean − last |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in compared.itertuples(index=False):
            ratio = "" if r.sd_ratio is None or pd.isna(r.sd_ratio) else f"{r.sd_ratio:.2f}"
            lines.append(
                f"| {r.set} | {r.threads} | {r.weights} | {r.methods} | {pct(r.pooled_sd)} | {ratio} | "
                f"{100 * r.ap_mean_vs_last:+.2f} |"
            )
    needs = verdict_runs(table, scene_widths or {})
    if len(needs):
        lines += [
            "",
            "## Runs a verdict needs",
            "",
            "Runs per method for a paired AP difference of two methods' means over their runs to have a 95% "
            "half-width of 3 points: n = 1.96^2 (sd_a^2 + sd_b^2) / (0.03^2 - h^2), where h is the set's "
            "widest scene-only paired half-width in its reference run (the same labelled points for any n); "
            "'none' where h alone reaches 3 points. A method paired with itself stands for two methods of "
            "that spread.",
            "",
            "| set | weights | threads | methods | sd a | sd b | scene half-width | runs for ±3 |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in needs.itertuples(index=False):
            lines.append(
                f"| {r.set} | {r.weights} | {r.threads} | {r.methods} | {pct(r.sd_a)} | {pct(r.sd_b)} | "
                f"{pct(r.scene_half_width)} | "
                f"{'none' if r.runs is None or pd.isna(r.runs) else int(r.runs)} |"
            )
    ranks = validation_ranks(frame)
    if len(ranks):
        lines += [
            "",
            "## Does validation rank the runs as the frozen sets do?",
            "",
            "Spearman rank correlation, over runs, of the validation AP (held-out training scenes, the last "
            "epoch, of the same weights) and the AP on the set; blank for fewer than 3 runs.",
            "",
            "| set | weights | methods | runs | Spearman |",
            "|---|---|---|---|---|",
        ]
        for r in ranks.itertuples(index=False):
            rho = "" if r.spearman is None or pd.isna(r.spearman) else f"{r.spearman:+.2f}"
            lines.append(f"| {r.set} | {r.weights} | {r.methods} | {r.runs} | {rho} |")
    lines += [
        "",
        "## Every run",
        "",
        "| run | method | seed | weights | threads | set | scenes | points | AP | F | F val. | best F "
        "| above 0.5 | val AP | val threshold |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in frame.itertuples(index=False):
        lines.append(
            f"| {r.run} | {r.method} | {r.seed} | {r.weights} | {r.threads} | {r.set} | {r.scenes} | "
            f"{r.n_balanced} | {pct(r.ap)} | "
            f"{pct(r.f)} | {pct(r.f_cal)} | {pct(r.best_f)} | {pct(r.above_half)} | "
            f"{'' if pd.isna(r.val_ap) else f'{r.val_ap:.3f}'} | "
            f"{'' if pd.isna(r.val_threshold) else f'{r.val_threshold:.3f}'} |"
        )
    write_atomic(out / "noise.md", ("\n".join(lines) + "\n").encode())
