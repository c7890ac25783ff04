"""Procedural targets (cabinets, tables) and the loader of PartNet-Mobility-style folders."""

from __future__ import annotations

import json
import math
import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import trimesh

from harness.assets import loaders, targets
from harness.assets.loaders import TargetFolderError, load_target_folder
from harness.assets.targets import (
    GENERATOR_VERSION,
    generate_target,
    target_folder,
    target_shape_ids,
    target_split_of,
)

# A sample covering every layout template: kitchen, doors, dresser, nightstand, columns, flip-down
# doors (22, 44), four doors (54); tables with 1-3 drawers and pedestals on either side.
SAMPLE = [("cabinet", i) for i in (0, 1, 2, 6, 10, 22, 44, 54)] + [("table", i) for i in (0, 1, 5, 7, 14)]

RANGES = {  # body (carcass) width (y), depth (x), height (z)
    "cabinet": ((0.45, 1.0), (0.35, 0.55), (0.4, 1.0)),
    "table": ((0.8, 1.3), (0.5, 0.8), (0.55, 0.8)),
}


@pytest.fixture(scope="module")
def sample_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("targets")
    for cat, i in SAMPLE:
        generate_target(cat, i, root)
    return root


@pytest.fixture(scope="module")
def models(sample_root) -> dict[tuple[str, int], loaders.TargetModel]:
    return {(c, i): load_target_folder(sample_root / f"{c}_{i:03d}") for c, i in SAMPLE}


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# -- ids and splits


def test_split_table():
    assert list(target_shape_ids("cabinet", "train")) == list(range(40))
    assert list(target_shape_ids("cabinet", "test")) == list(range(40, 60))
    assert list(target_shape_ids("table", "train")) == list(range(20))
    assert list(target_shape_ids("table", "test")) == list(range(20, 30))
    assert target_split_of("cabinet", 39) == "train" and target_split_of("cabinet", 40) == "test"
    assert target_split_of("table", 29) == "test"


def test_split_errors():
    with pytest.raises(ValueError, match="did you mean 'cabinet'"):
        target_shape_ids("cabinett", "train")
    with pytest.raises(ValueError, match="did you mean 'table'"):
        target_split_of("tabel", 0)
    with pytest.raises(ValueError, match=r"0\.\.59"):
        target_split_of("cabinet", 60)
    with pytest.raises(ValueError, match=r"0\.\.29"):
        generate_target("table", -1, Path("/nonexistent"))
    with pytest.raises(ValueError, match="did you mean 'test'"):
        target_shape_ids("table", "tset")


# -- files


def test_folder_layout(sample_root):
    folder = sample_root / "cabinet_000"
    assert (folder / "mobility.urdf").is_file()
    objs = sorted((folder / "textured_objs").glob("*.obj"))
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["generator_version"] == GENERATOR_VERSION
    assert meta["category"] == "cabinet" and meta["shape_id"] == 0 and meta["split"] == "train"
    listed = [o for link in meta["links"].values() for o in link["objs"]]
    assert sorted(listed) == [f"textured_objs/{o.name}" for o in objs]
    lines = (folder / "semantics.txt").read_text().splitlines()
    assert lines[0] == "link_0 heavy furniture_body"
    for line in lines[1:]:
        link, word, label = line.split()
        assert (word, label) in {("hinge", "door"), ("slider", "drawer")}, line
        assert meta["links"][link]["semantic"] == label


def test_determinism(tmp_path):
    a = generate_target("cabinet", 3, tmp_path / "a")
    b = generate_target("cabinet", 3, tmp_path / "b")
    assert _files(a) == _files(b)
    c = generate_target("cabinet", 4, tmp_path / "a")
    assert _files(c)["mobility.urdf"] != _files(a)["mobility.urdf"]


def test_cache_reuse_and_version(tmp_path, monkeypatch):
    folder = generate_target("table", 3, tmp_path)
    urdf = folder / "mobility.urdf"
    stamp = urdf.stat().st_mtime_ns
    assert generate_target("table", 3, tmp_path) == folder
    assert urdf.stat().st_mtime_ns == stamp  # not rewritten
    meta = json.loads((folder / "meta.json").read_text())
    meta["generator_version"] = GENERATOR_VERSION - 1
    (folder / "meta.json").write_text(json.dumps(meta))
    (folder / "stale.txt").write_text("old")
    generate_target("table", 3, tmp_path)
    assert json.loads((folder / "meta.json").read_text())["generator_version"] == GENERATOR_VERSION
    assert not (folder / "stale.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["table_003"]  # no temp dirs left behind

    monkeypatch.setenv("ENVAWARE_CACHE", str(tmp_path / "cache"))
    got = target_folder("table", 3)
    assert got == tmp_path / "cache" / "targets" / "table_003" and got.is_dir()
    assert target_folder("table", 3, cache_root=tmp_path / "other").parent == tmp_path / "other"


def test_interrupted_write_leaves_nothing(tmp_path, monkeypatch):
    def interrupted(spec, folder):
        (Path(folder) / "mobility.urdf").write_text("<robot")
        raise KeyboardInterrupt

    monkeypatch.setattr(targets, "write_target", interrupted)
    with pytest.raises(KeyboardInterrupt):
        generate_target("cabinet", 5, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_concurrent_writers(tmp_path):
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda _: generate_target("cabinet", 5, tmp_path), range(4)))
    assert len(set(got)) == 1 and [p.name for p in tmp_path.iterdir()] == ["cabinet_005"]
    load_target_folder(got[0])


# -- geometry of every shape (in memory, no files)


@pytest.mark.parametrize("category", targets.TARGET_CATEGORIES)
def test_every_shape_in_ranges(category):
    (wr, dr, hr) = RANGES[category]
    for i in range(targets.num_target_shapes(category)):
        spec = targets.build_target(category, i)
        body = spec.parts[0]
        lo, hi = trimesh.util.concatenate([p.mesh for p in body.pieces]).bounds
        size = hi - lo
        assert wr[0] - 1e-6 <= size[1] <= wr[1] + 1e-6, (i, size)
        assert dr[0] - 1e-6 <= size[0] <= dr[1] + 1e-6, (i, size)
        assert hr[0] - 1e-6 <= size[2] <= hr[1] + 1e-6, (i, size)
        blo, bhi = spec.bounds()
        assert abs(blo[2]) < 1e-9 and np.allclose((blo[:2] + bhi[:2]) / 2, 0, atol=1e-9)
        movable = [p for p in spec.parts if p.movable]
        assert movable, i
        for part in movable:
            assert any(p.handle for p in part.pieces), (i, part.kind)
            if part.kind == "drawer":
                box = [p.mesh for p in part.pieces if p.kind == "box"]
                depth = np.ptp(np.concatenate([m.vertices[:, 0] for m in box]))
                assert 0.6 * depth - 1e-6 <= part.upper <= 0.9 * depth + 1e-6
            elif part.kind == "door":
                assert 1.4 - 1e-6 <= part.upper <= 1.9 + 1e-6
            else:
                assert 1.3 - 1e-6 <= part.upper <= math.pi / 2 + 1e-6
            protrusion = part.anchor[0] - min(p.mesh.bounds[0][0] for p in part.pieces if p.handle)
            assert 0.02 - 1e-6 <= protrusion <= 0.04 + 1e-6


# -- loaded sample


def test_sample_loads(models):
    for (cat, i), model in models.items():
        meta = model.meta
        assert model.category == cat
        assert set(model.links) == set(meta["links"])
        assert "base" not in model.links and model.root == "base"
        for name, link in model.links.items():
            info = meta["links"][name]
            assert link.movable == (info["joint_type"] != "fixed")
            assert link.semantic == model.semantics[name] == info["semantic"]
            assert sum(link.handle) == len(info["handle_objs"])
            if link.movable:
                assert any(link.handle), (cat, i, name)
                joint = model.joint_of(name)
                assert joint.lower == 0.0 and joint.upper == pytest.approx(info["range"][1])
            for part in link.parts:
                assert part.is_watertight and part.is_convex and part.volume > 0
        np.testing.assert_allclose(model.bounds, meta["bounds"], atol=1e-5)


def test_link_frames_at_joints(models):
    """Child link origins lie on their joint: the hinge axis, or the drawer front's centre."""
    for model in models.values():
        for name in model.movable_links():
            joint = model.joint_of(name)
            pose = model.link_poses[name]
            np.testing.assert_allclose(pose[:3, :3], np.eye(3))
            np.testing.assert_allclose(pose[:3, 3], model.meta["links"][name]["origin"], atol=1e-6)
            front_x = min(
                p.bounds[0][0]
                for p, h in zip(model.links[name].parts, model.links[name].handle, strict=True)
                if not h
            )
            assert abs(front_x) < 1e-5  # the link origin is on the front plane
            assert joint.type in ("revolute", "prismatic")
            if joint.type == "prismatic":
                np.testing.assert_allclose(joint.axis, [-1, 0, 0])


def test_front_faces_minus_x(models):
    for (cat, i), model in models.items():
        parts = model.world_parts()
        handle_min = min(m.bounds[0][0] for _, m, h in parts if h)
        assert handle_min == pytest.approx(model.bounds[0][0], abs=1e-6), (cat, i)
        for name in model.movable_links():
            mine = [(m, h) for ln, m, h in parts if ln == name]
            face = min(m.bounds[0][0] for m, h in mine if not h)
            handles = [m for m, h in mine if h]
            assert all(m.bounds[1][0] <= face + 0.0025 for m in handles)  # feet sunk 2 mm at most
            assert min(m.bounds[0][0] for m in handles) < face - 0.019


def _manager(meshes: list[trimesh.Trimesh]) -> trimesh.collision.CollisionManager:
    cm = trimesh.collision.CollisionManager()
    for k, m in enumerate(meshes):
        cm.add_object(f"p{k}", m)
    return cm


def test_no_interpenetration(models):
    """Closed: no moving part touches anything else (>= 2 mm clear of the body); opening each joint
    over its whole range (others closed) never touches the body or another part."""
    for (cat, i), model in models.items():
        closed = model.world_parts()
        body = [m for ln, m, _ in closed if ln == "link_0"]
        body_cm = _manager(body)
        for name in model.movable_links():
            mine = [m for ln, m, _ in closed if ln == name]
            others = _manager([m for ln, m, _ in closed if ln != name])
            dist = min(body_cm.min_distance_single(m) for m in mine)
            assert dist >= 0.002, (cat, i, name, dist)
            joint = model.joint_of(name)
            moving = _manager(model.links[name].parts)  # link frame; posed per joint value below
            for q in np.linspace(0.0, joint.upper, 25):
                pose = model.link_transforms({joint.name: q})[name]
                for k in range(len(model.links[name].parts)):
                    moving.set_transform(f"p{k}", pose)
                assert not others.in_collision_other(moving), (cat, i, name, q)


def test_open_drawers_stay_in_their_opening(models):
    """A fully open drawer still overlaps the carcass in x (it hangs on its slides, never falls out)."""
    for (cat, i), model in models.items():
        for name in model.movable_links():
            joint = model.joint_of(name)
            if joint.type != "prismatic":
                continue
            moved = model.world_parts({joint.name: joint.upper})
            box_max_x = max(m.bounds[1][0] for ln, m, _ in moved if ln == name)
            front_min_x = min(m.bounds[0][0] for ln, m, _ in model.world_parts() if ln == "link_0")
            assert box_max_x > front_min_x + 0.05, (cat, i, name)


# -- loader on other folders and errors


def _write(folder: Path, urdf: str, objs: dict[str, trimesh.Trimesh] | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "mobility.urdf").write_text(urdf)
    for name, mesh in (objs or {}).items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        mesh.export(folder / name)
    return folder


def _mesh_xml(tag: str, name: str | None, obj: str, xyz: str = "0 0 0", scale: str | None = None) -> str:
    attr = f' name="{name}"' if name else ""
    sc = f' scale="{scale}"' if scale else ""
    return (
        f'<{tag}{attr}><origin xyz="{xyz}"/>'
        f'<geometry><mesh filename="textured_objs/{obj}.obj"{sc}/></geometry></{tag}>'
    )


# PartNet-Mobility style: unnamed collisions, handles named only in the visuals (or in result.json),
# the movable link listed before its parent, primitives, mesh scale, rpy origins.
PARTNET_LIKE = f"""<?xml version="1.0"?>
<robot name="pm">
  <link name="base"/>
  <link name="link_1">
    {_mesh_xml("visual", "frame-1", "original-1")}
    {_mesh_xml("collision", None, "original-1")}
    <collision><origin xyz="0 0 1" rpy="0 0 1.5707963"/><geometry><box size="0.2 0.4 0.1"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="fixed"><origin xyz="0 0 0.5"/><parent link="base"/><child link="link_1"/>
  </joint>
  <link name="link_0">
    {_mesh_xml("visual", "handle-2", "original-2", "-0.1 0 0", "2 2 2")}
    {_mesh_xml("collision", None, "original-2", "-0.1 0 0", "2 2 2")}
    <collision><origin xyz="0 0.3 0"/><geometry><cylinder radius="0.05" length="0.2"/></geometry></collision>
    <collision><geometry><sphere radius="0.05"/></geometry></collision>
    {_mesh_xml("collision", None, "original-3", "0 -0.3 0")}
  </link>
  <joint name="joint_0" type="revolute"><origin xyz="-0.5 0 0" rpy="0 0 0"/><axis xyz="0 0 2"/>
    <parent link="link_1"/><child link="link_0"/><limit lower="-0.5" upper="1.0"/></joint>
</robot>
"""


def test_loader_partnet_style(tmp_path):
    cube = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    folder = _write(
        tmp_path / "pm",
        PARTNET_LIKE,
        {
            "textured_objs/original-1.obj": cube,
            "textured_objs/original-2.obj": cube,
            "textured_objs/original-3.obj": cube,
        },
    )
    (folder / "semantics.txt").write_text("link_0 hinge rotation_door\nlink_1 heavy furniture_body\n")
    (folder / "meta.json").write_text(json.dumps({"model_cat": "StorageFurniture"}))
    (folder / "result.json").write_text(
        json.dumps(
            [
                {
                    "text": "body",
                    "objs": ["original-1"],
                    "children": [{"text": "handle", "objs": ["original-3"]}],
                }
            ]
        )
    )
    model = load_target_folder(folder)
    assert model.category == "storagefurniture"
    assert model.semantics == {"link_0": "rotation_door", "link_1": "furniture_body"}
    door, body = model.links["link_0"], model.links["link_1"]
    assert door.movable and not body.movable and door.semantic == "rotation_door"
    # handle from the visual name (mesh 2), from result.json (mesh 3); primitives are no handles
    assert door.handle == [True, False, False, True]
    assert body.handle == [False, False] and len(body.parts) == 2
    np.testing.assert_allclose(door.parts[0].extents, [0.2, 0.2, 0.2])  # mesh scale
    np.testing.assert_allclose(door.parts[0].bounds.mean(axis=0), [-0.1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(body.parts[1].extents, [0.4, 0.2, 0.1], atol=1e-6)  # rpy: yaw 90 deg
    np.testing.assert_allclose(model.link_poses["link_0"][:3, 3], [-0.5, 0, 0.5])
    joint = model.joints["joint_0"]
    assert (joint.parent, joint.child, joint.lower, joint.upper) == ("link_1", "link_0", -0.5, 1.0)
    np.testing.assert_allclose(joint.axis, [0, 0, 1])
    # bounds: the turned body box reaches x 0.2 and z 0.5 + 1 + 0.05, the door cylinder y 0.3 + 0.05
    np.testing.assert_allclose(model.bounds[1], [0.2, 0.35, 1.55], atol=1e-6)
    turned = model.link_transforms({"joint_0": math.pi / 2})["link_0"]
    np.testing.assert_allclose(turned[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-9)


def test_loader_errors(tmp_path, sample_root):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_target_folder(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no URDF"):
        load_target_folder(tmp_path / "empty")

    broken = tmp_path / "broken"
    shutil.copytree(sample_root / "cabinet_001", broken)
    urdf = broken / "mobility.urdf"
    text = urdf.read_text()
    lines = text.splitlines()
    lines[4] = lines[4].replace("</visual>", "</visul>")
    urdf.write_text("\n".join(lines))
    with pytest.raises(TargetFolderError, match=r"mobility\.urdf: XML syntax error at line 5"):
        load_target_folder(broken)

    urdf.write_text(text)
    missing = broken / "textured_objs" / "link_1_front_0.obj"
    missing.unlink()
    with pytest.raises(FileNotFoundError) as err:
        load_target_folder(broken)
    msg = str(err.value)
    assert str(urdf) in msg and "'link_1'" in msg and "textured_objs/link_1_front_0.obj" in msg

    urdf.write_text(text.replace('<child link="link_2"/>', '<child link="link_9"/>'))
    with pytest.raises(TargetFolderError, match=r"joint 'joint_2' refers to unknown child link 'link_9'"):
        load_target_folder(broken)


# -- physics (SAPIEN 3.0.3, PhysX on the CPU, no renderer)


def _sapien_load(urdf: Path):
    """Load a URDF with collision shapes only: the working call sequence without a render device."""
    sapien = pytest.importorskip("sapien")
    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])  # no render system
    scene.set_timestep(1 / 500)
    scene.add_ground(0, render=False)
    loader = scene.create_urdf_loader()
    loader.fix_root_link = True
    articulation_builders, actor_builders, cameras = loader.parse(str(urdf))
    assert len(articulation_builders) == 1 and not actor_builders and not cameras
    builder = articulation_builders[0]
    for link_builder in builder.link_builders:
        link_builder.visual_records.clear()  # any visual would need a render device
    articulation = builder.build()
    return scene, articulation


@pytest.mark.sim
@pytest.mark.parametrize("key", [("cabinet", 0), ("cabinet", 22), ("cabinet", 54), ("table", 7)])
def test_sapien_loads_and_settles(key, sample_root, models):
    model = models[key]
    scene, art = _sapien_load(model.urdf)
    joints = art.active_joints
    assert [j.name for j in joints] == [n for n, j in model.joints.items() if j.movable]
    for j in joints:
        assert j.damping == pytest.approx(targets.JOINT_DAMPING) and j.stiffness == 0
    art.qpos = np.zeros(art.dof)
    poses = model.link_transforms()
    for link in art.links:
        np.testing.assert_allclose(link.entity_pose.to_transformation_matrix(), poses[link.name], atol=1e-5)
    for _ in range(500):
        scene.step()
    assert np.all(np.abs(art.qpos) < 1e-3), art.qpos
    own = {link.entity for link in art.links}
    for contact in scene.get_contacts():
        bodies = {contact.bodies[0].entity, contact.bodies[1].entity}
        if bodies <= own:  # a self-contact between two links of the target
            impulse = sum(np.linalg.norm(p.impulse) for p in contact.points)
            assert impulse < 1e-4, [b.name for b in bodies]

    # Every joint left half open stays there: damping 10, no stiffness; flip-down doors need the
    # joint friction that meta.json lists, which the URDF loader does not apply.
    for j in joints:
        j.set_friction(model.meta["links"][j.child_link.name]["joint_friction"])
    half = np.array([0.5 * (j.limit[0][0] + j.limit[0][1]) for j in joints])
    art.qpos = half
    for _ in range(500):
        scene.step()
    span = np.array([j.limit[0][1] - j.limit[0][0] for j in joints])
    assert np.all(np.abs(art.qpos - half) < 0.02 * span), (art.qpos, half)


def test_scaled_target_scales_every_length_but_not_angles(tmp_path):
    base, big = targets.build_target("cabinet", 3), targets.build_target("cabinet", 3, 2.0)
    np.testing.assert_allclose(big.bounds(), 2.0 * base.bounds(), atol=1e-9)
    for a, b in zip(base.parts, big.parts, strict=True):
        np.testing.assert_allclose(b.anchor, 2.0 * a.anchor, atol=1e-9)
        factor = 2.0 if a.joint_type == "prismatic" else 1.0
        assert b.lower == pytest.approx(factor * a.lower) and b.upper == pytest.approx(factor * a.upper)
    folder = targets.generate_target("cabinet", 3, tmp_path, 2.0)
    assert folder.name == "cabinet_003_x2.000" and load_target_folder(folder).bounds[1][2] == pytest.approx(
        2.0 * base.bounds()[1][2], abs=1e-5
    )
    with pytest.raises(ValueError, match="scale"):
        targets.build_target("cabinet", 3, 0.0)
