"""Small helpers for workflow scripts: logging to the rule's log, atomic JSON."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
import tempfile
from pathlib import Path


@contextlib.contextmanager
def rule_log(path: str | Path | None):
    """Send stdout, stderr and ``logging`` to ``path`` for the duration of a rule."""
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
            except BaseException:
                import traceback

                traceback.print_exc(file=f)
                raise
            finally:
                logging.getLogger().removeHandler(handler)


def write_json(data, path: str | Path) -> None:
    """Write ``data`` as JSON under a temporary name, then rename into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(data, f, indent=2)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_path(path: str | Path):
    """Context manager yielding a temporary path that is renamed to ``path`` on success."""

    @contextlib.contextmanager
    def _cm():
        final = Path(path)
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{final.stem}.", suffix=final.suffix, dir=final.parent)
        os.close(fd)
        try:
            yield Path(tmp)
            os.chmod(tmp, 0o644)
            os.replace(tmp, final)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    return _cm()


def log_exception_and_exit(exc: Exception) -> None:  # pragma: no cover - thin
    print(f"error: {exc}", file=sys.stderr)
    raise SystemExit(1)
