"""Scene drafts: deterministic, JSON round trip, occluders in the band without overlap, robots free."""

from __future__ import annotations

import numpy as np
import pytest

from harness.scenario import load_scenario
from harness.world.sampling import ROBOT_BASE_RADIUS, DraftDiscarded, draft_scene, occluder_box
from harness.world.spec import SceneSpec
from tests.conftest import SCENARIOS, smoke_variant


@pytest.fixture(scope="module")
def test_scenario():
    return load_scenario(SCENARIOS / "test.yaml")


def _drafts(scenario, n=12):
    out = []
    for index in range(n):
        try:
            out.append(draft_scene(scenario, index))
        except DraftDiscarded:
            continue
    return out


def test_draft_is_deterministic_and_round_trips(test_scenario):
    a = _drafts(test_scenario, n=12)[3]  # the 4th scene whose first draft places every occluder
    b = draft_scene(test_scenario, a.index, a.draft)
    assert a.to_json() == b.to_json()
    again = SceneSpec.from_json(a.to_json())
    assert again == a and again.to_json() == a.to_json()


def test_occluders_never_overlap_and_stand_in_the_band(test_scenario):
    from harness.assets import library

    drafts = _drafts(test_scenario)
    assert len(drafts) >= 8
    many = 0
    for spec in drafts:
        model = library.target_model(spec.target.category, spec.target.shape_id, None, spec.target.scale)
        min_x = float(model.bounds[0][0])
        boxes = [occluder_box(o) for o in spec.occluders]
        many += len(boxes) > 1
        for i, a in enumerate(boxes):
            assert a.x1 < min_x, "occluder reaches behind the target's front"
            for b in boxes[i + 1 :]:
                assert not a.overlaps(b)
        for x, y, _ in spec.robots:
            assert not any(b.contains(x, y, ROBOT_BASE_RADIUS) for b in boxes)
            lo, hi = test_scenario.robot.x_range
            near, far = test_scenario.robot.standoff
            assert lo * min_x - near + 1e-9 >= x >= hi * min_x - far - 1e-9
    assert many > 0


def test_occluder_count_and_categories_follow_scenario(test_scenario):
    for spec in _drafts(test_scenario):
        assert 1 <= len(spec.occluders) <= 5
        assert {o.category for o in spec.occluders} <= set(test_scenario.occluders.category_list())
        assert spec.camera.width == 448 and spec.camera.points == 10000


def test_other_streams_do_not_shift(test_scenario):
    # More robots per scene must not change the occluders or the target of the same index.
    more = test_scenario.model_copy(update={"robot": test_scenario.robot.model_copy(update={"per_scene": 3})})
    a, b = draft_scene(test_scenario, 5), draft_scene(more, 5)
    assert a.target == b.target and a.occluders == b.occluders
    assert len(b.robots) == 3 and b.robots[0] == a.robots[0]
    assert np.isfinite(np.asarray(b.robots)).all()


def test_free_space_spec_drops_only_the_occluders(test_scenario):
    from harness.interaction.labels import free_space_spec

    spec = _drafts(test_scenario)[0]
    free = free_space_spec(spec)
    assert free.occluders == [] and spec.occluders, "the original keeps its occluders"
    assert free.robots == spec.robots and free.target == spec.target and free.camera == spec.camera


def test_category_pick_weighs_categories_equally():
    from harness.world.sampling import pick_occluder

    candidates = [("bowl", i) for i in range(90)] + [("chair", 0)]
    rng = np.random.default_rng(0)
    by_shape = sum(pick_occluder(candidates, "shape", rng)[0] == "chair" for _ in range(400))
    by_category = sum(pick_occluder(candidates, "category", rng)[0] == "chair" for _ in range(400))
    assert by_shape < 20 and 150 < by_category < 250


def test_a_mesh_folder_scene_decomposes_only_the_shapes_it_draws(tmp_path, monkeypatch):
    """60 outside meshes, half of them non-convex: drafting scene 0 decomposes only drawn ones."""
    import trimesh

    from harness.assets import occluders
    from tests.assets.test_occluders import _l_shape

    rng = np.random.default_rng(0)
    for k in range(60):
        folder = tmp_path / "meshes" / ("crates" if k % 2 else "angles")
        folder.mkdir(parents=True, exist_ok=True)
        if k % 2:
            mesh = trimesh.creation.box(extents=rng.uniform(0.2, 0.5, 3))
        else:  # an L-shaped block, stretched: one non-convex piece
            mesh = _l_shape()
            mesh.apply_scale(rng.uniform(0.1, 0.25, 3))
        mesh.export(folder / f"shape_{k:02d}.obj")
    path = smoke_variant(tmp_path, "s", "occluders:\n  count: [1, 2]\n  source: {directory: meshes}\n")
    monkeypatch.setenv("ENVAWARE_CACHE", str(tmp_path / "cache"))
    calls = []
    real = occluders._decompose
    monkeypatch.setattr(occluders, "_decompose", lambda mesh, limit: calls.append(1) or real(mesh, limit))
    from harness.world.sampling import DraftDiscarded

    scenario = load_scenario(path)
    drawn: set[tuple[str, int]] = set()
    for draft in range(10):  # as scene_spec does, drafts are redrawn; stop once a non-convex one is drawn
        try:
            spec = draft_scene(scenario, 0, draft)
        except DraftDiscarded:
            continue
        assert all(o.parts for o in spec.occluders)
        drawn |= {(o.category, o.shape_id) for o in spec.occluders}
        if any(c == "angles" for c, _ in drawn):
            break
    assert any(c == "angles" for c, _ in drawn) and all(c in ("angles", "crates") for c, _ in drawn)
    # Decompositions only for drawn non-convex shapes (at most 2 per draft), never the folder's 30.
    assert 1 <= len(calls) <= 2 * (draft + 1) and len(calls) < 30, (drawn, draft, calls)
