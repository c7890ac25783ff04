"""From per-scene evaluation results to metrics (results.json), predictions and rollouts, and every output.

:func:`aggregate` computes the metrics, CIs and paired differences; :func:`write_all` writes
results.json, predictions.parquet and rollouts.parquet, the tables and plots
(:mod:`harness.evaluation.tables`) and the recording (:mod:`harness.evaluation.recording`);
:func:`regenerate` does it again from a run directory without simulating.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness import seeding
from harness.evaluation import metrics
from harness.evaluation.labelled import labelled_points, method_scores
from harness.scenario import Scenario


def command_line() -> str:
    """The command line that made the results, as a user would type it."""
    argv = list(sys.argv)
    if argv and argv[0].endswith(("__main__.py", "harness")):
        argv = ["python", "-m", "harness", *argv[1:]]
    return " ".join(argv)


def _influence(scenes: list[dict[str, Any]]) -> dict[str, Any]:
    """Occluder influence of the run's labelled points (their free-space labels, see harness influence)."""
    from harness.evaluation.influence import summarize

    return summarize(
        [
            {
                "scene": s["scene"],
                "failed": s.get("failed"),
                "occluders": s.get("occluder_categories") or [],
                "rows": s.get("labels", []),
                "occluder_sources": s.get("occluder_sources"),
                "occluder_tops": s.get("occluder_tops"),
                "visible_share": s.get("visible_share"),
            }
            for s in scenes
        ]
    )


def scene_seconds(per_task: dict[str, list[dict[str, Any]]]) -> float:
    """Compute time of the run's scenes, summed over workers and sessions (``seconds``: one call's wall time).

    Each scene result keeps its labelling (or world rebuild) time and each method's scoring and
    rollout time, wherever and whenever it ran; a run resumed from its cache or archive adds
    nothing to them.
    """
    total = 0.0
    for scenes in per_task.values():
        for scene in scenes:
            total += sum(float(v) for v in scene.get("timings", {}).values())
            total += sum(float(m.get("seconds") or 0.0) for m in scene.get("methods", {}).values())
    return round(total, 1)


def scene_machines(per_task: dict[str, list[dict[str, Any]]]) -> dict[str, int]:
    """How many scene results each machine simulated (``unrecorded``: made before machines were kept)."""
    counts: dict[str, int] = {}
    for scenes in per_task.values():
        for scene in scenes:
            if not scene.get("failed"):
                key = scene.get("machine", "unrecorded")
                counts[key] = counts.get(key, 0) + 1
    return counts


def aggregate(
    scenario: Scenario,
    names: tuple[str, ...],
    per_task: dict[str, list[dict[str, Any]]],
    *,
    checkpoints: Path,
    seconds: float,
) -> dict[str, Any]:
    """Every metric with its interval and counts, per method and task, plus the provenance."""
    from harness.provenance import code_version, display_path, package_versions
    from harness.world.spec import SPEC_VERSION
    from methods.registry import entry

    ev = scenario.evaluation
    out: dict[str, Any] = {
        "scenario": {
            "name": scenario.name,
            "version": scenario.version,
            "file": display_path(scenario.source_file),
            "digest": scenario.digest(),
            "world_version": SPEC_VERSION,
            "occluders": scenario.occluders.describe(),
            "seed": scenario.seed,
            "scenes": scenario.scenes,
            "description": scenario.description,
        },
        "git": code_version(),
        "command": command_line(),
        "versions": package_versions(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "methods": list(names),
        "checkpoints": {"directory": display_path(checkpoints)},
        "metrics": {},
        "breakdown": {},
        "breakdown_category": {},
        "differences": {},
        "reference_differences": {},
        "reference": "ours",
        "labels": {},
        "influence": {},
        "scene_failures": {},
        "scenes_reported": {task: len(scenes) for task, scenes in per_task.items()},
        "seconds": seconds,
        "scene_seconds": scene_seconds(per_task),
        "machines": scene_machines(per_task),
    }
    for task, scenes in per_task.items():
        labelled = labelled_points(scenes, scenario.seed, task)
        out["labels"][task] = {
            "labelled": int(len(labelled)),
            "positives": int(labelled["label"].sum()),
            "balanced": int(labelled["balanced"].sum()),
            "handle_shortfall": sum(
                bool(r.get("handle_shortfall")) for s in scenes for r in s.get("labels", [])
            ),
            "reasons": labelled["reason"].value_counts().to_dict(),
        }
        best, ref = differences(
            names, scenes, labelled, n=ev.bootstrap, rng=seeding.rng(scenario.seed, f"eval/paired/{task}")
        )
        for name in names:
            out["differences"].setdefault(name, {})[task] = best.get(name, {})
            out["reference_differences"].setdefault(name, {})[task] = ref.get(name, {})
        out["scene_failures"][task] = [
            {"scene": s["scene"], "reason": s["failed"]} for s in scenes if s.get("failed")
        ]
        out["influence"][task] = _influence(scenes)
        for name in names:
            used = [s["methods"][name] for s in scenes if name in s.get("methods", {})]
            used = [e for e in used if not e.get("missing")]
            threshold = None
            if used and (used[0].get("inputs") or {}).get("checkpoint"):
                meta = dict(used[0].get("meta") or {})
                meta.update(used[0]["inputs"])
                out["checkpoints"].setdefault(name, {})[task] = meta
                threshold = meta.get("threshold")
            m = out["metrics"].setdefault(name, {})
            m[task] = _method_metrics(
                name,
                entry(name).title,
                scenes,
                labelled,
                ev.bootstrap,
                seeding.rng(scenario.seed, f"eval/bootstrap/{task}", 0),
                threshold,
            )
            out["breakdown"].setdefault(name, {})[task] = {
                str(c): _method_metrics(
                    name,
                    "",
                    [s for s in scenes if s.get("occluders") == c],
                    labelled[labelled["occluders"] == c],
                    0,
                    None,
                )
                for c in sorted({s.get("occluders") for s in scenes if not s.get("failed")})
            }
            categories = sorted(
                {c for s in scenes if not s.get("failed") for c in s.get("occluder_categories") or []}
            )
            by_category = {}
            for cat in categories:
                # A frozen set's failed scene carries the key with None (frozen.write_shard).
                having = [s for s in scenes if cat in (s.get("occluder_categories") or [])]
                ids = {s["scene"] for s in having}
                by_category[cat] = _method_metrics(
                    name, "", having, labelled[labelled["scene"].isin(ids)], 0, None
                )
            out["breakdown_category"].setdefault(name, {})[task] = by_category
    return out


DIFFERENCE_METRICS = ("f_score", "ap", "sma")


def _metric_fns(names, scenes, labelled: pd.DataFrame):
    """Per method and metric, (scene ids it is defined on, f(drawn scene ids) -> value) or None."""
    bal = labelled[labelled["balanced"]] if "balanced" in labelled else labelled.iloc[0:0]
    y, groups = bal["label"].to_numpy(), bal["scene"].to_numpy()
    rows = metrics.rows_of(groups)
    out: dict[str, dict[str, Any]] = {}
    for name in names:
        fns: dict[str, Any] = {}
        s = method_scores(name, scenes, bal)
        if s is not None and len(bal):
            fns["f_score"] = (groups, lambda d, s=s: metrics.f_score(y[rows(d)], s[rows(d)]))
            fns["ap"] = (groups, lambda d, s=s: metrics.average_precision(y[rows(d)], s[rows(d)]))
        done = [
            (sc["scene"], r["label"]) for sc in scenes for r in sc["methods"].get(name, {}).get("sma") or []
        ]
        if done:
            g = np.array([a for a, _ in done])
            w = np.array([b for _, b in done], dtype=float)
            r = metrics.rows_of(g)
            fns["sma"] = (g, lambda d, w=w, r=r: metrics.sma(w[r(d)]))
        out[name] = fns
    return out


def differences(
    names: tuple[str, ...],
    scenes: list[dict[str, Any]],
    labelled: pd.DataFrame,
    *,
    n: int,
    rng: np.random.Generator,
    reference: str = "ours",
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Paired differences per method and metric: to the best other method, and to ``reference``.

    Every method of a run shares scenes, points and seeds, so each difference is bootstrapped
    over the scenes both are defined on, the same scenes drawn for both
    (:func:`harness.evaluation.metrics.paired_bootstrap`). Returns (to best, to reference), each
    ``{method: {metric: {delta, ci, significant, vs}}}``.
    """
    fns = _metric_fns(names, scenes, labelled)
    to_best: dict[str, Any] = {}
    to_ref: dict[str, Any] = {}
    for key in DIFFERENCE_METRICS:
        defined = [m for m in names if key in fns[m]]
        point = {m: fns[m][key][1](np.unique(fns[m][key][0])) for m in defined}
        for m in defined:
            others = [o for o in defined if o != m and point[o] is not None]
            targets = []
            if others:
                targets.append((to_best, max(others, key=lambda o: point[o])))
            if reference in defined and reference != m:
                targets.append((to_ref, reference))
            for table, vs in targets:
                shared = np.intersect1d(fns[m][key][0], fns[vs][key][0])
                d = metrics.paired_bootstrap(shared, fns[m][key][1], fns[vs][key][1], n=n, rng=rng)
                table.setdefault(m, {})[key] = {**d, "vs": vs}
    return to_best, to_ref


def _method_metrics(
    name: str,
    title: str,
    scenes: list[dict[str, Any]],
    labelled: pd.DataFrame,
    bootstrap: int,
    rng: np.random.Generator | None,
    threshold: float | None = None,
) -> dict[str, Any]:
    """F, AP and SMA of one method (with scene-bootstrap intervals when ``bootstrap``); ``threshold``: its
    checkpoint's calibrated threshold, at which ``f_cal`` is read beside F at 0.5 (None: no f_cal)."""
    entries = [s["methods"].get(name, {}) for s in scenes if not s.get("failed")]
    missing = sorted({e["missing"] for e in entries if e.get("missing")})
    res: dict[str, Any] = {
        "title": title,
        "missing": missing[0] if missing else None,
        "f_score": None,
        "ap": None,
        "sma": None,
        "f_score_ci": None,
        "f_cal": None,
        "f_cal_ci": None,
        "f_cal_threshold": threshold,
        "ap_ci": None,
        "sma_ci": None,
        "n_labelled": int(len(labelled)),
        "n_balanced": int(labelled["balanced"].sum()) if "balanced" in labelled else 0,
        "n_sma": 0,
        "n_sma_points": 0,
    }
    if missing:
        return res
    bal = labelled[labelled["balanced"]] if "balanced" in labelled else labelled.iloc[0:0]
    scores = method_scores(name, scenes, bal)
    if scores is not None and len(bal):
        y = bal["label"].to_numpy()
        res["f_score"] = metrics.f_score(y, scores)
        res["ap"] = metrics.average_precision(y, scores)
        if threshold is not None:
            res["f_cal"] = metrics.f_score(y, scores, threshold)
        if bootstrap and rng is not None:
            groups = bal["scene"].to_numpy()
            res["f_score_ci"] = metrics.bootstrap_ci(
                groups, lambda i: metrics.f_score(y[i], scores[i]), n=bootstrap, rng=rng
            )
            res["ap_ci"] = metrics.bootstrap_ci(
                groups, lambda i: metrics.average_precision(y[i], scores[i]), n=bootstrap, rng=rng
            )

    rollouts = [
        (s["scene"], r["point"], r["label"])
        for s in scenes
        for r in s["methods"].get(name, {}).get("sma", [])
    ]
    if rollouts:
        groups = np.array([g for g, _, _ in rollouts])
        wins = np.array([w for _, _, w in rollouts], dtype=float)
        res["sma"] = metrics.sma(wins)
        res["n_sma"] = int(len(wins))
        res["n_sma_points"] = len({(g, p) for g, p, _ in rollouts})
        if bootstrap and rng is not None:
            res["sma_ci"] = metrics.bootstrap_ci(groups, lambda i: metrics.sma(wins[i]), n=bootstrap, rng=rng)
    if res["f_cal"] is not None and bootstrap and rng is not None:
        # Drawn last, so that every other interval draws what it drew before the calibrated F existed.
        y, groups = bal["label"].to_numpy(), bal["scene"].to_numpy()
        res["f_cal_ci"] = metrics.bootstrap_ci(
            groups, lambda i: metrics.f_score(y[i], scores[i], threshold), n=bootstrap, rng=rng
        )
    return res


def predictions(
    names: tuple[str, ...], per_task: dict[str, list[dict[str, Any]]], scenario: Scenario
) -> pd.DataFrame:
    """The raw per-point predictions and labels of the labelled set (balanced flag included)."""
    frames = []
    for task, scenes in per_task.items():
        if not scenes:  # a task an unfinished run has not reached: no rows (and no untyped empty frame)
            continue
        labelled = labelled_points(scenes, scenario.seed, task)
        for name in names:
            scores = method_scores(name, scenes, labelled)
            if scores is None:
                continue
            frame = labelled.copy()
            frame.insert(0, "task", task)
            frame.insert(0, "method", name)
            frame["score"] = scores
            frames.append(frame)
    cols = ["method", "task", "scene", "k", "point", "score", "label", "balanced", "reason", "occluders"]
    return pd.concat(frames, ignore_index=True)[cols] if frames else pd.DataFrame(columns=cols)


def rollouts(names: tuple[str, ...], per_task: dict[str, list[dict[str, Any]]]) -> pd.DataFrame:
    """Every SMA rollout: method, task, scene, proposal index, point, label, reason."""
    rows = [
        {
            "method": name,
            "task": task,
            "scene": scene["scene"],
            "k": k,
            "point": r["point"],
            "label": int(r["label"]),
            "reason": r["reason"],
        }
        for task, scenes in per_task.items()
        for scene in scenes
        for name in names
        for k, r in enumerate(scene.get("methods", {}).get(name, {}).get("sma") or [])
    ]
    cols = ["method", "task", "scene", "k", "point", "label", "reason"]
    return pd.DataFrame(rows, columns=cols)


def write_all(
    results: dict[str, Any],
    per_task: dict[str, list[dict[str, Any]]],
    out: Path,
    *,
    rerun: str | Path | None,
    scenario: Scenario,
    replays: int = 1,
    gallery: int = 4,
) -> None:
    """results.json, predictions and rollouts (parquet), tables, plots, the gallery and index.html,
    and (unless disabled) the recording.

    Where ``out`` already holds these very numbers, the files keep their provenance
    (:func:`with_kept_provenance`).
    """
    from harness.evaluation.gallery import write_gallery
    from harness.evaluation.page import write_page
    from harness.evaluation.tables import write_plots, write_tables
    from harness.io import write_atomic

    if (out / RELIANCE).is_file():  # harness reliance's diagnostic, made after the run: its numbers
        found = json.loads((out / RELIANCE).read_text())
        results["reliance"] = {k: found[k] for k in ("methods", "scenes", "command") if k in found}
    names = tuple(results["methods"])
    preds = predictions(names, per_task, scenario)
    preds.to_parquet(out / "predictions.parquet", index=False)
    rollouts(names, per_task).to_parquet(out / "rollouts.parquet", index=False)
    results = with_kept_provenance(results, out)
    write_atomic(out / "results.json", json.dumps(results, indent=1).encode())
    write_tables(results, out)
    write_plots(results, preds, out)
    drawn = write_gallery(out, results, per_task, scenario, gallery) if gallery else None
    if rerun is not False:
        from harness.evaluation.recording import write_recording

        path = Path(rerun) if rerun else out / "recording.rrd"
        write_recording(path, results, per_task, scenario, out, replays=replays)
    write_page(out, results, drawn)


RELIANCE = "reliance.json"
"""The field-reliance diagnostic's file in a run directory (``harness reliance``), carried into
results.json as ``reliance`` whenever the run is reported."""

PROVENANCE = ("git", "command", "created", "seconds", "versions")
"""results.json's keys that say how and when its numbers were made, not what they are."""


def _numbers_text(results: dict[str, Any]) -> str:
    # Compared as JSON text, as the file holds them: NaN (an undefined metric) never equals itself as a
    # float, and the round trip first turns integer keys and tuples into what reading the file gives.
    numbers = json.loads(json.dumps({k: v for k, v in results.items() if k not in PROVENANCE}))
    return json.dumps(numbers, sort_keys=True)


def with_kept_provenance(results: dict[str, Any], out: Path) -> dict[str, Any]:
    """``results``, or, where ``out``/results.json already holds exactly its numbers, ``results`` with
    that file's :data:`PROVENANCE` (commit, command, time, seconds, versions).

    Resuming a committed run, or reporting it again, then rewrites every table byte for byte: the
    numbers still were made by that commit and command, and a fresh clone's ``git status`` shows
    that they reproduced. Any difference in a number, a label count or a failure (anything else in
    results.json) writes the new provenance.
    """
    try:
        previous = json.loads((Path(out) / "results.json").read_text())
    except (OSError, ValueError):
        return results
    if not isinstance(previous, dict):
        return results
    if _numbers_text(results) != _numbers_text(previous):
        return results
    # In the file's key order too: `harness report` sets the run's own keys in another order.
    kept = {key: previous[key] if key in PROVENANCE else results[key] for key in previous}
    kept.update((key, value) for key, value in results.items() if key not in kept)
    return kept


def open_run(directory: str | Path) -> tuple[dict[str, Any], Path, Scenario]:
    """A run directory's results.json, its benchmark's path and Scenario (its plugins registered).

    HarnessError when the directory holds no run.
    """
    from harness.errors import HarnessError
    from harness.evaluation.frozen import load_benchmark
    from harness.provenance import resolve_display_path
    from methods.registry import register

    out = Path(directory)
    path = out / "results.json"
    if not path.is_file():
        raise HarnessError(f"{out}: no results.json; run `python -m harness run SCENARIO --out {out}` first")
    results = json.loads(path.read_text())
    for name, (target, source) in results.get("plugins", {}).items():
        register(name, target, source)
    benchmark = resolve_display_path(results["scenario"]["file"])
    return results, benchmark, load_benchmark(benchmark)


def regenerate(
    directory: str | Path, *, replays: int = 1, gallery: int | None = None, recording_only: bool = False
) -> dict[str, Any]:
    """``harness report DIR``: metrics, tables, plots and the recording again, from the saved raw data.

    Each scene's result is read from the run's cache, else from its archive
    (:mod:`harness.evaluation.archive`): a fresh checkout of a committed run reports the same
    numbers. Nothing is simulated: the recording's replays are the trajectories the run captured.
    ``recording_only`` writes ``DIR/recording.rrd`` alone (``--recording``): the recording is never
    committed, so a clone of a committed run makes it this way, from the archive's detail scenes
    (their clouds, affordance maps, proposals and replays) and every scene's metrics.
    """
    from harness.provenance import resolve_display_path

    out = Path(directory)
    old, _, scenario = open_run(out)
    names = tuple(old["methods"])
    from harness.evaluation.archive import scene_result

    per_task = {}
    for task in scenario.tasks():
        found = (scene_result(out, task, index) for index in range(scenario.scenes))
        per_task[task] = [result for result in found if result is not None]
    results = aggregate(
        scenario,
        names,
        per_task,
        checkpoints=resolve_display_path(old["checkpoints"]["directory"]),
        seconds=old.get("seconds", 0.0),
    )
    results["command"] = old["command"]
    results["git"] = old["git"]
    results["method_errors"] = old.get("method_errors", {})
    results["plugins"] = old.get("plugins", {})
    results["replays"] = old.get("replays", replays)
    results["gallery"] = old.get("gallery", 4) if gallery is None else gallery
    if recording_only:
        from harness.evaluation.recording import write_recording

        write_recording(out / "recording.rrd", results, per_task, scenario, out, replays=replays)
        return results
    write_all(
        results,
        per_task,
        out,
        rerun=out / "recording.rrd",
        scenario=scenario,
        replays=replays,
        gallery=results["gallery"],
    )
    return results
