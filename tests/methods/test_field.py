"""The occlusion field, its tie-free top-k selection, the PointNet encoder and the triplet loss."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import methods.envaware as envaware
from methods.envaware import PointNetEncoder, occlusion_field, select_field_points, triplet_loss


def _scene(seed: int, n: int = 400, n_target: int = 250):
    g = np.random.default_rng(seed)
    xyz = g.uniform(-1, 1, size=(n, 3))
    exclude = np.zeros(n, dtype=bool)
    exclude[:n_target] = True
    robot = np.array([-2.5, 0.3, 0.0])
    targets = xyz[g.choice(n_target, 12, replace=False)]
    return xyz, exclude, robot, targets


def test_field_is_zero_at_robot_and_target_and_the_cross_product_elsewhere():
    g = np.random.default_rng(0)
    robot, target = g.normal(size=3), g.normal(size=3)
    x = g.normal(size=(20, 3))
    assert np.allclose(occlusion_field(robot[None], robot, target), 0.0)
    assert np.allclose(occlusion_field(target[None], robot, target), 0.0)
    expected = np.cross(x - robot, x - target)
    assert np.allclose(occlusion_field(x, robot, target), expected)
    as_tensor = occlusion_field(torch.from_numpy(x), torch.from_numpy(robot), torch.from_numpy(target))
    assert isinstance(as_tensor, torch.Tensor)
    assert np.allclose(as_tensor.numpy(), expected)


def test_selection_keeps_the_smallest_field_magnitudes():
    xyz, exclude, robot, targets = _scene(1)
    index = select_field_points(xyz, exclude, robot, targets, k=20).numpy()
    assert index.shape == (len(targets), 20)
    for row, p in zip(index, targets, strict=True):
        norms = np.linalg.norm(np.cross(xyz - robot, xyz - p), axis=1)
        norms[exclude] = np.inf
        assert set(row) == set(np.argsort(norms, kind="stable")[:20])
        assert np.all(np.diff(norms[row]) >= 0)  # rows are ordered by |F|


def test_translating_scene_robot_and_target_together_leaves_the_selection_unchanged():
    xyz, exclude, robot, targets = _scene(2)
    shift = np.array([3.7, -1.25, 0.6])
    a = select_field_points(xyz, exclude, robot, targets, k=30)
    b = select_field_points(xyz + shift, exclude, robot + shift, targets + shift, k=30)
    assert torch.equal(a, b)


def test_target_points_are_never_selected_while_enough_others_exist():
    xyz, exclude, robot, _ = _scene(3, n=300, n_target=240)
    # target points sit exactly on the line from R to p: their field is zero, the smallest possible
    p = np.array([0.0, 0.0, 0.5])
    xyz[:240] = robot + np.linspace(0.05, 0.95, 240)[:, None] * (p - robot)
    index = select_field_points(xyz, exclude, robot, p[None], k=50).numpy()
    assert not exclude[index].any()
    # with fewer than k others, every other point is kept first, then the best target points
    few = exclude.copy()
    few[:290] = True
    index = select_field_points(xyz, few, robot, p[None], k=50).numpy()[0]
    assert set(index[:10]) == set(np.flatnonzero(~few))
    assert few[index[10:]].all() and len(set(index)) == 50


def test_ties_are_broken_by_point_index():
    robot = np.array([0.0, 0.0, 0.0])
    p = np.array([1.0, 0.0, 0.0])
    # eight points at distance 0.5 from the line R-p (equal |F| exactly), two far ones
    ring = [
        (0.25, 0.5, 0.0),
        (0.25, -0.5, 0.0),
        (0.25, 0.0, 0.5),
        (0.25, 0.0, -0.5),
        (0.75, 0.5, 0.0),
        (0.75, -0.5, 0.0),
        (0.75, 0.0, 0.5),
        (0.75, 0.0, -0.5),
    ]
    xyz = np.array([(0.5, 2.0, 0.0), *ring, (0.5, 0.0, 3.0)])
    norms = np.linalg.norm(np.cross(xyz - robot, xyz - p), axis=1)
    assert len(set(norms[1:9])) == 1
    index = select_field_points(xyz, np.zeros(len(xyz), bool), robot, p[None], k=3).numpy()[0]
    assert list(index) == [1, 2, 3]
    # duplicates of one point: the lower indices win, whatever the order of the rest
    dup = np.concatenate([xyz, xyz[[1, 1, 1]]])
    index = select_field_points(dup, np.zeros(len(dup), bool), robot, p[None], k=9).numpy()[0]
    assert list(index) == list(range(1, 9)) + [10]


def test_nearest_mode_ranks_by_distance_to_the_target_point():
    xyz, exclude, robot, targets = _scene(4)
    index = select_field_points(xyz, exclude, robot, targets, k=10, mode="nearest").numpy()
    for row, p in zip(index, targets, strict=True):
        d = np.linalg.norm(xyz - p, axis=1)
        d[exclude] = np.inf
        assert set(row) == set(np.argsort(d)[:10])


def test_chunked_selection_equals_unchunked():
    xyz, exclude, robot, targets = _scene(5)
    whole = select_field_points(xyz, exclude, robot, targets, k=25, budget=1 << 30)
    chunked = select_field_points(xyz, exclude, robot, targets, k=25, budget=len(xyz) * 2)
    assert torch.equal(whole, chunked)


def test_selection_for_ten_thousand_targets_of_a_ten_thousand_point_cloud_stays_in_budget(monkeypatch):
    g = np.random.default_rng(6)
    xyz = torch.from_numpy(g.uniform(-1, 1, size=(10_000, 3)).astype(np.float32))
    exclude = torch.zeros(10_000, dtype=torch.bool)
    exclude[:7000] = True
    biggest = []
    keys = envaware._keys

    def spy(points, robot, target, mode):
        out = keys(points, robot, target, mode)
        biggest.append(out.numel())
        return out

    monkeypatch.setattr(envaware, "_keys", spy)
    index = select_field_points(xyz, exclude, torch.tensor([-2.5, 0.0, 0.0]), xyz, k=50)
    assert index.shape == (10_000, 50)
    assert max(biggest) <= envaware.SELECTION_BUDGET  # never an N x N (x 3) tensor
    assert not exclude[index].any()


def test_triplet_loss_matches_its_definition():
    a = torch.tensor([[0.0, 0.0], [1.0, 1.0]])
    p = torch.tensor([[1.0, 0.0], [1.0, 1.0]])
    n = torch.tensor([[0.0, 3.0], [1.0, 2.0]])
    # row 0: |a-p|^2 = 1, |a-n|^2 = 9 -> max(0, 1 - 9 + 2) = 0; row 1: 0 - 1 + 2 = 1
    assert float(triplet_loss(a, p, n, margin=2.0)) == pytest.approx(0.5)
    assert float(triplet_loss(a, p, n, margin=10.0)) == pytest.approx(((1 - 9 + 10) + (0 - 1 + 10)) / 2)


def test_pointnet_encoder_is_permutation_invariant():
    torch.manual_seed(0)
    enc = PointNetEncoder(3, 16, conv=(8, 16, 32), fc=(32, 16)).eval()
    x = torch.randn(4, 50, 3)
    perm = torch.randperm(50)
    with torch.no_grad():
        a, b = enc(x), enc(x[:, perm])
    assert a.shape == (4, 16)
    assert torch.allclose(a, b, atol=1e-5)


def test_default_encoder_has_the_released_widths():
    enc = PointNetEncoder()
    assert enc.input_transform.k == 3 and enc.feature_transform.k == 64
    linears = [m for m in enc.fc if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [(1024, 512), (512, 256), (256, 128)]


@pytest.mark.parametrize("ties", [False, True])
def test_top_k_fast_path_equals_the_tie_breaking_path(ties):
    g = torch.Generator().manual_seed(3)
    for _ in range(60):
        n = int(torch.randint(2, 200, (1,), generator=g))
        k = int(torch.randint(1, n + 1, (1,), generator=g))
        values = (
            torch.randint(0, 4, (6, n), generator=g).double()
            if ties
            else torch.rand(6, n, generator=g, dtype=torch.float64)
        )
        assert torch.equal(envaware._smallest_k(values, k), envaware._smallest_k_ties(values, k))


def test_selection_with_one_robot_for_all_queries_equals_per_query_robots():
    g = np.random.default_rng(4)
    xyz = g.uniform(-1, 1, (500, 3)).astype(np.float32)
    exclude = np.zeros(500, dtype=bool)
    targets = g.uniform(-1, 1, (40, 3))
    robot = np.array([-2.0, 0.5, 0.0])
    shared = select_field_points(xyz, exclude, robot, targets, 20)
    # A robot row that differs by nothing but identity still takes the per-query path.
    per_query = torch.cat(
        [select_field_points(xyz, exclude, robot, targets[i : i + 1], 20) for i in range(len(targets))]
    )
    assert torch.equal(shared, per_query)


def test_the_released_triplet_uses_plain_distances_with_the_margin():
    """a = 0, p at 1, n at 1.5 on one axis: squared distances 1 and 2.25, plain 1 and 1.5 (margin 2)."""
    a, p, n = torch.zeros(1, 2), torch.tensor([[0.0, 1.0]]), torch.tensor([[0.0, 1.5]])
    assert float(triplet_loss(a, p, n)) == pytest.approx(1 - 2.25 + 2)
    assert float(triplet_loss(a, p, n, distance="plain")) == pytest.approx(1 - 1.5 + 2, abs=1e-5)
    far = torch.tensor([[0.0, 4.0]])  # |a - n| = 4 > |a - p| + margin: no loss either way
    assert float(triplet_loss(a, p, far, distance="plain")) == 0.0 == float(triplet_loss(a, p, far))
    with pytest.raises(ValueError, match="allowed: squared, plain"):
        triplet_loss(a, p, n, distance="cosine")


def test_the_raised_robot_moves_the_field_selection_to_the_line_from_above_the_robot():
    """R at the origin, p = (1, 0, 0.5): the point on the segment R-p has the smallest |F| with the paper's
    R; raised by 1 m (the released code's R + (0, 0, 1)) the point on the segment from (0, 0, 1) to p does."""
    from methods.data import make_cloud, sample_batch, scene_batch
    from methods.envaware import RELEASED, EnvAwareNet
    from tests.methods.conftest import TINY_BACKBONE, tiny_model_config

    g = np.random.default_rng(0)
    target = np.array([[1.0, 0.0, 0.5]]) + g.normal(0, 0.01, size=(8, 3))
    target[0] = [1.0, 0.0, 0.5]
    on_line, above = [0.5, 0.0, 0.25], [0.5, 0.0, 0.75]
    filler = g.uniform([3, -1, 0], [4, 1, 1], size=(80, 3))
    xyz = np.vstack([target, [on_line, above], filler]).astype(np.float32)
    on_target = np.arange(len(xyz)) < len(target)
    cloud, _ = make_cloud("s", xyz, on_target, config=TINY_BACKBONE)
    scene = scene_batch([cloud], "cpu")
    samples = sample_batch(scene, np.array([0]), np.array([0]), np.zeros((1, 3)))
    chosen = {}
    for raise_m in (0.0, RELEASED["field_robot_raise"]):
        config = {**tiny_model_config("ours"), "k": 1, "field_robot_raise": raise_m}
        net = EnvAwareNet.build(config, fresh=True)
        field = net.prepare(scene, samples)["field"][0, 0].numpy()
        robot = np.array([0.0, 0.0, raise_m])
        for name, point in (("on_line", on_line), ("above", above)):
            if np.allclose(
                field,
                occlusion_field(
                    np.array(point) - cloud.centre, robot - cloud.centre, target[0] - cloud.centre
                ),
                atol=1e-5,
            ):
                chosen[raise_m] = name  # fmt: skip
    assert chosen == {0.0: "on_line", 1.0: "above"}


def test_the_released_variant_is_the_paper_config_with_the_two_switches():
    from methods.envaware import RELEASED, OursReleased
    from methods.registry import method_class

    paper = method_class("ours").default_model_config()
    assert "triplet_distance" not in paper and "field_robot_raise" not in paper  # shipped configs unchanged
    assert OursReleased.default_model_config() == {**paper, **RELEASED}
