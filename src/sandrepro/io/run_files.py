"""Per-case run files (docs/run_output.md): histories and snapshots as an xarray Dataset.

Written with :func:`sandrepro.solver.history.write_netcdf` (atomic). A case that is the same
model as another (:func:`sandrepro.config.model_key`) gets the model's run file with its own
:data:`PER_CASE_ATTRIBUTES` (:func:`write_case_run`).
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from pathlib import Path

import netCDF4
import numpy as np
import xarray as xr

from sandrepro import __version__
from sandrepro.io import cf
from sandrepro.io.atomic import atomic_path
from sandrepro.io.provenance import git_commit

#: Run-file attributes that name the case rather than its model: the only ones in which the run
#: files of two cases of one model differ (with ``model_key`` and ``model_case``, which say what
#: was simulated: :func:`write_case_run`).
PER_CASE_ATTRIBUTES = ("case", "study", "label")

#: Every time history of a run file: name -> (units, long_name). The one registry of history
#: variables: the run files, the study datasets (:data:`sandrepro.analysis.datasets.
#: STACKED_HISTORIES`) and the test suite's synthetic runs take their units from it.
HISTORY_UNITS = {
    "time": ("s", "simulated time"),
    "wheel_displacement": ("mm", "wheel-centre travel since the start of rolling"),
    "wheel_rotation": ("rad", "wheel rotation"),
    "wheel_y": ("mm", "wheel-centre height above the undeformed rail top"),
    "F_x": ("N", "tangential contact force on the wheel (+x), per mm thickness"),
    "F_y": ("N", "normal contact force on the wheel (+y), per mm thickness"),
    "M_z": ("N mm", "contact moment on the wheel about its centre"),
    "mu": ("1", "adhesion enhancement F/N, positive when it helps the operation"),
    "n_fragments": ("1", "fragments: triangles joined by intact cohesive elements"),
    "mu_per_fragment": ("1", "mu divided by the current fragment count"),
    "fraction_deleted": ("1", "share of cohesive elements deleted"),
    "E_kinetic": ("mJ", "kinetic energy of nodes and wheel"),
    "E_kinetic_particle": ("mJ", "kinetic energy of the particle"),
    "E_kinetic_rail": ("mJ", "kinetic energy of the rail"),
    "E_strain": ("mJ", "elastic strain energy of the triangles"),
    "E_cohesive": ("mJ", "recoverable energy of the cohesive elements"),
    "E_fracture": ("mJ", "fracture energy dissipated"),
    "E_viscous": ("mJ", "bulk-viscosity dissipation"),
    "E_contact": ("mJ", "penalty and stick energy stored in contact"),
    "E_friction": ("mJ", "friction and contact-damping dissipation, E_contact_release and "
                   "E_contact_offset, "
                   "less the work of the node-to-segment moment couple"),
    "E_contact_release": ("mJ", "penalty energy of node-to-segment pairs lost while still "
                          "pressed (part of E_friction)"),
    "E_contact_offset": ("mJ", "work of loaded node-to-segment pairs' normal forces over the "
                         "penetration taken as force-free offset (part of E_friction)"),
    "E_damping": ("mJ", "preload damping dissipation"),
    "W_external": ("mJ", "work of the wheel drive and load"),
    "energy_balance_error": ("1", "relative energy balance error"),
    "kinetic_to_internal": ("1", "kinetic over internal energy of particle and rail"),
    "max_penetration": ("mm", "largest contact penetration so far"),
    "max_penetration_wheel": ("mm", "largest penetration of a node into the wheel so far"),
    "max_penetration_rail": ("mm", "largest particle-rail penetration so far"),
    "max_penetration_fragment": ("mm", "largest fragment-fragment penetration so far"),
    "max_overlap_rail": (
        "mm", "largest particle-rail overlap (a node inside the other body) beyond the "
              "pair's force-free zero, so far"),
    "max_overlap_fragment": (
        "mm", "largest fragment-fragment overlap (a node inside the other body) beyond the "
              "pair's force-free zero, so far"),
    "max_contact_offset_rail": (
        "mm", "largest force-free zero of a particle-rail pair (overlap taken at a hand-over "
              "or a pick-up) so far"),
    "max_contact_offset_fragment": (
        "mm", "largest force-free zero of a fragment-fragment pair (overlap taken at a "
              "hand-over or a pick-up) so far"),
    "n_contacts": ("1", "active contacts"),
}


class RunFileError(ValueError):
    """A run file that cannot be read (truncated, damaged): one line naming the case to rerun."""

    #: :func:`sandrepro.io.atomic.rule_log` shows it as one line, not a traceback.
    one_line = True


def open_run_file(path: str | Path) -> xr.Dataset:
    """Load the run file ``path`` fully into memory (the file is closed on return).

    A file that is not a readable netCDF (truncated by a full disk or a copy cut short,
    overwritten) raises :class:`RunFileError` naming its case (the ``case`` of
    ``results/runs/<case>.nc``) and how to write it again.
    """
    path = Path(path)
    try:
        with xr.open_dataset(path) as ds:
            return ds.load()
    except FileNotFoundError:
        raise
    except (OSError, RuntimeError, ValueError, KeyError) as exc:
        reason = " ".join(str(exc).split()) or exc.__class__.__name__
        raise RunFileError(
            f"run file {path} is damaged ({reason[:160]}): rerun case {path.stem} (delete the "
            "file and run snakemake again; if results/models/ holds a damaged copy too, "
            "delete that one as well)") from None


def units_attrs(name: str) -> dict[str, str]:
    """netCDF attributes ``units`` and ``long_name`` of the history ``name``
    (and ``standard_name`` where CF has one: ``time``)."""
    units, long_name = HISTORY_UNITS[name]
    out = {"units": units, "long_name": long_name}
    if name in STANDARD_NAMES:
        out["standard_name"] = STANDARD_NAMES[name]
    return out


#: CF standard names of the histories that have one. ``time`` is the simulated time since
#: the start of the run in ``s``, a duration: CF's ``seconds since <date>`` would make
#: xarray decode it as calendar dates.
STANDARD_NAMES = {"time": "time"}

#: Title of a run file (CF ``title``).
RUN_TITLE = "sandrepro wheel-rail run: adhesion enhancement of a crushed sand particle"

#: How a run file's data were made (CF ``source``).
RUN_SOURCE = ("2D plane-strain explicit dynamics: rigid wheel, CPE3 triangles with COH2D4 "
              "cohesive elements, node-to-segment contact")

#: Attributes of the ``snapshot`` coordinate: the wheel travel at each snapshot, so that
#: ``ds.sel(snapshot=travel, method="nearest")`` picks a snapshot by travel.
SNAPSHOT_COORDINATE = {"units": "mm", "long_name": "wheel travel at the snapshot"}

#: Coordinates written without a ``_FillValue`` (CF: coordinates have no missing values).
NO_FILL_COORDINATES = ("time", "wheel_displacement", "snapshot")


def cf_encoding(ds: xr.Dataset) -> None:
    """Set the netCDF encodings of ``ds`` in place: no ``_FillValue`` on its coordinates."""
    for name in NO_FILL_COORDINATES:
        if name in ds.variables:
            ds[name].encoding["_FillValue"] = None


def run_dataset(rows: list[dict], snaps: list[dict], units: dict, attrs: dict,
                triangles: np.ndarray) -> xr.Dataset:
    """Dataset of one run: ``time`` histories and ``snapshot`` states.

    Parameters
    ----------
    rows : history rows (dicts of floats, one per output).
    snaps : snapshot dicts (``time``, ``wheel_displacement``, ``wheel_centre``,
        ``particle_x``, ``cohesive_deleted``, ``fragment_id``).
    units : ``name -> (units, long_name)``.
    attrs : global attributes.
    triangles : (m, 3) particle triangles in particle node numbers.
    """
    time = np.array([r["time"] for r in rows])
    data = {}
    for name in rows[0]:
        if name == "time":
            continue
        u, long = units.get(name, ("1", name))
        data[name] = ("time", np.array([r[name] for r in rows], dtype=np.float64),
                      {"units": u, "long_name": long})
    ds = xr.Dataset(data, coords={"time": ("time", time, units_attrs("time"))})
    ds = ds.set_coords("wheel_displacement")
    if snaps:
        travel = np.array([s["wheel_displacement"] for s in snaps])
        ds = ds.assign_coords(snapshot=("snapshot", travel, SNAPSHOT_COORDINATE))
        ds["snapshot_time"] = ("snapshot", np.array([s["time"] for s in snaps]),
                               {"units": "s", "long_name": "time of the snapshot",
                                "standard_name": "time"})
        ds["snapshot_wheel_displacement"] = (
            "snapshot", travel, {"units": "mm", "long_name": "wheel travel at the snapshot"})
        ds["snapshot_wheel_centre"] = (
            ("snapshot", "xy"), np.stack([s["wheel_centre"] for s in snaps]),
            {"units": "mm", "long_name": "wheel centre"})
        if triangles.shape[0]:
            ds["particle_x"] = (("snapshot", "node", "xy"),
                                np.stack([s["particle_x"] for s in snaps]),
                                {"units": "mm", "long_name": "particle node positions"})
            ds["cohesive_deleted"] = (("snapshot", "cohesive"),
                                      np.stack([s["cohesive_deleted"] for s in snaps])
                                      .astype(np.int8),
                                      cf.flag_attributes({0: "intact", 1: "deleted"},
                                                         "cohesive element deleted"))
            ds["fragment_id"] = (("snapshot", "triangle"),
                                 np.stack([s["fragment_id"] for s in snaps]).astype(np.int32),
                                 {"units": "1", "long_name": "fragment label per triangle"})
            ds["triangles"] = (("triangle", "corner"), triangles.astype(np.int32),
                               {"units": "1", "long_name": "particle triangle nodes"})
    ds.attrs.update(cf.global_attributes(
        RUN_TITLE, RUN_SOURCE, f"sandrepro run of case {attrs.get('case', 'unknown')}"))
    ds.attrs.update(attrs)
    ds.attrs.setdefault("sandrepro_version", __version__)
    ds.attrs.setdefault("git_commit", git_commit())
    cf_encoding(ds)
    return ds


def write_case_run(model_run: str | Path, output: str | Path, case_attrs: Mapping[str, str],
                   model_key: str) -> Path:
    """Write ``output``: the run file ``model_run`` as the run file of one case of its model.

    The copy is byte for byte but for its global attributes: ``case_attrs`` (exactly the
    :data:`PER_CASE_ATTRIBUTES`) replace the model run's, ``model_key`` records the model
    (:func:`sandrepro.config.model_key`) and ``model_case`` the case it was run as (the model
    run's own ``case``). Every variable, and every other attribute (``failure`` of a run the
    checks stopped included), stays as it is. Atomic (:func:`sandrepro.io.atomic.atomic_path`).
    """
    if set(case_attrs) != set(PER_CASE_ATTRIBUTES):
        raise ValueError(f"case attributes {sorted(case_attrs)}: expected exactly "
                         f"{sorted(PER_CASE_ATTRIBUTES)}")
    with atomic_path(output) as tmp:
        shutil.copyfile(model_run, tmp)
        with netCDF4.Dataset(tmp, "a") as nc:
            run_as = nc.getncattr("case") if "case" in nc.ncattrs() else "unknown"
            nc.setncatts({**{k: str(v) for k, v in case_attrs.items()},
                          "model_key": str(model_key), "model_case": str(run_as)})
    return Path(output)
