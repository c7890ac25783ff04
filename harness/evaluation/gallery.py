"""The run's gallery: what each method believes about a few scenes, drawn from the depth camera's view.

For each gallery scene (chosen by the scenario's seed, :func:`harness.evaluation.archive.gallery_order`)
one PNG, ``OUT/gallery/scene_NNNN.png``, with a row per task: the observed cloud by segment with
the target, the occluders, the robot's position R and the labelled points coloured by their
simulated outcome, then each method's affordance on the scored points (the SMA candidates on the
movable parts) with one colour scale for all. And ``OUT/gallery/robot_sweep.png``: the first
gallery scene scored by every method with the robot at three positions (the scene's own R and
two more drawn from the scenario's robot ranges), scene unchanged, so a reader sees who reacts
to R. The sweep needs only scores, no simulation: ``harness run`` scores it and keeps the scores
in ``OUT/archive/gallery/robot_sweep.json``, from which ``harness report`` redraws it (scoring
again only when the archive lacks them or the checkpoints changed).

Everything is matplotlib on the observed points (no renderer): each point is projected with the
camera's own pinhole model (:func:`project`), far points drawn first.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from harness.world.spec import CameraSpec

SEGMENT_COLOURS = {0: "#9e9e9e", 1: "#7fb3d5", 2: "#1f4e79", 3: "#b07d48"}
"""target body, movable part, handle, occluder."""
OUTCOME_COLOURS = {1: "#1a9850", 0: "#d73027"}
"""Labelled point that succeeded / failed."""
SWEEP_ROBOTS = 3
"""Robot positions of the sweep: the scene's own and two drawn ones."""


def project(camera: CameraSpec, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (N, 2: column, row; pixel k spans [k, k+1)) and depth along the axis of ``xyz``.

    The inverse of :func:`harness.world.camera.pixel_rays`: the same pinhole (square pixels,
    principal point at the image centre, vertical field of view ``fov_deg``).
    """
    from harness.world.camera import camera_frame

    local = (np.asarray(xyz, float) - np.asarray(camera.eye, float)) @ camera_frame(camera)
    focal = (camera.height / 2.0) / np.tan(np.radians(camera.fov_deg) / 2.0)
    depth = local[:, 2]
    safe = np.where(np.abs(depth) < 1e-9, 1e-9, depth)
    uv = np.stack(
        [local[:, 0] / safe * focal + camera.width / 2.0, local[:, 1] / safe * focal + camera.height / 2.0],
        axis=1,
    )
    return uv, depth


def _view(ax, camera: CameraSpec, uv: np.ndarray, depth: np.ndarray, extra: np.ndarray | None = None) -> None:
    """Axes zoomed to the cloud (and ``extra`` pixels, e.g. R) with a margin, rows growing downwards.

    The whole image is mostly background at the benchmark's camera distance, so the view is the
    cloud's box within it; where R stands outside the image the box grows to show it.
    """
    seen = uv[depth > 0]
    if extra is not None and len(extra):
        seen = np.concatenate([seen, extra])
    lo, hi = seen.min(axis=0), seen.max(axis=0)
    pad = 0.08 * float(max(hi - lo)) + 4.0
    centre, half = (lo + hi) / 2.0, float(max(hi - lo)) / 2.0 + pad
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] + half, centre[1] - half)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.add_patch(_frame(camera))


def _frame(camera: CameraSpec):
    from matplotlib.patches import Rectangle

    return Rectangle((0, 0), camera.width, camera.height, fill=False, lw=0.6, ec="#444444")


def drawing_order(keys: np.ndarray, decimals: int = 6) -> np.ndarray:
    """Indices that sort ``keys`` ascending, the same on every CPU: the gallery draws in this order.

    NumPy's default sort is unstable and its SIMD kernels (chosen by the CPU) order ties
    differently, and a flat face across the camera has many equal depths, so another host drew
    other pictures from the same archive. A stable sort keeps ties in point order; rounding first
    absorbs the last-digit differences of BLAS kernels (the projection is a matrix product).
    """
    return np.argsort(np.round(np.asarray(keys, float), decimals), kind="stable")


def _cloud(ax, uv: np.ndarray, depth: np.ndarray, colours, size: float = 1.5) -> None:
    order = drawing_order(-depth)
    ax.scatter(uv[order, 0], uv[order, 1], c=np.asarray(colours, dtype=object)[order].tolist(), s=size, lw=0)


def _robot(ax, camera: CameraSpec, position) -> np.ndarray:
    """Mark R (its base on the ground and a stick 0.5 m up); returns its pixels."""
    base = np.asarray(position, float)
    pts = np.array([base, base + [0.0, 0.0, 0.5]])
    uv, depth = project(camera, pts)
    if (depth > 0).all():
        ax.plot(uv[:, 0], uv[:, 1], color="#6a1b9a", lw=1.0, alpha=0.8)
        ax.scatter(uv[:1, 0], uv[:1, 1], marker="*", s=90, color="#6a1b9a", edgecolor="white", zorder=5)
        ax.annotate("R", uv[0], xytext=(6, -2), textcoords="offset points", color="#6a1b9a", fontsize=8)
        return uv
    return np.zeros((0, 2))


def scene_panels(
    path: Path,
    index: int,
    per_task: dict[str, dict[str, Any]],
    obs,
    camera: CameraSpec,
    robot,
    names: list[str],
    titles: dict[str, str],
    candidates: np.ndarray,
) -> Path:
    """One scene's figure: a row per task (cloud with labels and R, then each method's affordance)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(per_task)
    cols = 1 + len(names)
    fig, axes = plt.subplots(
        len(tasks), cols, figsize=(2.6 * cols, 2.8 * len(tasks)), squeeze=False, layout="constrained"
    )
    uv, depth = project(camera, obs.xyz)
    grey = np.full(len(obs.xyz), "#d0d0d0", dtype=object)
    segment = np.array([SEGMENT_COLOURS[int(s)] for s in obs.segment], dtype=object)
    mappable = None
    for row, task in enumerate(tasks):
        result = per_task[task]
        ax = axes[row][0]
        _cloud(ax, uv, depth, segment)
        r_uv = _robot(ax, camera, robot)
        labels = result.get("labels") or []
        if labels:
            idx = np.array([lab["point"] for lab in labels], dtype=int)
            ok = np.array([int(lab["label"]) for lab in labels])
            ax.scatter(
                uv[idx, 0], uv[idx, 1], c=[OUTCOME_COLOURS[int(k)] for k in ok], s=14, edgecolor="white",
                lw=0.4, zorder=4,
            )  # fmt: skip
        _view(ax, camera, uv, depth, r_uv)
        ax.set_title(
            f"scene {index} {task}: {int(sum(lab['label'] for lab in labels))}/{len(labels)} succeed",
            fontsize=8,
        )
        for col, name in enumerate(names, start=1):
            ax = axes[row][col]
            entry = (result.get("methods") or {}).get(name) or {}
            _cloud(ax, uv, depth, grey, size=1.0)
            dense = entry.get("dense")
            if dense is not None and len(dense) == len(candidates):
                scores = np.asarray(dense, float)
                order = drawing_order(scores)
                mappable = ax.scatter(
                    uv[candidates[order], 0], uv[candidates[order], 1], c=scores[order], cmap="viridis",
                    vmin=0.0, vmax=1.0, s=4, lw=0,
                )  # fmt: skip
                note = f"{titles.get(name, name)}"
            elif entry.get("missing"):
                note = f"{titles.get(name, name)}: missing"
            elif entry.get("scores") is not None:
                note = f"{titles.get(name, name)}: map not archived"
            else:
                note = f"{titles.get(name, name)}: no map"
            _robot(ax, camera, robot)
            _view(ax, camera, uv, depth, r_uv)
            ax.set_title(note, fontsize=8)
    _legend(fig, mappable)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return path


def _legend(fig, mappable) -> None:
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], ls="", marker="o", color=SEGMENT_COLOURS[0], label="target body"),
        Line2D([], [], ls="", marker="o", color=SEGMENT_COLOURS[1], label="movable part"),
        Line2D([], [], ls="", marker="o", color=SEGMENT_COLOURS[2], label="handle"),
        Line2D([], [], ls="", marker="o", color=SEGMENT_COLOURS[3], label="occluder"),
        Line2D([], [], ls="", marker="o", color=OUTCOME_COLOURS[1], label="label: success"),
        Line2D([], [], ls="", marker="o", color=OUTCOME_COLOURS[0], label="label: failure"),
        Line2D([], [], ls="", marker="*", color="#6a1b9a", markersize=10, label="robot position R"),
    ]
    fig.legend(
        handles=handles, loc="lower center", ncol=7, fontsize=8, frameon=False, bbox_to_anchor=(0.5, -0.02)
    )
    if mappable is not None:
        bar = fig.colorbar(mappable, ax=fig.axes, shrink=0.8)
        bar.set_label("affordance (every method, one scale)", fontsize=8)


def sweep_robots(scenario, spec, index: int) -> list[list[float]]:
    """The sweep's robot positions: the scene's own R, then the two of 64 positions drawn from the
    scenario's robot ranges that lie furthest apart from it and from each other.

    Drawn with :func:`harness.world.sampling.draw_robot_position` (outside every occluder's box)
    from the seed stream ``gallery/robot``; the ready pose is not simulated (the sweep scores only).
    """
    from harness import seeding
    from harness.world.sampling import draw_robot_position, occluder_box, target_frame

    robots = [[float(v) for v in spec.robots[0]]]
    boxes = [occluder_box(p) for p in spec.occluders]
    min_x, half_width, y_mid = target_frame(spec)
    rng = seeding.rng(scenario.seed, "gallery/robot", index)
    drawn = [
        draw_robot_position(scenario, rng, boxes, min_x=min_x, half_width=half_width, y_mid=y_mid)
        for _ in range(64)
    ]
    pool = [[float(v) for v in r] for r in drawn if r is not None]
    while len(robots) < SWEEP_ROBOTS and pool:
        gaps = [min(np.hypot(p[0] - q[0], p[1] - q[1]) for q in robots) for p in pool]
        robots.append(pool.pop(int(np.argmax(gaps))))
    return robots


def sweep_scores(
    names: list[str], task: str, checkpoints: str, obs, robots: list[list[float]], candidates: np.ndarray
) -> dict[str, list[np.ndarray] | str]:
    """Each method's scores of ``candidates`` at every robot position (a reason string when it has none)."""
    from harness.evaluation.loading import load_method

    out: dict[str, list[np.ndarray] | str] = {}
    for name in names:
        method, _, missing = load_method(name, task, checkpoints)
        if method is None:
            out[name] = f"missing: {missing}"
            continue
        if not method.has_affordance:
            out[name] = "no affordance map"
            continue
        out[name] = [
            np.asarray(
                method.score(obs, np.asarray(r, float) if method.uses_robot else None, task, candidates),
                float,
            )
            for r in robots
        ]
    return out


def sweep_panels(
    path: Path,
    index: int,
    task: str,
    obs,
    camera: CameraSpec,
    robots: list[list[float]],
    scores: dict[str, list[np.ndarray] | str],
    titles: dict[str, str],
    candidates: np.ndarray,
) -> Path:
    """The robot sweep: a row per method with a map, a column per robot position."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [name for name, value in scores.items() if not isinstance(value, str)]
    fig, axes = plt.subplots(
        max(1, len(rows)),
        len(robots),
        figsize=(2.8 * len(robots), 2.7 * max(1, len(rows))),
        squeeze=False,
        layout="constrained",
    )
    uv, depth = project(camera, obs.xyz)
    grey = np.full(len(obs.xyz), "#d0d0d0", dtype=object)
    r_uvs = [project(camera, np.array([r]))[0] for r in robots]
    extra = np.concatenate(r_uvs)
    mappable = None
    for i, name in enumerate(rows):
        maps = scores[name]
        spread = float(np.max([np.abs(m - maps[0]).max() for m in maps]))
        for k, robot in enumerate(robots):
            ax = axes[i][k]
            _cloud(ax, uv, depth, grey, size=1.0)
            order = drawing_order(maps[k])
            mappable = ax.scatter(
                uv[candidates[order], 0], uv[candidates[order], 1], c=maps[k][order], cmap="viridis",
                vmin=0.0, vmax=1.0, s=4, lw=0,
            )  # fmt: skip
            _robot(ax, camera, robot)
            _view(ax, camera, uv, depth, extra)
            head = f"{titles.get(name, name)}, R{k + 1}"
            ax.set_title(head + (f" (max change {spread:.2f})" if k == 0 else ""), fontsize=8)
    fig.suptitle(
        f"scene {index} {task}: the same scene scored with the robot at {len(robots)} positions", fontsize=9
    )
    if mappable is not None:
        fig.colorbar(mappable, ax=fig.axes, shrink=0.5).set_label("affordance", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return path


SWEEP_FILE = Path("archive") / "gallery" / "robot_sweep.json"
"""The sweep's scores, kept with the run's archive so that ``harness report`` only redraws them."""


def _digests(results: dict[str, Any], task: str) -> dict[str, str | None]:
    return {
        name: (per.get(task) or {}).get("sha256")
        for name, per in results.get("checkpoints", {}).items()
        if name != "directory"
    }


def _sweep(out: Path, results, scenario, spec, names, index: int, task: str, obs, candidates):
    """The sweep's robots and scores: the archived ones when they belong to this scene and these
    checkpoints, else scored now (which loads the methods) and archived."""
    from harness.io import write_atomic

    path = out / SWEEP_FILE
    key = {"scene": index, "task": task, "methods": list(names), "checkpoints": _digests(results, task)}
    if path.is_file():
        kept = json.loads(path.read_text())
        if {k: kept.get(k) for k in key} == key and kept.get("candidates") == len(candidates):
            scores = {
                name: v if isinstance(v, str) else [np.asarray(m, float) for m in v]
                for name, v in kept["scores"].items()
            }
            return kept["robots"], scores
    from harness.provenance import resolve_display_path

    robots = sweep_robots(scenario, spec, index)
    checkpoints = str(resolve_display_path(results["checkpoints"]["directory"]))
    scores = sweep_scores(names, task, checkpoints, obs, robots, candidates)
    stored = {
        name: v if isinstance(v, str) else [[round(float(x), 5) for x in m] for m in v]
        for name, v in scores.items()
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(
        path, json.dumps({**key, "candidates": len(candidates), "robots": robots, "scores": stored}).encode()
    )
    scores = {
        name: v if isinstance(v, str) else [np.asarray(m, float) for m in v] for name, v in stored.items()
    }
    return robots, scores


def write_gallery(
    out: Path, results: dict[str, Any], per_task: dict[str, list[dict[str, Any]]], scenario, count: int
) -> dict[str, Any]:
    """Draw the gallery of a run directory; returns what the page shows (files, scenes, notes)."""
    from harness.evaluation.archive import find_cloud, gallery_order
    from harness.interaction.points import proposal_candidates
    from harness.world.observation import Observation
    from harness.world.spec import SceneSpec

    out = Path(out)
    names = list(results["methods"])
    titles = {
        name: next(
            (r.get("title") for r in results["metrics"].get(name, {}).values() if r.get("title")), name
        )
        for name in names
    }
    by_scene: dict[int, dict[str, dict[str, Any]]] = {}
    for task, scenes in per_task.items():
        for result in scenes:
            if not result.get("failed"):
                by_scene.setdefault(int(result["scene"]), {})[task] = result
    chosen, skipped = [], 0
    for index in gallery_order(scenario.seed, scenario.scenes):
        if len(chosen) >= count:
            break
        tasks = by_scene.get(index)
        if not tasks or find_cloud(out, index) is None:
            skipped += 1
            continue
        if not any(
            e.get("dense") is not None for r in tasks.values() for e in (r.get("methods") or {}).values()
        ):
            skipped += 1
            continue
        chosen.append(index)
    folder = out / "gallery"
    files = []
    for index in chosen:
        tasks = by_scene[index]
        spec = SceneSpec.from_json(json.dumps(next(iter(tasks.values()))["spec"]))
        obs = Observation.load(find_cloud(out, index))
        candidates = proposal_candidates(obs, scenario.evaluation.proposal_points)
        files.append(
            scene_panels(
                folder / f"scene_{index:04d}.png",
                index,
                tasks,
                obs,
                spec.camera,
                spec.robots[0],
                names,
                titles,
                candidates,
            )  # fmt: skip
        )
    sweep = None
    if chosen:
        index = chosen[0]
        tasks = by_scene[index]
        task = next(iter(tasks))
        spec = SceneSpec.from_json(json.dumps(tasks[task]["spec"]))
        obs = Observation.load(find_cloud(out, index))
        candidates = proposal_candidates(obs, scenario.evaluation.proposal_points)
        robots, scores = _sweep(out, results, scenario, spec, names, index, task, obs, candidates)
    if chosen and any(not isinstance(v, str) for v in scores.values()):
        path = sweep_panels(
            folder / "robot_sweep.png", index, task, obs, spec.camera, robots, scores, titles, candidates
        )
        sweep = {
            "file": str(path.relative_to(out)),
            "scene": index,
            "task": task,
            "robots": robots,
            "change": {
                name: round(float(np.max([np.abs(m - v[0]).max() for m in v])), 4)
                for name, v in scores.items()
                if not isinstance(v, str)
            },
            "without": {name: v for name, v in scores.items() if isinstance(v, str)},
        }
    # A scene that left the gallery (the set grew, or a scene lost its detail) leaves no picture behind.
    keep = {f.name for f in files} | ({"robot_sweep.png"} if sweep else set())
    for stale in [*folder.glob("scene_*.png"), folder / "robot_sweep.png"]:
        if stale.name not in keep:
            stale.unlink(missing_ok=True)
    return {
        "asked": count,
        "scenes": chosen,
        "files": [str(f.relative_to(out)) for f in files],
        "skipped_without_detail": skipped,
        "sweep": sweep,
    }
