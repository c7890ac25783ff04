"""The harness run end to end on the smoke scenario (random and RRT-CA: no checkpoints needed)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import average_precision_score, f1_score

from harness.recording import entity_paths
from tests.conftest import ROOT, SMOKE_METHODS, harness_run, smoke_variant

pytestmark = pytest.mark.sim

METHODS = SMOKE_METHODS


def _run(out, checkpoints, methods: str = METHODS, *extra: str) -> subprocess.CompletedProcess:
    """``harness run scenarios/smoke.yaml`` into ``out`` (quiet)."""
    return harness_run("scenarios/smoke.yaml", out, checkpoints, methods, *extra)


@pytest.fixture(scope="module")
def runs(smoke_runs):
    """The session's two smoke runs (tests/conftest.py): inline and on two Ray workers."""
    return smoke_runs


def test_outputs_exist(runs):
    out = runs[0]
    for name in (
        "results.json",
        "affordance.md",
        "affordance.csv",
        "affordance.tex",
        "sma.md",
        "sma.csv",
        "sma.tex",
        "predictions.parquet",
        "recording.rrd",
        "pr_curves.png",
        "sma.png",
    ):
        assert (out / name).is_file(), name


def test_same_scenario_twice_gives_identical_metrics(runs):
    """Inline and two workers: the same metrics and labels."""
    a, b = (json.loads((out / "results.json").read_text()) for out in runs)
    assert a["metrics"] == b["metrics"]
    assert a["labels"] == b["labels"]


def test_labelled_points_are_distinct(runs):
    """No cloud point is labelled twice in a scene and task, so none counts twice in F-score and AP."""
    preds = pd.read_parquet(runs[0] / "predictions.parquet")
    one = preds[preds["method"] == "random"]
    assert len(one) and not one.duplicated(["task", "scene", "point"]).any()
    results = json.loads((runs[0] / "results.json").read_text())
    for task in ("push", "pull"):
        assert results["labels"][task]["handle_shortfall"] >= 0


def test_metrics_recomputed_from_predictions(runs):
    out = runs[0]
    results = json.loads((out / "results.json").read_text())
    preds = pd.read_parquet(out / "predictions.parquet")
    for task in ("push", "pull"):
        sel = preds[(preds["method"] == "random") & (preds["task"] == task) & preds["balanced"]]
        m = results["metrics"]["random"][task]
        assert len(sel) == m["n_balanced"]
        assert np.isclose(f1_score(sel["label"], sel["score"] > 0.5, zero_division=0), m["f_score"])
        if sel["label"].sum():
            assert np.isclose(average_precision_score(sel["label"], sel["score"]), m["ap"])
        assert 0.0 <= m["sma"] <= 1.0 and m["sma_ci"][0] <= m["sma"] <= m["sma_ci"][1]
    rrt = results["metrics"]["rrt_ca"]["push"]
    assert rrt["f_score"] is None and rrt["ap"] is None and rrt["sma"] is not None


def test_missing_checkpoint_is_reported_and_others_run(runs):
    results = json.loads((runs[0] / "results.json").read_text())
    ours = results["metrics"]["ours"]["push"]
    assert ours["missing"] and ("checkpoint" in ours["missing"] or "importable" in ours["missing"])
    assert ours["sma"] is None
    assert "missing" in (runs[0] / "affordance.md").read_text()


def test_recording_has_every_method(runs):
    paths = entity_paths(runs[0] / "recording.rrd")
    assert "/world/scene/cloud" in paths
    for task in ("push", "pull"):
        for method in ("random", "rrt_ca"):
            assert any(p.startswith(f"/world/{task}/methods/{method}/") for p in paths), (task, method)
        assert any(p.startswith(f"/metrics/{task}/sma/") for p in paths)


def test_recording_replays_a_rollout_that_moved(runs):
    """A method whose rollout moved the arm is replayed on sim_time, with per-frame transforms."""
    from harness.evaluation.recording import captured_rollouts
    from harness.interaction.record import NOT_MOVED_REASONS
    from harness.recording import entity_columns

    columns = entity_columns(runs[0] / "recording.rrd")
    scenes = [json.loads(p.read_text()) for p in sorted((runs[0] / "cache" / "push").glob("scene_*.json"))]
    replayed = 0
    for method in ("random", "rrt_ca"):
        moved = [
            r for s in scenes for r in s["methods"][method]["sma"] if r["reason"] not in NOT_MOVED_REASONS
        ]
        assert bool(moved) == bool(captured_rollouts(scenes, method, 1)), method
        if not moved:
            continue
        robot = [c for p, c in columns.items() if p.startswith(f"/world/push/replay/{method}/0/robot/")]
        assert robot, method
        assert any("sim_time" in c and "Transform3D:translation" in c for c in robot), method
        replayed += 1
    assert replayed, "no method of the smoke run moved the arm in any push rollout"


def test_report_regenerates_tables_and_recording_without_a_simulator(runs):
    out = runs[0]
    before = (out / "sma.csv").read_text()
    (out / "sma.csv").unlink()
    (out / "recording.rrd").unlink()
    code = (
        "import sys; from harness.evaluation.report import regenerate; regenerate(sys.argv[1]); "
        "loaded = [m for m in sys.modules if m.split('.')[0] in ('sapien', 'mani_skill', 'torch')]; "
        "assert not loaded, loaded"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    assert (out / "sma.csv").read_text() == before
    assert any("/replay/" in p for p in entity_paths(out / "recording.rrd"))


def test_results_carry_occluder_influence(runs):
    results = json.loads((runs[0] / "results.json").read_text())
    for task in ("push", "pull"):
        inf = results["influence"][task]
        assert inf["attempts"] == results["labels"][task]["labelled"]
        assert inf["harness_failures"] == 0
        assert 0.0 <= inf["influence"] <= 1.0


def test_a_restored_checkpoint_is_recomputed(runs, tmp_path):
    """A cached method result is valid only for the checkpoint that made it; the others are reused."""
    import shutil

    out = tmp_path / "run"
    shutil.copytree(runs[0], out)
    ck = tmp_path / "ck"
    ck.mkdir()
    for task in ("push", "pull"):
        good = (ROOT / "checkpoints" / f"ours_{task}.pt").read_bytes()
        (ck / f"ours_{task}.pt").write_bytes(good[: len(good) // 3])
    random_before = json.loads((out / "cache" / "push" / "scene_0000.json").read_text())["methods"]["random"]
    proc = _run(out, ck, "random,ours", "--no-rerun")
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    assert (
        results["metrics"]["ours"]["push"]["missing"]
        and "ours_push.pt" in results["metrics"]["ours"]["push"]["missing"]
    )
    assert "Ours (push) missing" in (out / "affordance.md").read_text()
    for task in ("push", "pull"):
        shutil.copy(ROOT / "checkpoints" / f"ours_{task}.pt", ck / f"ours_{task}.pt")
    proc = _run(out, ck, "random,ours", "--no-rerun")
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    ours = results["metrics"]["ours"]["push"]
    assert ours["missing"] is None and ours["ap"] is not None and ours["n_sma"] > 0
    scene = json.loads((out / "cache" / "push" / "scene_0000.json").read_text())
    assert scene["methods"]["random"] == random_before  # not recomputed
    digest = scene["methods"]["ours"]["inputs"]["sha256"]
    assert results["checkpoints"]["ours"]["push"]["sha256"] == digest
    profile = results["checkpoints"]["ours"]["push"]["profile"]  # the shipped file's own (demo, reference)
    assert profile and f"profile {profile}" in (out / "sma.md").read_text()  # hashes stay in results.json


def test_a_run_resumes_from_its_archive_without_the_cache(runs, tmp_path):
    """A fresh checkout has the committed archive, not the cache: the run resumes and reports from it."""
    import shutil

    from harness.evaluation.archive import read_entry
    from harness.evaluation.layout import entry_path

    out = tmp_path / "checkout"
    shutil.copytree(runs[0], out, ignore=shutil.ignore_patterns("cache"))

    def archived() -> dict:
        return {p: p.read_bytes() for p in sorted((out / "archive").rglob("*")) if p.is_file()}

    before = archived()
    empty = json.loads((out / "results.json").read_text())["checkpoints"]["directory"]
    full = json.loads((runs[0] / "cache" / "push" / "scene_0001.json").read_text())
    outline = read_entry(out, "push", 1)

    def without_replays(rollouts) -> list:
        return [{k: v for k, v in r.items() if k != "replay"} for r in rollouts or []]

    for name, entry in full["methods"].items():
        kept = outline["methods"][name]
        assert kept.get("scores") == entry.get("scores") and kept["inputs"] == entry["inputs"], name
        # Scene 1 is the smoke runs' first gallery scene, so it is archived in detail (replays kept).
        assert without_replays(entry.get("sma")) == without_replays(kept.get("sma"))
    stale = out / "gallery" / "scene_0099.png"  # drawn when scene 99 was in the gallery
    stale.write_bytes((out / "gallery" / "robot_sweep.png").read_bytes())
    written = ("results.json", "index.html", "affordance.md", "sma.md", "sma.tex")
    tables = {name: (out / name).read_bytes() for name in written}
    proc = _run(out, empty, METHODS, "--no-rerun")
    assert proc.returncode == 0, proc.stderr[-3000:]
    # The same numbers under another command line (--out differs): the files keep their provenance.
    assert {name: (out / name).read_bytes() for name in written} == tables
    assert "its files keep their provenance" in proc.stdout, proc.stdout[-2000:]
    drawn = json.loads((out / "gallery" / "gallery.json").read_text())
    assert not stale.exists() and all((out / f).is_file() for f in drawn["files"])
    assert sorted(p.name for p in (out / "gallery").glob("*.png")) == sorted(
        [Path(f).name for f in drawn["files"]] + ["robot_sweep.png"]
    )
    a = json.loads((runs[0] / "results.json").read_text())
    b = json.loads((out / "results.json").read_text())
    assert b["metrics"] == a["metrics"] and b["labels"] == a["labels"] and b["influence"] == a["influence"]
    for table in ("predictions.parquet", "rollouts.parquet"):
        assert pd.read_parquet(out / table).equals(pd.read_parquet(runs[0] / table)), table
    assert not (out / "cache").exists()  # nothing was simulated: no world was built to cache
    assert archived() == before  # untouched
    # A damaged entry is refused before any work, naming itself; the other entries stay as they were.
    entry = entry_path(out, "pull", 1)
    entry.write_bytes(entry.read_bytes()[:40])
    proc = _run(out, empty, METHODS, "--no-rerun")
    assert proc.returncode != 0 and "pull/scene_0001.json.gz" in proc.stderr and "damaged" in proc.stderr
    assert entry_path(out, "push", 0).read_bytes() == before[entry_path(out, "push", 0)]


def test_recheck_simulates_scenes_again_and_finds_a_tampered_label(runs, tmp_path):
    """``harness recheck`` re-simulates scenes from nothing: an edited label DIFFERS, a score moved by
    one float32 ulp (what another CPU generation's kernels do) is identical within tolerance."""
    import shutil

    out = tmp_path / "run"
    shutil.copytree(runs[0], out)
    cache = out / "cache" / "push" / "scene_0001.json"
    scene = json.loads(cache.read_text())
    scene["labels"][0]["label"] = 1 - scene["labels"][0]["label"]
    cache.write_text(json.dumps(scene))
    cache = out / "cache" / "pull" / "scene_0001.json"
    scene = json.loads(cache.read_text())
    scores = scene["methods"]["random"]["scores"]
    scores[0] = float(np.nextafter(np.float32(scores[0]), np.float32(2.0)))
    cache.write_text(json.dumps(scene))
    proc = subprocess.run(
        [sys.executable, "-m", "harness", "recheck", str(out), "--scenes", "1"],
        cwd=ROOT, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "pull scene 1: identical within tolerance" in proc.stdout, proc.stdout
    assert "/methods/random/scores/0" in proc.stdout, proc.stdout
    assert "push scene 1: DIFFERS" in proc.stdout and "/labels/0/label" in proc.stdout, proc.stdout
    assert "both record" in proc.stdout and "docs/PROTOCOL.md section 9" in proc.stdout, proc.stdout
    assert "1 of 2 scene results identical" in proc.stdout and "0 bit for bit" in proc.stdout


def _freeze_smoke(out) -> subprocess.CompletedProcess:
    """``harness freeze scenarios/smoke.yaml --out OUT`` (quiet)."""
    args = ["freeze", "scenarios/smoke.yaml", "--out", str(out), "--quiet"]
    return subprocess.run(
        [sys.executable, "-m", "harness", *args], cwd=ROOT, capture_output=True, text=True, timeout=900
    )


@pytest.fixture(scope="module")
def frozen(tmp_path_factory):
    out = tmp_path_factory.mktemp("frozen") / "smoke"
    proc = _freeze_smoke(out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_a_frozen_set_labels_each_point_once(frozen):
    """No (scene, task, point) repeats in a frozen set: every shard holds distinct points."""
    shards = sorted(frozen.glob("*/scene_*.parquet"))
    assert len(shards) == 4
    for shard in shards:
        rows = pd.read_parquet(shard)
        assert len(rows) and not rows.duplicated(["point"]).any(), shard


def test_a_frozen_set_reproduces_the_run_that_labelled_the_same_scenes(runs, frozen, tmp_path):
    """Labels come from the set (no relabelling), and the metrics equal a plain run's."""
    manifest = json.loads((frozen / "manifest.json").read_text())
    assert manifest["scenario_digest"] and manifest["world_version"] and len(manifest["shards"]) == 4
    from harness.provenance import source_digest

    # Every shard records the sources its process loaded (this checkout's, unchanged since).
    assert manifest["shard_source_digests"] == {source_digest(): 4}
    out = tmp_path / "from_frozen"
    (tmp_path / "empty").mkdir()  # no checkpoints, as in the runs fixture: ours is missing in both
    proc = subprocess.run(
        [sys.executable, "-m", "harness", "run", str(frozen), "--methods", METHODS, "--checkpoints",
         str(tmp_path / "empty"), "--out", str(out), "--quiet", "--no-rerun"],
        cwd=ROOT, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    a = json.loads((runs[0] / "results.json").read_text())
    b = json.loads((out / "results.json").read_text())
    assert b["labels"] == a["labels"]
    for name in ("random", "rrt_ca"):
        assert b["metrics"][name] == a["metrics"][name], name
    scene = json.loads((out / "cache" / "push" / "scene_0000.json").read_text())
    assert "labels" in scene and "labels" not in scene["timings"]  # reused, not simulated again


def _harness_run(benchmark: str, out) -> subprocess.CompletedProcess:
    args = ["run", benchmark, "--methods", "random", "--out", str(out), "--quiet"]
    return subprocess.run(
        [sys.executable, "-m", "harness", *args], cwd=ROOT, capture_output=True, text=True, timeout=300
    )


def _run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "harness", *args], cwd=ROOT, capture_output=True, text=True, timeout=300
    )


def test_a_tampered_or_foreign_frozen_set_is_refused(frozen, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(frozen, bad)
    shard = bad / "push" / "scene_0001.parquet"
    shard.write_bytes(shard.read_bytes() + b"\0")
    proc = _harness_run(str(bad), tmp_path / "o")
    assert proc.returncode == 2 and "scene_0001.parquet" in proc.stderr and "checksum" in proc.stderr, (
        proc.stderr
    )
    checked = _run_cli("validate", str(frozen), str(bad))
    assert checked.returncode == 2 and "4 shards verified" in checked.stdout, checked.stdout
    assert "scene_0001.parquet" in checked.stderr and "checksum" in checked.stderr, checked.stderr
    shown = _run_cli("scene", str(frozen), "--index", "1", "--save", str(tmp_path / "shown"))
    assert shown.returncode == 0, shown.stderr[-2000:]
    from harness.evaluation.frozen import read_shard

    assert (
        json.loads((tmp_path / "shown" / "scene.json").read_text())
        == read_shard(frozen / "push" / "scene_0001.parquet")["spec"]
    )
    outside = _run_cli("scene", str(frozen), "--index", "2")
    assert outside.returncode == 2 and "valid --index 0..1" in outside.stderr, outside.stderr
    tried = _run_cli("interact", str(frozen), "--index", "1", "--task", "push", "--n", "1", "--json")
    assert tried.returncode == 0, tried.stderr[-2000:]
    row = json.loads(tried.stdout.strip().splitlines()[-1])
    assert row["label"] in (0, 1) and row["reason"] and row["robot"] is not None
    other = tmp_path / "other"
    shutil.copytree(frozen, other)
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["world_version"] = -1
    (other / "manifest.json").write_text(json.dumps(manifest))
    proc = _harness_run(str(other), tmp_path / "p")
    assert proc.returncode == 2 and "manifest.json" in proc.stderr and "world version -1" in proc.stderr, (
        proc.stderr
    )


def test_freeze_resumes_and_relabels_only_what_is_missing(frozen, tmp_path):
    """A second freeze keeps finished shards; a lost shard is labelled again, byte for byte."""
    import shutil

    again = tmp_path / "again"
    shutil.copytree(frozen, again)
    manifest = json.loads((again / "manifest.json").read_text())
    (again / "manifest.json").unlink()
    lost = again / "pull" / "scene_0000.parquet"
    lost.unlink()
    stamps = {p: p.stat().st_mtime_ns for p in again.rglob("*.parquet")}
    proc = _freeze_smoke(again)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert all(p.stat().st_mtime_ns == t for p, t in stamps.items())  # finished shards untouched
    resumed = json.loads((again / "manifest.json").read_text())
    assert resumed["shards"] == manifest["shards"]  # the relabelled shard has the same checksum


def test_a_frozen_set_grows_but_never_changes_or_shrinks(frozen, tmp_path):
    """More scenes (under another name) keep every shard; another seed or fewer scenes are refused."""
    import shutil

    grown = tmp_path / "grown"
    shutil.copytree(frozen, grown)
    stamps = {p: p.stat().st_mtime_ns for p in grown.rglob("*.parquet")}
    before = json.loads((grown / "manifest.json").read_text())
    bigger = smoke_variant(tmp_path, "bigger", "name: smoke_3\nscenes: 3\n")
    proc = _run_cli("freeze", str(bigger), "--out", str(grown), "--quiet")
    assert proc.returncode == 0, proc.stderr[-3000:]
    after = json.loads((grown / "manifest.json").read_text())
    assert all(p.stat().st_mtime_ns == t for p, t in stamps.items())  # the frozen scenes are kept
    assert len(after["shards"]) == 6 and {k: after["shards"][k] for k in before["shards"]} == before["shards"]
    assert after["grown_from"] == [
        {"scenario_file": before["scenario_file"], "digest": before["scenario_digest"], "scenes": 2}
    ]
    assert json.loads(read_shard_spec(grown / "pull" / "scene_0002.parquet"))["scenario"] == "smoke_3"
    assert all(c["free_space_scenes"] == c["scenes"] - c["failed_scenes"] for c in after["counts"].values())
    # Grown with free-space labels for the first 2 scenes only: scene 2 has the same labels with the
    # occluders (label, reason, point, robot) and no free-space label; the manifest counts it.
    lean = tmp_path / "lean"
    shutil.copytree(frozen, lean)
    proc = _run_cli("freeze", str(bigger), "--out", str(lean), "--quiet", "--free-space-scenes", "2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    counts = json.loads((lean / "manifest.json").read_text())["counts"]
    for task in ("push", "pull"):
        full = pd.read_parquet(grown / task / "scene_0002.parquet")
        part = pd.read_parquet(lean / task / "scene_0002.parquet")
        assert "free_label" in full and "free_label" not in part and "free_reason" not in part
        assert part.equals(full[part.columns])
        assert counts[task]["free_space_scenes"] == after["counts"][task]["free_space_scenes"] - 1
    other = smoke_variant(tmp_path, "other", "seed: 8\nscenes: 3\n")
    smaller = smoke_variant(tmp_path, "smaller", "scenes: 1\n")
    for path, why in ((other, "another scenario"), (smaller, "only grows")):
        proc = _run_cli("freeze", str(path), "--out", str(grown), "--quiet")
        assert proc.returncode == 2 and why in proc.stderr and "manifest.json" in proc.stderr, proc.stderr


def read_shard_spec(path) -> str:
    """The spec a shard holds, as JSON."""
    from harness.evaluation.frozen import read_shard

    return json.dumps(read_shard(path)["spec"])


@pytest.fixture(scope="module")
def frozen_run(frozen, tmp_path_factory):
    """The shipped Ours run on the frozen smoke set (for the passes that score its points again)."""
    out = tmp_path_factory.mktemp("frozen_run") / "run"
    proc = _run_cli("run", str(frozen), "--methods", "ours", "--out", str(out), "--quiet", "--no-rerun")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_noise_scores_the_labelled_points_as_a_run_does_and_resumes(frozen, frozen_run, tmp_path):
    """harness noise: the shipped Ours' scores and AP of a frozen set equal `harness run`'s; cached scores are
    reused on a second call; a checkpoint of another task is refused."""
    run_out, noise_out = frozen_run, tmp_path / "noise"
    args = ("noise", str(ROOT / "checkpoints" / "ours_push.pt"), "--task", "push", "--sets", str(frozen))
    proc = _run_cli(*args, "--out", str(noise_out), "--quiet")
    assert proc.returncode == 0, proc.stderr[-3000:]
    for index in range(2):
        scene = json.loads((run_out / "cache" / "push" / f"scene_{index:04d}.json").read_text())
        where = noise_out / "cache" / "scores" / "ours_push.last" / f"{frozen.name}-push"
        cached = where / f"{index:04d}.json"
        assert json.loads(cached.read_text())["scores"] == scene["methods"]["ours"]["scores"]
    runs = pd.read_csv(noise_out / "runs.csv")
    assert list(runs["weights"]) == ["last"]  # the shipped checkpoint predates the averages
    results = json.loads((run_out / "results.json").read_text())
    assert runs["ap"][0] == pytest.approx(results["metrics"]["ours"]["push"]["ap"], abs=1e-6)
    assert runs["f"][0] == pytest.approx(results["metrics"]["ours"]["push"]["f_score"], abs=1e-6)
    assert "| ours | push | last |" in (noise_out / "noise.md").read_text()
    stamp = cached.stat().st_mtime_ns
    proc = _run_cli(*args, "--out", str(noise_out), "--quiet")
    assert proc.returncode == 0 and cached.stat().st_mtime_ns == stamp  # resumed from the cache
    proc = _run_cli("noise", str(ROOT / "checkpoints" / "ours_pull.pt"), "--task", "push", "--sets",
                    str(frozen), "--out", str(noise_out))  # fmt: skip
    assert proc.returncode != 0 and "a pull checkpoint" in proc.stderr


def test_reliance_measures_each_learned_method_into_the_run_and_its_page(frozen_run):
    """harness reliance: Ours' scores move when its field feature is made uniform (W2A's lack of a context
    is tests/methods' part); the numbers reach reliance.json, results.json and the page, and a second
    call reads its cache."""
    proc = _run_cli("reliance", str(frozen_run), "--quiet")
    assert proc.returncode == 0, proc.stderr[-3000:]
    found = json.loads((frozen_run / "reliance.json").read_text())
    assert found["scenes"]["push"]["scored"] == found["scenes"]["push"]["of"] == 2
    for task in ("push", "pull"):
        ours = found["methods"]["ours"][task]
        assert ours["context"] == "occlusion-field feature" and ours["mean_abs_logit"] > 0
        assert ours["points"] > 0 and 0 <= ours["ap_uniform"] <= 1
    results = json.loads((frozen_run / "results.json").read_text())
    assert results["reliance"]["methods"] == found["methods"]
    # the diagnostic's first pass is the run's own scoring: its AP is the run's
    assert found["methods"]["ours"]["push"]["ap"] == pytest.approx(results["metrics"]["ours"]["push"]["ap"])
    page = (frozen_run / "index.html").read_text()
    assert "Environment reliance" in page and "occlusion-field feature" in page
    cached = sorted((frozen_run / "cache" / "reliance" / "ours-push").glob("*.json"))
    stamps = [p.stat().st_mtime_ns for p in cached]
    proc = _run_cli("reliance", str(frozen_run), "--quiet")
    assert proc.returncode == 0 and [p.stat().st_mtime_ns for p in cached] == stamps
