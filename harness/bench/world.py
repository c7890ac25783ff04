"""Two ``harness bench`` sections about the world itself: the settling rule, and world 2 against 3.

``--only settle`` settles the same drafts with the released code's rule (5 000 consecutive still
steps) and with :data:`harness.world.scene.SETTLE_REST_STEPS`, and compares the settled poses.
``--only world`` times the same number of scenes (draft, build, settle) and labelled attempts with
the code of another commit (``git archive`` into a temporary folder, its own scenarios) and with
this checkout, one after the other in the same call, so both run on the same machine and load.
"""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from harness.bench import archive, markers, run_probe
from harness.provenance import ROOT, machine

RELEASED_REST_STEPS = 5000
"""The released code's settling rule: the scene is at rest after this many still steps."""
POSITION_TOLERANCE = 1e-3
"""Metres: two settled occluder positions (or prismatic joints) agree within this."""
ANGLE_TOLERANCE = 0.01
"""Radians: two settled occluder orientations (or revolute joints) agree within this."""


def _angle(q1: list[float], q2: list[float]) -> float:
    dot = abs(sum(a * b for a, b in zip(q1, q2, strict=True)))
    return 2.0 * math.acos(min(1.0, dot))


def bench_settle(scenario_path: str, scenes: int) -> dict[str, Any]:
    """Settle draft 0 of each of ``scenes`` scenes with both rules; how many settled poses differ."""
    import copy

    from harness.scenario import load_scenario
    from harness.world.sampling import DraftDiscarded, draft_scene
    from harness.world.scene import SETTLE_REST_STEPS, settle_draft

    scenario = load_scenario(scenario_path)
    rows = []
    for index in range(scenes):
        try:
            draft = draft_scene(scenario, index)
        except DraftDiscarded:
            continue
        settled = {}
        for rule in (RELEASED_REST_STEPS, SETTLE_REST_STEPS):
            spec = copy.deepcopy(draft)
            t0 = time.perf_counter()
            try:
                world = settle_draft(spec, scenario, rest_steps=rule)
            except DraftDiscarded as exc:
                settled[rule] = {"discarded": exc.reason}
                continue
            settled[rule] = {
                "seconds": time.perf_counter() - t0,
                "settle": world.timings.settle,
                "steps": world.timings.settle_steps,
                "spec": world.spec,
            }
            world.close()
        old, new = settled[RELEASED_REST_STEPS], settled[SETTLE_REST_STEPS]
        row: dict[str, Any] = {"scene": index}
        if "discarded" in old or "discarded" in new:
            row["discarded"] = [old.get("discarded"), new.get("discarded")]
        else:
            a, b = old["spec"], new["spec"]
            dp = max(
                [math.dist(o.position, p.position) for o, p in zip(a.occluders, b.occluders, strict=True)],
                default=0.0,
            )
            da = max(
                [_angle(o.quaternion, p.quaternion) for o, p in zip(a.occluders, b.occluders, strict=True)],
                default=0.0,
            )
            dj = max(
                [
                    abs(a.target.joint_positions[k] - b.target.joint_positions[k])
                    for k in a.target.joint_positions
                ],
                default=0.0,
            )
            row.update(
                position=dp,
                angle=da,
                joint=dj,
                agree=dp <= POSITION_TOLERANCE and da <= ANGLE_TOLERANCE and dj <= POSITION_TOLERANCE,
                seconds=[old["seconds"], new["seconds"]],
                settle=[old["settle"], new["settle"]],
                steps=[old["steps"], new["steps"]],
            )
        rows.append(row)
    compared = [r for r in rows if "agree" in r]
    return {
        "scenario": scenario_path,
        "rules": [RELEASED_REST_STEPS, SETTLE_REST_STEPS],
        "scenes": len(rows),
        "compared": len(compared),
        "agree": sum(r["agree"] for r in compared),
        "discarded_differently": [
            r for r in rows if "discarded" in r and r["discarded"][0] != r["discarded"][1]
        ],
        "max_position": max((r["position"] for r in compared), default=0.0),
        "max_angle": max((r["angle"] for r in compared), default=0.0),
        "max_joint": max((r["joint"] for r in compared), default=0.0),
        "mean_settle": [sum(r["settle"][k] for r in compared) / max(len(compared), 1) for k in (0, 1)],
        "disagreeing": [r for r in compared if not r["agree"]],
    }


def settle_markdown(r: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_settle`."""
    begin, end = markers("settle")
    old, new = r["rules"]
    lines = [
        begin,
        f"## Settling rule ({old} still steps, the released code's, against {new})",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        f"{r['scenario']}, draft 0 of {r['scenes']} scenes; {r['compared']} settled under both rules. "
        f"Same settled poses (occluders within {POSITION_TOLERANCE * 1000:g} mm and {ANGLE_TOLERANCE} rad, "
        f"joints within {POSITION_TOLERANCE}): **{r['agree']} of {r['compared']}**. Largest differences: "
        f"occluder position {r['max_position'] * 1000:.3f} mm, orientation {r['max_angle']:.4f} rad, "
        f"joint {r['max_joint']:.5f}. Discarded by one rule only: {len(r['discarded_differently'])}. "
        f"Mean settling time {r['mean_settle'][0]:.3f} s ({old}) and {r['mean_settle'][1]:.3f} s ({new}).",
        "",
        end,
    ]
    return "\n".join(lines)


WORLD_PROBE = r"""
import json, statistics, sys, time
from harness.scenario import load_scenario
from harness.world.scene import scene_spec
from harness.bench import bench_interactions
scenario = load_scenario(sys.argv[1])
scenes, attempts = int(sys.argv[2]), int(sys.argv[3])
scene_spec(scenario, scenes).__class__  # warm-up: asset generation and caches, not timed
rows = []
for index in range(scenes):
    t0 = time.perf_counter()
    spec, world = scene_spec(scenario, index, keep_world=True)
    rows.append({"spec": time.perf_counter() - t0, "build": world.timings.build,
                 "settle": world.timings.settle, "pieces": sum(
                     len(a._objs[0].find_component_by_type(__import__("sapien").physx.PhysxRigidDynamicComponent)
                         .collision_shapes) for a in world.env.occluders),
                 "occluders": len(spec.occluders)})
    world.close()
inter = bench_interactions(scenario, "push", attempts)
print(json.dumps({
    "scenes": scenes,
    "mean_spec": statistics.mean(r["spec"] for r in rows),
    "mean_build_settle": statistics.mean(r["build"] + r["settle"] for r in rows),
    "mean_settle": statistics.mean(r["settle"] for r in rows),
    "pieces_per_occluder": sum(r["pieces"] for r in rows) / max(1, sum(r["occluders"] for r in rows)),
    "attempts": inter["interactions"],
    "mean_attempt": inter["mean_seconds"]["total"],
    "success_rate": inter["success_rate"],
}))
"""
"""Run inside each tree: the mean scene (draft + build + settle) and labelled push attempt."""


def _probe(tree: Path, scenario: str, scenes: int, attempts: int) -> dict[str, Any]:
    return run_probe(tree, WORLD_PROBE, [scenario, str(scenes), str(attempts)], {"PATH": "/usr/bin:/bin"})


def bench_world(base: str, *, scenario: str, scenes: int, attempts: int) -> dict[str, Any]:
    """The probe on commit ``base`` (from ``git archive``) and on this checkout, in that order."""
    with tempfile.TemporaryDirectory() as tmp:
        before = _probe(archive(base, Path(tmp) / "base"), scenario, scenes, attempts)
    after = _probe(ROOT, scenario, scenes, attempts)
    world_before = subprocess.run(
        [sys.executable, "-c", "from harness.world.spec import SPEC_VERSION; print(SPEC_VERSION)"],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    return {
        "base": base,
        "scenario": scenario,
        "before": before,
        "after": after,
        "world_after": world_before.stdout.strip(),
        "attempt_ratio": after["mean_attempt"] / before["mean_attempt"],
        "scene_ratio": after["mean_build_settle"] / before["mean_build_settle"],
        "coarse": coarse_agreement(),
    }


COARSE_SHAPES = 4
"""Shapes per category and split whose merged pieces :func:`coarse_agreement` compares with the fine ones."""


def coarse_agreement(shapes: int = COARSE_SHAPES) -> dict[str, dict[str, Any]]:
    """Per occluder category: pieces before and after merging and how closely the merge follows the shape.

    The first ``shapes`` shapes of every split of every procedural category;
    :func:`harness.assets.coarsen.agreement` gives the volume agreement (fine volume over coarse)
    and how far added volume reaches (95th percentile, in units of the shape's unit diagonal).
    """
    from harness.assets import library
    from harness.assets.coarsen import agreement
    from harness.assets.occluders import CATEGORIES, shape_ids

    out: dict[str, dict[str, Any]] = {}
    for category, info in CATEGORIES.items():
        rows = []
        for split in info.counts:
            for shape_id in shape_ids(category, split)[:shapes]:
                fine = library.fine_occluder_shape(category, shape_id).parts
                coarse = library.occluder_shape(category, shape_id).parts
                rows.append((len(fine), len(coarse), agreement(fine, coarse)))
        out[category] = {
            "shapes": len(rows),
            "fine_pieces": [min(r[0] for r in rows), max(r[0] for r in rows)],
            "coarse_pieces": [min(r[1] for r in rows), max(r[1] for r in rows)],
            "volume_agreement": [round(min(r[2]["volume"] for r in rows), 3),
                                 round(sum(r[2]["volume"] for r in rows) / len(rows), 3)],
            "fill_p95": round(max(r[2]["fill_p95"] for r in rows), 3),
        }  # fmt: skip
    return out


def world_markdown(r: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_world`."""
    begin, end = markers("world")
    b, a = r["before"], r["after"]
    lines = [
        begin,
        f"## World cost: commit {r['base']} (world 2) against this checkout (world {r['world_after']})",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        f"Each tree's own {r['scenario']}: {b['scenes']} scenes (mean of draft + build + settle) and "
        f"{b['attempts']} labelled push attempts (Panda at R, oracle planner), one after the other.",
        "",
        "| code | scene build + settle | of it settle | whole spec | pieces per occluder | attempt "
        "| success |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, x in (("world 2", b), (f"world {r['world_after']}", a)):
        lines.append(
            f"| {name} | {x['mean_build_settle']:.3f} s | {x['mean_settle']:.3f} s | "
            f"{x['mean_spec']:.3f} s | {x['pieces_per_occluder']:.1f} | {x['mean_attempt']:.3f} s | "
            f"{x['success_rate']:.2f} |"
        )
    lines += [
        "",
        f"Ratios (world {r['world_after']} / world 2): scene build + settle {r['scene_ratio']:.2f}x, "
        f"labelled attempt {r['attempt_ratio']:.2f}x. The scenes differ (world 3's occluders are "
        "taller and its counts exact), so this is the cost of each world as benchmarked, not of one scene. "
        "Each side runs its own code: label-preserving speed-ups made after the base commit count on this "
        "side (the agreement section measures them alone).",
        "",
    ]
    if r.get("coarse"):
        lines += [
            f"Occluder collision pieces before and after merging (first {COARSE_SHAPES} shapes of each "
            "split; volume agreement: the fine shape's volume over the merged one's, min and mean; fill: "
            "how far added volume reaches, 95th percentile, largest shape, in units of the diagonal):",
            "",
            "| category | shapes | fine pieces | merged pieces | volume agreement (min, mean) | fill p95 |",
            "|---|---|---|---|---|---|",
        ]
        for name, c in r["coarse"].items():
            lines.append(
                f"| {name} | {c['shapes']} | {c['fine_pieces'][0]}-{c['fine_pieces'][1]} | "
                f"{c['coarse_pieces'][0]}-{c['coarse_pieces'][1]} | {c['volume_agreement'][0]}, "
                f"{c['volume_agreement'][1]} | {c['fill_p95']} |"
            )
        lines.append("")
    lines += [
        end,
    ]
    return "\n".join(lines)
