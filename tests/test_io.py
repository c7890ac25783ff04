"""harness.io: a file held by one job refuses a second; the hold ends with the job, or its process."""

from __future__ import annotations

import subprocess
import sys

import pytest

from harness.errors import HarnessError
from harness.io import held


def test_a_held_file_refuses_a_second_holder_until_released(tmp_path):
    target = tmp_path / "run.pt"
    with held(target, "training"):
        with pytest.raises(HarnessError, match=r"run.pt: another process \(pid \d+\) is training it"):
            with held(target, "training"):
                pass
    assert not (tmp_path / ".run.pt.lock").exists()
    with held(target, "training"):  # released: free again
        pass


def test_a_killed_holder_leaves_no_hold(tmp_path):
    target = tmp_path / "run.pt"
    code = f"from harness.io import held\nwith held({str(target)!r}, 'training'):\n    import os; os._exit(1)"
    subprocess.run([sys.executable, "-c", code], check=False)
    assert (tmp_path / ".run.pt.lock").exists()  # killed: the file stays, the lock went with the process
    with held(target, "training"):
        pass
