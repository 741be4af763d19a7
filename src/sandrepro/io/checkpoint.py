"""Checkpoints of a run: named numpy arrays plus a JSON header in one ``.npz``, atomically.

A checkpoint is written under a temporary name in the target directory
(``.<name>.<random>.tmp``), flushed to disk and renamed over the old one with
``os.replace``: a run killed at any moment leaves the previous checkpoint whole
(and at worst a stray temporary file, which :func:`remove_stale` clears).

The header says which run the checkpoint belongs to (:func:`fingerprint`): the
format, the package version, a hash of the solver sources, a hash of the config
without its ``robustness`` block (checkpointing and diagnostics do not change the
results), the case and the run's travel and output intervals. :func:`check` refuses
a checkpoint whose fingerprint differs, naming the first key that does.

The arrays are what the caller gives (``sandrepro.wheel_rail`` saves the whole
mutable state of a run: docs/robustness.md); they are stored uncompressed, so a
float64 reads back bit for bit. Units are those of the arrays' owners (mm, N, s, mJ).
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

import numpy as np

from sandrepro import __version__
from sandrepro.io.atomic import atomic_path, stale_temporaries
from sandrepro.io.provenance import CHECKPOINT_NEUTRAL_BLOCKS, config_hash, solver_hash

#: Version of the checkpoint layout; a different one is refused.
FORMAT = 1
#: File name suffix appended to the output's name (``run.nc`` -> ``run.nc.ckpt.npz``).
SUFFIX = ".ckpt.npz"
#: Array name of the JSON header inside the ``.npz``.
HEADER_KEY = "__header__"


class CheckpointError(ValueError):
    """A checkpoint that cannot be read or belongs to another run (one-line message)."""


def default_path(output: str | Path, directory: str | Path | None = None) -> Path:
    """Checkpoint path of the run writing ``output``: ``<output name>.ckpt.npz``.

    Beside the output unless ``directory`` is given.
    """
    output = Path(output)
    where = Path(directory) if directory else output.parent
    return where / (output.name + SUFFIX)


def source_hash() -> str:
    """Short SHA-256 over the source of every module a run may use
    (:func:`sandrepro.io.provenance.solver_hash`: an edit of a figure or the report leaves a
    checkpoint valid)."""
    return solver_hash()


def array_hash(*arrays: np.ndarray) -> str:
    """Short SHA-256 of arrays' dtypes, shapes and bytes (a mesh read from a file or meshed
    again resumes a checkpoint only if it is the same mesh, node for node)."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def fingerprint(config: dict, case: str, **run_options) -> dict:
    """What a checkpoint must match to be resumed (JSON-serialisable dict).

    ``run_options`` are the run's own parameters (travel in mm, output and snapshot
    intervals in mm of travel, model sizes); floats are compared exactly.
    """
    out = {
        "format": FORMAT,
        "sandrepro_version": __version__,
        "source_hash": source_hash(),
        "config_hash": config_hash(config, CHECKPOINT_NEUTRAL_BLOCKS),
        "case": case,
    }
    out.update({k: run_options[k] for k in sorted(run_options)})
    return out


def remove_stale(path: str | Path) -> list[Path]:
    """Delete temporary files a killed writer of ``path`` left behind; return them."""
    gone = stale_temporaries(path)
    for p in gone:
        p.unlink(missing_ok=True)
    return gone


def save(path: str | Path, arrays: dict[str, np.ndarray], header: dict) -> Path:
    """Write ``arrays`` and ``header`` to ``path`` atomically and durably (fsync, rename).

    Array names may not start with ``__``. Returns the path.
    """
    bad = [k for k in arrays if k.startswith("__")]
    if bad:
        raise ValueError(f"checkpoint array names may not start with '__': {bad}")
    blob = np.frombuffer(json.dumps(header, sort_keys=True).encode(), dtype=np.uint8)
    with atomic_path(path, durable=True) as tmp, open(tmp, "wb") as f:
        np.savez(f, **{HEADER_KEY: blob}, **arrays)
    return Path(path)


def load(path: str | Path) -> tuple[dict, dict[str, np.ndarray]]:
    """Read a checkpoint: ``(header, arrays)``; a damaged file raises :class:`CheckpointError`."""
    path = Path(path)
    hint = "delete it or run with --fresh to start over"
    if not zipfile.is_zipfile(path):
        raise CheckpointError(f"cannot read checkpoint {path} (not an .npz archive); {hint}")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise CheckpointError(
            f"cannot read checkpoint {path} ({exc.__class__.__name__}: {exc}); {hint}"
        ) from None
    blob = arrays.pop(HEADER_KEY, None)
    try:
        header = json.loads(blob.tobytes().decode()) if blob is not None else None
    except (UnicodeDecodeError, json.JSONDecodeError):
        header = None
    if not isinstance(header, dict):
        raise CheckpointError(f"checkpoint {path} has no readable header; {hint}")
    return header, arrays


def check(path: str | Path, header: dict, expected: dict) -> None:
    """Refuse a checkpoint whose header does not match ``expected`` (:func:`fingerprint`)."""
    for key, want in expected.items():
        have = header.get(key, "<missing>")
        if have != want:
            what = {
                "config_hash": "a different config",
                "source_hash": "different solver code",
                "sandrepro_version": "another sandrepro version",
                "format": "another checkpoint format",
                "case": "another case",
            }.get(key, f"another {key}")
            raise CheckpointError(
                f"checkpoint {path} was written for {what} ({key} {have!r}, this run "
                f"{want!r}); delete it or run with --fresh to start over"
            )
