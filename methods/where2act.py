"""Where2Act (W2A) and Where2Act with a robot encoder (W2A-R), docs/PROTOCOL.md section 8.

W2A: the backbone's per-point feature at the target point p -> MLP(128 -> 128 -> 1). It knows
nothing of the robot: it is trained on flying-gripper interactions (manifest ``"gripper": true``)
and scores points whatever R is.

W2A-R: the same, plus a robot encoder MLP(R -> 128) whose output is concatenated with the point
feature before the head (MLP(256 -> 128 -> 1)); trained on interactions of the Panda at R. R is
expressed in the network frame (bounding-box centred), like the cloud.
"""

from __future__ import annotations

from typing import Any

import torch

from methods.backbone import BackboneConfig, PointNet2Seg
from methods.data import SampleBatch, SceneBatch
from methods.learned import LearnedMethod
from methods.network import MLP, AffordanceNet, FeatureTable, NetOutput


class RobotEncoder(MLP):
    """MLP(R -> 128): the robot base position in the network frame to a feature (3 -> 128 -> 128)."""

    def __init__(self, dim: int = 128):
        super().__init__([3, dim, dim])


class Where2ActNet(AffordanceNet):
    """Backbone feature at p (and, for W2A-R, the robot feature) -> MLP -> logit."""

    def __init__(self, config: dict[str, Any]):
        super().__init__(config)
        self.backbone = PointNet2Seg(BackboneConfig.from_dict(config["backbone"]))
        feat = self.backbone.feat_dim
        self.use_robot = bool(config["use_robot"])
        self.context_name = "robot feature" if self.use_robot else None
        self.robot_encoder = RobotEncoder(int(config["robot_dim"])) if self.use_robot else None
        width = feat + (int(config["robot_dim"]) if self.use_robot else 0)
        self.mlp = MLP([width, int(config["hidden"]), 1])

    @classmethod
    def default_config(cls, method_name: str) -> dict[str, Any]:
        """W2A: no robot; W2A-R: a 128-d robot feature."""
        return {
            **super().default_config(method_name),
            "use_robot": method_name == "w2a_r",
            "robot_dim": 128,
            "hidden": 128,
        }

    def head(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> NetOutput:
        """MLP on [feature at p (, robot feature)]."""
        x = table(samples.slot, samples.point)
        if self.robot_encoder is not None:
            x = torch.cat([x, self._context(scene, samples, prep, table)], dim=-1)
        return NetOutput(self.mlp(x).squeeze(-1))

    def context(
        self, scene: SceneBatch, samples: SampleBatch, prep: dict[str, Any], table: FeatureTable
    ) -> torch.Tensor:
        """W2A-R's robot feature (its only input beyond the point's own feature); W2A has none."""
        if self.robot_encoder is None:
            return super().context(scene, samples, prep, table)
        return self.robot_encoder(samples.robot)


class Where2Act(LearnedMethod):
    """W2A: per-point affordance from the scene alone, trained with the flying gripper."""

    name = "w2a"
    uses_robot = False
    net_class = Where2ActNet


class Where2ActRobot(LearnedMethod):
    """W2A-R: W2A plus a robot encoder MLP(R -> 128), trained with the Panda at R."""

    name = "w2a_r"
    uses_robot = True
    net_class = Where2ActNet
