"""The wheel works outside the checkout: named scenarios, shipped checkpoints, caches elsewhere.

The wheel is built from a copy of the sources (so the build leaves nothing in the checkout),
installed with ``--no-deps`` into a fresh target folder, and run from a temporary folder with
only that target on the path (the dependencies come from this environment).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import torch

from tests.conftest import ROOT

pytestmark = pytest.mark.sim

SOURCES = ("pyproject.toml", "setup.py", "README.md", "harness", "methods", "scenarios", "checkpoints")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The target folder the wheel was installed into."""
    base = tmp_path_factory.mktemp("wheel")
    source = base / "src"
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, source / name, ignore=shutil.ignore_patterns("__pycache__", "*.log"))
        else:
            source.mkdir(exist_ok=True)
            shutil.copy2(path, source / name)
    dist = base / "dist"
    pip = [sys.executable, "-m", "pip"]
    build = subprocess.run(
        [*pip, "wheel", "--no-deps", "--no-build-isolation", "-q", str(source), "-w", str(dist)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = dist.glob("envaware_bench-*.whl")
    assert wheel.stat().st_size < 80 * 2**20
    names = zipfile.ZipFile(wheel).namelist()
    for scenario in (ROOT / "scenarios").glob("*.yaml"):
        assert f"harness/_shipped/scenarios/{scenario.name}" in names
    for checkpoint in (ROOT / "checkpoints").glob("*.pt"):
        assert f"harness/_shipped/checkpoints/{checkpoint.name}" in names
    target = base / "target"
    install = subprocess.run(
        [*pip, "install", "-q", "--no-deps", "--target", str(target), str(wheel)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert install.returncode == 0, install.stderr[-3000:]
    return target


def _run(target: Path, cwd: Path, *args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("PYTHONPATH", "ENVAWARE_CHECKPOINTS", "ENVAWARE_CACHE")
    }
    env["PYTHONPATH"] = str(target)
    env["ENVAWARE_CACHE"] = str(cwd / "user-cache")
    return subprocess.run(
        [str(target / "bin" / "envaware-bench"), *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip


def _files(folder: Path) -> set[str]:
    return {
        str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts
    }


def test_named_scenarios_from_outside(installed, tmp_path):
    where = subprocess.run(
        [sys.executable, "-c", "import harness, methods; print(harness.__file__); print(methods.__file__)"],
        cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(installed)}, capture_output=True, text=True,
    )  # fmt: skip
    assert all(line.startswith(str(installed)) for line in where.stdout.split()), where.stdout
    proc = _run(installed, tmp_path, "validate", "novel")
    assert proc.returncode == 0, proc.stderr
    assert "novel v3" in proc.stdout and str(installed) in proc.stdout
    listing = _run(installed, tmp_path, "scenarios", "--json")
    assert {"novel", "smoke", "train"} <= {r["name"] for r in json.loads(listing.stdout)}
    (tmp_path / "mine.yaml").write_text("include: smoke\nname: mine\nscenes: 1\n")
    assert _run(installed, tmp_path, "validate", "mine.yaml").returncode == 0
    wrong = _run(installed, tmp_path, "validate", "noval")
    assert wrong.returncode == 2 and "did you mean 'novel'" in wrong.stderr
    version = _run(installed, tmp_path, "--version")
    assert version.stdout.strip() == "envaware-bench 0.1.0"
    usage = _run(installed, tmp_path, "frobnicate")
    assert usage.returncode == 2 and usage.stderr.startswith("usage: envaware-bench")


def test_smoke_run_from_the_wheel(installed, tmp_path):
    before = _files(installed)
    proc = _run(installed, tmp_path, "run", "smoke", "--methods", "ours,random", "--out", "out", "--quiet")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = tmp_path / "out"
    for name in ("affordance.md", "sma.md", "results.json"):
        assert (out / name).is_file()
    results = json.loads((out / "results.json").read_text())
    assert "_shipped/checkpoints" in results["checkpoints"]["directory"]
    shipped = torch.load(ROOT / "checkpoints" / "ours_push.pt", map_location="cpu", weights_only=True)
    assert (
        results["checkpoints"]["ours"]["push"]["sha256"]
        == hashlib.sha256((ROOT / "checkpoints" / "ours_push.pt").read_bytes()).hexdigest()
    )  # the shipped checkpoint loaded, whichever profile it was trained with
    assert results["checkpoints"]["ours"]["push"]["profile"] == shipped["profile"]
    assert _files(installed) == before  # nothing written into the installed package
    assert (tmp_path / "user-cache").is_dir()  # the asset cache went to ENVAWARE_CACHE


def test_missing_checkpoints_folder_says_where(tmp_path):
    from harness.evaluation.run import load_method

    method, _, why = load_method("ours", "push", str(tmp_path / "nowhere"))
    assert method is None and "no checkpoints folder at" in why and "ENVAWARE_CHECKPOINTS" in why
