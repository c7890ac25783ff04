"""The method table: short names to lazily imported classes.

Importing a method module pulls in torch and the backbone, so the table stores ``module:Class``
strings and imports on first use (lm-evaluation-harness style); ``harness methods`` and
``harness validate`` never import torch.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

from harness.errors import HarnessError, unknown

if TYPE_CHECKING:
    from methods.base import Method


@dataclass(frozen=True)
class MethodEntry:
    """One registry row."""

    name: str
    """Short name used in scenarios, CLI flags and tables."""
    target: str
    """``module:Class`` of the implementation, imported on first use."""
    family: str
    """Which line of work the method belongs to (Where2Act, O2O-Afford, ours, planning, floor)."""
    needs_training: bool
    """Whether a checkpoint is needed before the method can score points."""
    title: str
    """The method's name in the paper's tables."""
    data: str = "one_occluder"
    """Training data it expects: ``one_occluder``, ``multi_occluder``, ``gripper`` or ``none``."""
    paper: str = ""
    """What the method is, as the paper (and the work it cites) names it."""


METHODS: dict[str, MethodEntry] = {
    e.name: e
    for e in (
        MethodEntry(
            "w2a",
            "methods.where2act:Where2Act",
            "where2act",
            True,
            "W2A",
            "gripper",
            "Where2Act (Mo et al., ICCV 2021): flying-gripper actionable affordance",
        ),
        MethodEntry(
            "w2a_r",
            "methods.where2act:Where2ActRobot",
            "where2act",
            True,
            "W2A-R",
            paper="Where2Act with the robot arm and a robot encoder (robot-aware, environment-blind)",
        ),
        MethodEntry(
            "o2o",
            "methods.o2o:O2OAfford",
            "o2o",
            True,
            "O2O",
            paper="O2O-Afford (Mo et al., CoRL 2021): object-object affordance, robot and scene as inputs",
        ),
        MethodEntry(
            "o2o_m",
            "methods.o2o:O2OAffordMulti",
            "o2o",
            True,
            "O2O-M",
            "multi_occluder",
            "O2O-Afford trained on scenes with multiple occluders",
        ),
        MethodEntry(
            "ours_no_of",
            "methods.envaware:OursNoField",
            "ours",
            True,
            "Ours w/o OF",
            paper="Environment-aware affordance without the occluder field (ablation)",
        ),
        MethodEntry(
            "ours_no_cl",
            "methods.envaware:OursNoContrastive",
            "ours",
            True,
            "Ours w/o CL",
            paper="Environment-aware affordance without contrastive learning (ablation)",
        ),
        MethodEntry(
            "ours",
            "methods.envaware:EnvironmentAware",
            "ours",
            True,
            "Ours",
            paper="Learning Environment-Aware Affordance for 3D Articulated Object Manipulation "
            "under Occlusions (NeurIPS 2023)",
        ),
        MethodEntry(
            "rrt_ca",
            "methods.rrt_ca:RRTCollisionAware",
            "planning",
            False,
            "RRT-CA",
            "none",
            "Collision-avoidance RRT-Connect planner (OMPL) on the observed cloud, uniform points",
        ),
        MethodEntry(
            "random",
            "methods.random:RandomScores",
            "floor",
            False,
            "Random",
            "none",
            "Uniform random scores (a floor, not in the paper)",
        ),
    )
}

ALIASES: dict[str, str] = {
    "where2act": "w2a",
    "w2a-r": "w2a_r",
    "o2o-afford": "o2o",
    "o2o-m": "o2o_m",
    "rrt-ca": "rrt_ca",
    "envaware": "ours",
}


def canonical_name(name: str) -> str:
    """The registry name for ``name`` or an alias; unknown names raise with "did you mean"."""
    key = name.strip().lower()
    key = ALIASES.get(key, key)
    if key not in METHODS:
        raise HarnessError(unknown("method", name, [*METHODS, *ALIASES]))
    return key


def entry(name: str) -> MethodEntry:
    """The registry row of a method name or alias."""
    return METHODS[canonical_name(name)]


def method_class(name: str) -> type[Method]:
    """Import and return the class implementing ``name``."""
    row = entry(name)
    module_name, _, class_name = row.target.partition(":")
    module = importlib.import_module(module_name)
    return getattr(module, class_name)
