"""Methods from outside the repository: the example package installed, trained, run and tabled.

The example (examples/my_method) is pip-installed into a temporary folder put on PYTHONPATH (a
real install: its entry point is found through its dist-info, as in any venv), trained on the
committed datasets for a few seconds, and run on the smoke scenario next to a built-in (in a
copy of the session's smoke run, whose labels it reuses: labels are the same for every method).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def plugin_env(tmp_path_factory) -> dict[str, str]:
    """An environment whose PYTHONPATH holds the installed example package."""
    work = tmp_path_factory.mktemp("plugin")
    source = work / "src"
    shutil.copytree(ROOT / "examples" / "my_method", source)  # the build leaves files: not in the repo
    site = work / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation"]
        + ["--target", str(site), str(source)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _harness(env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "harness", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )


def test_methods_lists_the_installed_plugin(plugin_env):
    proc = _harness(plugin_env, "methods", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = {r["name"]: r for r in json.loads(proc.stdout)}
    assert rows["my_method"]["source"] == "entry point of envaware-my-method"
    assert rows["my_method"]["target"] == "my_method.method:ReachOccluderLR"
    assert rows["ours"]["source"] == "built-in"


def test_train_and_run_a_plugin_beside_a_builtin(plugin_env, smoke_runs, tmp_path):
    ck = tmp_path / "checkpoints"
    for task in ("push", "pull"):
        proc = _harness(
            plugin_env, "train", "my_method", "--task", task, "--data", f"data/train_{task}",
            "--out", str(ck / f"my_method_{task}.pt"), "--quiet",
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert json.loads(proc.stdout.splitlines()[-1])["samples"] > 0
    out = tmp_path / "run"
    shutil.copytree(smoke_runs[0], out)
    proc = _harness(
        plugin_env, "run", "scenarios/smoke.yaml", "--methods", "my_method,random",
        "--checkpoints", str(ck), "--out", str(out), "--quiet", "--no-rerun",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    assert results["methods"] == ["my_method", "random"]
    for task in ("push", "pull"):
        row = results["metrics"]["my_method"][task]
        assert row["missing"] is None and row["ap"] is not None and row["n_sma"] > 0, row
        assert results["checkpoints"]["my_method"][task]["checkpoint"].endswith(f"my_method_{task}.pt")
    assert "Reach+Occluder LR" in (out / "affordance.md").read_text()
    assert "Reach+Occluder LR" in (out / "sma.csv").read_text()
    scene = json.loads((out / "cache" / "push" / "scene_0000.json").read_text())
    before = json.loads((smoke_runs[0] / "cache" / "push" / "scene_0000.json").read_text())
    assert "rebuild" in scene["timings"] and scene["labels"] == before["labels"]  # labels reused
