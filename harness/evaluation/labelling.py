"""A scene's base result (its settled spec) and its labels: the work a run and a freeze share.

:mod:`harness.evaluation.run` labels and scores a scene; :mod:`harness.evaluation.frozen`
labels it once and stores the labels. Both call these, so they live below both.
"""

from __future__ import annotations

import json
import time
from typing import Any

from harness.errors import HarnessError


def base_result(scenario, task: str, index: int) -> dict[str, Any]:
    """Scene ``index``'s settled spec and occluders for ``task`` (no labels yet), or its failure."""
    from harness.world.scene import scene_spec

    try:
        spec = scene_spec(scenario, index)
    except HarnessError as exc:
        return {"scene": index, "task": task, "failed": str(exc), "methods": {}}
    return {
        "scene": index,
        "task": task,
        "failed": None,
        "spec": json.loads(spec.to_json()),
        "occluders": len(spec.occluders),
        "occluder_categories": [o.category for o in spec.occluders],
        "methods": {},
        "timings": {},
    }


def label_scene(scenario, result: dict[str, Any], task: str, index: int, *, free_space: bool = True):
    """(World, Observation) of a base result, labelling its points first if it has none.

    The labels: ``points_per_scene`` points simulated with the Panda at R and the oracle
    planner, and again without the occluders (:func:`harness.interaction.labels.label_points`)
    unless ``free_space`` is False (the rows then carry no free-space label; the labels with the
    occluders are the same either way).
    """
    from harness.interaction.labels import FreeSpace, label_points
    from harness.interaction.primitives import Interactor
    from harness.world.scene import build_world
    from harness.world.spec import SceneSpec

    spec = SceneSpec.from_json(json.dumps(result["spec"]))
    t0 = time.perf_counter()
    world = build_world(spec)
    obs = world.observe()
    timings = result.setdefault("timings", {})
    timings["world_s"] = round(time.perf_counter() - t0, 4)
    if "labels" not in result:
        free = FreeSpace(spec) if free_space else None
        split: dict[str, float] = {}
        try:
            result["labels"] = label_points(
                scenario, spec, obs, Interactor(world), task, index, free=free, timings=split
            )
        finally:
            if free is not None:
                free.close()
        timings.update(split)
    if "occluder_tops" not in result:
        from harness.evaluation.influence import movable_visible_share

        result["occluder_sources"] = [o.source for o in spec.occluders]
        result["occluder_tops"] = occluder_tops(world)
        result["visible_share"] = movable_visible_share(world)
    return world, obs


def occluder_tops(world) -> list[float]:
    """Each occluder's top above the ground (m), from its collision pieces in the settled scene."""
    tops: dict[int, float] = {}
    for mesh in world.labelled_meshes():
        if mesh.occluder >= 0:
            tops[mesh.occluder] = max(tops.get(mesh.occluder, 0.0), float(mesh.mesh.bounds[1][2]))
    return [round(tops[k], 4) for k in sorted(tops)]
