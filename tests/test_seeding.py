"""Seed streams are deterministic and independent of each other."""

from __future__ import annotations

import numpy as np
import pytest

from harness import seeding


def test_same_key_same_stream():
    a = seeding.rng(5, "scene", 3).random(10)
    b = seeding.rng(5, "scene", 3).random(10)
    assert np.array_equal(a, b)


def test_streams_differ_by_seed_purpose_and_index():
    base = seeding.rng(5, "scene", 3).random(4)
    for other in (
        seeding.rng(6, "scene", 3),
        seeding.rng(5, "robot", 3),
        seeding.rng(5, "scene", 4),
        seeding.rng(5, "scene", 3, 0),
    ):
        assert not np.array_equal(base, other.random(4))


def test_adding_streams_does_not_shift_others():
    # Drawing scenes 0..9 in any order, with or without a new purpose in between, gives the same values.
    forward = [seeding.rng(1, "scene", i).random() for i in range(10)]
    _ = [seeding.rng(1, "new_method", i).random(100) for i in range(10)]
    backward = [seeding.rng(1, "scene", i).random() for i in reversed(range(10))][::-1]
    assert forward == backward


def test_int_seed_range_and_determinism():
    s = seeding.int_seed(3, "ompl", 1, 2)
    assert 0 <= s < 2**31 and s == seeding.int_seed(3, "ompl", 1, 2)
    assert s != seeding.int_seed(3, "ompl", 1, 3)


def test_purpose_key_is_stable_across_processes():
    # crc32, fixed forever: changing it would reshuffle every dataset.
    assert seeding.purpose_key("scene") == 0xD979EFDA
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", "from harness.seeding import purpose_key;print(purpose_key('scene'))"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert int(out.stdout) == seeding.purpose_key("scene")


def test_negative_rejected():
    with pytest.raises(ValueError):
        seeding.rng(-1, "scene")
