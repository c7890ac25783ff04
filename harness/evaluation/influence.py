"""Occluder influence: how often do the occluders decide an attempt's label?

Each labelled attempt of a scenario (the harness run's labelled points: same scenes, points, R
and seeds, Panda at R with the oracle planner) is replayed with every occluder removed. The
influence is the fraction of attempts whose label changes; a benchmark of environment awareness
needs it well above zero, since a method that ignores the occluders loses exactly that fraction.
The same pass counts the attempts that failed for a reason of the harness itself (must be 0).

Optionally (``positives``) each scene also gets the contrastive positive's "uninfluential"
occluder (as data collection places it) and its attempts are re-simulated there: the agreement
with the original labels says whether that occluder really is uninfluential.

Per-scene results are cached under ``out`` so an interrupted pass resumes.
"""

from __future__ import annotations

import json
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

from harness import seeding
from harness.errors import HarnessError
from harness.interaction.record import HARNESS_REASONS
from harness.scenario import load_scenario


def _cache(out: Path, task: str, index: int, positives: bool, points: int | None) -> Path:
    tag = ("_pos" if positives else "") + (f"_p{points}" if points else "")
    return out / task / f"scene_{index:04d}{tag}.json"


def influence_scene(
    scenario_path: str, task: str, out: str, positives: bool, points: int | None, index: int
) -> dict[str, Any]:
    """Label scene ``index`` with and without its occluders (and with a positive's occluder)."""
    from harness.interaction.labels import FreeSpace, label_points
    from harness.interaction.primitives import Interactor
    from harness.io import write_atomic
    from harness.world.scene import build_world, scene_spec

    cache = _cache(Path(out), task, index, positives, points)
    if cache.is_file():
        return json.loads(cache.read_text())
    scenario = load_scenario(scenario_path)
    t0 = time.perf_counter()
    try:
        spec = scene_spec(scenario, index)
    except HarnessError as exc:
        result = {"scene": index, "failed": str(exc), "rows": []}
        cache.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(cache, json.dumps(result).encode())
        return result
    world = build_world(spec)
    obs = world.observe()
    boxes: dict[int, list] = {}
    for mesh in world.labelled_meshes():
        if mesh.occluder >= 0:
            lo, hi = mesh.mesh.bounds
            box = boxes.setdefault(mesh.occluder, [lo.copy(), hi.copy()])
            box[0], box[1] = (
                [min(a, b) for a, b in zip(box[0], lo, strict=True)],
                [max(a, b) for a, b in zip(box[1], hi, strict=True)],
            )
    visible = movable_visible_share(world)
    free = FreeSpace(spec)
    try:
        rows = label_points(scenario, spec, obs, Interactor(world), task, index, free=free, points=points)
    finally:
        free.close()
        world.close()
    result: dict[str, Any] = {
        "scene": index,
        "failed": None,
        "occluders": [o.category for o in spec.occluders],
        "occluder_xy": [[round(v, 4) for v in o.position[:2]] for o in spec.occluders],
        "occluder_boxes": [
            [[round(float(v), 4) for v in boxes[k][0]], [round(float(v), 4) for v in boxes[k][1]]]
            for k in sorted(boxes)
        ],
        "robots": spec.robots,
        "target": [spec.target.category, spec.target.shape_id],
        "occluder_sources": [o.source for o in spec.occluders],
        "occluder_tops": [round(float(boxes[k][1][2]), 4) for k in sorted(boxes)],
        "visible_share": visible,
        "rows": rows,
    }
    if positives:
        result["positive"] = _positive_agreement(scenario, spec, obs, rows, task, index)
    result["seconds"] = time.perf_counter() - t0
    cache.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(cache, json.dumps(result).encode())
    return result


def movable_visible_share(world) -> float | None:
    """Camera pixels on the target's movable parts with the occluders, over those without them.

    The share of the movable surface the camera sees past the occluders (None when the target
    shows no movable part even unoccluded).
    """
    import numpy as np

    from harness.world import camera
    from harness.world.observation import SEGMENT_TARGET_HANDLE, SEGMENT_TARGET_MOVABLE

    meshes = world.labelled_meshes()
    spec = world.spec.camera

    def movable_pixels(pieces) -> int:
        segment = camera.ray_cast(pieces, spec)["segment"]
        return int(np.isin(segment, (SEGMENT_TARGET_MOVABLE, SEGMENT_TARGET_HANDLE)).sum())

    seen = movable_pixels(meshes)
    free = movable_pixels([m for m in meshes if m.occluder < 0])
    return round(seen / free, 4) if free else None


def _positive_agreement(scenario, spec, obs, rows, task: str, index: int) -> dict[str, Any] | None:
    """Re-simulate the scene's attempts with the positive pair's extra occluder; labels per attempt."""
    from harness.data.collect import settle_positive
    from harness.interaction.points import attempt_at
    from harness.interaction.primitives import Interactor
    from harness.world.sampling import add_uninfluential_occluder

    rng = seeding.rng(scenario.seed, "influence/positive", index)
    for _ in range(10):
        candidate = add_uninfluential_occluder(spec, scenario, rng)
        if candidate is None:
            return None
        world = settle_positive(candidate, scenario)
        if world is None:
            continue
        try:
            interactor = Interactor(world)
            labels = []
            for row in rows:
                attempt = attempt_at(
                    obs,
                    row["point"],
                    task=task,
                    robot=spec.robots[row["robot"]],
                    seed=seeding.int_seed(scenario.seed, f"eval/label/{task}", index, row["j"]),
                )
                labels.append(int(interactor.run(attempt).label))
        finally:
            world.close()
        return {"labels": labels, "agree": sum(a == r["label"] for a, r in zip(labels, rows, strict=True))}
    return None


def summarize(scenes: list[dict[str, Any]]) -> dict[str, Any]:
    """Influence figures over per-scene results (see the module docstring); JSON-friendly."""
    rows = [(s, r) for s in scenes if not s.get("failed") for r in s["rows"] if "free_label" in r]
    n = len(rows)

    def frac(k: int, total: int) -> float | None:
        return round(k / total, 4) if total else None

    def block(items: list[tuple[dict, dict]]) -> dict[str, Any]:
        changed = sum(r["label"] != r["free_label"] for _, r in items)
        return {"attempts": len(items), "influence": frac(changed, len(items))}

    s2f = sum(r["free_label"] == 1 and r["label"] == 0 for _, r in rows)
    f2s = sum(r["free_label"] == 0 and r["label"] == 1 for _, r in rows)
    by_count: dict[int, list] = defaultdict(list)
    by_category: dict[str, list] = defaultdict(list)
    by_target: dict[str, list] = defaultdict(list)
    for s, r in rows:
        by_count[len(s["occluders"])].append((s, r))
        by_target[s.get("target", ["unknown"])[0]].append((s, r))
        for category in sorted(set(s["occluders"])):
            by_category[category].append((s, r))
    out: dict[str, Any] = {
        "scenes": len(scenes),
        "failed_scenes": [{"scene": s["scene"], "reason": s["failed"]} for s in scenes if s.get("failed")],
        "attempts": n,
        # Scenes whose points have free-space labels (a grown frozen set may measure only its first ones).
        "free_space_scenes": len({s["scene"] for s, _ in rows}),
        "influence": frac(s2f + f2s, n),
        "success_to_failure": frac(s2f, n),
        "failure_to_success": frac(f2s, n),
        "harness_failures": sum(r["reason"] in HARNESS_REASONS for _, r in rows)
        + sum(r.get("free_reason") in HARNESS_REASONS for _, r in rows),
        "success": frac(sum(r["label"] for _, r in rows), n),
        "free_success": frac(sum(r["free_label"] for _, r in rows), n),
        "by_reason": dict(sorted(Counter(r["reason"] for _, r in rows).items())),
        "by_free_reason": dict(sorted(Counter(r["free_reason"] for _, r in rows).items())),
        "by_occluder_count": {str(k): block(v) for k, v in sorted(by_count.items())},
        "by_category": {k: block(v) for k, v in sorted(by_category.items())},
        "by_target": {k: block(v) for k, v in sorted(by_target.items())},
        "scenes_by_occluder_count": dict(
            sorted(Counter(str(len(s["occluders"])) for s in scenes if not s.get("failed")).items())
        ),
        "handle_shortfall": sum(bool(r.get("handle_shortfall")) for _, r in rows),
    }
    shares = [s["visible_share"] for s in scenes if s.get("visible_share") is not None]
    if shares:
        out["visible_share"] = round(sum(shares) / len(shares), 4)
    out["by_source"] = by_source(scenes)
    positives = [s["positive"] for s in scenes if s.get("positive")]
    if positives:
        total = sum(len(p["labels"]) for p in positives)
        out["positive_agreement"] = {
            "attempts": total,
            "agreement": frac(sum(p["agree"] for p in positives), total),
        }
    return out


def by_source(scenes: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per occluder source (``procedural`` or a mesh folder): how tall its occluders stood (their
    tops above the ground, m) and the share of the target's movable surface they hid from the
    camera (1 - visible share, over the scenes that have one), so a world whose occluders cannot
    matter shows at once."""
    from harness.provenance import display_path

    tops: dict[str, list[float]] = defaultdict(list)
    hidden: dict[str, list[float]] = defaultdict(list)
    scenes_of: Counter = Counter()
    for s in scenes:
        if s.get("failed") or not s.get("occluder_sources"):
            continue
        names = sorted({src if src == "procedural" else display_path(src) for src in s["occluder_sources"]})
        name = names[0] if len(names) == 1 else " + ".join(names)
        scenes_of[name] += 1
        tops[name] += [float(t) for t in s.get("occluder_tops") or []]
        if s.get("visible_share") is not None:
            hidden[name].append(1.0 - float(s["visible_share"]))
    out = {}
    for name in sorted(scenes_of):
        t = tops[name]
        out[name] = {
            "scenes": scenes_of[name],
            "occluders": len(t),
            "top_m": None
            if not t
            else {"min": round(min(t), 3), "mean": round(sum(t) / len(t), 3), "max": round(max(t), 3)},
            "hidden_share": round(sum(hidden[name]) / len(hidden[name]), 4) if hidden[name] else None,
        }
    return out


def _check_cache(out: Path, scenario) -> None:
    """Refuse a cache folder made from another scenario or code (its labels would be stale)."""
    from harness.io import write_atomic
    from harness.provenance import source_digest

    key = {"scenario": scenario.digest(), "code": source_digest()}
    manifest = out / "manifest.json"
    if manifest.is_file():
        found = json.loads(manifest.read_text())
        stale = [k for k in key if found.get(k) != key[k]]
        if stale:
            raise HarnessError(
                f"{out}: cached labels were made with another {' and '.join(stale).replace('_', ' ')} "
                f"({', '.join(f'{k} {found.get(k)}' for k in stale)}); pass another --out or delete {out}"
            )
        return
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(manifest, json.dumps(key, indent=1).encode())


def influence(
    scenario_path: str | Path,
    *,
    task: str,
    scenes: int | None = None,
    workers: int = 1,
    address: str | None = None,
    out: str | Path | None = None,
    positives: bool = False,
    points: int | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Occluder influence of a scenario's first ``scenes`` scenes for ``task`` (resumable under ``out``).

    ``points`` labels only the first ``points`` evaluation points of each scene (a prefix of the
    harness run's labelled points).
    """
    from harness.parallel import OrderedRunner

    scenario = load_scenario(scenario_path)
    count = scenes or scenario.scenes
    available = max(scenario.scenes, scenario.collection.scenes or 0)
    if count > available:
        raise HarnessError(
            f"{scenario_path}: --scenes {count} but the scenario has {available} scenes; "
            "raise `scenes:` in the file or ask for fewer"
        )
    out = Path(out) if out else Path("runs") / "influence" / scenario.name
    _check_cache(out, scenario)
    t0 = time.perf_counter()
    runner = OrderedRunner(
        influence_scene,
        (str(Path(scenario_path).resolve()), task, str(out), positives, points),
        workers=workers,
        address=address,
    )
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=count, unit="scene", dynamic_ncols=True, desc=f"influence {task}")
    results = []
    try:
        for index, result, failures in runner.results(list(range(count))):
            if result is None:
                result = {"scene": index, "failed": f"worker failed {failures} times", "rows": []}
            results.append(result)
            if bar is not None:
                bar.update(1)
    finally:
        runner.close()
        if bar is not None:
            bar.close()
    summary = summarize(results)
    summary.update(
        scenario=scenario.name,
        task=task,
        seed=scenario.seed,
        points_per_scene=points or scenario.evaluation.points_per_scene,
        seconds=round(time.perf_counter() - t0, 1),
    )
    return summary
