"""A dataset on disk: a manifest, parquet record shards, and a cache of derived point clouds.

Layout of a dataset directory::

    manifest.json              scenario, seed, task, quotas, counts, code version
    shards/shard-000017.parquet   the records of work unit 17 (one scene), written atomically
    cache/clouds/<key>.npz     observations re-derived from scene specs (safe to delete)

Point clouds are never stored as data: each record names a scene spec (JSON in the shard) and
the loader rebuilds and observes it, deterministically, caching the result.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness.errors import HarnessError
from harness.io import write_atomic
from harness.world.observation import Observation

FORMAT_VERSION = 2
"""2: records carry their free-space label (every occluder removed); 1 had none."""
MANIFEST = "manifest.json"
SHARDS = "shards"
PAIRS = ("anchor", "positive", "negative")

COLUMNS = (
    "unit",
    "item",
    "pair",
    "complete",
    "scene_key",
    "task",
    "point",
    "normal",
    "link",
    "handle",
    "robot",
    "gripper",
    "seed",
    "label",
    "reason",
    "free_label",
    "free_reason",
    "joint_delta",
    "direction_cosine",
    "contact",
    "sim_steps",
    "seconds",
)
"""Columns of a record shard; ``spec`` (scene JSON) is kept in a separate column of the same file."""


def spec_key(spec_json: str) -> str:
    """A short content key of a scene spec's canonical JSON."""
    return hashlib.sha1(spec_json.encode()).hexdigest()[:16]


UNIT_META = b"envaware_unit"
"""Parquet key-value metadata of a shard: the unit's own counts (dropped, over quota, failures)."""


def write_shard(
    directory: Path,
    unit: int,
    rows: list[dict[str, Any]],
    specs: dict[str, str],
    meta: dict[str, Any] | None = None,
) -> Path:
    """Write the records of work unit ``unit`` with the specs they name (and its counts), atomically."""
    shard_dir = Path(directory) / SHARDS
    shard_dir.mkdir(parents=True, exist_ok=True)
    frame = pd.DataFrame(rows, columns=list(COLUMNS))
    for col in ("point", "normal", "robot"):
        frame[col] = frame[col].map(lambda v: None if v is None else [float(x) for x in v])
    frame["contact"] = frame["contact"].map(lambda v: None if v is None else json.dumps(v, sort_keys=True))
    frame["spec"] = frame["scene_key"].map(specs)
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    buffer = io.BytesIO()
    table = pa.Table.from_pandas(frame, preserve_index=False)
    # Only the unit's own counts go into the footer: pandas' schema note (2.7 KB) and per-column
    # statistics (6.7 KB) were two thirds of a 20 KB shard, and the frame read back is the same
    # without them (checked on every shard of data/ and data/reference/train_push).
    table = table.replace_schema_metadata({UNIT_META: json.dumps(meta or {}, sort_keys=True).encode()})
    pq.write_table(table, buffer, write_statistics=False)
    path = shard_dir / f"shard-{unit:06d}.parquet"
    write_atomic(path, buffer.getvalue())
    return path


def shard_meta(path: Path) -> dict[str, Any]:
    """A shard's own counts (its footer's unit metadata) without reading its records."""
    import pyarrow.parquet as pq

    return json.loads((pq.read_schema(path).metadata or {}).get(UNIT_META, b"{}"))


@dataclass
class ShardProblem:
    """A shard that could not be read."""

    path: Path
    error: str


def read_shard(path: Path) -> pd.DataFrame:
    """Read one shard; raises HarnessError naming the file when it is corrupt or truncated.

    The unit's own counts are in ``frame.attrs["unit_meta"]``.
    """
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
        frame = table.to_pandas()
        frame.attrs["unit_meta"] = json.loads((table.schema.metadata or {}).get(UNIT_META, b"{}"))
    except Exception as exc:  # pyarrow raises several types for damaged files
        directory = path.parent.parent if path.parent.name == SHARDS else path.parent
        raise HarnessError(
            f"{path}: corrupt or truncated shard ({type(exc).__name__}: {exc}); collect its unit "
            f"again with `python -m harness collect SCENARIO --out {directory} --repair` (the rest "
            "of the dataset is kept)"
        ) from None
    missing = [c for c in (*COLUMNS, "spec") if c not in frame.columns]
    if missing:
        raise HarnessError(f"{path}: shard lacks columns {missing}; it is not a dataset shard")
    return frame


class Dataset:
    """Read access to a dataset directory: manifest, records, specs and derived clouds."""

    def __init__(self, directory: str | Path, *, repair: bool = False):
        self.directory = Path(directory)
        path = self.directory / MANIFEST
        if not path.is_file():
            raise HarnessError(
                f"{self.directory}: no {MANIFEST}; not a dataset (make one with `harness collect`)"
            )
        self.manifest = json.loads(path.read_text())
        if self.manifest.get("format_version") != FORMAT_VERSION:
            raise HarnessError(
                f"{path}: format_version {self.manifest.get('format_version')} != {FORMAT_VERSION}"
            )
        self.problems: list[ShardProblem] = []
        frames = []
        for shard in self.shard_paths():
            try:
                frames.append(read_shard(shard))
            except HarnessError as exc:
                if not repair:
                    raise
                self.problems.append(ShardProblem(shard, str(exc)))
        if frames:
            frame = pd.concat(frames, ignore_index=True)
        else:
            frame = pd.DataFrame(columns=[*COLUMNS, "spec"])
        self.specs: dict[str, str] = dict(zip(frame["scene_key"], frame["spec"], strict=True))
        self.records = frame.drop(columns=["spec"]).sort_values(["unit", "item", "pair"], kind="stable")
        self.records = self.records.reset_index(drop=True)

    def shard_paths(self) -> list[Path]:
        """Shard files in unit order."""
        return sorted((self.directory / SHARDS).glob("shard-*.parquet"))

    @property
    def task(self) -> str:
        """The interaction task of the dataset."""
        return self.manifest["task"]

    def complete(self) -> pd.DataFrame:
        """Records of complete triplets only (anchors that got both pairs, and those pairs)."""
        return self.records[self.records["complete"]].reset_index(drop=True)

    def triplets(self) -> Iterator[tuple[pd.Series, pd.Series, pd.Series]]:
        """(anchor, positive, negative) rows of every complete triplet."""
        frame = self.complete()
        for _, group in frame.groupby(["unit", "item"], sort=True):
            rows = {row.pair: row for row in group.itertuples(index=False)}
            if all(p in rows for p in PAIRS):
                yield rows["anchor"], rows["positive"], rows["negative"]

    def observation(self, scene_key: str) -> Observation:
        """The observed cloud of a scene spec, rebuilt and cached under cache/clouds/."""
        cache = self.directory / "cache" / "clouds" / f"{scene_key}.npz"
        if cache.is_file():
            return Observation.load(cache)
        from harness.world.scene import build_world
        from harness.world.spec import SceneSpec

        world = build_world(SceneSpec.from_json(self.specs[scene_key]))
        try:
            obs = world.observe()
        finally:
            world.close()
        cache.parent.mkdir(parents=True, exist_ok=True)
        obs.save(cache)
        return obs


def nearest_point(obs: Observation, point: np.ndarray) -> int:
    """Index of the observed point nearest to ``point`` (a record's target point)."""
    return int(np.argmin(np.linalg.norm(obs.xyz - np.asarray(point, dtype=np.float32), axis=1)))
