"""`--address`: a real Ray head on loopback runs a collection and a harness run like the inline path.

The test starts its own head (``ray start --head --block`` on 127.0.0.1, in a temporary folder),
connects the CLI to it with ``--address`` and stops exactly the head it started (terminating the
blocking ``ray start`` process ends the processes it launched); ``ray stop`` is never called,
since it would stop every Ray process on the machine.
"""

from __future__ import annotations

import json
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import pytest

from tests.conftest import ROOT, collect_command, smoke_variant
from tests.data.test_collect import _records

pytestmark = pytest.mark.sim

RAY = Path(sys.executable).parent / "ray"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_head():
    """The address of a Ray head started on loopback for this module, stopped afterwards."""
    if not RAY.exists():
        pytest.skip(f"no ray command next to {sys.executable}")
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="rayh", dir="/tmp")  # short: Ray's socket paths have a length limit
    head = subprocess.Popen(
        [
            str(RAY),
            "start",
            "--head",
            "--block",
            f"--port={port}",
            "--node-ip-address=127.0.0.1",
            "--num-cpus=2",
            "--include-dashboard=false",
            "--disable-usage-stats",
            f"--temp-dir={temp}",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    address = f"127.0.0.1:{port}"
    try:
        deadline = time.time() + 120
        while True:
            if head.poll() is not None:
                pytest.fail(f"ray start exited {head.returncode}: {head.stderr.read()[-2000:]}")
            ok = subprocess.run(
                [str(RAY), "status", f"--address={address}"], capture_output=True, text=True, timeout=60
            )
            if ok.returncode == 0:
                break
            if time.time() > deadline:
                pytest.fail(f"the Ray head at {address} did not come up: {ok.stderr[-1000:]}")
            time.sleep(1.0)
        yield address
    finally:
        head.send_signal(signal.SIGTERM)
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            head.kill()
            head.wait()
        shutil.rmtree(temp, ignore_errors=True)


@pytest.fixture(scope="module")
def one_scene(tmp_path_factory) -> Path:
    """smoke.yaml with one scene: push and pull still give the two workers a scene each."""
    return smoke_variant(tmp_path_factory.mktemp("scn"), "one_scene", "name: one_scene\nscenes: 1\n")


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "harness", *args], cwd=ROOT, capture_output=True, text=True, timeout=900
    )


def test_collection_through_address_equals_inline(ray_head, tiny, straight, tmp_path):
    """The inline reference is the session's shared collection of ``tiny`` (tests/conftest.py)."""
    remote = tmp_path / "remote"
    command = collect_command(tiny, remote, "--address", ray_head, "--workers", "2")
    proc = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    pd.testing.assert_frame_equal(_records(remote), _records(straight))


def test_harness_run_through_address_equals_inline(ray_head, one_scene, tmp_path):
    metrics = {}
    for name, extra in (("inline", []), ("remote", ["--address", ray_head, "--workers", "2"])):
        out = tmp_path / name
        proc = _run(["run", str(one_scene), "--methods", "random,rrt_ca", "--out", str(out), *extra])
        assert proc.returncode == 0, proc.stderr[-2000:]
        result = json.loads((out / "results.json").read_text())
        metrics[name] = (result["metrics"], result["labels"])
        assert (out / "predictions.parquet").is_file()
    assert metrics["remote"] == metrics["inline"]
