"""The Rerun recording of a harness run: the methods compared side by side on the same scenes.

Entity paths (timeline ``scene`` steps through the scenes; push and pull in separate trees):
- ``world/scene/cloud`` (coloured by segment), ``world/scene/robot`` (the base position R);
- ``world/<task>/methods/<method>/affordance``: the method's heatmap over the target points;
- ``world/<task>/methods/<method>/proposals``: its SMA proposals as arrows along the approach,
  green on success, red on failure;
- ``world/<task>/replay/<method>/...``: the method's first SMA rollout that moved the arm (the
  first scene and proposal whose plan was executed), re-simulated on the ``sim_time`` timeline:
  the scene's cloud, then the robot and target links as meshes with one transform per step;
- ``metrics/<task>/<metric>/<method>``: each metric as a series over the ``scene`` timeline,
  computed on scenes 0..i, so the line ends at the run's value.
The blueprint has one tab per task, each with one 3D view per method, and the metric series.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from harness import recording
from harness.scenario import Scenario
from harness.world.observation import Observation


def _heat(scores: np.ndarray) -> np.ndarray:
    """Scores in [0, 1] to colours (blue low, red high)."""
    s = np.clip(np.asarray(scores, dtype=float), 0.0, 1.0)[:, None]
    low, high = np.array([40, 60, 220]), np.array([240, 40, 30])
    return (low * (1 - s) + high * s).astype(np.uint8)


NOT_MOVED = frozenset({"ik_fail", "approach_blocked", "plan_fail", "start_invalid"})
"""Reasons with which a rollout ends before the arm leaves its ready pose (nothing to replay)."""


def blueprint(methods: list[str], tasks: list[str]):
    """Per task a tab: one 3D view per method (scene cloud, heatmap, proposals, replay) and the metrics."""
    import rerun.blueprint as rrb

    tabs = []
    for task in tasks:
        views = [
            rrb.Spatial3DView(
                name=f"{m} {task}",
                origin="world",
                contents=[
                    "+ world/scene/**",
                    f"+ world/{task}/methods/{m}/**",
                    f"+ world/{task}/replay/{m}/**",
                ],
            )
            for m in methods
        ]
        series = rrb.Horizontal(
            *(
                rrb.TimeSeriesView(name=f"{task} {key}", origin=f"metrics/{task}/{key}")
                for key in ("f_score", "ap", "sma")
            )
        )
        tabs.append(rrb.Vertical(rrb.Grid(*views), series, row_shares=[3, 1], name=task))
    return rrb.Blueprint(rrb.Tabs(*tabs))


def write_recording(
    path: Path,
    results: dict[str, Any],
    per_task: dict[str, list[dict[str, Any]]],
    scenario: Scenario,
    out: Path,
    checkpoints: Path,
) -> Path:
    """Write the recording of the run whose raw data is in ``out`` to ``path``."""
    import rerun as rr

    from harness.evaluation.run import cloud_path, proposal_candidates

    names = list(results["methods"])
    rec = recording.open_recording(path, blueprint=blueprint(names, list(per_task)))
    for task, scenes in per_task.items():
        for scene in scenes:
            if scene.get("failed"):
                continue
            index = scene["scene"]
            cloud = cloud_path(out, index)
            if not cloud.is_file():
                continue
            obs = Observation.load(cloud)
            rec.set_time("scene", sequence=index)
            rec.log(
                "world/scene/cloud",
                rr.Points3D(obs.xyz, colors=recording.SEGMENT_COLORS[obs.segment], radii=0.003),
            )
            rec.log(
                "world/scene/robot",
                rr.Points3D([scene["spec"]["robots"][0]], colors=[[40, 200, 90]], radii=0.05, labels=["R"]),
            )
            target = proposal_candidates(obs, scenario.evaluation.proposal_points)
            for name in names:
                entry = scene["methods"].get(name, {})
                base = f"world/{task}/methods/{name}"
                if entry.get("dense") is not None and len(entry["dense"]) == len(target):
                    rec.log(
                        f"{base}/affordance",
                        rr.Points3D(obs.xyz[target], colors=_heat(entry["dense"]), radii=0.005),
                    )
                rollouts = entry.get("sma") or []
                if rollouts:
                    idx = np.array([r["point"] for r in rollouts])
                    colors = [[40, 200, 90] if r["label"] else [230, 60, 60] for r in rollouts]
                    rec.log(
                        f"{base}/proposals",
                        rr.Arrows3D(
                            origins=obs.xyz[idx] + 0.15 * obs.normal[idx],
                            vectors=-0.15 * obs.normal[idx],
                            colors=colors,
                            labels=[r["reason"] for r in rollouts],
                        ),
                    )
    _log_metric_series(rec, results, per_task, scenario)
    _replay_first_rollouts(rec, per_task, names, scenario, out, checkpoints)
    rec.flush()
    return path


def _log_metric_series(rec, results: dict[str, Any], per_task, scenario: Scenario) -> None:
    """F-score, AP and SMA of each method over scenes 0..i, a series per method (ends at the run's value)."""
    import rerun as rr

    from harness.evaluation import metrics
    from harness.evaluation.report import _labelled, _scores

    for task, scenes in per_task.items():
        labelled = _labelled(scenes, scenario.seed, task)
        balanced = labelled[labelled["balanced"]]
        for name in results["methods"]:
            if results["metrics"][name][task]["missing"]:
                continue
            title = results["metrics"][name][task]["title"] or name
            for key in ("f_score", "ap", "sma"):
                rec.log(f"metrics/{task}/{key}/{name}", rr.SeriesLines(names=title), static=True)
            scores = _scores(name, scenes, balanced)
            wins: list[float] = []
            for scene in scenes:
                index = scene["scene"]
                rec.set_time("scene", sequence=index)
                wins += [float(r["label"]) for r in scene.get("methods", {}).get(name, {}).get("sma", [])]
                if wins:
                    rec.log(f"metrics/{task}/sma/{name}", rr.Scalars(metrics.sma(np.asarray(wins))))
                if scores is None:
                    continue
                upto = (balanced["scene"] <= index).to_numpy()
                y = balanced["label"].to_numpy()[upto]
                if len(y) and y.min() != y.max():
                    rec.log(f"metrics/{task}/f_score/{name}", rr.Scalars(metrics.f_score(y, scores[upto])))
                    rec.log(
                        f"metrics/{task}/ap/{name}", rr.Scalars(metrics.average_precision(y, scores[upto]))
                    )


def first_moved_rollout(scenes: list[dict[str, Any]], name: str) -> tuple[dict[str, Any], int] | None:
    """(scene, proposal index) of the method's first SMA rollout whose arm moved, or None."""
    for scene in scenes:
        if scene.get("failed"):
            continue
        for k, rollout in enumerate(scene.get("methods", {}).get(name, {}).get("sma") or []):
            if rollout["reason"] not in NOT_MOVED:
                return scene, k
    return None


def _replay_first_rollouts(rec, per_task, names, scenario: Scenario, out: Path, checkpoints: Path) -> None:
    """Re-simulate each method's first rollout that moved (deterministic: same seeds) for playback."""
    import rerun as rr

    from harness import seeding
    from harness.evaluation.run import cloud_path, load_method
    from harness.interaction.points import attempt_at
    from harness.interaction.primitives import Interactor
    from harness.world.scene import build_world
    from harness.world.spec import SceneSpec

    for task, scenes in per_task.items():
        for name in names:
            found = first_moved_rollout(scenes, name)
            if found is None:
                continue
            scene, k = found
            index = scene["scene"]
            spec = SceneSpec.from_json(json.dumps(scene["spec"]))
            obs = Observation.load(cloud_path(out, index))
            method, _, _ = load_method(name, task, str(checkpoints))
            planner = getattr(method, "planner", "oracle")
            world = build_world(spec)
            base = f"world/{task}/replay/{name}"
            rec.set_time("scene", sequence=index)
            rec.set_time("sim_time", duration=0.0)
            rec.log(
                f"{base}/cloud",
                rr.Points3D(obs.xyz, colors=recording.SEGMENT_COLORS[obs.segment], radii=0.003),
            )
            robot = [(link.name, link._objs[0]) for link in world.env.agent.robot.get_links()]
            links = [(link.name, link._objs[0]) for link in world.env.target.get_links()]
            interactor = Interactor(world)
            interactor.observers[:] = [
                recording.BodyLogger(rec, f"{base}/robot", robot, [230, 230, 230]),
                recording.BodyLogger(rec, f"{base}/target", links, [60, 120, 230]),
            ]
            attempt = attempt_at(
                obs,
                scene["methods"][name]["sma"][k]["point"],
                task=task,
                robot=spec.robots[0],
                planner=planner,
                seed=seeding.int_seed(scenario.seed, f"eval/sma/{task}/exec", index, k),
            )
            record = interactor.run(attempt, cloud_xyz=obs.xyz)
            recording.log_attempt(rec, f"{base}/attempt", record)
            interactor.observers.clear()
            world.close()
        rec.reset_time()
