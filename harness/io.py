"""Atomic file writes, shared by every stage that leaves files behind (data, evaluation, assets, methods).

A file is written under a temporary name beside it and renamed over the target, so a reader (a
resumed job, another worker) sees the old file or the new one, never half of one.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def replacing(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """A temporary path to write ``path``'s new content to; renamed over ``path`` when the block ends.

    ``suffix`` ends the temporary name, for writers that insist on one (``np.savez`` appends
    ``.npz`` otherwise). If the block raises, the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp{suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (never a half file)."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)
