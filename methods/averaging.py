"""Averages of a training run's weights, kept beside its last iterate (docs/PROTOCOL.md section 8).

At the reference budget the learning rate never decays (the paper's x0.9 every 5 000 iterations
first acts at 5 000), so the last iterate of Adam at 1e-3 swings from one epoch to the next. Two
averages of the same run cost no extra training and are stored in every checkpoint:

- ``ema``: an exponential moving average of the weights and BatchNorm buffers, updated after every
  optimiser step (:data:`methods.training.TrainConfig.ema_decay`);
- ``swa``: the uniform average (stochastic weight averaging) of the weights and BatchNorm buffers
  after every step of the last :data:`~methods.training.TrainConfig.swa_epochs` epochs.

Both are ``torch.optim.swa_utils.AveragedModel`` with ``use_buffers=True``. Which of the three
weights a checkpoint scores with is :data:`methods.checkpoints.SCORED_WEIGHTS`.
"""

from __future__ import annotations

from typing import Any

import torch
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

AVERAGES = ("ema", "swa")
"""The averages a checkpoint holds beside its last iterate."""


class WeightAverages:
    """The EMA and the SWA of one training run's network (updated by :meth:`update` after each step)."""

    def __init__(self, net: torch.nn.Module, *, ema_decay: float, swa_from_iteration: int):
        self.swa_from_iteration = int(swa_from_iteration)
        """Steps after which every step enters the SWA (the planned run's last ``swa_epochs`` epochs)."""
        self.models: dict[str, AveragedModel] = {
            "ema": AveragedModel(net, multi_avg_fn=get_ema_multi_avg_fn(ema_decay), use_buffers=True),
            "swa": AveragedModel(net, use_buffers=True),
        }

    def update(self, net: torch.nn.Module, iteration: int) -> None:
        """Fold in ``net`` after its ``iteration``-th optimiser step (counted from 1)."""
        self.models["ema"].update_parameters(net)
        if iteration > self.swa_from_iteration:
            self.models["swa"].update_parameters(net)

    def counts(self) -> dict[str, int]:
        """Steps folded into each average so far."""
        return {name: int(m.n_averaged) for name, m in self.models.items()}

    def state_dict(self) -> dict[str, Any]:
        """Per average: its network's state dict and its step count (what a checkpoint stores)."""
        out: dict[str, Any] = {
            name: {"model": m.module.state_dict(), "count": int(m.n_averaged)}
            for name, m in self.models.items()
        }
        out["swa"]["from_iteration"] = self.swa_from_iteration
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (a resumed run goes on averaging where it stopped).

        A run resumed with another epoch count has another SWA window: its SWA starts afresh.
        """
        for name, m in self.models.items():
            saved = state[name]
            if name == "swa" and int(saved.get("from_iteration", -1)) != self.swa_from_iteration:
                continue
            m.module.load_state_dict(saved["model"])
            m.n_averaged.fill_(int(saved["count"]))
