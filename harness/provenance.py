"""Where a result came from: the code version and the package versions recorded with it."""

from __future__ import annotations

import functools
import hashlib
import subprocess
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("torch", "sapien", "mani-skill", "ompl", "rerun-sdk", "numpy", "scikit-learn", "ray")


@functools.cache
def code_version() -> str:
    """``git rev-parse HEAD`` of the harness checkout, or ``unknown`` outside one.

    Read once per process: a long job records the commit it started from, not one committed
    while it ran (whose code it never loaded).
    """
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


SOURCES = ("harness", "methods")
"""The packages whose code decides scenes, labels, scores and rollouts (:func:`source_digest`)."""


@functools.cache
def source_digest() -> str:
    """SHA-256 (16 hex digits) of the harness's and methods' Python code and ``pyproject.toml``.

    What a cached result depends on, as a cache key: unlike :func:`code_version` (the commit,
    recorded as provenance) it stays the same across commits that change no code (results,
    frozen shards, docs), so a long run resumes across them, and it changes with uncommitted
    code edits, which the commit does not see. The code is each module's syntax tree without its
    docstrings (:func:`code_text`), so an edit of a comment, a docstring or the layout keeps it.
    """
    return _digest(())


PRESENTATION = (
    "harness/__main__.py",
    "harness/cli/__init__.py",
    "harness/cli/bench.py",
    "harness/cli/commands.py",
    "harness/cli/descriptions.py",
    "harness/cli/docs.py",
    "harness/cli/parser.py",
    "harness/bench/__init__.py",
    "harness/bench/agreement.py",
    "harness/bench/assets.py",
    "harness/bench/dense.py",
    "harness/bench/influence.py",
    "harness/bench/mjcf.py",
    "harness/bench/outside.py",
    "harness/bench/pipeline.py",
    "harness/bench/training.py",
    "harness/bench/world.py",
    "harness/evaluation/report.py",
    "harness/evaluation/labelled.py",
    "harness/evaluation/tables.py",
    "harness/evaluation/leaderboard.py",
    "harness/evaluation/claims.py",
    "harness/evaluation/recording.py",
    "harness/evaluation/recheck.py",
    "harness/evaluation/gallery.py",
    "harness/evaluation/noise.py",
    "harness/evaluation/reliance.py",
    "harness/evaluation/page.py",
    "harness/world/target_report.py",
    "methods/curves.py",
    "methods/train_set.py",
)
"""Modules that present or drive results and compute none of a scene's: the command line,
benchmarks, learning curves, tables, leaderboard, the paper's claims, the Rerun recording and
rechecks. No per-scene work imports them (``tests/evaluation/test_scene_work.py`` checks it in a
process that evaluates a scene), so :func:`scene_code_digest` leaves them out."""


@functools.cache
def scene_code_digest() -> str:
    """:func:`source_digest` less the :data:`PRESENTATION` modules: the key of a run's per-scene results.

    A reference run takes several sessions; a fix to a table, the recording or the command line
    must not void the scenes it has finished, and cannot change them.
    """
    return _digest(PRESENTATION)


LINEAGE = "harness/scene_lineage.py"
"""The declared equivalences of scene-code digests: left out of every digest (it names them)."""


def _digest(skip: tuple[str, ...]) -> str:
    digest = hashlib.sha256()
    files = [p for package in SOURCES for p in (ROOT / package).rglob("*.py")] + [ROOT / "pyproject.toml"]
    for path in sorted(files):
        name = path.relative_to(ROOT).as_posix()
        if path.is_file() and name not in skip and name != LINEAGE:
            body = path.read_bytes() if path.suffix != ".py" else code_text(path.read_bytes())
            digest.update(name.encode() + b"\0" + body + b"\0")
    return digest.hexdigest()[:16]


def code_text(source: bytes) -> bytes:
    """A module's code without comments, docstrings and layout: its syntax tree, dumped.

    Every statement that is a bare string (a module, class or function docstring, or a field's
    docstring after it) is dropped; nothing executes them. ``ast.dump`` leaves out line numbers.
    """
    import ast

    tree = ast.parse(source)
    for node in ast.walk(tree):
        for field in ("body", "orelse", "finalbody"):
            body = getattr(node, field, None)
            if isinstance(body, list) and body and isinstance(body[0], ast.stmt):
                kept = [
                    stmt
                    for stmt in body
                    if not (
                        isinstance(stmt, ast.Expr)
                        and isinstance(stmt.value, ast.Constant)
                        and isinstance(stmt.value.value, str)
                    )
                ]
                setattr(node, field, kept or [ast.Pass()])
    return ast.dump(tree).encode()


@functools.cache
def machine() -> str:
    """This machine in one line: architecture, CPU model, cores, Python.

    Recorded with every simulated result: PhysX, IK and the planner's floating point follow
    the CPU, so a rare contact-rich attempt can end differently on another CPU model.
    """
    import os
    import platform

    model = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    python = f"{platform.python_implementation()} {platform.python_version()}"
    return f"{platform.machine()} {model}, {os.cpu_count()} cores, {python}"


def package_versions() -> dict[str, str]:
    """Installed versions of the stack's main packages."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


def display_path(path: str | Path) -> str:
    """A path as results quote it: relative to the repository when inside it, else absolute.

    Committed tables must not carry the absolute path of the machine that made them.
    """
    p = Path(path).resolve()
    try:
        return str(p.relative_to(ROOT))
    except ValueError:
        return str(p)


def resolve_display_path(text: str | Path) -> Path:
    """The path a :func:`display_path` string names (relative ones are below the repository)."""
    p = Path(text)
    return p if p.is_absolute() else ROOT / p
