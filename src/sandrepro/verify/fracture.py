r"""Verification case ``brazilian-disc``: a cohesive disc split between two rigid platens.

A disc of diameter ``D`` (2 mm, meshed at 0.1 mm with a cohesive element on every
interior edge, paper quartz and cohesive law) is squeezed between two rigid flat
platens ``y = +-(R - closure / 2)`` (frictionless penalty, ``penalty`` N/mm per node)
that approach each other at ``2 speed`` (smooth-step ramp), slowly enough for the
disc to be in quasi-static equilibrium: the loading time to the peak is hundreds of
P-wave transit times ``D / c_d``. Bulk viscosity is on (Abaqus defaults).

Reference: the Brazilian (splitting) formula for a disc under diametral line loads,
``sigma_t = 2 P / (pi D t)`` at the centre, so the disc splits at

    P_ref = N_max pi D t / 2       (N; 78.5 N for D = 2 mm, t = 1 mm, N_max = 25 MPa)

Checks: the peak platen load against ``P_ref`` and the load drop (the disc
splits). Reported, not checked: the crack path, read when the load first falls
below half the peak (later the released energy, mostly stored in the soft cohesive
layer, fragments the disc): ``fraction_deleted_near_diameter`` (deleted elements
within ``0.15 D`` of the loaded diameter ``x = 0``) and the same for the central band
``|y| < D/4``. Finding: the first elements to fail lie at the edges of the caps,
where compression and shear meet (the wedge of flat-platen tests); a band of
partial damage (D about 0.3-0.5) runs along the loaded diameter, but the final
rupture is not a clean diametral split.

Why ``S_max = 75`` MPa (3 N_max) by default, not the paper's 12 MPa: the quadratic
initiation criterion ignores compression, and at the disc centre the Brazilian stress
state (``sigma_xx = sigma_t``, ``sigma_yy = -3 sigma_t``) puts a shear traction
``2 sigma_t`` on interfaces at 45 degrees. With ``S_max < 2 N_max`` those fail in
shear first, at ``P = S_max pi D t / 4`` (18.8 N for the paper's values, against
78.5 N for splitting), so the paper's material does not split in tension and the
formula does not apply. ``S_max = 75`` makes tension govern at the centre (the
smallest failure load over all interface angles is then the mode-I one); under the
platens shear still exceeds ``S_max`` within ``P / (pi S_max t)`` = 0.33 mm of
the contact, hence the strengthened caps. With the paper's ``S_max = 12`` the case
reports a peak near 26 N (first damage at about 19 N), i.e. shear crushing.

Tolerance on the peak load: 30 %. Defensible sources of difference, all of order
10-20 %: the mesh (20 elements across the diameter; a crack made of element edges
zig-zags at up to 30 degrees from the splitting plane, which needs a higher load
to open in mode I); the load spread under the platens and the strong caps (the
Hondros solution for a load spread over an arc lowers the central tension); the
cohesive layer's compliance (it dominates the disc's stiffness: k_n h = 6300 MPa
against E = 63000 MPa) and mixed-mode damage that grows before the peak; the
remaining dynamics. The peak depends on the loading rate (see docs/solver.md):
the high-frequency motion of the triangles on the cohesive springs is not damped
by bulk viscosity and ratchets the damage history, so slower loading gives lower
peaks (about -11 % at 100 mm/s, -30 % at 50 mm/s, -54 % at 25 mm/s per platen).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sandrepro.geometry.cohesive_insertion import CohesiveMesh, insert_cohesive
from sandrepro.geometry.particles import mesh_ellipse
from sandrepro.materials.traction_separation import params_array
from sandrepro.solver.history import History
from sandrepro.solver.model import Model, RigidPlane
from sandrepro.solver.solver import Solver
from sandrepro.solver.state import ACC_N_DELETED
from sandrepro.verify import check, register, result


def disc_model(mesh: CohesiveMesh, radius: float, E: float, nu: float, rho: float,
               law: dict, in_cap: np.ndarray, cap_strength: float, speed: float,
               penalty: float, ramp_time: float, thickness: float) -> Model:
    """Solver model of the disc between the two platens.

    ``law`` holds the cohesive parameters (``k_n ... eta``, see :func:`brazilian_disc`);
    the elements flagged ``in_cap`` get row 1 of the parameters, with strengths and
    fracture energies times ``cap_strength``. The platens start on the top and bottom
    nodes and move towards each other at ``speed`` (mm/s) each, penalty ``penalty``
    (N/mm per node) on the boundary nodes with ``|y| > radius / 2`` (mm).
    """
    f = cap_strength
    cap_law = {**law, "N_max": f * law["N_max"], "S_max": f * law["S_max"],
               "G_n": f * law["G_n"], "G_s": f * law["G_s"]}
    params = np.stack([params_array(thickness=thickness, **law),
                       params_array(thickness=thickness, **cap_law)])
    nodes = mesh.nodes
    r = radius
    # candidate nodes: the outer boundary near the poles (|y| > 0.5 R)
    be = np.unique(mesh.boundary_edges)
    top = be[nodes[be, 1] > 0.5 * r]
    bot = be[nodes[be, 1] < -0.5 * r]
    planes = [
        RigidPlane(np.array([0.0, nodes[:, 1].max()]), np.array([0.0, -1.0]), top, penalty,
                   np.array([0.0, -speed])),
        RigidPlane(np.array([0.0, nodes[:, 1].min()]), np.array([0.0, 1.0]), bot, penalty,
                   np.array([0.0, speed])),
    ]
    return Model.from_mesh(mesh, E, nu, rho, cohesive_params=params,
                           cohesive_set=in_cap.astype(np.int64), planes=planes,
                           ramp_time=ramp_time, thickness=thickness)


@dataclass
class PlatenLoading:
    """Samples of the platen load and what was read at the peak and at the load drop.

    ``loads`` (N), ``closures`` (mm) and ``times`` (s) are sampled every
    ``output_every`` steps; ``peak`` (N) and ``closure_peak`` (mm) at the largest load,
    ``kinetic_over_work`` (-) there; ``deleted_at_drop`` (bool per cohesive element, model
    order of the mesh) and ``balance_at_drop`` (-) when the load first fell below half
    the peak (None and NaN if it never did).
    """

    loads: list[float] = field(default_factory=list)
    closures: list[float] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    peak: float = 0.0
    closure_peak: float = 0.0
    kinetic_over_work: float = 0.0
    deleted_at_drop: np.ndarray | None = None
    balance_at_drop: float = float("nan")


def load_until_split(solver: Solver, st, output_every: int, max_closure: float) -> PlatenLoading:
    """Close the platens by ``max_closure`` (mm), or by 1.2 times the closure at the peak
    once the disc has split (load below 0.2 of the peak with elements deleted)."""
    rec = PlatenLoading()
    hist = History()
    while True:
        solver.run(st, output_every, output_every, history=hist)
        load = 0.5 * (-st.plane_force[0, 1] + st.plane_force[1, 1])
        closure = st.plane_disp[1, 1] - st.plane_disp[0, 1]
        rec.loads.append(load)
        rec.closures.append(closure)
        rec.times.append(st.time)
        if load > rec.peak:
            rec.peak, rec.closure_peak = load, closure
            e = solver.energies(st)
            rec.kinetic_over_work = e["kinetic"] / max(e["external_work"], 1e-300)
        if closure >= max_closure:
            return rec
        # crack path read when the load first falls below half the peak
        if rec.deleted_at_drop is None and rec.peak > 0 and load < 0.5 * rec.peak:
            rec.deleted_at_drop = solver.cohesive_in_model_order(st.deleted)
            rec.balance_at_drop = solver.energies(st)["balance_error"]
        # after the split: keep closing by another 20 % so the crack runs through
        if rec.peak > 0 and load < 0.2 * rec.peak and st.acc[ACC_N_DELETED] > 0:
            max_closure = min(max_closure, 1.2 * rec.closure_peak)


def crack_path(deleted: np.ndarray, mid: np.ndarray, diameter: float) -> dict:
    """Where the deleted elements lie: near the loaded diameter ``x = 0``, and centrally.

    ``deleted`` flags the cohesive elements, ``mid`` (n, 2) mm their reference midpoints.
    Returns the number deleted, the fraction of them within ``0.15 D`` of ``x = 0``, the
    number deleted in the central band ``|y| < D / 4`` and the same fraction for those.
    """
    n_del = int(deleted.sum())
    near = float(np.mean(np.abs(mid[deleted, 0]) < 0.15 * diameter)) if n_del else 0.0
    central = deleted & (np.abs(mid[:, 1]) < 0.25 * diameter)
    near_central = (float(np.mean(np.abs(mid[central, 0]) < 0.15 * diameter))
                    if central.any() else 0.0)
    return {"n_deleted_at_drop": n_del, "n_deleted_central": int(central.sum()),
            "fraction_deleted_near_diameter": near,
            "fraction_central_near_diameter": near_central}


@register("brazilian-disc")
def brazilian_disc(E: float = 63000.0, nu: float = 0.22, rho: float = 2.5e-9,
                   diameter: float = 2.0, size: float = 0.1, k_n: float = 63000.0,
                   k_s: float = 31500.0, N_max: float = 25.0, S_max: float = 75.0,
                   G_n: float = 0.1, G_s: float = 0.2, eta: float = 2.0,
                   speed: float = 100.0, penalty: float | None = None,
                   cap_depth: float = 0.2, cap_strength: float = 10.0,
                   ramp_time: float = 2e-5, max_closure: float | None = None,
                   tolerance: float = 0.3, output_every: int = 50) -> dict:
    """Brazilian splitting test of a cohesive disc (see module docstring).

    Parameters
    ----------
    E, nu, rho : bulk quartz, MPa, -, t/mm^3.
    diameter, size : disc diameter and element size, mm.
    k_n ... eta : cohesive law, paper Table 2 values except ``S_max`` (see below).
    speed : speed of each platen, mm/s (they approach at twice this).
    penalty : platen penalty per node, N/mm; default ``0.5 E t``.
    cap_depth : depth of the polar caps (fraction of ``D``) whose cohesive elements
        get ``cap_strength`` times the strengths and fracture energies (same
        stiffness, so the caps are not stiffer than the rest): under the near-point
        contact of a flat platen the shear stress ``P / (pi r t)`` exceeds the shear
        strength within ``r = P / (pi S t)`` of the contact, which would crush the
        disc there before it splits. 0 switches the caps off.
    cap_strength : strength and energy factor of the cap elements.
    ramp_time : smooth-step rise of the platen speed, s.
    max_closure : stop when the platens have closed by this much, mm; default
        ``0.05 D``.
    tolerance : relative tolerance on the peak load.
    output_every : steps between load samples.
    """
    t = 1.0
    mesh = insert_cohesive(*mesh_ellipse(diameter, diameter, size))
    c_mid = 0.5 * (mesh.nodes[mesh.cohesive[:, 0]] + mesh.nodes[mesh.cohesive[:, 1]])
    in_cap = np.abs(c_mid[:, 1]) > diameter / 2.0 - cap_depth * diameter
    law = {"k_n": k_n, "k_s": k_s, "N_max": N_max, "S_max": S_max, "G_n": G_n, "G_s": G_s,
           "eta": eta}
    penalty = 0.5 * E * t if penalty is None else float(penalty)
    model = disc_model(mesh, diameter / 2.0, E, nu, rho, law, in_cap, cap_strength, speed,
                       penalty, ramp_time, t)
    solver = Solver(model)
    st = solver.initial_state()
    rec = load_until_split(solver, st, output_every,
                           0.05 * diameter if max_closure is None else float(max_closure))
    loads = np.array(rec.loads)
    k_peak = int(np.argmax(loads))
    peak = rec.peak
    p_ref = N_max * math.pi * diameter * t / 2.0
    deleted = (rec.deleted_at_drop if rec.deleted_at_drop is not None
               else solver.cohesive_in_model_order(st.deleted))
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    transit = diameter / math.sqrt((lam + 2 * mu) / rho)
    e = solver.energies(st)
    checks = [
        check("peak platen load (N) vs N_max pi D t / 2", peak, p_ref, tolerance),
        check("load after failure / peak load (< 0.5: the disc split)",
              float(loads[-1] / peak) if peak > 0 else 1.0, 0.0, 0.5, absolute=True),
    ]
    return result(
        "brazilian-disc", checks,
        peak_load=peak, reference_load=p_ref, closure_at_peak=float(rec.closures[k_peak]),
        time_to_peak=float(rec.times[k_peak]),
        transit_times_to_peak=float(rec.times[k_peak] / transit),
        **crack_path(deleted, c_mid, diameter),
        n_deleted_end=int(st.acc[ACC_N_DELETED]),
        energy_balance_error_at_drop=rec.balance_at_drop,
        kinetic_over_work_at_peak=float(rec.kinetic_over_work),
        n_cohesive=int(mesh.n_cohesive), n_cap=int(in_cap.sum()),
        n_triangles=int(mesh.n_triangles),
        steps=st.step, dt=solver.dt, energy_balance_error=e["balance_error"],
        fracture_energy=e["fracture"], load_history=loads.tolist(),
        closure_history=[float(c) for c in rec.closures],
    )
