"""Counts of a dataset: by label, reason, occluder category, task and pair kind."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

from harness.data.dataset import Dataset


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
    return {
        "influence": round(changed / len(simulated), 4) if len(simulated) else None,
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
