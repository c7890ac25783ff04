"""The Rerun recording of a harness run: the methods compared side by side on the same scenes.

Entity paths (timeline ``scene`` steps through the scenes):
- ``world/scene/cloud`` (coloured by segment), ``world/scene/robot`` (the base position R);
- ``world/methods/<method>/<task>/affordance``: the method's heatmap over the target points;
- ``world/methods/<method>/<task>/proposals``: its SMA proposals as arrows along the approach,
  green on success, red on failure;
- ``world/replay/<method>/<task>/...``: the first SMA execution of scene 0 replayed on the
  ``sim_time`` timeline (robot and target links moving);
- ``metrics/<method>/<task>/{f_score,ap,sma}`` as scalars.
The blueprint shows one 3D view per method next to each other.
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


def blueprint(methods: list[str]):
    """One 3D view per method (each with the scene cloud), plus the metrics over time."""
    import rerun.blueprint as rrb

    views = [
        rrb.Spatial3DView(
            name=m,
            origin="world",
            contents=["+ world/scene/**", f"+ world/methods/{m}/**", f"+ world/replay/{m}/**"],
        )
        for m in methods
    ]
    return rrb.Blueprint(
        rrb.Vertical(rrb.Grid(*views), rrb.TimeSeriesView(origin="metrics"), row_shares=[4, 1])
    )


def write_recording(
    path: Path,
    results: dict[str, Any],
    per_task: dict[str, list[dict[str, Any]]],
    scenario: Scenario,
    out: Path,
) -> Path:
    """Write the recording of the run whose raw data is in ``out`` to ``path``."""
    import rerun as rr

    from harness.evaluation.run import cloud_path, proposal_candidates

    names = list(results["methods"])
    rec = recording.open_recording(path, blueprint=blueprint(names))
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
                base = f"world/methods/{name}/{task}"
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
    for name in names:
        for task, m in results["metrics"][name].items():
            for key in ("f_score", "ap", "sma"):
                if m.get(key) is not None:
                    rec.set_time("scene", sequence=0)
                    rec.log(f"metrics/{name}/{task}/{key}", rr.Scalars(m[key]))
    _replay_first_rollouts(rec, per_task, names, scenario, out, results["checkpoints"]["directory"])
    rec.flush()
    return path


def _replay_first_rollouts(rec, per_task, names, scenario: Scenario, out: Path, checkpoints: str) -> None:
    """Re-simulate scene 0's first SMA execution of each method (deterministic) for playback."""
    from harness import seeding
    from harness.evaluation.run import cloud_path, load_method
    from harness.interaction.points import attempt_at
    from harness.interaction.primitives import Interactor
    from harness.world.scene import build_world
    from harness.world.spec import SceneSpec

    for task, scenes in per_task.items():
        scene = next((s for s in scenes if not s.get("failed") and s.get("scene") == 0), None)
        if scene is None:
            continue
        spec = SceneSpec.from_json(json.dumps(scene["spec"]))
        obs = Observation.load(cloud_path(out, 0))
        world = build_world(spec)
        interactor = Interactor(world)
        offset = 0.0
        for name in names:
            rollouts = scene["methods"].get(name, {}).get("sma") or []
            if not rollouts:
                continue
            method, _, _ = load_method(name, task, checkpoints)
            planner = getattr(method, "planner", "oracle")
            base = f"world/replay/{name}/{task}"
            robot = [(link.name, link._objs[0]) for link in world.env.agent.robot.get_links()]
            links = [(link.name, link._objs[0]) for link in world.env.target.get_links()]
            loggers = [
                recording.BodyLogger(rec, f"{base}/robot", robot, [230, 230, 230]),
                recording.BodyLogger(rec, f"{base}/target", links, [60, 120, 230]),
            ]
            for logger in loggers:
                logger.offset = offset
            interactor.observers[:] = loggers
            attempt = attempt_at(
                obs,
                rollouts[0]["point"],
                task=task,
                robot=spec.robots[0],
                planner=planner,
                seed=seeding.int_seed(scenario.seed, f"eval/sma/{task}/exec", 0, 0),
            )
            record = interactor.run(attempt, cloud_xyz=obs.xyz)
            recording.log_attempt(rec, f"{base}/attempt", record)
            offset += 10.0
        interactor.observers.clear()
        world.close()
