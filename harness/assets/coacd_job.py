"""One CoACD decomposition in a child process: ``python -m harness.assets.coacd_job IN.npz OUT.npz``.

CoACD is a C++ call that cannot be interrupted from Python, so a decomposition with a time limit
runs here, in a process of its own that the caller can kill
(:func:`harness.assets.occluders.decompose_with_limit`). ``IN`` holds ``vertices``, ``faces`` and
the CoACD settings as JSON (``params``); ``OUT`` gets ``count`` and ``v<i>`` for each convex hull's
vertices. Only numpy, coacd and harness.io (its atomic write) are imported, so the child starts in
well under a second.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from harness.io import replacing


def main(src: str, dst: str) -> None:
    """Decompose the mesh in ``src`` and write the hulls' vertices to ``dst`` (atomically)."""
    import coacd

    with np.load(src) as data:
        vertices, faces = np.asarray(data["vertices"]), np.asarray(data["faces"])
        params = json.loads(str(data["params"]))
    coacd.set_log_level("error")
    result = coacd.run_coacd(coacd.Mesh(vertices, faces), **params)
    arrays = {"count": np.array(len(result))}
    for i, (v, _f) in enumerate(result):
        arrays[f"v{i}"] = np.asarray(v, dtype=np.float64)
    with replacing(dst, ".npz") as tmp:
        np.savez(tmp, **arrays)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
