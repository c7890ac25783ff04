"""The world-3 factorial sweep on the development scenarios (never test or novel).

Each cell is a scenario file ``results/ablation/v3/<cell>.yaml`` that includes a development
scenario and sets one level of each knob; ``harness influence`` labels its first scenes with and
without the occluders and the summary goes to ``<cell>.json`` beside it. Finished cells are
skipped, so the sweep resumes. Usage::

    python scripts/sweep_v3.py [--scenes 12] [--points 10] [--workers 2] [--only CELL...]
    python scripts/sweep_v3.py --table   # the markdown table of every finished cell

Knobs: occluder size (``scale``: world 2's diagonal ranges; ``reach``: the top drawn relative to
the target's movable parts), camera elevation, band, category picking, and the scenario (one
occluder: train; 1-5: train_multi).
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "results" / "ablation" / "v3"

SIZES_M = {
    "basket": [0.5, 0.9], "box": [0.4, 1.1], "bucket": [0.45, 0.75], "chair": [0.95, 1.35],
    "trash_can": [0.5, 1.1], "dispenser": [0.7, 1.4], "folding_chair": [0.95, 1.3],
    "bottle": [0.3, 0.5], "bowl": [0.3, 0.45], "pot": [0.3, 0.5], "jar": [0.25, 0.45], "kettle": [0.25, 0.4],
}  # fmt: skip
"""Bounding-box diagonals (m) that keep each category's width plausible under ``size: reach``."""
SIZE = {
    "scale": {"size": "scale"},
    "reach": {"size": "reach", "reach": [0.6, 1.1], "scale_by_category": SIZES_M},
    "tall": {"size": "reach", "reach": [0.9, 1.3], "scale_by_category": SIZES_M},
}
ELEVATION = {"e18": 18, "e15_30": [15, 30], "e30_60": [30, 60]}
BAND = {
    "train": {"b12_18": {"band": [1.2, 1.8]}, "b105_15": {"band": [1.05, 1.5]}},
    # Five occluders need room: world 2's band [1.2, 1.8] x 1.05 m fitted 2-3 (issue 33).
    "multi": {
        "w105_20": {"band": [1.05, 2.0], "lateral": 1.5},
        "w11_22": {"band": [1.1, 2.2], "lateral": 1.5},
    },
}
PICK = {"shape": "shape", "cat": "category"}
SCENARIOS = {"train": "train.yaml", "multi": "train_multi.yaml"}


def cells() -> dict[str, dict]:
    """Every cell of the factorial: name -> scenario body."""
    out = {}
    for scn, base in SCENARIOS.items():
        for (sz, size), (el, elev), (bd, region), (pk, pick) in itertools.product(
            SIZE.items(), ELEVATION.items(), BAND[scn].items(), PICK.items()
        ):
            name = f"{scn}-{sz}-{el}-{bd}-{pk}"
            out[name] = {
                "include": f"../../../scenarios/{base}",
                "name": f"v3_{name}".replace("-", "_"),
                "occluders": {**size, **region, "pick": pick, "exact_count": True},
                "camera": {"elevation_deg": elev},
            }
    return out


def run(names: list[str], *, scenes: int, points: int, workers: int, task: str) -> None:
    """Write each cell's scenario and run its influence pass (skips finished cells)."""
    OUT.mkdir(parents=True, exist_ok=True)
    table = cells()
    for name in names:
        summary = OUT / f"{name}.{task}.json"
        if summary.is_file():
            continue
        scenario = OUT / f"{name}.yaml"
        scenario.write_text(yaml.safe_dump(table[name], sort_keys=False))
        cmd = [
            sys.executable, "-m", "harness", "influence", str(scenario), "--task", task,
            "--scenes", str(scenes), "--points", str(points), "--workers", str(workers),
            "--out", str(ROOT / "runs" / "sweep_v3" / f"{name}.{task}"), "--json", "--quiet",
        ]  # fmt: skip
        done = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT)
        summary.write_text(done.stdout)
        data = json.loads(done.stdout)
        print(f"{name} {task}: influence {data['influence']} success {data['success']} "
              f"free {data['free_success']} harness {data['harness_failures']} ({data['seconds']} s)",
              flush=True)  # fmt: skip


def table(task: str) -> str:
    """Markdown rows of every finished cell (knob levels, influence, success, free-space success)."""
    lines = [
        "| scenario | size | elevation | band | pick | attempts | influence | success | free success "
        "| visible share | harness |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in cells():
        path = OUT / f"{name}.{task}.json"
        if not path.is_file():
            continue
        d = json.loads(path.read_text())
        levels = " | ".join(name.split("-"))
        lines.append(
            f"| {levels} | {d['attempts']} | {d['influence']:.3f} | {d['success']:.3f} | "
            f"{d['free_success']:.3f} | {d['visible_share']:.2f} | {d['harness_failures']} |"
        )
    return "\n".join(lines)


def main() -> None:
    """Parse the arguments; run the sweep or print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenes", type=int, default=12)
    parser.add_argument("--points", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--task", default="push", choices=["push", "pull"])
    parser.add_argument("--only", nargs="*", help="cell names (default: every cell)")
    parser.add_argument("--table", action="store_true")
    args = parser.parse_args()
    if args.table:
        print(table(args.task))
        return
    names = args.only or list(cells())
    unknown = [n for n in names if n not in cells()]
    if unknown:
        sys.exit(f"unknown cell(s) {unknown}; cells are named like {next(iter(cells()))}")
    run(names, scenes=args.scenes, points=args.points, workers=args.workers, task=args.task)


if __name__ == "__main__":
    main()
