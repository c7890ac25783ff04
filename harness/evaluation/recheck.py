"""``harness recheck RUN_DIR``: simulate some of a run's scenes again and compare them with what it kept.

A committed run is a claim that its code, checkpoints and benchmark give its numbers. Rerunning
all of a reference run takes hours; a recheck re-simulates a sample of its scenes from nothing
(a fresh directory: no cache, no archive, no cloud) with the same scenario, methods,
checkpoints and seeds, and compares each fresh result with the run's own (its cache, else its
archive, :mod:`harness.evaluation.archive`): the spec, labels, scores and every SMA rollout, and
the dense scores and replays where the run kept them. Timings are not compared.

Everything is compared exactly except the networks' scores: float32 kernels take other code paths
on other CPU generations (another host of the same CPU name gave scores up to 6e-8 apart, with
every label, reason and rollout equal), so a score counts as the same within
:data:`SCORE_TOLERANCE`. A scene is then *identical* (bit for bit), *identical within tolerance*
(only scores moved, by at most the tolerance; the largest move is named), or *DIFFERS*, listed
with the first fields that differ: what a reader would call another result. A recheck by later
code also lists what is only newer (its code digest, fields the run's code did not write yet):
the run's claim is about what it kept.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness import seeding
from harness.errors import HarnessError

IGNORED = ("timings", "seconds", "machine")
"""Fields that describe the machine, not the result."""
PROVENANCE = ("/inputs/code",)
"""Fields that name the code, not the result: a recheck by later code reports them, never as DIFFERS."""
SCORE_TOLERANCE = 1e-5
"""Largest difference of a network score (in [0, 1]) that is the same result: about 80 float32 ulps
at 1, well above the 6e-8 measured between two hosts, far below what moves an AP or a proposal."""
DENSE_QUANTUM = 1e-4
"""The dense heatmap scores are stored rounded to 4 decimals, so a score that moved within the
tolerance may move its stored value by one unit of that rounding."""
SCORE_FIELDS = {"scores": SCORE_TOLERANCE, "dense": DENSE_QUANTUM * 1.5 + SCORE_TOLERANCE}
"""Per-method fields of network scores and the difference each may show (the dense one: a unit of
its rounding, with room for the float arithmetic of the rounded values)."""


@dataclass
class Comparison:
    """How a fresh scene result compares with the run's."""

    differs: list[str] = field(default_factory=list)
    """The first differences that make it another result (JSON path, both values)."""
    largest: float = 0.0
    """The largest score difference within tolerance (0.0: bit for bit)."""
    largest_at: str | None = None
    """The JSON path of that score."""
    later: list[str] = field(default_factory=list)
    """What the recheck's code has that the run's has not, which is no other result: another code
    digest (:data:`PROVENANCE`) and fields the run predates (absent from its result)."""

    @property
    def status(self) -> str:
        """``identical``, ``identical within tolerance`` or ``DIFFERS``."""
        if self.differs:
            return "DIFFERS"
        return "identical" if self.largest == 0.0 else "identical within tolerance"


def compare(a: Any, b: Any, limit: int = 5) -> Comparison:
    """Compare the run's result ``a`` with a fresh ``b``: exact, but network scores within tolerance."""
    result = Comparison()
    _compare(a, b, "", limit, result, None)
    return result


def differences(a: Any, b: Any, path: str = "", limit: int = 5) -> list[str]:
    """JSON paths (up to ``limit``) where ``a`` and ``b`` differ, with both values; [] when equal.

    Exact everywhere, scores included (:func:`compare` allows the score tolerance).
    """
    result = Comparison()
    _compare(a, b, path, limit, result, None, tolerant=False)
    return result.differs


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _compare(
    a: Any, b: Any, path: str, limit: int, out: Comparison, tolerance: float | None, *, tolerant: bool = True
) -> None:
    if len(out.differs) >= limit:
        return
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=str):
            if key in IGNORED:
                continue
            if key not in a and tolerant:
                out.later.append(f"{path}/{key}: new since the run")
            elif key not in a or key not in b:
                out.differs.append(f"{path}/{key}: {'absent' if key not in a else 'kept'} in the run, "
                                   f"{'absent' if key not in b else 'present'} again")  # fmt: skip
            elif tolerant and f"{path}/{key}" in PROVENANCE and a[key] != b[key]:
                out.later.append(f"{path}/{key}: {json.dumps(a[key])} in the run, {json.dumps(b[key])} now")
            else:
                # A method's score lists are methods/<name>/<field>: their items may move a little.
                score = SCORE_FIELDS.get(key) if tolerant and path.count("/") == 2 and path.startswith(
                    "/methods/"
                ) else None  # fmt: skip
                _compare(a[key], b[key], f"{path}/{key}", limit, out, score, tolerant=tolerant)
            if len(out.differs) >= limit:
                return
        return
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.differs.append(f"{path}: {len(a)} items in the run, {len(b)} again")
            return
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _compare(x, y, f"{path}/{k}", limit, out, tolerance, tolerant=tolerant)
            if len(out.differs) >= limit:
                return
        return
    if a == b:
        return
    if tolerance is not None and _is_number(a) and _is_number(b) and abs(a - b) <= tolerance:
        if abs(a - b) > out.largest:
            out.largest, out.largest_at = abs(a - b), path
        return
    out.differs.append(f"{path}: {json.dumps(a)[:80]} in the run, {json.dumps(b)[:80]} again")


def comparable(kept: dict[str, Any], fresh: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Both results cut to what the run kept: outline only where it archived the scene in outline."""
    from harness.evaluation.archive import DETAIL_KEYS, compact

    detailed = any(
        key in entry or any("replay" in r for r in entry.get("sma") or [])
        for entry in kept.get("methods", {}).values()
        for key in DETAIL_KEYS
    )
    return kept, compact(fresh, detailed=detailed)


def choose_scenes(scenes: int, seed: int, sample: int) -> list[int]:
    """``sample`` scene indices drawn without replacement from the scenario's seed (sorted)."""
    rng = seeding.rng(seed, "recheck")
    return sorted(int(k) for k in rng.choice(scenes, size=min(sample, scenes), replace=False))


def recheck(
    directory: str | Path,
    *,
    scenes: list[int] | None = None,
    sample: int = 4,
    workers: int = 1,
    address: str | None = None,
) -> dict[str, Any]:
    """Re-simulate scenes of the run in ``directory`` and compare; {task: {scene: Comparison}}."""
    from harness.evaluation.archive import scene_result
    from harness.evaluation.report import open_run
    from harness.evaluation.run import evaluate_scene
    from harness.parallel import OrderedRunner
    from harness.provenance import resolve_display_path

    out = Path(directory)
    results, scenario_path, scenario = open_run(out)
    if scenes is None:
        scenes = choose_scenes(scenario.scenes, scenario.seed, sample)
    bad = [k for k in scenes if not 0 <= k < scenario.scenes]
    if bad:
        raise HarnessError(f"--scenes {bad}: the run has scenes 0..{scenario.scenes - 1}")
    names = tuple(results["methods"])
    checkpoints = str(resolve_display_path(results["checkpoints"]["directory"]))
    report: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="recheck_") as fresh_dir:
        for task in scenario.tasks():
            kept = {k: scene_result(out, task, k) for k in scenes}
            missing = [k for k, r in kept.items() if r is None]
            if missing:
                raise HarnessError(
                    f"{out}: has no result of {task} scene(s) {missing} (neither cached nor archived); "
                    "recheck scenes the run has finished"
                )
            args = (str(Path(scenario_path).resolve()), task, names, checkpoints, fresh_dir,
                    results.get("plugins", {}), int(results.get("replays", 1)))  # fmt: skip
            runner = OrderedRunner(evaluate_scene, args, workers=workers, address=address)
            try:
                for index, fresh, _ in runner.results(list(scenes)):
                    if fresh is None:
                        failed = Comparison([f"not simulated: {runner.errors.get(index)}"])
                        report.setdefault(task, {})[index] = failed
                        continue
                    a, b = comparable(kept[index], fresh)
                    comparison = compare(a, b)
                    found = comparison.differs
                    where = kept[index].get("machine", "an unrecorded machine")
                    if found and where != fresh.get("machine"):
                        found.append(
                            f"(the run simulated it on {where}, this recheck on {fresh.get('machine')}: "
                            "PhysX, IK and planning follow the CPU's floating point)"
                        )
                    elif found:
                        # Measured on results/reference/test (docs/PROTOCOL.md section 9): the
                        # recorded name is the CPU's model name only, and two hosts of one name
                        # gave clouds and network scores that differ in their last bits.
                        found.append(
                            f"(the run and this recheck both record {where}; the name is the CPU "
                            "model's only, and another host of that name can differ in the last bits "
                            "of the cloud and the network scores: docs/PROTOCOL.md section 9)"
                        )
                    report.setdefault(task, {})[index] = comparison
            finally:
                runner.close()
    return report
