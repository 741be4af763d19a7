"""The wheel-rail run loop: preload, rolling or sliding, history, checkpoints, failure files.
"""

from __future__ import annotations

import math
import os
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from sandrepro.io.run_files import HISTORY_UNITS
from sandrepro.solver import explicit as ex
from sandrepro.wheel_rail.failure import (
    RunFailure,
    RunInterrupted,
    check_state,
    robustness_options,
    signed_areas,
)
from sandrepro.wheel_rail.fragment_labels import fragments
from sandrepro.wheel_rail.hertz import contact_pressure, fit_hertz_profile
from sandrepro.wheel_rail.observables import energies, record, snapshot
from sandrepro.wheel_rail.setup import (
    WheelRailSetup,
    config_hash,
    grow_pairs,
    initial_wheel_state,
    simulation_options,
)
from sandrepro.wheel_rail.stepping import (
    W_FY,
    W_S,
    W_VY,
    W_X,
    W_Y,
    WheelParams,
    finish_step,
    run_chunk,
)

#: How many times the preload may be extended by its base time to settle.
MAX_PRELOAD_EXTENSIONS = 5


def advance(setup: WheelRailSetup, st: ex.State, ws: np.ndarray, n_steps: int,
            travel_end: float) -> tuple[int, bool]:
    """Advance up to ``n_steps`` steps; returns (steps done, travel reached)."""
    sv = setup.solver
    done = 0
    while done < n_steps:
        k, status = run_chunk(n_steps - done, sv.dt, sv.bulk, sv.coh, sv.pl, st.arrays(),
                              st.acc, ws, setup.wp, setup.cd, travel_end)
        done += k
        if status == 1:
            return done, True
        if status < 0:
            setup.cd = grow_pairs(setup.cd, -status)
            again = finish_step(sv.dt, st.arrays(), st.acc, ws, setup.wp, setup.cd, sv.bulk.mass)
            if again < 0:
                raise RuntimeError("contact pair list keeps overflowing")
            done += 1
            if ws[W_S] >= travel_end:
                return done, True
    return done, False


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


def settle_preload(setup: WheelRailSetup, st: ex.State, ws: np.ndarray) -> dict:
    """Run the preload phase; return the settled contact state.

    Returns ``F_y`` residual, Hertz-fitted half-width ``a`` (mm) and peak pressure
    ``p0`` (MPa) of the settled wheel-rail contact, and the wheel's sink (mm).
    """
    tol = float(simulation_options(setup.config).get("preload_tolerance", 2e-3))
    base = setup.wp.preload_time
    n = 0
    for _ in range(MAX_PRELOAD_EXTENSIONS + 1):
        todo = int(math.ceil((setup.wp.preload_time - st.time) / setup.solver.dt))
        advance(setup, st, ws, todo, travel_end=np.inf)
        n += todo
        settled = abs(ws[W_FY] - setup.wp.load) / setup.wp.load < tol
        if settled:
            break
        # not settled yet: hold the load and the damping for another base period
        setup.wp = setup.wp._replace(preload_time=setup.wp.preload_time + base)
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


#: Memory (bytes) that building and writing the run file adds on top of the state:
#: xarray and netCDF4 imported and one file written, measured (docs/robustness.md).
OUTPUT_ALLOWANCE_BYTES = 60e6


#: Bytes one history row takes as a dict of Python floats (measured: about 2.4 kB).
ROW_BYTES = 3000






#: Solver state fields saved in a checkpoint (all arrays of :class:`explicit.State`).
STATE_FIELDS = ("x", "v", "f", "history", "damage", "deleted", "dissipated", "reaction",
                "plane_force", "plane_disp", "visc_state", "acc")


def capture_state(setup: WheelRailSetup, st: ex.State, ws: np.ndarray) -> dict:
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


def restore_state(setup: WheelRailSetup, st: ex.State, ws: np.ndarray, saved: dict) -> None:
    """Put a :func:`capture_state` back: ``st`` and ``ws`` in place, ``setup.wp`` and ``setup.cd``.

    Raises ValueError when an array does not fit this model (shape or dtype): the
    checkpoint is from another model. The contact pair list may be longer than the
    current one (it grows during a run).
    """
    from sandrepro.io.checkpoint import CheckpointError

    def take(key, like, any_length=False):
        if key not in saved:
            raise CheckpointError(f"checkpoint has no {key!r} (another model or version)")
        arr = saved[key]
        if arr.dtype != like.dtype or arr.ndim != like.ndim or (
                not any_length and arr.shape != like.shape):
            raise CheckpointError(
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
            raise CheckpointError(f"checkpoint contact parameter {name} differs (another model)")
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
        import resource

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
    from sandrepro.io.run_files import run_dataset
    from sandrepro.solver.history import write_netcdf, write_vtu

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


def _replay_to_failure(setup, st, ws, saved, n_steps, travel, limits, orientation):
    """From the state ``saved`` before the chunk, step one by one to the first failure."""
    restore_state(setup, st, ws, saved)
    for _ in range(n_steps):
        _, done = advance(setup, st, ws, 1, travel_end=travel)
        failure = check_state(setup, st, ws, energies(setup, st, ws), limits, orientation)
        if failure is not None or done:
            return failure
    return None


def _run_info(setup: WheelRailSetup, st: ex.State, preload: dict, wall: float) -> dict:
    n_frag, _ = fragments(setup)
    sv = setup.solver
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
        "steps": st.step,
        "wall_time_s": wall,
        "config_hash": config_hash(setup.config),
        "preload_half_width_mm": preload["half_width_mm"],
        "preload_peak_pressure_MPa": preload["peak_pressure_MPa"],
        "preload_load_residual": preload["load_residual"],
        "final_fragments": n_frag,
    }


def run(setup: WheelRailSetup, travel: float | None = None, progress: bool = True,
        output_interval: float | None = None, snapshot_interval: float | None = None,
        attrs: dict | None = None, checkpoint: str | Path | None = None,
        failure_stem: str | Path | None = None, stop_requested=None, log=None) -> RunResult:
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
    log : callable taking one line of text (resume notices), or None.

    Raises
    ------
    RunFailure
        (its subclasses) when a check of :func:`check_state` fails at a history row;
        the step named is the first that fails, found by replaying the chunk step by
        step (a failure in the preload is named at the end of the preload).
    """
    from tqdm import tqdm

    from sandrepro.io import checkpoint as ckpt
    from sandrepro.io.run_files import run_dataset

    t_start = _time.perf_counter()
    sim = simulation_options(setup.config)
    limits = robustness_options(setup.config)
    travel = float(travel if travel is not None else setup.config["wheel"]["travel"])
    out_mm = float(output_interval or sim["output_interval"])
    snap_mm = float(snapshot_interval or sim["snapshot_interval"])
    sv = setup.solver
    model = sv.model
    orientation = np.where(signed_areas(model.nodes, model.triangles) >= 0.0, 1.0, -1.0)
    st = sv.initial_state()
    ws = initial_wheel_state(setup)
    say = log or (lambda text: None)
    case_name = setup.case.name if setup.case else "no_particle"
    ck_path = Path(checkpoint) if checkpoint is not None else None
    expected = ckpt.fingerprint(
        setup.config, case_name, travel=travel, output_interval=out_mm,
        snapshot_interval=snap_mm, n_nodes=model.n_nodes, n_triangles=model.n_triangles,
        n_cohesive=model.n_cohesive, dt=sv.dt, slip_factor=setup.wp.slip_factor)
    every_steps = limits["checkpoint_interval_steps"]
    every_s = 60.0 * float(limits["checkpoint_interval_minutes"])
    wall_before = 0.0
    resumed_from = None
    n_written = 0

    def save_checkpoint():
        nonlocal n_written, last_step, last_wall
        arrays = capture_state(setup, st, ws)
        hist, keys = _pack_history(rows, snaps)
        arrays.update(hist)
        header = dict(expected, step=st.step, time=st.time, travel_done=float(ws[W_S]),
                      next_snap=next_snap, preload=preload, **keys,
                      numba_threads=numba.get_num_threads(),
                      wall_time_s=wall_before + _time.perf_counter() - t_start)
        last_step, last_wall = st.step, _time.monotonic()
        try:
            ckpt.save(ck_path, arrays, header)
        except OSError as exc:  # a full disk must not stop a run that can still finish
            say(f"warning: checkpoint {ck_path} not written at step {st.step} ({exc})")
            return
        n_written += 1

    if ck_path is not None:
        ckpt.remove_stale(ck_path)
    if ck_path is not None and ck_path.exists():
        header, arrays = ckpt.load(ck_path)
        ckpt.check(ck_path, header, expected)
        restore_state(setup, st, ws, arrays)
        rows, snaps = _unpack_history(arrays, header)
        next_snap = float(header["next_snap"])
        preload = header["preload"]
        wall_before = float(header["wall_time_s"])
        resumed_from = st.step
        say(f"resuming from checkpoint {ck_path} at step {st.step} "
            f"(travel {ws[W_S]:.4f} of {travel:g} mm)")
        threads = header.get("numba_threads")
        if threads != numba.get_num_threads():
            say(f"warning: the checkpoint was written with {threads} numba threads, this run "
                f"has {numba.get_num_threads()}: the history may differ in the last bits "
                "from an uninterrupted run")
    else:
        rows: list[dict] = []
        snaps: list[dict] = []
        record(setup, st, ws, rows)
        preload = settle_preload(setup, st, ws)
        row = record(setup, st, ws, rows)
        snaps.append(snapshot(setup, st, ws))
        next_snap = snap_mm
        failure = check_state(setup, st, ws, row, limits, orientation)
        if failure is not None:
            failure.where += " (found at the end of the preload)"
            if failure_stem is not None:
                info = _run_info(setup, st, preload, _time.perf_counter() - t_start)
                _write_failure_files(setup, st, ws, rows[:-1], snaps[:-1], info, failure,
                                     Path(failure_stem))
            raise failure
    last_step, last_wall = st.step, _time.monotonic()
    if ck_path is not None and resumed_from is None:
        save_checkpoint()
    steps_per_out = max(1, int(round(out_mm / (setup.wp.speed * sv.dt))))
    bar = tqdm(total=travel, unit="mm", desc=case_name, initial=min(float(ws[W_S]), travel),
               disable=not progress, bar_format="{l_bar}{bar}| {n:.1f}/{total:.0f} mm "
               "[{elapsed}<{remaining}]")
    done = False
    while not done:
        s0 = ws[W_S]
        before = capture_state(setup, st, ws)
        _, done = advance(setup, st, ws, steps_per_out, travel_end=travel)
        row = record(setup, st, ws, rows)
        bar.update(min(ws[W_S], travel) - min(s0, travel))
        failure = check_state(setup, st, ws, row, limits, orientation)
        if failure is not None:
            bar.close()
            rows.pop()
            first = _replay_to_failure(setup, st, ws, before, steps_per_out, travel, limits,
                                       orientation)
            failure = first or failure
            if failure_stem is not None:
                record(setup, st, ws, rows)
                info = _run_info(setup, st, preload,
                                 wall_before + _time.perf_counter() - t_start)
                _write_failure_files(setup, st, ws, rows, snaps, info, failure,
                                     Path(failure_stem))
            raise failure
        if ws[W_S] >= next_snap - 1e-9 or done:
            snaps.append(snapshot(setup, st, ws))
            next_snap += snap_mm
        if done:
            break
        if ck_path is not None and (
                (every_steps and st.step - last_step >= every_steps)
                or _time.monotonic() - last_wall >= every_s):
            save_checkpoint()
        if stop_requested is not None and stop_requested():
            bar.close()
            if ck_path is not None:
                save_checkpoint()
            raise RunInterrupted(st.step, str(ck_path) if ck_path is not None else None)
    bar.close()
    wall = wall_before + _time.perf_counter() - t_start
    info = _run_info(setup, st, preload, wall)
    info.update(attrs or {})
    ds = run_dataset(rows, snaps, HISTORY_UNITS, info,
                     setup.particle_triangles - setup.n_rail_nodes)
    if failure_stem is not None:
        for suffix in (".failed.vtu", ".failed.nc"):
            Path(f"{failure_stem}{suffix}").unlink(missing_ok=True)
    return RunResult(ds, preload, wall, st.step, resumed_from, n_written,
                     str(ck_path) if ck_path is not None else None)


def finish_checkpoint(result: RunResult) -> None:
    """Delete the run's checkpoint (call once its output is safely written)."""
    if result.checkpoint:
        Path(result.checkpoint).unlink(missing_ok=True)
