"""Seed streams: every random draw comes from a generator derived from (scenario seed, purpose, index).

Streams are independent by construction (numpy SeedSequence spawn keys), so adding a scene, a
method or a proposal never shifts the randomness of another one, and any record can be replayed
alone from its purpose and index.
"""

from __future__ import annotations

import zlib

import numpy as np


def purpose_key(purpose: str) -> int:
    """A stable 32-bit integer for a purpose name (Python's ``hash`` is salted per process)."""
    return zlib.crc32(purpose.encode("utf-8"))


def seed_sequence(seed: int, purpose: str, *index: int) -> np.random.SeedSequence:
    """The SeedSequence of stream ``purpose`` at ``index`` under scenario ``seed``."""
    if seed < 0 or any(i < 0 for i in index):
        raise ValueError(f"seeds and indices must be non-negative, got seed={seed}, index={index}")
    return np.random.SeedSequence(entropy=seed, spawn_key=(purpose_key(purpose), *index))


def rng(seed: int, purpose: str, *index: int) -> np.random.Generator:
    """A fresh numpy Generator for stream ``purpose`` at ``index`` under scenario ``seed``."""
    return np.random.default_rng(seed_sequence(seed, purpose, *index))


def int_seed(seed: int, purpose: str, *index: int) -> int:
    """A 31-bit integer seed for libraries that take a plain int (OMPL, torch)."""
    return int(seed_sequence(seed, purpose, *index).generate_state(1, dtype=np.uint32)[0] & 0x7FFFFFFF)
