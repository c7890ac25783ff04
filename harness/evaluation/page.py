"""The results page: ``OUT/index.html``, one self-contained file to open before reading any number.

Plain HTML with a small inline style sheet: no script, no network, relative links only, so it
reads the same from a laptop's file browser, a CI artifact or a static web server. Every table
on it is one of the run's CSV tables, so the page cannot disagree with them.
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

import pandas as pd

from harness.io import write_atomic

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 78em; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; } code { background: #f5f5f5; padding: 0 0.2em; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.4em 0; }
.note { color: #555; font-size: 0.9em; } nav a { margin-right: 1em; }
"""

SECTIONS = (
    ("run", "What was run"),
    ("affordance", "F-score and AP"),
    ("sma", "Sample Manipulation Accuracy"),
    ("differences", "Paired differences"),
    ("breakdown", "By occluder count and category"),
    ("influence", "Occluder influence"),
    ("reliance", "Environment reliance"),
    ("plots", "Plots"),
    ("gallery", "Gallery"),
    ("files", "Files"),
)


def _e(value: Any) -> str:
    return html.escape(str(value))


def _csv_table(out: Path, name: str) -> str:
    path = out / f"{name}.csv"
    if not path.is_file() or path.stat().st_size == 0:
        return f"<p class='note'>no {_e(name)} table in this run</p>"
    try:
        frame = pd.read_csv(path, keep_default_na=False)
    except pd.errors.EmptyDataError:
        return f"<p class='note'>the {_e(name)} table is empty</p>"
    return frame.to_html(index=False, escape=True, border=0) + _also(out, name)


def _breakdown(out: Path, results: dict[str, Any]) -> str:
    """The breakdown as one small table per task and grouping, AP and SMA under each group's name."""
    from harness.evaluation.tables import breakdown_tables

    tables = breakdown_tables(results)
    if not tables:
        return "<p class='note'>no breakdown in this run</p>"
    parts = [
        "<p>AP and SMA in %, on the labelled points and SMA trials of each group's scenes (a scene "
        "counts for each of its occluder categories); no intervals.</p>"
    ]
    for title, (frame, caption) in tables.items():
        parts.append(f"<h3>{_e(title[0].upper() + title[1:])}</h3>")
        parts.append(frame.to_html(index=False, escape=True, border=0, sparsify=True))
        parts.append(f"<p class='note'>{_e(caption)}</p>")
    parts.append(_also(out, "breakdown"))
    return "".join(parts)


def _also(out: Path, name: str) -> str:
    files = [f"{name}.{ext}" for ext in ("md", "csv", "tex") if (out / f"{name}.{ext}").is_file()]
    if not files:
        return ""
    return "<p class='note'>Also " + ", ".join(f"<a href='{f}'>{f}</a>" for f in files) + ".</p>"


def checkpoint_rows(results: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per checkpoint: method, task, profile, iterations, training samples, validation AP, data."""
    rows = []
    for name, per in results.get("checkpoints", {}).items():
        if name == "directory":
            continue
        for task, meta in per.items():
            info = meta.get("data_info") or {}
            val = meta.get("val_ap") or []
            rows.append(
                {
                    "method": name,
                    "task": task,
                    "profile": meta.get("profile", "?"),
                    "iterations": meta.get("iterations", "?"),
                    "samples": info.get("n_train", "?"),
                    "validation AP": f"{val[-1]:.3f}" if val and val[-1] is not None else "-",
                    "data": ", ".join(meta.get("data") or []),
                }
            )
    return rows


def _influence(results: dict[str, Any]) -> str:
    rows = []
    for task, s in (results.get("influence") or {}).items():
        by_count = ", ".join(
            f"{k}: {v['influence']} ({v['attempts']})" for k, v in (s.get("by_occluder_count") or {}).items()
        )
        rows.append(
            {
                "task": task,
                "labelled attempts": s.get("attempts"),
                "scenes": s.get("free_space_scenes"),
                "influence": s.get("influence"),
                "success -> failure": s.get("success_to_failure"),
                "failure -> success": s.get("failure_to_success"),
                "success": s.get("success"),
                "free-space success": s.get("free_success"),
                "harness failures": s.get("harness_failures"),
                "by occluder count (influence, attempts)": by_count,
            }
        )
    if not rows:
        return "<p class='note'>no influence figures in this run</p>"
    sources = []
    for task, s in (results.get("influence") or {}).items():
        for source, v in (s.get("by_source") or {}).items():
            top = v.get("top_m") or {}
            sources.append(
                {
                    "task": task,
                    "occluders from": source,
                    "occluders": v.get("occluders"),
                    "tops (m): min / mean / max": f"{top.get('min')} / {top.get('mean')} / {top.get('max')}",
                    "hidden share of the movable surface": v.get("hidden_share"),
                }
            )
    return (
        "<p>The labelled points replayed with every occluder removed: the share whose label changes "
        "is what a method that ignores the occluders gets wrong.</p>"
        + pd.DataFrame(rows).to_html(index=False, escape=True, border=0)
        + (pd.DataFrame(sources).to_html(index=False, escape=True, border=0) if sources else "")
    )


def reliance_rows(results: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per learned method and task of the run's field-reliance diagnostic (``harness reliance``)."""
    from methods.registry import entry

    found = results.get("reliance") or {}
    rows = []
    for name, tasks in (found.get("methods") or {}).items():
        for task, r in tasks.items():
            scenes = (found.get("scenes") or {}).get(task) or {}
            rows.append(
                {
                    "method": entry(name).title,
                    "task": task,
                    "context made uniform": r.get("context") or "none (reads only the point's feature)",
                    "mean |d logit|": _round(r.get("mean_abs_logit")),
                    "mean |d score|": _round(r.get("mean_abs_score")),
                    "AP": _round(r.get("ap")),
                    "AP, context uniform": _round(r.get("ap_uniform")),
                    "scenes": f"{scenes.get('scored')} of {scenes.get('of')}",
                }
            )
    return rows


def _round(value: Any) -> Any:
    return round(value, 3) if isinstance(value, float) else value


def _reliance(results: dict[str, Any]) -> str:
    rows = reliance_rows(results)
    if not rows:
        # No path in the text: the page must not change when the run's folder is copied or moved.
        return (
            "<p class='note'>not measured for this run: <code>python -m harness reliance</code> on its "
            "folder adds it</p>"
        )
    return (
        "<p>How far each learned method's scores move when its environment input (the occlusion-field "
        "feature; for Ours w/o OF the feature of the nearest points; O2O's pooled robot-point feature) "
        "is replaced by its mean over the scene's labelled points: a method that reads its environment "
        "moves. W2A reads only the point's feature and W2A-R R besides, one placement per scene.</p>"
        + pd.DataFrame(rows).to_html(index=False, escape=True, border=0)
    )


def _gallery(gallery: dict[str, Any] | None) -> str:
    if not gallery or not gallery.get("files"):
        return (
            "<p class='note'>No gallery: no scene of this run has its cloud and dense scores kept "
            "(run with <code>--gallery N</code>).</p>"
        )
    parts = [
        "<p>Each row: the depth camera's view of the cloud (grey body, blue movable parts, dark blue "
        "handles, brown occluders), the robot's position R (purple star) and the labelled points "
        "(green: the simulated interaction succeeded, red: it failed), then each method's affordance "
        "on the scored points with one colour scale for all.</p>"
    ]
    if len(gallery["scenes"]) < gallery["asked"]:
        parts.append(
            f"<p class='note'>{gallery['asked']} scenes asked, {len(gallery['scenes'])} drawn: the other "
            "scenes of this run kept no cloud and dense scores.</p>"
        )
    for path, index in zip(gallery["files"], gallery["scenes"], strict=True):
        parts.append(
            f"<h3>Scene {index}</h3><img src='{_e(path)}' alt='scene {index}: cloud and affordance maps'>"
        )
    sweep = gallery.get("sweep")
    if sweep:
        change = ", ".join(f"{k}: {v}" for k, v in sweep["change"].items())
        parts.append(
            f"<h3>Who reacts to R (scene {sweep['scene']}, {_e(sweep['task'])})</h3>"
            f"<p>The same scene scored with the robot at {len(sweep['robots'])} positions; the largest "
            f"change of any point's score between them: {_e(change)}. A method that does not take R "
            "cannot change.</p>"
            f"<img src='{_e(sweep['file'])}' alt='robot sweep'>"
        )
    return "".join(parts)


def committed_elsewhere(out: Path, name: str) -> bool:
    """Whether ``out``'s page is committed but ``out/name`` is ignored by git: a link to it would be dead
    in every clone. False outside a git checkout, or where git cannot say."""
    import subprocess

    from harness.provenance import ROOT

    def ignored(path: Path) -> bool | None:
        try:
            proc = subprocess.run(
                ["git", "-C", str(ROOT), "check-ignore", "-q", str(path.resolve())],
                capture_output=True,
                timeout=10,
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return {0: True, 1: False}.get(proc.returncode)  # 128: not in this checkout

    return ignored(out / "index.html") is False and ignored(out / name) is True


def _files(out: Path) -> str:
    items = []
    recording = "the Rerun recording (clouds, affordance maps, SMA proposals, replays, metric series)"
    if (out / "recording.rrd").is_file() and not committed_elsewhere(out, "recording.rrd"):
        items.append(
            f"<li><a href='recording.rrd'>recording.rrd</a>: {recording}; open it with "
            "<code>rerun recording.rrd</code></li>"
        )
    else:
        items.append(
            f"<li>recording.rrd: {recording}, is not kept with the run; "
            f"<code>python -m harness report {_e(_shown(out))} --recording</code> writes it from the saved "
            "data without simulating, then <code>rerun recording.rrd</code> in this folder opens it</li>"
        )
    for name, what in (
        ("results.json", "every number of this page, with the checkpoints' hashes and the code versions"),
        ("predictions.parquet", "every labelled point with its label and each method's score"),
        ("rollouts.parquet", "every SMA rollout"),
    ):
        if (out / name).is_file():
            items.append(f"<li><a href='{name}'>{name}</a>: {what}</li>")
    return "<ul>" + "".join(items) + "</ul>"


def _shown(out: Path) -> str:
    from harness.provenance import display_path

    return display_path(out)


def write_page(out: Path, results: dict[str, Any], gallery: dict[str, Any] | None) -> Path:
    """Write ``out/index.html`` from the run's results, its CSV tables, plots and gallery."""
    out = Path(out)
    sc = results["scenario"]
    run_rows = [
        (
            "scenario",
            f"{sc['name']} v{sc['version']} ({sc['file']}), world version {sc.get('world_version', '?')}",
        ),
        ("seed, scenes", f"{sc['seed']}, {sc['scenes']}"),
        ("occluders", sc.get("occluders", "")),
        ("commit", results.get("git", "?")),
        ("command", results.get("command", "?")),
        ("made", results.get("created", "?")),
        ("checkpoints", results.get("checkpoints", {}).get("directory", "?")),
    ]
    ck = checkpoint_rows(results)
    body = [
        f"<h1>envaware-bench: {_e(sc['name'])}</h1>",
        f"<p>{_e(sc.get('description', ''))}</p>",
        "<nav>" + "".join(f"<a href='#{key}'>{_e(title)}</a>" for key, title in SECTIONS) + "</nav>",
        "<h2 id='run'>What was run</h2><table>"
        + "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in run_rows)
        + "</table>",
        pd.DataFrame(ck).to_html(index=False, escape=True, border=0)
        if ck
        else "<p class='note'>no checkpoints</p>",
        "<h2 id='affordance'>F-score and AP</h2><p>In %, 95% bootstrap intervals over scenes; on the "
        "class-balanced labelled set.</p>" + _csv_table(out, "affordance"),
        "<h2 id='sma'>Sample Manipulation Accuracy</h2>" + _csv_table(out, "sma"),
        "<h2 id='differences'>Paired differences</h2><p>Each method against Ours and against the best "
        "other, paired over scenes (95% bootstrap intervals).</p>" + _csv_table(out, "differences"),
        "<h2 id='breakdown'>By occluder count and category</h2>" + _breakdown(out, results),
        "<h2 id='influence'>Occluder influence</h2>" + _influence(results),
        "<h2 id='reliance'>Environment reliance</h2>" + _reliance(results),
        "<h2 id='plots'>Plots</h2>"
        + "".join(
            f"<img src='{name}' alt='{name}'>"
            for name in ("pr_curves.png", "sma.png")
            if (out / name).is_file()
        ),
        "<h2 id='gallery'>Gallery</h2>" + _gallery(gallery),
        "<h2 id='files'>Files</h2>" + _files(out),
    ]
    from harness.evaluation.tables import footer as table_footer

    footer = table_footer(results)
    if footer:
        body.append("<p class='note'>" + "<br>".join(_e(line) for line in footer) + "</p>")
    text = (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>envaware-bench: {_e(sc['name'])}</title><style>{STYLE}</style></head><body>"
        + "\n".join(body)
        + "</body></html>\n"
    )
    path = out / "index.html"
    write_atomic(path, text.encode())
    if gallery is not None and gallery.get("files"):
        write_atomic(out / "gallery" / "gallery.json", json.dumps(gallery, indent=1).encode())
    return path
