"""Which procedural targets exist: categories, splits, shape ids, folder names and each shape's seed."""

from __future__ import annotations

import difflib
import zlib

import numpy as np

GENERATOR_VERSION = 2
"""Bumped whenever the geometry of any shape changes; cached folders of another version are rebuilt."""

TARGET_CATEGORIES: tuple[str, ...] = ("cabinet", "table")
"""The procedural target categories."""

TARGET_SPLITS: tuple[str, ...] = ("train", "test")
"""Split names; within a category, ids ``0 .. ntrain-1`` are train, the following ones test."""

SPLIT_COUNTS: dict[str, dict[str, int]] = {
    "cabinet": {"train": 40, "test": 20},
    "table": {"train": 20, "test": 10},
}
"""Number of shapes per category and split."""


def _check_category(category: str) -> str:
    if category in TARGET_CATEGORIES:
        return category
    close = difflib.get_close_matches(str(category), TARGET_CATEGORIES, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise ValueError(f"unknown target category {category!r}{hint} (known: {', '.join(TARGET_CATEGORIES)})")


def num_target_shapes(category: str) -> int:
    """Number of shapes of ``category`` over all splits."""
    return sum(SPLIT_COUNTS[_check_category(category)].values())


def target_shape_ids(category: str, split: str) -> range:
    """The shape ids of ``category`` in ``split`` (``train`` or ``test``)."""
    counts = SPLIT_COUNTS[_check_category(category)]
    if split not in TARGET_SPLITS:
        close = difflib.get_close_matches(str(split), TARGET_SPLITS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown split {split!r}{hint} (known: {', '.join(TARGET_SPLITS)})")
    ntrain = counts["train"]
    return range(0, ntrain) if split == "train" else range(ntrain, ntrain + counts["test"])


def _check_shape_id(category: str, shape_id: int) -> int:
    total = num_target_shapes(category)
    if isinstance(shape_id, bool) or not isinstance(shape_id, int | np.integer) or not 0 <= shape_id < total:
        raise ValueError(f"{category} shape id {shape_id!r} out of range: valid ids are 0..{total - 1}")
    return int(shape_id)


def target_split_of(category: str, shape_id: int) -> str:
    """The split (``train`` / ``test``) that shape ``shape_id`` of ``category`` belongs to."""
    shape_id = _check_shape_id(_check_category(category), shape_id)
    return "train" if shape_id < SPLIT_COUNTS[category]["train"] else "test"


def target_name(category: str, shape_id: int, scale: float = 1.0) -> str:
    """The folder name of a target: ``<category>_<shape_id:03d>`` (plus ``_x<scale>`` when scaled)."""
    name = f"{_check_category(category)}_{_check_shape_id(category, shape_id):03d}"
    return name if scale == 1.0 else f"{name}_x{scale:.3f}"


def target_rng(category: str, shape_id: int) -> np.random.Generator:
    """The generator that draws every random choice of one target."""
    seq = np.random.SeedSequence([zlib.crc32(category.encode()), int(shape_id)])
    return np.random.default_rng(seq)
