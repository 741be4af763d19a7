"""The bounds a faithful run meets, checked per case from the study datasets.

A run of the paper model is numerically sound when it reaches the configured travel, closes
its energy balance, keeps every node out of the other bodies, stays quasi-static outside the
impact moments and leaves no particle node in the rail. :func:`bound_checks` measures each
case of the study datasets (:func:`sandrepro.analysis.datasets.study_dataset`) against the
bounds below and lists the cases that miss each one with their numbers; the report's
"Model bounds" section (:func:`sandrepro.analysis.report.bounds_section`) is that list.
Nothing here is tuned: a bound a run misses is reported with the value it reached.

Also the per-case history measures the report's diagnostics table shares (the largest value
of a history, the share of the travel above a limit, a per-case scalar).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from sandrepro.analysis.datasets import COMPLETE_TOLERANCE_MM

#: Largest relative energy-balance error of a faithful run: |balance| over the largest of the
#: external work, the strain energy and the kinetic energy (the run files'
#: ``energy_balance_error``, :func:`sandrepro.wheel_rail.observables.energies`).
ENERGY_BALANCE_BOUND = 0.01

#: Largest overlap (mm) beyond a pair's force-free zero, particle-rail or fragment-fragment:
#: 5 % of the particle's element size (0.1 mm).
OVERLAP_BOUND_MM = 0.005

#: Quasi-static bound on the kinetic over internal energy of particle and rail: a small
#: fraction, 5 to 10 %, is the usual rule for a quasi-static explicit analysis (Abaqus/Explicit
#: documentation, quasi-static analyses); we take the strict end.
QUASI_STATIC_KE_IE = 0.05

#: Share of the travel reached over which KE/IE may exceed :data:`QUASI_STATIC_KE_IE` (the
#: impact moments: the wheel meeting the particle, a fragment burst). A run above it is not
#: quasi-static outside those moments.
IMPACT_TRAVEL_SHARE = 0.02


def finite_history(ds, var: str, i: int) -> np.ndarray:
    """The finite history values of ``var`` for case ``i``, in order (none if absent)."""
    if var not in ds:
        return np.empty(0)
    v = np.asarray(ds[var].values[i], dtype=float)
    return v[np.isfinite(v)]


def history_max(ds, var: str, i: int, absolute: bool = False) -> float:
    """Largest finite value of case ``i``'s history ``var`` (of ``|var|`` if ``absolute``),
    NaN without one."""
    v = finite_history(ds, var, i)
    return float(np.max(np.abs(v) if absolute else v)) if v.size else math.nan


def travel_share_above(ds, var: str, i: int, limit: float) -> float:
    """Share of the finite history rows of case ``i`` where ``var`` exceeds ``limit``
    (rows are equally spaced in travel, so it is a share of the travel reached; the
    rows past a stopped run's end are NaN and do not count)."""
    v = finite_history(ds, var, i)
    return float(np.mean(v > limit)) if v.size else math.nan


def case_number(ds, var: str, i: int) -> float:
    """Case ``i``'s scalar ``var`` of the study dataset (stacked from the run files' global
    attributes), NaN where the dataset has none (a run file of an older version)."""
    return float(ds[var].values[i]) if var in ds else math.nan


def case_measures(ds, i: int) -> dict[str, float]:
    """The measures of case ``i`` that the bounds judge: travel reached (mm) and the
    configured travel (mm), largest |energy balance error|, largest overlap beyond the zero
    (mm, rail and fragment pairs apart), the share of the travel with KE/IE above
    :data:`QUASI_STATIC_KE_IE`, the particle nodes in the rail at the end."""
    travel = float(ds.attrs.get("travel_mm", math.nan))
    return {
        "reached_mm": case_number(ds, "reached_mm", i),
        "travel_mm": travel,
        "energy_error": history_max(ds, "energy_balance_error", i, absolute=True),
        "overlap_rail_mm": history_max(ds, "max_overlap_rail", i),
        "overlap_fragment_mm": history_max(ds, "max_overlap_fragment", i),
        "ke_ie_share": travel_share_above(ds, "kinetic_to_internal", i, QUASI_STATIC_KE_IE),
        "nodes_in_rail": case_number(ds, "particle_nodes_in_rail", i),
    }


#: The bounds: name -> (what it asks, the measure of :func:`case_measures` it reads, how a
#: value is written, the largest value that meets it; None for the travel, which is met
#: within ``COMPLETE_TOLERANCE_MM`` of the configured travel); :func:`bound_met` judges them.
BOUNDS: dict[str, tuple[str, str, str, float | None]] = {
    "travel": ("reaches the configured travel (within the completion tolerance)",
               "reached_mm", "{:.1f} mm", None),
    "energy": (f"largest energy-balance error <= {ENERGY_BALANCE_BOUND:g}",
               "energy_error", "{:.3g}", ENERGY_BALANCE_BOUND),
    "overlap_rail": (f"largest particle-rail overlap beyond the zero <= {OVERLAP_BOUND_MM:g} mm",
                     "overlap_rail_mm", "{:.3g} mm", OVERLAP_BOUND_MM),
    "overlap_fragment": (f"largest fragment-fragment overlap beyond the zero "
                         f"<= {OVERLAP_BOUND_MM:g} mm", "overlap_fragment_mm", "{:.3g} mm",
                         OVERLAP_BOUND_MM),
    "quasi_static": (f"KE/IE above {QUASI_STATIC_KE_IE:g} over at most "
                     f"{IMPACT_TRAVEL_SHARE:g} of the travel (impact moments)",
                     "ke_ie_share", "{:.3g}", IMPACT_TRAVEL_SHARE),
    "in_rail": ("no particle node in the rail at the end", "nodes_in_rail", "{:.0f}", 0.0),
}


def bound_met(name: str, m: Mapping[str, float]) -> bool:
    """Whether measures ``m`` (:func:`case_measures`) meet bound ``name`` of :data:`BOUNDS`
    (a NaN measure, a history the run file lacks, never does)."""
    _, key, _, limit = BOUNDS[name]
    value = m[key]
    if not math.isfinite(value):
        return False
    if limit is None:
        return value >= m["travel_mm"] - COMPLETE_TOLERANCE_MM
    return value <= limit


def bound_checks(datasets: Mapping) -> dict:
    """Every case of ``datasets`` (``{study: Dataset or None}``) against every bound.

    Returns ``{"cases": [case names], "bounds": {name: {"text": what it asks, "met": [case],
    "missed": [(case, the value as written, or "no data" where the run file lacks the
    history)]}}, "all_met": [cases that meet every bound]}``. The measures are read from
    the study grid (rows every ``analysis.grid_step_mm`` of travel), as the diagnostics
    table's: a peak between two rows is not seen. Cases of one model (the 1.00 mm circle of
    the size and the shape study) read one run and count under each name.
    """
    cases: list[str] = []
    measures: list[dict] = []
    for study in sorted(datasets):
        ds = datasets[study]
        if ds is None:
            continue
        for i, name in enumerate(map(str, ds["case"].values)):
            cases.append(name)
            measures.append(case_measures(ds, i))
    out: dict = {"cases": cases, "bounds": {}}
    met_all = np.ones(len(cases), dtype=bool)
    for name, (text, key, fmt, _) in BOUNDS.items():
        ok = np.array([bound_met(name, m) for m in measures], dtype=bool)
        met_all &= ok
        out["bounds"][name] = {
            "text": text,
            "met": [cases[j] for j in np.flatnonzero(ok)],
            "missed": [(cases[j], fmt.format(measures[j][key])
                        if math.isfinite(measures[j][key]) else "no data")
                       for j in np.flatnonzero(~ok)],
        }
    out["all_met"] = [cases[j] for j in np.flatnonzero(met_all)]
    return out
