"""``sandrepro bench solver | case``: throughput of the explicit solver and of a paper case.

``solver``: a 10 mm cohesive disc.

The problem: a 10 mm disc meshed at 0.1 mm (gmsh Frontal-Delaunay, boundary seeded
at 1.0 h: about 18,300 CPE3) with a cohesive element on every interior edge
(about 27,200), quartz and the paper's cohesive law, bulk viscosity on (Abaqus
defaults). Nodes with ``|y| > 0.95 R`` move towards the centre at 1 m/s
(1000 mm/s, prescribed velocity). ``steps`` steps at half the stable increment.

Reported per thread count: steps/s, element updates/s ((triangles + cohesive
elements) x steps / s), and a profile: the bulk kernel, the cohesive kernel and
the nodal update timed separately on the same state (each called repeatedly on
its own), plus the remainder of the step (boundary conditions, energies, call
overhead). Numba compilation is excluded (a warm-up run comes first); peak memory
is the process's ``ru_maxrss``.

``case`` (:func:`run_case_benchmark`): a stretch of a paper case that includes the
crushing. The particle is placed ``start`` mm ahead (35 mm instead of the paper's 55,
so the wheel reaches it after about 3 mm of travel and crushes it within the next
5 mm) and the rail's fine stretch is moved with it, keeping its length: the model has
the paper case's element count, so its step rate stands for the full run. The run is
the real one (:func:`sandrepro.wheel_rail.settle_preload`, then
:func:`sandrepro.wheel_rail.advance` in chunks of 0.25 mm, compiled step loop).
Reported: steps/s, element updates/s ((triangles + cohesive elements) x steps / s: with
subcycling, the updates a single-rate solver would do for the same run), the triangle
evaluations the run does per second (``element_evaluations_per_s``, with
``element_update_fraction``), the ceiling (a bare linear triangle kernel with scatter and
nodal update on the same mesh, timed in the same run, :func:`bare_kernel_rate`) and the
case's share of it, the share of wall time spent in contact, peak memory and the
projected wall time of the full case. The contact share: after each chunk, the step's contact call
(:func:`sandrepro.solver.wheel_contact.contact_step`: node-to-segment and wheel contact) is timed
on copies of the state, with and without a forced rebuild of the pair list; the
chunk's contact time is ``steps x t_contact + rebuilds x t_rebuild`` with the
rebuilds the chunk actually did.
"""

from __future__ import annotations

import copy
import json
import math
import resource
import sys
import time

import numba
import numpy as np

from sandrepro import wheel_rail as wr
from sandrepro.elements import triangle as bk
from sandrepro.solver import wheel_contact
from sandrepro.solver.integrator import (
    cohesive_by_colour,
    kick_drift_nodes,
    update_and_bulk_forces,
)
from sandrepro.solver.model import Model
from sandrepro.solver.solver import Solver
from sandrepro.solver.state import ACC_N_DELETED, ACC_TIME

DEFAULT_STEPS = 2000

#: Steps of the bare kernel (:func:`bare_kernel_rate`) timed beside a case.
CEILING_STEPS = 300


@numba.njit(cache=True)
def _bare_steps(x, v, f, inv_mass, triangles, grad, vol, lam, mu, dt, n_steps):
    """The ceiling: ``n_steps`` of a bare linear triangle kernel with scatter and update.

    Per step every node is kicked and drifted, then every triangle (in array order) takes
    its small-strain stress ``lam tr(e) I + 2 mu e`` from ``e = sym(sum_a x_a (x) g_a) - I``
    and scatters ``-vol sigma g_a`` to its nodes: no rotation, no viscosity, no colours,
    no contact.
    """
    for _ in range(n_steps):
        for i in range(x.shape[0]):
            v[i, 0] += dt * f[i, 0] * inv_mass[i, 0]
            v[i, 1] += dt * f[i, 1] * inv_mass[i, 1]
            x[i, 0] += dt * v[i, 0]
            x[i, 1] += dt * v[i, 1]
            f[i, 0] = 0.0
            f[i, 1] = 0.0
        for e in range(triangles.shape[0]):
            i = triangles[e, 0]
            j = triangles[e, 1]
            k = triangles[e, 2]
            e11 = x[i, 0] * grad[e, 0] + x[j, 0] * grad[e, 2] + x[k, 0] * grad[e, 4] - 1.0
            e22 = x[i, 1] * grad[e, 1] + x[j, 1] * grad[e, 3] + x[k, 1] * grad[e, 5] - 1.0
            e12 = 0.5 * (x[i, 0] * grad[e, 1] + x[j, 0] * grad[e, 3] + x[k, 0] * grad[e, 5]
                         + x[i, 1] * grad[e, 0] + x[j, 1] * grad[e, 2] + x[k, 1] * grad[e, 4])
            tr = e11 + e22
            s11 = vol[e] * (lam * tr + 2.0 * mu * e11)
            s22 = vol[e] * (lam * tr + 2.0 * mu * e22)
            s12 = vol[e] * 2.0 * mu * e12
            f[i, 0] -= s11 * grad[e, 0] + s12 * grad[e, 1]
            f[i, 1] -= s12 * grad[e, 0] + s22 * grad[e, 1]
            f[j, 0] -= s11 * grad[e, 2] + s12 * grad[e, 3]
            f[j, 1] -= s12 * grad[e, 2] + s22 * grad[e, 3]
            f[k, 0] -= s11 * grad[e, 4] + s12 * grad[e, 5]
            f[k, 1] -= s12 * grad[e, 4] + s22 * grad[e, 5]


def bare_kernel_rate(solver: Solver, n_steps: int = CEILING_STEPS) -> float:
    """Triangle updates per second (one thread) of :func:`_bare_steps` on ``solver``'s mesh.

    The ceiling the case's rate is set against: the same triangles, nodes and masses, the
    arithmetic of a linear elastic triangle and nothing else. Works on copies; best of
    three samples after a warm-up.
    """
    b = solver.bulk
    x = solver.model.nodes.copy()
    v = np.zeros_like(x)
    f = np.zeros_like(x)
    lam, mu = float(b.lame[0, 0]), float(b.lame[0, 1])
    args = (x, v, f, b.inv_mass, b.triangles, b.grad, b.vol, lam, mu, 1e-12)
    _bare_steps(*args, 1)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        _bare_steps(*args, n_steps)
        best = min(best, time.perf_counter() - t0)
    return b.triangles.shape[0] * n_steps / best


def build_problem(diameter: float = 10.0, size: float = 0.1, speed: float = 1000.0):
    """Model of the benchmark disc; returns ``(model, mesh)``."""
    from sandrepro.geometry.cohesive_insertion import insert_cohesive
    from sandrepro.geometry.particles import mesh_ellipse

    nodes, tri = mesh_ellipse(diameter, diameter, size, boundary_seed_factor=1.0)
    mesh = insert_cohesive(nodes, tri)
    x = mesh.nodes
    r = diameter / 2.0
    pres = np.zeros((mesh.n_nodes, 2), bool)
    vel = np.zeros((mesh.n_nodes, 2))
    top = x[:, 1] > 0.95 * r
    bot = x[:, 1] < -0.95 * r
    pres[top | bot, 1] = True
    vel[top, 1] = -speed
    vel[bot, 1] = speed
    model = Model.from_mesh(mesh, prescribed=pres, prescribed_velocity=vel)
    return model, mesh


def _best(fn, n: int, reps: int = 3) -> float:
    """Smallest mean time (s) of ``n`` calls of ``fn`` over ``reps`` repetitions."""
    best = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def profile_parts(solver, st, n: int = 50) -> dict:
    """Time (s per step) of the bulk, cohesive and nodal-update kernels on ``st``.

    ``update``: the kick-drift pass of every node
    (:func:`~sandrepro.solver.integrator.kick_drift_nodes`, or
    :func:`~sandrepro.elements.triangle.kick_drift_levels` with subcycling); ``bulk``: the
    rest of :func:`~sandrepro.solver.integrator.update_and_bulk_forces` (the triangle
    loop); ``cohesive``: all cohesive elements. The increment is zero, so nothing moves. Works
    on copies: ``st`` is not changed.
    """
    b = solver.bulk
    x, v = st.x.copy(), st.v.copy()
    f = np.zeros_like(st.f)
    vs = st.visc_state.copy()
    acc = st.acc.copy()
    arrays = st.arrays()._replace(x=x, v=v, f=f, visc_state=vs, history=st.history.copy(),
                                  damage=st.damage.copy(), deleted=st.deleted.copy(),
                                  dissipated=st.dissipated.copy())
    b_now = b._replace(serial=numba.get_num_threads() == 1)  # as integrator.advance sets it

    def bulk_and_update():
        update_and_bulk_forces(b_now, arrays, acc, 0.0)

    def update():
        if b.node_level.shape[0]:
            bk.kick_drift_levels(x, v, f, b.inv_mass, 0.0, b.node_level, 0, b_now.serial)
        else:
            kick_drift_nodes(x, v, f, b.inv_mass, 0.0, b_now.serial)

    def cohesive():
        cohesive_by_colour(x, solver.coh, arrays, b_now.serial)

    for fn in (bulk_and_update, update, cohesive):
        fn()
    t = {name: _best(fn, n) for name, fn in (("both", bulk_and_update), ("update", update),
                                              ("cohesive", cohesive))}
    return {"bulk": max(0.0, t["both"] - t["update"]), "update": t["update"],
            "cohesive": t["cohesive"]}


def run_benchmark(steps: int = DEFAULT_STEPS, threads: list[int] | None = None) -> dict:
    """Run the solver benchmark; returns a JSON-ready dict."""
    threads = threads or [1, 2]
    t0 = time.perf_counter()
    model, mesh = build_problem()
    t_mesh = time.perf_counter() - t0
    solver = Solver(model)
    solver.dt = 0.5 * solver.dt_stable
    solver.threads = None  # large model: advance() uses the numba setting made below
    n_el = model.n_triangles + model.n_cohesive
    # warm-up: compiles (or loads from the cache) every kernel
    t0 = time.perf_counter()
    st = solver.initial_state()
    solver.advance(st, 2)
    profile_parts(solver, st, n=1)
    t_compile = time.perf_counter() - t0
    results = []
    available = numba.config.NUMBA_NUM_THREADS
    for nt in threads:
        if nt > available:
            results.append({"threads": nt, "skipped": f"only {available} threads available"})
            continue
        numba.set_num_threads(nt)
        st = solver.initial_state()
        t0 = time.perf_counter()
        solver.advance(st, steps)
        wall = time.perf_counter() - t0
        parts = profile_parts(solver, st)
        per_step = wall / steps
        e = solver.energies(st)
        results.append({
            "threads": nt,
            "steps": steps,
            "wall_s": wall,
            "steps_per_s": steps / wall,
            "element_updates_per_s": n_el * steps / wall,
            "ms_per_step": 1e3 * per_step,
            "profile_ms_per_step": {
                "bulk": 1e3 * parts["bulk"],
                "cohesive": 1e3 * parts["cohesive"],
                "nodal_update": 1e3 * parts["update"],
                "rest": 1e3 * (per_step - parts["bulk"] - parts["cohesive"] - parts["update"]),
            },
            "bulk_triangles_per_s": model.n_triangles / parts["bulk"],
            "cohesive_elements_per_s": model.n_cohesive / parts["cohesive"],
            "deleted_cohesive": int(st.acc[ACC_N_DELETED]),
            "energy_balance_error": e["balance_error"],
        })
    return {
        "problem": "10 mm cohesive disc, 0.1 mm mesh, |y| > 0.95 R at 1 m/s",
        "n_nodes": model.n_nodes,
        "n_triangles": model.n_triangles,
        "n_cohesive": model.n_cohesive,
        "dt_s": solver.dt,
        "dt_stable_s": solver.dt_stable,
        "mesh_s": t_mesh,
        "warmup_s": t_compile,
        "numba_threading_layer": numba.threading_layer(),
        "peak_rss_mib": _peak_rss_mib(),
        "results": results,
    }


# ----------------------------------------------------------------------------
# sandrepro bench case
# ----------------------------------------------------------------------------

DEFAULT_CASE = "size_0.71mm_traction"
#: mm of wheel travel after the preload (crushing of the 0.71 mm particle at 35 mm ends
#: by about 8 mm).
DEFAULT_TRAVEL = 10.0
#: mm, particle centre ahead of the wheel's initial contact point (paper: 55).
DEFAULT_START = 35.0
#: mm of travel per timed chunk (the run's output interval).
CHUNK_TRAVEL = 0.25
#: contact calls per timing sample, and samples (the best one is kept).
CONTACT_CALLS = 20
CONTACT_REPS = 3


def _peak_rss_mib() -> float:
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 1024.0 if sys.platform != "darwin" else rss / 2**20


def case_config(config: dict, start: float = DEFAULT_START,
                travel: float = DEFAULT_TRAVEL) -> dict:
    """The config of the benchmark stretch (validated copy).

    The particles are placed ``start`` mm ahead and the rail's fine stretch is shifted
    by the same distance (same length, so the same element count as the paper case);
    ``wheel.travel = travel`` (mm).
    """
    from sandrepro.config import validate

    cfg = copy.deepcopy(config)
    shift = float(start) - float(cfg["particles"]["start"])
    cfg["particles"]["start"] = float(start)
    cfg["rail"]["fine_x_min"] = float(cfg["rail"]["fine_x_min"]) + shift
    cfg["rail"]["fine_x_max"] = float(cfg["rail"]["fine_x_max"]) + shift
    cfg["wheel"]["travel"] = float(travel)
    return validate(cfg)


@numba.njit(cache=True)
def _contact_calls(n, rebuild, dt, st, acc, ws, wp, cd, mass):
    """Call the step's contact routine ``n`` times (rebuilding the pairs if ``rebuild``)."""
    for _ in range(n):
        ws[wheel_contact.W_P_REBUILD] = 1.0 if rebuild else 0.0
        wheel_contact.contact_step(dt, st, acc, ws, wp, cd, mass)


def _copies(setup, st, ws):
    """Copies of everything the contact call changes: state arrays, acc, ws, contact data."""
    cd = setup.cd._replace(**{k: v.copy() for k, v in setup.cd._asdict().items()
                              if isinstance(v, np.ndarray)})
    arrays = st.arrays()
    arrays = arrays._replace(**{k: v.copy() for k, v in arrays._asdict().items()})
    acc = st.acc.copy()
    # past the preload, so that the timed call does not include the preload damping
    acc[ACC_TIME] = max(acc[ACC_TIME], setup.wp.preload_time + setup.solver.dt)
    return arrays, acc, ws.copy(), cd


def time_contact(setup, st, ws, calls: int = CONTACT_CALLS,
                 reps: int = CONTACT_REPS) -> tuple[float, float]:
    """Seconds per contact call at the current state, and the extra of a pair rebuild.

    Works on copies (``st``, ``ws`` and ``setup.cd`` are not changed); the positions stay
    put, so the plain calls do not rebuild. Best of ``reps`` samples of ``calls`` calls.
    """
    sv = setup.solver
    per = {}
    for rebuild in (False, True):
        best = np.inf
        for _ in range(reps):
            arrays, acc, ws_c, cd = _copies(setup, st, ws)
            n = calls if not rebuild else max(1, calls // 4)
            t0 = time.perf_counter()
            _contact_calls(n, rebuild, sv.dt, arrays, acc, ws_c, setup.wp, cd, sv.bulk.mass)
            best = min(best, (time.perf_counter() - t0) / n)
        per[rebuild] = best
    return per[False], max(0.0, per[True] - per[False])


def run_case_benchmark(case: str = DEFAULT_CASE, travel: float = DEFAULT_TRAVEL,
                       config: dict | None = None, start: float = DEFAULT_START,
                       threads: int | None = None) -> dict:
    """Run the case benchmark (preload and ``travel`` mm); returns a JSON-ready dict.

    Parameters
    ----------
    case : configured case name.
    travel : mm of wheel travel after the preload.
    config : validated config (default: the paper's); its ``wheel.travel`` is the full
        case's travel for the projection.
    start : mm, where the particle is placed for the stretch (:func:`case_config`).
    threads : numba threads (default: the current setting, as ``sandrepro run``).
    """
    from sandrepro.config import default_config_path, load

    if config is None:
        config = load(default_config_path())
    if threads:
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    t0 = time.perf_counter()
    setup = wr.build(case_config(config, start, travel), case)
    t_build = time.perf_counter() - t0
    t_warm = _warm_up(setup)
    sv = setup.solver
    st = sv.initial_state()
    ws = wr.initial_wheel_state(setup)
    t0 = time.perf_counter()
    pre = wr.settle_preload(setup, st, ws)
    t_pre = time.perf_counter() - t0
    n_pre = st.step
    t_c, t_b = time_contact(setup, st, ws)
    contact_pre = n_pre * t_c + float(ws[wheel_contact.W_REBUILDS]) * t_b
    chunks, t_roll, contact_roll = _roll_in_chunks(setup, st, ws, travel)
    out = {
        "problem": (f"{case}: particle at {start:g} mm, rail fine stretch moved with it, "
                    f"preload then {travel:g} mm of travel"),
        "case": case,
        "start_mm": float(start),
        "travel_mm": float(travel),
        "build_s": t_build,
        "warmup_s": t_warm,
        "preload_steps": int(n_pre),
        "preload_wall_s": t_pre,
        "preload_settled": bool(pre["settled"]),
    }
    out.update(_case_rates(setup, st, n_pre, t_pre, t_roll, contact_pre, contact_roll,
                           float(config["wheel"]["travel"])))
    out["first_deletion_travel_mm"] = next(
        (c["travel_mm"] for c in chunks if c["deleted_cohesive"] > 0), None)
    out["chunks"] = chunks
    return out


def _warm_up(setup) -> float:
    """Compile (or load from the cache) the step loop and the contact timer, on copies (s)."""
    t0 = time.perf_counter()
    warm = copy.copy(setup)
    st_w = setup.solver.initial_state()
    ws_w = wr.initial_wheel_state(warm)
    warm.cd = _copies(setup, st_w, ws_w)[3]
    wr.advance(warm, st_w, ws_w, 2, travel_end=np.inf)
    time_contact(warm, st_w, ws_w, calls=1, reps=1)
    return time.perf_counter() - t0


def _roll_in_chunks(setup, st, ws, travel: float) -> tuple[list[dict], float, float]:
    """Roll to ``travel`` in chunks of :data:`CHUNK_TRAVEL` mm, each timed with its contact share.

    Returns the chunk rows, the rolling wall time (s) and its contact time (s).
    """
    sv = setup.solver
    per_chunk = max(1, int(round(CHUNK_TRAVEL / (setup.wp.speed * sv.dt))))
    chunks = []
    t_roll = 0.0
    contact_roll = 0.0
    done = False
    while not done:
        s0, n0 = float(ws[wheel_contact.W_S]), st.step
        r0 = float(ws[wheel_contact.W_REBUILDS])
        t0 = time.perf_counter()
        _, done = wr.advance(setup, st, ws, per_chunk, travel_end=travel)
        wall = time.perf_counter() - t0
        if not (np.isfinite(st.x).all() and np.isfinite(ws).all()):
            raise FloatingPointError(f"non-finite state at step {st.step}, travel "
                                     f"{ws[wheel_contact.W_S]:.3f} mm")
        steps = st.step - n0
        t_c, t_b = time_contact(setup, st, ws)
        contact = steps * t_c + (float(ws[wheel_contact.W_REBUILDS]) - r0) * t_b
        t_roll += wall
        contact_roll += contact
        chunks.append({
            "travel_mm": round(float(ws[wheel_contact.W_S]), 4),
            "steps": int(steps),
            "steps_per_s": steps / wall,
            "contact_share": min(1.0, contact / wall),
            "contact_us_per_call": 1e6 * t_c,
            "rebuilds": int(float(ws[wheel_contact.W_REBUILDS]) - r0),
            "deleted_cohesive": int(st.deleted.sum()),
        })
        if s0 >= float(ws[wheel_contact.W_S]) and steps == 0:
            break
    return chunks, t_roll, contact_roll


def _case_rates(setup, st, n_pre: int, t_pre: float, t_roll: float, contact_pre: float,
                contact_roll: float, full_travel: float) -> dict:
    """Sizes, rates, contact shares, the ceiling and the projection to the full travel (mm)."""
    sv = setup.solver
    n_el = sv.model.n_triangles + sv.model.n_cohesive
    ceiling = bare_kernel_rate(sv)
    n_roll = st.step - n_pre
    roll_rate = n_roll / t_roll
    total_wall = t_pre + t_roll
    roll_full = int(math.ceil((full_travel / setup.wp.speed + 0.5 * setup.wp.accel_time)
                              / sv.dt))
    n_coh = setup.particle_cohesive
    return {
        "n_nodes": sv.model.n_nodes,
        "n_triangles": sv.model.n_triangles,
        "n_rail_triangles": setup.n_rail_triangles,
        "n_cohesive": sv.model.n_cohesive,
        "dt_s": sv.dt,
        "threads": numba.get_num_threads(),
        "numba_threading_layer": numba.threading_layer(),
        "rolling_steps": int(n_roll),
        "rolling_wall_s": t_roll,
        "steps": int(st.step),
        "wall_s": total_wall,
        "steps_per_s": st.step / total_wall,
        "rolling_steps_per_s": roll_rate,
        "element_updates_per_s": n_el * st.step / total_wall,
        "subcycling_levels": int(setup.config["simulation"]["subcycling_levels"]),
        "element_update_fraction": sv.element_update_fraction,
        "element_evaluations_per_s": (sv.element_update_fraction * sv.model.n_triangles
                                      + sv.model.n_cohesive) * st.step / total_wall,
        "ceiling_element_updates_per_s": ceiling,
        "share_of_ceiling": n_el * st.step / total_wall / ceiling,
        "contact_share": (contact_pre + contact_roll) / total_wall,
        "contact_share_preload": contact_pre / t_pre,
        "contact_share_rolling": contact_roll / t_roll,
        "deleted_cohesive": int(st.deleted.sum()),
        "fraction_deleted": float(st.deleted.sum()) / n_coh if n_coh else 0.0,
        "peak_rss_mib": _peak_rss_mib(),
        "full_travel_mm": full_travel,
        "projected_full_steps": int(n_pre + roll_full),
        "projected_full_wall_s": t_pre + roll_full / roll_rate,
    }


def _print_case(out: dict) -> None:
    first = out["first_deletion_travel_mm"]
    first = f" (the first by {first:g} mm of travel)" if first is not None else ""
    print(f"{out['problem']}: {out['n_triangles']} CPE3 ({out['n_rail_triangles']} rail) + "
          f"{out['n_cohesive']} cohesive, {out['n_nodes']} nodes, dt = {out['dt_s']:.3g} s, "
          f"{out['threads']} thread(s)")
    print(f"build {out['build_s']:.2f} s, warm-up (compile/cache load) {out['warmup_s']:.2f} s")
    print(f"  preload: {out['preload_steps']} steps in {out['preload_wall_s']:.2f} s; "
          f"rolling: {out['rolling_steps']} steps in {out['rolling_wall_s']:.2f} s "
          f"({out['rolling_steps_per_s']:.0f} steps/s); {out['deleted_cohesive']} of "
          f"{out['n_cohesive']} cohesive deleted{first}")
    sub = ""
    if out["subcycling_levels"]:
        sub = (f" (subcycling up to level {out['subcycling_levels']}: "
               f"{100 * out['element_update_fraction']:.0f} % of the triangles evaluated per "
               f"step, {out['element_evaluations_per_s'] / 1e6:.1f} M evaluations/s)")
    print(f"  {out['steps_per_s']:.0f} steps/s, "
          f"{out['element_updates_per_s'] / 1e6:.1f} M element-updates/s{sub}, contact "
          f"{100 * out['contact_share']:.1f} % of the wall time (preload "
          f"{100 * out['contact_share_preload']:.1f} %, rolling "
          f"{100 * out['contact_share_rolling']:.1f} %)")
    print(f"  ceiling (a bare linear triangle kernel with scatter and update on this mesh, "
          f"timed now): {out['ceiling_element_updates_per_s'] / 1e6:.1f} M/s; this case "
          f"{100 * out['share_of_ceiling']:.0f} % of it")
    print(f"  full case ({out['full_travel_mm']:g} mm): {out['projected_full_steps']} steps, "
          f"projected {out['projected_full_wall_s']:.0f} s wall")
    print(f"peak memory (maxrss) {out['peak_rss_mib']:.0f} MiB")


def main(which: str, as_json: bool = False, steps: int | None = None,
         threads: list[int] | None = None, case: str | None = None,
         travel: float | None = None, config: dict | None = None) -> int:
    """CLI entry of ``sandrepro bench``: ``solver`` or ``case``."""
    if which == "case":
        out = run_case_benchmark(case or DEFAULT_CASE,
                                 DEFAULT_TRAVEL if travel is None else travel, config,
                                 threads=threads[0] if threads else None)
        if as_json:
            print(json.dumps(out, indent=2))
        else:
            _print_case(out)
        return 0
    if which != "solver":
        raise ValueError(f"unknown benchmark {which!r}; known: solver, case")
    out = run_benchmark(steps or DEFAULT_STEPS, threads)
    if as_json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{out['problem']}: {out['n_triangles']} CPE3 + {out['n_cohesive']} cohesive, "
          f"{out['n_nodes']} nodes, dt = {out['dt_s']:.3g} s (half the stable "
          f"{out['dt_stable_s']:.3g} s)")
    print(f"mesh {out['mesh_s']:.2f} s, warm-up (compile/cache load) {out['warmup_s']:.2f} s, "
          f"threading layer {out['numba_threading_layer']}")
    for r in out["results"]:
        if "skipped" in r:
            print(f"  threads {r['threads']}: skipped ({r['skipped']})")
            continue
        p = r["profile_ms_per_step"]
        print(f"  threads {r['threads']}: {r['steps_per_s']:.0f} steps/s, "
              f"{r['element_updates_per_s'] / 1e6:.1f} M element-updates/s "
              f"({r['ms_per_step']:.3f} ms/step: bulk {p['bulk']:.3f}, cohesive "
              f"{p['cohesive']:.3f}, nodal update {p['nodal_update']:.3f}, rest {p['rest']:.3f}); "
              f"{r['deleted_cohesive']} cohesive deleted, energy balance error "
              f"{r['energy_balance_error']:.2e}")
    print(f"peak memory (maxrss) {out['peak_rss_mib']:.0f} MiB")
    return 0
