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


METHODS: dict[str, MethodEntry] = {
    e.name: e
    for e in (
        MethodEntry("w2a", "methods.where2act:Where2Act", "where2act", True, "W2A", "gripper"),
        MethodEntry("w2a_r", "methods.where2act:Where2ActRobot", "where2act", True, "W2A-R"),
        MethodEntry("o2o", "methods.o2o:O2OAfford", "o2o", True, "O2O"),
        MethodEntry("o2o_m", "methods.o2o:O2OAffordMulti", "o2o", True, "O2O-M", "multi_occluder"),
        MethodEntry("ours_no_of", "methods.envaware:OursNoField", "ours", True, "Ours w/o OF"),
        MethodEntry("ours_no_cl", "methods.envaware:OursNoContrastive", "ours", True, "Ours w/o CL"),
        MethodEntry("ours", "methods.envaware:EnvironmentAware", "ours", True, "Ours"),
        MethodEntry("rrt_ca", "methods.rrt_ca:RRTCollisionAware", "planning", False, "RRT-CA", "none"),
        MethodEntry("random", "methods.random:RandomScores", "floor", False, "Random", "none"),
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
