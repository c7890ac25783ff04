"""Where a run directory keeps its raw data (the resume cache and what reports are made from).

```
OUT/cache/<task>/scene_0007.json   labels, scores, SMA rollouts (and captured replays) of a scene
OUT/cache/clouds/scene_0007.npz    the scene's observation
OUT/cache/meshes/scene_0007.npz    the robot's and the target's link meshes, for replays
OUT/archive/<task>/scene_0007.json.gz   the committable outline of the cache's scene result
OUT/archive/clouds/, OUT/archive/meshes/  cloud and meshes of the scenes the recording replays
```
Everything that reads a run (``harness report``, the recording, the leaderboard) reads these
and the files beside them; none of it needs a simulator. The cache is ignored by git; its
committable outline, ``OUT/archive/``, is :mod:`harness.evaluation.archive`'s.
"""

from __future__ import annotations

from pathlib import Path


def scene_cache(out: Path, task: str, index: int) -> Path:
    """The per-scene result of ``task`` (JSON)."""
    return Path(out) / "cache" / task / f"scene_{index:04d}.json"


def cloud_path(out: Path, index: int) -> Path:
    """Where the observation of scene ``index`` is kept (for the recording and re-reports)."""
    return Path(out) / "cache" / "clouds" / f"scene_{index:04d}.npz"


def mesh_path(out: Path, index: int) -> Path:
    """The link meshes of scene ``index``'s robot and target (for replaying captured rollouts)."""
    return Path(out) / "cache" / "meshes" / f"scene_{index:04d}.npz"


def entry_path(out: Path, task: str, index: int) -> Path:
    """The archive entry of scene ``index`` for ``task``."""
    return Path(out) / "archive" / task / f"scene_{index:04d}.json.gz"


def archived_cloud(out: Path, index: int) -> Path:
    """Where a detailed scene's observation is archived."""
    return Path(out) / "archive" / "clouds" / f"scene_{index:04d}.npz"


def archived_meshes(out: Path, index: int) -> Path:
    """Where a detailed scene's link meshes are archived."""
    return Path(out) / "archive" / "meshes" / f"scene_{index:04d}.npz"
