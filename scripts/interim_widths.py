"""Widest paired AP half-widths of a reference run that has not finished yet.

``harness report`` needs the ``results.json`` a run writes at its end; while a long run is still
going (or was stopped), this reads the scene results it has so far (cache, else committed
archive: :func:`harness.evaluation.archive.scene_result`, in scene order up to the first missing
one) and aggregates them exactly as ``harness run`` does (:func:`harness.evaluation.report.aggregate`),
to size a frozen set's growth. Usage::

    python scripts/interim_widths.py benchmarks/test results/reference/test
"""

import statistics
import sys
from pathlib import Path

from harness.evaluation.archive import scene_result
from harness.evaluation.frozen import load_benchmark
from harness.evaluation.report import aggregate
from harness.evaluation.tables import paired_widths


def main(bench: str, out: Path) -> None:
    """Print, per task, the scenes read, the three widest AP half-widths and the median."""
    scenario = load_benchmark(bench)
    per_task = {}
    for task in scenario.tasks():
        found = []
        for index in range(scenario.scenes):
            result = scene_result(out, task, index)
            if result is None:
                break
            found.append(result)
        if found:
            per_task[task] = found
    res = aggregate(
        scenario, tuple(scenario.method_names()), per_task, checkpoints=Path("checkpoints"), seconds=0.0
    )
    widths = paired_widths(res)
    for task, scenes in res["scenes_reported"].items():
        found = widths.get(task, [])
        top = ", ".join(f"{100 * w:.2f} ({m} vs {v})" for w, m, v in found[:3])
        median = statistics.median(100 * w for w, *_ in found)
        print(f"{task}: {scenes} scenes, {len(found)} pairs; widest {top}; median {median:.2f}")


if __name__ == "__main__":
    main(sys.argv[1], Path(sys.argv[2]))
