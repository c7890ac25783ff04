"""Outside mesh folders: pieces as the file gives them, time limits, and `assets prepare` resuming."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

from harness.assets import occluders
from harness.assets.occluders import ShapeUnusable, load_mesh_shape
from tests.assets.test_occluders import _l_shape
from tests.conftest import ROOT, smoke_variant


def _vhacd_like_urdf(folder: Path) -> Path:
    """A one-link URDF whose collision mesh is three disjoint boxes (as V-HACD writes them) + a box."""
    folder.mkdir(parents=True, exist_ok=True)
    boxes = []
    for k in range(3):
        b = trimesh.creation.box(extents=(0.2, 0.2, 0.1))
        b.apply_translation((0.3 * k, 0.0, 0.05))
        boxes.append(b)
    trimesh.util.concatenate(boxes).export(folder / "blob.obj")
    urdf = folder / "blob.urdf"
    urdf.write_text(
        """<robot name="blob"><link name="l">
  <visual><geometry><mesh filename="blob.obj" scale="2 2 2"/></geometry></visual>
  <collision><geometry><mesh filename="blob.obj" scale="2 2 2"/></geometry></collision>
  <collision><origin xyz="0 0.5 0.05"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
</link></robot>"""
    )
    return urdf


def test_a_urdf_with_convex_collision_pieces_is_not_decomposed(tmp_path, monkeypatch):
    urdf = _vhacd_like_urdf(tmp_path / "objs" / "blob")
    calls = []
    monkeypatch.setattr(occluders, "_decompose", lambda mesh, limit: calls.append(1))
    stats: dict = {}
    shape = load_mesh_shape(urdf, "objs", 0, cache_dir=tmp_path / "cache", stats=stats)
    assert calls == [] and stats["decomposed"] == stats["cached"] == 0 and stats["kept"] == 4
    assert len(shape.parts) == 4
    assert shape.origins[:3] == [f"collision mesh blob.obj part {k}/3 (convex, as given)" for k in (1, 2, 3)]
    assert shape.origins[3] == "collision box (convex, as given)"
    assert not list((tmp_path / "cache").glob("*.npz"))
    # Scale and origins are respected: the three boxes span 2 x (0.6 + 0.2) = 1.6 m along x, the
    # extra box sits 0.5 m off in y; the normalised shape keeps those proportions.
    lo, hi = shape.bounds()
    extent = hi - lo
    assert extent[0] / extent[1] == pytest.approx(1.6 / (0.2 + 0.5 + 0.05), rel=1e-6)


def test_a_decomposition_past_its_time_limit_is_cached_as_failed_and_skipped(tmp_path, monkeypatch):
    root = tmp_path / "meshes"
    (root / "bad").mkdir(parents=True)
    (root / "good").mkdir()
    _l_shape().export(root / "bad" / "slow.stl")
    trimesh.creation.box(extents=(0.3, 0.3, 0.4)).export(root / "good" / "crate.obj")
    monkeypatch.setenv("ENVAWARE_CACHE", str(tmp_path / "cache"))
    with pytest.raises(ShapeUnusable, match=r"slow\.stl.*limit"):
        load_mesh_shape(root / "bad" / "slow.stl", "bad", 0, timeout=0.05)
    assert len(list((tmp_path / "cache" / "coacd").glob("*.failed.json"))) == 1
    # The failure is remembered: no second attempt waits on CoACD.
    monkeypatch.setattr(occluders, "_decompose", lambda mesh, limit: pytest.fail("decomposed again"))
    with pytest.raises(ShapeUnusable, match="failed before"):
        load_mesh_shape(root / "bad" / "slow.stl", "bad", 0)
    # A scene over the folder skips it, with the reason, and never crashes.
    from harness.scenario import load_scenario
    from harness.world.sampling import DraftDiscarded, draft_scene

    scenario = load_scenario(
        # exact_count off: the scene keeps the usable occluders and records the skipped shape (with
        # exact counts, the draft that drew it would be redrawn instead).
        smoke_variant(
            tmp_path,
            "s",
            f"occluders:\n  count: [1, 2]\n  exact_count: false\n  source: {{directory: {root}}}\n",
        )
    )
    seen_unusable = False
    for draft in range(10):
        try:
            spec = draft_scene(scenario, 0, draft)
        except DraftDiscarded:
            continue
        assert all(o.category == "good" for o in spec.occluders)
        seen_unusable |= any(d.get("reason") == "shape_unusable" for d in spec.discarded)
    assert seen_unusable


def _prepare(folder: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "harness", "assets", "prepare", str(folder), *extra]


@pytest.mark.sim
def test_assets_prepare_shows_progress_and_resumes_after_a_kill(tmp_path):
    folder = tmp_path / "angles"
    folder.mkdir()
    rng = np.random.default_rng(1)
    for k in range(6):
        mesh = _l_shape()
        mesh.apply_scale(rng.uniform(0.5, 1.5, 3))
        mesh.export(folder / f"a{k}.stl")
    trimesh.creation.box(extents=(1, 1, 1)).export(folder / "cube.obj")
    env = {**os.environ, "ENVAWARE_CACHE": str(tmp_path / "cache")}
    cache = tmp_path / "cache" / "coacd"
    proc = subprocess.Popen(
        _prepare(folder), cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    deadline = time.time() + 300
    while time.time() < deadline and len(list(cache.glob("*.npz"))) < 1:
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    first = len(list(cache.glob("*.npz")))
    assert 1 <= first < 6, "killed after the first decomposition, before the last"
    out = subprocess.run(_prepare(folder, "--json"), cwd=ROOT, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "shape/s" in out.stderr or "s/shape" in out.stderr, "the progress bar shows the rate"
    summary = json.loads(out.stdout)
    c = summary["counts"]
    assert summary["shapes"] == 7 and c["failed"] == 0 and c["convex"] == 1
    assert c["cached"] >= first and c["cached"] + c["decomposed"] == 6
    assert len(list(cache.glob("*.npz"))) == 6  # each shape decomposed once over both runs
    counts = subprocess.run(
        [sys.executable, "-m", "harness", "assets", "--json", "--folder", str(folder)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    assert counts.returncode == 0, counts.stderr[-2000:]
    (f,) = json.loads(counts.stdout)["folders"]
    assert f["shapes"] == 7 and f["decomposition"] == {"ready": 7, "pending": 0, "failed": 0}
