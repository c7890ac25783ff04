"""Field reliance: how far a learned method's scores move when its environment input is made uniform.

``harness reliance RUN`` takes a run of a frozen set and, for every learned method of the run with
its checkpoint, scores each labelled point twice: as ``harness run`` does, and with the head's
context feature (``AffordanceNet.context``: Ours' occlusion-field feature, O2O's pooled robot-point
feature) replaced by its mean over the scene's labelled points
(:meth:`methods.learned.LearnedMethod.context_reliance`). A method that reads its environment
moves; one whose field is nearly unused barely does. Per method and task it writes
``RUN/reliance.json`` (which ``harness report`` and the run's results.json carry as
``reliance``):

- ``mean_abs_logit``: the mean absolute change of the logit over the labelled points;
- ``mean_abs_score``: the same for the score (the sigmoid of the logit);
- ``ap`` and ``ap_uniform``: AP on the class-balanced subset of the scored scenes' points, as
  scored and with the context replaced.

W2A reads nothing but the point's own feature, and W2A-R only R besides, which is one placement in
every frozen scene (so already uniform within it): both are listed with ``context`` None. Each scene's
logits are cached per method and checkpoint digest under ``RUN/cache/reliance/`` (ignored by git),
so an interrupted call resumes; the clouds come from :func:`harness.evaluation.frozen.frozen_cloud`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import HarnessError


def _learned(results: dict[str, Any], task: str) -> list[str]:
    """The run's methods that score with a checkpoint for ``task`` (in the run's order)."""
    from methods.registry import entry

    return [m for m in results["methods"] if entry(m).needs_training]


def reliance_scene(
    benchmark: str, task: str, methods: tuple[str, ...], checkpoints: str, out: str, index: int
) -> dict[str, dict[str, list[float]] | None] | None:
    """Each method's logits of scene ``index``'s labelled points, as scored and context-uniform.

    None for a scene that failed to freeze; a method whose network has no context maps to None.
    """
    from harness.evaluation.frozen import frozen_cloud, frozen_scene
    from harness.evaluation.loading import load_method, method_inputs
    from harness.io import write_atomic
    from harness.world.spec import SceneSpec

    result = frozen_scene(benchmark, task, index)
    if result.get("failed"):
        return None
    spec = SceneSpec.from_json(json.dumps(result["spec"]))
    points = np.array([row["point"] for row in result["labels"]], dtype=np.int64)
    robots = np.array([spec.robots[row["robot"]] for row in result["labels"]], dtype=float).reshape(-1, 3)
    found: dict[str, dict[str, list[float]] | None] = {}
    obs = None
    for name in methods:
        sha = method_inputs(name, task, checkpoints)["sha256"]
        path = Path(out) / "cache" / "reliance" / f"{name}-{task}" / f"{index:04d}.json"
        if path.is_file():
            cached = json.loads(path.read_text())
            if cached.get("sha256") == sha:
                found[name] = cached["logits"]
                continue
        method, _meta, missing = load_method(name, task, checkpoints)
        if method is None:
            raise HarnessError(f"{name} {task}: {missing}")
        if obs is None:
            obs = frozen_cloud(result["spec"])
        pair = method.context_reliance(obs, robots if method.uses_robot else None, task, points)
        logits = None if pair is None else {"scored": pair[0].tolist(), "uniform": pair[1].tolist()}
        found[name] = logits
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json.dumps({"sha256": sha, "logits": logits}).encode())
    return found


def summarise(
    labels: np.ndarray, balanced: np.ndarray, scored: np.ndarray, uniform: np.ndarray
) -> dict[str, float | int | None]:
    """The diagnostic's numbers from the logits of every labelled point (``balanced``: the AP subset)."""
    from harness.evaluation import metrics

    def sigmoid(x: np.ndarray) -> np.ndarray:
        return 1.0 / (1.0 + np.exp(-x))

    return {
        "points": int(len(scored)),
        "mean_abs_logit": float(np.mean(np.abs(uniform - scored))) if len(scored) else None,
        "mean_abs_score": float(np.mean(np.abs(sigmoid(uniform) - sigmoid(scored)))) if len(scored) else None,
        "ap": metrics.average_precision(labels[balanced], sigmoid(scored[balanced])),
        "ap_uniform": metrics.average_precision(labels[balanced], sigmoid(uniform[balanced])),
    }


def reliance(
    directory: str | Path,
    *,
    scenes: int | None = None,
    workers: int = 1,
    command: str = "",
    progress: bool = True,
) -> dict[str, Any]:
    """Measure every learned method of the run in ``directory`` (module docstring); write and return it.

    ``scenes``: only the first that many scenes of each task (the file says how many of how many).
    """
    from harness.evaluation.labelled import labelled_points
    from harness.evaluation.report import RELIANCE, open_run
    from harness.parallel import OrderedRunner
    from harness.provenance import code_version, resolve_display_path
    from methods.registry import method_class

    out = Path(directory)
    results, benchmark, scenario = open_run(out)
    from harness.evaluation.frozen import frozen_scene, is_frozen_set

    if not is_frozen_set(benchmark):
        raise HarnessError(f"{out}: a run of {benchmark}, not of a frozen set; reliance reads frozen labels")
    checkpoints = str(resolve_display_path(results["checkpoints"]["directory"]))
    started = time.perf_counter()
    summary: dict[str, Any] = {"methods": {}, "scenes": {}, "command": command, "git": code_version()}
    for task in scenario.tasks():
        methods = tuple(_learned(results, task))
        if not methods:
            continue
        items = list(range(scenario.scenes if scenes is None else min(scenes, scenario.scenes)))
        runner = OrderedRunner(
            reliance_scene, (str(benchmark), task, methods, checkpoints, str(out)), workers=workers
        )
        iterator = runner.results(items)
        if progress:
            from tqdm import tqdm

            iterator = tqdm(iterator, total=len(items), desc=f"reliance {task}", unit="scene")
        done, per_method = [], {m: {"scored": [], "uniform": []} for m in methods}
        try:
            for index, found, _failures in iterator:
                if found is None:
                    if index in runner.errors:
                        raise HarnessError(f"{benchmark}: scene {index} {task}: {runner.errors[index]}")
                    continue
                frozen = frozen_scene(benchmark, task, index)
                done.append(
                    {"scene": index, "labels": frozen["labels"], "occluders": frozen.get("occluders")}
                )
                for name in methods:
                    if found[name] is not None:
                        for key in ("scored", "uniform"):
                            per_method[name][key] += found[name][key]
        finally:
            runner.close()
        labelled = labelled_points(done, scenario.seed, task)
        labels = labelled["label"].to_numpy()
        balanced = labelled["balanced"].to_numpy()
        summary["scenes"][task] = {"scored": len(done), "of": scenario.scenes}
        for name in methods:
            net = method_class(name).net_class
            row: dict[str, Any] = {"context": None}
            if per_method[name]["scored"] and _context_name(net, results, name, task) is not None:
                scored = np.asarray(per_method[name]["scored"], dtype=float)
                uniform = np.asarray(per_method[name]["uniform"], dtype=float)
                row = {
                    "context": _context_name(net, results, name, task),
                    **summarise(labels, balanced, scored, uniform),
                }
            summary["methods"].setdefault(name, {})[task] = row
    summary["seconds"] = round(time.perf_counter() - started, 1)
    from harness.io import write_atomic

    path = out / RELIANCE
    previous = json.loads(path.read_text()) if path.is_file() else {}
    numbers = ("methods", "scenes", "command")
    if all(previous.get(k) == json.loads(json.dumps(summary[k])) for k in numbers):
        return previous  # the same numbers again: the file keeps the commit and time that made them
    write_atomic(path, (json.dumps(summary, indent=1) + "\n").encode())
    return summary


def _context_name(net: type, results: dict[str, Any], name: str, task: str) -> str | None:
    """What the method's context feature is, from its network (W2A-R's depends on its config)."""
    config = (results["checkpoints"].get(name, {}).get(task) or {}).get("config") or {}
    model = config.get("model") or {}
    if "use_robot" in model:
        # W2A-R's only input beyond the point is R, and a frozen scene has one robot placement: its
        # robot feature is already uniform within every scene, so it has nothing to measure (0 by
        # construction), like W2A.
        return None
    if model.get("field", "field") != "field":
        return "nearest-points feature"
    return net.context_name
