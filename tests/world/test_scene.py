"""Building real scenes in SAPIEN PhysX: settled, observed, labelled, reproducible."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from harness.scenario import load_scenario
from harness.world.observation import Observation
from harness.world.scene import build_world, scene_spec
from tests.conftest import ROOT, SCENARIOS

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def smoke():
    return load_scenario(SCENARIOS / "smoke.yaml")


@pytest.fixture(scope="module")
def built(smoke):
    spec, world = scene_spec(smoke, 0, keep_world=True)
    obs = world.observe()
    yield spec, world, obs
    world.close()


def test_scene_is_settled_and_labelled(built, smoke):
    spec, world, obs = built
    assert spec.settled
    assert 1 <= len(spec.occluders) <= 2
    assert len(obs) == smoke.camera.points
    assert obs.movable.any() and obs.handle.any(), "target points carry movable and handle flags"
    assert (obs.occluder >= 0).any()
    # Flags agree with the asset's own link semantics.
    for link_index in np.unique(obs.link[obs.link >= 0]):
        name = obs.link_names[link_index]
        assert world.model.links[name].movable == bool(obs.movable[obs.link == link_index].all())
    assert np.allclose(np.linalg.norm(obs.normal, axis=1), 1.0, atol=1e-4)
    # Normals face the camera.
    to_camera = np.asarray(spec.camera.eye) - obs.xyz
    assert np.all(np.einsum("ij,ij->i", obs.normal, to_camera) > 0)


def test_ray_cast_agrees_with_physx_raycast(built):
    """The camera sees what the physics holds: PhysX's own raycast hits the same points."""
    spec, world, obs = built
    eye = np.asarray(spec.camera.eye, dtype=np.float32)
    rng = np.random.default_rng(0)
    picks = rng.choice(len(obs), size=40, replace=False)
    agree = 0
    for i in picks:
        direction = obs.xyz[i] - eye
        distance = float(np.linalg.norm(direction))
        hit = world.px.raycast(eye, direction / distance, distance + 0.05)
        if hit is not None and np.linalg.norm(np.asarray(hit.position) - obs.xyz[i]) < 2e-3:
            agree += 1
    assert agree >= 38  # PhysX convex hulls may differ from the pieces by a hair at silhouettes


def test_rebuild_from_spec_gives_identical_cloud(built):
    spec, world, obs = built
    again = build_world(spec)
    try:
        obs2 = again.observe()
    finally:
        again.close()
    assert np.array_equal(obs.xyz, obs2.xyz) and np.array_equal(obs.segment, obs2.segment)


def test_cloud_does_not_depend_on_the_last_bits_of_the_ray_hits(built, smoke):
    """Another host's embree may return hits that differ in their last bits; the cloud must not move.

    Every hit coordinate and normal is nudged by a few ulps in random directions (what a different
    SIMD path does); the sampled cloud, its labels and the labelled points drawn from it are the same.
    """
    from harness.interaction.points import DistinctPoints
    from harness.world import camera

    spec, world, obs = built
    hits = camera.ray_cast(world.labelled_meshes(), spec.camera)
    rng = np.random.default_rng(0)
    nudged = dict(hits)
    for key in ("xyz", "normal"):
        steps = rng.integers(-4, 5, size=hits[key].shape)
        nudged[key] = hits[key] + steps * np.spacing(hits[key])
        assert not np.array_equal(nudged[key], hits[key])
    a = camera.sample(hits, spec.camera, world.link_names)
    b = camera.sample(nudged, spec.camera, world.link_names)
    assert np.array_equal(a.xyz, obs.xyz) and np.array_equal(a.xyz, b.xyz)
    assert np.array_equal(a.normal, b.normal)
    for key in ("segment", "link", "occluder"):
        assert np.array_equal(getattr(a, key), getattr(b, key))
    for task in ("push", "pull"):
        picks = []
        for o in (a, b):
            drawer = DistinctPoints(o, task, handle_fraction=smoke.evaluation.handle_fraction)
            picks.append(
                [drawer.draw(np.random.default_rng(j)) for j in range(smoke.evaluation.points_per_scene)]
            )
        assert picks[0] == picks[1]


def test_occluders_on_stands_are_seen_and_simulated_with_their_stand(tmp_path):
    """A tabletop object sized by reach stands on a box: the camera sees it and PhysX holds it."""
    from tests.conftest import smoke_variant

    path = smoke_variant(
        tmp_path,
        "stands",
        "name: stands\noccluders:\n  size: reach\n  categories: [jar, kettle]\n"
        "  reach: [1.0, 1.0]\n  exact_count: true\n"
        "  scale_by_category: {jar: [0.3, 0.35], kettle: [0.3, 0.35]}\n",
    )
    scenario = load_scenario(path)
    spec, world = scene_spec(scenario, 0, keep_world=True)
    try:
        top = world.model.movable_top()
        assert spec.occluders and all(o.stand > 0 for o in spec.occluders)
        for k in range(len(spec.occluders)):
            pieces = [m.mesh for m in world.labelled_meshes() if m.occluder == k]
            assert abs(max(p.bounds[1][2] for p in pieces) - top) < 0.02  # top where reach put it
            assert min(p.bounds[0][2] for p in pieces) < 0.01  # the stand reaches the ground
            shapes = (
                world.env.occluders[k]
                ._objs[0]
                .find_component_by_type(__import__("sapien").physx.PhysxRigidDynamicComponent)
                .collision_shapes
            )
            assert len(shapes) == len(pieces) <= 17  # at most 16 pieces and the stand
    finally:
        world.close()


def test_scene_cli_is_byte_identical(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "harness",
                "scene",
                "scenarios/smoke.yaml",
                "--index",
                "1",
                "--save",
                str(out),
                "--rerun",
                str(out / "scene.rrd"),
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 0, proc.stderr
        outs.append(out)
    assert (outs[0] / "cloud.npz").read_bytes() == (outs[1] / "cloud.npz").read_bytes()
    assert (outs[0] / "scene.json").read_bytes() == (outs[1] / "scene.json").read_bytes()
    cloud = Observation.load(outs[0] / "cloud.npz")
    assert cloud.xyz.dtype == np.float32 and cloud.xyz.shape[1] == 3
    from harness.recording import entity_paths

    paths = entity_paths(outs[0] / "scene.rrd")
    assert "/world/scenes/1/cloud" in paths and "/world/scenes/1/robots" in paths


def test_bad_scene_index(smoke):
    from harness.errors import HarnessError

    with pytest.raises(HarnessError, match="out of range"):
        scene_spec(smoke, 99)
