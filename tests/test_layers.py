"""The import graph of harness/ and methods/: no circles, and imports only point down the layers."""

from __future__ import annotations

import importlib.util

from tests.conftest import ROOT

spec = importlib.util.spec_from_file_location("import_layers", ROOT / "scripts" / "import_layers.py")
layers = importlib.util.module_from_spec(spec)
spec.loader.exec_module(layers)


def test_no_import_circles():
    assert layers.circles(layers.import_graph()) == []


def test_imports_point_down_the_layers_of_the_architecture_diagram():
    assert layers.upward(layers.import_graph()) == []


def test_the_checker_finds_a_circle_and_an_upward_import(tmp_path):
    for package in ("harness", "methods"):
        (tmp_path / package).mkdir()
        (tmp_path / package / "__init__.py").write_text("")
    (tmp_path / "harness" / "errors.py").write_text("def f():\n    from harness.world import scene\n")
    (tmp_path / "harness" / "world").mkdir()
    (tmp_path / "harness" / "world" / "__init__.py").write_text("")
    (tmp_path / "harness" / "world" / "scene.py").write_text("from harness import errors\n")
    graph = layers.import_graph(tmp_path)
    assert layers.circles(graph) == [["harness.errors", "harness.world.scene"]]
    assert layers.upward(graph) == [("harness.errors", "harness.world.scene")]
