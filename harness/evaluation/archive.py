"""A run's archive: its per-scene results, small enough to commit, from which it resumes and reports.

The resume cache (:mod:`harness.evaluation.layout`, ``OUT/cache/``) keeps everything a scene
produced, including each method's dense heatmap scores, captured replays and the observed cloud
(about 0.5 MB per scene and task), so it is ignored by git and lost with the checkout. A
reference run outlives one machine: it takes hours, and whoever reads its tables should be
able to recompute them without a simulator. So ``harness run`` also writes, as each scene
finishes and in scene order, an archive entry per scene and task:

```
OUT/archive/<task>/scene_0007.json.gz   the scene's result: spec, labels, scores, SMA rollouts
OUT/archive/clouds/scene_0007.npz       observation and link meshes, for the detailed scenes only
OUT/archive/meshes/scene_0007.npz
```

An entry is the cached result less two things only the recording draws: the dense heatmap
scores and the captured replays. Those are kept (with the cloud and meshes) for the *detailed*
scenes: the ones holding a rollout the recording replays (each method's first ``replays``
captured rollouts, :func:`harness.evaluation.recording.captured_rollouts`), and the first
``gallery`` scenes of :func:`gallery_order`, which the results page draws. Everything the
metrics, tables, predictions and rollouts read is in every entry, so ``harness report`` from
the archive reproduces them exactly; its recording shows the detailed scenes' clouds.

Entries are gzip with a zero timestamp and the cached JSON's key order: the same result gives
the same bytes, so a rerun that changes nothing changes no committed file.
"""

from __future__ import annotations

import gzip
import json
import zlib
from pathlib import Path
from typing import Any

from harness.errors import HarnessError
from harness.evaluation.layout import (
    archived_cloud,
    archived_meshes,
    cloud_path,
    entry_path,
    mesh_path,
    scene_cache,
)

DETAIL_KEYS = ("dense",)
"""Per-method fields kept in the detailed scenes' entries only (the recording's heatmap)."""


def gallery_order(seed: int, scenes: int) -> list[int]:
    """The scenes in the order the gallery takes them: a permutation drawn from the scenario's seed."""
    from harness import seeding

    return [int(i) for i in seeding.rng(seed, "gallery/scenes").permutation(scenes)]


def _first_file(*paths: Path) -> Path | None:
    return next((path for path in paths if path.is_file()), None)


def find_cloud(out: Path, index: int) -> Path | None:
    """Scene ``index``'s observation file: the cache's, else the archive's, else None."""
    return _first_file(cloud_path(Path(out), index), archived_cloud(out, index))


def find_meshes(out: Path, index: int) -> Path | None:
    """Scene ``index``'s link meshes: the cache's, else the archive's, else None."""
    return _first_file(mesh_path(Path(out), index), archived_meshes(out, index))


def compact(result: dict[str, Any], *, detailed: bool) -> dict[str, Any]:
    """``result`` as archived: without dense scores and replays unless ``detailed``."""
    if detailed or not result.get("methods"):
        return result
    methods = {}
    for name, entry in result["methods"].items():
        entry = {k: v for k, v in entry.items() if k not in DETAIL_KEYS}
        if entry.get("sma"):
            entry["sma"] = [{k: v for k, v in r.items() if k != "replay"} for r in entry["sma"]]
        methods[name] = entry
    return {**result, "methods": methods}


def encode(result: dict[str, Any]) -> bytes:
    """The entry's bytes: compact JSON, gzip with mtime 0 (same result, same bytes)."""
    return gzip.compress(json.dumps(result, separators=(",", ":")).encode(), compresslevel=9, mtime=0)


def read_entry(out: Path, task: str, index: int) -> dict[str, Any] | None:
    """The archived result of scene ``index`` for ``task``, or None when there is none.

    A damaged entry is a HarnessError naming it and the fix; it is never silently replaced.
    """
    path = entry_path(out, task, index)
    if not path.is_file():
        return None
    try:
        result = json.loads(gzip.decompress(path.read_bytes()))
    except (OSError, EOFError, zlib.error, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise HarnessError(
            f"{path}: damaged archive entry ({exc}); restore it with `git checkout -- {path}`, "
            "or delete it to simulate the scene again"
        ) from exc
    if not isinstance(result, dict) or result.get("scene") != index or result.get("task") != task:
        raise HarnessError(
            f"{path}: holds scene {result.get('scene') if isinstance(result, dict) else '?'} of "
            f"{result.get('task') if isinstance(result, dict) else '?'}, not scene {index} of {task}; "
            "restore it with `git checkout` or delete it to simulate the scene again"
        )
    return result


def scene_result(out: Path, task: str, index: int) -> dict[str, Any] | None:
    """Scene ``index``'s result for ``task``: the cache's (complete), else the archive's, else None."""
    cache = scene_cache(Path(out), task, index)
    if cache.is_file():
        return json.loads(cache.read_text())
    return read_entry(out, task, index)


def _write(path: Path, data: bytes) -> None:
    from harness.io import write_atomic

    if path.is_file() and path.read_bytes() == data:
        return  # unchanged: the committed file is left as it is
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, data)


class Archiver:
    """Writes a run's archive as its scenes arrive, in scene order, one task at a time.

    It counts each method's captured replays as :func:`~harness.evaluation.recording.captured_rollouts`
    does, so a scene is detailed exactly when the recording replays one of its rollouts.
    """

    def __init__(
        self, out: Path, methods: tuple[str, ...], replays: int, gallery: frozenset[int] = frozenset()
    ):
        self.out = Path(out)
        self.methods = methods
        self.replays = replays
        self.gallery = gallery
        """Scenes kept in detail for the results page's gallery."""
        self._captured: dict[str, dict[str, int]] = {}

    def add(self, task: str, result: dict[str, Any]) -> bool:
        """Archive ``result`` (the next scene of ``task``); True when it was kept in detail."""
        index = result["scene"]
        if "inputs" not in result:
            return False  # a worker that failed: nothing the next run could reuse
        counts = self._captured.setdefault(task, dict.fromkeys(self.methods, 0))
        detailed = index in self.gallery and not result.get("failed")
        if not result.get("failed"):
            for name in self.methods:
                for rollout in result.get("methods", {}).get(name, {}).get("sma") or []:
                    if rollout.get("replay") and counts[name] < self.replays:
                        counts[name] += 1
                        detailed = True
        _write(entry_path(self.out, task, index), encode(compact(result, detailed=detailed)))
        if detailed:
            for found, target in (
                (find_cloud(self.out, index), archived_cloud(self.out, index)),
                (find_meshes(self.out, index), archived_meshes(self.out, index)),
            ):
                if found is not None and found != target:
                    _write(target, found.read_bytes())
        return detailed
