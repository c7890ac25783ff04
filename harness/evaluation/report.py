"""From per-scene evaluation results to metrics, results.json, tables, plots and the recording.

Tables are generated here and only here (never by hand): ``affordance`` (the paper's Table 2
layout: F-score / AP per method and task) and ``sma`` (Table 1 layout), each as Markdown, CSV
and LaTeX, with a header that says which scenario, seed, commit, command and checkpoints made them.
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
from harness.scenario import Scenario


def _labelled(scenes: list[dict[str, Any]], seed: int, task: str) -> pd.DataFrame:
    """The labelled points of every scene, with the class-balanced subset flagged."""
    rows = []
    for scene in scenes:
        for k, row in enumerate(scene.get("labels", [])):
            rows.append(
                {
                    "scene": scene["scene"],
                    "k": k,
                    "point": row["point"],
                    "label": row["label"],
                    "reason": row["reason"],
                    "occluders": scene.get("occluders", 0),
                }
            )
    frame = pd.DataFrame(rows, columns=["scene", "k", "point", "label", "reason", "occluders"])
    picked = metrics.balance(frame["label"].to_numpy(), seeding.rng(seed, f"eval/balance/{task}"))
    frame["balanced"] = False
    frame.loc[picked, "balanced"] = True
    return frame


def _command() -> str:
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
                "occluders": s.get("occluder_categories", []),
                "rows": s.get("labels", []),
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
        "command": _command(),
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
        labelled = _labelled(scenes, scenario.seed, task)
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
            m = out["metrics"].setdefault(name, {})
            m[task] = _method_metrics(
                name,
                entry(name).title,
                scenes,
                labelled,
                ev.bootstrap,
                seeding.rng(scenario.seed, f"eval/bootstrap/{task}", 0),
            )
            used = [s["methods"][name] for s in scenes if name in s.get("methods", {})]
            used = [e for e in used if not e.get("missing")]
            if used and (used[0].get("inputs") or {}).get("checkpoint"):
                meta = dict(used[0].get("meta") or {})
                meta.update(used[0]["inputs"])
                out["checkpoints"].setdefault(name, {})[task] = meta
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
                {c for s in scenes if not s.get("failed") for c in s.get("occluder_categories", [])}
            )
            by_category = {}
            for cat in categories:
                having = [s for s in scenes if cat in s.get("occluder_categories", [])]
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
        s = _scores(name, scenes, bal)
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


def _scores(name: str, scenes: list[dict[str, Any]], labelled: pd.DataFrame) -> np.ndarray | None:
    by_scene = {s["scene"]: s["methods"].get(name, {}) for s in scenes}
    values = []
    for row in labelled.itertuples(index=False):
        scores = by_scene.get(row.scene, {}).get("scores")
        if scores is None:
            return None
        values.append(scores[row.k])
    return np.asarray(values, dtype=float)


def _method_metrics(
    name: str,
    title: str,
    scenes: list[dict[str, Any]],
    labelled: pd.DataFrame,
    bootstrap: int,
    rng: np.random.Generator | None,
) -> dict[str, Any]:
    entries = [s["methods"].get(name, {}) for s in scenes if not s.get("failed")]
    missing = sorted({e["missing"] for e in entries if e.get("missing")})
    res: dict[str, Any] = {
        "title": title,
        "missing": missing[0] if missing else None,
        "f_score": None,
        "ap": None,
        "sma": None,
        "f_score_ci": None,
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
    scores = _scores(name, scenes, bal)
    if scores is not None and len(bal):
        y = bal["label"].to_numpy()
        res["f_score"] = metrics.f_score(y, scores)
        res["ap"] = metrics.average_precision(y, scores)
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
    return res


def predictions(
    names: tuple[str, ...], per_task: dict[str, list[dict[str, Any]]], scenario: Scenario
) -> pd.DataFrame:
    """The raw per-point predictions and labels of the labelled set (balanced flag included)."""
    frames = []
    for task, scenes in per_task.items():
        if not scenes:  # a task an unfinished run has not reached: no rows (and no untyped empty frame)
            continue
        labelled = _labelled(scenes, scenario.seed, task)
        for name in names:
            scores = _scores(name, scenes, labelled)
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


def _pct(value: float | None, ci: list[float] | None = None) -> str:
    if value is None:
        return "–"
    text = f"{100 * value:.2f}"
    if ci:
        text += f" [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"
    return text


def tables(results: dict[str, Any]) -> dict[str, pd.DataFrame]:
    """The affordance (F-score / AP) and SMA tables as DataFrames (rows: methods).

    The SMA table has a ``<task> trials`` column per task: how many rollouts the value is over
    and how many distinct (scene, point) pairs they tried.
    """
    tasks = sorted({t for m in results["metrics"].values() for t in m}, key=["push", "pull"].index)
    diffs = results.get("differences", {})

    def lead(name: str, task: str, key: str) -> str:
        """``†`` when the method leads every other on ``key`` and the paired interval excludes 0."""
        d = diffs.get(name, {}).get(task, {}).get(key)
        return " †" if d and d["significant"] and d["delta"] > 0 else ""

    aff_rows, sma_rows = [], []
    for name in results["methods"]:
        per = results["metrics"][name]
        title = next(iter(per.values()))["title"]
        a = {"method": title}
        s = {"method": title}
        for task in tasks:
            r = per[task]
            if r["missing"]:
                a[task] = s[task] = "missing"
                s[f"{task} trials"] = "0"
                continue
            a[task] = (
                f"{_pct(r['f_score'], r['f_score_ci'])}{lead(name, task, 'f_score')} / "
                f"{_pct(r['ap'], r['ap_ci'])}{lead(name, task, 'ap')}"
                if r["f_score"] is not None
                else "– (no scores)"
            )
            s[task] = _pct(r["sma"], r["sma_ci"]) + lead(name, task, "sma")
            s[f"{task} trials"] = f"{r.get('n_sma', 0)} ({r.get('n_sma_points', 0)} points)"
        aff_rows.append(a)
        sma_rows.append(s)
    order = ["method", *tasks, *(f"{t} trials" for t in tasks)]
    sma = pd.DataFrame(sma_rows)
    return {"affordance": pd.DataFrame(aff_rows), "sma": sma[[c for c in order if c in sma]]}


def _header(results: dict[str, Any], what: str) -> str:
    sc = results["scenario"]
    ck = results["checkpoints"]
    trained = []
    for name, per in ck.items():
        if name == "directory":
            continue
        for task, meta in per.items():
            info = meta.get("data_info") or {}
            digest = f" sha256 {meta['sha256'][:12]}" if meta.get("sha256") else ""
            trained.append(
                f"{name}/{task}: {Path(meta.get('checkpoint', '?')).name}{digest}, profile "
                f"{meta.get('profile', '?')}, {meta.get('iterations', '?')} iterations on "
                f"{info.get('n_train', '?')} training samples"
            )
    occ = sc.get("occluders")
    lines = [
        f"{what} — scenario `{sc['name']}` v{sc['version']} ({sc['file']}), seed {sc['seed']}, "
        f"{sc['scenes']} scenes, git {results['git'][:12]}",
        f"Command: `{results['command']}`; generated {results['created']} by harness.evaluation.report.",
        "Values in %, 95% bootstrap intervals over scenes in brackets; F-score / AP on the "
        "class-balanced labelled set (docs/PROTOCOL.md). † marks a method ahead of every other with a "
        "paired 95% interval (bootstrap over scenes) that excludes 0 (results.json `differences`).",
        f"Checkpoints: {ck['directory']}" + (f" ({'; '.join(trained)})" if trained else ""),
    ]
    if occ:
        lines.append(f"Occluders: {occ}")
    return "\n".join(f"> {line}" for line in lines)


def footer(results: dict[str, Any]) -> list[str]:
    """What the tables do not show but must say: failed scenes and missing methods, with reasons."""
    lines = []
    total = results["scenario"]["scenes"]
    for task, failed in results.get("scene_failures", {}).items():
        failed = [f if isinstance(f, dict) else {"scene": f, "reason": "?"} for f in failed]
        # A report of an unfinished run (``harness report`` on a part of a run's cache or archive)
        # has fewer scene results than the scenario has scenes; results from before this key had all.
        reported = results.get("scenes_reported", {}).get(task, total)
        line = f"{task}: {reported - len(failed)} of {total} scenes"
        if failed:
            listed = "; ".join(f"scene {f['scene']}: {f['reason']}" for f in failed)
            line += f"; {len(failed)} failed: {listed}"
        if reported < total:
            line += f"; {total - reported} not evaluated yet (neither in the run's cache nor in its archive)"
        lines.append(line)
    for name in results["methods"]:
        for task, r in results["metrics"][name].items():
            if r.get("missing"):
                lines.append(f"{r['title'] or name} ({task}) missing: {r['missing']}")
    for spec, why in results.get("method_errors", {}).items():
        lines.append(f"{spec} left out: {why}")
    return lines


def breakdown_tables(results: dict[str, Any]) -> dict[str, pd.DataFrame]:
    """AP / SMA per method by occluder count and by occluder category (a scene counts for each of its
    categories), one table per task and grouping: where the premise predicts methods separate most."""
    out = {}
    for key, label in (("breakdown", "occluders"), ("breakdown_category", "category")):
        per_method = results.get(key, {})
        tasks = sorted({t for per in per_method.values() for t in per}, key=["push", "pull"].index)
        for task in tasks:
            rows = []
            for name in results["methods"]:
                groups = per_method.get(name, {}).get(task, {})
                if not groups or results["metrics"][name][task]["missing"]:
                    continue
                row = {"method": results["metrics"][name][task]["title"] or name}
                for group, m in groups.items():
                    column = (
                        f"{group} occluder{'s' if group != '1' else ''}" if label == "occluders" else group
                    )
                    row[column] = f"{_pct(m['ap'])} / {_pct(m['sma'])} (n={m['n_balanced']}, {m['n_sma']})"
                rows.append(row)
            out[f"{task} by {label}"] = pd.DataFrame(rows)
    return out


def _delta(d: dict[str, Any] | None) -> str:
    """A paired difference in points: ``+1.23 [-0.5, 2.9] (±1.7) *``, ``*`` when its interval excludes 0."""
    if not d or d.get("delta") is None:
        return "–"
    text = f"{100 * d['delta']:+.2f}"
    if d.get("ci"):
        lo, hi = d["ci"]
        text += f" [{100 * lo:+.1f}, {100 * hi:+.1f}] (±{50 * (hi - lo):.1f})"
    return text + (" *" if d.get("significant") else "")


def paired_widths(results: dict[str, Any], metric: str = "ap") -> dict[str, list[tuple[float, str, str]]]:
    """Every reported paired ``metric`` difference's 95% half-width (fraction) per task, widest first,
    as ``(half-width, method, vs)`` (every method to the best other method and to the reference)."""
    widths: dict[str, list[tuple[float, str, str]]] = {}
    for key in ("differences", "reference_differences"):
        for method, per_task in results.get(key, {}).items():
            for task, per_metric in per_task.items():
                d = per_metric.get(metric) or {}
                if d.get("ci"):
                    half = (d["ci"][1] - d["ci"][0]) / 2
                    widths.setdefault(task, []).append((half, method, str(d.get("vs"))))
    return {task: sorted(found, reverse=True) for task, found in widths.items()}


def half_widths(results: dict[str, Any], metric: str = "ap") -> dict[str, float]:
    """The widest 95% half-width (fraction) per task among the paired ``metric`` differences reported
    (every method to the best other method and to the reference): the benchmark's resolution."""
    return {task: found[0][0] for task, found in paired_widths(results, metric).items()}


def difference_table(results: dict[str, Any]) -> pd.DataFrame:
    """Paired differences (points) of every method to the reference and to the best other method,
    for F-score, AP and SMA per task (rows: methods; ``vs`` names the other method)."""
    tasks = sorted({t for m in results["metrics"].values() for t in m}, key=["push", "pull"].index)
    ref = results.get("reference", "ours")
    titles = {n: next(iter(per.values()))["title"] or n for n, per in results["metrics"].items()}
    rows = []
    for name in results["methods"]:
        row = {"method": titles[name]}
        for task in tasks:
            to_ref = results.get("reference_differences", {}).get(name, {}).get(task, {})
            to_best = results.get("differences", {}).get(name, {}).get(task, {})
            for metric, label in (("ap", "AP"), ("f_score", "F"), ("sma", "SMA")):
                row[f"{task} {label} − {titles.get(ref, ref)}"] = _delta(to_ref.get(metric))
                best = to_best.get(metric)
                row[f"{task} {label} − best other"] = (
                    f"{_delta(best)} vs {titles.get(best['vs'], best['vs'])}" if best else "–"
                )
        rows.append(row)
    return pd.DataFrame(rows)


def resolution(results: dict[str, Any]) -> str:
    """Each task's widest paired AP half-width in points, e.g. ``push ±2.87, pull ±3.04``.

    Two decimals, not the cells' one: a set is sized until every width is within ±3, and ±3.04
    printed as ±3.0 would hide that it is not.
    """
    return ", ".join(f"{task} ±{100 * w:.2f}" for task, w in half_widths(results).items()) or "–"


def write_tables(results: dict[str, Any], out: Path) -> None:
    """affordance.{md,csv,tex} and sma.{md,csv,tex}; the Markdown ends with :func:`footer`."""
    notes = "".join(f"\n- {line}" for line in footer(results))
    widest = resolution(results)
    pointer = f"\n- paired differences with intervals: differences.md (widest AP half-width: {widest})"
    for name, frame in tables(results).items():
        title = "F-score / AP" if name == "affordance" else "Sample Manipulation Accuracy"
        md = _header(results, title) + "\n\n" + frame.to_markdown(index=False) + "\n" + notes + pointer + "\n"
        (out / f"{name}.md").write_text(md)
        frame.to_csv(out / f"{name}.csv", index=False)
        (out / f"{name}.tex").write_text(frame.to_latex(index=False, escape=True))
    diff = difference_table(results)
    (out / "differences.md").write_text(
        _header(results, "Paired differences")
        + "\n"
        + "> Cells: method minus the other method, in points, with the paired 95% bootstrap interval over "
        "scenes and its half-width; * where the interval excludes 0. Widest AP half-width among these "
        f"pairs: {widest}.\n\n" + diff.to_markdown(index=False) + "\n" + notes + "\n"
    )
    diff.to_csv(out / "differences.csv", index=False)
    (out / "differences.tex").write_text(diff.to_latex(index=False, escape=True))
    parts = [
        _header(results, "Breakdown: AP / SMA by occluder count and category"),
        "",
        "> Cells: AP / SMA in %, then (balanced labelled points, SMA trials) of that group; no intervals.",
    ]
    frames = []
    for title, frame in breakdown_tables(results).items():
        if frame.empty:
            continue
        parts += ["", f"## {title}", "", frame.to_markdown(index=False)]
        frames.append(frame.assign(table=title))
    (out / "breakdown.md").write_text("\n".join(parts) + "\n")
    merged = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    merged.to_csv(out / "breakdown.csv", index=False)
    (out / "breakdown.tex").write_text(merged.to_latex(index=False, escape=True) if len(merged) else "")


def write_plots(results: dict[str, Any], preds: pd.DataFrame, out: Path) -> None:
    """Precision-recall curves per task and SMA bars with intervals (same axes in every panel)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.metrics import precision_recall_curve

    tasks = list(next(iter(results["metrics"].values())).keys()) if results["metrics"] else []
    panels = max(1, len(tasks))
    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 5.5), squeeze=False, sharex=True, sharey=True)
    for ax, task in zip(axes[0], tasks, strict=False):
        for name in results["methods"]:
            sel = preds[(preds["method"] == name) & (preds["task"] == task) & preds["balanced"]]
            if sel.empty or sel["label"].nunique() < 2:
                continue
            p, r, _ = precision_recall_curve(sel["label"], sel["score"])
            ap = results["metrics"][name][task]["ap"]
            ax.plot(r, p, label=f"{results['metrics'][name][task]['title']} (AP {100 * ap:.1f})")
        ax.set_title(f"{task}: precision-recall")
        ax.set_xlabel("recall")
        ax.set_ylabel("precision")
        ax.set_xlim(0.0, 1.0)
        ax.set_ylim(0.0, 1.02)
        if ax.get_legend_handles_labels()[0]:
            # Below the axes, so no curve end hides behind it.
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    fig.tight_layout()
    fig.savefig(out / "pr_curves.png", dpi=120, bbox_inches="tight")
    plt.close(fig)

    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 4.5), squeeze=False, sharey=True)
    for ax, task in zip(axes[0], tasks, strict=False):
        names = list(results["methods"])
        rows = [results["metrics"][n][task] for n in names]
        vals = [100 * r["sma"] if r["sma"] is not None else 0.0 for r in rows]
        lo = [100 * r["sma_ci"][0] if r.get("sma_ci") else v for r, v in zip(rows, vals, strict=True)]
        hi = [100 * r["sma_ci"][1] if r.get("sma_ci") else v for r, v in zip(rows, vals, strict=True)]
        err = np.array(
            [[v - a for v, a in zip(vals, lo, strict=True)], [b - v for v, b in zip(vals, hi, strict=True)]]
        )
        ax.bar(range(len(names)), vals, yerr=err if names else None, capsize=3, color="tab:blue")
        for x, (r, v, top) in enumerate(zip(rows, vals, hi, strict=True)):
            # A value label on every bar: a 0 bar is invisible, a missing method has none at all.
            text = "missing" if r["missing"] else ("–" if r["sma"] is None else f"{v:.0f}")
            ax.text(x, top + 1.5, text, ha="center", va="bottom", fontsize=7)
        ax.set_xticks(
            range(len(names)),
            [r["title"] or n for r, n in zip(rows, names, strict=True)],
            rotation=45,
            ha="right",
            fontsize=8,
        )
        ax.set_ylim(0.0, 105.0)
        ax.set_ylabel("SMA (%)")
        ax.set_title(f"{task}: sample manipulation accuracy")
    fig.tight_layout()
    fig.savefig(out / "sma.png", dpi=120)
    plt.close(fig)


def write_all(
    results: dict[str, Any],
    per_task: dict[str, list[dict[str, Any]]],
    out: Path,
    *,
    rerun: str | Path | None,
    scenario: Scenario,
    replays: int = 1,
) -> None:
    """results.json, predictions and rollouts (parquet), tables, plots and (unless disabled) the recording."""
    from harness.data.dataset import write_atomic

    names = tuple(results["methods"])
    preds = predictions(names, per_task, scenario)
    preds.to_parquet(out / "predictions.parquet", index=False)
    rollouts(names, per_task).to_parquet(out / "rollouts.parquet", index=False)
    write_atomic(out / "results.json", json.dumps(results, indent=1).encode())
    write_tables(results, out)
    write_plots(results, preds, out)
    if rerun is not False:
        from harness.evaluation.recording import write_recording

        path = Path(rerun) if rerun else out / "recording.rrd"
        write_recording(path, results, per_task, scenario, out, replays=replays)


def open_run(directory: str | Path) -> tuple[dict[str, Any], Path, Scenario]:
    """A run directory's results.json, its benchmark's path and Scenario (its plugins registered).

    HarnessError when the directory holds no run.
    """
    from harness.errors import HarnessError
    from harness.evaluation.run import load_benchmark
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


def regenerate(directory: str | Path, *, replays: int = 1) -> dict[str, Any]:
    """``harness report DIR``: metrics, tables, plots and the recording again, from the saved raw data.

    Each scene's result is read from the run's cache, else from its archive
    (:mod:`harness.evaluation.archive`): a fresh checkout of a committed run reports the same
    numbers. Nothing is simulated: the recording's replays are the trajectories the run captured.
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
    write_all(results, per_task, out, rerun=out / "recording.rrd", scenario=scenario, replays=replays)
    return results
