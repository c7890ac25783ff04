"""``harness bench --only agreement``: two label files of the fixed attempt list, compared.

The files are written by :func:`harness.interaction.agreement.label_attempts` (``--out``, one per
code version); the section gives the label and reason agreement and the seconds per attempt
before and after, with the PhysX steps' share (the floor no label-preserving speed-up goes under).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

from harness.bench import markers
from harness.provenance import machine

AGREEMENT_BEGIN, AGREEMENT_END = markers("agreement")


def agreement_markdown(
    before: dict[str, Any], after: dict[str, Any], command: str, *, side_by_side: bool = False
) -> str:
    """The BENCHMARKS.md section comparing two label files of the fixed attempt list (labels, time).

    ``side_by_side``: the two files were labelled at the same time on this machine (``--after``),
    so their seconds saw the same load.
    """
    from harness.interaction.agreement import compare

    c = compare(before, after)
    lines = [
        AGREEMENT_BEGIN,
        "## Interactions before and after a change of the interaction code (the same fixed attempts, labels "
        "compared)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.  ",
        f"Before: code {before.get('code', '?')}; after: code {after.get('code', '?')}; "
        f"{before.get('workers', '?')} and {after.get('workers', '?')} workers, one attempt at a time "
        "per worker, so the seconds are per core."
        + (
            " Both lists were labelled at the same time, side by side, so their seconds saw the same "
            "load (compare ratios, not seconds, with other sections)."
            if side_by_side
            else ""
        ),
        "",
        f"Labels: {c['attempts']} attempts, agreement {c['label_agreement']:.4f} "
        f"({len(c['label_differences'])} differ); reasons: agreement {c['reason_agreement']:.4f} "
        f"({len(c['reason_differences'])} differ).",
        "",
        "| case | attempts | mean s before | mean s after | after / before | PhysX alone before | after "
        "(the floor) | the rest before | after | mean physics steps before | after |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    key = lambda r: (r["case"], r["scene"], r["j"])  # noqa: E731
    old = {key(r): r for r in before["rows"]}
    new = {key(r): r for r in after["rows"]}
    cases = sorted({k[0] for k in old} & {k[0] for k in new}, key=lambda x: (x.split("_")[1], x))
    for case in [*cases, "all"]:
        ks = [k for k in old if k in new and (case == "all" or k[0] == case)]
        if not ks:
            continue
        sb = statistics.fmean(old[k]["seconds"] for k in ks)
        sa = statistics.fmean(new[k]["seconds"] for k in ks)
        stb = statistics.fmean(old[k]["sim_steps"] for k in ks)
        sta = statistics.fmean(new[k]["sim_steps"] for k in ks)
        floors = []
        for rows in (old, new):
            values = [rows[k].get("physics_seconds") for k in ks]
            floors.append(statistics.fmean(values) if all(v is not None for v in values) else None)
        shown = [("-" if f is None else f"{f:.3f}") for f in floors]
        rest = [("-" if f is None else f"{total - f:.3f}") for f, total in zip(floors, (sb, sa), strict=True)]
        lines.append(
            f"| {case} | {len(ks)} | {sb:.3f} | {sa:.3f} | {sa / sb:.2f} | {shown[0]} | {shown[1]} "
            f"| {rest[0]} | {rest[1]} | {stb:.0f} | {sta:.0f} |"
        )
    lines += [
        "",
        "*PhysX alone* is the time inside the physics steps of the attempt (the protocol's 500 Hz and 20 "
        "solver iterations, about a thousand steps an attempt). Without changing what is simulated, no "
        "attempt is cheaper than that: going lower takes fewer steps or fewer contact points (coarser "
        "occluder pieces, a faster approach, PCM or sleeping), which can change outcomes and so is a "
        "change of the world version, checked by occluder influence, not a speed-up. The rest of "
        "each attempt (control, contact checks, planning, IK) is what a "
        "label-preserving speed-up can still remove.",
    ]
    for title, diffs in (("Label", c["label_differences"]), ("Reason", c["reason_differences"])):
        if diffs:
            shown = ", ".join(
                f"{d['case']} scene {d['scene']} #{d['j']}: {d['before']} -> {d['after']}" for d in diffs
            )
            lines += ["", f"{title} differences: {shown}."]
    lines += ["", AGREEMENT_END]
    return "\n".join(lines)
