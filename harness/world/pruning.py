"""Which pieces could touch: the bounding-volume pruning of the planner's collision checks.

A check (:class:`harness.world.collision.MeshChecker`) asks fcl only about the object pairs whose
bounds come within a gap: bounding spheres of the robot's pieces against boxes of the scene's
pieces, the ground's top face and each other. Most checks find no such pair, so the pruning *is*
the check's cost. Written with numpy it was a dozen small-array operations per group (about
0.1 ms each, most of a check); here each is one compiled loop over the pairs.

Written by hand because no library does this cheaper: fcl's own broad phase needs every robot
piece posed before each query (17 pieces, three shape sets), which costs more than the check.
The box and pair tests keep the arithmetic of the numpy expressions they replaced and return the
pairs in ``np.argwhere``'s row-major order. The sphere centres sum in a fixed order where
``np.einsum`` may not, so they can differ in the last bit: a pair that far inside the 1 cm gap
is one fcl calls free either way, so every answer is the same (tests/world/test_collision.py
holds the checks to testing every pair).
"""

from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)


@_jit
def sphere_centres(stacked: np.ndarray, rows: np.ndarray, local: np.ndarray) -> np.ndarray:
    """(n, 3) world centres of n bounding spheres: ``local[e]`` in the frame ``stacked[rows[e]]`` (4 x 4)."""
    n = rows.shape[0]
    out = np.empty((n, 3))
    for e in range(n):
        t = stacked[rows[e]]
        for i in range(3):
            out[e, i] = t[i, 0] * local[e, 0] + t[i, 1] * local[e, 1] + t[i, 2] * local[e, 2] + t[i, 3]
    return out


@_jit
def box_candidates(centres: np.ndarray, reach: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(k, 2) pairs (sphere e, box m) whose distance from centre to box is at most ``reach[e]``.

    ``lo``/``hi`` (m, 3) are the boxes' corners; ``reach`` is each sphere's radius plus the gap.
    Row-major order (all boxes of sphere 0 first), as ``np.argwhere`` on the (n, m) test.
    """
    n, m = centres.shape[0], lo.shape[0]
    out = np.empty((n * m, 2), dtype=np.int64)
    k = 0
    for e in range(n):
        c0, c1, c2 = centres[e, 0], centres[e, 1], centres[e, 2]
        for j in range(m):
            d0 = max(lo[j, 0] - c0, 0.0) + max(c0 - hi[j, 0], 0.0)
            d1 = max(lo[j, 1] - c1, 0.0) + max(c1 - hi[j, 1], 0.0)
            d2 = max(lo[j, 2] - c2, 0.0) + max(c2 - hi[j, 2], 0.0)
            if np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) <= reach[e]:
                out[k, 0] = e
                out[k, 1] = j
                k += 1
    return out[:k]


@_jit
def close_pairs(centres: np.ndarray, a: np.ndarray, b: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Indices k of the sphere pairs (``a[k]``, ``b[k]``) whose centres are at most ``reach[k]`` apart."""
    out = np.empty(a.shape[0], dtype=np.int64)
    k = 0
    for p in range(a.shape[0]):
        d0 = centres[a[p], 0] - centres[b[p], 0]
        d1 = centres[a[p], 1] - centres[b[p], 1]
        d2 = centres[a[p], 2] - centres[b[p], 2]
        if np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) <= reach[p]:
            out[k] = p
            k += 1
    return out[:k]
