"""Study datasets: the per-case run files of one study on a common wheel-displacement grid.

The simulation stage writes one netCDF file per case (``docs/run_output.md``); this module
reads the files of one study (``size``, ``shape`` or ``number``), interpolates every time
history onto a common grid of wheel displacement (mm), and stacks the cases along a ``case``
dimension with ``label`` and ``operation`` coordinates. One dataset per study holds the cases
of both operations; select one with ``ds.where(ds.operation == "braking", drop=True)`` or
:func:`select_operation`.

Snapshot variables (fragment positions) differ in size from case to case and are not stacked;
the quantities the claims need from them (share of fragments ahead of the wheel contact point
at the last snapshot) are reduced here to one number per case. The figures that draw the
fragments read the per-case files directly (:func:`read_case`, :func:`snapshot_fragments`).

Units: mm, N, s, mJ; ``mu`` and the other ratios are dimensionless (``"1"``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
import xarray as xr

from sandrepro import __version__
from sandrepro.config import cases, schema_default
from sandrepro.io import cf
from sandrepro.io.atomic import atomic_path
from sandrepro.io.provenance import git_commit
from sandrepro.io.run_files import cf_encoding, open_run_file, units_attrs

#: Studies of the paper (section 3): particle size, particle shape, particle number.
STUDIES = ("size", "shape", "number")

#: Time histories of the run files stacked into the study dataset; their units and long
#: names are the run files' (:data:`sandrepro.io.run_files.HISTORY_UNITS`).
STACKED_HISTORIES = (
    "mu", "mu_per_fragment", "n_fragments", "F_x", "F_y", "M_z", "wheel_rotation",
    "fraction_deleted", "E_kinetic", "E_strain", "E_cohesive", "E_fracture", "E_viscous",
    "E_contact", "E_friction", "W_external", "energy_balance_error", "kinetic_to_internal",
    "max_penetration", "max_penetration_wheel", "max_penetration_rail",
    "max_penetration_fragment", "max_overlap_rail", "max_overlap_fragment",
    "max_contact_offset_rail", "max_contact_offset_fragment", "E_kinetic_particle",
    "E_contact_offset", "E_kinetic_rail",
)

#: Derived here, not in the run file: the paper's normalisation (section 3.2, "divided by the
#: total number of fragments for each case"): mu over the case's final fragment count.
NORMALISED_VARIABLE = "mu_normalised"

#: Histories that are step functions of time (counts): interpolated as the last value reached.
STEP_VARIABLES = ("n_fragments",)

#: Spacing (mm) of the common wheel-displacement grid: the schema's ``analysis.grid_step_mm``.
GRID_STEP_MM: float = schema_default("analysis", "grid_step_mm")

#: Attributes of the common grid (the coordinate ``wheel_displacement`` of a study dataset).
GRID_ATTRS = {"units": "mm", "long_name": "wheel-centre x travel since the start of rolling"}

#: The paper's wheel travel (mm), the end of the grid when no travel is given.
PAPER_TRAVEL_MM = 110.0

#: A run counts as complete when its history reaches ``travel_mm - COMPLETE_TOLERANCE_MM``.
COMPLETE_TOLERANCE_MM = 1.0

#: How a study dataset's data were made (CF ``source``).
STUDY_SOURCE = ("per-case run files of the sandrepro wheel-rail model (2D plane-strain explicit "
                "dynamics) on a common wheel-displacement grid")

#: Per-case scalars taken from the run file's global attributes: name -> (units, long_name).
CASE_ATTRIBUTES: dict[str, tuple[str, str]] = {
    "n_particles": ("1", "number of particles of the case"),
    "n_triangles": ("1", "CPE3 triangles of the particle mesh"),
    "n_cohesive": ("1", "cohesive elements of the particle mesh"),
    "wheel_load_N": ("N", "wheel load N of mu = F_x / N"),
    "wall_time_s": ("s", "wall time of the run"),
    "escaped_particle_nodes": ("1", "particle nodes that ended beyond the rail's top row or "
                               "outside the model (the sum of the next two)"),
    "particle_nodes_in_rail": ("1", "particle nodes that ended beyond the rail's top row "
                               "(passed through the rail)"),
    "particle_nodes_off_model": ("1", "particle nodes that ended outside the model's box "
                                 "(thrown past a rail end)"),
}

#: Per-case provenance strings taken from the run file's global attributes.
CASE_PROVENANCE = ("sandrepro_version", "git_commit", "config_hash")


def case_info(config: Mapping) -> dict[str, dict]:
    """Particle axes (mm) and particle count of every configured case, by case name.

    Returns ``{name: {"major_mm", "minor_mm", "particle_count"}}``, the optional
    ``case_info`` argument of :func:`study_dataset`.
    """
    out = {}
    for name, case in cases(dict(config)).items():
        spec = case.particles[0]
        out[name] = {
            "major_mm": float(spec.major),
            "minor_mm": float(spec.minor),
            "particle_count": len(case.particles),
        }
    return out


# --- reading one case ----------------------------------------------------------------------------


def read_case(path: str | Path) -> xr.Dataset:
    """Load one per-case run file fully into memory (the file is closed on return).

    A damaged file raises :class:`sandrepro.io.run_files.RunFileError` naming the case.
    """
    return open_run_file(path)


def _monotone_indices(x: np.ndarray) -> np.ndarray:
    """Indices of samples that make ``x`` strictly increasing.

    Samples behind the running maximum (the wheel jittering backwards by round-off) are
    dropped, and of equal values the last sample is kept: during the preload the wheel does
    not move, and the state at ``x = 0`` is the one when rolling starts.
    """
    finite = np.isfinite(x)
    xf = np.where(finite, x, -np.inf)
    xm = np.maximum.accumulate(xf)
    idx = np.flatnonzero(finite & (xf >= xm))
    if idx.size == 0:
        return idx
    keep = np.ones(idx.size, dtype=bool)
    keep[:-1] = x[idx[1:]] > x[idx[:-1]]
    return idx[keep]


def _interp(grid: np.ndarray, x: np.ndarray, y: np.ndarray, step: bool) -> np.ndarray:
    """Interpolate ``y(x)`` at ``grid``; NaN outside the data (no extrapolation)."""
    out = np.full(grid.shape, np.nan)
    ok = np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size == 0:
        return out
    inside = (grid >= x[0] - 1e-9) & (grid <= x[-1] + 1e-9)
    if step:
        idx = np.searchsorted(x, grid[inside] + 1e-9, side="right") - 1
        out[inside] = y[np.clip(idx, 0, x.size - 1)]
    elif x.size == 1:
        out[inside] = y[0]
    else:
        out[inside] = np.interp(grid[inside], x, y)
    return out


def group_centroids(points: np.ndarray, tri: np.ndarray, inverse: np.ndarray,
                    k: int) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted centroids (k, 2) (mm) and areas (k,) (mm^2) of groups of triangles.

    ``points`` (n, 2) node positions, ``tri`` (m, 3) triangles, ``inverse`` (m,) the group
    (0 .. k-1) of each triangle. A group of zero area (degenerate) falls back to equal weights.
    """
    p = points[tri]  # (m, 3, 2)
    cross = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (
        p[:, 2, 0] - p[:, 0, 0]
    ) * (p[:, 1, 1] - p[:, 0, 1])
    area = 0.5 * np.abs(cross)
    tri_c = p.mean(axis=1)
    a = np.bincount(inverse, weights=area, minlength=k)
    w = np.where(a[inverse] > 0, area, 1.0)
    wsum = np.bincount(inverse, weights=w, minlength=k)
    cx = np.bincount(inverse, weights=w * tri_c[:, 0], minlength=k) / wsum
    cy = np.bincount(inverse, weights=w * tri_c[:, 1], minlength=k) / wsum
    return np.stack([cx, cy], axis=1), a


def snapshot_fragments(case: xr.Dataset, index: int = -1) -> dict[str, np.ndarray]:
    """Fragments of one snapshot of a run file: centroid, area, triangles.

    Parameters
    ----------
    case : xarray.Dataset
        A per-case run file (with the snapshot variables of ``docs/run_output.md``).
    index : int
        Snapshot index (default: the last one).

    Returns
    -------
    dict
        ``id`` (k,) fragment labels; ``centroid`` (k, 2) area-weighted centroids (mm);
        ``area`` (k,) fragment areas (mm^2); ``n_triangles`` (k,);
        ``wheel_centre`` (2,) mm; ``wheel_displacement`` (mm).
    """
    tri = np.asarray(case["triangles"].values, dtype=np.int64)
    x = np.asarray(case["particle_x"].isel(snapshot=index).values, dtype=float)
    frag = np.asarray(case["fragment_id"].isel(snapshot=index).values, dtype=np.int64)
    ids, inverse = np.unique(frag, return_inverse=True)
    centroid, a = group_centroids(x, tri, inverse, ids.size)
    n = np.bincount(inverse, minlength=ids.size)
    return {
        "id": ids,
        "centroid": centroid,
        "area": a,
        "n_triangles": n,
        "wheel_centre": np.asarray(case["snapshot_wheel_centre"].isel(snapshot=index).values),
        "wheel_displacement": float(case["snapshot_wheel_displacement"].isel(snapshot=index)),
    }


def has_snapshots(case: xr.Dataset) -> bool:
    """Whether a run file carries the snapshot variables (at least one snapshot)."""
    need = ("triangles", "particle_x", "fragment_id", "snapshot_wheel_centre")
    return all(v in case.variables for v in need) and case.sizes.get("snapshot", 0) > 0


def fraction_ahead(case: xr.Dataset, index: int = -1) -> dict[str, float]:
    """Share of fragments ahead of the wheel contact point (x > wheel-centre x) at a snapshot.

    Returns ``{"count": share of fragments, "area": share of fragment area,
    "wheel_displacement": mm}``, NaN when the file has no snapshots.
    """
    if not has_snapshots(case):
        return {"count": np.nan, "area": np.nan, "wheel_displacement": np.nan}
    f = snapshot_fragments(case, index)
    ahead = f["centroid"][:, 0] > f["wheel_centre"][0]
    total = f["area"].sum()
    return {
        "count": float(ahead.mean()) if ahead.size else np.nan,
        "area": float(f["area"][ahead].sum() / total) if total > 0 else np.nan,
        "wheel_displacement": f["wheel_displacement"],
    }


# --- the study dataset ---------------------------------------------------------------------------


def displacement_grid(grid_step_mm: float = GRID_STEP_MM,
                      travel_mm: float = PAPER_TRAVEL_MM) -> np.ndarray:
    """Common wheel-displacement grid 0, step, ..., travel (mm)."""
    if grid_step_mm <= 0 or travel_mm <= 0:
        raise ValueError("grid_step_mm and travel_mm must be > 0")
    n = int(np.floor(travel_mm / grid_step_mm + 1e-9))
    return np.round(np.arange(n + 1) * grid_step_mm, 12)


def _case_histories(case: xr.Dataset, grid: np.ndarray, name: str) -> dict[str, np.ndarray]:
    if "mu" not in case or "wheel_displacement" not in case.variables:
        raise ValueError(f"{name}: run file lacks 'mu' or 'wheel_displacement'")
    order = np.argsort(np.asarray(case["time"].values), kind="stable") if "time" in case else None
    x = np.asarray(case["wheel_displacement"].values, dtype=float)
    if order is not None:
        x = x[order]
    keep = _monotone_indices(x)
    xk = x[keep]
    out = {}
    for var in STACKED_HISTORIES:
        if var in case:
            y = np.asarray(case[var].values, dtype=float)
        elif var == "mu_per_fragment" and "n_fragments" in case:
            y = np.asarray(case["mu"].values, dtype=float) / np.asarray(
                case["n_fragments"].values, dtype=float
            )
        else:
            out[var] = np.full(grid.shape, np.nan)
            continue
        if order is not None:
            y = y[order]
        out[var] = _interp(grid, xk, y[keep], step=var in STEP_VARIABLES)
    out["_reached"] = float(xk[-1]) if xk.size else np.nan
    return out


def case_row(path: Path, study: str, grid: np.ndarray) -> dict:
    """What the study dataset takes from one run file: histories on ``grid`` and per-case values.

    Raises ValueError when the file's ``study`` attribute is not ``study``.
    """
    case = read_case(path)
    a = case.attrs
    name = str(a.get("case", path.stem))
    if str(a.get("study")) != study:
        raise ValueError(f"{path}: study {a.get('study')!r} is not {study!r}")
    h = _case_histories(case, grid, name)
    return {
        "name": name,
        "label": str(a.get("label", "")),
        "operation": str(a.get("operation", "")),
        "source": path.name,
        "histories": {v: h[v] for v in STACKED_HISTORIES},
        "reached": h["_reached"],
        "attributes": {k: float(a[k]) if k in a else np.nan for k in CASE_ATTRIBUTES},
        "provenance": {k: str(a.get(k, "unknown")) for k in CASE_PROVENANCE},
        "ahead": fraction_ahead(case),
    }


def history_variables(rows: list[dict]) -> dict:
    """The stacked histories, ``n_fragments_total`` and ``mu_normalised`` of the study."""
    dims = ("case", "wheel_displacement")
    data_vars = {
        v: (dims, np.vstack([r["histories"][v] for r in rows]), units_attrs(v))
        for v in STACKED_HISTORIES
    }
    n_total = np.nanmax(np.where(np.isfinite(data_vars["n_fragments"][1]),
                                 data_vars["n_fragments"][1], -np.inf), axis=1)
    n_total = np.where(np.isfinite(n_total) & (n_total > 0), n_total, np.nan)
    data_vars["n_fragments_total"] = (
        "case", n_total, {"units": "1", "long_name": "number of fragments at the end of the run "
                                                     "(largest count reached)"},
    )
    data_vars[NORMALISED_VARIABLE] = (
        dims, data_vars["mu"][1] / n_total[:, None],
        {"units": "1", "long_name": "normalised adhesion enhancement, mu / n_fragments_total "
                                    "(the paper's normalisation)"},
    )
    return data_vars


def case_variables(rows: list[dict], travel_mm: float) -> dict:
    """Per-case variables: run attributes, provenance, source file, reach and fragments ahead."""
    data_vars = {}
    for k, (u, ln) in CASE_ATTRIBUTES.items():
        data_vars[k] = ("case", np.asarray([r["attributes"][k] for r in rows], dtype=float),
                        {"units": u, "long_name": ln})
    for k in CASE_PROVENANCE:
        data_vars[f"run_{k}"] = (
            "case", np.asarray([r["provenance"][k] for r in rows], dtype=object),
            {"long_name": f"{k} of the run"},
        )
    data_vars["source_file"] = (
        "case", np.asarray([r["source"] for r in rows], dtype=object),
        {"long_name": "run file the case was read from"},
    )
    reached_arr = np.asarray([r["reached"] for r in rows], dtype=float)
    data_vars["reached_mm"] = (
        "case", reached_arr, {"units": "mm", "long_name": "largest wheel displacement in the run"}
    )
    data_vars["complete"] = (
        "case",
        (reached_arr >= travel_mm - COMPLETE_TOLERANCE_MM).astype(np.int8),
        cf.flag_attributes({0: "incomplete", 1: "complete"},
                           f"1 if the run reached {travel_mm:g} mm of travel "
                           f"(within {COMPLETE_TOLERANCE_MM:g} mm)"),
    )
    return data_vars | fragments_ahead_variables(rows)


def fragments_ahead_variables(rows: list[dict]) -> dict:
    """Per-case shares of the fragments ahead of the wheel at the last snapshot."""
    def column(key):
        return np.asarray([r["ahead"][key] for r in rows], dtype=float)

    return {
        "final_fraction_ahead": (
            "case", column("count"),
            {"units": "1", "long_name": "share of fragments ahead of the wheel contact point "
                                        "(centroid x > wheel-centre x) at the last snapshot"},
        ),
        "final_area_fraction_ahead": (
            "case", column("area"),
            {"units": "1", "long_name": "share of fragment area ahead of the wheel contact point "
                                        "at the last snapshot"},
        ),
        "final_snapshot_displacement": (
            "case", column("wheel_displacement"),
            {"units": "mm", "long_name": "wheel displacement at the last snapshot"},
        ),
    }


#: Per-case coordinates from :func:`case_info`: name -> (units, long_name).
CASE_INFO_COORDINATES = {
    "major_mm": ("mm", "full major axis of the particle(s)"),
    "minor_mm": ("mm", "full minor axis of the particle(s)"),
    "particle_count": ("1", "number of particles"),
}


def study_coordinates(rows: list[dict], grid: np.ndarray,
                      case_info: Mapping[str, Mapping] | None) -> dict:
    """Coordinates ``case``, ``wheel_displacement``, ``label``, ``operation`` (and case info)."""
    names = [r["name"] for r in rows]
    coords = {
        "case": ("case", np.asarray(names, dtype=object), {"long_name": "case name"}),
        "wheel_displacement": ("wheel_displacement", grid, GRID_ATTRS),
        "label": ("case", np.asarray([r["label"] for r in rows], dtype=object),
                  {"long_name": "case label"}),
        "operation": (
            "case", np.asarray([r["operation"] for r in rows], dtype=object),
            {"long_name": "traction or braking"}
        ),
    }
    if case_info is not None:
        for k, (u, ln) in CASE_INFO_COORDINATES.items():
            vals = [float(case_info.get(n, {}).get(k, np.nan)) for n in names]
            coords[k] = ("case", np.asarray(vals), {"units": u, "long_name": ln})
    return coords


def study_dataset(
    paths: Iterable[str | Path],
    study: str,
    grid_step_mm: float = GRID_STEP_MM,
    travel_mm: float = PAPER_TRAVEL_MM,
    config_hash: str = "unknown",
    case_info: Mapping[str, Mapping] | None = None,
) -> xr.Dataset:
    """Stack the run files of one study on a common wheel-displacement grid.

    Parameters
    ----------
    paths : list of path
        Per-case run files (``docs/run_output.md``) of this study, in the order wanted
        along ``case`` (config order).
    study : str
        ``size``, ``shape`` or ``number``; every file's ``study`` attribute must match.
    grid_step_mm : float
        Grid spacing of ``wheel_displacement`` (mm).
    travel_mm : float
        End of the grid (mm), the configured wheel travel.
    config_hash : str
        Hash of the configuration that produced the runs
        (:func:`sandrepro.io.provenance.config_hash`).
    case_info : mapping, optional
        ``{case name: {"major_mm", "minor_mm", "particle_count"}}`` (:func:`case_info`);
        stored as per-case coordinates when given.

    Returns
    -------
    xarray.Dataset
        Dimensions ``case`` and ``wheel_displacement`` (mm). Coordinates ``label``,
        ``operation`` (and the ``case_info`` entries); histories of
        :data:`STACKED_HISTORIES` (NaN beyond the end of an unfinished run) and
        ``mu_normalised`` = mu / ``n_fragments_total`` (the paper's normalisation by the
        case's final fragment count; the run file's ``mu_per_fragment`` divides by the
        instantaneous count instead); per-case
        ``reached_mm``, ``complete``, the run attributes (:data:`CASE_ATTRIBUTES`),
        per-case provenance ``run_<name>`` and the snapshot reductions ``final_fraction_ahead``
        (share of fragments ahead of the wheel contact point at the last snapshot) and
        ``final_area_fraction_ahead``. Global attributes give the provenance of this dataset.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError(f"study {study!r}: no run files given")
    grid = displacement_grid(grid_step_mm, travel_mm)
    rows: list[dict] = []
    for path in paths:
        row = case_row(path, study, grid)
        if any(r["name"] == row["name"] for r in rows):
            raise ValueError(f"{path}: case {row['name']!r} given twice")
        rows.append(row)
    data_vars = history_variables(rows) | case_variables(rows, travel_mm)
    ds = xr.Dataset(data_vars, coords=study_coordinates(rows, grid, case_info))
    ds.attrs.update(cf.global_attributes(
        f"sandrepro study dataset: {study}", STUDY_SOURCE,
        f"sandrepro study dataset of {len(rows)} run files"))
    ds.attrs.update({
        "study": study,
        "sandrepro_version": __version__,
        "git_commit": git_commit(),
        "config_hash": str(config_hash),
        "grid_step_mm": float(grid_step_mm),
        "travel_mm": float(travel_mm),
        "source_files": json.dumps([r["source"] for r in rows]),
        "case_provenance": json.dumps({r["name"]: r["provenance"] for r in rows},
                                      sort_keys=True),
        "history_interpolation": "linear in wheel displacement (n_fragments: last value reached);"
                                 " NaN beyond the end of a run",
    })
    cf_encoding(ds)
    return ds


def select_operation(ds: xr.Dataset, operation: str) -> xr.Dataset:
    """Cases of one operation (``traction`` or ``braking``); may have zero cases."""
    mask = np.asarray(ds["operation"].values == operation)
    return ds.isel(case=np.flatnonzero(mask))


def write_dataset(ds: xr.Dataset, path: str | Path) -> Path:
    """Write ``ds`` as netCDF-4 to ``path`` atomically (:func:`sandrepro.io.atomic.atomic_path`).

    Float variables are zlib-compressed (through xarray's ``encoding``).
    """
    path = Path(path)
    encoding = {
        v: {"zlib": True, "complevel": 4}
        for v in ds.data_vars
        if np.issubdtype(ds[v].dtype, np.floating)
    }
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    return path


def read_dataset(path: str | Path) -> xr.Dataset:
    """Load a study dataset written by :func:`write_dataset` fully into memory."""
    with xr.open_dataset(path) as ds:
        return ds.load()
