"""Per-scene work loads no module that the scene key (``provenance.scene_code_digest``) leaves out."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.sim

SCENE_WORK = """
import sys
from pathlib import Path

from harness.evaluation.run import evaluate_scene
from harness.provenance import PRESENTATION, ROOT

result = evaluate_scene(sys.argv[1], "push", ("random", "rrt_ca", "ours"), sys.argv[2], sys.argv[3], {}, 1, 0)
assert not result.get("failed") and result["methods"]["ours"]["missing"] is None, result
loaded = {Path(m.__file__).resolve() for m in list(sys.modules.values()) if getattr(m, "__file__", None)}
print("imported:", [name for name in PRESENTATION if (ROOT / name).resolve() in loaded])
"""


def test_scene_work_imports_no_module_the_scene_key_leaves_out(tmp_path):
    """scene_code_digest skips the PRESENTATION modules: labelling, scoring and rollouts never load them."""
    args = [str(ROOT / "scenarios" / "smoke.yaml"), str(ROOT / "checkpoints"), str(tmp_path)]
    proc = subprocess.run(
        [sys.executable, "-c", SCENE_WORK, *args], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "imported: []" in proc.stdout, proc.stdout
