"""Positive-pair agreement of a dataset: do positives really keep their anchor's label?

A positive is the anchor's attempt in its scene plus one occluder placed where it should not
matter; collection copies the anchor's label to it instead of simulating it. This module checks
that copy on a seeded sample of a dataset's triplets: the anchor's attempt is simulated in the
positive's scene, and its label compared with the anchor's. The result is written beside the
dataset (``positive_check.json``), where ``harness stats`` reads it.
"""

from __future__ import annotations

import json
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from harness import seeding
from harness.data.dataset import Dataset
from harness.io import write_atomic
from harness.parallel import OrderedRunner
from harness.provenance import code_version

CHECK_FILE = "positive_check.json"
"""The result of a check, in the dataset's directory."""


def _attempt(row) -> dict[str, Any]:
    """The Attempt fields of a record (collection's attempts use the oracle planner)."""
    return {
        "task": row.task,
        "point": [float(v) for v in row.point],
        "normal": [float(v) for v in row.normal],
        "link": row.link,
        "robot": None if row.robot is None else [float(v) for v in row.robot],
        "seed": int(row.seed),
        "handle": bool(row.handle),
    }


def _simulate(groups: list[tuple[str, bool, list[dict[str, Any]]]], index: int) -> list[dict[str, Any]]:
    """Simulate group ``index``'s attempts in its positive scene; their labels and reasons."""
    from harness.interaction.primitives import Interactor
    from harness.interaction.record import Attempt
    from harness.world.scene import build_world
    from harness.world.spec import SceneSpec

    spec_json, gripper, attempts = groups[index]
    world = build_world(SceneSpec.from_json(spec_json), gripper=gripper)
    try:
        interactor = Interactor(world)
        out = []
        for item in attempts:
            record = interactor.run(Attempt(**item["attempt"]))
            out.append({"item": item["item"], "label": int(record.label), "reason": record.reason})
        return out
    finally:
        world.close()


def check_positives(
    directory: str | Path,
    *,
    sample: int = 200,
    workers: int = 1,
    address: str | None = None,
) -> dict[str, Any]:
    """Simulate ``sample`` seeded positives of the dataset at ``directory``; write and return the result."""
    directory = Path(directory)
    data = Dataset(directory)
    triplets = list(data.triplets())
    rng = seeding.rng(int(data.manifest["seed"]), "stats/positives")
    count = min(sample, len(triplets))
    picked = sorted(rng.choice(len(triplets), size=count, replace=False).tolist()) if count else []
    by_scene: dict[str, list[dict[str, Any]]] = defaultdict(list)
    anchors: dict[int, Any] = {}
    for i in picked:
        anchor, positive, _ = triplets[i]
        anchors[int(anchor.item)] = anchor
        by_scene[positive.scene_key].append({"item": int(anchor.item), "attempt": _attempt(anchor)})
    gripper = bool(data.manifest.get("gripper", False))
    groups = [(data.specs[key], gripper, items) for key, items in sorted(by_scene.items())]
    t0 = time.perf_counter()
    runner = OrderedRunner(_simulate, (groups,), workers=workers, address=address)
    results: list[dict[str, Any]] = []
    failed = 0
    try:
        for _, result, _failures in runner.results(list(range(len(groups)))):
            if result is None:
                failed += 1
                continue
            results.extend(result)
    finally:
        runner.close()
    disagreements = [
        {
            "item": r["item"],
            "unit": int(anchors[r["item"]].unit),
            "anchor": int(anchors[r["item"]].label),
            "anchor_reason": anchors[r["item"]].reason,
            "positive": r["label"],
            "positive_reason": r["reason"],
        }
        for r in sorted(results, key=lambda r: r["item"])
        if r["label"] != int(anchors[r["item"]].label)
    ]
    checked = len(results)
    out = {
        "sample": count,
        "checked": checked,
        "failed_scenes": failed,
        "agree": checked - len(disagreements),
        "agreement": round((checked - len(disagreements)) / checked, 4) if checked else None,
        "triplets": len(triplets),
        "disagreements": disagreements,
        "code_version": code_version(),
        "seconds": round(time.perf_counter() - t0, 1),
    }
    write_atomic(directory / CHECK_FILE, json.dumps(out, indent=1).encode())
    return out


def read_check(directory: str | Path) -> dict[str, Any] | None:
    """The last positive check of a dataset, or None when it was never checked."""
    path = Path(directory) / CHECK_FILE
    return json.loads(path.read_text()) if path.is_file() else None
