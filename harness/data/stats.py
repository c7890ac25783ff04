"""Counts of a dataset: by label, reason, occluder category, task and pair kind."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

from harness.data.dataset import Dataset
from harness.data.positives import read_check
from harness.interaction.record import HARNESS_REASONS


def dataset_stats(directory: str | Path, *, repair: bool = False) -> dict[str, Any]:
    """The summary ``harness stats`` prints (``--json`` prints exactly this dict)."""
    data = Dataset(directory, repair=repair)
    records = data.records
    anchors = records[records["pair"] == "anchor"]
    categories: Counter = Counter()
    for key, spec in data.specs.items():
        n = int((records["scene_key"] == key).sum())
        for occ in json.loads(spec)["occluders"]:
            categories[occ["category"]] += n
    counts = data.manifest.get("counts", {})
    simulated = records[records["pair"] != "positive"]  # positives copy their anchor's labels
    changed = int((simulated["label"] != simulated["free_label"]).sum())
    specs = {key: json.loads(spec) for key, spec in data.specs.items()}
    target = simulated["scene_key"].map(lambda k: specs[k]["target"]["category"])
    occluders = simulated["scene_key"].map(lambda k: len(specs[k]["occluders"]))
    kind = target + simulated["handle"].map(lambda h: " handle" if h else "")
    check = read_check(directory)
    return {
        "influence": round(changed / len(simulated), 4) if len(simulated) else None,
        "influence_by_target": _influence_by(simulated, kind),
        "influence_by_occluder_count": _influence_by(simulated, occluders.astype(str)),
        "harness_failures": int(
            simulated["reason"].isin(HARNESS_REASONS).sum()
            + simulated["free_reason"].isin(HARNESS_REASONS).sum()
        ),
        "positive_agreement": None
        if check is None
        else {k: check[k] for k in ("checked", "agree", "agreement", "triplets", "code_version")},
        "free_by_label": {
            str(k): int(v) for k, v in simulated["free_label"].value_counts().sort_index().items()
        },
        "records": int(len(records)),
        "anchors": int(len(anchors)),
        "by_label": {str(k): int(v) for k, v in records["label"].value_counts().sort_index().items()},
        "by_reason": {str(k): int(v) for k, v in records["reason"].value_counts().sort_index().items()},
        "by_pair": {p: int((records["pair"] == p).sum()) for p in ("anchor", "positive", "negative")},
        "by_task": {str(k): int(v) for k, v in records["task"].value_counts().items()},
        "by_occluder_category": dict(sorted(categories.items())),
        "anchors_by_label": {str(k): int(v) for k, v in anchors["label"].value_counts().sort_index().items()},
        "dropped": int(counts.get("dropped", 0)),
        "over_quota": int(counts.get("over_quota", 0)),
        "scene_failures": int(counts.get("scene_failures", 0)),
        "worker_failures": int(counts.get("worker_failures", 0)),
        "units_done": int(data.manifest.get("units_done", 0)),
        "scenario": data.manifest["scenario"],
        "seed": data.manifest["seed"],
        "task": data.manifest["task"],
        "quotas": data.manifest["quotas"],
        "skipped_shards": [str(p.path) for p in data.problems],
    }


def _influence_by(simulated, keys) -> dict[str, dict[str, Any]]:
    """Records and influence (share whose free-space label differs) per value of ``keys``."""
    out = {}
    for key in sorted(set(keys)):
        rows = simulated[keys == key]
        out[str(key)] = {
            "records": int(len(rows)),
            "influence": round(float((rows["label"] != rows["free_label"]).mean()), 4),
        }
    return out
