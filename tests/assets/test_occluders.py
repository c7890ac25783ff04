"""Tests of the occluder library: the table, the procedural shapes and the mesh-folder loader."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from harness.assets import occluders
from harness.assets.occluders import (
    CATEGORIES,
    NOVEL_CATEGORIES,
    TRAIN_CATEGORIES,
    load_mesh_directory,
    occluder_shape,
    shape_ids,
    split_of,
)

EXPECTED_COUNTS = {
    "basket": {"train": 77, "test": 31},
    "bottle": {"train": 16, "test": 4},
    "bowl": {"train": 128, "test": 44},
    "box": {"train": 17, "test": 5},
    "bucket": {"train": 27, "test": 9},
    "chair": {"train": 61, "test": 20},
    "pot": {"train": 16, "test": 5},
    "trash_can": {"train": 25, "test": 10},
    "dispenser": {"novel": 9},
    "jar": {"novel": 528},
    "kettle": {"novel": 26},
    "folding_chair": {"novel": 26},
}


def _sample_ids(category: str) -> list[int]:
    """A few ids spread over a category: first, last, and two in between."""
    n = CATEGORIES[category].total
    return sorted({0, 1, n // 2, n - 1})


# ---------------------------------------------------------------------------------------------
# The table
# ---------------------------------------------------------------------------------------------


def test_counts_match_spec() -> None:
    assert {name: info.counts for name, info in CATEGORIES.items()} == EXPECTED_COUNTS
    assert TRAIN_CATEGORIES == ("basket", "bottle", "bowl", "box", "bucket", "chair", "pot", "trash_can")
    assert NOVEL_CATEGORIES == ("dispenser", "jar", "kettle", "folding_chair")
    assert sum(len(shape_ids(c, "train")) for c in TRAIN_CATEGORIES) == 367
    assert sum(len(shape_ids(c, "test")) for c in TRAIN_CATEGORIES) == 128
    assert sum(len(shape_ids(c, "novel")) for c in NOVEL_CATEGORIES) == 589
    for name, info in CATEGORIES.items():
        assert info.name == name
        assert info.novel == (name in NOVEL_CATEGORIES)


@pytest.mark.parametrize("category", TRAIN_CATEGORIES)
def test_train_test_ids(category: str) -> None:
    counts = EXPECTED_COUNTS[category]
    train, test = shape_ids(category, "train"), shape_ids(category, "test")
    assert train == range(0, counts["train"])
    assert test == range(counts["train"], counts["train"] + counts["test"])
    assert {split_of(category, i) for i in train} == {"train"}
    assert {split_of(category, i) for i in test} == {"test"}
    with pytest.raises(ValueError, match="no 'novel' split"):
        shape_ids(category, "novel")


@pytest.mark.parametrize("category", NOVEL_CATEGORIES)
def test_novel_ids(category: str) -> None:
    ids = shape_ids(category, "novel")
    assert ids == range(EXPECTED_COUNTS[category]["novel"])
    assert split_of(category, ids[-1]) == "novel"
    with pytest.raises(ValueError, match="no 'train' split"):
        shape_ids(category, "train")


def test_unknown_category_suggests_close_names() -> None:
    with pytest.raises(ValueError, match="did you mean 'kettle'") as err:
        occluder_shape("kettel", 0)
    assert "allowed:" in str(err.value) and "folding_chair" in str(err.value)
    with pytest.raises(ValueError, match="did you mean 'trash_can'"):
        shape_ids("trashcan", "train")
    with pytest.raises(ValueError, match="unknown occluder category"):
        split_of("zzzz", 0)


def test_bad_split_and_ids() -> None:
    with pytest.raises(ValueError, match="unknown split"):
        shape_ids("bowl", "val")
    with pytest.raises(ValueError, match=r"valid ids are 0\.\.171"):
        occluder_shape("bowl", 172)
    with pytest.raises(ValueError, match=r"valid ids are 0\.\.8"):
        occluder_shape("dispenser", -1)
    with pytest.raises(ValueError, match="valid ids"):
        split_of("jar", 528)
    with pytest.raises(ValueError, match="integer"):
        occluder_shape("jar", 1.5)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Procedural shapes
# ---------------------------------------------------------------------------------------------


def _assert_valid_shape(shape, min_parts: int = 2) -> None:
    assert min_parts <= len(shape.parts) <= 80
    for part in shape.parts:
        assert isinstance(part, trimesh.Trimesh)
        assert part.is_watertight
        assert part.is_convex
        assert part.volume > 1e-9
    lo, hi = shape.bounds()
    assert np.linalg.norm(hi - lo) == pytest.approx(1.0, abs=1e-6)
    assert lo[2] == pytest.approx(0.0, abs=1e-9)
    assert 0.5 * (lo[:2] + hi[:2]) == pytest.approx([0.0, 0.0], abs=1e-9)


@pytest.mark.parametrize("category", list(CATEGORIES))
def test_shapes_convex_watertight_normalised(category: str) -> None:
    for shape_id in _sample_ids(category):
        shape = occluder_shape(category, shape_id)
        assert shape.category == category and shape.shape_id == shape_id
        assert shape.source == "procedural"
        _assert_valid_shape(shape)


@pytest.mark.parametrize("category", list(CATEGORIES))
def test_shapes_deterministic_and_distinct(category: str) -> None:
    a = occluder_shape(category, 1)
    occluders._built.cache_clear()
    b = occluder_shape(category, 1)
    assert len(a.parts) == len(b.parts)
    for pa, pb in zip(a.parts, b.parts, strict=True):
        np.testing.assert_array_equal(pa.vertices, pb.vertices)
        np.testing.assert_array_equal(pa.faces, pb.faces)
    c = occluder_shape(category, 2)
    same = len(c.parts) == len(a.parts) and all(
        pa.vertices.shape == pc.vertices.shape and np.allclose(pa.vertices, pc.vertices)
        for pa, pc in zip(a.parts, c.parts, strict=False)
    )
    assert not same


def test_returned_parts_are_private_copies() -> None:
    a = occluder_shape("chair", 3)
    a.parts[0].apply_scale(0.35)
    b = occluder_shape("chair", 3)
    lo, hi = b.bounds()
    assert np.linalg.norm(hi - lo) == pytest.approx(1.0, abs=1e-6)


# ---------------------------------------------------------------------------------------------
# Mesh folders
# ---------------------------------------------------------------------------------------------


def _l_shape() -> trimesh.Trimesh:
    """A non-convex L-shaped block (an L in the xz plane extruded 1 along y): volume 3."""
    outline = np.array([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)], dtype=float)
    n = len(outline)
    vertices = np.array([(x, y, z) for y in (0.0, 1.0) for x, z in outline])
    # The L is star-shaped from its corner 0, so a fan from it triangulates each cap.
    caps = [(0, i, i + 1) for i in range(1, n - 1)] + [(n, n + i + 1, n + i) for i in range(1, n - 1)]
    sides = []
    for i in range(n):
        j = (i + 1) % n
        sides += [(i, j, n + j), (i, n + j, n + i)]
    mesh = trimesh.Trimesh(vertices, caps + sides)
    trimesh.repair.fix_normals(mesh)
    assert mesh.is_watertight and not mesh.is_convex and mesh.volume == pytest.approx(3.0)
    return mesh


@pytest.fixture
def mesh_folder(tmp_path: Path) -> Path:
    root = tmp_path / "meshes"
    (root / "crates").mkdir(parents=True)
    trimesh.creation.box(extents=(0.3, 0.2, 0.1)).export(root / "crates" / "crate.obj")
    _l_shape().export(root / "angle.stl")
    return root


def test_load_mesh_directory(mesh_folder: Path, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    shapes = load_mesh_directory(mesh_folder, cache_dir=cache)
    assert [(s.category, s.shape_id, Path(s.source).name) for s in shapes] == [
        ("custom", 0, "angle.stl"),
        ("crates", 0, "crate.obj"),
    ]
    l_shape, crate = shapes
    assert len(crate.parts) == 1
    assert len(l_shape.parts) >= 2
    for shape in shapes:
        _assert_valid_shape(shape, min_parts=1)
    # The decomposition covers the L: its volume is close to the L's (3 unit cubes, normalised).
    diag = np.linalg.norm([2.0, 1.0, 2.0])
    total = sum(p.volume for p in l_shape.parts)
    assert total == pytest.approx(3.0 / diag**3, rel=0.25)
    # Only the L is decomposed (and cached); the crate is convex and kept as the file gives it.
    assert crate.origins == ["crate.obj (convex, as given)"]
    assert all("CoACD" in o for o in l_shape.origins)
    cached = sorted(cache.glob("*.npz"))
    assert len(cached) == 1
    # The second load reads the cache: same parts, and no new files.
    stamp = [os.path.getmtime(f) for f in cached]
    again = load_mesh_directory(mesh_folder, cache_dir=cache)
    assert [os.path.getmtime(f) for f in sorted(cache.glob("*.npz"))] == stamp
    for a, b in zip(shapes, again, strict=True):
        for pa, pb in zip(a.parts, b.parts, strict=True):
            np.testing.assert_allclose(pa.vertices, pb.vertices)


def test_load_mesh_directory_default_cache_is_the_users(
    mesh_folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The decomposition cache goes to the user's cache directory, never into the mesh folder."""
    (mesh_folder / "crates" / "crate.obj").unlink()  # the L is left: it needs a decomposition
    before = sorted(p.name for p in mesh_folder.rglob("*"))
    monkeypatch.setenv("ENVAWARE_CACHE", str(tmp_path / "user_cache"))
    shapes = load_mesh_directory(mesh_folder)
    assert len(shapes) == 1
    assert list((tmp_path / "user_cache" / "coacd").glob("*.npz"))
    assert sorted(p.name for p in mesh_folder.rglob("*")) == before


def test_load_urdf(tmp_path: Path) -> None:
    root = tmp_path / "urdfs"
    (root / "stool" / "meshes").mkdir(parents=True)
    trimesh.creation.box(extents=(0.4, 0.4, 0.05)).export(root / "stool" / "meshes" / "top.obj")
    (root / "stool" / "stool.urdf").write_text(
        """<robot name="stool">
  <link name="base">
    <collision><origin xyz="0 0 0.45"/><geometry><mesh filename="meshes/top.obj"/></geometry></collision>
    <collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.03" length="0.4"/></geometry></collision>
    <visual><geometry><mesh filename="meshes/duck.obj"/></geometry></visual>
  </link>
</robot>"""
    )
    trimesh.creation.icosphere(radius=0.1).export(root / "stool" / "meshes" / "duck.obj")
    shapes = load_mesh_directory(root, cache_dir=tmp_path / "cache")
    # The meshes named by the URDF (collision and visual-only) are not occluders of their own.
    assert len(shapes) == 1
    assert shapes[0].category == "stool" and shapes[0].source.endswith("stool.urdf")
    _assert_valid_shape(shapes[0])
    lo, hi = shapes[0].bounds()
    assert (hi - lo)[2] / (hi - lo)[0] == pytest.approx(0.475 / 0.4, rel=0.05)


def test_load_mesh_directory_errors(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_mesh_directory(missing)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("no meshes here")
    with pytest.raises(ValueError, match=r"empty.*\.obj.*\.urdf"):
        load_mesh_directory(empty)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "bad.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 99\nend_header\n\x00"
    )
    with pytest.raises(ValueError, match="no usable.*bad.ply"):
        load_mesh_directory(broken, cache_dir=tmp_path / "cache")
    bad_urdf = tmp_path / "bad_urdf"
    bad_urdf.mkdir()
    (bad_urdf / "thing.urdf").write_text(
        '<robot name="x"><link name="a"><visual><geometry><mesh filename="gone.obj"/></geometry></visual>'
        "</link></robot>"
    )
    with pytest.raises(ValueError, match=r"thing\.urdf.*gone\.obj"):
        load_mesh_directory(bad_urdf, cache_dir=tmp_path / "cache")


def test_a_corrupt_file_among_good_ones_is_listed_and_skipped(mesh_folder: Path, tmp_path: Path) -> None:
    (mesh_folder / "crates" / "zz_broken.obj").write_text("not a mesh at all")
    usable, problems = occluders.check_mesh_directory(mesh_folder)
    assert [p.name for p in usable] == ["angle.stl", "crate.obj"]
    assert len(problems) == 1 and "zz_broken.obj" in problems[0]
    skipped: list[str] = []
    shapes = load_mesh_directory(mesh_folder, cache_dir=tmp_path / "cache", skipped=skipped)
    assert [Path(s.source).name for s in shapes] == ["angle.stl", "crate.obj"]
    assert skipped == problems
