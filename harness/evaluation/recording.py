"""The Rerun recording of a harness run: the methods compared side by side on the same scenes.

Entity paths (timeline ``scene`` steps through the scenes; push and pull in separate trees):
- ``world/scene/cloud`` (coloured by segment), ``world/scene/robot`` (the base position R);
- ``world/<task>/methods/<method>/affordance``: the method's heatmap over the target points;
- ``world/<task>/methods/<method>/proposals``: its SMA proposals as arrows along the approach,
  green on success, red on failure;
- ``world/<task>/replay/<method>/<j>/...``: the method's first SMA rollouts that moved the arm
  (``j`` = 0, 1, ...; the first scenes and proposals whose plan was executed), played from the
  trajectories the run captured (no simulator): the scene's cloud, then the robot and target
  links as meshes with a transform per frame on the ``sim_time`` timeline;
- ``metrics/<task>/<metric>/<method>``: each metric as a series over the ``scene`` timeline,
  computed on scenes 0..i, so the line ends at the run's value.
The blueprint has one tab per task, each with one 3D view per method, and the metric series.
"""

from __future__ import annotations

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
    replays: int = 1,
) -> Path:
    """Write the recording of the run whose raw data is in ``out`` to ``path`` (reads saved data only)."""
    import rerun as rr

    from harness.evaluation.archive import find_cloud
    from harness.interaction.points import proposal_candidates

    names = list(results["methods"])
    rec = recording.open_recording(path, blueprint=blueprint(names, list(per_task)))
    for task, scenes in per_task.items():
        for scene in scenes:
            if scene.get("failed"):
                continue
            index = scene["scene"]
            cloud = find_cloud(out, index)
            if cloud is None:
                continue  # archived in outline only (harness.evaluation.archive): metrics, no cloud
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
    _log_replays(rec, per_task, names, out, replays)
    rec.flush()
    return path


def _log_metric_series(rec, results: dict[str, Any], per_task, scenario: Scenario) -> None:
    """F-score, AP and SMA of each method over scenes 0..i, a series per method (ends at the run's value)."""
    import rerun as rr

    from harness.evaluation import metrics
    from harness.evaluation.labelled import labelled_points, method_scores

    for task, scenes in per_task.items():
        labelled = labelled_points(scenes, scenario.seed, task)
        balanced = labelled[labelled["balanced"]]
        for name in results["methods"]:
            if results["metrics"][name][task]["missing"]:
                continue
            title = results["metrics"][name][task]["title"] or name
            for key in ("f_score", "ap", "sma"):
                rec.log(f"metrics/{task}/{key}/{name}", rr.SeriesLines(names=title), static=True)
            scores = method_scores(name, scenes, balanced)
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


def captured_rollouts(scenes: list[dict[str, Any]], name: str, count: int) -> list[tuple[dict, int]]:
    """(scene, proposal index) of the method's first ``count`` rollouts whose trajectory was captured."""
    found = []
    for scene in scenes:
        if scene.get("failed"):
            continue
        for k, rollout in enumerate(scene.get("methods", {}).get(name, {}).get("sma") or []):
            if rollout.get("replay") and len(found) < count:
                found.append((scene, k))
    return found


def _log_replays(rec, per_task, names, out: Path, count: int) -> None:
    """Each method's first captured rollouts, from the saved trajectories and meshes."""
    import rerun as rr

    from harness.evaluation.archive import find_cloud, find_meshes

    for task, scenes in per_task.items():
        for name in names:
            for j, (scene, k) in enumerate(captured_rollouts(scenes, name, count)):
                index = scene["scene"]
                cloud, meshes = find_cloud(out, index), find_meshes(out, index)
                if cloud is None or meshes is None:
                    continue
                rollout = scene["methods"][name]["sma"][k]
                replay = rollout["replay"]
                base = f"world/{task}/replay/{name}/{j}"
                obs = Observation.load(cloud)
                rec.set_time("scene", sequence=index)
                rec.set_time("sim_time", duration=0.0)
                rec.log(
                    f"{base}/cloud",
                    rr.Points3D(obs.xyz, colors=recording.SEGMENT_COLORS[obs.segment], radii=0.003),
                )
                p = rollout["point"]
                color = [40, 200, 90] if rollout["label"] else [230, 60, 60]
                rec.log(
                    f"{base}/attempt/point",
                    rr.Points3D(
                        [obs.xyz[p]], colors=[color], radii=0.01, labels=[f"{task}: {rollout['reason']}"]
                    ),
                )
                rec.log(
                    f"{base}/attempt/normal",
                    rr.Arrows3D(origins=[obs.xyz[p]], vectors=[obs.normal[p] * 0.15], colors=[color]),
                )
                contact = replay.get("contact")
                if contact and "point" in contact:
                    rec.log(
                        f"{base}/attempt/contact",
                        rr.Points3D(
                            [contact["point"]],
                            colors=[[255, 0, 255]],
                            radii=0.015,
                            labels=[f"{contact.get('robot_link')} x {contact.get('other')}"],
                        ),
                    )
                recording.log_replay(rec, base, replay, recording.load_meshes(meshes))
        rec.reset_time()
