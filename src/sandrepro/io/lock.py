"""One writer per output: an advisory lock on ``<file>.lock`` while a run writes ``<file>``.

``sandrepro run`` holds :func:`hold` on its output and on its checkpoint for the whole run:
a second run on the same output (or on the same checkpoint, through
``robustness.checkpoint_dir``) while the first is alive is refused with one line
(:class:`LockedError`, exit status 2). The lock is ``fcntl.flock`` on the lock file, which
the kernel drops when its holder exits in any way (SIGKILL included): a lock file left by
a killed run does not block the next one. The holder writes its process id into the file,
for the message, and deletes the file when it is done.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

#: Suffix of the lock file beside the locked file (``run.nc`` -> ``run.nc.lock``).
SUFFIX = ".lock"


class LockedError(ValueError):
    """Another live process holds the lock (one-line message)."""


def lock_path(path: str | Path) -> Path:
    """The lock file of ``path``: ``<path>.lock`` beside it."""
    path = Path(path)
    return path.with_name(path.name + SUFFIX)


def _holder(lock: Path) -> str:
    try:
        pid = lock.read_text().strip()
    except OSError:
        return "another process"
    return f"process {pid}" if pid.isdigit() else "another process"


def acquire(path: str | Path, what: str = "file") -> int:
    """Lock ``path`` (its lock file) for this process; return the lock file's descriptor.

    Raises :class:`LockedError` when a live process holds it. A lock file deleted by its
    holder between our open and our lock is opened again, so two processes never hold
    locks on two different files of one name.
    """
    lock = lock_path(path)
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise LockedError(
                f"{what} {path} is being written by {_holder(lock)} (lock {lock}); wait for "
                "it to finish or stop it, a lock left by a killed run does not count"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the holder removed the file as we opened it: take the new one
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


def release(path: str | Path, fd: int) -> None:
    """Delete the lock file of ``path`` and drop the lock held on ``fd``."""
    with contextlib.suppress(OSError):
        os.unlink(lock_path(path))
    os.close(fd)


@contextlib.contextmanager
def hold(*paths: str | Path, what: str = "file") -> Iterator[None]:
    """Hold the locks of ``paths`` (each once, in the order given) for the block."""
    held: list[tuple[Path, int]] = []
    try:
        for p in dict.fromkeys(Path(p).resolve() for p in paths):
            held.append((p, acquire(p, what)))
        yield
    finally:
        for p, fd in reversed(held):
            release(p, fd)
