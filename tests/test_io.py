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


def test_a_lock_file_removed_between_open_and_lock_is_not_the_one_held(tmp_path, monkeypatch):
    """The holder before us may remove its lock file just after we opened it: we must hold the file
    now at the path, or a third process could create and hold another one beside us."""
    import fcntl
    import os

    target = tmp_path / "run.pt"
    lock = tmp_path / ".run.pt.lock"
    real, calls = fcntl.flock, []

    def flock(f, op):
        real(f, op)
        if op & fcntl.LOCK_EX and not calls:
            calls.append(1)
            lock.unlink()  # the previous holder's release, between our open and our lock
            lock.write_text("")

    monkeypatch.setattr(fcntl, "flock", flock)
    with held(target, "training"):
        assert lock.read_text() == str(os.getpid())  # written into the file at the path
    assert calls == [1] and not lock.exists()


def test_a_claimed_cache_entry_is_refused_to_others_until_released_and_waited_for_on_request(tmp_path):
    """harness.io.claimed: another process building an entry gets False, or waits with wait=True."""
    import time

    from harness.io import claimed

    entry = tmp_path / "cache" / "scene.npz"
    code = (
        "import sys, time\nfrom harness.io import claimed\n"
        f"with claimed({str(entry)!r}) as mine:\n    print(mine, flush=True)\n    time.sleep(1.5)\n"
    )
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "True"
    with claimed(entry) as mine:
        assert mine is False  # busy: left for later
    start = time.monotonic()
    with claimed(entry, wait=True) as mine:
        assert mine is True and time.monotonic() - start > 0.3  # waited for the holder's release
    holder.wait(timeout=30)
    assert not (tmp_path / "cache" / ".scene.npz.lock").exists()


def test_no_writer_keeps_its_own_temporary_name_scheme():
    """Every rename into place of a file or folder happens in harness/io.py (replacing, replacing_dir)."""
    import re

    from tests.conftest import ROOT

    pattern = re.compile(
        r"os\.replace\(|os\.rename\(|\.rename\(|\.replace\((tmp|path|target|out)\b|mkdtemp\(|\.tmp[\"'.]"
    )
    offenders = []
    for package in ("harness", "methods", "scripts"):
        for path in sorted((ROOT / package).rglob("*.py")):
            if path == ROOT / "harness" / "io.py":
                continue
            for number, line in enumerate(path.read_text().splitlines(), 1):
                code = line.split("#", 1)[0]
                if pattern.search(code) and 'tempfile.mkdtemp(prefix="envaware-' not in code:
                    offenders.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not offenders, "\n".join(offenders)
