"""The torch side of a learned method: the network contract, its features and small layers.

- :class:`AffordanceNet`: backbone features at the points a batch needs, then a method-specific
  head (subclass it and implement :meth:`AffordanceNet.head`).
- :class:`FeatureTable`: the per-point features a head reads (dense, or at query points only).
- :class:`NetOutput`, :class:`MLP`; :func:`resolve_device`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import Tensor, nn

from harness.errors import HarnessError
from methods.backbone import PAPER_BACKBONE
from methods.data import SampleBatch, SceneBatch


def resolve_device(device: str | torch.device) -> torch.device:
    """``auto`` -> CUDA when available, else CPU; ``cuda`` without a GPU is an error."""
    name = str(device)
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise HarnessError("--device cuda asked for, but torch sees no CUDA device; use --device cpu or auto")
    if name not in ("cpu",) and not name.startswith("cuda"):
        raise HarnessError(f"unknown device '{name}'; allowed: auto, cpu, cuda")
    return torch.device(name)


class FeatureTable:
    """Per-point backbone features addressed by (cloud slot, point index)."""

    def __init__(self, feats: Tensor, position: Tensor, *, identity: bool = False):
        self.feats = feats
        """(Q, F) rows."""
        self.position = position
        """(B, n) long: row of each (cloud, point) in ``feats``, -1 when not computed."""
        self.memo: dict[str, FeatureTable] = {}
        """Derived tables by name (see :meth:`mapped`)."""
        self.identity = identity
        """Dense table: the row of (cloud, point) is cloud * n + point (no lookup needed)."""

    @classmethod
    def dense(cls, feats: Tensor) -> FeatureTable:
        """From dense features (B, n, F)."""
        b, n, f = feats.shape
        pos = torch.arange(b * n, device=feats.device).view(b, n)
        return cls(feats.reshape(b * n, f), pos, identity=True)

    def __call__(self, cloud: Tensor, point: Tensor) -> Tensor:
        """Features of the given (cloud, point) pairs (any matching shapes) -> (..., F)."""
        if self.identity:
            return self.feats[cloud * self.position.shape[1] + point]
        return self.feats[self.position[cloud, point]]

    def weighted(self, cloud: Tensor, point: Tensor, weight: Tensor) -> Tensor:
        """``sum_j weight[..., j] * self(cloud, point)[..., j, :]`` over the last axis of ``point``.

        One fused gather-and-sum (``embedding_bag``) instead of gathering (..., J, F) rows first.
        """
        rows = cloud * self.position.shape[1] + point if self.identity else self.position[cloud, point]
        j = rows.shape[-1]
        out = torch.nn.functional.embedding_bag(
            rows.reshape(-1, j),
            self.feats,
            per_sample_weights=weight.reshape(-1, j).to(self.feats.dtype),
            mode="sum",
        )
        return out.view(*rows.shape[:-1], self.feats.shape[-1])

    def mapped(self, fn: Callable[[Tensor], Tensor], key: str | None = None) -> FeatureTable:
        """A table of ``fn`` applied to every computed row (e.g. a linear layer).

        With ``key`` and outside autograd, the result is kept and reused (dense scoring calls the
        head once per chunk on the same table).
        """
        if key is not None and not torch.is_grad_enabled() and key in self.memo:
            return self.memo[key]
        table = FeatureTable(fn(self.feats), self.position, identity=self.identity)
        if key is not None and not torch.is_grad_enabled():
            self.memo[key] = table
        return table


@dataclass
class NetOutput:
    """What a network returns for a batch of samples."""

    logits: Tensor
    """(S,) affordance logits (sigmoid gives the score)."""
    embedding: Tensor | None = None
    """(S, D) the representation the triplet loss acts on (Ours: the field feature)."""


class MLP(nn.Sequential):
    """Linear layers with ReLU between them (none after the last)."""

    def __init__(self, widths: Sequence[int]):
        layers: list[nn.Module] = []
        for i, (a, b) in enumerate(zip(widths[:-1], widths[1:], strict=True)):
            layers.append(nn.Linear(a, b))
            if i < len(widths) - 2:
                layers.append(nn.ReLU(inplace=True))
        super().__init__(*layers)


class AffordanceNet(nn.Module):
    """Backbone features at the points a batch needs, then a method-specific head.

    Subclasses set ``backbone`` (a :class:`~methods.backbone.PointNet2Seg`) and implement
    :meth:`head`; they may override :meth:`prepare` (per-sample inputs computed from the clouds)
    and :meth:`needed_points` (which backbone features the head reads).
    """

    ARCH_VERSION: ClassVar[int] = 1
    """Bumped when a change makes older checkpoints of this network unusable."""
    uses_triplets: ClassVar[bool] = False
    """Whether batches are triplets and the loss has a triplet term."""
    score_chunk: ClassVar[int] = 4096
    """Target points per chunk in dense scoring (bounds memory)."""
    context_name: ClassVar[str | None] = None
    """What :meth:`context` is (for example "occlusion-field feature"); None when the head reads
    nothing of the environment or the robot beyond the point's own backbone feature."""

    backbone: nn.Module

    def __init__(self, config: dict[str, Any]):
        super().__init__()
        self.config = dict(config)

    @classmethod
    def default_config(cls, method_name: str) -> dict[str, Any]:
        """The model config of a registered method using this network."""
        return {"backbone": PAPER_BACKBONE.to_dict()}

    @classmethod
    def build(cls, config: dict[str, Any], *, fresh: bool) -> AffordanceNet:
        """A network from its config; ``fresh=False`` when weights (and buffers) come from a checkpoint."""
        return cls(config)

    def prepare(self, scene: SceneBatch, samples: SampleBatch) -> dict[str, Any]:
        """Per-sample inputs derived from the clouds (nothing by default)."""
        return {}

    def needed_points(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any]
    ) -> tuple[Tensor, Tensor]:
        """(cloud, point) pairs whose backbone features the head reads (the target points by default)."""
        return samples.slot, samples.point

    def head(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> NetOutput:
        """Logits (and embedding) from the features."""
        raise NotImplementedError

    def context(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> Tensor:
        """The head's input that carries the environment (:attr:`context_name`), one row per sample.

        :meth:`head` reads ``prep["context"]`` instead when it is there, which is how the
        field-reliance diagnostic (``LearnedMethod.context_reliance``) replaces it by its mean.
        """
        raise NotImplementedError(f"{type(self).__name__} has no context feature")

    def _context(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> Tensor:
        """``prep["context"]`` when a caller put one there, else :meth:`context` (for :meth:`head`)."""
        given = prep.get("context")
        return self.context(scene, samples, prep, table) if given is None else given

    def features(self, scene: SceneBatch, query: tuple[Tensor, Tensor] | None = None) -> FeatureTable:
        """Backbone features, dense (``query=None``) or at the (deduplicated) query pairs."""
        if query is None:
            return FeatureTable.dense(self.backbone(scene.xyz, scene.grouping))
        cloud, point = (q.reshape(-1) for q in query)
        b, n = scene.xyz.shape[:2]
        keys = torch.unique(cloud * n + point)
        cloud, point = keys // n, keys % n
        feats = self.backbone(scene.xyz, scene.grouping, (cloud, point))
        position = torch.full((b, n), -1, dtype=torch.long, device=feats.device)
        position[cloud, point] = torch.arange(len(keys), device=feats.device)
        return FeatureTable(feats, position)

    def forward(
        self, scene: SceneBatch, samples: SampleBatch, table: FeatureTable | None = None
    ) -> NetOutput:
        """Logits for the samples; backbone features computed here unless ``table`` is given."""
        prep = self.prepare(scene, samples)
        if table is None:
            table = self.features(scene, self.needed_points(scene, samples, prep))
        return self.head(scene, samples, prep, table)

    def loss(self, out: NetOutput, samples: SampleBatch) -> tuple[Tensor, dict[str, float]]:
        """Training loss and its parts (BCE on logits by default)."""
        bce = nn.functional.binary_cross_entropy_with_logits(out.logits, samples.label)
        return bce, {"bce": float(bce.detach())}
