"""Frozen benchmark sets: a scenario's scenes and labelled points simulated once, then reused.

``harness freeze SCENARIO --out benchmarks/<name>/`` labels every scene of the scenario for each
of its tasks (the settled spec, the labelled points with label, reason, free-space label (for
the scenes below ``--free-space-scenes`` when given), robot index, link and handle flag) and writes::

    benchmarks/<name>/manifest.json        format, the scenario itself (every field), its digest,
                                           seed, world and code version (and the commits that
                                           labelled the shards, when a freeze was resumed
                                           across commits), counts, each shard's SHA-256
    benchmarks/<name>/<task>/scene_0007.parquet   one scene's labelled points (spec in the metadata)

Shards are written atomically as they finish, so an interrupted freeze resumes (a shard that
exists and reads is kept), and a set grows: freezing a scenario that differs only in having
more scenes (and another name) into the same directory keeps every shard and adds the new
scenes (the manifest's ``grown_from`` says from what). ``harness run benchmarks/<name>`` takes
the scenario from the manifest, checks the world version and every shard's checksum, and reuses
the labels: it only scores and runs the SMA rollouts. A set frozen by another world version, or
a shard whose bytes changed, is refused naming the file.
"""

from __future__ import annotations

import hashlib
import io
import json
import time
from pathlib import Path
from typing import Any

from harness.errors import HarnessError

FORMAT = "envaware-frozen-set"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
SPEC_META = b"envaware.scene"
"""Parquet schema-metadata key of a shard's scene (spec, failure, occluders)."""


def is_frozen_set(path: str | Path) -> bool:
    """Whether ``path`` is a frozen set's directory (it holds a frozen-set manifest)."""
    manifest = Path(path) / MANIFEST
    if not manifest.is_file():
        return False
    try:
        return json.loads(manifest.read_text()).get("format") == FORMAT
    except (OSError, ValueError):
        return False


def shard_path(directory: Path, task: str, index: int) -> Path:
    """Where the frozen labels of scene ``index`` for ``task`` live."""
    return Path(directory) / task / f"scene_{index:04d}.parquet"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_shard(path: Path, scene: dict[str, Any]) -> None:
    """One scene's base result (spec, labels or failure) as a parquet shard, atomically."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    from harness.io import write_atomic

    rows = [
        {**row, "xyz": list(row["xyz"]), "blocked_by": json.dumps(row.get("blocked_by"))}
        for row in scene.get("labels", [])
    ]
    frame = pd.DataFrame(rows)
    table = pa.Table.from_pandas(frame, preserve_index=False)
    from harness.provenance import code_version, source_digest

    head = {k: scene.get(k) for k in ("scene", "task", "failed", "spec", "occluders", "occluder_categories")}
    # Both are cached per process and first read in freeze_scene before it imports the labelling
    # code: the commit and the sources this process loaded, not whatever is checked out later.
    head["code_version"] = code_version()
    head["source_digest"] = source_digest()
    table = table.replace_schema_metadata({SPEC_META: json.dumps(head, sort_keys=True).encode()})
    buffer = io.BytesIO()
    pq.write_table(table, buffer)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, buffer.getvalue())


def read_shard(path: Path) -> dict[str, Any]:
    """The base result a shard holds; HarnessError naming the file when it is unreadable."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
        head = json.loads(table.schema.metadata[SPEC_META])
    except Exception as exc:  # pyarrow raises several types for damaged files
        raise HarnessError(
            f"{path}: unreadable frozen shard ({type(exc).__name__}: {exc}); freeze it again"
        ) from None
    labels = []
    for row in table.to_pylist():
        blocked = json.loads(row.pop("blocked_by", "null") or "null")
        if blocked is not None:
            row["blocked_by"] = blocked
        labels.append(row)
    if head.get("failed"):
        return {**head, "methods": {}}
    return {**head, "labels": labels, "methods": {}, "timings": {}}


def freeze_scene(
    scenario_path: str, task: str, out: str, free_space_scenes: int | None, index: int
) -> dict[str, Any]:
    """Label scene ``index`` for ``task`` and write its shard (kept if it already exists and reads);
    with free-space labels when ``free_space_scenes`` is None or above ``index``."""
    from harness.provenance import code_version, source_digest

    code_version(), source_digest()  # pinned before the labelling code is imported (write_shard)
    from harness.evaluation.labelling import base_result, label_scene
    from harness.scenario import load_scenario

    path = shard_path(Path(out), task, index)
    if path.is_file():
        try:
            read_shard(path)
            return {"scene": index, "kept": True}
        except HarnessError:
            pass  # a half-written or damaged shard is labelled again
    scenario = load_scenario(scenario_path)
    t0 = time.perf_counter()
    scene = base_result(scenario, task, index)
    if not scene.get("failed"):
        free_space = free_space_scenes is None or index < free_space_scenes
        world, obs = label_scene(scenario, scene, task, index, free_space=free_space)
        world.close()
    write_shard(path, scene)
    return {"scene": index, "kept": False, "seconds": time.perf_counter() - t0, "failed": scene.get("failed")}


def freeze(
    scenario_path: str | Path,
    out: str | Path,
    *,
    workers: int = 1,
    address: str | None = None,
    progress: bool = True,
    free_space_scenes: int | None = None,
) -> dict[str, Any]:
    """Freeze every scene of the scenario for each of its tasks into ``out``; returns the manifest.

    ``free_space_scenes``: scenes labelled now get their free-space labels (every point simulated
    again without the occluders, two thirds of a scene's labelling time) only when their index is
    below it; None: every scene. A set grown from N scenes with ``free_space_scenes=N`` keeps its
    occluder influence measured on its first N scenes and labels the rest at a third of the
    cost; the scores and the tables never read the free-space labels. Shards already written
    are kept as they are, and the manifest counts the scenes that have them.
    """
    if free_space_scenes is not None and free_space_scenes < 0:
        raise HarnessError(f"--free-space-scenes must be 0 or more, got {free_space_scenes}")
    from harness.parallel import OrderedRunner
    from harness.provenance import code_version, display_path
    from harness.scenario import load_scenario
    from harness.world.spec import SPEC_VERSION

    scenario = load_scenario(scenario_path)
    out = Path(out)
    manifest_path = out / MANIFEST
    grown_from = None
    if manifest_path.is_file():
        old = json.loads(manifest_path.read_text())
        grown_from = _growth(old, scenario, out)
    out.mkdir(parents=True, exist_ok=True)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=len(scenario.tasks()) * scenario.scenes, unit="scene", dynamic_ncols=True, desc="freeze"
        )
    t0 = time.perf_counter()
    try:
        for task in scenario.tasks():
            runner = OrderedRunner(
                freeze_scene,
                (str(Path(scenario_path).resolve()), task, str(out), free_space_scenes),
                workers=workers,
                address=address,
            )
            try:
                for index, result, failures in runner.results(list(range(scenario.scenes))):
                    if result is None:
                        raise HarnessError(
                            f"{out}: scene {index} ({task}) failed {failures} times: "
                            f"{runner.errors.get(index)}; "
                            "rerun the same command to resume"
                        )
                    if bar is not None:
                        bar.update(1)
            finally:
                runner.close()
    finally:
        if bar is not None:
            bar.close()
    shards, counts, versions, digests = {}, {}, {}, {}
    for task in scenario.tasks():
        labelled = positives = failed = free_scenes = 0
        for index in range(scenario.scenes):
            path = shard_path(out, task, index)
            scene = read_shard(path)
            free_scenes += any("free_label" in r for r in scene.get("labels", []))
            shards[str(path.relative_to(out))] = _sha256(path)
            failed += bool(scene.get("failed"))
            versions[scene.get("code_version", "?")] = versions.get(scene.get("code_version", "?"), 0) + 1
            digests[scene.get("source_digest", "?")] = digests.get(scene.get("source_digest", "?"), 0) + 1
            labelled += len(scene.get("labels", []))
            positives += sum(int(r["label"]) for r in scene.get("labels", []))
        counts[task] = {
            "scenes": scenario.scenes,
            "failed_scenes": failed,
            "labelled": labelled,
            "positives": positives,
            "free_space_scenes": free_scenes,
        }
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "scenario": json.loads(scenario.model_dump_json()),
        "scenario_file": display_path(scenario.source_file),
        "scenario_digest": scenario.digest(),
        "seed": scenario.seed,
        "world_version": SPEC_VERSION,
        "code_version": code_version(),
        "shard_code_versions": versions,
        "shard_source_digests": digests,
        "counts": counts,
        "shards": shards,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    if grown_from:
        manifest["grown_from"] = grown_from
    from harness.io import write_atomic

    write_atomic(manifest_path, json.dumps(manifest, indent=1).encode())
    return manifest


def _growth(old: dict[str, Any], scenario, out: Path) -> list[dict[str, Any]] | None:
    """Whether ``scenario`` may be frozen into ``out``, which holds the set ``old`` describes.

    The same scenario resumes; one that differs only in more scenes (and its name) grows the
    set, keeping every shard (scene ``i`` does not depend on the count): returns the growth
    history to record. Anything else, or another world version, is refused.
    """
    from harness.scenario import Scenario
    from harness.world.spec import SPEC_VERSION

    where = f"{out / MANIFEST}: holds a frozen set of"
    if old.get("world_version") != SPEC_VERSION:
        raise HarnessError(
            f"{where} world version {old.get('world_version')}, this code builds {SPEC_VERSION}; "
            "pass another --out"
        )
    if old.get("scenario_digest") == scenario.digest():
        return old.get("grown_from")
    before = Scenario.model_validate(old["scenario"])
    if before.scene_digest() != scenario.scene_digest():
        raise HarnessError(
            f"{where} another scenario ({old.get('scenario_file')}, digest {old.get('scenario_digest')}); "
            "only the number of scenes (and the name) may change to grow a set: pass another --out"
        )
    if scenario.scenes < before.scenes:
        raise HarnessError(
            f"{where} {before.scenes} scenes; {scenario.scenes} would drop frozen scenes: a set "
            "only grows (pass another --out)"
        )
    step = {
        "scenario_file": old.get("scenario_file"),
        "digest": old.get("scenario_digest"),
        "scenes": before.scenes,
    }
    return [*old.get("grown_from", []), step]


def load_frozen(path: str | Path):
    """(Scenario, manifest) of a frozen set, refused with the reason if its world version differs."""
    from harness.scenario import Scenario
    from harness.world.spec import SPEC_VERSION

    directory = Path(path)
    manifest = json.loads((directory / MANIFEST).read_text())
    if manifest.get("format_version") != FORMAT_VERSION:
        raise HarnessError(
            f"{directory / MANIFEST}: frozen-set format {manifest.get('format_version')}, this code "
            f"reads {FORMAT_VERSION}; freeze it again"
        )
    if manifest.get("world_version") != SPEC_VERSION:
        raise HarnessError(
            f"{directory / MANIFEST}: frozen by world version {manifest.get('world_version')}, this code "
            f"builds world version {SPEC_VERSION}: its labels are not this world's; freeze it again"
        )
    scenario = Scenario.model_validate(manifest["scenario"]).model_copy(update={"source_file": directory})
    return scenario, manifest


def frozen_scene(path: str | Path, task: str, index: int) -> dict[str, Any]:
    """The verified base result of one scene of a frozen set (checksum against the manifest)."""
    directory = Path(path)
    manifest = json.loads((directory / MANIFEST).read_text())
    shard = shard_path(directory, task, index)
    key = str(shard.relative_to(directory))
    expected = manifest.get("shards", {}).get(key)
    if expected is None or not shard.is_file():
        raise HarnessError(
            f"{shard}: missing from the frozen set (its manifest lists "
            f"{len(manifest.get('shards', {}))} shards); freeze it again"
        )
    if _sha256(shard) != expected:
        raise HarnessError(
            f"{shard}: checksum differs from {directory / MANIFEST} (the shard was changed); "
            "restore it or freeze again"
        )
    return read_shard(shard)


def verify(path: str | Path):
    """Check every shard of a frozen set against its manifest (HarnessError naming the first bad file);
    returns (Scenario, manifest) as :func:`load_frozen` does."""
    scenario, manifest = load_frozen(path)
    for task in scenario.tasks():
        for index in range(scenario.scenes):
            frozen_scene(path, task, index)
    return scenario, manifest


def load_benchmark(path: str | Path):
    """The Scenario of a scenario file or of a frozen set's directory (this module)."""
    from harness.scenario import load_scenario

    if is_frozen_set(path):
        return load_frozen(path)[0]
    return load_scenario(path)


def frozen_cloud(spec: dict[str, Any], cache: str | Path | None = None):
    """The observed cloud of a frozen scene's spec: its world built and observed once, then cached.

    Passes that score a frozen set's labelled points without simulating (``harness noise``,
    ``harness reliance``) read the clouds from here: ``cache`` (default ``<asset cache>/frozen_clouds``,
    :func:`harness.assets.cache.cache_root`) holds one file per spec digest, shared by concurrent jobs.
    """
    from harness.assets.cache import cache_root
    from harness.io import claimed
    from harness.world.observation import Observation
    from harness.world.scene import build_world
    from harness.world.spec import SceneSpec

    text = json.dumps(spec, sort_keys=True)
    folder = Path(cache) if cache is not None else cache_root() / "frozen_clouds"
    path = folder / f"{hashlib.sha256(text.encode()).hexdigest()[:16]}.npz"
    with claimed(path, wait=True):
        if path.is_file():
            return Observation.load(path)
        world = build_world(SceneSpec.from_json(json.dumps(spec)))
        try:
            obs = world.observe()
        finally:
            world.close()
        path.parent.mkdir(parents=True, exist_ok=True)
        obs.save(path)
        return obs
