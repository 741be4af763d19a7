"""The wheel-rail run loop: preload, rolling or sliding, history, checkpoints, failure files.
"""

from __future__ import annotations

import math
import os
import resource
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
from tqdm import tqdm

from sandrepro.io import checkpoint as ckpt
from sandrepro.io.paraview import ParaViewSeries
from sandrepro.io.provenance import run_config_hash, solver_hash
from sandrepro.io.run_files import HISTORY_UNITS, run_dataset
from sandrepro.solver import integrator
from sandrepro.solver import watch as failure_watch
from sandrepro.solver.history import write_netcdf, write_vtu
from sandrepro.solver.integrator import WheelStep
from sandrepro.solver.state import State
from sandrepro.solver.wheel_contact import W_FY, W_S, W_VY, W_X, W_Y, WheelParams
from sandrepro.wheel_rail.failure import (
    EnergyBalanceFailure,
    InvertedElement,
    NonFiniteState,
    RunFailure,
    RunInterrupted,
    check_state,
    robustness_options,
    signed_areas,
)
from sandrepro.wheel_rail.fragment_labels import fragments, triangle_fragments
from sandrepro.wheel_rail.hertz import contact_pressure, fit_hertz_profile
from sandrepro.wheel_rail.observables import energies, particle_nodes_out, record, snapshot
from sandrepro.wheel_rail.setup import (
    WheelRailSetup,
    initial_wheel_state,
    simulation_options,
)

#: How many times the preload may be extended by its base time to settle.
MAX_PRELOAD_EXTENSIONS = 5


def advance(setup: WheelRailSetup, st: State, ws: np.ndarray, n_steps: int,
            travel_end: float) -> tuple[int, bool]:
    """Advance up to ``n_steps`` steps of the integrator; returns (steps done, travel reached).

    The wheel and contact go with the step (:data:`~sandrepro.solver.integrator.WheelStep`);
    a pair list grown on the way replaces ``setup.cd``. The failure watch ``setup.watch``
    (:mod:`sandrepro.solver.watch`) is cleared first and notes every step of the call.
    """
    sv = setup.solver
    failure_watch.reset(setup.watch.values)
    wheel = WheelStep(ws, setup.wp, setup.cd, float(travel_end), setup.watch)
    done, reached, wheel = integrator.advance(n_steps, sv.dt, sv.bulk, sv.bc, sv.coh, sv.pl,
                                              st.arrays(), st.acc, wheel)
    setup.cd = wheel.contact
    return done, reached


@dataclass
class RunResult:
    """What :func:`run` returns: the dataset, the preload summary and timings.

    ``resumed_from_step``: the checkpoint's step when the run resumed (else None);
    ``checkpoint``: its checkpoint file, to delete with :func:`finish_checkpoint` once
    the output is written.
    """

    dataset: object
    preload: dict
    wall_time_s: float
    steps: int
    resumed_from_step: int | None = None
    checkpoints_written: int = 0
    checkpoint: str | None = None


def settle_preload(setup: WheelRailSetup, st: State, ws: np.ndarray,
                   progress: dict | None = None, chunk_steps: int | None = None,
                   after_chunk=None) -> dict:
    """Run the preload phase; return the settled contact state.

    Returns ``F_y`` residual, Hertz-fitted half-width ``a`` (mm) and peak pressure
    ``p0`` (MPa) of the settled wheel-rail contact, and the wheel's sink (mm).

    The preload runs ``wp.preload_time`` (s), extended by its base time while the load has
    not settled (at most :data:`MAX_PRELOAD_EXTENSIONS` times). ``chunk_steps`` splits it
    into calls of that many steps (None: one call per period; the state is the same bit for
    bit), and ``after_chunk(progress)`` is called after each (checkpoints, stop requests).
    ``progress`` (:func:`preload_progress`, updated in place) is where the preload stands:
    a checkpoint written during the preload keeps it, and a run resumed from it passes it
    back to go on from there.
    """
    tol = float(setup.config["simulation"]["preload_tolerance"])
    prog = progress if progress is not None else preload_progress(setup)
    while True:
        if prog["end_step"] < 0:  # plan the next period from the time reached
            todo = int(math.ceil((setup.wp.preload_time - st.time) / setup.solver.dt))
            prog["end_step"] = st.step + todo
            prog["steps"] += todo
        while st.step < prog["end_step"]:
            todo = prog["end_step"] - st.step
            advance(setup, st, ws, min(todo, chunk_steps) if chunk_steps else todo,
                    travel_end=np.inf)
            if after_chunk is not None:
                after_chunk(prog)
        settled = abs(ws[W_FY] - setup.wp.load) / setup.wp.load < tol
        if settled:
            break
        # not settled yet: hold the load and the damping for another base period
        setup.wp = setup.wp._replace(preload_time=setup.wp.preload_time + prog["base"])
        prog["extensions"] += 1
        prog["end_step"] = -1
        if prog["extensions"] > MAX_PRELOAD_EXTENSIONS:
            break
    n = prog["steps"]
    xs, p = contact_pressure(setup, st, ws)
    a, p0 = fit_hertz_profile(xs, p, float(ws[W_X]))
    loaded = p > 0
    return {
        "steps": n,
        "preload_time_s": setup.wp.preload_time,
        "settled": bool(settled),
        "F_y": float(ws[W_FY]),
        "load_residual": float(abs(ws[W_FY] - setup.wp.load) / setup.wp.load),
        "half_width_mm": a,
        "peak_pressure_MPa": p0,
        "nodal_peak_pressure_MPa": float(p.max()),
        "loaded_extent_mm": float(np.ptp(xs[loaded])) / 2 if loaded.any() else 0.0,
        "wheel_sink_mm": float(setup.wp.radius - ws[W_Y]),
        "wheel_vy_mm_s": float(ws[W_VY]),
    }


def preload_progress(setup: WheelRailSetup) -> dict:
    """Where a preload not yet started stands: ``base`` (s, its first period),
    ``end_step`` (the step its current period ends at; -1: not planned yet),
    ``extensions`` and ``steps`` (planned so far)."""
    return {"base": float(setup.wp.preload_time), "end_step": -1, "extensions": 0, "steps": 0}


#: Memory (bytes) that building and writing the run file adds on top of the state:
#: xarray and netCDF4 imported and one file written, measured (docs/robustness.md).
OUTPUT_ALLOWANCE_BYTES = 60e6


#: Bytes one history row takes as a dict of Python floats (measured: about 2.4 kB).
ROW_BYTES = 3000


#: Solver state fields saved in a checkpoint (the arrays of
#: :class:`~sandrepro.solver.state.State`).
STATE_FIELDS = ("x", "v", "f", "history", "damage", "deleted", "dissipated", "reaction",
                "plane_force", "plane_disp", "visc_state", "acc")


def capture_state(setup: WheelRailSetup, st: State, ws: np.ndarray) -> dict:
    """Copies of every mutable array of a run: solver state, wheel, wheel params, contact.

    Keys ``st.<field>``, ``st.scalars`` (``dt`` s, ``e_total0`` mJ), ``ws``, ``wp``
    (:data:`WheelParams` as floats: the preload may have been extended), ``cd.<field>``
    for every array of :data:`ContactData` and ``cdscalar.<field>`` for its numbers.
    """
    out = {f"st.{k}": np.array(getattr(st, k), copy=True) for k in STATE_FIELDS}
    out["st.scalars"] = np.array([st.dt, st.e_total0], dtype=np.float64)
    out["ws"] = ws.copy()
    out["wp"] = np.array(tuple(setup.wp), dtype=np.float64)
    for name, val in zip(setup.cd._fields, setup.cd):
        if isinstance(val, np.ndarray):
            out[f"cd.{name}"] = val.copy()
        else:
            out[f"cdscalar.{name}"] = np.array(val, dtype=np.float64)
    return out


def restore_state(setup: WheelRailSetup, st: State, ws: np.ndarray, saved: dict) -> None:
    """Put a :func:`capture_state` back: ``st`` and ``ws`` in place, ``setup.wp`` and ``setup.cd``.

    Raises ValueError when an array does not fit this model (shape or dtype): the
    checkpoint is from another model. The contact pair list may be longer than the
    current one (it grows during a run).
    """
    def take(key, like, any_length=False):
        if key not in saved:
            raise ckpt.CheckpointError(f"checkpoint has no {key!r} (another model or version)")
        arr = saved[key]
        if arr.dtype != like.dtype or arr.ndim != like.ndim or (
                not any_length and arr.shape != like.shape):
            raise ckpt.CheckpointError(
                f"checkpoint array {key} is {arr.dtype}{list(arr.shape)}, this model needs "
                f"{like.dtype}{list(like.shape)} (another model)")
        return np.array(arr, copy=True, order="C")

    for k in STATE_FIELDS:
        setattr(st, k, take(f"st.{k}", getattr(st, k)))
    st.dt, st.e_total0 = (float(v) for v in saved["st.scalars"])
    ws[:] = take("ws", ws)
    setup.wp = WheelParams(*(float(v) for v in take("wp", np.array(tuple(setup.wp)))))
    new = {}
    for name, val in zip(setup.cd._fields, setup.cd):
        if isinstance(val, np.ndarray):
            new[name] = take(f"cd.{name}", val, any_length=(name == "pair_seg"))
        elif float(saved.get(f"cdscalar.{name}", np.nan)) != float(val):
            raise ckpt.CheckpointError(
                f"checkpoint contact parameter {name} differs (another model)")
    setup.cd = setup.cd._replace(**new)


def _pack_history(rows: list[dict], snaps: list[dict]) -> tuple[dict, dict]:
    """History rows and snapshots as arrays (``rows``, ``snaps.<key>``) and their key lists."""
    row_keys = list(rows[0])
    arrays = {"rows": np.array([[r[k] for k in row_keys] for r in rows], dtype=np.float64)}
    snap_keys = list(snaps[0]) if snaps else []
    for key in snap_keys:
        arrays[f"snaps.{key}"] = np.stack([np.asarray(s[key]) for s in snaps])
    return arrays, {"row_keys": row_keys, "snap_keys": snap_keys}


def _unpack_history(arrays: dict, header: dict) -> tuple[list[dict], list[dict]]:
    keys = header["row_keys"]
    rows = [{k: float(v) for k, v in zip(keys, line)} for line in arrays["rows"]]
    snaps = []
    skeys = header["snap_keys"]
    n = arrays[f"snaps.{skeys[0]}"].shape[0] if skeys else 0
    for j in range(n):
        snap = {}
        for k in skeys:
            v = arrays[f"snaps.{k}"][j]
            snap[k] = float(v) if v.ndim == 0 else np.array(v, copy=True)
        snaps.append(snap)
    return rows, snaps


def _rss_bytes() -> float:
    """Resident memory of this process now (bytes); the peak where /proc is missing."""
    try:
        with open("/proc/self/statm") as f:
            return float(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0


def machine_memory_bytes() -> float | None:
    """Physical memory of the machine (bytes), or None where unknown."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (OSError, ValueError, AttributeError):
        return None


def estimate_resources(setup: WheelRailSetup, travel: float | None = None,
                       output_interval: float | None = None,
                       snapshot_interval: float | None = None) -> dict:
    """Steps, wall time and peak memory a run will take, before it starts.

    Steps: ``(preload_time + accel_time / 2 + travel / speed) / dt`` (the smooth speed
    ramp lags a constant speed by ``accel_time / 2``; preload extensions not
    counted). Wall time: ``steps * (triangles + cohesive) / throughput`` with
    ``robustness.throughput`` (element updates/s, from the benchmark: docs/robustness.md).
    Memory: this process's resident memory now, plus a copy of the state for the
    failure replay and one for the checkpoint, the history rows and snapshots (three
    copies: lists, dataset, file buffer) and :data:`OUTPUT_ALLOWANCE_BYTES`.

    Returns ``steps``, ``wall_s``, ``memory_mb`` and the limits ``wall_limit_s``,
    ``memory_limit_mb`` with ``warnings`` (one line each, empty when within them).
    """
    sim = simulation_options(setup.config)
    rb = robustness_options(setup.config)
    wp, sv = setup.wp, setup.solver
    travel = float(travel if travel is not None else setup.config["wheel"]["travel"])
    out_mm = float(output_interval or sim["output_interval"])
    snap_mm = float(snapshot_interval or sim["snapshot_interval"])
    t_end = wp.preload_time + 0.5 * wp.accel_time + travel / wp.speed
    steps = int(math.ceil(t_end / sv.dt))
    n_el = sv.model.n_triangles + sv.model.n_cohesive
    wall = steps * n_el / float(rb["throughput"])
    st_bytes = sum(a.nbytes for a in sv.initial_state().arrays())
    cd_bytes = sum(a.nbytes for a in setup.cd if isinstance(a, np.ndarray))
    n_rows = travel / out_mm + 3
    n_snaps = travel / snap_mm + 3
    nr = setup.n_rail_nodes
    snap_bytes = 16 * (sv.model.n_nodes - nr) + 9 * setup.particle_cohesive + 8 * (
        setup.particle_triangles.shape[0]) + 64
    mem = (_rss_bytes() + 2 * (st_bytes + cd_bytes) + 3 * (n_rows * ROW_BYTES
                                                          + n_snaps * snap_bytes)
           + OUTPUT_ALLOWANCE_BYTES)
    limit_mb = rb["memory_limit_mb"]
    if limit_mb is None:
        total = machine_memory_bytes()
        limit_mb = 0.8 * total / 1e6 if total else None
    wall_limit = float(rb["wall_time_limit_minutes"]) * 60.0
    warnings = []
    if wall > wall_limit:
        warnings.append(
            f"warning: estimated wall time {wall / 60:.1f} min exceeds "
            f"robustness.wall_time_limit_minutes = {wall_limit / 60:g} min")
    if limit_mb is not None and mem / 1e6 > limit_mb:
        warnings.append(
            f"warning: estimated memory {mem / 1e6:.0f} MB exceeds "
            f"robustness.memory_limit_mb = {limit_mb:.0f} MB")
    return {"steps": steps, "wall_s": wall, "memory_mb": mem / 1e6, "wall_limit_s": wall_limit,
            "memory_limit_mb": limit_mb, "warnings": warnings}


def _write_failure_files(setup, st, ws, rows, snaps, info, failure: RunFailure,
                         stem: Path) -> None:
    """``<stem>.failed.vtu`` (state at the failure) and ``<stem>.failed.nc`` (history so far).

    The VTU has the current positions (reference ones where a position is not
    finite); its point and cell numbers are the ``node`` and ``triangle`` numbers the
    message gives. What cannot be written is named in ``failure.note``.
    """
    message = str(failure)
    vtu = Path(f"{stem}.failed.vtu")
    sv = setup.solver
    try:
        with np.errstate(all="ignore"):
            snap = sv.snapshot(st)
        write_vtu(vtu, sv.model, snap, deformed=bool(np.isfinite(st.x).all()))
        failure.files.append(str(vtu))
    except Exception as exc:  # a diagnostic file must not hide the failure
        failure.note += f" (VTU not written: {exc.__class__.__name__}: {exc})"
    nc = Path(f"{stem}.failed.nc")
    try:
        attrs = dict(info, failure=message, steps=st.step)
        ds = run_dataset(rows, snaps + [snapshot(setup, st, ws)], HISTORY_UNITS, attrs,
                         setup.particle_triangles - setup.n_rail_nodes)
        write_netcdf(ds, nc)
        failure.files.append(str(nc))
    except Exception as exc:
        failure.note += f" (history not written: {exc.__class__.__name__}: {exc})"


def watched_failure(setup: WheelRailSetup, st: State, ws: np.ndarray) -> RunFailure | None:
    """The failure the watch (:mod:`sandrepro.solver.watch`) saw in the last chunk, or None.

    The step is the watch's; time and travel are the chunk's end (the replay of
    :meth:`_Run.fail` finds the exact step and replaces it).
    """
    v = setup.watch.values
    t, s = st.time, float(ws[W_S])
    if v[failure_watch.NONFINITE_STEP] >= 0:
        return NonFiniteState(int(v[failure_watch.NONFINITE_STEP]), t, s, "energy sums",
                              float("nan"), "a step between the history rows")
    if v[failure_watch.BAD_AREA_STEP] >= 0:
        return InvertedElement(int(v[failure_watch.BAD_AREA_STEP]), t, s, "signed area (mm^2)",
                               0.0, f"solver triangle {int(v[failure_watch.BAD_TRIANGLE])}")
    if v[failure_watch.OVER_LIMIT_STEP] >= 0:
        return EnergyBalanceFailure(int(v[failure_watch.MAX_ERROR_STEP]), t, s,
                                    "energy_balance_error", float(v[failure_watch.MAX_ERROR]),
                                    "a step between the history rows",
                                    float(v[failure_watch.ERROR_LIMIT]), "energy_error_limit")
    return None


def _replay_to_failure(setup, st, ws, saved, n_steps, travel, limits, orientation):
    """From the state ``saved`` before the chunk, step one by one to the first failure."""
    restore_state(setup, st, ws, saved)
    for _ in range(n_steps):
        _, done = advance(setup, st, ws, 1, travel_end=travel)
        failure = check_state(setup, st, ws, energies(setup, st, ws), limits, orientation)
        if failure is not None or done:
            return failure
    return None


def _run_info(setup: WheelRailSetup, st: State, preload: dict, wall: float) -> dict:
    n_frag, _ = fragments(setup)
    sv = setup.solver
    in_rail, off_model = particle_nodes_out(setup, st)
    return {
        "case": setup.case.name if setup.case else "no_particle",
        "study": setup.case.study if setup.case else "none",
        "label": setup.case.label if setup.case else "none",
        "operation": setup.case.operation if setup.case else
        ("traction" if setup.wp.slip_factor else "braking"),
        "n_particles": len(setup.case.particles) if setup.case else 0,
        "n_triangles": int(setup.particle_triangles.shape[0]),
        "n_cohesive": setup.particle_cohesive,
        "n_rail_triangles": setup.n_rail_triangles,
        "wheel_load_N": setup.wp.load,
        "dt_s": sv.dt,
        "dt_contact_s": setup.dt_contact,
        "added_mass_percent": setup.added_mass_percent,
        "added_mass_particle": setup.added_mass_particle,
        "added_mass_rail": setup.added_mass_rail,
        "subcycling_levels": int(setup.config["simulation"]["subcycling_levels"]),
        "element_update_fraction": sv.element_update_fraction,
        "steps": st.step,
        "wall_time_s": wall,
        "config_hash": run_config_hash(setup.config),
        "solver_hash": solver_hash(),
        "preload_half_width_mm": preload["half_width_mm"],
        "preload_peak_pressure_MPa": preload["peak_pressure_MPa"],
        "preload_load_residual": preload["load_residual"],
        "final_fragments": n_frag,
        "escaped_particle_nodes": in_rail + off_model,
        "particle_nodes_in_rail": in_rail,
        "particle_nodes_off_model": off_model,
    }


def run(setup: WheelRailSetup, travel: float | None = None, progress: bool = True,
        output_interval: float | None = None, snapshot_interval: float | None = None,
        attrs: dict | None = None, checkpoint: str | Path | None = None,
        failure_stem: str | Path | None = None, stop_requested=None, log=None,
        paraview: str | Path | None = None) -> RunResult:
    """Preload, then roll or slide the wheel over ``travel`` mm; record everything.

    Parameters
    ----------
    travel : mm of travel after the preload (default: the config's).
    progress : show a tqdm bar of the travel with an ETA.
    output_interval, snapshot_interval : mm of travel between history rows and
        between snapshots (defaults from the config's simulation block).
    checkpoint : checkpoint file (:mod:`sandrepro.io.checkpoint`), or None for none. If
        it exists the run resumes from it (it must belong to this config, case and
        code); one is written after the preload and then at the history row where
        ``robustness.checkpoint_interval_steps`` steps or
        ``robustness.checkpoint_interval_minutes`` have passed; it is deleted when
        the run finishes. The history is bit-identical to an uninterrupted run's.
    failure_stem : where a failed run leaves ``<stem>.failed.vtu`` and
        ``<stem>.failed.nc`` (None: nowhere); stale ones are deleted on success.
    stop_requested : callable checked at each history row; when it returns True
        the run writes a checkpoint and raises :class:`RunInterrupted`.
    log : callable taking one line of text (resume notices; the progress lines every
        ``outputs.progress_interval`` mm of travel when ``progress`` is off), or None.
    paraview : stem of the ParaView time series (:mod:`sandrepro.io.paraview`:
        ``<stem>.pvd`` and ``<stem>_vtu/``, one frame per snapshot), written when
        ``outputs.paraview`` is on; None: none. A resumed run keeps the frames written
        before its checkpoint.

    Raises
    ------
    RunFailure
        (its subclasses) when a check of :func:`check_state` fails at a history row;
        the step named is the first that fails, found by replaying the chunk step by
        step (a failure in the preload is named at the end of the preload).
    """
    r = _Run(setup, travel, output_interval, snapshot_interval, checkpoint, failure_stem, log,
             paraview)
    if r.ck_path is not None:
        ckpt.remove_stale(r.ck_path)
    if r.ck_path is not None and r.ck_path.exists():
        r.resume()
    if r.series is not None:
        r.series.start(r.snaps, r.say)
    if r.phase == "preload":
        r.preload(stop_requested)
        if r.ck_path is not None:
            r.save_checkpoint()
    r.last_step, r.last_wall = r.st.step, _time.monotonic()
    r.roll(progress, stop_requested)
    return r.result(attrs)


class _Run:
    """One run of :func:`run` in progress: state, history, checkpoint bookkeeping."""

    def __init__(self, setup, travel, output_interval, snapshot_interval, checkpoint,
                 failure_stem, log, paraview=None):
        self.t_start = _time.perf_counter()
        self.setup = setup
        sim = simulation_options(setup.config)
        self.limits = robustness_options(setup.config)
        self.travel = float(travel if travel is not None else setup.config["wheel"]["travel"])
        self.out_mm = float(output_interval or sim["output_interval"])
        self.snap_mm = float(snapshot_interval or sim["snapshot_interval"])
        sv = setup.solver
        model = sv.model
        self.orientation = np.where(signed_areas(model.nodes, model.triangles) >= 0.0, 1.0, -1.0)
        self.st = sv.initial_state()
        self.ws = initial_wheel_state(setup)
        self.say = log or (lambda text: None)
        self.case_name = setup.case.name if setup.case else "no_particle"
        self.ck_path = Path(checkpoint) if checkpoint is not None else None
        self.failure_stem = Path(failure_stem) if failure_stem is not None else None
        self.expected = ckpt.fingerprint(
            setup.config, self.case_name, travel=self.travel, output_interval=self.out_mm,
            snapshot_interval=self.snap_mm, n_nodes=model.n_nodes,
            n_triangles=model.n_triangles, n_cohesive=model.n_cohesive, dt=sv.dt,
            slip_factor=setup.wp.slip_factor, mesh_hash=ckpt.array_hash(
                model.nodes, model.triangles, model.cohesive))
        self.wall_before = 0.0
        self.resumed_from = None
        self.n_written = 0
        self.rows: list[dict] = []
        self.snaps: list[dict] = []
        self.next_snap = self.snap_mm
        self.preload_info: dict = {}
        #: "preload" until the preload is done (a checkpoint may be written in it), then
        #: "rolling"; ``preload_progress``: where the preload stands (:func:`preload_progress`).
        self.phase = "preload"
        self.preload_progress = preload_progress(setup)
        self.last_step, self.last_wall = 0, _time.monotonic()
        self.steps_per_out = max(1, int(round(self.out_mm / (setup.wp.speed * sv.dt))))
        outputs = output_options(setup.config)
        self.progress_mm = outputs["progress_interval"]
        self.series = None
        if paraview is not None and outputs["paraview"]:
            self.series = ParaViewSeries(paraview, model, setup.n_rail_triangles,
                                         particle_numbers(setup))

    def take_snapshot(self) -> None:
        """Append a snapshot of the state now (and its ParaView frame)."""
        setup, st, ws = self.setup, self.st, self.ws
        snap = snapshot(setup, st, ws)
        self.snaps.append(snap)
        if self.series is None:
            return
        sv = setup.solver
        damage = st.damage.max(axis=1) if st.damage.size else np.zeros(0)
        try:
            self.series.write_frame(st.time, float(ws[W_S]), st.x,
                                    sv.cohesive_in_model_order(damage),
                                    sv.cohesive_in_model_order(st.deleted.copy()),
                                    sv.stress(st), snap["fragment_id"])
        except OSError as exc:  # a full disk must not stop a run that can still finish
            self.say(f"warning: ParaView frames stop at snapshot {len(self.snaps) - 1} "
                     f"({exc}); the run file is not affected")
            self.series = None

    def progress_line(self, row: dict, roll_start: tuple[float, float]) -> str:
        """One line of where the run stands: travel, steps, elapsed, ETA, energy error.

        The ETA is the remaining travel at the rate (mm per wall second) since rolling began
        in this process (``roll_start`` = (travel mm, wall s) then).
        """
        s = min(float(self.ws[W_S]), self.travel)
        wall = self.wall()
        rate = (s - roll_start[0]) / max(wall - roll_start[1], 1e-9)
        eta = (self.travel - s) / rate if rate > 0 else float("nan")
        return (f"{self.case_name}: travel {s:.1f}/{self.travel:g} mm, step {self.st.step:,}, "
                f"elapsed {_clock(wall)}, ETA {_clock(eta)}, "
                f"energy error {row['energy_balance_error']:.3g}")

    def wall(self) -> float:
        return self.wall_before + _time.perf_counter() - self.t_start

    def save_checkpoint(self) -> None:
        st, ws = self.st, self.ws
        arrays = capture_state(self.setup, st, ws)
        hist, keys = _pack_history(self.rows, self.snaps)
        arrays.update(hist)
        header = dict(self.expected, step=st.step, time=st.time, travel_done=float(ws[W_S]),
                      next_snap=self.next_snap, preload=self.preload_info, phase=self.phase,
                      preload_progress=self.preload_progress, **keys,
                      numba_threads=numba.get_num_threads(), wall_time_s=self.wall())
        self.last_step, self.last_wall = st.step, _time.monotonic()
        try:
            ckpt.save(self.ck_path, arrays, header)
        except OSError as exc:  # a full disk must not stop a run that can still finish
            self.say(f"warning: checkpoint {self.ck_path} not written at step {st.step} ({exc})")
            return
        self.n_written += 1

    def resume(self) -> None:
        """State, history and bookkeeping from the checkpoint file."""
        header, arrays = ckpt.load(self.ck_path)
        ckpt.check(self.ck_path, header, self.expected)
        st, ws = self.st, self.ws
        restore_state(self.setup, st, ws, arrays)
        self.rows, self.snaps = _unpack_history(arrays, header)
        self.next_snap = float(header["next_snap"])
        self.preload_info = header["preload"]
        # checkpoints before the preload could be checkpointed are all past it
        self.phase = header.get("phase", "rolling")
        if self.phase == "preload":
            self.preload_progress = dict(header["preload_progress"])
        self.wall_before = float(header["wall_time_s"])
        self.resumed_from = st.step
        where = ("in the preload" if self.phase == "preload"
                 else f"travel {ws[W_S]:.4f} of {self.travel:g} mm")
        self.say(f"resuming from checkpoint {self.ck_path} at step {st.step} ({where})")
        threads = header.get("numba_threads")
        if threads != numba.get_num_threads():
            self.say(f"warning: the checkpoint was written with {threads} numba threads, this "
                     f"run has {numba.get_num_threads()}: the history may differ in the last "
                     "bits from an uninterrupted run")

    def due(self) -> bool:
        """Whether a checkpoint is due: ``robustness.checkpoint_interval_steps`` steps or
        ``checkpoint_interval_minutes`` since the last one."""
        return self.ck_path is not None and (
            (self.limits["checkpoint_interval_steps"]
             and self.st.step - self.last_step >= self.limits["checkpoint_interval_steps"])
            or _time.monotonic() - self.last_wall
            >= 60.0 * float(self.limits["checkpoint_interval_minutes"]))

    def preload(self, stop_requested=None) -> None:
        """Record the start (unless resumed in the preload), settle the preload with a
        checkpoint when one is due and a stop when one is requested (every
        ``steps_per_out`` steps), record and check its end."""
        setup, st, ws = self.setup, self.st, self.ws
        if not self.rows:
            record(setup, st, ws, self.rows)

        def after_chunk(progress):
            if self.due():
                self.save_checkpoint()
            if stop_requested is not None and stop_requested():
                if self.ck_path is not None:
                    self.save_checkpoint()
                raise RunInterrupted(st.step, str(self.ck_path) if self.ck_path is not None
                                     else None)

        self.preload_info = settle_preload(setup, st, ws, self.preload_progress,
                                           self.steps_per_out, after_chunk)
        self.phase = "rolling"
        row = record(setup, st, ws, self.rows)
        self.take_snapshot()
        failure = check_state(setup, st, ws, row, self.limits, self.orientation)
        if failure is not None:
            failure.where += " (found at the end of the preload)"
            if self.failure_stem is not None:
                info = _run_info(setup, st, self.preload_info, _time.perf_counter() - self.t_start)
                _write_failure_files(setup, st, ws, self.rows[:-1], self.snaps[:-1], info,
                                     failure, self.failure_stem)
            raise failure

    def roll(self, progress: bool, stop_requested) -> None:
        """Roll or slide to the end of the travel, a history row every output interval."""
        setup, st, ws, travel = self.setup, self.st, self.ws, self.travel
        steps_per_out = self.steps_per_out
        bar = tqdm(total=travel, unit="mm", desc=self.case_name,
                   initial=min(float(ws[W_S]), travel), disable=not progress,
                   bar_format="{l_bar}{bar}| {n:.1f}/{total:.0f} mm [{elapsed}<{remaining}]")
        done = False
        roll_start = (min(float(ws[W_S]), travel), self.wall())
        every = self.progress_mm if not progress else None
        next_line = (math.floor(roll_start[0] / every + 1e-9) + 1) * every if every else np.inf
        while not done:
            s0 = ws[W_S]
            before = capture_state(setup, st, ws)
            _, done = advance(setup, st, ws, steps_per_out, travel_end=travel)
            row = record(setup, st, ws, self.rows)
            bar.update(min(ws[W_S], travel) - min(s0, travel))
            failure = check_state(setup, st, ws, row, self.limits, self.orientation)
            if failure is None:  # the rows passed; every step of the chunk?
                failure = watched_failure(setup, st, ws)
            if failure is not None:
                bar.close()
                self.fail(failure, before, steps_per_out)
            if ws[W_S] >= self.next_snap - 1e-9 or done:
                self.take_snapshot()
                self.next_snap += self.snap_mm
            if ws[W_S] >= next_line - 1e-9 or (done and every):
                self.say(self.progress_line(row, roll_start))
                while next_line <= ws[W_S] + 1e-9:  # the next line after this travel
                    next_line += every
            if done:
                break
            if self.due():
                self.save_checkpoint()
            if stop_requested is not None and stop_requested():
                bar.close()
                if self.ck_path is not None:
                    self.save_checkpoint()
                raise RunInterrupted(st.step, str(self.ck_path) if self.ck_path is not None
                                     else None)
        bar.close()

    def fail(self, failure: RunFailure, before: dict, n_steps: int):
        """Replay the chunk from ``before`` to the first failing step; write the files; raise."""
        setup, st, ws = self.setup, self.st, self.ws
        self.rows.pop()
        first = _replay_to_failure(setup, st, ws, before, n_steps, self.travel, self.limits,
                                   self.orientation)
        failure = first or failure
        if self.failure_stem is not None:
            record(setup, st, ws, self.rows)
            info = _run_info(setup, st, self.preload_info, self.wall())
            _write_failure_files(setup, st, ws, self.rows, self.snaps, info, failure,
                                 self.failure_stem)
        raise failure

    def result(self, attrs: dict | None) -> RunResult:
        """The run's dataset; stale failure files removed."""
        setup, st = self.setup, self.st
        wall = self.wall()
        info = _run_info(setup, st, self.preload_info, wall)
        info.update(attrs or {})
        ds = run_dataset(self.rows, self.snaps, HISTORY_UNITS, info,
                         setup.particle_triangles - setup.n_rail_nodes)
        if self.failure_stem is not None:
            for suffix in (".failed.vtu", ".failed.nc"):
                Path(f"{self.failure_stem}{suffix}").unlink(missing_ok=True)
        return RunResult(ds, self.preload_info, wall, st.step, self.resumed_from,
                         self.n_written, str(self.ck_path) if self.ck_path is not None else None)


def output_options(config: dict) -> dict:
    """The ``outputs`` block of the validated config (the schema fills its defaults):
    ``paraview`` (bool) and ``progress_interval`` (mm of travel, None: no lines)."""
    out = {"paraview": True, "progress_interval": 5.0}
    out.update(config.get("outputs") or {})
    return out


def particle_numbers(setup: WheelRailSetup) -> np.ndarray:
    """Particle number (0, 1, ...) of each particle triangle: its fragment with every
    cohesive element intact (a particle is one piece of the mesh)."""
    n_tri = setup.particle_triangles.shape[0]
    if n_tri == 0:
        return np.zeros(0, np.int64)
    pairs = np.asarray(setup.solver.model.cohesive_triangles, np.int64) - setup.n_rail_triangles
    return triangle_fragments(n_tri, pairs, np.ones(pairs.shape[0], np.bool_))


def _clock(seconds: float) -> str:
    """``h:mm:ss`` of a duration in s (``?`` when unknown)."""
    if not np.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def finish_checkpoint(result: RunResult) -> None:
    """Delete the run's checkpoint (call once its output is safely written)."""
    if result.checkpoint:
        Path(result.checkpoint).unlink(missing_ok=True)
