"""``python -m harness bench``: throughput of every stage, written to results/BENCHMARKS.md.

Numbers are measured, never asserted in tests. Each function returns plain data; ``run``
prints a markdown report with the command and the machine.
"""

from __future__ import annotations

import platform
import statistics
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from harness import seeding


def machine() -> str:
    """A one-line description of this machine."""
    import os

    return f"{platform.machine()} {os.cpu_count()} cores, {platform.python_implementation()} {platform.python_version()}"


def bench_scenes(scenario_path: str, n: int) -> dict[str, Any]:
    """Median seconds to draw, build, settle and observe a scene, with the breakdown."""
    from harness.scenario import load_scenario
    from harness.world.scene import scene_spec

    scenario = load_scenario(scenario_path)
    rows = []
    for index in range(n):
        t0 = time.perf_counter()
        spec, world = scene_spec(scenario, index, keep_world=True)
        t_spec = time.perf_counter() - t0
        world.observe()
        t = world.timings
        rows.append({"total": time.perf_counter() - t0, "spec": t_spec, "build": t.build, "settle": t.settle,
                     "ray_cast": t.ray_cast, "sampling": t.sampling, "drafts": spec.draft + 1})
        world.close()
    return {k: statistics.median(r[k] for r in rows) for k in rows[0]} | {"scenes": n}


def bench_interactions(scenario_path: str, task: str, n: int, *, per_scene: int = 4,
                       gripper: bool = False) -> dict[str, Any]:
    """Run ``n`` random interactions over the scenario's scenes: success rate, reasons, timings."""
    from harness.interaction.points import attempt_at, draw_point
    from harness.interaction.primitives import Interactor
    from harness.scenario import load_scenario
    from harness.world.scene import build_world, scene_spec

    scenario = load_scenario(scenario_path)
    reasons: Counter = Counter()
    stages: dict[str, list[float]] = {"ik": [], "plan": [], "approach": [], "execute": [], "total": []}
    labels = 0
    done = 0
    index = 0
    while done < n:
        spec = scene_spec(scenario, index)
        world = build_world(spec, gripper=gripper)
        obs = world.observe()
        interactor = Interactor(world)
        for j in range(min(per_scene, n - done)):
            rng = seeding.rng(scenario.seed, f"bench/{task}", index, j)
            point = draw_point(obs, task, rng, handle_fraction=scenario.collection.handle_fraction)
            if point < 0:
                continue
            robot = None if gripper else spec.robots[j % len(spec.robots)]
            record = interactor.run(attempt_at(obs, point, task=task, robot=robot,
                                               seed=seeding.int_seed(scenario.seed, f"bench/{task}/a", index, j)))
            reasons[record.reason] += 1
            labels += record.label
            for key in stages:
                stages[key].append(record.timings.get(key, 0.0))
            done += 1
        world.close()
        index += 1
    return {
        "interactions": done,
        "scenes": index,
        "success_rate": labels / max(done, 1),
        "reasons": dict(reasons.most_common()),
        "median_seconds": {k: statistics.median(v) for k, v in stages.items()},
        "mean_seconds": {k: float(np.mean(v)) for k, v in stages.items()},
    }
