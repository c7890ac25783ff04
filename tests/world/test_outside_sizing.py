"""Outside occluders obey the size rule: small files scaled to the reach height, declared heights kept.

Drafts only (pure geometry, no physics): a folder of generated meshes 10-20 cm tall, the way a
user's folder of household objects comes, placed by scenarios/novel.yaml's rule.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from harness.assets import library
from harness.errors import ScenarioError
from harness.scenario import load_scenario
from harness.world.sampling import DraftDiscarded, draft_scene
from tests.conftest import SCENARIOS


def _folder(root: Path) -> Path:
    """Eight small objects, 10-20 cm tall, in two category folders; ``cups/`` has a sizing file."""
    rng = np.random.default_rng(3)
    for k in range(8):
        category = "cups" if k % 2 else "boxes"
        height = float(rng.uniform(0.10, 0.20))
        if category == "cups":
            mesh = trimesh.creation.cylinder(radius=0.04, height=height)
        else:
            mesh = trimesh.creation.box(extents=[0.08, 0.12, height])
        path = root / category / f"object_{k}.obj"
        path.parent.mkdir(parents=True, exist_ok=True)
        mesh.export(path)
    return root


def _scenario(tmp: Path, extra: str = ""):
    folder = _folder(tmp / "meshes")
    path = tmp / "outside.yaml"
    path.write_text(
        f"include: {SCENARIOS / 'novel.yaml'}\nname: outside\noccluders:\n  count: [1, 2]\n"
        f"  source:\n    directory: {folder}\n{extra}"
    )
    return load_scenario(path), folder


def _tops(scenario, scenes: int = 6):
    """(occluder top, target's movable top, stand, source file) of each placed occluder."""
    out = []
    for index in range(scenes):
        try:
            spec = draft_scene(scenario, index)
        except DraftDiscarded:
            continue
        model = library.target_model(spec.target.category, spec.target.shape_id, spec.target.folder)
        for occ in spec.occluders:
            shape = library.occluder_shape(occ.category, occ.shape_id, occ.source)
            unit = float(shape.bounds()[1][2] - shape.bounds()[0][2])
            out.append(
                (occ.stand + occ.scale * occ.height * unit, model.movable_top(), occ.stand, shape.source)
            )
    assert out, "no draft placed an occluder"
    return out


def test_reach_scales_small_files_to_the_drawn_top(tmp_path):
    scenario, _ = _scenario(tmp_path)
    lo, hi = scenario.occluders.reach
    for top, reach_top, stand, _ in _tops(scenario):
        assert lo * reach_top - 1e-6 <= top <= hi * reach_top + 1e-6
        assert stand == 0.0
    assert "sized by reach" in scenario.occluders.describe()


def test_file_size_keeps_the_files_own_size(tmp_path):
    scenario, _ = _scenario(tmp_path, "  size: file\n")
    for top, _, stand, _ in _tops(scenario):
        assert 0.10 - 1e-6 <= top <= 0.20 + 1e-6 and stand == 0.0
    assert "at file size" in scenario.occluders.describe()


def test_declared_heights_and_stands(tmp_path):
    """cups/ declares itself tabletop objects of 8-15 cm (an occluders.yaml beside its meshes), one
    cup has an entry of its own in the folder's top occluders.yaml; boxes/ get the top's range."""
    scenario, folder = _scenario(tmp_path)
    (folder / "cups" / "occluders.yaml").write_text("height_m: [0.08, 0.15]\nstands: true\n")
    (folder / "occluders.yaml").write_text(
        "height_m: [0.3, 0.4]\nfiles:\n  cups/object_1.obj: {height_m: [0.12, 0.12]}\n"
    )
    sizing = scenario.occluders.source.sizing
    assert sizing(str(folder / "boxes" / "object_0.obj")).height_m == (0.3, 0.4)
    assert sizing(str(folder / "cups" / "object_3.obj")).height_m == (0.08, 0.15)
    assert sizing(str(folder / "cups" / "object_3.obj")).stands is True
    one = sizing(str(folder / "cups" / "object_1.obj"))
    assert one.height_m == (0.08, 0.15) and one.stands is True  # the nearer folder's file comes first
    lo, hi = scenario.occluders.reach
    seen = set()
    for top, reach_top, stand, source in _tops(scenario, scenes=12):
        if "/cups/" in source:
            own = top - stand
            assert 0.08 - 1e-6 <= own <= 0.15 + 1e-6, source
            # The stand lifts the cup to the drawn top (or the cup is taller than that top).
            assert stand == 0.0 or lo * reach_top - 1e-6 <= top <= hi * reach_top + 1e-6
            seen.add("cups")
        else:
            assert stand == 0.0 and 0.3 - 1e-6 <= top <= 0.4 + 1e-6, source
            seen.add("boxes")
    assert seen == {"cups", "boxes"}


def test_the_scenario_overrides_the_folder(tmp_path):
    scenario, folder = _scenario(tmp_path, "    height_m: [0.5, 0.6]\n    stands: false\n")
    (folder / "cups" / "occluders.yaml").write_text("height_m: [0.08, 0.15]\nstands: true\n")
    sizing = scenario.occluders.source.sizing(str(folder / "cups" / "object_3.obj"))
    assert sizing.height_m == (0.5, 0.6) and sizing.stands is False
    for top, _, stand, _ in _tops(scenario):
        assert stand == 0.0 and 0.5 - 1e-6 <= top <= 0.6 + 1e-6


def test_a_broken_sizing_file_names_itself(tmp_path):
    scenario, folder = _scenario(tmp_path / "b")
    (folder / "occluders.yaml").write_text("height_m: [0.5, 0.1]\n")
    with pytest.raises(ScenarioError, match="occluders.yaml"):
        scenario.occluders.source.sizing(str(folder / "boxes" / "object_0.obj"))


def test_the_benchmarks_outside_folder(tmp_path):
    """``bench --only outside`` writes its folder from the novel shapes: small files, declared heights."""
    from harness.bench.outside import STAND_HEIGHTS_M, write_outside_folder

    scenario_path = write_outside_folder(tmp_path / "outside", shapes=6)
    scenario = load_scenario(scenario_path)
    files = sorted((tmp_path / "outside").rglob("*.urdf"))
    assert len(files) == 6
    from harness.assets.occluders import source_pieces

    for path in files:
        pieces = source_pieces(path)
        height = float(np.ptp(np.concatenate([p.vertices for p, _ in pieces])[:, 2]))
        assert 0.10 - 1e-6 <= height <= 0.25 + 1e-6, path
        assert all(p.is_watertight and p.is_convex for p, _ in pieces)  # used as given, no CoACD
        sizing = scenario.occluders.source.sizing(str(path))
        assert sizing.height_m is not None
        if sizing.stands:
            assert sizing.height_m == STAND_HEIGHTS_M
