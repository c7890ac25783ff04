"""Check the import graph of harness/ and methods/: no circles, and every import points down the layers.

Every ``import`` counts, also one inside a function: a lazy import still ties the two modules
together. ``LAYERS`` is the diagram of docs/ARCHITECTURE.md, bottom first; a module may import
its own layer and the layers below. Usage (exit 1 on a circle or an upward import)::

    python scripts/import_layers.py
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LAYERS: tuple[tuple[str, ...], ...] = (
    (
        "harness.errors",
        "harness.seeding",
        "harness.io",
        "harness.provenance",
        "harness.parallel",
        "harness.shipped",
        "harness.scene_lineage",
    ),
    ("harness.assets",),
    ("harness.scenario", "methods.registry"),
    ("harness.world",),
    ("harness.recording", "harness.interaction"),
    ("harness.data",),
    ("methods",),
    ("harness.evaluation",),
    ("harness.bench",),
    ("harness.cli", "harness.__main__", "harness"),
)
"""Module prefixes per layer, bottom first (the longest prefix that names a module decides)."""

ALLOWED_UPWARD: dict[tuple[str, str], str] = {
    ("methods.registry", "methods.base"): "the registry sits beside the scenario schema, which checks "
    "method names against its table; it imports a method's class (and Method, to check it) only when "
    "that method is asked for",
}
"""The upward imports the diagram names, each with its reason."""


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of harness/ and methods/ by dotted name (a package by its own name)."""
    found = {}
    for package in ("harness", "methods"):
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            found[name] = path
    return found


def _targets(name: str, path: Path, node: ast.Import | ast.ImportFrom, known: dict[str, Path]) -> list[str]:
    if isinstance(node, ast.Import):
        wanted = [alias.name for alias in node.names]
    else:
        base = node.module or ""
        if node.level:
            package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
            package = package[: len(package) - (node.level - 1)]
            base = ".".join(package + ([base] if base else []))
        # ``from pkg import mod`` imports the module pkg.mod; ``from mod import name`` imports mod.
        wanted = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]
    out = []
    for target in wanted:
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target and target != name and not name.startswith(target + "."):
            out.append(target)
    return out


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Module -> the harness/methods modules it imports anywhere in its body."""
    known = modules(root)
    graph: dict[str, set[str]] = {name: set() for name in known}
    for name, path in known.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import | ast.ImportFrom):
                graph[name].update(_targets(name, path, node, known))
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph)))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def layer_of(name: str) -> int:
    """The index in :data:`LAYERS` of the longest prefix that names ``name`` or a package above it."""
    best, best_len = None, -1
    for level, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (name == prefix or name.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = level, len(prefix)
    if best is None:
        raise KeyError(f"{name} is in no layer of scripts/import_layers.py LAYERS: add it")
    return best


def upward(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Imports from a module to a module of a higher layer."""
    return sorted(
        (a, b)
        for a, targets in graph.items()
        for b in targets
        if layer_of(b) > layer_of(a) and (a, b) not in ALLOWED_UPWARD
    )


def main() -> int:
    """Print every circle and upward import; exit 1 if there is one."""
    graph = import_graph()
    found = circles(graph)
    for component in found:
        print("circle:", " <-> ".join(component))
    up = upward(graph)
    for a, b in up:
        print(f"upward import: {a} -> {b}")
    edges = sum(len(t) for t in graph.values())
    print(f"{len(graph)} modules, {edges} imports: {len(found)} circles, {len(up)} upward imports")
    return 1 if found or up else 0


if __name__ == "__main__":
    raise SystemExit(main())
