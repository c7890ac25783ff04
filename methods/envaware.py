"""Ours: environment-aware affordance, the occlusion field and contrastive learning (docs/PROTOCOL.md 8).

For a target point p and the robot base R, the robot-target conditioned occlusion field is
``F(x) = (x - R) x (x - p)`` (:func:`occlusion_field`) for every scene point x not on the target
object. It vanishes at R and p, and ``|F(x)| = |R - p| * dist(x, line Rp)``, so the points with
the smallest ``|F|`` are the occluder points closest to the line from the robot to the target
point. The k = 50 of them (:func:`select_field_points`, a tie-free top-k, no threshold) give
their field vectors (not their xyz) to a PointNet (:class:`PointNetEncoder`), whose 128-d output
is the scene representation f_S. The head is MLP(128 + 128 + 128 -> 128 -> 1) on [backbone
feature at p, robot feature MLP(R), f_S]. Loss: BCE on logits + lambda_CL * triplet(f_S of
anchor, positive, negative) with margin 2.0 (:func:`triplet_loss`).

Ablations: ``ours_no_cl`` sets lambda_CL = 0; ``ours_no_of`` feeds the same scene branch with
the xyz relative to p of the k non-target points nearest to p (neither R nor the cross product
shapes it), triplet kept.

Where we differ from the released code (docs/PROTOCOL.md section 10):

- R and the cloud share one frame (the cloud's bounding-box centre as origin); the released
  code left a constant offset between the cloud's frame and R. The field itself only uses
  differences, so it is the same in any common frame.
- The released code built N x N x 3 tensors to select the field points of every point at once
  (over 1 GB at 10 000 points). :func:`select_field_points` works in chunks of query points
  with a fixed element budget, so dense scoring of 10 000 points stays within tens of MB.
- The paper writes an L1 affordance loss; the released code and we use BCE on logits.
- The triplet loss is FaceNet's hinge on squared distances (the paper's equation without the
  hinge brackets, which FaceNet has).
- PointNet: the feature-transform orthogonality regulariser and the classifier's dropout are
  not used (the protocol's loss, section 8, is BCE + lambda_CL * triplet only); the transform nets' last layer
  starts at zero, so both transforms start as the identity.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from methods.backbone import BackboneConfig, PointNet2Seg, SharedMLP, fast_eval
from methods.data import SampleBatch, SceneBatch
from methods.learned import LearnedMethod
from methods.network import MLP, AffordanceNet, FeatureTable, NetOutput
from methods.where2act import RobotEncoder

FIELD_K = 50
"""Points kept in the occlusion field (docs/PROTOCOL.md section 8)."""
TRIPLET_MARGIN = 2.0
"""The triplet loss's margin alpha (paper, appendix)."""
SELECTION_BUDGET = 1 << 19
"""Elements (query points x scene points) per chunk of :func:`select_field_points`."""


def _tensor(x: Any, like: Tensor | None = None) -> Tensor:
    if isinstance(x, Tensor):
        return x
    t = torch.as_tensor(np.asarray(x))
    return t.to(like.device) if like is not None else t


def occlusion_field(
    x: Tensor | np.ndarray, robot: Tensor | np.ndarray, target: Tensor | np.ndarray
) -> Tensor | np.ndarray:
    """The occlusion field ``F(x) = (x - R) x (x - p)`` (broadcast over leading axes, last axis xyz).

    Zero at x = R and at x = p. numpy in, numpy out; tensors in, tensor out.
    """
    as_numpy = not isinstance(x, Tensor)
    xt = _tensor(x)
    out = torch.linalg.cross(
        xt - _tensor(robot, xt).to(xt.dtype), xt - _tensor(target, xt).to(xt.dtype), dim=-1
    )
    return out.numpy() if as_numpy else out


def _smallest_k(values: Tensor, k: int) -> Tensor:
    """(m, k) column indices of the k smallest values of each row, ties broken by column index.

    Ordered by (value, index). ``torch.topk`` alone does not say which of equal values it keeps:
    where the k-th and the (k+1)-th smallest values differ the set is unique anyway, and only the
    rows with a tie at the k-th place take the slower tie-breaking path.
    """
    m, n = values.shape
    top = values.topk(min(k + 1, n), dim=1, largest=False)
    index = top.indices[:, :k].sort(dim=1).values
    index = index.gather(1, values.gather(1, index).argsort(dim=1, stable=True))
    if n > k:
        tie = top.values[:, k - 1] == top.values[:, k]
        if bool(tie.any()):
            index[tie] = _smallest_k_ties(values[tie], k)
    return index


def _smallest_k_ties(values: Tensor, k: int) -> Tensor:
    """:func:`_smallest_k` for rows with ties at the k-th place: equal values taken in index order."""
    kth = values.topk(k, dim=1, largest=False).values[:, -1:]
    less = values < kth
    equal = values == kth
    room = k - less.sum(dim=1, keepdim=True)
    take = less | (equal & (equal.cumsum(dim=1) <= room))
    index = take.nonzero()[:, 1].view(values.shape[0], k)
    order = values.gather(1, index).argsort(dim=1, stable=True)
    return index.gather(1, order)


def _keys(points: Tensor, robot: Tensor, target: Tensor, mode: str) -> Tensor:
    """(m, n) selection keys: ``|F|^2`` (field) or ``|x - p|^2`` (nearest) of every point for every query.

    When every query shares one R (dense scoring), ``x - R`` is computed once for all of them.
    """
    x = points.unsqueeze(0)
    if mode == "field":
        if fast_eval() and len(robot) > 1 and bool((robot == robot[:1]).all()):
            from_robot = (points - robot[0]).unsqueeze(0).expand(len(robot), -1, -1)
        else:
            from_robot = x - robot.unsqueeze(1)
        f = torch.linalg.cross(from_robot, x - target.unsqueeze(1), dim=-1)
        return (f * f).sum(dim=-1)
    if mode == "nearest":
        d = x - target.unsqueeze(1)
        return (d * d).sum(dim=-1)
    raise ValueError(f"unknown selection mode '{mode}'; allowed: field, nearest")


def select_field_points(
    xyz: Tensor | np.ndarray,
    exclude: Tensor | np.ndarray,
    robot: Tensor | np.ndarray,
    target: Tensor | np.ndarray,
    k: int = FIELD_K,
    *,
    mode: str = "field",
    budget: int = SELECTION_BUDGET,
) -> Tensor:
    """(M, k) indices of the k scene points with the smallest ``|F(x)|`` for each (R, p) query.

    ``xyz`` (N, 3) scene points, ``exclude`` (N,) the target object's points (never selected
    while at least k others exist; when fewer exist, all others come first, then the target
    points with the smallest keys), ``robot`` (M, 3) or (3,), ``target`` (M, 3) points p.
    ``mode="nearest"`` ranks by ``|x - p|`` instead (Ours w/o OF). Tie-free: equal keys are
    taken in point-index order; rows are ordered by (key, index). Keys are computed in float64,
    in chunks of at most ``budget`` (query x point) elements, so memory stays bounded for any M.
    """
    xyz_t = _tensor(xyz)
    device = xyz_t.device
    pts = xyz_t.to(torch.float64)
    excl = _tensor(exclude).to(device=device, dtype=torch.bool).reshape(-1)
    tgt = _tensor(target).to(device=device, dtype=torch.float64).reshape(-1, 3)
    rob = _tensor(robot).to(device=device, dtype=torch.float64).reshape(-1, 3).expand(len(tgt), 3)
    n = len(pts)
    if n == 0:
        raise ValueError("cannot select field points from an empty cloud")
    others = torch.nonzero(~excl).reshape(-1)
    inside = torch.nonzero(excl).reshape(-1)
    pools = [others] if len(others) >= k else [others, inside]
    take = [min(k, len(others))] if len(others) >= k else [len(others), min(k - len(others), len(inside))]
    step = max(1, budget // max(1, n))
    out = []
    for start in range(0, len(tgt), step):
        r, p = rob[start : start + step], tgt[start : start + step]
        parts = []
        for pool, count in zip(pools, take, strict=True):
            if count == 0:
                continue
            keys = _keys(pts[pool], r, p, mode)
            parts.append(pool[(_smallest_k if fast_eval() else _smallest_k_ties)(keys, count)])
        rows = torch.cat(parts, dim=1)
        if rows.shape[1] < k:  # a cloud of fewer than k points: repeat the ranked list
            rows = rows.repeat(1, -(-k // rows.shape[1]))[:, :k]
        out.append(rows)
    return torch.cat(out, dim=0) if out else torch.zeros((0, k), dtype=torch.long, device=device)


def _fc(widths: tuple[int, ...]) -> list[nn.Module]:
    """Linear (no bias) + BN + ReLU for each consecutive pair of widths."""
    layers: list[nn.Module] = []
    for a, b in zip(widths[:-1], widths[1:], strict=True):
        layers += [nn.Linear(a, b, bias=False), nn.BatchNorm1d(b), nn.ReLU(inplace=True)]
    return layers


POINTNET_CONV = (64, 128, 1024)
"""PointNet's shared MLP widths (the last is the max-pooled global feature)."""
POINTNET_FC = (512, 256)
"""PointNet classifier's hidden fc widths (then the output layer)."""


class TNet(nn.Module):
    """PointNet's transform net: a (k x k) matrix from a set of k-d points (identity at initialisation)."""

    def __init__(self, k: int, conv: tuple[int, ...] = POINTNET_CONV, fc: tuple[int, ...] = POINTNET_FC):
        super().__init__()
        self.k = k
        self.conv = SharedMLP([k, *conv])
        self.fc = nn.Sequential(*_fc((conv[-1], *fc)))
        self.out = nn.Linear(fc[-1], k * k)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, x: Tensor) -> Tensor:
        """(S, P, k) points -> (S, k, k) matrices."""
        pooled = self.conv.max_pool(x, dim=1)
        eye = torch.eye(self.k, device=x.device, dtype=x.dtype)
        return self.out(self.fc(pooled)).view(-1, self.k, self.k) + eye


class PointNetEncoder(nn.Module):
    """PointNet classifier trunk with input and feature transforms, as a set encoder.

    (S, P, in_dim) point sets -> (S, out_dim). With the default widths (the released code's):
    input transform (TNet 3x3), shared MLP 64, feature transform (TNet 64x64), shared MLP
    128 -> 1024 (BN, no ReLU on the last), max-pool over the P points (1024-d), then fc
    1024 -> 512 -> 256 (BN, ReLU) -> out_dim (128). Permutation-invariant in the points.
    """

    def __init__(
        self,
        in_dim: int = 3,
        out_dim: int = 128,
        *,
        conv: tuple[int, ...] = POINTNET_CONV,
        fc: tuple[int, ...] = POINTNET_FC,
        feature_transform: bool = True,
    ):
        super().__init__()
        conv, fc = tuple(conv), tuple(fc)
        self.input_transform = TNet(in_dim, conv, fc)
        self.conv1 = SharedMLP([in_dim, conv[0]])
        self.feature_transform = TNet(conv[0], conv, fc) if feature_transform else None
        self.conv2 = SharedMLP(list(conv), last_activation=False)
        self.fc = nn.Sequential(*_fc((conv[-1], *fc)), nn.Linear(fc[-1], out_dim))
        self.out_dim = out_dim

    def forward(self, x: Tensor) -> Tensor:
        """Encode each point set."""
        x = torch.bmm(x, self.input_transform(x))
        x = self.conv1(x)
        if self.feature_transform is not None:
            x = torch.bmm(x, self.feature_transform(x))
        return self.fc(self.conv2.max_pool(x, dim=1))


TRIPLET_DISTANCES = ("squared", "plain")
"""The triplet loss's distance: ``squared`` L2 (the paper's equation, FaceNet's) or ``plain`` L2
(the released code's ``torch.nn.TripletMarginLoss``)."""


def triplet_loss(
    anchor: Tensor,
    positive: Tensor,
    negative: Tensor,
    margin: float = TRIPLET_MARGIN,
    distance: str = "squared",
) -> Tensor:
    """Mean over rows of ``max(0, d(a, p) - d(a, n) + margin)``.

    ``distance`` ``squared``: d = |a - b|^2 (FaceNet; the paper's Eq. triplet); ``plain``: d = |a - b|,
    as the released code computes it with PyTorch's triplet margin loss (which adds 1e-6 to each
    difference before the norm).
    """
    if distance == "plain":
        return nn.functional.triplet_margin_loss(anchor, positive, negative, margin=margin, p=2.0)
    if distance != "squared":
        raise ValueError(f"unknown triplet distance '{distance}'; allowed: {', '.join(TRIPLET_DISTANCES)}")
    d_pos = ((anchor - positive) ** 2).sum(dim=-1)
    d_neg = ((anchor - negative) ** 2).sum(dim=-1)
    return torch.relu(d_pos - d_neg + margin).mean()


RELEASED = {"triplet_distance": "plain", "field_robot_raise": 1.0}
"""The released code's two departures from the paper, as model config keys (docs/PROTOCOL.md section
10): the triplet on plain distances, and R raised by 1 m (z + 1) where the field is computed."""


class EnvAwareNet(AffordanceNet):
    """Backbone feature at p + robot feature + occlusion-field feature -> MLP -> logit."""

    uses_triplets = True
    score_chunk = 512
    context_name = "occlusion-field feature"

    def __init__(self, config: dict[str, Any]):
        super().__init__(config)
        self.backbone = PointNet2Seg(BackboneConfig.from_dict(config["backbone"]))
        dim = int(config["dim"])
        self.robot_encoder = RobotEncoder(dim)
        self.field_encoder = PointNetEncoder(
            3, dim, conv=tuple(config["encoder_conv"]), fc=tuple(config["encoder_fc"])
        )
        self.mlp = MLP([self.backbone.feat_dim + 2 * dim, dim, 1])
        self.k = int(config["k"])
        self.mode = str(config["field"])
        if self.mode != "field":  # Ours w/o OF: the k nearest points' offsets, not the field
            self.context_name = "nearest-points feature"
        self.lambda_cl = float(config["lambda_cl"])
        self.margin = float(config["margin"])
        # Absent from the paper's configs (and from every checkpoint before them): the paper's choices.
        self.distance = str(config.get("triplet_distance", "squared"))
        if self.distance not in TRIPLET_DISTANCES:
            raise ValueError(f"triplet_distance '{self.distance}'; allowed: {', '.join(TRIPLET_DISTANCES)}")
        self.robot_raise = float(config.get("field_robot_raise", 0.0))

    @classmethod
    def default_config(cls, method_name: str) -> dict[str, Any]:
        """ours: field + triplet; ours_no_cl: lambda_CL = 0; ours_no_of: k nearest xyz, not the field;
        ours_released: the paper's Ours with the released code's choices (:data:`RELEASED`).

        ``triplet_distance`` (``squared``) and ``field_robot_raise`` (0 m) are only written where they
        differ from the paper's, so the paper's methods keep the config their checkpoints hold."""
        released = RELEASED if method_name == "ours_released" else {}
        return {
            **super().default_config(method_name),
            "dim": 128,
            "k": FIELD_K,
            "margin": TRIPLET_MARGIN,
            "encoder_conv": list(POINTNET_CONV),
            "encoder_fc": list(POINTNET_FC),
            "field": "nearest" if method_name == "ours_no_of" else "field",
            "lambda_cl": 0.0 if method_name == "ours_no_cl" else 1.0,
            **released,
        }

    def prepare(self, scene: SceneBatch, samples: SampleBatch) -> dict[str, Any]:
        """The scene branch's input (S, k, 3): field vectors F(x), or x - p, of the selected points.

        With ``field_robot_raise`` (the released code's 1 m) the field, and so the selection, is
        computed from R raised by that much; the robot feature still reads R itself.
        """
        inputs = torch.empty((len(samples), self.k, 3), dtype=scene.xyz.dtype, device=scene.device)
        for slot in torch.unique(samples.slot).tolist():
            rows = torch.nonzero(samples.slot == slot).reshape(-1)
            xyz = scene.xyz[slot]
            robot, target = samples.robot[rows], samples.target[rows]
            if self.robot_raise and self.mode == "field":
                robot = robot + torch.tensor(
                    [0.0, 0.0, self.robot_raise], dtype=robot.dtype, device=robot.device
                )
            index = select_field_points(xyz, scene.on_target[slot], robot, target, self.k, mode=self.mode)
            pts = xyz[index]  # (s, k, 3)
            if self.mode == "field":
                inputs[rows] = occlusion_field(pts, robot.unsqueeze(1), target.unsqueeze(1))
            else:
                inputs[rows] = pts - target.unsqueeze(1)
        return {"field": inputs}

    def head(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> NetOutput:
        """MLP on [feature at p, robot feature, field feature]; the field feature is the embedding."""
        field = self._context(scene, samples, prep, table)
        x = torch.cat([table(samples.slot, samples.point), self.robot_encoder(samples.robot), field], dim=-1)
        return NetOutput(self.mlp(x).squeeze(-1), field)

    def context(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> Tensor:
        """The field feature: the PointNet encoding of the selected points' field vectors (or, w/o OF,
        of the k nearest points' offsets)."""
        return self.field_encoder(prep["field"])

    def loss(self, out: NetOutput, samples: SampleBatch) -> tuple[Tensor, dict[str, float]]:
        """BCE + lambda_CL * triplet on the field features of the batch's triplets."""
        bce, parts = super().loss(out, samples)
        if len(samples.triplets) == 0 or out.embedding is None:
            return bce, parts
        t = samples.triplets
        emb = out.embedding
        cl = triplet_loss(emb[t[:, 0]], emb[t[:, 1]], emb[t[:, 2]], self.margin, self.distance)
        parts["triplet"] = float(cl.detach())
        return bce + self.lambda_cl * cl if self.lambda_cl else bce, parts


class EnvironmentAware(LearnedMethod):
    """Ours: occlusion field + contrastive (triplet) learning."""

    name = "ours"
    uses_robot = True
    needs_triplets = True
    net_class = EnvAwareNet


class OursNoContrastive(LearnedMethod):
    """Ours w/o CL: the occlusion field without the triplet term (lambda_CL = 0)."""

    name = "ours_no_cl"
    uses_robot = True
    needs_triplets = True
    net_class = EnvAwareNet


class OursNoField(LearnedMethod):
    """Ours w/o OF: the scene branch reads the xyz (relative to p) of the k nearest non-target points."""

    name = "ours_no_of"
    uses_robot = True
    needs_triplets = True
    net_class = EnvAwareNet


class OursReleased(LearnedMethod):
    """Ours as its authors released it: the triplet on plain L2 distances and R raised by 1 m in the field.

    Not in the registry yet: its rows join the tables once its checkpoints are trained (every
    seed the paper's Ours has); until then ``methods.envaware:OursReleased`` trains and runs it as
    an import path.
    """

    name = "ours_released"
    uses_robot = True
    needs_triplets = True
    net_class = EnvAwareNet
