"""The harness run: every method on the same scenes, points, robot positions and seeds.

Per task and scene (one work item, cached on disk so an interrupted run resumes, and archived
in outline, :mod:`harness.evaluation.archive`, so another checkout resumes too):
1. the settled scene and its observation (from the scenario seed);
2. ``points_per_scene`` target points on movable parts, labelled once by simulation with the
   Panda at R and the oracle planner, shared by every method, and labelled again with every
   occluder removed (the run's occluder influence, :mod:`harness.evaluation.influence`);
3. each method's scores of those points (and of every target point, for the recording);
4. each method's SMA proposals (same seed stream for every method), executed in simulation with
   the robot at R, planned around the method's planner geometry (RRT-CA: the observed cloud).
Then the metrics (docs/PROTOCOL.md section 9) over the class-balanced labelled set, with bootstrap CIs
over scenes, and the outputs (see :mod:`harness.evaluation.report`).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from harness import seeding
from harness.errors import HarnessError
from harness.evaluation.archive import Archiver, gallery_order, read_entry, scene_result
from harness.evaluation.frozen import frozen_scene, is_frozen_set, load_benchmark, verify
from harness.evaluation.labelling import base_result, label_scene
from harness.evaluation.layout import cloud_path, mesh_path, scene_cache
from harness.evaluation.loading import CHECKPOINTS, load_method, method_inputs
from harness.io import write_atomic
from harness.provenance import machine

GALLERY_SCENES = 4
"""Scenes the results page's gallery draws by default (``--gallery N``)."""


def scene_inputs(scenario) -> dict[str, str]:
    """What a scene's cached labels and rollouts depend on: the scenario's contents and the code.

    The scenario counts as :meth:`~harness.scenario.Scenario.scene_digest` (everything but the
    number of scenes, which decides no one scene), the code as
    :func:`~harness.provenance.scene_code_digest` (the sources, not the commit, less the modules
    that only present results: a run resumes across commits that change no code or only tables
    and the command line, and not across uncommitted edits of the code that computes a scene).
    """
    from harness.provenance import scene_code_digest

    return {"scenario": scenario.scene_digest(), "code": scene_code_digest()}


def same_scene_inputs(found: dict[str, Any] | None, key: dict[str, str]) -> bool:
    """Whether a cached result made from inputs ``found`` holds for ``key`` (:func:`scene_inputs`).

    The scenario must be the same; the code the same or declared equivalent to it
    (:mod:`harness.scene_lineage`: a change that alters no scene's result).
    """
    from harness.scene_lineage import accepted

    return (
        isinstance(found, dict)
        and found.get("scenario") == key["scenario"]
        and found.get("code") in accepted(key["code"])
    )


def evaluate_scene(
    scenario_path: str,
    task: str,
    methods: tuple[str, ...],
    checkpoints: str,
    out: str,
    plugins: dict[str, tuple[str, str]],
    replays: int,
    index: int,
) -> dict[str, Any]:
    """Labels, scores and SMA rollouts of one scene for one task (cached; resumes per method).

    ``plugins`` (name -> (import path, source)) registers the run's plugin methods in this
    process first: a Ray worker starts with the built-in table only. The first ``replays``
    rollouts of each method that move the arm keep their trajectory (link poses at 20 frames per
    simulated second, :class:`harness.recording.TrajectoryRecorder`) for the recording.
    """
    from harness import recording
    from harness.interaction.points import attempt_at, proposal_candidates
    from harness.interaction.primitives import Interactor
    from harness.interaction.record import NOT_MOVED_REASONS
    from harness.world.spec import SceneSpec
    from methods.registry import register

    for name, (target, source) in plugins.items():
        register(name, target, source)

    scenario = load_benchmark(scenario_path)
    seed, ev = scenario.seed, scenario.evaluation
    cache = scene_cache(Path(out), task, index)
    key = scene_inputs(scenario)
    # The cache is complete; without it, the committed archive (harness.evaluation.archive) has
    # everything but what only the recording draws, so a later checkout resumes the run from it.
    result: dict[str, Any] = scene_result(Path(out), task, index) or {}
    if result and not same_scene_inputs(result.get("inputs"), key):
        result = {}  # made from another scenario or code version: every label is stale
    inputs = {m: method_inputs(m, task, checkpoints) for m in methods}
    done = result.get("methods", {})
    # A method is reused only if it ran (not missing) on exactly the same checkpoint.
    todo = [
        m for m in methods if m not in done or done[m].get("missing") or done[m].get("inputs") != inputs[m]
    ]
    if result and (result.get("failed") or not todo):
        return result
    t0 = time.perf_counter()
    if not result:
        result = (
            frozen_scene(scenario_path, task, index)
            if is_frozen_set(scenario_path)
            else base_result(scenario, task, index)
        )
        result["inputs"] = key
        result.setdefault("timings", {})["spec_s"] = round(time.perf_counter() - t0, 4)
        if result.get("failed"):
            _save(cache, result)
            return result
    if result.get("failed"):
        return result
    # A method still without a usable checkpoint needs no world: it is recorded missing again.
    changed = False
    for name in list(todo):
        method, meta, missing = load_method(name, task, checkpoints)
        if method is None:
            entry = {"missing": missing, "meta": meta, "inputs": inputs[name]}
            changed |= result["methods"].get(name) != entry
            result["methods"][name] = entry
            todo.remove(name)
    if not todo and "labels" in result:
        if changed:
            _save(cache, result)
        return result
    labelled = "labels" in result
    world, obs = label_scene(scenario, result, task, index)
    cloud = cloud_path(Path(out), index)
    if not cloud.is_file():
        cloud.parent.mkdir(parents=True, exist_ok=True)
        obs.save(cloud)
    timings = result.setdefault("timings", {})
    timings["labels" if not labelled else "rebuild"] = time.perf_counter() - t0
    spec = SceneSpec.from_json(json.dumps(result["spec"]))
    interactor = Interactor(world)
    robot = spec.robots[0]
    bodies = [(f"robot/{link.name}", link._objs[0]) for link in world.env.agent.robot.get_links()]
    bodies += [(f"target/{link.name}", link._objs[0]) for link in world.env.target.get_links()]
    meshes = mesh_path(Path(out), index)
    if replays and not meshes.is_file():
        recording.save_meshes(meshes, recording.body_meshes(bodies))
    candidates = proposal_candidates(obs, ev.proposal_points)
    for name in todo:
        t1 = time.perf_counter()
        method, meta, missing = load_method(name, task, checkpoints)
        entry: dict[str, Any] = {"missing": missing, "meta": meta, "inputs": inputs[name]}
        if method is None:
            result["methods"][name] = entry
            continue
        r_arg = None if not method.uses_robot else np.asarray(robot, dtype=float)
        split: dict[str, Any] = {"load_s": round(time.perf_counter() - t1, 4)}
        if method.has_affordance:
            t2 = time.perf_counter()
            entry["scores"] = [float(s) for s in labelled_scores(method, obs, spec, result["labels"], task)]
            split["score_s"] = round(time.perf_counter() - t2, 4)
            t2 = time.perf_counter()
            dense = method.score(obs, r_arg, task, candidates)
            entry["dense"] = [round(float(s), 4) for s in dense]
            split["dense_s"] = round(time.perf_counter() - t2, 4)
        t2 = time.perf_counter()
        proposals = method.propose(
            obs,
            r_arg,
            task,
            seeding.rng(seed, f"eval/sma/{task}", index),
            n=ev.sma_proposals_per_scene,
            threshold=ev.confidence_threshold,
            candidates=candidates,
        )
        split["propose_s"] = round(time.perf_counter() - t2, 4)
        split["rollouts_s"] = []
        rollouts = []
        captured = 0
        for k, point in enumerate(proposals):
            t2 = time.perf_counter()
            attempt = attempt_at(
                obs,
                int(point),
                task=task,
                robot=robot,
                planner=method.planner,
                seed=seeding.int_seed(seed, f"eval/sma/{task}/exec", index, k),
            )
            # Observing reads poses only: a captured rollout is the same rollout.
            recorder = recording.TrajectoryRecorder(bodies) if captured < replays else None
            interactor.observers[:] = [recorder] if recorder is not None else []
            record = interactor.run(attempt, cloud_xyz=obs.xyz)
            interactor.observers.clear()
            rollout = {
                "point": int(point),
                "label": record.label,
                "reason": record.reason,
                "steps": record.sim_steps,
            }
            if recorder is not None and record.reason not in NOT_MOVED_REASONS:
                rollout["replay"] = {**recorder.to_dict(), "contact": record.contact}
                captured += 1
            rollouts.append(rollout)
            split["rollouts_s"].append(round(time.perf_counter() - t2, 4))
        entry["sma"] = rollouts
        entry["seconds"] = time.perf_counter() - t1
        entry["timings"] = split
        result["methods"][name] = entry
    world.close()
    result["machine"] = machine()  # the CPU decides the floating point of what was just simulated
    _save(cache, result)
    return result


def labelled_scores(method, obs, spec, labels: list[dict[str, Any]], task: str) -> np.ndarray:
    """``method``'s score of each labelled point of a scene, each from the robot placement it was labelled at.

    ``harness run`` and ``harness noise`` both score through this, so their scores are the same."""
    points = np.array([row["point"] for row in labels], dtype=np.int64)
    robots = np.array([row["robot"] for row in labels], dtype=int)
    scores = np.zeros(len(points))
    for k in np.unique(robots):
        sel = robots == k
        rk = None if not method.uses_robot else np.asarray(spec.robots[k], dtype=float)
        scores[sel] = method.score(obs, rk, task, points[sel])
    return scores


def _save(path: Path, result: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(result).encode())


def run(
    scenario_path: str | Path,
    *,
    methods: list[str] | None = None,
    checkpoints: str | Path | None = None,
    out: str | Path | None = None,
    rerun: str | Path | None = None,
    workers: int = 1,
    address: str | None = None,
    progress: bool = True,
    replays: int = 1,
    gallery: int = GALLERY_SCENES,
) -> dict[str, Any]:
    """Evaluate the scenario's methods on its scenes; write results, tables, plots, the page, the recording.

    ``replays``: rollouts per method and scene whose trajectory is kept for the recording (the
    recording shows each method's first; ``harness report`` never simulates). ``gallery``: scenes
    drawn in the results page's gallery (their clouds and dense scores are archived).
    """
    import sys

    from harness.evaluation import report
    from harness.parallel import OrderedRunner
    from methods.registry import plugin_targets, resolve_methods

    scenario = load_benchmark(scenario_path)
    if is_frozen_set(scenario_path):
        verify(scenario_path)  # a changed shard or another world version: refused before any work
    resolved, broken = resolve_methods(methods or scenario.method_names())
    for spec, why in broken.items():
        print(f"error: method {spec} is left out of the run: {why}", file=sys.stderr)
    if not resolved:
        raise HarnessError(f"{scenario_path}: no method to run: " + "; ".join(broken.values()))
    names = tuple(resolved)
    plugins = plugin_targets(names)
    checkpoints = Path(checkpoints) if checkpoints else CHECKPOINTS
    out = Path(out) if out else Path("results") / scenario.name
    out.mkdir(parents=True, exist_ok=True)
    for task in scenario.tasks():
        for index in range(scenario.scenes):
            read_entry(out, task, index)  # a damaged archive entry is refused before any work
    archiver = Archiver(
        out, names, replays, frozenset(gallery_order(scenario.seed, scenario.scenes)[:gallery])
    )
    t0 = time.perf_counter()
    per_task: dict[str, list[dict[str, Any]]] = {}
    runner = None
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(scenario.tasks()) * scenario.scenes, unit="scene", dynamic_ncols=True)
    try:
        for task in scenario.tasks():
            runner = OrderedRunner(
                evaluate_scene,
                (
                    str(Path(scenario_path).resolve()),
                    task,
                    names,
                    str(checkpoints),
                    str(out),
                    plugins,
                    replays,
                ),
                workers=workers,
                address=address,
            )
            scenes = []
            for index, result, failures in runner.results(list(range(scenario.scenes))):
                if result is None:
                    result = {
                        "scene": index,
                        "task": task,
                        "methods": {},
                        "failed": f"worker failed {failures} times: {runner.errors.get(index)}",
                    }
                scenes.append(result)
                archiver.add(task, result)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix_str(f"{task} scene {index}")
            runner.close()
            per_task[task] = scenes
    finally:
        if runner is not None:
            runner.close()
        if bar is not None:
            bar.close()
    results = report.aggregate(
        scenario, names, per_task, checkpoints=checkpoints, seconds=time.perf_counter() - t0
    )
    results["method_errors"] = broken
    results["replays"] = replays
    results["gallery"] = gallery
    results["plugins"] = {name: list(value) for name, value in plugins.items()}
    report.write_all(results, per_task, out, rerun=rerun, scenario=scenario, replays=replays, gallery=gallery)
    built = [s for scenes in per_task.values() for s in scenes if not s.get("failed")]
    if not built:
        reasons = sorted({s["failed"] for scenes in per_task.values() for s in scenes})
        raise HarnessError(
            f"{scenario_path}: no scene could be built ({'; '.join(reasons)}); fix the scenario "
            f"(the empty results are in {out})"
        )
    if broken:
        raise HarnessError(
            f"{len(broken)} method(s) could not be loaded and were left out: "
            + "; ".join(broken.values())
            + f". The other methods ran; their results are in {out}"
        )
    return results
