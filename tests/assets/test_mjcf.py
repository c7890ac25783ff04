"""MJCF targets (harness.assets.mjcf): reading, conversion to a target folder, handles, errors, report."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from harness.assets import mjcf
from harness.assets.loaders import TargetFolderError, load_target_folder

# A cabinet whose front faces +y in the file: a body of boards, a door on a hinge (degrees, opening
# into negative angles, with a handle named in the file), a drawer on a slide (its handle unnamed),
# a visual-only geom, collision geoms of a class that collides through conaffinity only (as the
# Franka Kitchen's do), and a texture whose file is missing.
CABINET = """\
<mujoco model="test_cabinet">
  <asset>
    <texture name="wood" type="2d" file="missing_wood.png"/>
    <material name="m_wood" texture="wood"/>
  </asset>
  <default>
    <default class="cab">
      <joint damping="1" limited="true"/>
      <geom contype="0" conaffinity="0" group="1" type="box"/>
      <default class="col">
        <geom contype="0" conaffinity="1" group="4"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="carcass" childclass="cab" pos="1 2 0.5">
      <geom material="m_wood" size="0.3 0.25 0.4"/>
      <geom class="col" pos="0 0 -0.38" size="0.3 0.25 0.02"/>
      <geom class="col" pos="0 0 0.38" size="0.3 0.25 0.02"/>
      <geom class="col" pos="-0.28 0 0" size="0.02 0.25 0.36"/>
      <geom class="col" pos="0.28 0 0" size="0.02 0.25 0.36"/>
      <geom class="col" pos="0 -0.23 0" size="0.26 0.02 0.36"/>
      <geom class="col" pos="0 0 0.05" size="0.26 0.23 0.01"/>
      <body name="door" pos="0.27 0.25 0.2">
        <joint name="door_hinge" type="hinge" axis="0 0 1" range="-90 0"/>
        <geom class="col" pos="-0.27 0.01 0" size="0.27 0.01 0.14"/>
        <geom class="col" name="door_handle" pos="-0.48 0.05 0" size="0.01 0.03 0.06"/>
      </body>
      <body name="drawer" pos="0 0.25 -0.17">
        <joint name="drawer_slide" type="slide" axis="0 1 0" range="0 0.3"/>
        <geom class="col" pos="0 0.01 0" size="0.26 0.01 0.17"/>
        <geom class="col" pos="0 -0.2 -0.15" size="0.25 0.2 0.01"/>
        <geom class="col" type="capsule" fromto="-0.08 0.06 0 0.08 0.06 0" size="0.012"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _write(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ENVAWARE_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_rotations_follow_mujoco():
    """euler (intrinsic lower case, extrinsic upper case), axisangle, quat, xyaxes and zaxis agree."""
    z90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    deg, rad = {}, {"angle": "radian"}
    for attrs, compiler in (
        ({"euler": "0 0 90"}, deg),
        ({"euler": f"0 0 {math.pi / 2}"}, rad),
        ({"axisangle": "0 0 1 90"}, deg),
        ({"quat": f"{math.cos(math.pi / 4)} 0 0 {math.sin(math.pi / 4)}"}, deg),
        ({"xyaxes": "0 1 0 -1 0 0"}, deg),
    ):
        np.testing.assert_allclose(mjcf._rotation(attrs, compiler, "t"), z90, atol=1e-9)
    rx = mjcf._rotation({"axisangle": "1 0 0 90"}, deg, "t")
    ry = mjcf._rotation({"axisangle": "0 1 0 90"}, deg, "t")
    np.testing.assert_allclose(mjcf._rotation({"euler": "90 90 0"}, deg, "t"), rx @ ry, atol=1e-9)
    np.testing.assert_allclose(
        mjcf._rotation({"euler": "90 90 0"}, {"eulerseq": "XYZ"}, "t"), ry @ rx, atol=1e-9
    )
    z = mjcf._rotation({"zaxis": "1 0 0"}, deg, "t")
    np.testing.assert_allclose(z @ [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], atol=1e-9)


def test_hinge_and_slide_become_a_target_folder(tmp_path, cache):
    path = _write(tmp_path / "src", "cabinet.xml", CABINET)
    assert mjcf.is_mjcf(path) and mjcf.mjcf_of(tmp_path / "src") == path
    model = load_target_folder(path)  # through the converted folder in the cache
    assert cache in model.folder.parents
    meta = json.loads((model.folder / "meta.json").read_text())
    assert meta["format"] == "mjcf" and meta["front"] == "+y" and meta["front_rule"] == "geometry"
    assert any("missing_wood.png" in n for n in meta["notes"])  # noted, never an error
    kinds = {v["mjcf_body"]: v for v in meta["links"].values()}
    door, drawer = kinds["door"], kinds["drawer"]
    assert door["joint_type"] == "revolute" and door["range"] == pytest.approx([0.0, math.pi / 2], abs=1e-6)
    assert door["range_flipped"] and door["kind"] == "door"
    assert drawer["joint_type"] == "prismatic" and drawer["range"] == pytest.approx([0.0, 0.3])
    assert drawer["kind"] == "drawer"
    assert door["handle_rule"] == "named in the file" and len(door["handle_objs"]) == 1
    assert drawer["handle_rule"] == "geometry" and len(drawer["handle_objs"]) == 1
    # 6 collision boards in the body (the visual-only box is not one), 2 + 3 pieces in the parts.
    assert [len(model.links[n].parts) for n in sorted(model.links)] == [6, 2, 3]
    # The frame of every target: front at -x, centred in xy, standing on z = 0; handles in front.
    lo, hi = model.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-9) and (lo[:2] + hi[:2]) == pytest.approx([0.0, 0.0], abs=1e-9)
    handles = [m for _, m, h in model.world_parts() if h]
    assert min(m.bounds[0][0] for m in handles) == pytest.approx(lo[0], abs=1e-9)
    # Opening moves each part out through the front (towards -x).
    names = {v["mjcf_body"]: k for k, v in meta["links"].items()}
    for body, q in (("door", math.pi / 2), ("drawer", 0.3)):
        link = names[body]
        joint = model.joint_of(link)
        closed = model.world_parts()
        opened = model.world_parts({joint.name: q})
        x0 = min(m.bounds[0][0] for n, m, _ in closed if n == link)
        x1 = min(m.bounds[0][0] for n, m, _ in opened if n == link)
        assert x1 < x0 - 0.2, (body, x0, x1)
    # Converted once: a second read reuses the folder; another declaration makes another folder.
    assert load_target_folder(path).folder == model.folder
    (path.parent / "targets.yaml").write_text("cabinet.xml:\n  category: cupboard\n")
    again = load_target_folder(path)
    assert again.folder != model.folder and again.category == "cupboard"


def test_handles_declared_then_found_by_geometry(tmp_path, cache):
    """Without a handle name the declaration decides; without either, the geometry rule."""
    text = CABINET.replace('name="door_handle" ', "")
    path = _write(tmp_path / "src", "cabinet.xml", text)
    meta = json.loads((load_target_folder(path).folder / "meta.json").read_text())
    door = next(v for v in meta["links"].values() if v.get("mjcf_body") == "door")
    assert door["handle_rule"] == "geometry" and len(door["handle_objs"]) == 1
    (path.parent / "targets.yaml").write_text("cabinet.xml:\n  handles: [door/1]\n  front: +y\n")
    meta = json.loads((load_target_folder(path).folder / "meta.json").read_text())
    door = next(v for v in meta["links"].values() if v.get("mjcf_body") == "door")
    assert door["handle_rule"] == "declared" and len(door["handle_objs"]) == 1
    assert door["handle_objs"][0].endswith("_handle_1.obj") and meta["front_rule"] == "declared"


def test_errors_name_the_file_and_the_fix(tmp_path, cache):
    still = CABINET.replace('<joint name="door_hinge" type="hinge" axis="0 0 1" range="-90 0"/>', "").replace(
        '<joint name="drawer_slide" type="slide" axis="0 1 0" range="0 0.3"/>', ""
    )
    path = _write(tmp_path / "still", "still.xml", still)
    with pytest.raises(TargetFolderError, match=r"still\.xml: no body moves on a hinge or slide joint"):
        load_target_folder(path)
    path = _write(tmp_path / "src", "cabinet.xml", CABINET)
    (path.parent / "targets.yaml").write_text("cabinet.xml:\n  fronts: -x\n")
    with pytest.raises(TargetFolderError, match=r"targets\.yaml: cabinet\.xml: unknown field.*fronts"):
        load_target_folder(path)
    (path.parent / "targets.yaml").write_text("cabinet.xml:\n  handles: [no_such_geom]\n")
    with pytest.raises(TargetFolderError, match="no_such_geom"):
        load_target_folder(path)
    bad = _write(tmp_path / "bad", "bad.xml", CABINET.replace('range="0 0.3"', ""))
    with pytest.raises(TargetFolderError, match="slide joint without a range"):
        load_target_folder(bad)


def test_includes_and_scenario_folders(tmp_path, cache):
    """A <mujocoinclude> body file pulled into <worldbody> (the Franka Kitchen's layout) reads like one file,
    and a scenario's target.folders takes the MJCF file."""
    from harness.scenario import load_scenario

    start, end = CABINET.index("<body "), CABINET.rindex("</body>") + len("</body>")
    _write(tmp_path / "src" / "parts", "chain.xml", f"<mujocoinclude>{CABINET[start:end]}</mujocoinclude>")
    main = CABINET[:start] + '<include file="parts/chain.xml"/>' + CABINET[end:]
    path = _write(tmp_path / "src", "main.xml", main)
    model = load_target_folder(path)
    assert len(model.movable_links()) == 2
    scenario = _write(
        tmp_path,
        "s.yaml",
        f"include: {Path('scenarios/smoke.yaml').resolve()}\ntarget:\n  folders: [src/main.xml]\n",
    )
    assert load_scenario(scenario).target.folders == [path.resolve()]


def test_report(tmp_path, cache, capsys):
    from harness.cli import main
    from harness.world.target_report import target_paths, target_report

    path = _write(tmp_path / "src", "cabinet.xml", CABINET)
    assert target_paths(tmp_path / "src") == [path] and target_paths(path) == [path]
    r = target_report(path)
    assert [p["kind"] for p in r["parts"]] == ["door", "drawer"]
    assert r["size_m"][2] == pytest.approx(0.8, abs=1e-6) and 0.0 <= r["reach"]["share"] <= 1.0
    assert r["movable_area_m2"] > 0
    assert main(["assets", "prepare", str(path)]) == 0
    out = capsys.readouterr().out
    assert "2 movable part(s)" in out and "handle piece(s) (named in the file)" in out and "reach" in out


@pytest.mark.sim
def test_an_mjcf_scene_builds_and_settles(tmp_path, cache):
    from harness.scenario import load_scenario
    from harness.world.scene import build_world, scene_spec

    _write(tmp_path / "src", "cabinet.xml", CABINET)
    scenario = _write(
        tmp_path,
        "s.yaml",
        f"include: {Path('scenarios/smoke.yaml').resolve()}\nname: mjcf\n"
        "target:\n  folders: [src/cabinet.xml]\n",
    )
    spec = scene_spec(load_scenario(scenario), 0)
    assert spec.target.category == "test_cabinet"
    segments = np.bincount(np.asarray(build_world(spec).observe().segment), minlength=4)
    assert segments[1] > 0 and segments[2] > 0, segments  # its movable surface and handles are seen
