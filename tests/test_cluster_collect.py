"""`--address`: a real Ray head on loopback runs a collection like the inline path.

The head is the session's ``ray_head`` (tests/conftest.py); the inline reference is the
session's shared collection of ``tiny``.
"""

from __future__ import annotations

import subprocess

import pandas as pd
import pytest

from tests.conftest import ROOT, collect_command
from tests.data.test_collect import _records

pytestmark = pytest.mark.sim


def test_collection_through_address_equals_inline(ray_head, tiny, straight, tmp_path):
    remote = tmp_path / "remote"
    command = collect_command(tiny, remote, "--address", ray_head, "--workers", "2")
    proc = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    pd.testing.assert_frame_equal(_records(remote), _records(straight))
