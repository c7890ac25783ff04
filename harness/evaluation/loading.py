"""Loading a run's methods: the default checkpoints folder, each checkpoint's path and digest.

Its own module because the run's per-scene work and the results page's gallery (which scores a
scene again with the robot elsewhere) both load methods the same way.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path
from typing import Any

from harness.provenance import display_path
from harness.shipped import default_checkpoints

CHECKPOINTS = default_checkpoints()
"""The checkpoints ``harness run`` loads by default (``<method>_<task>.pt``): ``$ENVAWARE_CHECKPOINTS``,
else the shipped ones (the checkout's checkpoints/, or the wheel's copy)."""


def checkpoint_path(directory: Path, method: str, task: str) -> Path:
    """Where the checkpoint of ``method`` for ``task`` lives in a checkpoints directory."""
    return Path(directory) / f"{method}_{task}.pt"


def _file_stamp(path: Path) -> tuple[int, int] | None:
    """(size, mtime_ns) of a file, or None when it is absent: the part of a cache key that sees edits."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_size, st.st_mtime_ns


@functools.lru_cache(maxsize=64)
def _sha256(path: str, stamp: tuple[int, int]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def method_inputs(name: str, task: str, checkpoints: str) -> dict[str, Any]:
    """What a method's cached scores depend on besides the scene: its checkpoint file and digest.

    A changed (restored, retrained, other ``--checkpoints``) checkpoint has another digest, so
    the method is recomputed; a method that needs no checkpoint depends on none.
    """
    from methods.registry import entry

    if not entry(name).needs_training:
        return {"checkpoint": None, "sha256": None}
    path = checkpoint_path(Path(checkpoints), name, task)
    stamp = _file_stamp(path)
    return {
        "checkpoint": display_path(path),
        "sha256": _sha256(str(path), stamp) if stamp is not None else None,
    }


def load_method(name: str, task: str, checkpoints: str) -> tuple[Any, dict[str, Any], str | None]:
    """(method or None, checkpoint metadata, reason it is missing or None).

    Loaded methods are memoised per checkpoint file *state* (size and mtime), so a file replaced
    while a worker lives is read again.
    """
    path = checkpoint_path(Path(checkpoints), name, task)
    return _load_method(name, task, checkpoints, _file_stamp(path))


@functools.lru_cache(maxsize=64)
def _load_method(
    name: str, task: str, checkpoints: str, stamp: tuple[int, int] | None
) -> tuple[Any, dict[str, Any], str | None]:
    from methods.registry import entry, method_class

    row = entry(name)
    try:
        cls = method_class(name)
    except ImportError as exc:
        return None, {}, f"implementation not importable: {exc}"
    if not row.needs_training:
        return cls(), {}, None
    path = checkpoint_path(Path(checkpoints), name, task)
    if stamp is None and not Path(checkpoints).is_dir():
        return (
            None,
            {},
            (
                f"no checkpoints folder at {display_path(checkpoints)}; pass --checkpoints DIR or set "
                "ENVAWARE_CHECKPOINTS to a folder of <method>_<task>.pt files (the repository's checkpoints/)"
            ),
        )
    if stamp is None:
        return (
            None,
            {},
            (
                f"no checkpoint at {display_path(path)}; train one with `python -m harness train {name} "
                f"--task {task} --data DIR --out {display_path(path)}`"
            ),
        )
    try:
        method = cls.load(path)
    except Exception as exc:  # a mismatched or damaged checkpoint: the method is reported missing
        return None, {}, f"{display_path(path)}: {exc}"
    return method, dict(getattr(method, "checkpoint_meta", {}) or {}), None
