"""Fewer convex pieces for an occluder: merge neighbouring pieces into their convex hulls.

The procedural generators build a bowl, a basket or a bucket from 40-70 thin convex wall pieces,
and PhysX's cost grows with the pieces (a resting bowl made 222 ground contacts). Written here
because the pieces are already convex: CoACD would decompose the whole shape again from scratch
(minutes per shape, it runs in a child process with a time limit), while a greedy merge of
existing pieces takes a fraction of a second and only ever adds volume between pieces that lie
next to each other. Each step merges the pair whose hull adds the least volume over the two pieces,
so a ring of wall segments becomes a ring of fewer, thicker segments, not a filled disc.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

MAX_PIECES = 16
"""Most convex pieces an occluder keeps (world version 3)."""


def _hull_volume(points: np.ndarray) -> float:
    try:
        return float(ConvexHull(points).volume)
    except QhullError:  # flat or degenerate: no volume to speak of
        return 0.0


def merge_pieces(parts: list[trimesh.Trimesh], max_pieces: int = MAX_PIECES) -> list[trimesh.Trimesh]:
    """At most ``max_pieces`` convex pieces covering ``parts`` (returned unchanged when few enough).

    Deterministic: ties are broken by piece order, and the hulls are taken of the original
    vertices, so the coarse pieces' vertices are a subset of the fine ones (same bounds, same
    footprint).
    """
    if len(parts) <= max_pieces:
        return parts
    points = [np.asarray(p.vertices, dtype=np.float64) for p in parts]
    volumes = [_hull_volume(v) for v in points]
    alive = list(range(len(points)))
    n = len(points)
    cost = np.full((n, n), np.inf)
    for a in range(n):
        for b in range(a + 1, n):
            cost[a, b] = _hull_volume(np.concatenate([points[a], points[b]])) - volumes[a] - volumes[b]
    while len(alive) > max_pieces:
        sub = cost[np.ix_(alive, alive)]
        flat = int(np.argmin(sub))
        i, j = alive[flat // len(alive)], alive[flat % len(alive)]
        merged = np.concatenate([points[i], points[j]])
        hull = ConvexHull(merged)
        points[i] = merged[np.sort(hull.vertices)]
        volumes[i] = float(hull.volume)
        alive.remove(j)
        cost[j, :] = cost[:, j] = np.inf
        for k in alive:
            if k == i:
                continue
            a, b = min(i, k), max(i, k)
            cost[a, b] = _hull_volume(np.concatenate([points[i], points[k]])) - volumes[i] - volumes[k]
    out = []
    for k in alive:
        mesh = trimesh.convex.convex_hull(points[k])
        out.append(
            trimesh.Trimesh(vertices=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces), process=False)
        )
    return out


def agreement(
    fine: list[trimesh.Trimesh], coarse: list[trimesh.Trimesh], *, samples: int = 20000, seed: int = 0
) -> dict[str, float]:
    """How closely the coarse pieces follow the fine ones, by Monte Carlo over their bounding box.

    ``volume``: the fine union's volume over the coarse union's (1: the merge added nothing);
    ``fill_p95``: the 95th percentile of how far a point the merge added lies from the fine pieces
    (a lower bound per point: the largest violated face plane of the nearest piece), in the
    shape's own units (the diagonal is 1 for a normalised shape).
    """
    lo = np.min([p.bounds[0] for p in coarse], axis=0)
    hi = np.max([p.bounds[1] for p in coarse], axis=0)
    x = np.random.default_rng(seed).uniform(lo, hi, size=(samples, 3))

    def outside(parts: list[trimesh.Trimesh]) -> np.ndarray:
        """Per sample, the smallest over pieces of the largest face-plane value (<= 0: inside)."""
        best = np.full(len(x), np.inf)
        for p in parts:
            try:
                eq = ConvexHull(np.asarray(p.vertices)).equations
            except QhullError:
                continue
            best = np.minimum(best, np.max(x @ eq[:, :3].T + eq[:, 3], axis=1))
        return best

    in_coarse = outside(coarse) <= 1e-9
    if not in_coarse.any():
        return {"volume": 1.0, "fill_p95": 0.0}
    gap = outside(fine)[in_coarse]
    added = gap[gap > 1e-9]
    return {
        "volume": float((gap <= 1e-9).sum() / in_coarse.sum()),
        "fill_p95": float(np.percentile(added, 95)) if added.size else 0.0,
    }
