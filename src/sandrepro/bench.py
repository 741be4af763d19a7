"""``sandrepro bench solver``: throughput of the explicit solver on a 10 mm cohesive disc.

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
"""

from __future__ import annotations

import json
import resource
import sys
import time

import numpy as np

DEFAULT_STEPS = 2000


def build_problem(diameter: float = 10.0, size: float = 0.1, speed: float = 1000.0):
    """Model of the benchmark disc; returns ``(model, mesh)``."""
    from .cohesive_insertion import insert_cohesive
    from .explicit import Model
    from .mesh import mesh_ellipse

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

    ``bulk``: the bulk forces of all triangles (:func:`internal_forces`);
    ``update``: the nodal update, i.e. the fused update-and-forces kernel of the
    owned triangles minus their bulk forces, plus the update of the other nodes;
    ``cohesive``: all cohesive elements. Works on copies: ``st`` is not changed.
    """
    from . import bulk_kernels as bk
    from .explicit import _cohesive, _kick_drift_nodes

    b = solver.bulk
    x, v = st.x.copy(), st.v.copy()
    f = np.zeros_like(st.f)
    vs = st.visc_state.copy()
    arrays = st.arrays()._replace(f=f, history=st.history.copy(), damage=st.damage.copy(),
                                  deleted=st.deleted.copy(), dissipated=st.dissipated.copy())
    owned_ptr = b.colour_ptr[:2].copy()

    def bulk():
        bk.internal_forces(x, v, b.triangles, b.grad, b.vol, b.material_id, b.lame, b.visc,
                           b.colour_ptr, f, vs, solver.dt)

    def bulk_owned():
        bk.internal_forces(x, v, b.triangles, b.grad, b.vol, b.material_id, b.lame, b.visc,
                           owned_ptr, f, vs, solver.dt)

    def fused():
        bk.owned_update_and_forces(x, v, f, b.inv_mass, 0.0, b.triangles, b.grad, b.vol,
                                   b.material_id, b.lame, b.visc, b.n_owned, vs)

    def other_nodes():
        _kick_drift_nodes(x, v, f, b.inv_mass, 0.0, b.other_nodes)

    def cohesive():
        _cohesive(x, solver.coh, arrays)

    for fn in (bulk, bulk_owned, fused, other_nodes, cohesive):
        fn()
    t = {name: _best(fn, n) for name, fn in (("bulk", bulk), ("bulk_owned", bulk_owned),
                                              ("fused", fused), ("other", other_nodes),
                                              ("cohesive", cohesive))}
    return {"bulk": t["bulk"], "cohesive": t["cohesive"],
            "update": max(0.0, t["fused"] - t["bulk_owned"]) + t["other"]}


def run_benchmark(steps: int = DEFAULT_STEPS, threads: list[int] | None = None) -> dict:
    """Run the solver benchmark; returns a JSON-ready dict."""
    import numba

    from .explicit import ACC_N_DELETED, Solver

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
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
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
        "peak_rss_mib": rss / 1024.0 if sys.platform != "darwin" else rss / 2**20,
        "results": results,
    }


def main(which: str, as_json: bool = False, steps: int | None = None,
         threads: list[int] | None = None) -> int:
    """CLI entry of ``sandrepro bench``; only ``solver`` exists."""
    if which != "solver":
        raise ValueError(f"unknown benchmark {which!r}; known: solver")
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
