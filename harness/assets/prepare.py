"""Mesh folders ahead of time: ``harness assets prepare SCENARIO|FOLDER`` and their state in ``assets``.

The folder comes in as a path (:func:`harness.scenario.mesh_folder_of` finds a scenario's).

A scene decomposes a folder shape when it first draws it; ``prepare`` decomposes the whole folder
up front, in parallel (Ray workers, like collection), with a progress bar and a time limit per
shape. The decomposition cache is its only state, so a killed ``prepare`` resumes where it
stopped, and a later scene reads what ``prepare`` made. Shapes that fail or run past the limit
are listed, cached as failed (so no scene waits on them again) and skipped by every scene.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any


def _index(folder: Path) -> list[tuple[str, int, Path]]:
    from harness.assets import library

    return [(c, i, src) for (c, i), src in library._directory_index(str(folder)).items()]


def shape_state(source: Path, cache: Path) -> str:
    """``ready`` (nothing left to decompose), ``failed`` (cached as failed) or ``pending``."""
    from harness.assets.occluders import _is_convex, decomposition_cached, source_pieces

    state = "ready"
    for piece, _label in source_pieces(source):
        if _is_convex(piece):
            continue
        done = decomposition_cached(piece, cache)
        if done == "failed":
            return "failed"
        if done is None:
            state = "pending"
    return state


def folder_counts(folder: str | Path) -> dict[str, Any]:
    """Shapes of a mesh folder by category, its unusable files, and how many are decomposed."""
    from harness.assets.occluders import _cache_directory, check_mesh_directory

    folder = Path(folder)
    _, problems = check_mesh_directory(folder)
    index = _index(folder)
    cache = _cache_directory(None)  # once: it checks that the folder is writable
    by_category: dict[str, int] = {}
    states = {"ready": 0, "pending": 0, "failed": 0}
    for category, _, src in index:
        by_category[category] = by_category.get(category, 0) + 1
        states[shape_state(src, cache)] += 1
    return {
        "folder": str(folder),
        "shapes": len(index),
        "by_category": by_category,
        "unusable_files": problems,
        "decomposition": states,
    }


def prepare_shape(folder: str, timeout: float | None, retry_failed: bool, item: int) -> dict[str, Any]:
    """Decompose shape ``item`` of the folder's index (a Ray task); never raises for a bad shape."""
    from harness.assets.occluders import (
        ShapeUnusable,
        _cache_directory,
        _cache_key,
        _is_convex,
        load_mesh_shape,
        source_pieces,
    )

    category, shape_id, src = _index(Path(folder))[item]
    row: dict[str, Any] = {"category": category, "shape_id": shape_id, "source": str(src)}
    if retry_failed:
        cache = _cache_directory(None)
        for piece, _ in source_pieces(src):
            if not _is_convex(piece):
                (cache / f"{_cache_key(piece)}.failed.json").unlink(missing_ok=True)
    stats: dict[str, Any] = {}
    t0 = time.perf_counter()
    try:
        load_mesh_shape(src, category, shape_id, timeout=timeout, stats=stats)
    except ShapeUnusable as err:
        return {**row, "status": "failed", "reason": str(err), "seconds": time.perf_counter() - t0}
    status = "decomposed" if stats["decomposed"] else ("cached" if stats["cached"] else "convex")
    return {**row, "status": status, "pieces": stats["pieces"], "seconds": stats["seconds"]}


def prepare(
    folder: str | Path,
    *,
    workers: int = 1,
    address: str | None = None,
    timeout: float | None = None,
    retry_failed: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Decompose every shape of a mesh folder (resumable); returns the counts and the failures."""
    from harness.assets.occluders import check_mesh_directory
    from harness.parallel import OrderedRunner

    folder = Path(folder)
    _, problems = check_mesh_directory(folder)
    index = _index(folder)
    t0 = time.perf_counter()
    counts = {"decomposed": 0, "cached": 0, "convex": 0, "failed": 0}
    failures: list[dict[str, str]] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(index), unit="shape", desc=f"prepare {folder.name}")
    runner = OrderedRunner(
        prepare_shape, (str(folder), timeout, retry_failed), workers=workers, address=address
    )
    try:
        for item, row, _ in runner.results(list(range(len(index)))):
            if row is None:  # the worker itself crashed three times on this shape
                row = {
                    "source": str(index[item][2]),
                    "status": "failed",
                    "reason": runner.errors.get(item, ""),
                }
            counts[row["status"]] += 1
            if row["status"] == "failed":
                failures.append({"source": row["source"], "reason": row["reason"]})
            if bar is not None:
                bar.set_postfix(failed=counts["failed"], decomposed=counts["decomposed"], refresh=False)
                bar.update(1)
    finally:
        runner.close()
        if bar is not None:
            bar.close()
    return {
        "folder": str(folder),
        "shapes": len(index),
        "counts": counts,
        "failures": failures,
        "unusable_files": problems,
        "seconds": round(time.perf_counter() - t0, 2),
    }
