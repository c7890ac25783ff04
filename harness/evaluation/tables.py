"""The tables and plots of a run, from its results: generated here and only here, never by hand.

``affordance`` (the paper's Table 2 layout: F-score / AP per method and task) and ``sma``
(Table 1 layout), the paired differences and the breakdown by occluder count and category, each
as Markdown, CSV and LaTeX, with a header that says which scenario, seed, commit, command and
checkpoints made them; the precision-recall curves and the SMA bars as PNG.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd


def _pct(value: float | None, ci: list[float] | None = None) -> str:
    if value is None:
        return "–"
    text = f"{100 * value:.2f}"
    if ci:
        text += f" [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"
    return text


def tables(results: dict[str, Any]) -> dict[str, pd.DataFrame]:
    """The affordance (F-score / AP) and SMA tables as DataFrames (rows: methods).

    Where a method's checkpoint holds its calibrated threshold (the F-maximising one on its own
    validation split), the affordance table adds ``<task> F at val. threshold`` beside F at 0.5.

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
            if r.get("f_cal") is not None:
                a[f"{task} F at val. threshold"] = (
                    f"{_pct(r['f_cal'], r.get('f_cal_ci'))} (at {r['f_cal_threshold']:.2f})"
                )
            s[task] = _pct(r["sma"], r["sma_ci"]) + lead(name, task, "sma")
            s[f"{task} trials"] = f"{r.get('n_sma', 0)} ({r.get('n_sma_points', 0)} points)"
        aff_rows.append(a)
        sma_rows.append(s)
    trivial = {"method": ALL_SUCCESS}
    for task in tasks:
        trivial[task] = all_success(results, task)
    if any(trivial[t] for t in tasks):
        aff_rows.append({k: v or "–" for k, v in trivial.items()})
    order = ["method", *tasks, *(f"{t} trials" for t in tasks)]
    sma = pd.DataFrame(sma_rows)
    affordance = pd.DataFrame(aff_rows)
    # The calibrated F (each checkpoint's validation threshold) follows the tasks, where any method has it.
    calibrated = [f"{t} F at val. threshold" for t in tasks if f"{t} F at val. threshold" in affordance]
    affordance = affordance[["method", *tasks, *calibrated]].fillna("–")
    return {"affordance": affordance, "sma": sma[[c for c in order if c in sma]]}


ALL_SUCCESS = "(success at every point)"
"""The affordance table's last row: the F and AP of answering success everywhere, which places every
F-score (on the balanced set: precision 1/2, recall 1, F 66.7; AP the share of successes, 50)."""


def all_success(results: dict[str, Any], task: str) -> str | None:
    """F / AP in % of the constant answer "success" on the run's balanced labelled set of ``task``."""
    if not ((results.get("labels") or {}).get(task) or {}).get("balanced"):
        return None
    share = 0.5  # the balanced set holds every minority-class point and as many of the other class
    return f"{_pct(2 * share / (1 + share))} / {_pct(share)}"


def _header(results: dict[str, Any], what: str) -> str:
    sc = results["scenario"]
    ck = results["checkpoints"]
    groups: dict[tuple, list[str]] = {}
    for name, per in ck.items():
        if name == "directory":
            continue
        key = (
            tuple(sorted({str(meta.get("profile", "?")) for meta in per.values()})),
            tuple(sorted({str(meta.get("iterations", "?")) for meta in per.values()})),
            tuple(
                (
                    task,
                    ", ".join(meta.get("data") or ["?"]),
                    str((meta.get("data_info") or {}).get("n_train", "?")),
                )
                for task, meta in sorted(per.items())
            ),
        )
        groups.setdefault(key, []).append(name)
    trained = [
        f"profile {'/'.join(profiles)}, {'/'.join(iterations)} iterations, "
        + "; ".join(f"{task} on {data} ({n} samples)" for task, data, n in per_task)
        + f": {', '.join(names)}"
        for (profiles, iterations, per_task), names in groups.items()
    ]
    occ = sc.get("occluders")
    lines = [
        f"{what} — scenario `{sc['name']}` v{sc['version']} ({sc['file']}), seed {sc['seed']}, "
        f"{sc['scenes']} scenes, git {results['git'][:12]}",
        f"Command: `{results['command']}`; generated {results['created']} by harness.evaluation.report.",
        "Values in %, 95% bootstrap intervals over scenes in brackets; F-score / AP on the "
        "class-balanced labelled set (docs/PROTOCOL.md). † marks a method ahead of every other with a "
        "paired 95% interval (bootstrap over scenes) that excludes 0 (results.json `differences`).",
        f"Checkpoints: {ck['directory']} (file hashes in results.json)" + (":" if trained else ""),
        *(f"- {line}" for line in trained),
    ]
    if occ:
        lines.append(f"Occluders: {occ}")
    return "\n".join(f"> {line}" for line in lines)


def _failures(failed: list[dict[str, Any]]) -> str:
    """Failed scenes grouped by reason, in order of first appearance: ``scenes 3, 9: REASON; scene 5: ...``.

    A reason that starts by naming its scene (``scene test-250#15: ...``, harness.world.scene) is
    listed without that prefix, which the scene number already gives.
    """
    groups: dict[str, list[str]] = {}
    for f in failed:
        reason = re.sub(r"^scene \S+#\d+: ", "", str(f["reason"]))
        groups.setdefault(reason, []).append(str(f["scene"]))
    return "; ".join(
        f"scene{'s' if len(ids) > 1 else ''} {', '.join(ids)}: {reason}" for reason, ids in groups.items()
    )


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
            line += f"; {len(failed)} failed: {_failures(failed)}"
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


BREAKDOWNS = (
    ("breakdown", "occluders", "by occluder count"),
    ("breakdown_category", "category", "by occluder category"),
)
"""The two groupings of the breakdown: (results key, CSV grouping name, title)."""


def _group_name(group: str, grouping: str) -> str:
    return f"{group} occluder{'s' if group != '1' else ''}" if grouping == "occluders" else group


def breakdown_rows(results: dict[str, Any]) -> pd.DataFrame:
    """The breakdown in long form: one row per task, grouping, group and method, with AP, SMA (fractions)
    and the group's balanced labelled points and SMA trials (breakdown.csv)."""
    rows = []
    for key, grouping, _title in BREAKDOWNS:
        per_method = results.get(key, {})
        for task in ("push", "pull"):
            for name in results["methods"]:
                groups = per_method.get(name, {}).get(task, {})
                if not groups or results["metrics"][name][task]["missing"]:
                    continue
                for group, m in groups.items():
                    rows.append(
                        {
                            "task": task,
                            "grouping": grouping,
                            "group": _group_name(group, grouping),
                            "method": results["metrics"][name][task]["title"] or name,
                            "ap": m["ap"],
                            "sma": m["sma"],
                            "n_balanced": m["n_balanced"],
                            "n_sma": m["n_sma"],
                        }
                    )
    columns = ["task", "grouping", "group", "method", "ap", "sma", "n_balanced", "n_sma"]
    return pd.DataFrame(rows, columns=columns)


def breakdown_tables(results: dict[str, Any]) -> dict[str, tuple[pd.DataFrame, str]]:
    """AP and SMA per method by occluder count and by occluder category (a scene counts for each of its
    categories), one table per task and grouping, as a paper lays out per-condition results: methods
    in the main table's order as rows, a column pair (AP, SMA, in %) per group, and a caption that
    gives each group's balanced labelled points and SMA trials. Keys: ``"push by occluder count"``..."""
    long = breakdown_rows(results)
    out: dict[str, tuple[pd.DataFrame, str]] = {}
    for _key, grouping, title in BREAKDOWNS:
        for task in ("push", "pull"):
            part = long[(long["task"] == task) & (long["grouping"] == grouping)]
            if part.empty:
                continue
            groups = list(dict.fromkeys(part["group"]))
            methods = list(dict.fromkeys(part["method"]))
            columns = pd.MultiIndex.from_tuples(
                [("", "method")] + [(g, metric) for g in groups for metric in ("AP", "SMA")]
            )
            cells = []
            for method in methods:
                row = [method]
                for g in groups:
                    hit = part[(part["method"] == method) & (part["group"] == g)]
                    values = [hit[k].iloc[0] if len(hit) else None for k in ("ap", "sma")]
                    row += [_pct(None if v is None or pd.isna(v) else float(v)) for v in values]
                cells.append(row)
            counts = part.drop_duplicates("group").set_index("group")
            caption = (
                "Balanced labelled points / SMA trials per group: "
                + "; ".join(
                    f"{g} {int(counts.loc[g, 'n_balanced'])} / {int(counts.loc[g, 'n_sma'])}" for g in groups
                )
                + "."
            )
            out[f"{task} {title}"] = (pd.DataFrame(cells, columns=columns), caption)
    return out


def flat_columns(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` with its two header levels joined into one (``"1 occluder AP"``), for Markdown."""
    return frame.set_axis([" ".join(part for part in c if part) for c in frame.columns], axis=1)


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


TARGET_HALF_WIDTH = 0.03
"""The half-width (fraction) every paired AP difference of a reference table is sized to."""


def scenes_for(half_width: float, scenes: int, target: float = TARGET_HALF_WIDTH) -> int:
    """Scenes a set needs for a paired interval of ``half_width`` on ``scenes`` scenes to shrink to
    ``target``, by the usual 1/sqrt(n) of a bootstrap over independent scenes (an estimate)."""
    # rounded to 1e-9 first: a half-width of 0.06 read back from an interval is 0.06000000000000001
    return max(scenes, math.ceil(round(scenes * (half_width / target) ** 2, 9)))


def sizing(results: dict[str, Any]) -> str:
    """Per task wider than :data:`TARGET_HALF_WIDTH`, the scenes that would bring it there, e.g.
    ``push: about 420 scenes for ±3``; empty when every task is within it."""
    scenes = int(results["scenario"]["scenes"])
    wide = [(t, w) for t, w in half_widths(results).items() if w > TARGET_HALF_WIDTH]
    return ", ".join(
        f"{t}: about {scenes_for(w, scenes)} scenes for ±{100 * TARGET_HALF_WIDTH:.0f}" for t, w in wide
    )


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
    needed = sizing(results)
    (out / "differences.md").write_text(
        _header(results, "Paired differences")
        + "\n"
        + "> Cells: method minus the other method, in points, with the paired 95% bootstrap interval over "
        "scenes and its half-width; * where the interval excludes 0. Widest AP half-width among these "
        f"pairs: {widest}"
        + (f" ({needed}: the 1/sqrt(n) estimate of a bootstrap over scenes)" if needed else "")
        + ".\n\n"
        + diff.to_markdown(index=False)
        + "\n"
        + notes
        + "\n"
    )
    diff.to_csv(out / "differences.csv", index=False)
    (out / "differences.tex").write_text(diff.to_latex(index=False, escape=True))
    parts = [
        _header(results, "Breakdown: AP and SMA by occluder count and category"),
        "",
        "> AP and SMA in %, one table per task and grouping (a scene counts for each of its occluder "
        "categories); no intervals.",
    ]
    tex = []
    for title, (frame, caption) in breakdown_tables(results).items():
        parts += [
            "",
            f"## {title}",
            "",
            flat_columns(frame).to_markdown(index=False, disable_numparse=True),
            "",
            caption,
        ]
        tex.append(f"% {title}. {caption}\n" + frame.to_latex(index=False, escape=True, multicolumn=True))
    (out / "breakdown.md").write_text("\n".join(parts) + "\n")
    breakdown_rows(results).to_csv(out / "breakdown.csv", index=False, float_format="%.6f")
    (out / "breakdown.tex").write_text("\n".join(tex))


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
