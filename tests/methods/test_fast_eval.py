"""The fast evaluation path (folded BatchNorm, ReLU after the max, fused gathers) scores as before."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from harness.bench.training import synthetic_observation
from harness.evaluation.run import CHECKPOINTS, load_method
from methods import backbone
from methods.backbone import SharedMLP, reference_eval
from methods.network import FeatureTable
from methods.registry import METHODS

LEARNED = [name for name, row in METHODS.items() if row.needs_training]
TOLERANCE = 1e-5


def _randomise_batchnorm(module: torch.nn.Module, seed: int) -> None:
    """Running statistics and affine weights far from the identity, negative scales included."""
    g = torch.Generator().manual_seed(seed)
    for m in module.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            c = m.num_features
            m.running_mean.copy_(torch.randn(c, generator=g))
            m.running_var.copy_(torch.rand(c, generator=g) * 2 + 0.1)
            m.weight.data.copy_(torch.randn(c, generator=g))
            m.bias.data.copy_(torch.randn(c, generator=g))


@pytest.mark.parametrize("block_rows", [1024, 7, 10**6])
@pytest.mark.parametrize("last_activation", [True, False])
def test_shared_mlp_fast_path_matches_layer_by_layer(last_activation, block_rows, monkeypatch):
    # The widest layer is pooled in blocks of sets (POOL_BLOCK_ROWS rows): blocks that do not divide
    # the sets, one set per block and a single block all give the layer-by-layer maximum.
    monkeypatch.setattr(backbone, "POOL_BLOCK_ROWS", block_rows)
    torch.manual_seed(0)
    mlp = SharedMLP([6, 32, 64, 128], last_activation=last_activation)
    _randomise_batchnorm(mlp, 1)
    mlp.eval()
    x = torch.randn(4, 50, 20, 6)
    with torch.no_grad():
        fast, fast_pool = mlp(x), mlp.max_pool(x, dim=2)
        with reference_eval():
            ref, ref_pool = mlp(x), mlp.max_pool(x, dim=2)
    assert torch.allclose(fast, ref, atol=TOLERANCE, rtol=TOLERANCE)
    assert torch.allclose(fast_pool, ref_pool, atol=TOLERANCE, rtol=TOLERANCE)
    assert torch.equal(ref_pool, mlp.layers(x.reshape(-1, 6)).reshape(4, 50, 20, -1).max(dim=2).values)
    with torch.no_grad():  # pooling over another axis than the one before the channels
        other = mlp.max_pool(x, dim=1)
        with reference_eval():
            assert torch.allclose(other, mlp.max_pool(x, dim=1), atol=TOLERANCE, rtol=TOLERANCE)


def test_training_mode_takes_the_layer_by_layer_path():
    mlp = SharedMLP([3, 8, 8]).train()
    x = torch.randn(2, 10, 3)
    assert torch.equal(mlp(x), mlp.layers(x.reshape(-1, 3)).reshape(2, 10, 8))


def test_weighted_gather_matches_gather_then_sum():
    g = torch.Generator().manual_seed(0)
    feats = torch.randn(2 * 100, 16, generator=g)
    table = FeatureTable.dense(feats.view(2, 100, 16))
    cloud = torch.tensor([0, 1, 1]).view(3, 1, 1).expand(3, 7, 3)
    point = torch.randint(0, 100, (3, 7, 3), generator=g)
    weight = torch.rand(3, 7, 3, generator=g)
    expected = (table(cloud, point) * weight.unsqueeze(-1)).sum(dim=-2)
    assert torch.allclose(table.weighted(cloud, point, weight), expected, atol=1e-6)


@pytest.mark.parametrize("name", LEARNED)
def test_shipped_method_scores_equal_on_both_paths(name):
    if not (CHECKPOINTS / f"{name}_push.pt").is_file():
        pytest.fail(f"shipped checkpoint {name}_push.pt missing (checkpoints/README.md)")
    method, _, missing = load_method(name, "push", str(CHECKPOINTS))
    assert missing is None, missing
    obs = synthetic_observation(5, n=3000)
    points = np.arange(60, 3000, 15)
    robot = np.array([-2.0, 0.4, 0.0])

    def scores() -> np.ndarray:
        method._score_cache = method._feature_cache = None  # recompute, not the memo
        return method.score(obs, robot, "push", points)

    fast = scores()
    with reference_eval():
        ref = scores()
    assert np.max(np.abs(fast - ref)) <= TOLERANCE, np.max(np.abs(fast - ref))


def test_o2o_pool_with_several_robot_bases_matches_reference(monkeypatch):
    # Dense scoring has one R (the fast path broadcasts it); a validation batch mixes bases.
    from methods.data import make_cloud, sample_batch, scene_batch
    from methods.o2o import O2ONet

    monkeypatch.setattr(O2ONet, "pool_block_rows", 2500)  # two samples of 1000 robot points a block
    torch.manual_seed(0)
    net = O2ONet.build(O2ONet.default_config("o2o"), fresh=True)
    _randomise_batchnorm(net, 3)
    net.eval()
    obs = synthetic_observation(9, n=3000)
    scene = scene_batch([make_cloud("score", obs.xyz, obs.on_target, num_points=3000)[0]], "cpu")
    points = np.arange(0, 3000, 300)
    robots = np.array([[-2.0, 0.4, 0.0], [-1.5, -0.6, 0.0]])[np.arange(len(points)) % 2]
    samples = sample_batch(scene, np.zeros(len(points), dtype=np.int64), points, robots)
    with torch.no_grad():
        fast = net(scene, samples).logits
        with reference_eval():
            ref = net(scene, samples).logits
    assert torch.allclose(fast, ref, atol=TOLERANCE, rtol=TOLERANCE), (fast - ref).abs().max()


def test_o2o_neighbours_equal_scipy():
    from scipy.spatial import cKDTree

    from methods.data import make_cloud, scene_batch
    from methods.o2o import _knn_kdtree, place_robot, robot_surface_points

    obs = synthetic_observation(7, n=3000)
    cloud, _ = make_cloud("score", obs.xyz, obs.on_target, num_points=3000)
    scene = scene_batch([cloud], "cpu")
    rng = np.random.default_rng(0)
    robot = np.array([-2.0, 0.4, 0.0])
    placed = place_robot(robot_surface_points(300), robot[None])[0]
    xyz = scene.xyz_np[0]  # the network frame
    targets = xyz[rng.choice(len(xyz), 40)]
    moved = (placed[None] + (targets - robot)[:, None]).astype(np.float32)
    index, weight = _knn_kdtree(scene, np.zeros(40, dtype=np.int64), moved)
    dist, expected = cKDTree(xyz).query(moved.reshape(-1, 3), k=3)
    assert np.array_equal(index.reshape(-1, 3), expected)
    recip = 1.0 / (dist + 1e-8)
    assert np.allclose(weight.reshape(-1, 3), recip / recip.sum(axis=1, keepdims=True), atol=1e-7)
