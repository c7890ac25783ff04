"""``harness recheck RUN_DIR``: simulate some of a run's scenes again and compare them with what it kept.

A committed run is a claim that its code, checkpoints and benchmark give its numbers. Rerunning
all of a reference run takes hours; a recheck re-simulates a sample of its scenes from nothing
(a fresh directory: no cache, no archive, no cloud) with the same scenario, methods,
checkpoints and seeds, and compares each fresh result with the run's own (its cache, else its
archive, :mod:`harness.evaluation.archive`): the spec, labels, scores and every SMA rollout, and
the dense scores and replays where the run kept them. Timings are not compared. A result that
differs is listed with the first fields that differ.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

from harness import seeding
from harness.errors import HarnessError

IGNORED = ("timings", "seconds", "machine")
"""Fields that describe the machine, not the result."""


def differences(a: Any, b: Any, path: str = "", limit: int = 5) -> list[str]:
    """JSON paths (up to ``limit``) where ``a`` and ``b`` differ, with both values; [] when equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        found: list[str] = []
        for key in sorted(set(a) | set(b), key=str):
            if key in IGNORED:
                continue
            if key not in a or key not in b:
                found.append(f"{path}/{key}: {'absent' if key not in a else 'kept'} in the run, "
                             f"{'absent' if key not in b else 'present'} again")  # fmt: skip
            else:
                found += differences(a[key], b[key], f"{path}/{key}", limit - len(found))
            if len(found) >= limit:
                break
        return found[:limit]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items in the run, {len(b)} again"]
        found = []
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            found += differences(x, y, f"{path}/{k}", limit - len(found))
            if len(found) >= limit:
                break
        return found[:limit]
    return [] if a == b else [f"{path}: {json.dumps(a)[:80]} in the run, {json.dumps(b)[:80]} again"]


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
    """Re-simulate scenes of the run in ``directory`` and compare; {task: {scene: [differences]}}."""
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
                        report.setdefault(task, {})[index] = [f"not simulated: {runner.errors.get(index)}"]
                        continue
                    a, b = comparable(kept[index], fresh)
                    found = differences(a, b)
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
                    report.setdefault(task, {})[index] = found
            finally:
                runner.close()
    return report
