"""Method plugins that cannot be used are named, and the others still run; the example stays small."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT, smoke_variant


@pytest.mark.sim
def test_a_broken_plugin_is_named_and_the_others_still_run(tmp_path):
    """An import path to a class that is not a Method: exit 2 naming it, the built-in still runs.

    One push scene is enough to show the built-in ran (smoke.yaml cut down: a quarter of its work).
    """
    scenario = smoke_variant(tmp_path, "one_push_scene", "name: one_push_scene\nscenes: 1\ntask: push\n")
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "harness", "run", str(scenario), "--methods", "random,json:JSONDecoder",
         "--out", str(out), "--quiet", "--no-rerun"],
        cwd=ROOT, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "json:JSONDecoder" in proc.stderr and "not a subclass of methods.base.Method" in proc.stderr
    results = json.loads((out / "results.json").read_text())
    assert results["methods"] == ["random"] and results["metrics"]["random"]["push"]["sma"] is not None
    assert "json:JSONDecoder" in results["method_errors"]
    assert "json:JSONDecoder left out" in (out / "sma.md").read_text()


def test_plugin_errors_name_the_plugin(tmp_path):
    """Import failures and a clash with a built-in name are HarnessErrors that name the plugin."""
    from harness.errors import HarnessError
    from methods import registry

    with pytest.raises(HarnessError, match="nowhere_pkg.mod:Thing.*cannot import"):
        registry.canonical_name("nowhere_pkg.mod:Thing")
    module = tmp_path / "clashing_plugin.py"
    module.write_text(
        "from methods.random import RandomScores\n\nclass Clash(RandomScores):\n    name = 'ours'\n"
    )
    sys.path.insert(0, str(tmp_path))
    try:
        with pytest.raises(
            HarnessError, match="clashing_plugin:Clash.*clashes with the built-in method 'ours'"
        ):
            registry.canonical_name("clashing_plugin:Clash")
        # The built-in's own import path is the built-in, not a clash.
        assert registry.canonical_name("methods.random:RandomScores") == "random"
    finally:
        sys.path.remove(str(tmp_path))
    names, errors = registry.resolve_methods(["random", "nowhere_pkg.mod:Thing"])
    assert names == ["random"] and list(errors) == ["nowhere_pkg.mod:Thing"]


def test_the_example_is_small_and_uses_only_the_public_interface():
    text = (ROOT / "examples" / "my_method" / "my_method" / "method.py").read_text()
    imports = {
        line.split()[1] for line in text.splitlines() if line.startswith(("from methods", "import methods"))
    }
    assert imports <= {"methods.base", "methods.samples", "methods.learned", "methods.network"}
    assert len(text.splitlines()) < 120
    assert Path(ROOT / "docs" / "ADDING_A_METHOD.md").is_file()
