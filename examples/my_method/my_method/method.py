"""Reach- and occluder-aware logistic regression: a learned method in a few dozen lines.

Per target point p (normal n) and robot base R it computes five geometric features: the
distance from the Panda's shoulder to p, p's height, how squarely n faces the shoulder, and the
clearance and crowding of occluder points around the straight approach from the shoulder to
the start pose p + 0.15 n. A logistic regression on them is trained from a dataset's records.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from sklearn.linear_model import LogisticRegression

from methods.base import Method
from methods.samples import iter_samples

SHOULDER = np.array([0.0, 0.0, 0.333])  # the Panda's shoulder above its base, metres


def features(obs, robot: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(M, 5) features of the points ``points`` of ``obs`` with the robot base at ``robot``."""
    p, n = obs.xyz[points].astype(float), obs.normal[points].astype(float)
    shoulder = np.asarray(robot, dtype=float) + SHOULDER
    start = p + 0.15 * n
    reach = shoulder - p
    dist = np.linalg.norm(reach, axis=1)
    facing = np.einsum("ij,ij->i", n, reach) / np.maximum(dist, 1e-9)
    occ = obs.xyz[obs.segment == 3].astype(float)
    clearance, crowd = np.full(len(p), 2.0), np.zeros(len(p))
    if len(occ):
        seg = shoulder - start  # (M, 3): the approach from the start pose to the shoulder
        t = np.clip(((occ[None] - start[:, None]) * seg[:, None]).sum(-1) / (seg**2).sum(-1)[:, None], 0, 1)
        gap = np.linalg.norm(occ[None] - (start[:, None] + t[..., None] * seg[:, None]), axis=-1)
        clearance, crowd = gap.min(1), np.log1p((gap < 0.1).sum(1))
    return np.stack([dist, p[:, 2], facing, np.minimum(clearance, 2.0), crowd], axis=1)


class ReachOccluderLR(Method):
    """Reach- and occluder-aware logistic regression (template plugin, not from the paper)."""

    name = "my_method"
    title = "Reach+Occluder LR"
    data = "one_occluder"

    def __init__(self, model: dict | None = None):
        self.model = model

    def fit(self, datasets, *, task, out=None, seed=0, **_):
        """Train on every record of the datasets (anchors and pairs), then save to ``out``."""
        samples = list(iter_samples(datasets, task))
        x = np.array([features(s.obs, s.robot, np.array([s.point]))[0] for s in samples])
        y = np.array([s.label for s in samples])
        mean, scale = x.mean(0), x.std(0) + 1e-9
        lr = LogisticRegression(class_weight="balanced", random_state=seed).fit((x - mean) / scale, y)
        self.model = {
            "task": task,
            "mean": mean.tolist(),
            "scale": scale.tolist(),
            "coef": lr.coef_[0].tolist(),
            "intercept": float(lr.intercept_[0]),
        }
        if out is not None:
            self.save(Path(out))
        return {"method": self.name, "task": task, "samples": len(y), "positives": int(y.sum())}

    def score(self, obs, robot_position, task, points):
        """Probability of success of each point (the logistic regression's output)."""
        m = self.model
        z = (features(obs, robot_position, np.asarray(points)) - m["mean"]) / m["scale"]
        return 1.0 / (1.0 + np.exp(-(z @ np.asarray(m["coef"]) + m["intercept"])))

    def save(self, path: Path) -> None:
        """A small JSON file (the harness finds it as ``<checkpoints>/my_method_<task>.pt``)."""
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps({"format": "my_method/1", **self.model}))

    @classmethod
    def load(cls, path: Path) -> ReachOccluderLR:
        """Read a file written by :meth:`save`."""
        model = json.loads(Path(path).read_text())
        if model.pop("format", None) != "my_method/1":
            raise ValueError(f"{path}: not a my_method checkpoint")
        return cls(model)
