"""Provenance: which source and which configuration produced a file.

:func:`git_commit` names the commit of the source tree (``-dirty`` when tracked files
differ from it); :func:`config_hash` is the one hash of a configuration mapping, used by the
run files (:func:`run_config_hash`), the checkpoints (``sandrepro.io.checkpoint``), the study
datasets and the report.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from collections.abc import Iterable, Mapping
from pathlib import Path

#: Config blocks only the analysis stage reads (study datasets, figures, report): a run does
#: not depend on them, so they are left out of a run's config hash (:func:`run_config_hash`).
ANALYSIS_ONLY_BLOCKS = ("analysis",)
#: Blocks left out of the config the runs get (``results/config.yaml``): the analysis stage's
#: and the convergence reruns' (each rerun applies its own overrides).
RUN_NEUTRAL_BLOCKS = ("convergence", *ANALYSIS_ONLY_BLOCKS)
#: Blocks a checkpoint's config hash leaves out: those, and the robustness settings.
CHECKPOINT_NEUTRAL_BLOCKS = ("robustness", *RUN_NEUTRAL_BLOCKS)
#: Blocks a case's model key leaves out: those, and the case list (the case's own entry
#: is hashed instead, :func:`sandrepro.config.model_key`).
MODEL_NEUTRAL_BLOCKS = ("cases", *RUN_NEUTRAL_BLOCKS)

#: Seconds a ``git`` call may take before the commit counts as unknown.
GIT_TIMEOUT_S = 10


def git_commit(path: str | Path | None = None) -> str:
    """Commit hash of the repository holding ``path`` (this package by default).

    ``-dirty`` is appended when tracked files differ from the commit (``git diff HEAD``), so
    a file written from edited sources says so; ``"unknown"`` when git or the repository is
    not available (an installed wheel).
    """
    where = Path(path) if path is not None else Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True,
                              text=True, timeout=GIT_TIMEOUT_S)
        if head.returncode != 0:
            return "unknown"
        commit = head.stdout.strip()
        dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--"], cwd=where,
                               capture_output=True, timeout=GIT_TIMEOUT_S)
        return commit + ("-dirty" if dirty.returncode == 1 else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def config_hash(config: Mapping, leave_out: Iterable[str] = ()) -> str:
    """Short SHA-256 (16 hex digits) of a config mapping, independent of key order.

    The top-level blocks named in ``leave_out`` are not hashed. Values that JSON cannot
    hold are hashed as their ``str``.
    """
    left_out = set(leave_out)
    kept = {k: v for k, v in config.items() if k not in left_out}
    text = json.dumps(kept, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_config_hash(config: Mapping) -> str:
    """Config hash a run file carries: every block but :data:`ANALYSIS_ONLY_BLOCKS`."""
    return config_hash(config, ANALYSIS_ONLY_BLOCKS)
