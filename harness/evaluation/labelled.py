"""The labelled set of a run: every scene's labelled points as one table, and a method's scores of it.

Both the tables (:mod:`harness.evaluation.report`) and the recording's metric series
(:mod:`harness.evaluation.recording`) are computed from these, so they live below both.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from harness import seeding
from harness.evaluation import metrics


def labelled_points(scenes: list[dict[str, Any]], seed: int, task: str) -> pd.DataFrame:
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


def method_scores(name: str, scenes: list[dict[str, Any]], labelled: pd.DataFrame) -> np.ndarray | None:
    """Method ``name``'s score of every row of ``labelled``, in order; None if a scene has no scores."""
    by_scene = {s["scene"]: s["methods"].get(name, {}) for s in scenes}
    values = []
    for row in labelled.itertuples(index=False):
        scores = by_scene.get(row.scene, {}).get("scores")
        if scores is None:
            return None
        values.append(scores[row.k])
    return np.asarray(values, dtype=float)
