"""Atomic file writes, and the log of a workflow rule.

Every file sandrepro writes goes through :func:`atomic_path`: the writer fills a
temporary file beside the target (``.<name>.<random>.tmp``), which is renamed onto the
target only when the writer succeeded. A reader, or a workflow interrupted at any moment,
sees the old file or the new one, never half a file; what a killed writer leaves is a
hidden temporary that :func:`stale_temporaries` finds.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import tempfile
import traceback
from collections.abc import Iterator
from pathlib import Path


class WriteError(OSError):
    """A file that could not be written (full disk, file size limit, permissions): one line
    naming the file; the file at that name is as it was before."""

    #: :func:`rule_log` shows it as one line, not a traceback.
    one_line = True


def _write_error(final: Path, exc: BaseException) -> WriteError | None:
    """The :class:`WriteError` of a failed write, or None for an error of another kind.

    ``OSError`` (``ENOSPC``, ``EFBIG``...) and netCDF4's ``RuntimeError("NetCDF: HDF
    error")`` (what the HDF5 library gives for a full disk) count as failed writes.
    """
    if isinstance(exc, WriteError):
        return None
    if isinstance(exc, OSError):
        reason = exc.strerror or str(exc)
    elif isinstance(exc, RuntimeError) and str(exc).startswith("NetCDF:"):
        reason = f"{exc} (netCDF)"
    else:
        return None
    kept = "the previous file stays as it was" if final.exists() else "nothing written"
    return WriteError(f"cannot write {final}: {reason}: disk full or a file size limit? "
                      f"({kept})")


#: Suffix of the temporary files of :func:`atomic_path`.
TEMPORARY_SUFFIX = ".tmp"
#: Permissions of a finished file (``mkstemp`` makes it private; outputs are for reading).
FILE_MODE = 0o644


def _fsync(path: Path) -> None:
    """Flush ``path`` (a file or a directory) to disk; ignored where the OS refuses."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path, durable: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    The temporary is ``.<name>.<random>.tmp`` in the target's folder (created if need be),
    so the rename stays on one file system. If the block raises, the temporary is deleted
    and ``path`` is left as it was; a failed write (full disk, file size limit) is raised as
    :class:`WriteError`, one line naming ``path``. ``durable=True`` also flushes the file
    and, after the rename, its folder to disk (a power cut then keeps the new file).
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=TEMPORARY_SUFFIX,
                                dir=final.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        if durable:
            _fsync(tmp)
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, final)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        err = _write_error(final, exc)
        if err is not None:
            raise err from exc
        raise
    if durable:
        _fsync(final.parent)


def stale_temporaries(path: str | Path) -> list[Path]:
    """Temporary files that killed writers of ``path`` (:func:`atomic_path`) left behind."""
    path = Path(path)
    if not path.parent.is_dir():
        return []
    return sorted(path.parent.glob(f".{path.name}.*{TEMPORARY_SUFFIX}"))


def write_text(text: str, path: str | Path) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json(data, path: str | Path) -> Path:
    """Write ``data`` as indented JSON to ``path`` atomically; returns the path."""
    return write_text(json.dumps(data, indent=2), path)


@contextlib.contextmanager
def rule_log(path: str | Path | None):
    """Send stdout, stderr and ``logging`` to ``path`` for the duration of a rule.

    An error the user can act on (one with ``one_line = True``: a damaged run file, a full
    disk) ends the rule with that one line in the log and on stderr instead of a traceback.
    """
    if not path:
        yield
        return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        handler = logging.StreamHandler(f)
        logging.getLogger().addHandler(handler)
        logging.getLogger().setLevel(logging.INFO)
        with contextlib.redirect_stdout(f), contextlib.redirect_stderr(f):
            try:
                yield
            except BaseException as exc:
                if not getattr(exc, "one_line", False):
                    traceback.print_exc(file=f)
                    raise
                print(f"error: {exc}", file=f)
                # the rule stops with that line on stderr (Snakemake shows it), no traceback
                raise SystemExit(f"error: {exc}") from None
            finally:
                logging.getLogger().removeHandler(handler)

