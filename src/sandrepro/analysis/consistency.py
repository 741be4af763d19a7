"""Which run files may be combined in one report: one solver source and one config.

Every run file carries the hash of the solver sources that computed it (``solver_hash``,
:func:`sandrepro.io.provenance.solver_hash`) and of its config (``config_hash``,
:func:`sandrepro.io.provenance.run_config_hash`). After an edit of the solver or the
config, a run file not recomputed yet (a case run by hand, a build stopped half way) has
other hashes than the rest; :func:`check_runs` refuses to combine them (:class:`MixedRuns`,
one line naming the cases) unless mixing is allowed (config ``analysis.allow_mixed``, the
workflow's ``--allow-mixed``), and then names the odd ones for the claims table.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import netCDF4

from sandrepro.io.run_files import RunFileError

#: The run-file attributes that must agree, with the words of the messages.
HASHES = {"solver_hash": "solver", "config_hash": "config"}


class MixedRuns(ValueError):
    """Run files of different solver sources or configs (one-line message)."""

    one_line = True


def run_hashes(path: str | Path) -> tuple[str, dict[str, str]]:
    """``(case, {"solver_hash": ..., "config_hash": ...})`` of one run file ("unknown" where
    an attribute is missing: a file from before the solver hash)."""
    path = Path(path)
    try:
        with netCDF4.Dataset(path) as nc:
            attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    except (OSError, RuntimeError) as exc:
        raise RunFileError(f"run file {path} is damaged ({exc}): rerun case {path.stem} "
                           "(delete the file and run snakemake again)") from None
    return str(attrs.get("case", path.stem)), {k: str(attrs.get(k, "unknown")) for k in HASHES}


def check_runs(paths: Iterable[str | Path], allow_mixed: bool = False) -> dict[str, str]:
    """Refuse run files whose solver or config hashes differ; return the odd ones' marks.

    The largest group of files with equal hashes (the first one on a tie) is the build;
    every other case is odd. Returns ``{case: "solver 1a2b3c4d, config 5e6f7a8b"}`` for
    the odd cases (empty when all agree). Raises :class:`MixedRuns` naming them unless
    ``allow_mixed``.
    """
    groups: dict[tuple, list[str]] = {}
    for path in paths:
        case, hashes = run_hashes(path)
        groups.setdefault(tuple(hashes[k] for k in HASHES), []).append(case)
    if len(groups) < 2:
        return {}
    keys = sorted(groups, key=lambda k: -len(groups[k]))  # stable: the first on a tie
    main = keys[0]

    def label(key):
        return ", ".join(f"{word} {h[:8]}" for word, h, ref in zip(HASHES.values(), key, main)
                         if h != ref) or "same"

    marks = {case: label(key) for key in keys[1:] for case in groups[key]}
    if not allow_mixed:
        odd = "; ".join(f"{', '.join(groups[k])} ({label(k)})" for k in keys[1:])
        raise MixedRuns(
            f"run files of another solver or config than the other {len(groups[main])}: "
            f"{odd}; rerun those cases (snakemake reruns them after an edit) or allow the mix "
            "(config analysis.allow_mixed: true, marked in the claims table)")
    return marks
