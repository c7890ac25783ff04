"""Shared fixtures."""

from __future__ import annotations

import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
COLLECT_LIMIT = 4
"""Units (anchors with their pairs) of the small push collection the collection tests share."""
SMOKE_METHODS = "random,rrt_ca,ours"
"""The methods of the shared smoke runs: two that need no checkpoint, and Ours without one (missing)."""


def smoke_variant(directory: Path, name: str, overrides: str) -> Path:
    """Write ``directory/<name>.yaml``: scenarios/smoke.yaml with the YAML lines ``overrides`` on top.

    The tests that need a cut-down or altered smoke scenario (fewer scenes, one task, another
    occluder source) write it through this instead of each spelling out the include.
    """
    path = directory / f"{name}.yaml"
    path.write_text(f"include: {SCENARIOS / 'smoke.yaml'}\n{overrides}")
    return path


@pytest.fixture
def write_yaml(tmp_path: Path):
    """Write a YAML text to a file in tmp_path and return its path."""

    def _write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return _write


def labelled_scene(index: int, labels: list[int], methods: dict) -> dict:
    """A per-scene evaluation result as ``harness run`` caches it (one occluder, no simulation)."""
    return {
        "scene": index,
        "task": "push",
        "failed": None,
        "occluders": 1,
        "occluder_categories": ["jar"],
        "labels": [
            {"point": k, "label": y, "reason": "success" if y else "no_motion", "robot": 0}
            for k, y in enumerate(labels)
        ],
        "methods": methods,
    }


def collect_command(scenario: Path, out: Path, *extra: str) -> list[str]:
    """``harness collect`` of push units of ``scenario`` into ``out``, stopped after COLLECT_LIMIT."""
    return [
        sys.executable, "-m", "harness", "collect", str(scenario), "--task", "push", "--out", str(out),
        "--limit", str(COLLECT_LIMIT), "--quiet", *extra,
    ]  # fmt: skip


SHARED = {
    "tests/evaluation/test_run.py": "smoke",
    "tests/evaluation/test_page.py": "smoke",
    "tests/test_plugins.py": "smoke",
    "tests/test_cluster_run.py": "smoke",
    "tests/data/test_collect.py": "collect",
    "tests/test_cluster_collect.py": "collect",
}
"""Test files that share a session fixture (``smoke_runs``, ``straight``): each group runs on one
pytest-xdist worker, so the fixture is made once. Any other file is a group of its own."""
FIRST = ("smoke", "collect", "tests/methods/test_methods.py", "tests/interaction/test_agreement.py")
"""The longest groups, started first so that they do not end the run alone."""


def pytest_configure(config) -> None:
    """Markers registered here, not in pyproject.toml (whose bytes are part of the scene-code digest)."""
    config.addinivalue_line(
        "markers",
        "integration: a slow end-to-end check of a path the fast tier also covers in part; "
        "`make test-integration` runs these, and CI runs both tiers",
    )


def _group(nodeid: str) -> str:
    path = nodeid.split("::")[0]
    return SHARED.get(path, path)


def pytest_collection_modifyitems(items) -> None:
    """The longest groups first, each group's files together (stable: files and tests keep their order)."""
    rank = {group: k for k, group in enumerate(FIRST)}
    items.sort(key=lambda item: rank.get(_group(item.nodeid), len(FIRST)))


try:
    from xdist.scheduler import LoadScopeScheduling
except ImportError:  # the suite also runs without pytest-xdist, on one process
    LoadScopeScheduling = None

if LoadScopeScheduling is not None:

    class _GroupScheduling(LoadScopeScheduling):
        """pytest-xdist's scope scheduling with :data:`SHARED`'s groups as the scopes (files otherwise).

        (xdist's own ``--dist loadgroup`` reads ``xdist_group`` marks into node ids, which
        pytest 9 no longer lets a plugin rewrite, so its groups fall apart into single tests.)
        """

        def _split_scope(self, nodeid: str) -> str:
            return _group(nodeid)

    def pytest_xdist_make_scheduler(config, log):
        """Our groups under ``--dist loadgroup``; the collection's order, which runs the longest first."""
        if config.getvalue("dist") != "loadgroup":
            return None
        config.option.loadscopereorder = False
        return _GroupScheduling(config, log)


def harness_run(scenario: str | Path, out: Path, checkpoints: Path, methods: str, *extra: str, env=None):
    """``harness run SCENARIO --methods M --checkpoints C --out OUT --quiet ...`` in a subprocess."""
    args = ["--methods", methods, "--checkpoints", str(checkpoints), "--out", str(out), "--quiet", *extra]
    return subprocess.run(
        [sys.executable, "-m", "harness", "run", str(scenario), *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )


@pytest.fixture(scope="session")
def smoke_runs(tmp_path_factory) -> list[Path]:
    """Two runs of scenarios/smoke.yaml with SMOKE_METHODS: inline, and on two Ray workers.

    Scheduling must not matter, so the two are compared. Session-scoped: the run, plugin and
    cluster tests read the same runs (their files are one group of :data:`SHARED`), and a test that
    needs a run directory of its own copies one. Ours has no checkpoint in either run (the empty
    folder is shared, so the missing reasons name the same path).
    """
    outs = []
    empty = tmp_path_factory.mktemp("no_checkpoints")
    for k, workers in enumerate(("1", "2")):
        out = tmp_path_factory.mktemp(f"run{k}")
        proc = harness_run("scenarios/smoke.yaml", out, empty, SMOKE_METHODS, "--workers", workers)
        assert proc.returncode == 0, proc.stderr[-3000:]
        outs.append(out)
    return outs


RAY = Path(sys.executable).parent / "ray"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def ray_head():
    """A Ray head on loopback for this session (one per xdist worker that asks), stopped afterwards.

    It is started with ``ray start --head --block`` in a temporary folder and stopped by ending
    exactly that process (which ends the processes it launched); ``ray stop`` is never called,
    since it would stop every Ray process on the machine.
    """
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
            try:  # a closed port costs nothing to try; `ray status` (a Python process) asks once it opens
                socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
            except OSError:
                if time.time() > deadline:
                    pytest.fail(f"the Ray head at {address} did not open its port")
                time.sleep(0.5)
                continue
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


@pytest.fixture(scope="session")
def tiny(tmp_path_factory) -> Path:
    """A scenario like smoke.yaml with two anchors per scene (more, faster units)."""
    return smoke_variant(
        tmp_path_factory.mktemp("scn"), "tiny", "name: tiny\ncollection:\n  anchors_per_scene: 2\n"
    )


@pytest.fixture(scope="session")
def straight(tiny, tmp_path_factory) -> Path:
    """One inline collection of ``tiny``, the reference the resumed, 2-worker and cluster ones must equal.

    Session-scoped: tests/data and tests/test_cluster_collect.py compare against the same one
    instead of simulating it twice (both are one group of :data:`SHARED`). Tests only read it.
    """
    out = tmp_path_factory.mktemp("straight") / "ds"
    proc = subprocess.run(collect_command(tiny, out), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return out
