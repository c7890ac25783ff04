"""The scenario language: shipped scenarios validate, every bad input gets a precise error."""

from __future__ import annotations

import subprocess
import sys

import pytest

from harness.errors import ScenarioError
from harness.scenario import OccluderConfig, load_scenario
from tests.conftest import ROOT, SCENARIOS, smoke_variant


@pytest.mark.parametrize("name", ["train", "train_multi", "test", "novel", "smoke", "base"])
def test_shipped_scenarios_validate(name):
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    assert scenario.name == name
    assert scenario.description


def test_include_inherits_and_overrides():
    novel = load_scenario(SCENARIOS / "novel.yaml")
    assert novel.camera.width == 448 and novel.camera.points == 10000  # from base.yaml
    assert novel.occluders.count_range() == (1, 5)
    assert novel.occluders.category_list() == ["dispenser", "jar", "kettle", "folding_chair"]
    assert novel.target.split == "test"
    smoke = load_scenario(SCENARIOS / "smoke.yaml")
    assert smoke.camera.fov_deg == 35 and smoke.camera.width == 256


def test_defaults_follow_spec(write_yaml):
    s = load_scenario(write_yaml("a.yaml", "name: a\n"))
    assert s.occluders.band == (1.01, 1.1)
    assert s.occluders.scale_range("chair") == (0.50, 0.58)
    assert s.occluders.scale_range("bowl") == (0.35, 0.35)
    assert s.robot.x_range == (2.3, 2.6) and s.robot.y_range == (-0.75, 0.75)
    assert (s.camera.width, s.camera.fov_deg, s.camera.near, s.camera.far) == (448, 35, 0.1, 100)
    assert s.tasks() == ("push", "pull")
    assert len(s.method_names()) == 9


def _error(write_yaml, text: str, name: str = "bad.yaml") -> str:
    path = write_yaml(name, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message
    return message


def test_unknown_key_did_you_mean(write_yaml):
    msg = _error(write_yaml, "name: a\noccluder:\n  count: 2\n")
    assert "unknown key 'occluder'" in msg and "did you mean 'occluders'" in msg
    msg = _error(write_yaml, "name: a\noccluders:\n  cuont: 2\n")
    assert "occluders" in msg and "did you mean 'count'" in msg


def test_unknown_category_did_you_mean(write_yaml):
    msg = _error(write_yaml, "name: a\noccluders:\n  split: novel\n  categories: [jar, kettel]\n")
    assert "occluders" in msg and "categories[1]" in msg and "did you mean 'kettle'" in msg
    msg = _error(write_yaml, "name: a\ntarget:\n  categories: [cabinett]\n")
    assert "target.categories" in msg and "did you mean 'cabinet'" in msg


def test_category_split_mismatch(write_yaml):
    msg = _error(write_yaml, "name: a\noccluders:\n  split: novel\n  categories: [bowl]\n")
    assert "'bowl' has no 'novel' split" in msg


@pytest.mark.parametrize("count", ["[3, 1]", "[-1, 2]", "-2", "[1, 2, 3]"])
def test_bad_count_range(write_yaml, count):
    msg = _error(write_yaml, f"name: a\noccluders:\n  count: {count}\n")
    assert "occluders.count" in msg


def test_missing_mesh_directory(write_yaml, tmp_path):
    msg = _error(write_yaml, "name: a\noccluders:\n  source:\n    directory: no_such_dir\n")
    assert "no_such_dir" in msg and "does not exist" in msg and "occluders.source" in msg


def test_mesh_directory_relative_to_including_file(write_yaml, tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "box.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    write_yaml("parent.yaml", "name: p\noccluders:\n  source:\n    directory: meshes\n")
    sub = tmp_path / "sub"
    sub.mkdir()
    child = sub / "child.yaml"
    child.write_text("include: ../parent.yaml\nname: c\n")
    s = load_scenario(child)
    assert s.occluders.source.directory == (tmp_path / "meshes").resolve()


def test_include_cycle(write_yaml):
    write_yaml("a.yaml", "include: b.yaml\nname: a\n")
    path = write_yaml("b.yaml", "include: a.yaml\nname: b\n")
    with pytest.raises(ScenarioError, match="cycle"):
        load_scenario(path)


def test_missing_include(write_yaml):
    msg = _error(write_yaml, "include: nowhere.yaml\nname: a\n")
    assert "nowhere.yaml" in msg and "not found" in msg


def test_a_directory_that_is_no_frozen_set_is_named_with_the_fix(tmp_path):
    """A set whose freeze has not finished has shards but no manifest: the error says how to finish it."""
    (tmp_path / "push").mkdir()
    (tmp_path / "push" / "scene_0000.parquet").write_bytes(b"")
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path)
    msg = str(info.value)
    assert str(tmp_path) in msg and "not a scenario file" in msg and "manifest.json" in msg
    assert "harness freeze SCENARIO --out DIR" in msg


def test_yaml_syntax_error_has_line(write_yaml):
    msg = _error(write_yaml, "name: a\noccluders:\n  count: [1, 2\nseed: 3\n")
    assert "YAML syntax error" in msg
    assert ":4:" in msg or ":3:" in msg


def test_bad_literal_and_method(write_yaml):
    msg = _error(write_yaml, "name: a\ntask: psuh\n")
    assert "task" in msg and "did you mean 'push'" in msg
    msg = _error(write_yaml, "name: a\nmethods: [ours, o2oo]\n")
    assert "methods" in msg and "did you mean 'o2o'" in msg


def test_methods_learned_lists_the_built_in_methods_that_need_a_checkpoint(write_yaml):
    from harness.scenario import load_scenario

    names = load_scenario(write_yaml("l.yaml", "name: a\nmethods: learned\n")).method_names()
    assert "ours" in names and "w2a" in names and "random" not in names and "rrt_ca" not in names


def test_camera_near_far(write_yaml):
    msg = _error(write_yaml, "name: a\ncamera:\n  near: 5\n  far: 1\n")
    assert "camera" in msg and "near" in msg


def test_cli_validate_exit_codes(write_yaml):
    ok = subprocess.run(
        [sys.executable, "-m", "harness", "validate", *sorted(str(p) for p in SCENARIOS.glob("*.yaml"))],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.count(": ok (") == len(list(SCENARIOS.glob("*.yaml")))
    bad = write_yaml("bad.yaml", "name: a\noccluders:\n  categories: [kettel]\n  split: novel\n")
    out = subprocess.run(
        [sys.executable, "-m", "harness", "validate", str(bad)], capture_output=True, text=True, cwd=ROOT
    )
    assert out.returncode == 2
    assert "kettle" in out.stderr and str(bad) in out.stderr


def test_base_departs_from_the_released_world_as_documented():
    # The model's defaults are the released code's; base.yaml holds our departures (docs/PROTOCOL.md).
    base = load_scenario(SCENARIOS / "base.yaml")
    assert base.occluders.band == (1.05, 1.5) and base.occluders.size == "reach"
    assert base.occluders.reach == (0.9, 1.3) and base.occluders.exact_count
    assert base.occluders.scale_range("chair") == (0.95, 1.35)
    assert base.robot.standoff == (0.2, 0.4) and base.version == 3
    released = OccluderConfig()
    assert released.band == (1.01, 1.1) and released.size == "scale" and not released.exact_count


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("target:\n  scale: [0, 1]\n", "above 0"),
        ("robot:\n  standoff: [0.4, 0.2]\n", "min > max"),
        ("occluders:\n  height: [2, 1]\n", "min > max"),
        ("occluders:\n  pick: shapes\n", "pick"),
    ],
)
def test_world_knobs_are_checked(write_yaml, text, fragment):
    with pytest.raises(ScenarioError, match=fragment):
        load_scenario(write_yaml("bad.yaml", "name: bad\n" + text))


def test_the_digest_of_the_committed_run_is_stable():
    """New scenario fields left at their defaults keep old digests (caches, frozen sets)."""
    import json

    recorded = json.loads((ROOT / "results" / "novel" / "results.json").read_text())["scenario"]["digest"]
    assert load_scenario(SCENARIOS / "novel.yaml").digest() == recorded


def test_target_folders_are_checked_and_resolved(tmp_path, monkeypatch):
    import numpy as np

    from harness.assets import library
    from harness.assets.targets import target_folder
    from harness.world.sampling import draft_scene

    with pytest.raises(ScenarioError, match=r"target\.folders.*nowhere.*does not exist"):
        load_scenario(smoke_variant(tmp_path, "a", "target:\n  folders: [nowhere]\n"))
    monkeypatch.setenv("ENVAWARE_CACHE", str(tmp_path / "cache"))
    folder = target_folder("cabinet", 0)  # a PartNet-Mobility-style folder, as an outside one would be
    path = smoke_variant(tmp_path, "b", f"target:\n  folders: [{folder}]\n  scale: 0.5\n")
    scenario = load_scenario(path)
    assert scenario.target.folders == [folder.resolve()]
    assert load_scenario(SCENARIOS / "smoke.yaml").digest() != scenario.digest()
    from harness.world.sampling import DraftDiscarded

    for draft in range(20):
        try:
            spec = draft_scene(scenario, 0, draft)
            break
        except DraftDiscarded:
            continue
    assert spec.target.folder == str(folder.resolve()) and spec.target.scale == 0.5
    full = library.target_model("", -1, str(folder))
    half = library.target_model("", -1, str(folder), 0.5)
    np.testing.assert_allclose(half.bounds, full.bounds * 0.5, atol=1e-6)
    assert full.base_height == pytest.approx(0.0, abs=1e-9)  # ours stands on the ground already
    assert full.bounds[0][2] == pytest.approx(0.0, abs=1e-9)


def test_scene_digest_ignores_the_number_of_scenes_and_the_name_only():
    """A scenario grown to more scenes keeps its cached scenes; any other change drops them."""
    from harness.evaluation.run import scene_inputs

    novel = load_scenario(SCENARIOS / "novel.yaml")
    grown = novel.model_copy(update={"scenes": 250, "name": "novel_250"})
    assert grown.digest() != novel.digest()
    assert grown.scene_digest() == novel.scene_digest() and scene_inputs(grown) == scene_inputs(novel)
    assert novel.model_copy(update={"seed": novel.seed + 1}).scene_digest() != novel.scene_digest()


def test_source_digest_follows_the_code_not_the_commit(tmp_path, monkeypatch):
    from harness import provenance

    assert provenance.source_digest() == provenance.source_digest.__wrapped__()
    for package in provenance.SOURCES:
        (tmp_path / package).mkdir()
        (tmp_path / package / "a.py").write_text("x = 1\n")
    (tmp_path / "pyproject.toml").write_text("[project]\n")
    monkeypatch.setattr(provenance, "ROOT", tmp_path)
    before = provenance.source_digest.__wrapped__()
    (tmp_path / "results.md").write_text("a result, not code")
    assert provenance.source_digest.__wrapped__() == before
    scene_before = provenance.scene_code_digest.__wrapped__()
    (tmp_path / "harness" / "evaluation").mkdir()
    (tmp_path / "harness" / "evaluation" / "report.py").write_text("TABLE = 1\n")
    assert provenance.scene_code_digest.__wrapped__() == scene_before  # a table's code: scenes stand
    assert provenance.source_digest.__wrapped__() != before
    before = provenance.source_digest.__wrapped__()
    (tmp_path / "methods" / "a.py").write_text("x = 2\n")
    assert provenance.source_digest.__wrapped__() != before
    assert provenance.scene_code_digest.__wrapped__() != scene_before
