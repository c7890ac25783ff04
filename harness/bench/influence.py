"""``harness bench --only influence``: occluder influence of train, test and novel, push and pull.

Each summary is ``harness influence``'s (every occluder of a scene removed and the attempt replayed);
the section tabulates them, with the breakdowns by target, occluder count and category.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from harness.bench import markers
from harness.provenance import machine

INFLUENCE_CASES = (
    ("scenarios/train.yaml", 20, True),
    ("scenarios/test.yaml", 20, False),
    ("scenarios/novel.yaml", 20, False),
)
"""(scenario, scenes, positives) of the influence table; each scene labels INFLUENCE_POINTS points
per task. The positive pair's agreement is a property of the training data: train only."""
INFLUENCE_POINTS = 10

INFLUENCE_BEGIN, INFLUENCE_END = markers("influence")


def bench_influence(*, workers: int = 2, quick: bool = False) -> list[dict[str, Any]]:
    """Occluder influence of train, test and novel, push and pull (``harness influence`` summaries)."""
    from harness.evaluation.influence import influence

    # A fixed folder (ignored by git), so an interrupted call resumes and the influence map can
    # be drawn from it: python -m harness.world.figures --influence runs/bench-influence/*
    out = Path("runs") / ("bench-influence-quick" if quick else "bench-influence")
    summaries = []
    for scenario, scenes, positives in INFLUENCE_CASES:
        for task in ("push", "pull"):
            summary = influence(
                scenario,
                task=task,
                scenes=2 if quick else scenes,
                points=3 if quick else INFLUENCE_POINTS,
                workers=workers,
                out=out / Path(scenario).stem,
                positives=positives,
                progress=False,
            )
            summary["file"] = scenario
            summaries.append(summary)
    return summaries


def influence_markdown(summaries: list[dict[str, Any]], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_influence` (between its begin/end markers)."""
    lines = [
        INFLUENCE_BEGIN,
        "## Occluder influence (Panda at R, oracle planner; every occluder removed and replayed)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        "| scenario | task | scenes | attempts | influence | success->failure | failure->success "
        "| success | free-space success | harness failures | positive-pair agreement | seconds |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        agree = s.get("positive_agreement") or {}
        lines.append(
            f"| {s['file']} (seed {s['seed']}) | {s['task']} | {s['scenes']} | {s['attempts']} | "
            f"{s['influence']} | {s['success_to_failure']} | {s['failure_to_success']} | {s['success']} | "
            f"{s['free_success']} | {s['harness_failures']} | "
            f"{(str(agree.get('agreement')) + ' (' + str(agree.get('attempts')) + ')') if agree else '-'} | "
            f"{s['seconds']} |"
        )
    lines += [
        "",
        "By target kind (influence, attempts), occluder count (influence, attempts; scenes per count), "
        "visible share of the movable surface, handle shortfall (attempts whose scene had fewer distinct "
        "handle points than its quota), reasons (with occluders) and influence by category:",
        "",
    ]
    for s in summaries:
        reasons = ", ".join(f"{k} {v}" for k, v in s["by_reason"].items())
        counts = ", ".join(
            f"{k}: {v['influence']} ({v['attempts']})" for k, v in s["by_occluder_count"].items()
        )
        targets = ", ".join(f"{k}: {v['influence']} ({v['attempts']})" for k, v in s["by_target"].items())
        per_count = ", ".join(f"{k}: {v}" for k, v in s.get("scenes_by_occluder_count", {}).items())
        cats = ", ".join(f"{k}: {v['influence']}" for k, v in s["by_category"].items())
        lines.append(
            f"- {s['scenario']} {s['task']}: by target {targets}; by count {counts}; scenes per count "
            f"{per_count}; visible share {s.get('visible_share')}; handle shortfall "
            f"{s.get('handle_shortfall', 0)}; {reasons}; by category {cats}"
        )
    lines += ["", INFLUENCE_END]
    return "\n".join(lines)
