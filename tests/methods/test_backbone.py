"""PointNet++ backbone: the layers of docs/PROTOCOL.md section 8, equivariance, cached = naive grouping."""

from __future__ import annotations

import numpy as np
import torch

from harness.bench.training import NaiveBackbone, naive_grouping
from methods.backbone import (
    PAPER_BACKBONE,
    Grouping,
    PointNet2Seg,
    bbox_centre,
    precompute_grouping,
    stack_groupings,
)


def _cloud(seed: int, n: int) -> np.ndarray:
    xyz = np.random.default_rng(seed).uniform(-0.6, 0.6, size=(n, 3)).astype(np.float32)
    return (xyz - bbox_centre(xyz)).astype(np.float32)


def _net(seed: int = 0) -> PointNet2Seg:
    torch.manual_seed(seed)
    return PointNet2Seg(PAPER_BACKBONE).eval()


def _dense(net: PointNet2Seg, clouds: list[np.ndarray]) -> torch.Tensor:
    with torch.no_grad():
        return net(
            torch.from_numpy(np.stack(clouds)), stack_groupings([precompute_grouping(c) for c in clouds])
        )


def test_default_layers_are_the_spec_configuration():
    assert [(s.npoint, s.radius, s.nsample, s.mlp) for s in PAPER_BACKBONE.sa] == [
        (1024, 0.1, 32, (32, 32, 64)),
        (256, 0.2, 32, (64, 64, 128)),
        (64, 0.4, 32, (128, 128, 256)),
        (16, 0.8, 32, (256, 256, 512)),
    ]
    net = PointNet2Seg()

    def widths(mlp):
        return [(m.in_features, m.out_features) for m in mlp.layers if isinstance(m, torch.nn.Linear)]

    assert [widths(m) for m in net.sa] == [
        [(6, 32), (32, 32), (32, 64)],
        [(67, 64), (64, 64), (64, 128)],
        [(131, 128), (128, 128), (128, 256)],
        [(259, 256), (256, 256), (256, 512)],
    ]
    assert [widths(m) for m in net.fp] == [
        [(768, 256), (256, 256)],
        [(384, 256), (256, 256)],
        [(320, 256), (256, 128)],
        [(131, 128), (128, 128), (128, 128)],
    ]
    assert widths(net.head) == [(128, 128)]
    assert any(isinstance(m, torch.nn.BatchNorm1d) for m in net.head.layers)


def test_output_is_per_point_and_permutation_equivariant():
    xyz = _cloud(0, 1500)
    perm = np.concatenate([[0], 1 + np.random.default_rng(1).permutation(1499)])  # point 0 stays first
    net = _net()
    a = _dense(net, [xyz])[0]
    b = _dense(net, [xyz[perm]])[0]
    assert a.shape == (1500, 128)
    assert torch.allclose(a[perm], b, atol=1e-4)


def test_cached_grouping_forward_equals_the_naive_forward():
    xyz = _cloud(2, 2000)
    net = _net()
    query = (torch.zeros(40, dtype=torch.long), torch.arange(40) * 50)
    with torch.no_grad():
        cached = net(torch.from_numpy(xyz[None]), stack_groupings([precompute_grouping(xyz)]), query)
        naive = NaiveBackbone(net)(torch.from_numpy(xyz[None]), query)
    assert torch.allclose(cached, naive, atol=1e-5)
    grouping = precompute_grouping(xyz)
    reference = naive_grouping(torch.from_numpy(xyz))
    for mine, theirs in zip(grouping.neighbours, reference.neighbours, strict=True):
        assert np.array_equal(mine, theirs[0].numpy())


def test_query_points_equal_dense_features_and_batches_equal_single_clouds():
    clouds = [_cloud(3, 1200), _cloud(4, 1200)]
    net = _net()
    dense = _dense(net, clouds)
    single = _dense(net, clouds[1:])[0]
    assert torch.allclose(dense[1], single, atol=1e-5)
    cloud = torch.tensor([0, 0, 1, 1])
    point = torch.tensor([5, 700, 5, 1199])
    with torch.no_grad():
        queried = net(
            torch.from_numpy(np.stack(clouds)),
            stack_groupings([precompute_grouping(c) for c in clouds]),
            (cloud, point),
        )
    assert torch.allclose(queried, dense[cloud, point], atol=1e-5)


def test_grouping_round_trips_through_npz(tmp_path):
    g = precompute_grouping(_cloud(5, 700))
    path = tmp_path / "g.npz"
    g.save(path)
    back = Grouping.load(path)
    assert back.n_points == 700 and back.signature == g.signature
    for name in ("centroids", "neighbours", "interp_index", "interp_weight"):
        for a, b in zip(getattr(g, name), getattr(back, name), strict=True):
            assert np.array_equal(a, b)


def test_small_clouds_keep_every_point_at_oversized_levels():
    g = precompute_grouping(_cloud(6, 300))
    assert [len(c) for c in g.centroids] == [300, 256, 64, 16]
    assert all(n.shape[1] == 32 for n in g.neighbours)
    assert all(np.allclose(w.sum(axis=1), 1.0, atol=1e-5) for w in g.interp_weight)
