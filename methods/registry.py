"""The method table: short names to lazily imported classes, built-in and plugged in.

Importing a method module pulls in torch and the backbone, so the table stores ``module:Class``
strings and imports on first use (lm-evaluation-harness style); ``harness validate`` never
imports torch. Methods come from three places (docs/ADDING_A_METHOD.md):

- the built-in table :data:`METHODS` (one line per method);
- installed packages, under the entry-point group :data:`ENTRY_POINT_GROUP`
  (``my_method = "my_package.module:MyMethod"`` in their pyproject.toml);
- an import path ``package.module:Class`` wherever a method name is accepted.

A plugin's row is built from its class (``name``, ``title``, ``data``, ``needs_training``, the
docstring's first line); a plugin that fails to import, is not a
:class:`~methods.base.Method` or takes a built-in's name raises :class:`HarnessError` naming it.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Iterable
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
    source: str = "built-in"
    """Where the row comes from: ``built-in``, ``entry point of <distribution>`` or ``import path``."""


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


ENTRY_POINT_GROUP = "envaware_bench.methods"
"""Entry-point group under which installed packages register methods (``name = "pkg.mod:Class"``)."""

_PLUGINS: dict[str, MethodEntry] = {}
"""Plugin rows resolved in this process (entry points and import paths), by method name."""


def is_import_path(spec: str) -> bool:
    """Whether a method spec is an import path ``package.module:Class`` (not a registry name)."""
    module, sep, attr = spec.strip().partition(":")
    return bool(sep and module and attr)


@functools.cache
def entry_points() -> dict[str, tuple[str, str]]:
    """Methods installed packages register: name -> (``module:Class``, distribution). Nothing imported."""
    from importlib.metadata import entry_points as found

    out = {}
    for ep in found(group=ENTRY_POINT_GROUP):
        dist = getattr(ep.dist, "name", None) or "?"
        out[ep.name] = (ep.value, dist)
    return out


def _import(target: str, what: str) -> type[Method]:
    """The class an import path names, checked to be a :class:`~methods.base.Method` subclass."""
    from methods.base import Method

    module_name, _, class_name = target.strip().partition(":")
    try:
        module = importlib.import_module(module_name)
        cls = getattr(module, class_name)
    except Exception as exc:  # noqa: BLE001 - any failure of user code is reported with its name
        raise HarnessError(
            f"{what}: cannot import '{target}' ({type(exc).__name__}: {exc}); check the module is "
            "installed or on PYTHONPATH and the class name is right"
        ) from None
    if not (isinstance(cls, type) and issubclass(cls, Method)):
        raise HarnessError(
            f"{what}: '{target}' is not a subclass of methods.base.Method; a method must subclass "
            "Method (or methods.learned.LearnedMethod) and implement score()"
        )
    return cls


def _plugin_row(name: str, target: str, source: str) -> MethodEntry:
    """A registry row built from a plugin class's own attributes (``title``, ``data``, docstring)."""
    what = f"method plugin '{name}' ({source})"
    cls = _import(target, what)
    if getattr(cls, "name", None) != name:
        raise HarnessError(
            f"{what}: the class's `name` is {getattr(cls, 'name', None)!r}, not {name!r}; set "
            f"`name = {name!r}` on the class (checkpoints are found as <name>_<task>.pt)"
        )
    doc = (cls.__doc__ or "").strip().splitlines()
    return MethodEntry(
        name=name,
        target=target,
        family="plugin",
        needs_training=bool(cls.needs_training),
        title=getattr(cls, "title", None) or name,
        data=getattr(cls, "data", "one_occluder"),
        paper=doc[0] if doc else "",
        source=source,
    )


def register(name: str, target: str, source: str = "import path") -> MethodEntry:
    """Make ``name`` mean the plugin class ``target`` in this process (it is imported and checked)."""
    if name in METHODS or name in ALIASES:
        raise HarnessError(
            f"method plugin '{target}' ({source}) clashes with the built-in method '{name}'; give the "
            "class (and its entry point) another `name`"
        )
    row = _PLUGINS.get(name)
    if row is not None and row.target != target:
        raise HarnessError(
            f"method plugin '{target}' ({source}) clashes with plugin '{row.target}' ({row.source}), "
            f"both named '{name}'; rename one"
        )
    if row is None:
        row = _PLUGINS[name] = _plugin_row(name, target, source)
    return row


def plugin_targets(names: Iterable[str]) -> dict[str, tuple[str, str]]:
    """The plugins among ``names`` as name -> (target, source), to :func:`register` in a worker."""
    return {n: (_PLUGINS[n].target, _PLUGINS[n].source) for n in names if n in _PLUGINS}


def canonical_name(name: str) -> str:
    """The method name for a registry name, alias, entry-point name or ``package.module:Class``.

    Built-in names and aliases resolve without importing anything; an import path is imported
    (its class's ``name`` is the method's name), an entry-point name when first used. Unknown
    names raise with "did you mean".
    """
    spec = name.strip()
    if is_import_path(spec):
        builtin = next((row.name for row in METHODS.values() if row.target == spec), None)
        if builtin is not None:
            return builtin
        cls = _import(spec, f"method '{spec}'")
        short = getattr(cls, "name", None)
        if not isinstance(short, str) or not short or not short.isidentifier():
            raise HarnessError(
                f"method '{spec}': the class needs a `name` (a short identifier such as 'my_method'): "
                "it names the method in tables and its checkpoints <name>_<task>.pt"
            )
        register(short, spec)
        return short
    key = ALIASES.get(spec.lower(), spec.lower())
    if key in METHODS:
        return key
    if spec in _PLUGINS:
        return spec
    if spec in entry_points():
        return spec
    raise HarnessError(unknown("method", name, [*METHODS, *ALIASES, *entry_points(), *_PLUGINS]))


def entry(name: str) -> MethodEntry:
    """The registry row of a method name, alias, entry-point name or import path."""
    key = canonical_name(name)
    if key in METHODS:
        return METHODS[key]
    if key not in _PLUGINS:
        target, dist = entry_points()[key]
        register(key, target, f"entry point of {dist}")
    return _PLUGINS[key]


def method_class(name: str) -> type[Method]:
    """Import and return the class implementing ``name`` (a plugin is checked to subclass Method)."""
    row = entry(name)
    if row.source == "built-in":
        module_name, _, class_name = row.target.partition(":")
        return getattr(importlib.import_module(module_name), class_name)
    return _import(row.target, f"method plugin '{row.name}' ({row.source})")


def plugin_rows() -> tuple[list[MethodEntry], list[str]]:
    """Every installed entry-point plugin as a row (imported and checked), and the errors of broken ones."""
    rows, errors = [], []
    for name, (target, dist) in entry_points().items():
        try:
            rows.append(register(name, target, f"entry point of {dist}"))
        except HarnessError as exc:
            errors.append(str(exc))
    return rows, errors


def resolve_methods(specs: Iterable[str]) -> tuple[list[str], dict[str, str]]:
    """(method names, errors by spec): each spec resolved and its class checked, the broken ones set aside.

    A run evaluates the methods that resolve and reports the others (exit 2 at the end), so one
    broken plugin does not stop the comparison of the rest. ``all`` stands for every built-in
    method and ``learned`` for the built-in ones that need a checkpoint.
    """
    names: list[str] = []
    errors: dict[str, str] = {}
    expanded: list[str] = []
    for spec in specs:  # the scenario file's keywords work on the command line too
        if spec == "all":
            expanded += list(METHODS)
        elif spec == "learned":
            expanded += [name for name in METHODS if METHODS[name].needs_training]
        else:
            expanded.append(spec)
    for spec in expanded:
        try:
            name = canonical_name(spec)
            row = entry(name)
            if row.source != "built-in":
                method_class(name)
        except HarnessError as exc:
            errors[spec] = str(exc)
            continue
        if name not in names:
            names.append(name)
    return names, errors
