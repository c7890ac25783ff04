"""A fixed list of labelled attempts, to show that a speed-up changed no label.

Any change to the interaction that could alter an outcome (fewer physics steps, cheaper contact
checks, a faster control loop) is checked by labelling the same attempts before and after:
``python -m harness bench --only agreement --n 300`` writes the labels, ``--check FILE`` compares
them with a file written before the change. The list is a pure function of ``n``: scenes of
scenarios/train.yaml with exactly 1 and exactly 5 occluders, push and pull, the Panda at R with
the oracle planner, ``PER_SCENE`` points per scene from the stream ``agreement/<task>``. Scenes
that cannot be built with that many occluders are skipped (and named in the output).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from harness import seeding

SCENARIO = "scenarios/train.yaml"
"""The scenario whose scenes the attempts are drawn in (never a test scenario)."""
CASES = (("push", 1), ("push", 5), ("pull", 1), ("pull", 5))
"""(task, occluders per scene) of the list, each with a quarter of the attempts."""
PER_SCENE = 4
"""Attempts per scene and case."""
MAX_SCENES = 200
"""Scenes tried per case before giving up (5-occluder scenes often have no room)."""


def _case_units(n: int) -> list[tuple[str, int, int]]:
    """(task, occluders, attempts) per case: ``n`` split over CASES, the first cases take the rest."""
    base, extra = divmod(n, len(CASES))
    return [(task, k, base + (1 if i < extra else 0)) for i, (task, k) in enumerate(CASES)]


def label_case(task: str, occluders: int, count: int, root: str | Path = ".") -> dict[str, Any]:
    """Label the first ``count`` attempts of one case; returns rows and the scenes skipped."""
    from harness.errors import HarnessError
    from harness.interaction.points import DistinctPoints, attempt_at
    from harness.interaction.primitives import Interactor
    from harness.scenario import load_scenario
    from harness.world.scene import build_world, scene_spec

    scenario = load_scenario(Path(root) / SCENARIO).with_occluders(occluders)
    rows: list[dict[str, Any]] = []
    skipped: list[int] = []
    for index in range(MAX_SCENES):
        if len(rows) >= count:
            break
        try:
            spec = scene_spec(scenario, index)
        except HarnessError:
            skipped.append(index)
            continue
        world = build_world(spec)
        physics = _time_physics(world)
        try:
            obs = world.observe()
            interactor = Interactor(world)
            drawer = DistinctPoints(obs, task, handle_fraction=scenario.collection.handle_fraction)
            for j in range(min(PER_SCENE, count - len(rows))):
                rng = seeding.rng(scenario.seed, f"agreement/{task}", index, j)
                point = drawer.draw(rng)
                if point < 0:
                    continue
                attempt = attempt_at(
                    obs,
                    point,
                    task=task,
                    robot=spec.robots[j % len(spec.robots)],
                    seed=seeding.int_seed(scenario.seed, f"agreement/{task}/a", index, j),
                )
                t0 = time.perf_counter()
                physics[0] = 0.0
                record = interactor.run(attempt)
                rows.append(
                    {
                        "case": f"{task}_{occluders}occ",
                        "scene": index,
                        "j": j,
                        "label": int(record.label),
                        "reason": record.reason,
                        "sim_steps": int(record.sim_steps),
                        "seconds": round(time.perf_counter() - t0, 4),
                        "physics_seconds": round(physics[0], 4),
                    }
                )
        finally:
            world.close()
    return {"rows": rows, "skipped": skipped}


def _time_physics(world) -> list[float]:
    """Accumulate the seconds spent inside PhysX steps of ``world`` into the returned cell.

    The floor of an attempt's cost without changing its physics: everything else (control,
    contact checks, planning, IK) is what a speed-up can still remove.
    """
    scene = world.env.scene
    step = scene.step
    total = [0.0]

    def timed() -> None:
        t = time.perf_counter()
        step()
        total[0] += time.perf_counter() - t

    scene.step = timed  # instance attribute: ManiSkill calls self.scene.step()
    return total


def label_attempts(n: int, *, workers: int = 1, root: str | Path = ".") -> dict[str, Any]:
    """Labels of the fixed list of ``n`` attempts (one parallel unit per case), with timings."""
    from harness.parallel import OrderedRunner

    units = _case_units(n)
    runner = OrderedRunner(_label_unit, (units, str(root)), workers=workers)
    rows: list[dict[str, Any]] = []
    skipped: dict[str, list[int]] = {}
    t0 = time.perf_counter()
    try:
        for i, result, _ in runner.results(list(range(len(units)))):
            task, k, _count = units[i]
            rows += result["rows"]
            skipped[f"{task}_{k}occ"] = result["skipped"]
    finally:
        runner.close()
    from harness.provenance import code_version, source_digest

    return {
        "n": n,
        "code": code_version(),
        "source": source_digest(),
        "workers": workers,
        "rows": rows,
        "skipped_scenes": skipped,
        "seconds": round(time.perf_counter() - t0, 2),
    }


def _label_unit(units: list[tuple[str, int, int]], root: str, i: int) -> dict[str, Any]:
    task, k, count = units[i]
    return label_case(task, k, count, root)


def compare(before: dict[str, Any], after: dict[str, Any]) -> dict[str, Any]:
    """Label and reason agreement of two label files of the same list (matched by case, scene, j)."""
    key = lambda r: (r["case"], r["scene"], r["j"])  # noqa: E731
    old = {key(r): r for r in before["rows"]}
    new = {key(r): r for r in after["rows"]}
    common = sorted(set(old) & set(new))
    label_diff = [k for k in common if old[k]["label"] != new[k]["label"]]
    reason_diff = [k for k in common if old[k]["reason"] != new[k]["reason"]]
    steps_before = sum(old[k]["sim_steps"] for k in common)
    steps_after = sum(new[k]["sim_steps"] for k in common)
    return {
        "attempts": len(common),
        "only_before": len(set(old) - set(new)),
        "only_after": len(set(new) - set(old)),
        "label_agreement": 1.0 - len(label_diff) / max(len(common), 1),
        "label_differences": [
            {"case": k[0], "scene": k[1], "j": k[2], "before": old[k]["reason"], "after": new[k]["reason"]}
            for k in label_diff
        ],
        "reason_agreement": 1.0 - len(reason_diff) / max(len(common), 1),
        "reason_differences": [
            {"case": k[0], "scene": k[1], "j": k[2], "before": old[k]["reason"], "after": new[k]["reason"]}
            for k in reason_diff
        ],
        "sim_steps_before": steps_before,
        "sim_steps_after": steps_after,
        "seconds_before": round(sum(old[k]["seconds"] for k in common), 2),
        "seconds_after": round(sum(new[k]["seconds"] for k in common), 2),
    }
