"""Data collection: anchors with contrastive pairs until the quotas are met, resumable, on Ray.

A work unit is one scene index ``u`` of the scenario. It yields ``anchors_per_scene`` anchors,
each at a target point drawn from the seed stream ``collect/<task>`` at (u, j); for each anchor
its positive (same scene, R and point, plus one occluder placed where it cannot matter,
re-observed, label copied) and its negative (same scene and R, a point on another movable link,
simulated). Units are independent and deterministic, so they can run on any worker in any order;
the driver commits them strictly in unit order, deciding quota acceptance there, which makes the
dataset independent of scheduling and worker count. Each committed unit is one shard written
atomically; a restarted collection continues after the last committed unit.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness import seeding
from harness.data import dataset as ds
from harness.errors import HarnessError
from harness.io import write_atomic
from harness.parallel import OrderedRunner
from harness.provenance import code_version, source_digest
from harness.scenario import Scenario, load_scenario


def settle_positive(spec, scenario: Scenario):
    """Build and settle a positive spec; None if its new occluder touches the target, never rests,
    or stands in the way of the robot's ready pose at any R (R cannot be redrawn: it is the anchor's)."""
    from harness.world.scene import World, ready_pose_blocked

    world = World(spec)
    if world.touching_occluders():
        world.close()
        return None
    ok, _ = world.settle()
    if not ok:
        world.close()
        return None
    world.record_settled()
    if not spec.robots or any(r is None for r in spec.robots) or ready_pose_blocked(world):
        world.close()
        return None
    return world


def collect_unit(
    scenario_path: str, task: str, unit: int, gripper: bool, closed: tuple[int, ...] = ()
) -> dict[str, Any]:
    """Simulate work unit ``unit``: its anchors and their pairs. Returns rows and the specs they name.

    ``closed`` names the anchor labels whose quota was already full when the unit was handed out:
    such an anchor is simulated (its label decides) but not its pairs, and it comes back as a
    skipped row, which :func:`accept` counts as over quota exactly as it would the full triplet.
    Quotas only ever close, so what a unit returns for the rows that enter the dataset does not
    depend on when it was handed out.
    """

    from harness.interaction.labels import FreeSpace
    from harness.interaction.points import DistinctPoints, attempt_at
    from harness.interaction.primitives import Interactor
    from harness.world.observation import Observation
    from harness.world.sampling import add_uninfluential_occluder
    from harness.world.scene import build_world, scene_spec

    scenario = load_scenario(scenario_path)
    cfg = scenario.collection
    seed = scenario.seed
    t0 = time.perf_counter()
    try:
        spec = scene_spec(scenario, unit)
    except HarnessError as exc:
        return {"unit": unit, "rows": [], "specs": {}, "scene_failed": str(exc), "seconds": 0.0}
    spec_json = spec.to_json()
    key = ds.spec_key(spec_json)
    specs = {key: spec_json}
    world = build_world(spec, gripper=gripper)
    obs: Observation = world.observe()
    interactor = Interactor(world)
    free = FreeSpace(spec, gripper=gripper)

    def free_label(record) -> tuple[int, str]:
        """The record's label with every occluder removed (same attempt)."""
        if not spec.occluders:
            return int(record.label), record.reason
        replay = free.run(record.attempt)
        return int(replay.label), replay.reason

    positive_key = None
    pos_rng = seeding.rng(seed, "collect/positive", unit)
    for _ in range(10):
        candidate = add_uninfluential_occluder(spec, scenario, pos_rng)
        if candidate is None:
            break
        pos_world = settle_positive(candidate, scenario)
        if pos_world is not None:
            pos_world.close()
            pos_json = candidate.to_json()
            positive_key = ds.spec_key(pos_json)
            specs[positive_key] = pos_json
            break

    rows: list[dict[str, Any]] = []
    drawer = DistinctPoints(obs, task, handle_fraction=cfg.handle_fraction)
    for j in range(cfg.anchors_per_scene):
        item = unit * cfg.anchors_per_scene + j
        rng = seeding.rng(seed, f"collect/{task}", unit, j)
        index = drawer.draw(rng)
        if index < 0:
            continue
        robot = None if gripper else spec.robots[j % len(spec.robots)]
        # Negative: same scene and R, a point on a different movable link. Both points are drawn
        # before anything is simulated (the draws never depend on an outcome), so an anchor that
        # cannot be complete, or whose label's quota is already full, costs no simulation.
        neg_index = drawer.draw(rng, among=obs.movable & (obs.link != obs.link[index]))
        if neg_index < 0 or positive_key is None:
            rows.append(_skipped(unit, item, complete=False))
            continue
        anchor = interactor.run(
            attempt_at(
                obs, index, task=task, robot=robot, seed=seeding.int_seed(seed, f"attempt/{task}", unit, j)
            )
        )
        if int(anchor.label) in closed:
            rows.append(_skipped(unit, item, complete=True, label=int(anchor.label)))
            continue
        negative = interactor.run(
            attempt_at(
                obs,
                neg_index,
                task=task,
                robot=robot,
                seed=seeding.int_seed(seed, f"negative/{task}", unit, j),
            )
        )
        anchor_free = free_label(anchor)
        rows.append(_row(unit, item, "anchor", True, key, anchor, gripper, free=anchor_free))
        rows.append(
            _row(unit, item, "positive", True, positive_key, anchor, gripper, copied=True, free=anchor_free)
        )
        rows.append(_row(unit, item, "negative", True, key, negative, gripper, free=free_label(negative)))
    world.close()
    free.close()
    return {
        "unit": unit,
        "rows": rows,
        "specs": specs,
        "scene_failed": None,
        "seconds": time.perf_counter() - t0,
    }


def _skipped(unit: int, item: int, *, complete: bool, label: int | None = None) -> dict[str, Any]:
    """The anchor row of an anchor that was not simulated in full: incomplete, or over quota."""
    return {
        "unit": unit,
        "item": item,
        "pair": "anchor",
        "complete": complete,
        "label": label,
        "skipped": True,
    }


def _row(
    unit: int,
    item: int,
    pair: str,
    complete: bool,
    key: str,
    record,
    gripper: bool,
    *,
    free: tuple[int, str],
    copied: bool = False,
) -> dict[str, Any]:
    a = record.attempt
    return {
        "unit": unit,
        "item": item,
        "pair": pair,
        "complete": complete,
        "scene_key": key,
        "task": a.task,
        "point": a.point,
        "normal": a.normal,
        "link": a.link,
        "handle": a.handle,
        "robot": a.robot,
        "gripper": gripper,
        "seed": a.seed,
        "label": int(record.label),
        "reason": record.reason,
        "free_label": int(free[0]),
        "free_reason": free[1],
        "joint_delta": float(record.joint_delta),
        "direction_cosine": None if record.direction_cosine is None else float(record.direction_cosine),
        "contact": record.contact,
        "sim_steps": 0 if copied else int(record.sim_steps),
        "seconds": 0.0 if copied else float(record.timings.get("total", 0.0)),
    }


@dataclass
class Tally:
    """Running counts of a collection (what the manifest and the progress bar show)."""

    successes: int = 0
    failures: int = 0
    dropped: int = 0
    over_quota: int = 0
    scene_failures: int = 0
    worker_failures: int = 0
    records: int = 0
    reasons: Counter = field(default_factory=Counter)

    def as_dict(self) -> dict[str, Any]:
        """JSON form."""
        out = {k: v for k, v in self.__dict__.items() if k != "reasons"}
        out["reasons"] = dict(sorted(self.reasons.items()))
        return out


def accept(
    result: dict[str, Any], tally: Tally, *, successes: int, failures: int, limit: int | None
) -> list[dict[str, Any]]:
    """Rows of a unit's result that enter the dataset, in item order; updates ``tally``.

    Complete anchors enter while their label's quota (and the ``limit`` on anchors) is open; an
    incomplete anchor is dropped and counted.
    """
    if result["scene_failed"]:
        tally.scene_failures += 1
    kept: list[dict[str, Any]] = []
    by_item: dict[int, list[dict[str, Any]]] = {}
    for row in result["rows"]:
        by_item.setdefault(row["item"], []).append(row)
    for item in sorted(by_item):
        rows = by_item[item]
        anchor = next(r for r in rows if r["pair"] == "anchor")
        if not anchor["complete"]:
            tally.dropped += 1
            continue
        if limit is not None and tally.successes + tally.failures >= limit:
            tally.over_quota += 1
            continue
        if anchor["label"] == 1 and tally.successes >= successes:
            tally.over_quota += 1
            continue
        if anchor["label"] == 0 and tally.failures >= failures:
            tally.over_quota += 1
            continue
        if anchor.get("skipped"):
            raise RuntimeError(
                f"unit {result['unit']} item {item}: an anchor skipped as over quota is within its quota "
                "(quotas must only close while a collection runs)"
            )
        tally.successes += anchor["label"] == 1
        tally.failures += anchor["label"] == 0
        for row in rows:
            tally.reasons[row["reason"]] += 1
        tally.records += len(rows)
        kept.extend(rows)
    return kept


def _manifest(scenario: Scenario, task: str, gripper: bool, limit: int | None) -> dict[str, Any]:
    q = scenario.collection.quota(task)
    return {
        "format_version": ds.FORMAT_VERSION,
        "scenario": scenario.name,
        "scenario_version": scenario.version,
        "scenario_file": str(scenario.source_file),
        "seed": scenario.seed,
        "task": task,
        "gripper": gripper,
        "quotas": {"successes": q.successes, "failures": q.failures},
        "limit": limit,
        "anchors_per_scene": scenario.collection.anchors_per_scene,
        "handle_fraction": scenario.collection.handle_fraction,
        "code_version": code_version(),
    }


IDENTITY = ("scenario", "scenario_version", "seed", "task", "gripper", "anchors_per_scene", "handle_fraction")
"""Manifest fields that must match for a collection to resume into a directory."""


def _open(out: Path, manifest: dict[str, Any], repair: bool) -> tuple[Tally, int]:
    """Check an existing dataset matches, replay its shards into a tally; the next unit to collect."""
    path = out / ds.MANIFEST
    if not path.is_file():
        if (out / ds.SHARDS).is_dir() and any((out / ds.SHARDS).iterdir()):
            raise HarnessError(f"{out}: shards without a manifest; move them away or pick another --out")
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(
            path, json.dumps({**manifest, "counts": Tally().as_dict(), "units_done": 0}, indent=1).encode()
        )
        return Tally(), 0
    old = json.loads(path.read_text())
    mismatch = {k: (old.get(k), manifest[k]) for k in IDENTITY if old.get(k) != manifest[k]}
    if mismatch:
        detail = ", ".join(f"{k}: dataset has {a!r}, this run {b!r}" for k, (a, b) in mismatch.items())
        raise HarnessError(
            f"{out} holds a dataset of another collection ({detail}); "
            "use another --out (datasets are never mixed)"
        )
    tally = Tally()
    shards = sorted((out / ds.SHARDS).glob("shard-*.parquet")) if (out / ds.SHARDS).is_dir() else []
    done = 0
    for shard in shards:
        unit = int(shard.stem.split("-")[1])
        if unit != done:
            break  # units are committed in order; a gap means a later one is stale
        try:
            frame = ds.read_shard(shard)
        except HarnessError:
            if not repair:
                raise
            shard.unlink()
            break
        _replay(frame, tally)
        done += 1
    for stale in shards:
        if int(stale.stem.split("-")[1]) >= done and stale.exists():
            stale.unlink()  # after a repaired gap: recollected identically from the seed streams
    return tally, done


def _replay(frame, tally: Tally) -> None:
    info = frame.attrs.get("unit_meta", {})
    tally.dropped += info.get("dropped", 0)
    tally.over_quota += info.get("over_quota", 0)
    tally.scene_failures += info.get("scene_failed", 0)
    tally.worker_failures += info.get("worker_failures", 0)
    data = frame
    anchors = data[data["pair"] == "anchor"]
    tally.successes += int((anchors["label"] == 1).sum())
    tally.failures += int((anchors["label"] == 0).sum())
    tally.records += len(data)
    tally.reasons.update(data["reason"].tolist())


class Pace:
    """What a sitting of a collection has done so far: its rates and the time left to the quotas.

    The time left is the larger of the two quotas' shortfalls over the rate at which complete
    anchors of that label appear per unit (over quota or not), times the wall time per unit;
    before a sitting has seen a few units it uses the dataset's committed yields.
    """

    def __init__(self, quotas, prior: tuple[int, int, int]):
        self.quotas = quotas
        self.t0 = time.perf_counter()
        self.last = self.t0
        self.units = 0
        self.records = 0
        self.anchors = Counter()
        self.prior = prior
        """(units, complete failure anchors, complete success anchors) of the committed shards."""

    def unit(self, result: dict[str, Any], kept: int) -> float:
        """Count one committed unit; returns the wall seconds since the previous one."""
        now = time.perf_counter()
        wall, self.last = now - self.last, now
        self.units += 1
        self.records += kept
        for row in result["rows"]:
            if row["pair"] == "anchor" and row["complete"]:
                self.anchors[int(row["label"])] += 1
        return wall

    def eta_seconds(self, tally: Tally) -> float | None:
        """Wall seconds until both quotas are met at this sitting's pace (None: no estimate yet)."""
        units, fails, oks = self.prior
        if self.units >= 5 or units == 0:
            units, fails, oks = self.units, self.anchors[0], self.anchors[1]
        if self.units == 0 or units == 0:
            return None
        per_unit = (self.last - self.t0) / self.units
        need = []
        for have, want, seen in (
            (tally.failures, self.quotas.failures, fails),
            (tally.successes, self.quotas.successes, oks),
        ):
            if have < want:
                if seen == 0:
                    return None
                need.append((want - have) * units / seen)
        return max(need, default=0.0) * per_unit

    def postfix(self, tally: Tally) -> str:
        """The progress bar's text: quotas filled, records, records/s and the time left."""
        elapsed = max(self.last - self.t0, 1e-9)
        eta = self.eta_seconds(tally)
        left = "?" if eta is None else _hours(eta)
        return (
            f"ok {tally.successes}/{self.quotas.successes} fail {tally.failures}/{self.quotas.failures} "
            f"records {tally.records} ({self.records / elapsed:.2f}/s) dropped {tally.dropped} "
            f"over {tally.over_quota} left {left}"
        )


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


def collect(
    scenario_path: str | Path,
    *,
    task: str,
    out: str | Path,
    workers: int = 1,
    address: str | None = None,
    limit: int | None = None,
    gripper: bool = False,
    repair: bool = False,
    progress: bool = True,
    log: str | Path | None = None,
) -> dict[str, Any]:
    """Collect a dataset into ``out`` until the quotas (or ``limit`` anchors) are met; resumable.

    ``log``, when given, gets one line per committed unit (time, unit, counts, wall seconds) and
    one per start and stop of a sitting; appended, never rewritten.
    """
    scenario = load_scenario(scenario_path)
    out = Path(out)
    q = scenario.collection.quota(task)
    manifest = _manifest(scenario, task, gripper, limit)
    tally, next_unit = _open(out, manifest, repair)
    target = (q.successes + q.failures) if limit is None else min(limit, q.successes + q.failures)
    version = manifest["code_version"]

    def full() -> bool:
        return tally.successes + tally.failures >= target or (
            tally.successes >= q.successes and tally.failures >= q.failures
        )

    def closed(unit: int) -> tuple[int, ...]:
        """Anchor labels whose quota is full now (all of them once the anchor limit is reached)."""
        if limit is not None and tally.successes + tally.failures >= limit:
            return (0, 1)
        return tuple(
            label
            for label, have, want in ((0, tally.failures, q.failures), (1, tally.successes, q.successes))
            if have >= want
        )

    logfile = open(log, "a", buffering=1) if log else None  # noqa: SIM115 (closed in the finally)

    def note(text: str) -> None:
        if logfile is not None:
            logfile.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {text}\n")

    pace = Pace(q, committed_yields(out))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=target, initial=tally.successes + tally.failures, unit="anchor", dynamic_ncols=True)
    note(f"start {out} at unit {next_unit}, workers {workers}, code {version}, counts {tally.as_dict()}")
    runner = OrderedRunner(
        _unit_task,
        (str(Path(scenario_path).resolve()), task, gripper),
        workers=workers,
        address=address,
        extra=lambda unit: (closed(unit),),
    )
    unit = next_unit
    try:
        scenes = scenario.collection.scenes or scenario.scenes
        for unit_index, result, failures in runner.results(list(range(next_unit, scenes)), stop=full):
            if result is None:
                result = {
                    "unit": unit_index,
                    "rows": [],
                    "specs": {},
                    "seconds": 0.0,
                    "scene_failed": f"worker failed {failures} times: {runner.errors.get(unit_index)}",
                }
            result["worker_failures"] = failures
            before = (tally.dropped, tally.over_quota, tally.scene_failures, tally.worker_failures)
            kept = accept(result, tally, successes=q.successes, failures=q.failures, limit=limit)
            tally.worker_failures += result.get("worker_failures", 0)
            delta = [
                a - b
                for a, b in zip(
                    (tally.dropped, tally.over_quota, tally.scene_failures, tally.worker_failures),
                    before,
                    strict=True,
                )
            ]
            wall = pace.unit(result, len(kept))
            complete = Counter(
                int(r["label"]) for r in result["rows"] if r["pair"] == "anchor" and r["complete"]
            )
            meta = {
                "dropped": delta[0],
                "over_quota": delta[1],
                "scene_failed": delta[2],
                "worker_failures": delta[3],
                "seconds": result["seconds"],
                "scene_error": result["scene_failed"],
                # How the unit was made, for the dataset's hours and code versions (never read
                # back into the counts): driver wall time since the previous commit, the code
                # version and workers of the sitting, the code the unit's worker loaded (commit
                # and source digest) and its complete anchors by label.
                "wall": round(wall, 3),
                "code_version": version,
                "worker_code": result.get("worker_code"),
                "workers": workers,
                "complete_anchors": {"0": complete[0], "1": complete[1]},
            }
            specs = {r["scene_key"]: result["specs"][r["scene_key"]] for r in kept}
            ds.write_shard(out, result["unit"], kept, specs, meta)
            unit = result["unit"] + 1
            write_atomic(
                out / ds.MANIFEST,
                json.dumps({**manifest, "counts": tally.as_dict(), "units_done": unit}, indent=1).encode(),
            )
            note(
                f"unit {result['unit']} kept {len(kept)} ok {tally.successes} fail {tally.failures} "
                f"dropped {tally.dropped} over {tally.over_quota} wall {wall:.1f}s "
                f"worker {result['seconds']:.1f}s"
            )
            if bar is not None:
                bar.n = tally.successes + tally.failures
                bar.set_postfix_str(pace.postfix(tally))
                bar.refresh()
            if full():
                break
    finally:
        runner.close()
        if bar is not None:
            bar.close()
        note(f"stop {out} at unit {unit} after {time.perf_counter() - pace.t0:.0f}s, complete {full()}")
        if logfile is not None:
            logfile.close()
    return {
        "out": str(out),
        "counts": tally.as_dict(),
        "units_done": unit,
        "seconds": time.perf_counter() - pace.t0,
        "complete": full(),
    }


def committed_yields(out: Path) -> tuple[int, int, int]:
    """(units, complete failure anchors, complete success anchors) of ``out``'s committed shards.

    Shards written before the counts were recorded count their accepted anchors only.
    """
    units = fails = oks = 0
    for shard in sorted((Path(out) / ds.SHARDS).glob("shard-*.parquet")):
        meta = ds.shard_meta(shard)
        units += 1
        if "complete_anchors" in meta:
            fails += meta["complete_anchors"]["0"]
            oks += meta["complete_anchors"]["1"]
    return units, fails, oks


def _unit_task(
    scenario_path: str, task: str, gripper: bool, unit: int, closed: tuple[int, ...] = ()
) -> dict[str, Any]:
    result = collect_unit(scenario_path, task, unit, gripper, closed)
    # The code this worker loaded: a worker process starts when its dataset does, so it may run
    # a later commit than the driver, which read its version once at its own start.
    result["worker_code"] = {"code_version": code_version(), "source": source_digest()}
    return result


REDO_FIELDS = ("scene_key", "task", "point", "normal", "robot", "link", "handle", "gripper", "seed",
               "complete")  # fmt: skip
"""Fields of a record that must come out the same when its unit is collected again (the attempt)."""
OUTCOME_FIELDS = ("label", "reason", "free_label", "free_reason", "joint_delta", "direction_cosine",
                  "contact", "sim_steps")  # fmt: skip
"""Fields that must also be the same, except in a record that was a harness failure."""


def _comparable(row: dict[str, Any], name: str) -> Any:
    """A record field in one form whether it was read from a shard or made by :func:`collect_unit`."""
    value = row.get(name)
    if isinstance(value, float) and value != value:  # NaN read back for a None
        return None
    if name == "contact":
        if isinstance(value, str):
            value = json.loads(value)
        return None if value is None else json.dumps(value, sort_keys=True)
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return tuple(float(v) for v in value)
    return value


def redo_harness_failures(out: Path, scenario_path: str | Path | None = None) -> dict[str, Any]:
    """Collect again, under this code, every unit of the dataset at ``out`` with a harness failure.

    A record whose reason (or free-space reason) blames the harness (``start_missed``, ...) was
    made by code that has since been fixed (for example the second plan after a missed start pose,
    :meth:`harness.interaction.primitives.Interactor.run`). Its unit is simulated again from the
    same seed streams, and its shard is replaced only when every other record of the unit comes out
    the same (its attempt and its outcome) and no anchor changes label, so the quotas and counts
    stay as they were. Otherwise nothing is written and the unit is named. The new shard's
    ``unit_meta`` keeps the old counts and adds ``redone`` (the code, the items replaced); the
    manifest's reason counts move with the replaced records, after each shard. ``scenario_path``
    defaults to the manifest's ``scenario_file`` (relative to the working directory). Returns what
    was done per unit.
    """
    from harness.interaction.record import HARNESS_REASONS

    out = Path(out)
    manifest_path = out / ds.MANIFEST
    if not manifest_path.is_file():
        raise HarnessError(f"{out}: no {ds.MANIFEST}; not a dataset (pass the folder a collection wrote)")
    manifest = json.loads(manifest_path.read_text())
    task, gripper = manifest["task"], bool(manifest["gripper"])
    if scenario_path is None:
        scenario_path = manifest["scenario_file"]
    shards = sorted((out / ds.SHARDS).glob("shard-*.parquet"))
    done: list[dict[str, Any]] = []
    for shard in shards:
        frame = ds.read_shard(shard)
        failed = frame["reason"].isin(HARNESS_REASONS) | frame["free_reason"].isin(HARNESS_REASONS)
        if not failed.any():
            continue
        unit = int(shard.stem.split("-")[1])
        result = collect_unit(str(scenario_path), task, unit, gripper)
        fresh = {(int(r["item"]), r["pair"]): r for r in result["rows"] if not r.get("skipped")}
        rows, replaced, problems = [], [], []
        for old, was_failure in zip(frame.to_dict("records"), failed.tolist(), strict=True):
            key = (int(old["item"]), old["pair"])
            new = fresh.get(key)
            if new is None:
                problems.append(f"item {key[0]} {key[1]}: not made again")
                continue
            fields = REDO_FIELDS + (() if was_failure else OUTCOME_FIELDS)
            if old["pair"] == "anchor":
                fields += ("label",)  # the quotas count anchors by label
            changed = [f for f in fields if _comparable(old, f) != _comparable(new, f)]
            if changed:
                problems.append(f"item {key[0]} {key[1]}: {', '.join(sorted(set(changed)))} changed")
            if was_failure:
                replaced.append({"item": key[0], "pair": key[1], "was": old["reason"], "now": new["reason"],
                                 "free_was": old["free_reason"], "free_now": new["free_reason"]})  # fmt: skip
            rows.append(new)
        entry = {"unit": unit, "replaced": replaced, "problems": problems}
        done.append(entry)
        if problems:
            continue
        specs = {r["scene_key"]: result["specs"][r["scene_key"]] for r in rows}
        old_specs = dict(zip(frame["scene_key"], frame["spec"], strict=True))
        if any(old_specs[k] != v for k, v in specs.items()):
            entry["problems"].append("a scene spec changed")
            continue
        meta = {**frame.attrs.get("unit_meta", {})}
        meta["redone"] = {"worker_code": {"code_version": code_version(), "source": source_digest()},
                          "items": replaced}  # fmt: skip
        ds.write_shard(out, unit, rows, specs, meta)
        # Only reasons moved (anchors keep their labels, every record stays): count them over.
        reasons = Counter(manifest["counts"]["reasons"])
        for r in replaced:
            reasons[r["was"]] -= 1
            reasons[r["now"]] += 1
        manifest["counts"]["reasons"] = dict(sorted((k, v) for k, v in reasons.items() if v))
        write_atomic(manifest_path, json.dumps(manifest, indent=1).encode())
    return {"dataset": str(out), "units": done}
