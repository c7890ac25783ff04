"""``harness bench --only dense``: dense scoring of one 10 000-point scene by another commit's code and
by this checkout, interleaved in one call.

Each measurement is a fresh process in its tree (the other commit from ``git archive``), so both
trees see the same machine and the same load; the two alternate (base, this, base, this, ...)
``repeats`` times per method and thread count, and the section reports the medians. Both score
the same synthetic scene with the same untrained weights
(``harness.bench.training.scoring_time``: seed 0), one warm-up call first, so the largest
difference between their scores is part of the result.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from harness.bench import archive, run_probe
from harness.provenance import ROOT, machine

DENSE_METHODS = ("ours", "o2o", "o2o_m")
"""The methods whose dense scoring has targets (docs: results/BENCHMARKS.md, dense section)."""

PROBE = """
import json, sys, time
import numpy as np
try:
    from harness.bench.training import scoring_time, synthetic_observation
except ImportError:  # a commit from before harness/bench/: the helpers were in methods/bench.py
    from methods.bench import scoring_time, synthetic_observation
method, threads, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
obs = synthetic_observation(0)
scoring_time(method, obs, threads=threads)
seconds, scores = scoring_time(method, obs, threads=threads)
np.save(out, scores)
print(json.dumps({"seconds": seconds}))
"""
"""Run inside a tree: seconds of the second of two dense scorings (the first warms caches), scores saved."""


def _probe(tree: Path, method: str, threads: int, scores: Path) -> float:
    out = run_probe(tree, PROBE, [method, str(threads), str(scores)], {"OMP_NUM_THREADS": str(threads)})
    return float(out["seconds"])


def bench_dense(
    base: str,
    *,
    methods: tuple[str, ...] = DENSE_METHODS,
    threads: tuple[int, ...] = (2,),
    repeats: int = 2,
) -> dict[str, Any]:
    """Median seconds of dense scoring per method and thread count on ``base`` and on this checkout."""
    rows: dict[str, dict[str, Any]] = {}
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        old = archive(base, Path(tmp) / "base")
        for method in methods:
            for t in threads:
                times: dict[str, list[float]] = {"before": [], "after": []}
                for _ in range(repeats):
                    for side, tree in (("before", old), ("after", ROOT)):
                        times[side].append(_probe(tree, method, t, Path(tmp) / f"{side}.npy"))
                a, b = (np.load(Path(tmp) / f"{side}.npy") for side in ("before", "after"))
                diff = float(np.max(np.abs(a - b)))
                before, after = statistics.median(times["before"]), statistics.median(times["after"])
                rows.setdefault(method, {})[str(t)] = {
                    "before_s": round(before, 2),
                    "after_s": round(after, 2),
                    "ratio": round(after / before, 3),
                    "runs": {k: [round(v, 2) for v in vs] for k, vs in times.items()},
                    "max_score_difference": diff,
                }
    seconds = round(time.perf_counter() - started, 1)
    return {"base": base, "repeats": repeats, "rows": rows, "seconds": seconds}


def dense_markdown(r: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_dense`."""
    lines = [
        "<!-- dense:begin -->",
        f"## Dense scoring: commit {r['base']} against this checkout (one 10 000-point scene, every point)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        f"Each time is the median of {r['repeats']} fresh processes per side, the sides alternating "
        "(one warm-up scoring each, untrained weights of seed 0, the same synthetic scene); the last "
        "column is the largest difference between the two sides' scores.",
        "",
        "| method | threads | before | after | after / before | runs before | runs after | max diff |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for method, by_t in r["rows"].items():
        for t, row in by_t.items():
            runs = " | ".join(", ".join(map(str, row["runs"][side])) for side in ("before", "after"))
            lines.append(
                f"| {method} | {t} | {row['before_s']} s | {row['after_s']} s | {row['ratio']}x | {runs} | "
                f"{row['max_score_difference']:.1e} |"
            )
    lines += ["", "<!-- dense:end -->"]
    return "\n".join(lines)
