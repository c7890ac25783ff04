"""How two archives of the same run's scenes differ: what a re-scoring on another host changed.

Reads the archived scene results (:func:`harness.evaluation.archive.read_entry`) of ``task``
scenes ``first``..``last`` from two run directories and counts, per scene, whether the labels
match, whether the cloud changed (Random hashes the queried points' coordinates, so its scores
change only when the cloud does), the largest change of any other method's scores, and which
methods' SMA proposals or outcomes changed. docs/PROTOCOL.md section 9 quotes its output for
push scenes 0-223 of results/reference/test. Usage (the old archive taken from git)::

    mkdir -p /tmp/old && git archive c6d0a48 results/reference/test/archive/push | tar -x -C /tmp/old
    python scripts/compare_archives.py /tmp/old/results/reference/test results/reference/test push 0 223
"""

import sys
from collections import Counter
from pathlib import Path

import numpy as np

from harness.evaluation.archive import read_entry
from harness.evaluation.recheck import differences

LAST_BITS = 1e-5
"""Score changes up to this size are counted as last-bit changes."""


def _outline(entry: dict) -> list[tuple]:
    """A method's SMA trials as (proposed point, label)."""
    return [(r.get("point"), r.get("label")) for r in entry.get("sma") or []]


def main(old_dir: str, new_dir: str, task: str, first: str, last: str) -> None:
    """Print the counts for ``task`` scenes ``first``..``last`` (inclusive)."""
    counts: Counter[str] = Counter()
    sma: Counter[str] = Counter()
    largest = 0.0
    for index in range(int(first), int(last) + 1):
        old, new = read_entry(Path(old_dir), task, index), read_entry(Path(new_dir), task, index)
        if old is None or new is None:
            sys.exit(f"{task} scene {index}: not archived in {old_dir if old is None else new_dir}")
        counts["scenes"] += 1
        counts["differing"] += bool(differences(old, new, limit=1))
        counts["same labels"] += old["labels"] == new["labels"]
        cloud = old["methods"]["random"].get("scores") != new["methods"]["random"].get("scores")
        moved = max(
            float(np.abs(np.subtract(entry["scores"], new["methods"][name]["scores"])).max())
            for name, entry in old["methods"].items()
            if name != "random" and "scores" in entry
        )
        largest = max(largest, moved)
        counts["cloud changed"] += cloud
        counts["cloud changed, scores moved > 1e-5"] += cloud and moved > LAST_BITS
        counts["last bits only (<= 1e-5)"] += not cloud and moved <= LAST_BITS
        for name, entry in old["methods"].items():
            sma[name] += _outline(entry) != _outline(new["methods"][name])
    for key, value in counts.items():
        print(f"{key}: {value}")
    print(f"largest change of a network score: {largest:.3g}")
    print("scenes whose SMA proposals or outcomes changed, per method:", dict(sma))


if __name__ == "__main__":
    if len(sys.argv) != 6:
        sys.exit(__doc__)
    main(*sys.argv[1:])
