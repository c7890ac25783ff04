"""The run archive: what an entry keeps, which scenes keep their detail, same result same bytes."""

from __future__ import annotations

import gzip
import json

import pytest

from harness.errors import HarnessError
from harness.evaluation.archive import Archiver, compact, encode, read_entry, scene_result
from harness.evaluation.layout import archived_cloud, cloud_path, entry_path, scene_cache
from harness.evaluation.recording import captured_rollouts


def _scene(index: int, replays: dict[str, list[bool]]) -> dict:
    """A cached scene result whose methods' rollouts carry a replay where ``replays`` says so."""
    methods = {}
    for name, flags in replays.items():
        sma = []
        for k, flag in enumerate(flags):
            rollout = {"point": k, "label": k % 2, "reason": "success" if k % 2 else "no_motion", "steps": 9}
            if flag:
                rollout["replay"] = {"frames": [[0.0, 1.0]], "contact": None}
            sma.append(rollout)
        methods[name] = {
            "missing": None,
            "inputs": {"sha256": name},
            "scores": [0.5],
            "dense": [0.1, 0.2],
            "sma": sma,
        }
    return {
        "scene": index,
        "task": "push",
        "failed": None,
        "inputs": {"code": "x"},
        "labels": [],
        "methods": methods,
    }


def test_compact_drops_only_what_the_recording_draws():
    scene = _scene(3, {"a": [True, False], "b": [False]})
    kept = compact(scene, detailed=False)
    assert kept["labels"] == scene["labels"] and kept["inputs"] == scene["inputs"]
    for name, entry in scene["methods"].items():
        outline = kept["methods"][name]
        assert "dense" not in outline and outline["scores"] == entry["scores"]
        assert outline["sma"] == [{k: v for k, v in r.items() if k != "replay"} for r in entry["sma"]]
    assert "replay" in scene["methods"]["a"]["sma"][0]  # the cached result itself is not changed
    assert compact(scene, detailed=True) == scene


def test_encode_is_deterministic_and_round_trips():
    scene = _scene(0, {"a": [True]})
    assert encode(scene) == encode(json.loads(json.dumps(scene)))
    assert json.loads(gzip.decompress(encode(scene))) == scene


def test_detailed_scenes_are_those_the_recording_replays(tmp_path):
    """A scene keeps its detail exactly when it holds one of a method's first ``replays`` captures."""
    scenes = [
        _scene(0, {"a": [True, True], "b": [False]}),
        _scene(1, {"a": [True], "b": [False]}),
        _scene(2, {"a": [False], "b": [True, True]}),
        _scene(3, {"a": [False], "b": [True]}),
    ]
    for replays in (1, 2, 3):
        out = tmp_path / f"r{replays}"
        archiver = Archiver(out, ("a", "b"), replays)
        detailed = {s["scene"] for s in scenes if archiver.add("push", s)}
        shown = {s["scene"] for name in ("a", "b") for s, _ in captured_rollouts(scenes, name, replays)}
        assert detailed == shown, replays
        # Read back, the archive shows the recording the same rollouts.
        back = [read_entry(out, "push", k) for k in range(4)]
        for name in ("a", "b"):
            assert [(s["scene"], k) for s, k in captured_rollouts(back, name, replays)] == [
                (s["scene"], k) for s, k in captured_rollouts(scenes, name, replays)
            ]


def test_detailed_scene_archives_its_cloud_and_the_cache_comes_first(tmp_path):
    cloud_path(tmp_path, 0).parent.mkdir(parents=True)
    cloud_path(tmp_path, 0).write_bytes(b"cloud")
    Archiver(tmp_path, ("a",), 1).add("push", _scene(0, {"a": [True]}))
    assert archived_cloud(tmp_path, 0).read_bytes() == b"cloud"
    assert "dense" in read_entry(tmp_path, "push", 0)["methods"]["a"]
    scene_cache(tmp_path, "push", 0).parent.mkdir(parents=True)
    scene_cache(tmp_path, "push", 0).write_text(json.dumps({"scene": 0, "from": "cache"}))
    assert scene_result(tmp_path, "push", 0)["from"] == "cache"
    assert scene_result(tmp_path, "push", 1) is None


def test_a_worker_failure_is_not_archived(tmp_path):
    failed = {"scene": 0, "task": "push", "methods": {}, "failed": "worker failed 3 times: boom"}
    assert not Archiver(tmp_path, ("a",), 1).add("push", failed)
    assert not entry_path(tmp_path, "push", 0).exists()


def test_a_damaged_or_misplaced_entry_names_itself(tmp_path):
    path = entry_path(tmp_path, "push", 0)
    path.parent.mkdir(parents=True)
    path.write_bytes(encode(_scene(0, {"a": [False]}))[:30])
    with pytest.raises(HarnessError, match=r"push/scene_0000.json.gz: damaged archive entry"):
        read_entry(tmp_path, "push", 0)
    path.write_bytes(encode(_scene(5, {"a": [False]})))
    with pytest.raises(HarnessError, match=r"holds scene 5 of push, not scene 0 of push"):
        read_entry(tmp_path, "push", 0)
