"""PointNet++ SSG segmentation backbone with sampling and grouping computed once per cloud.

Furthest point sampling, ball queries and the 3-NN interpolation weights depend only on the
cloud, never on the weights, so :func:`precompute_grouping` computes them once per cloud on the
CPU (fpsample for FPS with start index 0, scipy cKDTree for the neighbour queries) into a
:class:`Grouping` of numpy arrays that can be cached as ``.npz`` next to the clouds. The network
(:class:`PointNet2Seg`) then only gathers and runs shared MLPs, which is what makes training on
the CPU affordable (a pure-torch FPS loop and cdist ball query cost about 0.6 s per 10 000-point sample).

Layer configuration (docs/PROTOCOL.md section 8, :data:`PAPER_BACKBONE`): SA (1024, r 0.1, 32,
[32,32,64]), (256, 0.2, 32, [64,64,128]), (64, 0.4, 32, [128,128,256]), (16, 0.8, 32,
[256,256,512]); FP back to every point [256,256], [256,256], [256,128], [128,128,128]; head
1x1 conv 128 + BN + ReLU. Input: xyz, and xyz again as the point features, in a frame centred
on the cloud's bounding box (:func:`bbox_centre`).

Choices that differ from the CUDA PointNet++ ops (pointnet2_ops) and why:

- Ball query keeps the ``nsample`` *nearest* points within the radius (cKDTree order), padded
  with the nearest one (the centroid itself), where the CUDA op keeps the first ``nsample`` in
  index order padded with the first found. Both are valid PointNet++ groupings; ours does not
  depend on the order of the points in memory.
- 3-NN interpolation weights are normalised inverse Euclidean distances ``1 / (d + 1e-8)``.
- A level whose ``npoint`` exceeds the points of the level below keeps all of them (small clouds,
  used by the tests); with the paper's 10 000 points every level has its configured size.
- The last FP level (to every point) and the head can be evaluated at a given set of query
  points only (training reads features at a few target points per cloud). Its BatchNorm then
  takes its batch statistics over those query points during training, where the released code
  took them over every point of the cloud; in evaluation both use the running statistics.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path

import fpsample
import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import Tensor, nn

GROUPING_VERSION = 1
"""Bumped whenever :func:`precompute_grouping` changes what it computes (invalidates caches)."""


@dataclass(frozen=True)
class SALevel:
    """One set-abstraction level: ``npoint`` centroids, ball radius, neighbours, shared MLP widths."""

    npoint: int
    radius: float
    nsample: int
    mlp: tuple[int, ...]


@dataclass(frozen=True)
class BackboneConfig:
    """Widths and sampling of a PointNet++ segmentation network."""

    sa: tuple[SALevel, ...]
    """Set-abstraction levels, finest first."""
    fp: tuple[tuple[int, ...], ...]
    """Feature-propagation MLP widths, coarsest first (the last one reaches every point)."""
    feat_dim: int = 128
    """Width of the head (1x1 conv + BN + ReLU), i.e. of the per-point feature."""
    in_features: int = 3
    """Per-point input feature channels (xyz as features)."""

    def __post_init__(self) -> None:
        if len(self.fp) != len(self.sa):
            raise ValueError(f"need one FP level per SA level, got {len(self.fp)} FP for {len(self.sa)} SA")

    def to_dict(self) -> dict:
        """Plain JSON-able form (stored in checkpoints)."""
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, data: dict) -> BackboneConfig:
        """Inverse of :meth:`to_dict`."""
        return cls(
            sa=tuple(
                SALevel(s["npoint"], float(s["radius"]), s["nsample"], tuple(s["mlp"])) for s in data["sa"]
            ),
            fp=tuple(tuple(f) for f in data["fp"]),
            feat_dim=int(data["feat_dim"]),
            in_features=int(data.get("in_features", 3)),
        )

    def signature(self) -> str:
        """What the grouping depends on (sampling sizes, radii, neighbour counts), for cache keys."""
        levels = ",".join(f"{s.npoint}/{s.radius:g}/{s.nsample}" for s in self.sa)
        return f"g{GROUPING_VERSION}:{levels}"


PAPER_BACKBONE = BackboneConfig(
    sa=(
        SALevel(1024, 0.1, 32, (32, 32, 64)),
        SALevel(256, 0.2, 32, (64, 64, 128)),
        SALevel(64, 0.4, 32, (128, 128, 256)),
        SALevel(16, 0.8, 32, (256, 256, 512)),
    ),
    fp=((256, 256), (256, 256), (256, 128), (128, 128, 128)),
    feat_dim=128,
)
"""The PointNet++ SSG segmentation network of docs/PROTOCOL.md section 8 (Where2Act's backbone)."""


def bbox_centre(xyz: np.ndarray) -> np.ndarray:
    """Centre of the axis-aligned bounding box of a cloud ((3,) float64): the network's frame origin."""
    xyz = np.asarray(xyz, dtype=np.float64)
    return (xyz.min(axis=0) + xyz.max(axis=0)) / 2.0


@dataclass
class Grouping:
    """Sampling and grouping of one cloud for every level of a :class:`BackboneConfig`.

    Level 0 is the cloud itself; level ``l`` (1..L) holds the centroids of SA level ``l``.
    """

    n_points: int
    """Points in the cloud (level 0)."""
    centroids: list[np.ndarray] = field(default_factory=list)
    """Per SA level ``l``: (m_l,) int32 FPS indices into the points of level ``l - 1``."""
    neighbours: list[np.ndarray] = field(default_factory=list)
    """Per SA level ``l``: (m_l, nsample) int32 ball-query indices into the points of level ``l - 1``."""
    interp_index: list[np.ndarray] = field(default_factory=list)
    """Per level ``l`` in 0..L-1: (n_l, 3) int32 indices of the 3 nearest points of level ``l + 1``."""
    interp_weight: list[np.ndarray] = field(default_factory=list)
    """Per level ``l`` in 0..L-1: (n_l, 3) float32 normalised inverse-distance weights."""
    signature: str = ""
    """:meth:`BackboneConfig.signature` of the configuration it was computed for."""

    def save(self, path: Path, **extra: np.ndarray) -> None:
        """Write as an uncompressed ``.npz`` (atomic: temporary file, then rename), with ``extra`` arrays."""
        arrays: dict[str, np.ndarray] = {
            **extra,
            "n_points": np.array(self.n_points),
            "signature": np.array(self.signature),
        }
        for i, a in enumerate(self.centroids):
            arrays[f"centroids{i}"] = a
        for i, a in enumerate(self.neighbours):
            arrays[f"neighbours{i}"] = a
        for i, a in enumerate(self.interp_index):
            arrays[f"interp_index{i}"] = a
        for i, a in enumerate(self.interp_weight):
            arrays[f"interp_weight{i}"] = a
        from harness.io import replacing

        with replacing(path, ".npz") as tmp:
            np.savez(tmp, **arrays)

    @classmethod
    def load(cls, path: Path) -> Grouping:
        """Read a file written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            levels = sum(1 for k in data.files if k.startswith("centroids"))
            return cls(
                n_points=int(data["n_points"]),
                centroids=[data[f"centroids{i}"] for i in range(levels)],
                neighbours=[data[f"neighbours{i}"] for i in range(levels)],
                interp_index=[data[f"interp_index{i}"] for i in range(levels)],
                interp_weight=[data[f"interp_weight{i}"] for i in range(levels)],
                signature=str(data["signature"]),
            )


def ball_query(points: np.ndarray, centres: np.ndarray, radius: float, nsample: int) -> np.ndarray:
    """(m, nsample) indices of the nearest ``nsample`` points within ``radius`` of each centre.

    Missing slots repeat the nearest point (each centre is a point of the cloud, so it has one).
    """
    k = min(nsample, len(points))
    dist, idx = cKDTree(points).query(centres, k=k, distance_upper_bound=radius)
    idx = idx.reshape(len(centres), k)
    missing = ~np.isfinite(dist.reshape(len(centres), k))
    idx = np.where(missing, idx[:, :1], idx)
    if k < nsample:
        idx = np.concatenate([idx, np.repeat(idx[:, :1], nsample - k, axis=1)], axis=1)
    return idx.astype(np.int64)


def three_nn(known: np.ndarray, unknown: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices (n, 3) into ``known`` of the 3 nearest known points of each unknown point, and weights.

    Weights are inverse distances normalised to sum to 1 (float32). With fewer than 3 known
    points the missing neighbours repeat the nearest with weight 0.
    """
    k = min(3, len(known))
    dist, idx = cKDTree(known).query(unknown, k=k)
    dist = dist.reshape(len(unknown), k)
    idx = idx.reshape(len(unknown), k)
    recip = 1.0 / (dist + 1e-8)
    weight = recip / recip.sum(axis=1, keepdims=True)
    if k < 3:
        idx = np.concatenate([idx, np.repeat(idx[:, :1], 3 - k, axis=1)], axis=1)
        weight = np.concatenate([weight, np.zeros((len(unknown), 3 - k))], axis=1)
    return idx.astype(np.int64), weight.astype(np.float32)


def furthest_point_sampling(points: np.ndarray, n: int) -> np.ndarray:
    """(n,) int64 indices of vanilla furthest point sampling starting at point 0 (deterministic)."""
    if n >= len(points):
        return np.arange(len(points), dtype=np.int64)
    pts = np.ascontiguousarray(points, dtype=np.float32)
    return np.asarray(fpsample.fps_sampling(pts, n, start_idx=0), dtype=np.int64)


def precompute_grouping(xyz: np.ndarray, config: BackboneConfig = PAPER_BACKBONE) -> Grouping:
    """Sampling and grouping of a cloud for every level of ``config``.

    Depends only on the cloud's shape, so it is invariant under translation and rotation of the
    cloud (up to floating-point ties); compute it in any frame.
    """
    pts = [np.ascontiguousarray(xyz, dtype=np.float32)]
    grouping = Grouping(n_points=len(pts[0]), signature=config.signature())
    for level in config.sa:
        prev = pts[-1]
        cent = furthest_point_sampling(prev, min(level.npoint, len(prev)))
        centres = prev[cent]
        # int32 in memory and on disk (a cloud's grouping is ~0.45 MB); widened to long when stacked
        grouping.centroids.append(cent.astype(np.int32))
        grouping.neighbours.append(ball_query(prev, centres, level.radius, level.nsample).astype(np.int32))
        pts.append(centres)
    for fine, coarse in zip(pts[:-1], pts[1:], strict=True):
        idx, weight = three_nn(coarse, fine)
        grouping.interp_index.append(idx.astype(np.int32))
        grouping.interp_weight.append(weight)
    return grouping


@dataclass
class GroupingBatch:
    """Groupings of B clouds of the same size, stacked as tensors on one device."""

    centroids: list[Tensor]
    """Per SA level: (B, m_l) long."""
    neighbours: list[Tensor]
    """Per SA level: (B, m_l, nsample) long."""
    interp_index: list[Tensor]
    """Per level 0..L-1: (B, n_l, 3) long."""
    interp_weight: list[Tensor]
    """Per level 0..L-1: (B, n_l, 3) float."""

    @property
    def batch_size(self) -> int:
        """Number of clouds."""
        return int(self.centroids[0].shape[0])


def stack_groupings(groupings: Sequence[Grouping], device: torch.device | str = "cpu") -> GroupingBatch:
    """Stack same-sized groupings into a :class:`GroupingBatch` on ``device``."""
    sizes = {g.n_points for g in groupings}
    if len(sizes) != 1:
        raise ValueError(f"a batch needs clouds of one size, got sizes {sorted(sizes)}")

    def stack(name: str, dtype: torch.dtype) -> list[Tensor]:
        levels = len(getattr(groupings[0], name))
        return [
            torch.from_numpy(np.stack([getattr(g, name)[i] for g in groupings])).to(
                device=device, dtype=dtype
            )
            for i in range(levels)
        ]

    return GroupingBatch(
        centroids=stack("centroids", torch.long),
        neighbours=stack("neighbours", torch.long),
        interp_index=stack("interp_index", torch.long),
        interp_weight=stack("interp_weight", torch.float32),
    )


def batched_gather(values: Tensor, index: Tensor) -> Tensor:
    """``values[b, index[b, ...]]`` for every b: (B, n, C) and (B, ...) long -> (B, ..., C)."""
    b, n, c = values.shape
    offset = (torch.arange(b, device=index.device) * n).view(b, *([1] * (index.dim() - 1)))
    return values.reshape(b * n, c)[index + offset]


_FAST_EVAL = True


def fast_eval() -> bool:
    """Whether evaluation-mode layers take their fast path (False inside :func:`reference_eval`)."""
    return _FAST_EVAL


@contextmanager
def reference_eval():
    """Score on the evaluation path from before the speed-up (issue "Speed"), for comparison.

    Inside it, every :class:`SharedMLP` runs layer by layer as in training, O2O gathers then
    multiplies and finds neighbours with scipy's cKDTree, and Ours' field selection takes the
    tie-breaking top-k for every row. The fast path gives the same scores within float32
    rounding (tests/methods/test_fast_eval.py checks 1e-5); this context exists for that test
    and for ``harness bench``, which times both paths side by side.
    """
    global _FAST_EVAL
    previous, _FAST_EVAL = _FAST_EVAL, False
    try:
        yield
    finally:
        _FAST_EVAL = previous


POOL_BLOCK_ROWS = 1024
"""Rows (sets x points) per block of :meth:`SharedMLP.max_pool`'s widest layer in evaluation."""


class SharedMLP(nn.Module):
    """Per-point layers Linear (no bias) + BatchNorm + ReLU on the last axis of any (..., C) tensor.

    A 1x1 convolution over points, written channels-last so each layer is one matrix product.
    In evaluation mode each BatchNorm (running statistics: a per-channel affine map) is folded
    into its linear layer, and :meth:`max_pool` takes the maximum before the last ReLU (ReLU is
    monotone, so the maximum is the same), pooling the last layer in blocks of
    :data:`POOL_BLOCK_ROWS` rows; training runs the layers one by one.
    """

    def __init__(self, widths: Sequence[int], *, last_activation: bool = True):
        super().__init__()
        layers: list[nn.Module] = []
        for i, (c_in, c_out) in enumerate(zip(widths[:-1], widths[1:], strict=True)):
            layers.append(nn.Linear(c_in, c_out, bias=False))
            layers.append(nn.BatchNorm1d(c_out))
            if last_activation or i < len(widths) - 2:
                layers.append(nn.ReLU(inplace=True))
        self.layers = nn.Sequential(*layers)
        self.out_channels = int(widths[-1])
        self.last_activation = last_activation

    def _fast(self) -> bool:
        return _FAST_EVAL and not self.training

    def _folded(self) -> list[tuple[Tensor, Tensor]]:
        """(weight, bias) of each Linear with its BatchNorm folded in (running statistics)."""
        out = []
        mods = list(self.layers)
        for i, linear in enumerate(mods):
            if isinstance(linear, nn.Linear):
                bn = mods[i + 1]
                scale = bn.weight * torch.rsqrt(bn.running_var + bn.eps)
                out.append((linear.weight * scale.unsqueeze(1), bn.bias - bn.running_mean * scale))
        return out

    def _fast_layers(self, x: Tensor, *, last_relu: bool) -> Tensor:
        folded = self._folded()
        for i, (w, b) in enumerate(folded):
            x = torch.nn.functional.linear(x, w, b)
            if i < len(folded) - 1 or last_relu:
                x = torch.relu_(x)
        return x

    def forward(self, x: Tensor) -> Tensor:
        """Apply to the last axis of ``x``."""
        shape = x.shape
        flat = x.reshape(-1, shape[-1])
        out = self._fast_layers(flat, last_relu=self.last_activation) if self._fast() else self.layers(flat)
        return out.reshape(*shape[:-1], self.out_channels)

    def max_pool(self, x: Tensor, dim: int) -> Tensor:
        """``self(x).max(dim=dim).values``; in evaluation the last ReLU comes after the maximum."""
        if not self._fast():
            return self(x).max(dim=dim).values
        shape = x.shape
        dim = dim % len(shape)
        if dim != len(shape) - 2:
            h = self._fast_layers(x.reshape(-1, shape[-1]), last_relu=False)
            pooled = h.reshape(*shape[:-1], self.out_channels).amax(dim=dim)
            return torch.relu_(pooled) if self.last_activation else pooled
        folded = self._folded()
        h = x.reshape(-1, shape[-1])
        for w, b in folded[:-1]:
            h = torch.relu_(torch.nn.functional.linear(h, w, b))
        w, b = folded[-1]
        sets, points = int(np.prod(shape[:-2], dtype=np.int64)), shape[-2]
        h = h.view(sets, points, -1)
        # The widest layer (PointNet's 1024) is multiplied and pooled in blocks of sets whose
        # product stays in cache, and its bias is added after the maximum: rounding is monotone,
        # so max(fl(a + b)) = fl(max(a) + b), the same numbers with one pass less.
        block = max(1, POOL_BLOCK_ROWS // max(1, points))
        pooled = h.new_empty((sets, self.out_channels))
        for start in range(0, sets, block):
            part = h[start : start + block]
            torch.amax(torch.matmul(part, w.t()), dim=1, out=pooled[start : start + block])
        pooled += b
        pooled = pooled.view(*shape[:-2], self.out_channels)
        return torch.relu_(pooled) if self.last_activation else pooled


class PointNet2Seg(nn.Module):
    """PointNet++ SSG segmentation network on precomputed groupings: per-point features.

    Call with clouds ``xyz`` (B, N, 3) in the bounding-box frame and their
    :class:`GroupingBatch`. ``query=None`` gives dense features (B, N, F); ``query=(cloud,
    point)`` (two (Q,) long tensors) evaluates the last FP level and the head only at those
    points and gives (Q, F). ``return_global=True`` also returns the max-pool of the coarsest SA
    level (B, C) (O2O's global robot feature).
    """

    def __init__(self, config: BackboneConfig = PAPER_BACKBONE):
        super().__init__()
        self.config = config
        self.sa = nn.ModuleList()
        channels = [config.in_features]
        for level in config.sa:
            self.sa.append(SharedMLP([channels[-1] + 3, *level.mlp]))
            channels.append(level.mlp[-1])
        self.fp = nn.ModuleList()
        coarse = channels[-1]
        for i, widths in enumerate(config.fp):
            skip = channels[len(channels) - 2 - i]
            self.fp.append(SharedMLP([coarse + skip, *widths]))
            coarse = widths[-1]
        self.head = SharedMLP([coarse, config.feat_dim])
        self.feat_dim = config.feat_dim
        self.global_dim = channels[-1]

    def forward(
        self,
        xyz: Tensor,
        grouping: GroupingBatch,
        query: tuple[Tensor, Tensor] | None = None,
        *,
        return_global: bool = False,
    ) -> Tensor | tuple[Tensor, Tensor]:
        """Per-point features, dense or at the query points (see the class docstring)."""
        level_xyz = [xyz]
        level_feat = [xyz]  # xyz doubles as the input features
        for i, mlp in enumerate(self.sa):
            prev_xyz, prev_feat = level_xyz[-1], level_feat[-1]
            centres = batched_gather(prev_xyz, grouping.centroids[i])
            nb = grouping.neighbours[i]
            rel = batched_gather(prev_xyz, nb) - centres.unsqueeze(2)
            grouped = torch.cat([rel, batched_gather(prev_feat, nb)], dim=-1)
            level_xyz.append(centres)
            level_feat.append(mlp.max_pool(grouped, dim=2))
        feat = level_feat[-1]
        levels = len(self.sa)
        for j, mlp in enumerate(self.fp[:-1]):
            fine = levels - 1 - j
            interp = self._interpolate(feat, grouping.interp_index[fine], grouping.interp_weight[fine])
            feat = mlp(torch.cat([interp, level_feat[fine]], dim=-1))
        index, weight = grouping.interp_index[0], grouping.interp_weight[0]
        skip = level_feat[0]
        if query is None:
            interp = self._interpolate(feat, index, weight)
            out = self.head(self.fp[-1](torch.cat([interp, skip], dim=-1)))
        else:
            cloud, point = query
            nn_idx, nn_w = index[cloud, point], weight[cloud, point]  # (Q, 3)
            n1 = feat.shape[1]
            flat = feat.reshape(-1, feat.shape[-1])
            interp = (flat[nn_idx + (cloud * n1).unsqueeze(1)] * nn_w.unsqueeze(-1)).sum(dim=1)
            out = self.head(self.fp[-1](torch.cat([interp, skip[cloud, point]], dim=-1)))
        if return_global:
            return out, level_feat[-1].amax(dim=1)
        return out

    @staticmethod
    def _interpolate(coarse: Tensor, index: Tensor, weight: Tensor) -> Tensor:
        """Inverse-distance 3-NN interpolation: (B, m, C) at (B, n, 3) neighbours -> (B, n, C)."""
        b, n, _ = index.shape
        gathered = batched_gather(coarse, index.reshape(b, n * 3)).reshape(b, n, 3, -1)
        return (gathered * weight.unsqueeze(-1)).sum(dim=2)
