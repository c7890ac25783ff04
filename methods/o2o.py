"""O2O-Afford with the robot as the second object (O2O) and its multi-occluder variant (O2O-M).

docs/PROTOCOL.md section 8: 1000 points on the Panda's surface in its rest pose at R
(``panda_surface_points`` + ``base_to_world``) go through a small PointNet++ that gives per-point
and global robot features. A copy of the robot points is translated to the target point p
(by p - R: the base lands on p), the scene's per-point features are interpolated at them (3-NN,
inverse distance), concatenated with the robot's per-point features and max-pooled by a
PointNet (shared MLP 256 -> 128 -> 128). The head is MLP(3F -> F -> 1) on [scene feature at p,
robot global feature, pooled feature], F = 128.

Our choices (the paper leaves them open; docs/PROTOCOL.md section 10):

- Robot PointNet++ (:data:`ROBOT_BACKBONE`): SA (256, r 0.1, 32, [32,32,64]), (64, r 0.25,
  32, [64,64,128]); FP [128,128], [128,128,128]; head 128; input xyz (and xyz as features) of
  the robot points at R in the network frame, so its features carry where R is. The global
  feature is the max-pool of the last SA level (128-d). The sampling and grouping of the robot
  points are computed once in the robot base frame (they are invariant under the rigid motion
  that places the robot at R).
- "Translated to p" is read as moving the robot's base from R to p (every point by p - R).
- The pooling PointNet's first layer acts on [scene feature, robot feature]; being linear it is
  applied to the scene features before the interpolation (the same numbers, far fewer
  operations in dense scoring).
- Identical class for O2O and O2O-M; they differ only in their training data (registry).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from methods import backbone
from methods.backbone import (
    BackboneConfig,
    GroupingBatch,
    PointNet2Seg,
    SALevel,
    precompute_grouping,
    stack_groupings,
)
from methods.data import SampleBatch, SceneBatch
from methods.learned import LearnedMethod
from methods.network import MLP, AffordanceNet, FeatureTable, NetOutput

ROBOT_POINTS = 1000
ROBOT_BACKBONE = BackboneConfig(
    sa=(SALevel(256, 0.1, 32, (32, 32, 64)), SALevel(64, 0.25, 32, (64, 64, 128))),
    fp=((128, 128), (128, 128, 128)),
    feat_dim=128,
)
"""The small PointNet++ over the robot's surface points."""


def robot_surface_points(n: int = ROBOT_POINTS) -> np.ndarray:
    """``n`` points on the Panda's surface in its ready pose, robot base frame (cached on disk)."""
    from harness.world.robot import panda_surface_points

    return np.asarray(panda_surface_points(n), dtype=np.float32)


def place_robot(surface: np.ndarray, robot_world: np.ndarray) -> np.ndarray:
    """(U, n, 3) world points of the robot surface at each base position R (facing the target)."""
    from harness.world.robot import base_to_world

    return np.stack([base_to_world(surface, r) for r in np.asarray(robot_world).reshape(-1, 3)]).astype(
        np.float32
    )


class O2ONet(AffordanceNet):
    """Scene PointNet++ + robot PointNet++ + interpolation at the translated robot + pooling PointNet."""

    score_chunk = 1024
    context_name = "pooled robot-point feature"
    pool_chunk = 32
    """Samples per pooling pass outside training (bounds the (samples x robot points x F) tensors)."""
    pool_block_rows = 16384
    """Rows (samples x robot points) per block of the fast pooling path: 16 samples of 1 000 points.
    At 2 threads on an idle machine 1-, 4- and 16-sample blocks scored a 10 000-point scene in the
    same time (19-21 s); with 1-sample blocks (5 small parallel regions per sample) and other
    processes on the two cores, dense scoring took 1.5-2x as long as with unblocked pooling."""

    def __init__(self, config: dict[str, Any], robot_surface: np.ndarray | None = None):
        super().__init__(config)
        self.backbone = PointNet2Seg(BackboneConfig.from_dict(config["backbone"]))
        self.robot_net = PointNet2Seg(BackboneConfig.from_dict(config["robot_backbone"]))
        feat = self.backbone.feat_dim
        if self.robot_net.feat_dim != feat or self.robot_net.global_dim != feat:
            raise ValueError("the robot PointNet++ must give F-dimensional per-point and global features")
        n = int(config["robot_points"])
        surface = np.zeros((n, 3), dtype=np.float32) if robot_surface is None else robot_surface
        if surface.shape != (n, 3):
            raise ValueError(f"robot surface must be ({n}, 3), got {surface.shape}")
        self.register_buffer(
            "robot_surface", torch.from_numpy(np.ascontiguousarray(surface, dtype=np.float32))
        )
        hidden = int(config["pool_hidden"])
        self.pool_scene = nn.Linear(feat, hidden, bias=False)
        self.pool_robot = nn.Linear(feat, hidden, bias=False)
        self.pool_rest = nn.Sequential(
            nn.BatchNorm1d(hidden),
            nn.ReLU(inplace=True),
            nn.Linear(hidden, hidden, bias=False),
            nn.BatchNorm1d(hidden),
            nn.ReLU(inplace=True),
        )
        self.mlp = MLP([3 * feat, feat, 1])
        self._robot_grouping: tuple[int, GroupingBatch] | None = None

    @classmethod
    def default_config(cls, method_name: str) -> dict[str, Any]:
        """1000 robot points, :data:`ROBOT_BACKBONE`, pooling width 128."""
        return {
            **super().default_config(method_name),
            "robot_backbone": ROBOT_BACKBONE.to_dict(),
            "robot_points": ROBOT_POINTS,
            "pool_hidden": 128,
        }

    @classmethod
    def build(cls, config: dict[str, Any], *, fresh: bool) -> O2ONet:
        """A fresh network samples the Panda's surface; a loaded one gets it from the checkpoint."""
        surface = robot_surface_points(int(config["robot_points"])) if fresh else None
        return cls(config, surface)

    def _grouping(self, count: int) -> GroupingBatch:
        """The robot grouping (computed once from the surface in the base frame), for ``count`` copies."""
        version = self.robot_surface._version  # bumped by load_state_dict's in-place copy
        if self._robot_grouping is None or self._robot_grouping[0] != version:
            g = precompute_grouping(self.robot_surface.cpu().numpy(), self.robot_net.config)
            self._robot_grouping = (version, stack_groupings([g], self.robot_surface.device))
        one = self._robot_grouping[1]

        def rep(ts: list[Tensor]) -> list[Tensor]:
            return [t.expand(count, *t.shape[1:]) for t in ts]

        return GroupingBatch(
            rep(one.centroids), rep(one.neighbours), rep(one.interp_index), rep(one.interp_weight)
        )

    def _apply(self, fn: Callable[[Tensor], Tensor], recurse: bool = True) -> O2ONet:
        """nn.Module's hook behind ``.to()``/``.cuda()``: the cached robot grouping follows the device."""
        self._robot_grouping = None
        return super()._apply(fn, recurse)

    def prepare(self, scene: SceneBatch, samples: SampleBatch) -> dict[str, Any]:
        """Robot points at R per distinct (cloud, R), and the 3-NN of the translated robot in the cloud."""
        slot = samples.slot.cpu().numpy()
        keyed = np.concatenate([slot[:, None].astype(np.float64), samples.robot_world], axis=1)
        unique, inverse = np.unique(keyed, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        surface = self.robot_surface.cpu().numpy()
        placed = place_robot(surface, unique[:, 1:])  # (U, n, 3) world
        placed -= scene.centre[unique[:, 0].astype(np.int64)][:, None, :].astype(np.float32)
        target = samples.target.cpu().numpy()
        robot = samples.robot.cpu().numpy()
        moved = placed[inverse] + (target - robot)[:, None, :]  # (S, n, 3): base moved from R to p
        if scene.device.type == "cuda":
            index, weight = _knn_torch(scene, slot, torch.from_numpy(moved).to(scene.device))
        else:
            index, weight = _knn_kdtree(scene, slot, moved)
        device = scene.device
        return {
            "robot_xyz": torch.from_numpy(placed).to(device),
            "robot_of_sample": torch.from_numpy(inverse.astype(np.int64)).to(device),
            "nn_index": torch.as_tensor(index).to(device),
            "nn_weight": torch.as_tensor(weight).to(device),
        }

    def needed_points(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any]
    ) -> tuple[Tensor, Tensor]:
        """The target points and the scene neighbours of every translated robot point."""
        nn_index = prep["nn_index"]
        slot = samples.slot.view(-1, 1, 1).expand_as(nn_index)
        return torch.cat([samples.slot, slot.reshape(-1)]), torch.cat([samples.point, nn_index.reshape(-1)])

    def head(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> NetOutput:
        """MLP on [scene feature at p, robot global feature, pooled interaction feature]."""
        xyz = prep["robot_xyz"]
        robot_points, robot_global = self.robot_net(xyz, self._grouping(len(xyz)), return_global=True)
        which = prep["robot_of_sample"]
        pooled = prep.get("context")
        if pooled is None:
            pooled = self._pooled(samples, prep, table, robot_points)
        x = torch.cat([table(samples.slot, samples.point), robot_global[which], pooled], dim=-1)
        return NetOutput(self.mlp(x).squeeze(-1))

    def context(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> Tensor:
        """The pooled feature of the robot's points translated to p (scene features interpolated there)."""
        xyz = prep["robot_xyz"]
        return self._pooled(samples, prep, table, self.robot_net(xyz, self._grouping(len(xyz))))

    def _pooled(
        self, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable, robot_points: Tensor
    ) -> Tensor:
        which = prep["robot_of_sample"]
        scene_part = table.mapped(self.pool_scene, key="o2o.pool_scene")
        robot_part = self.pool_robot(robot_points)
        step = len(samples) if self.training else self.pool_chunk
        pooled = torch.cat(
            [
                self._pool(
                    scene_part,
                    robot_part,
                    samples.slot[i : i + step],
                    which[i : i + step],
                    prep["nn_index"][i : i + step],
                    prep["nn_weight"][i : i + step],
                )
                for i in range(0, len(samples), max(1, step))
            ]
        )
        return pooled

    def _pool(
        self,
        scene_part: FeatureTable,
        robot_part: Tensor,
        slot: Tensor,
        which: Tensor,
        nn_index: Tensor,
        nn_weight: Tensor,
    ) -> Tensor:
        """Max-pooled PointNet over [interpolated scene feature, robot feature] of each robot point."""
        slot = slot.view(-1, 1, 1).expand_as(nn_index)
        s, n = nn_index.shape[:2]
        if self.training or not backbone.fast_eval():
            gathered = scene_part(slot, nn_index)  # (s, n, 3, H)
            interp = torch.bmm(nn_weight.reshape(s * n, 1, 3), gathered.reshape(s * n, 3, -1)).view(s, n, -1)
            h = interp + robot_part[which]
            shape = h.shape
            return self.pool_rest(h.reshape(-1, shape[-1])).reshape(shape).max(dim=1).values
        # Evaluation: the first BatchNorm's scale folded into both tables (the interpolation
        # weights sum to 1, so its shift goes with the robot's), the second BatchNorm folded into
        # its linear layer, one fused weighted gather (no (s, n, 3, H) tensor), and the samples
        # taken in blocks whose (points x H) products stay in cache; the bias and the last ReLU
        # come after the max (rounding and ReLU are monotone): the same numbers within float32
        # rounding.
        bn1, _, linear, bn2, _ = self.pool_rest
        scale1 = bn1.weight * torch.rsqrt(bn1.running_var + bn1.eps)
        shift1 = bn1.bias - bn1.running_mean * scale1
        scene_scaled = scene_part.mapped(lambda f: f * scale1, key="o2o.pool_scene_scaled")
        robot_scaled = torch.addcmul(shift1, robot_part, scale1)
        scale2 = bn2.weight * torch.rsqrt(bn2.running_var + bn2.eps)
        weight2 = (linear.weight * scale2.unsqueeze(1)).t()
        pooled = robot_part.new_empty((s, weight2.shape[1]))
        block = max(1, self.pool_block_rows // max(1, n))
        one_robot = bool((which == which[0]).all()) if len(which) else False  # dense scoring: one R
        for start in range(0, s, block):
            rows = slice(start, start + block)
            h = scene_scaled.weighted(slot[rows], nn_index[rows], nn_weight[rows]).view(-1, n, len(weight2))
            h += robot_scaled[which[0]] if one_robot else robot_scaled[which[rows]]
            torch.amax(torch.matmul(torch.relu_(h), weight2), dim=1, out=pooled[rows])
        pooled += bn2.bias - bn2.running_mean * scale2
        return torch.relu_(pooled)


def _knn_kdtree(scene: SceneBatch, slot: np.ndarray, moved: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """3-NN indices and inverse-distance weights of the points ``moved`` (S, n, 3) in their clouds (CPU).

    pykdtree, not scipy's cKDTree: dense scoring asks for millions of 3-NN queries (10 000 samples
    x 1 000 robot points), and pykdtree answers them several times faster with the same
    neighbours and distances (a test compares the two); its OpenMP threads follow torch's count.
    """
    from scipy.spatial import cKDTree
    from threadpoolctl import threadpool_limits

    index = np.empty(moved.shape, dtype=np.int64)
    weight = np.empty(moved.shape, dtype=np.float32)
    threads = max(1, torch.get_num_threads())
    with threadpool_limits(limits=threads, user_api="openmp"):
        for s in np.unique(slot):
            rows = np.flatnonzero(slot == s)
            queries = moved[rows].reshape(-1, 3)
            if backbone.fast_eval():
                dist, idx = scene.kdtree(int(s)).query(queries.astype(np.float64), k=3)
            else:  # the path before the speed-up (harness bench times both)
                dist, idx = cKDTree(scene.xyz_np[int(s)]).query(queries, k=3, workers=threads)
            recip = 1.0 / (dist + 1e-8)
            index[rows] = idx.reshape(len(rows), -1, 3)
            weight[rows] = (recip / recip.sum(axis=1, keepdims=True)).reshape(len(rows), -1, 3)
    return index, weight


def _knn_torch(
    scene: SceneBatch, slot: np.ndarray, moved: Tensor, budget: int = 1 << 26
) -> tuple[Tensor, Tensor]:
    """The same 3-NN by brute force on the GPU (cdist + topk in chunks of ``budget`` distances)."""
    s_count, n, _ = moved.shape
    index = torch.empty((s_count, n, 3), dtype=torch.long, device=moved.device)
    weight = torch.empty((s_count, n, 3), dtype=torch.float32, device=moved.device)
    cloud_n = scene.xyz.shape[1]
    step = max(1, budget // (n * cloud_n))
    for start in range(0, s_count, step):
        rows = slice(start, start + step)
        for s in np.unique(slot[rows]):
            sel = torch.from_numpy(np.flatnonzero(slot[rows] == s) + start).to(moved.device)
            d = torch.cdist(moved[sel].reshape(-1, 3), scene.xyz[int(s)])
            dist, idx = d.topk(3, dim=1, largest=False)
            recip = 1.0 / (dist + 1e-8)
            index[sel] = idx.view(len(sel), n, 3)
            weight[sel] = (recip / recip.sum(dim=1, keepdim=True)).view(len(sel), n, 3)
    return index, weight


class O2OAfford(LearnedMethod):
    """O2O: O2O-Afford with the robot as the second object, trained on one-occluder scenes."""

    name = "o2o"
    uses_robot = True
    net_class = O2ONet


class O2OAffordMulti(LearnedMethod):
    """O2O-M: the same network trained on multi-occluder scenes (registry: data multi_occluder)."""

    name = "o2o_m"
    uses_robot = True
    net_class = O2ONet
