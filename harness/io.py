"""Atomic file writes, shared by every stage that leaves files behind (data, evaluation, assets, methods).

A file is written under a temporary name beside it and renamed over the target, so a reader (a
resumed job, another worker) sees the old file or the new one, never half of one; a directory is
filled under a temporary name and renamed into place whole (:func:`replacing_dir`). The temporary
names are per process and random (:func:`temporary_name`), so processes that share a cache (two
trainings on one dataset, Ray workers on one machine) never take each other's files away. Every
writer of a shared file goes through these helpers; none keeps its own temporary-name scheme
(``tests/test_io.py`` checks the sources). A job that
rewrites one file for hours (a training run) holds it with :func:`held`, so a second process
started on the same file stops at once instead of interleaving its saves with the first's.
"""

from __future__ import annotations

import contextlib
import functools
import os
import secrets
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

from harness.errors import HarnessError


def temporary_name(path: str | os.PathLike[str], suffix: str = "") -> Path:
    """A name beside ``path`` that no other writer uses: ``.<name>.<pid>-<random>.tmp<suffix>``.

    The process id keeps processes apart (Ray workers, two trainings on one dataset), the random
    part keeps threads and a reused pid apart; the leading dot and ``.tmp`` keep it out of git.
    """
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp{suffix}")


@contextlib.contextmanager
def replacing(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """A temporary path to write ``path``'s new content to; renamed over ``path`` when the block ends.

    ``suffix`` ends the temporary name, for writers that insist on one (``np.savez`` appends
    ``.npz`` otherwise). If the block raises, the temporary file is removed and ``path`` is untouched.
    Processes that write the same file at once each write their own temporary file; the last rename
    wins, and a reader sees one whole file or another, never half of one.
    """
    path = Path(path)
    tmp = temporary_name(path, suffix)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def replacing_dir(
    path: str | os.PathLike[str], *, complete: Callable[[Path], bool] = Path.is_dir
) -> Iterator[Path]:
    """A temporary directory to fill with ``path``'s content; renamed to ``path`` when the block ends.

    A reader never sees a half-filled ``path``: it appears whole, by one rename. When another process
    renamed its own copy into place first (``complete(path)`` holds), that copy is kept and ours is
    discarded, so writers of the same content all succeed. An existing ``path`` that is not
    ``complete`` (an old version, debris) is moved aside and removed first. If the block raises,
    the temporary directory is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_name(path)
    tmp.mkdir()
    try:
        yield tmp
        if path.exists() and not complete(path):
            aside = temporary_name(path, ".old")
            with contextlib.suppress(FileNotFoundError):  # another process moved it first
                os.rename(path, aside)
            shutil.rmtree(aside, ignore_errors=True)
        try:
            os.rename(tmp, path)
        except OSError:
            if not complete(path):  # a rename onto a non-empty directory fails: someone else's won
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def write_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (never a half file)."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)


@contextlib.contextmanager
def held(path: str | os.PathLike[str], what: str) -> Iterator[None]:
    """Hold ``path`` for this process while the block runs: another process holding it is an error.

    An advisory lock (``fcntl.flock``, released by the kernel when the process dies, so a killed
    job never leaves it stuck) on ``.<name>.lock`` beside ``path``, which records the holder's pid
    and is removed on release. ``what`` names the job in the error. Where ``fcntl`` does not exist
    (Windows) the block runs unguarded.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on the platforms the harness runs on
        yield
        return
    path = Path(path)
    lock = path.with_name(f".{path.name}.lock")
    lock.parent.mkdir(parents=True, exist_ok=True)
    with _locked(lock, path, what) as f:
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        try:
            yield
        finally:
            lock.unlink(missing_ok=True)  # before the unlock: a newcomer then finds no file, or its own
            fcntl.flock(f, fcntl.LOCK_UN)


def _locked(lock: Path, path: Path, what: str, *, wait: bool = False, busy_is_error: bool = True):
    """``lock`` opened and flocked, the file still at that path (a holder may remove it on release).

    Held by another process: waits when ``wait``, else raises a HarnessError naming the holder, or
    returns None when not ``busy_is_error``.
    """
    import fcntl

    while True:
        f = open(lock, "a+")  # noqa: SIM115 - the caller's with-block closes it
        try:
            fcntl.flock(f, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "?"
            f.close()
            if not busy_is_error:
                return None
            raise HarnessError(
                f"{path}: another process (pid {holder}) is {what} it; wait for it to finish or stop it, "
                "then run again (it resumes)"
            ) from None
        if lock.exists() and os.stat(lock).st_ino == os.fstat(f.fileno()).st_ino:
            return f
        f.close()  # the holder before us removed this file after we opened it: lock the one there now


@contextlib.contextmanager
def claimed(path: str | os.PathLike[str], *, wait: bool = False) -> Iterator[bool]:
    """Claim the building of cache entry ``path`` for the block: yields whether this process holds it.

    Processes that fill one cache (two trainings loading one dataset, Ray workers) claim each entry
    before they build it, so no two build the same one at once: with ``wait`` False a process whose
    entry another process is building gets False at once and may build other entries first; with
    ``wait`` True it waits for the other to finish (the entry is then there to read). The claim is an
    advisory lock on ``.<name>.lock`` beside ``path``, like :func:`held`'s: the kernel releases it when
    its process dies, so a killed builder never blocks anyone. Where ``fcntl`` does not exist
    (Windows) every claim is granted.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on the platforms the harness runs on
        yield True
        return
    path = Path(path)
    lock = path.with_name(f".{path.name}.lock")
    lock.parent.mkdir(parents=True, exist_ok=True)
    f = _locked(lock, path, "building", wait=wait, busy_is_error=False)
    if f is None:
        yield False
        return
    with f:
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        try:
            yield True
        finally:
            lock.unlink(missing_ok=True)
            fcntl.flock(f, fcntl.LOCK_UN)


def holding_out(what: str) -> Callable[[Callable], Callable]:
    """Decorate a job whose keyword argument ``out`` is the file it rewrites: it runs :func:`held`."""

    def decorate(job: Callable) -> Callable:
        @functools.wraps(job)
        def run(*args, out, **kwargs):
            with held(out, what):
                return job(*args, out=out, **kwargs)

        return run

    return decorate
