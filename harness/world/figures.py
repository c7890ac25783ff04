"""Figures of the world: what a scene looks like to the robot, and where occluders flip labels.

``python -m harness.world.figures --scenario scenarios/train.yaml scenarios/test.yaml ... --influence
DIR ... --out results/figures`` writes

- ``world_views.png``: a top and a side view of the first scenes of each scenario: the target's
  collision pieces (movable parts darker), the occluders, the robot base at R with the Panda's
  reach (0.855 m about its shoulder), and the ready pose's hand;
- ``influence_map.png``: from the per-scene results of ``harness influence`` (their cache
  directories), every labelled target point in the target's front view (y, z) and in a top view
  relative to R, coloured by whether removing the occluders changed its label.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PANDA_REACH = 0.855
"""The Panda's maximum reach from its shoulder (m, Franka's datasheet)."""
SHOULDER_HEIGHT = 0.333
"""Height of the Panda's shoulder (joint 2) above its base (m)."""


def _scene_geometry(scenario_path: str, index: int):
    """(spec, target pieces, occluder pieces) of a settled scene, in the world frame."""
    from harness.scenario import load_scenario
    from harness.world.scene import scene_spec

    scenario = load_scenario(scenario_path)
    spec, world = scene_spec(scenario, index, keep_world=True)
    try:
        pieces = [(m.mesh.vertices.copy(), m.movable, m.occluder) for m in world.labelled_meshes()]
    finally:
        world.close()
    return scenario, spec, pieces


def _draw(ax, pieces, spec, axes: tuple[int, int]) -> None:
    from scipy.spatial import ConvexHull, QhullError

    a, b = axes
    for verts, movable, occluder in pieces:
        pts = verts[:, [a, b]]
        try:
            hull = pts[ConvexHull(pts).vertices]
        except (QhullError, ValueError):
            continue
        if occluder >= 0:
            color, alpha = (0.85, 0.35, 0.25), 0.8
        elif movable:
            color, alpha = (0.25, 0.45, 0.75), 0.6
        else:
            color, alpha = (0.6, 0.6, 0.6), 0.35
        ax.fill(hull[:, 0], hull[:, 1], color=color, alpha=alpha, lw=0)
    for r in spec.robots:
        if axes == (0, 1):
            ax.add_patch(plt.Circle((r[0], r[1]), 0.11, color="k", alpha=0.8))
            ax.add_patch(plt.Circle((r[0], r[1]), PANDA_REACH, fill=False, ls="--", color="k", lw=0.8))
        else:
            ax.plot([r[a], r[a]], [0, SHOULDER_HEIGHT], color="k", lw=4)
            ax.add_patch(
                plt.Circle((r[a], SHOULDER_HEIGHT), PANDA_REACH, fill=False, ls="--", color="k", lw=0.8)
            )
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)


def world_views(scenarios: list[str], out: Path, scenes: int = 2) -> Path:
    """Top and side views of the first ``scenes`` scenes of each scenario; returns the file written."""
    rows = [(s, i) for s in scenarios for i in range(scenes)]
    fig, axes = plt.subplots(len(rows), 2, figsize=(10, 3.6 * len(rows)), squeeze=False)
    for row, (path, index) in enumerate(rows):
        scenario, spec, pieces = _scene_geometry(path, index)
        top, side = axes[row]
        _draw(top, pieces, spec, (0, 1))
        _draw(side, pieces, spec, (0, 2))
        top.set_title(f"{scenario.name}#{index} top (x, y): {len(spec.occluders)} occluders")
        side.set_title(f"{scenario.name}#{index} side (x, z); target scale {spec.target.scale}")
        r = spec.robots[0]
        top.set_xlim(r[0] - 0.3, 0.9)
        top.set_ylim(r[1] - 1.0, r[1] + 1.0)
        side.set_xlim(r[0] - 0.3, 0.9)
        side.set_ylim(-0.05, 1.9)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "world_views.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def influence_map(directories: list[str], out: Path) -> Path:
    """Where occluders flip labels, from ``harness influence`` cache directories; returns the file."""
    panels = []
    for directory in directories:
        for task_dir in sorted(p for p in Path(directory).iterdir() if p.is_dir()):
            pts = []
            for f in sorted(task_dir.glob("scene_*.json")):
                scene = json.loads(f.read_text())
                if scene.get("failed"):
                    continue
                robot = np.asarray(scene["robots"][0][:2])
                for r in scene["rows"]:
                    if "free_label" not in r:
                        continue
                    x, y, z = r["xyz"]
                    pts.append((x - robot[0], y - robot[1], y, z, r["label"], r["free_label"]))
            if pts:
                panels.append((f"{Path(directory).name} {task_dir.name}", np.array(pts)))
    fig, axes = plt.subplots(len(panels), 2, figsize=(10, 3.8 * max(1, len(panels))), squeeze=False)
    for (name, pts), (front, top) in zip(panels, axes, strict=False):
        flip = pts[:, 4] != pts[:, 5]
        s2f = flip & (pts[:, 5] == 1)
        for ax, (a, b), labels in (
            (front, (2, 3), ("y (m)", "z (m)")),
            (top, (0, 1), ("x - R.x", "y - R.y")),
        ):
            ax.scatter(pts[~flip, a], pts[~flip, b], s=5, c="0.7", label="same label")
            ax.scatter(pts[s2f, a], pts[s2f, b], s=9, c="tab:red", label="success only without occluders")
            ax.scatter(
                pts[flip & ~s2f, a], pts[flip & ~s2f, b], s=9, c="tab:green", label="success only with"
            )
            ax.set_xlabel(labels[0])
            ax.set_ylabel(labels[1])
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
        front.set_title(f"{name}: target points, front view ({flip.mean():.0%} flipped of {len(pts)})")
        top.set_title(f"{name}: top view relative to R")
        top.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "influence_map.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", nargs="*", default=[], help="scenario files for world_views.png")
    parser.add_argument("--scenes", type=int, default=2, help="scenes per scenario in world_views.png")
    parser.add_argument("--influence", nargs="*", default=[], help="harness influence --out directories")
    parser.add_argument("--out", default="results/figures", help="output directory")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if args.scenario:
        print(world_views(args.scenario, out, args.scenes))
    if args.influence:
        print(influence_map(args.influence, out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
