r"""The paper's wheel-rail model: rigid wheel, deformable rail, cohesive particle, contact.

Units: mm, N, MPa, t, s; energy mJ. Plane strain, thickness 1 mm. The rail top is
y = 0, the wheel's initial contact point x = 0, the wheel moves towards +x.

Wheel (rigid analytic circle, radius R, reference point at its centre)
----------------------------------------------------------------------
* x prescribed: at rest through the preload, then ``x_c = v D(t - t_pre)`` with the
  smooth-step integral ``D`` (speed ramp over ``accel_time``);
* rotation prescribed: traction ``theta = -slip_factor * s / R`` with
  ``slip_factor = slip_rotation R / slip_reference_travel`` (1.1 for the paper's
  0.242 rad over 110 mm: the rim turns 10 % faster than rolling; a shorter run keeps
  the ratio); braking ``theta = 0``;
* y free: ``m_w a_y = F_y(contact) - N(t)`` with the load ``N`` ramped on (smooth
  step over ``load_ramp_time``) during the preload.

Preload
-------
Before the wheel moves, the load is brought on and the wheel-rail pair settles under
mass-proportional damping ``f -= alpha m v`` (dynamic relaxation, ``preload_damping``
= alpha, 1/s) applied to every node and to the wheel, for ``preload_time`` s. The
damping is off once the wheel rolls. The particle sits 55 mm ahead, out of reach.

Contact (:mod:`sandrepro.contact`)
----------------------------------
* wheel - rail top nodes: frictionless penalty; wheel - particle nodes: Coulomb mu;
* node-to-segment (two-pass) between particle and rail and among fragments, with the
  faces of deleted cohesive elements switched on as they appear;
* wheel contact: nodal penalty ``k_i = factor E_c / h * l_i`` with ``E_c`` the
  softer modulus (quartz), ``h`` the particle element size and ``l_i`` the node's
  tributary length of active surface segments, so a pressure ``p`` penetrates
  ``h p / (factor E_c)``; stick stiffness ``kt = k``;
* node-to-segment contact (fragments, rail): ``k_i = f_s k_n l_i`` with the cohesive
  normal stiffness ``k_n`` (N/mm^3, ``f_s = segment_penalty_factor``, default 1). A
  cohesive element deleted under compression leaves its faces overlapping by
  ``t_n / k_n``; with the same pressure penalty the contact takes over that load
  unchanged. A stiffer penalty releases ``(k_c / k_n - 1) t_n^2 / (2 k_n)`` per unit
  area at each deletion and throws the light fragments about (seen: 1e5 mm/s at
  ``k_c = 20 k_n``). The price is penetrations up to ``p / k_n`` (0.016 mm at 1 GPa).

Results
-------
``F_x, F_y, M_z``: the contact force and moment on the wheel (what the reference
point's reaction carries). ``mu = s_op F_x / N`` with ``s_op = +1`` in traction (the
force drives the wheel on) and ``-1`` in braking (it holds the wheel back).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time as _time
from collections import namedtuple
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from . import contact as ct
from . import explicit as ex
from .case_meshes import case_particle_mesh, rail_mesh
from .cohesive_law import params_array
from .config import Case, get_case
from .run_output import HISTORY_UNITS

# Wheel state ``ws`` (float64 array) layout.
W_X, W_Y, W_VY, W_THETA, W_FX, W_FY, W_MZ, W_S, W_OMEGA, W_VX = range(10)
W_WORK, W_DAMP, W_FRICTION, W_MAXPEN, W_NCONTACT, W_REBUILDS, W_E_PEN, W_E_STICK = range(10, 18)
W_P_DX, W_P_DTH, W_P_DY, W_P_FX0, W_P_MZ0, W_P_L0, W_P_L1, W_P_REBUILD = range(18, 26)
W_PENDING = 26
W_PEN_WHEEL, W_PEN_RAIL, W_PEN_FRAGMENT, W_OVERLAP_RAIL, W_OVERLAP_FRAGMENT = range(27, 32)
W_SIZE = 32

#: Cohesive-law keys of the config, in the kernel's order.
COHESIVE_KEYS = ("k_n", "k_s", "N_max", "S_max", "G_n", "G_s", "eta")

#: Energies below this (mJ) count as nothing loaded yet (no balance error).
ENERGY_FLOOR = 1e-9

#: How many times the preload may be extended by its base time to settle.
MAX_PRELOAD_EXTENSIONS = 5

#: Contacts a node may carry at once (wheel and two segments) in the stable-increment
#: estimate of the contact springs.
CONTACT_MULTIPLICITY = 3.0
#: The same for rail top nodes, masters of every fragment node copy piled on their two
#: segments. With 8 the braking runs' energy balance drifted off (the pile's springs
#: outran the increment; halving dt cured it); 64 keeps the increment and adds about 8 % to
#: the model mass, all in the rail's top row (measurements: docs/wheel_rail.md).
RAIL_CONTACT_MULTIPLICITY = 64.0

WheelParams = namedtuple(
    "WheelParams",
    "radius mass load load_ramp_time preload_time accel_time speed slip_factor damping",
)
ContactData = namedtuple(
    "ContactData",
    "wheel_nodes coef_node k_node kt_node coef_seg k_seg kt_seg k_scale mu_node l_trib slip_wheel "
    "slip_seg "
    "seg_nodes seg_active seg_excl seg_class seg_cohesive node_class contact_on mu_matrix "
    "node_group glue coh_alive capture ext_tol skin cell_size "
    "node_mark cell_start cell_fill cell_items seg_list seg_geom node_normal slave_nodes "
    "pair_ptr pair_seg x_ref meta fmeta pen_off k_class kt_used contact_damping",
)


# ----------------------------------------------------------------------------
# Numba step
# ----------------------------------------------------------------------------


@numba.njit(cache=True)
def wheel_kinematics(t, wp):
    """Travel s (mm), speed v_x (mm/s), rotation (rad), angular speed (rad/s) at time t (s)."""
    if t <= wp.preload_time:
        return 0.0, 0.0, 0.0, 0.0
    amp, _, d = ex.smooth_step(t - wp.preload_time, wp.accel_time)
    s = wp.speed * d
    vx = wp.speed * amp
    return s, vx, -wp.slip_factor * s / wp.radius, -wp.slip_factor * vx / wp.radius


@numba.njit(cache=True)
def refresh_surfaces(x, coh_conn, deleted, cd, k_n=0.0, thickness=1.0):
    """After deletions: activate the exposed faces, regroup glued nodes, update penalties.

    The node copies of a cohesive element deleted now (``deleted`` but still alive
    in ``cd.coh_alive``) get a soft node-to-segment penalty: each of the two passes
    carries ``k_n w / 2`` (``w`` = half the element's length times the thickness),
    so that the two passes together take over exactly the compression the element
    carried at its node pair (``k_n w``). ``cd.k_scale`` holds that reduction
    (``<= 1``); the contact kernel restores it to 1 as soon as the node is out of
    contact, where a change of stiffness does no work. ``k_n <= 0`` takes
    ``cd.coef_seg`` for ``k_n``.
    """
    n = cd.k_seg.shape[0]
    # absolute soft stiffness held so far (kt_seg as scratch)
    for i in range(n):
        cd.kt_seg[i] = cd.k_seg[i] * cd.k_scale[i] if cd.k_scale[i] < 1.0 else 0.0
    for e in range(coh_conn.shape[0]):
        if deleted[e] and cd.coh_alive[e]:
            i1 = coh_conn[e, 0]
            i2 = coh_conn[e, 1]
            i3 = coh_conn[e, 2]
            i4 = coh_conn[e, 3]
            tx = 0.5 * (x[i2, 0] + x[i3, 0] - x[i1, 0] - x[i4, 0])
            ty = 0.5 * (x[i2, 1] + x[i3, 1] - x[i1, 1] - x[i4, 1])
            w = 0.5 * math.sqrt(tx * tx + ty * ty) * thickness
            for i in (i1, i2, i3, i4):
                kn = k_n if k_n > 0.0 else cd.coef_seg[i]
                cd.kt_seg[i] += 0.5 * kn * w
                cd.k_scale[i] = -1.0
                # the faces carry the element's compression at once (no pick-up offset)
                cd.pen_off[i, 0] = 0.0
                cd.pen_off[i, 1] = -2.0
    for e in range(coh_conn.shape[0]):
        cd.coh_alive[e] = not deleted[e]
    ct.update_segment_active(cd.seg_cohesive, cd.coh_alive, cd.seg_active)
    ct.glue_groups(coh_conn, cd.coh_alive, cd.node_group)
    ct.glue_partners(coh_conn, cd.coh_alive, cd.glue)
    ct.tributary_lengths(x, cd.seg_nodes, cd.seg_active, cd.l_trib)
    for i in range(n):
        # wheel contact: a fixed stiffness per node (coef_node, N/mm), so a node copy
        # with no free face yet still resists the wheel and is never found deep inside
        cd.k_node[i] = cd.coef_node[i]
        cd.kt_node[i] = cd.coef_node[i]
        cd.k_seg[i] = cd.coef_seg[i] * cd.l_trib[i]
        if cd.k_scale[i] < 1.0:
            soft = cd.kt_seg[i]
            cd.k_scale[i] = min(1.0, soft / cd.k_seg[i]) if cd.k_seg[i] > 0.0 else 1.0
        cd.kt_seg[i] = cd.k_seg[i]


@numba.njit(cache=True)
def hand_over_compression(x, coh_conn, deleted, coh_alive, dissipated, k_n, thickness):
    """Book the compression energy of elements deleted now as handed over, not dissipated.

    The cohesive kernel adds an element's recoverable energy to its dissipation when
    it deletes it; the compressive part ``k_n <-d_n>^2 w / 2`` at each node pair is
    taken over by the contact penalty of the faces (:func:`refresh_surfaces`), which
    stores it again, so it is taken back out of ``dissipated`` here. Returns the
    energy handed over (mJ).
    """
    total = 0.0
    for e in range(coh_conn.shape[0]):
        if not (deleted[e] and coh_alive[e]):
            continue
        i1 = coh_conn[e, 0]
        i2 = coh_conn[e, 1]
        i3 = coh_conn[e, 2]
        i4 = coh_conn[e, 3]
        tx = 0.5 * (x[i2, 0] + x[i3, 0] - x[i1, 0] - x[i4, 0])
        ty = 0.5 * (x[i2, 1] + x[i3, 1] - x[i1, 1] - x[i4, 1])
        length = math.sqrt(tx * tx + ty * ty)
        if length <= 0.0:
            continue
        nx = -ty / length
        ny = tx / length
        dn1 = min((x[i4, 0] - x[i1, 0]) * nx + (x[i4, 1] - x[i1, 1]) * ny, 0.0)
        dn2 = min((x[i3, 0] - x[i2, 0]) * nx + (x[i3, 1] - x[i2, 1]) * ny, 0.0)
        ee = 0.5 * k_n * 0.5 * length * thickness * (dn1 * dn1 + dn2 * dn2)
        ee = min(ee, dissipated[e])
        dissipated[e] -= ee
        total += ee
    return total


@numba.njit(cache=True)
def finish_step(dt, st, acc, ws, wp, cd, mass):
    """Contact forces, preload damping and the wheel's work of the pending step.

    Returns 0, or ``-n_needed`` when the pair list overflowed (nothing changed:
    grow ``pair_seg`` and call again).
    """
    wf = np.zeros(3)
    centre = np.array([ws[W_X], ws[W_Y]])
    wvel = np.array([ws[W_VX], ws[W_VY]])
    rebuild = ws[W_P_REBUILD] > 0.0
    # node-to-segment first: on overflow nothing has been added yet
    pen_s, n_s, rebuilt, e_ps, e_ss, d_s = ct.segment_contact_step(
        st.x, st.v, dt, cd.seg_nodes, cd.seg_active, cd.seg_excl, cd.seg_class,
        cd.node_class, cd.contact_on, cd.mu_matrix, cd.k_class, cd.glue, cd.k_seg, cd.kt_seg,
        cd.k_scale,
        cd.capture, cd.ext_tol, cd.skin, cd.cell_size, rebuild, cd.node_mark,
        cd.cell_start, cd.cell_fill, cd.cell_items, cd.seg_list, cd.seg_geom,
        cd.node_normal, cd.slave_nodes, cd.pair_ptr, cd.pair_seg, cd.x_ref, cd.meta,
        cd.fmeta, cd.slip_seg, st.f, cd.pen_off, cd.kt_used, mass, cd.contact_damping)
    if n_s < 0:
        return n_s
    pen_w, n_w, e_pw, e_sw, d_w = ct.wheel_contact_forces(
        st.x, st.v, cd.wheel_nodes, centre, wp.radius, wvel, ws[W_OMEGA], cd.k_node,
        cd.kt_node, cd.mu_node, cd.slip_wheel, dt, st.f, wf, mass, cd.contact_damping)
    if acc[ex.ACC_TIME] <= wp.preload_time:
        c = wp.damping
        e = 0.0
        for i in range(st.f.shape[0]):
            fx = c * mass[i] * st.v[i, 0]
            fy = c * mass[i] * st.v[i, 1]
            st.f[i, 0] -= fx
            st.f[i, 1] -= fy
            e += (fx * st.v[i, 0] + fy * st.v[i, 1]) * dt
        ws[W_DAMP] += e
    # trapezoidal work of the agents driving the wheel: -F_x dx - M_z dtheta - N dy
    ws[W_WORK] += (-0.5 * (ws[W_P_FX0] + wf[0]) * ws[W_P_DX]
                   - 0.5 * (ws[W_P_MZ0] + wf[2]) * ws[W_P_DTH]
                   - 0.5 * (ws[W_P_L0] + ws[W_P_L1]) * ws[W_P_DY])
    ws[W_FX] = wf[0]
    ws[W_FY] = wf[1]
    ws[W_MZ] = wf[2]
    ws[W_MAXPEN] = max(ws[W_MAXPEN], pen_w, pen_s)
    ws[W_PEN_WHEEL] = max(ws[W_PEN_WHEEL], pen_w)
    ws[W_PEN_RAIL] = max(ws[W_PEN_RAIL], cd.fmeta[ct.FMETA_PEN_RAIL])
    ws[W_PEN_FRAGMENT] = max(ws[W_PEN_FRAGMENT], cd.fmeta[ct.FMETA_PEN_PARTICLE])
    ws[W_OVERLAP_RAIL] = max(ws[W_OVERLAP_RAIL], cd.fmeta[ct.FMETA_OVERLAP_RAIL])
    ws[W_OVERLAP_FRAGMENT] = max(ws[W_OVERLAP_FRAGMENT], cd.fmeta[ct.FMETA_OVERLAP_PARTICLE])
    ws[W_NCONTACT] = n_w + n_s
    ws[W_E_PEN] = e_pw + e_ps
    ws[W_E_STICK] = e_sw + e_ss
    ws[W_FRICTION] += d_w + d_s
    if rebuilt:
        ws[W_REBUILDS] += 1.0
    ws[W_PENDING] = 0.0
    acc[ex.ACC_STEP] += 1.0
    return 0


@numba.njit(cache=True)
def start_step(dt, bulk, coh, pl, st, acc, ws, wp, cd):
    """Kick-drift nodes and wheel, bulk and cohesive forces; contact is left pending."""
    t0 = acc[ex.ACC_TIME]
    t1 = t0 + dt
    lam0, _, _ = ex.smooth_step(t0, wp.load_ramp_time)
    lam1, _, _ = ex.smooth_step(t1, wp.load_ramp_time)
    # nodes: kick and drift with the total force at x^n; f zeroed
    ex._kick_drift(st.x, st.v, st.f, bulk.inv_mass, dt)
    # wheel y: leapfrog under contact force, load and (preload) damping
    fy = ws[W_FY] - lam0 * wp.load
    if t0 < wp.preload_time:
        vy = ws[W_VY]
        fy -= wp.damping * wp.mass * vy
        ws[W_DAMP] += wp.damping * wp.mass * vy * vy * dt
    ws[W_VY] += dt * fy / wp.mass
    dy = dt * ws[W_VY]
    s1, vx1, th1, om1 = wheel_kinematics(t1, wp)
    ws[W_P_DX] = s1 - ws[W_S]
    ws[W_P_DTH] = th1 - ws[W_THETA]
    ws[W_P_DY] = dy
    ws[W_P_FX0] = ws[W_FX]
    ws[W_P_MZ0] = ws[W_MZ]
    ws[W_P_L0] = lam0 * wp.load
    ws[W_P_L1] = lam1 * wp.load
    ws[W_X] += s1 - ws[W_S]
    ws[W_Y] += dy
    ws[W_S] = s1
    ws[W_THETA] = th1
    ws[W_OMEGA] = om1
    ws[W_VX] = vx1
    acc[ex.ACC_TIME] = t1
    n_del0 = acc[ex.ACC_N_DELETED]
    acc[ex.ACC_E_VISC] += ex._forces(bulk, coh, pl, st, acc, dt)
    ws[W_P_REBUILD] = 0.0
    if acc[ex.ACC_N_DELETED] != n_del0:
        k_n = coh.params[0, 0]
        thick = coh.params[0, 7]
        hand_over_compression(st.x, coh.conn, st.deleted, cd.coh_alive, st.dissipated, k_n, thick)
        refresh_surfaces(st.x, coh.conn, st.deleted, cd, k_n, thick)
        ws[W_P_REBUILD] = 1.0
    ws[W_PENDING] = 1.0


@numba.njit(cache=True)
def run_chunk(n_steps, dt, bulk, coh, pl, st, acc, ws, wp, cd, travel_end):
    """Advance up to ``n_steps`` steps (stopping once the travel reaches ``travel_end``).

    Returns ``(steps_done, status)``; status ``-n`` means the contact pair list
    overflowed mid-step (grow it, call :func:`finish_step`, then go on).
    """
    for k in range(n_steps):
        start_step(dt, bulk, coh, pl, st, acc, ws, wp, cd)
        status = finish_step(dt, st, acc, ws, wp, cd, bulk.mass)
        if status < 0:
            return k, status
        if ws[W_S] >= travel_end:
            return k + 1, 1
    return n_steps, 0


# ----------------------------------------------------------------------------
# Python side: set-up
# ----------------------------------------------------------------------------


@dataclass
class WheelRailSetup:
    """Everything a run needs, prepared once.

    Attributes
    ----------
    config : the validated config (with the simulation block filled in).
    case : the :class:`~sandrepro.config.Case`, or None for a run without particle.
    solver : :class:`sandrepro.explicit.Solver` over rail (nodes first) and particle.
    n_rail_nodes, n_rail_triangles : sizes of the rail part.
    particle_triangles : (m_p, 3) particle triangles in global node numbers.
    particle_cohesive : number of cohesive elements.
    wp : :data:`WheelParams`; cd : :data:`ContactData`.
    rail_top_nodes : global indices of the rail top nodes, sorted by x.
    added_mass_percent : mass added by mass scaling, % of the model mass.
    """

    config: dict
    case: Case | None
    solver: ex.Solver
    n_rail_nodes: int
    n_rail_triangles: int
    particle_triangles: np.ndarray
    particle_cohesive: int
    wp: tuple
    cd: tuple
    rail_top_nodes: np.ndarray
    added_mass_percent: float
    dt_contact: float


def simulation_options(config: dict) -> dict:
    """The ``simulation`` block with the schema's defaults."""
    return dict(config.get("simulation", {}))


def _node_min_edge(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Shortest edge (mm) of the triangles at each node."""
    p = nodes[triangles]
    edge = np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2)
    h = np.full(nodes.shape[0], np.inf)
    for k in range(3):
        np.minimum.at(h, triangles[:, k], np.minimum(edge[:, k], edge[:, (k + 2) % 3]))
    return h


def _max_tributary(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Largest possible tributary length (mm) of each node: half its two triangle edges."""
    p = nodes[triangles]
    edge = np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2)
    out = np.zeros(nodes.shape[0])
    for k in range(3):
        np.add.at(out, triangles[:, k], 0.5 * (edge[:, k] + edge[:, (k + 2) % 3]))
    return out


def build(config: dict, case: str | Case | None, operation: str | None = None) -> WheelRailSetup:
    """Assemble rail, particle (optional), wheel and contact for one run.

    Parameters
    ----------
    config : validated config.
    case : case name or Case; None runs the wheel on the rail alone (``operation``
        then says traction or braking).
    """
    sim = simulation_options(config)
    if isinstance(case, str):
        case = get_case(config, case)
    operation = case.operation if case is not None else (operation or "braking")
    rail = rail_mesh(config)
    mat_r = config["materials"]["rail"]
    mat_p = config["materials"]["particle"]
    nr, mr = rail.n_nodes, rail.n_triangles
    if case is not None:
        pm = case_particle_mesh(config, case)
        nodes = np.vstack([rail.nodes, pm.nodes])
        tri = np.vstack([rail.triangles, pm.triangles + nr])
        coh = pm.cohesive + nr
        coh_tri = pm.cohesive_triangles + mr
        mat_id = np.concatenate([np.zeros(mr, np.int64), np.ones(pm.n_triangles, np.int64)])
    else:
        pm = None
        nodes, tri = rail.nodes.copy(), rail.triangles.copy()
        coh = np.zeros((0, 4), np.int64)
        coh_tri = np.zeros((0, 2), np.int64)
        mat_id = np.zeros(mr, np.int64)
    n = nodes.shape[0]
    fixed = np.zeros((n, 2), bool)
    fixed[rail.bottom_nodes] = True

    # contact coefficients: k_i = factor E_i / h_ref * l_i
    factor = float(sim["penalty_factor"])
    h_ref = float(config["mesh"]["element_size"])
    # one pressure penalty for every node, from the softer material: a node-segment
    # pair acts with the slave's stiffness on the master's nodes, so a stiffer rail
    # node would overload the light particle nodes
    e_contact = min(mat_r["E"], mat_p["E"]) if pm is not None else mat_r["E"]
    coef = np.full(n, factor * e_contact / h_ref)
    rho = np.array([mat_r["density"], mat_p["density"]])
    target = sim.get("mass_scaling_dt")
    safety = float(sim["safety"])
    base_mass = np.zeros(n)
    np.add.at(base_mass, tri.ravel(), np.repeat(_areas(nodes, tri) * rho[mat_id] / 3.0, 3))
    # stiffest contact spring a node can get: rail top nodes their top-edge share,
    # particle nodes (each owned by one triangle) half of their two edges
    l_max = np.zeros(n)
    rail_seg = ct.rail_segments(rail.top_edges, 0)
    ct.tributary_lengths(nodes, rail_seg.nodes, np.ones(rail_seg.n, np.bool_), l_max)
    if pm is not None:
        l_max[nr:] = _max_tributary(nodes[nr:], pm.triangles)
    # a node can press the wheel and two segments at once: size for that many springs
    k_max = CONTACT_MULTIPLICITY * coef * l_max
    # a rail top node is the master of every fragment node copy piled on it, each with
    # the particle-on-rail penalty (the wheel's): size it for RAIL_CONTACT_MULTIPLICITY
    k_max[rail.top_nodes] *= RAIL_CONTACT_MULTIPLICITY / CONTACT_MULTIPLICITY
    material_rows, mat_id = _contact_mass_scaling(
        np.array([[mat_r["E"], mat_r["nu"], rho[0]], [mat_p["E"], mat_p["nu"], rho[1]]]),
        mat_id, tri, base_mass, k_max, target, safety)
    materials = material_rows
    cp = config["cohesive"]
    model = ex.Model(
        nodes, tri, materials, material_id=mat_id, cohesive=coh,
        cohesive_params=params_array(1.0, **{k: cp[k] for k in COHESIVE_KEYS}),
        cohesive_triangles=coh_tri, fixed=fixed,
        bulk_viscosity=tuple(sim["bulk_viscosity"]),
    )
    probe = ex.Solver(model, safety=safety, mass_scaling_dt=target)
    mass = probe.mass
    sel = np.flatnonzero(k_max > 0)
    dt_contact = float(np.min(2.0 * np.sqrt(mass[sel] / k_max[sel]))) if sel.size else np.inf
    # a damped spring is stable for dt <= (2 / omega) (sqrt(1 + zeta^2) - zeta)
    zeta = float(sim["contact_damping"])
    dt_contact *= math.sqrt(1.0 + zeta * zeta) - zeta
    dt = safety / math.sqrt(probe.dt_stable ** -2 + dt_contact ** -2)
    solver = ex.Solver(model, safety=safety, dt=dt, mass_scaling_dt=target)
    m0 = float(base_mass.sum())
    added = 100.0 * (float(solver.mass.sum()) - m0) / m0

    # contact data
    parts = [ct.rail_segments(rail.top_edges, 0)]
    inv_coh = np.empty(coh.shape[0], np.int64)
    inv_coh[solver.coh_order] = np.arange(coh.shape[0])
    if pm is not None:
        seg_p = ct.particle_segments(pm, node_offset=nr)
        internal = seg_p.cohesive >= 0
        seg_p.cohesive[internal] = inv_coh[seg_p.cohesive[internal]]
        parts.append(seg_p)
    seg = ct.Segments.concatenate(parts)
    node_class = np.zeros(n, np.int64)
    node_class[nr:] = ct.CLASS_PARTICLE
    contact_on, mu_matrix = ct.default_class_tables(float(config["friction"]["particle"]))
    mu_node = np.zeros(n)
    mu_node[nr:] = float(config["friction"]["particle"])
    mu_node[:nr] = float(config["friction"].get("wheel_rail", 0.0))
    wheel_nodes = np.concatenate([rail.top_nodes, np.arange(nr, n)]).astype(np.int64)
    work = ct.allocate_pair_work(n, seg.n)
    capture = float(sim["contact_capture"])
    skin = float(sim["contact_skin"])
    ext_tol = float(sim.get("contact_ext_tol", 0.25 * h_ref))
    coh_conn = solver.coh.conn
    # node-to-segment penalty: the cohesive normal stiffness (N/mm^3), so a face's
    # normal compression carries on unchanged when its cohesive element is deleted
    coef_seg = np.full(n, float(config["cohesive"]["k_n"]) * float(sim["segment_penalty_factor"]))
    # a particle node on the rail gets the wheel's pressure penalty (and the rail ranks
    # first among its candidates): the fragments there carry the Hertz pressure (~3 GPa),
    # which the fragment penalty k_n would let sink half an element deep
    k_class = np.ones((2, 2))
    k_class[ct.CLASS_PARTICLE, ct.CLASS_RAIL] = float(coef[-1]) / float(coef_seg[-1])
    cd = ContactData(
        wheel_nodes, coef * l_max, np.zeros(n), np.zeros(n), coef_seg, np.zeros(n), np.zeros(n),
        np.ones(n), mu_node, np.zeros(n), np.zeros((n, 2)),
        np.zeros((n, 2)), seg.nodes, seg.active(), seg.excl, seg.cls, seg.cohesive,
        node_class, contact_on, mu_matrix, np.arange(n, dtype=np.int64),
        np.full((n, 2), -1, np.int64), np.ones(coh.shape[0], np.bool_), capture, ext_tol, skin, 0.0,
        work.node_mark, work.cell_start, work.cell_fill, work.cell_items, work.seg_list,
        work.seg_geom, work.node_normal, work.slave_nodes, work.pair_ptr, work.pair_seg,
        work.x_ref, work.meta, work.fmeta, np.full((n, 2), -2.0), k_class, np.zeros(n),
        zeta,
    )
    refresh_surfaces(nodes, coh_conn, np.zeros(coh.shape[0], np.bool_), cd)
    w = config["wheel"]
    ref = w.get("slip_reference_travel", 110.0)
    slip_factor = w["slip_rotation"] * w["radius"] / ref if operation == "traction" else 0.0
    wp = WheelParams(
        float(w["radius"]), float(sim["wheel_mass"]), float(w["load"]),
        float(sim["load_ramp_time"]), float(sim["preload_time"]), float(sim["accel_time"]),
        float(sim["wheel_speed"]), float(slip_factor), float(sim["preload_damping"]),
    )
    return WheelRailSetup(
        config, case, solver, nr, mr,
        pm.triangles + nr if pm is not None else np.zeros((0, 3), np.int64),
        int(coh.shape[0]), wp, cd, rail.top_nodes.astype(np.int64), added, dt_contact,
    )


def _contact_mass_scaling(materials, mat_id, tri, base_mass, k_max, target, safety):
    """Scale the density of triangles at nodes whose contact spring is too stiff.

    A node of mass ``m`` with penalty ``k`` is stable for ``dt <= 2 sqrt(m / k)``; to
    reach ``target / safety`` it needs ``m >= k (target / (2 safety))^2``. Each
    triangle takes the largest factor of its nodes, rounded up to a power of
    2^(1/4), so every node gets at least its factor; each (material, factor) pair is
    one row of the returned material table.

    Returns the material table (rows ``[E, nu, rho]``) and the new material ids.
    """
    if not target:
        return materials, mat_id
    need = k_max * (float(target) / (2.0 * safety)) ** 2
    node_factor = np.maximum(1.0, need / np.maximum(base_mass, 1e-300))
    tri_factor = node_factor[tri].max(axis=1)
    level = np.ceil(np.log2(tri_factor) * 4.0 - 1e-9).astype(np.int64)
    level = np.maximum(level, 0)
    keys = mat_id * 1000 + level
    uniq, new_id = np.unique(keys, return_inverse=True)
    rows = []
    for key in uniq:
        base = materials[key // 1000].copy()
        base[2] *= 2.0 ** ((key % 1000) / 4.0)
        rows.append(base)
    return np.array(rows), new_id.astype(np.int64)


def _areas(nodes, tri):
    p = nodes[tri]
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    return 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def grow_pairs(cd: tuple, n_needed: int) -> tuple:
    """A ContactData with a longer pair list."""
    return cd._replace(pair_seg=np.zeros(int(1.5 * n_needed) + 16, np.int64))


# ----------------------------------------------------------------------------
# Python side: running
# ----------------------------------------------------------------------------


def hertz_line_contact(load: float, radius: float, E: float, nu: float) -> tuple[float, float]:
    """Half-width a (mm) and peak pressure p0 (MPa) of a rigid cylinder on a half-space.

    ``E* = E / (1 - nu^2)``, ``a = sqrt(4 P R / (pi E*))``, ``p0 = 2 P / (pi a)`` for a
    load ``P`` per unit length (N/mm).
    """
    e_star = E / (1.0 - nu * nu)
    a = math.sqrt(4.0 * load * radius / (math.pi * e_star))
    return a, 2.0 * load / (math.pi * a)


def contact_pressure(setup: WheelRailSetup, st: ex.State, ws: np.ndarray):
    """Rail-top contact pressure (MPa) under the wheel: node x (mm), pressure (MPa)."""
    x = st.x[setup.rail_top_nodes]
    c = np.array([ws[W_X], ws[W_Y]])
    gap = np.hypot(x[:, 0] - c[0], x[:, 1] - c[1]) - setup.wp.radius
    k = setup.cd.k_node[setup.rail_top_nodes]
    force = np.where(gap < 0, -gap * k, 0.0)
    trib = setup.cd.l_trib[setup.rail_top_nodes]
    return x[:, 0], np.where(trib > 0, force / np.maximum(trib, 1e-300), 0.0)


def fit_hertz_profile(xs: np.ndarray, p: np.ndarray, centre: float) -> tuple[float, float]:
    """Least-squares fit of ``p0 sqrt(1 - ((x - c)/a)^2)`` to nodal pressures: (a, p0).

    The half-width is searched on a fine grid; for each trial ``a`` the best ``p0``
    is linear. Only nodes within 1.5x the outermost loaded node take part.
    """
    loaded = p > 0
    if loaded.sum() < 3:
        return float("nan"), float("nan")
    r = np.abs(xs - centre)
    reach = r[loaded].max()
    use = r <= 1.5 * reach + 1e-12
    best = (np.inf, np.nan, np.nan)
    for a in np.linspace(0.5 * reach, 1.5 * reach, 2001):
        shape = np.sqrt(np.clip(1.0 - (r[use] / a) ** 2, 0.0, None))
        denom = float(shape @ shape)
        if denom <= 0:
            continue
        p0 = float(shape @ p[use]) / denom
        res = float(np.sum((p[use] - p0 * shape) ** 2))
        if res < best[0]:
            best = (res, a, p0)
    return float(best[1]), float(best[2])


@numba.njit(cache=True)
def triangle_fragments(n_triangles, cohesive_triangles, alive):
    """Fragment label of each triangle: groups joined by intact cohesive elements.

    ``cohesive_triangles`` (k, 2) holds the two triangles (0-based among the
    ``n_triangles``) each cohesive element joins, ``alive`` (k,) whether it is
    intact. Returns labels 0..n_fragments-1 in order of first appearance.
    """
    parent = np.arange(n_triangles)
    for e in range(cohesive_triangles.shape[0]):
        if alive[e]:
            ct._union(parent, cohesive_triangles[e, 0], cohesive_triangles[e, 1])
    labels = np.full(n_triangles, -1, np.int64)
    root_label = np.full(n_triangles, -1, np.int64)
    n = 0
    for t in range(n_triangles):
        r = ct._find(parent, t)
        if root_label[r] < 0:
            root_label[r] = n
            n += 1
        labels[t] = root_label[r]
    return labels


def fragments(setup: WheelRailSetup) -> tuple[int, np.ndarray]:
    """Number of fragments and the fragment label of each particle triangle.

    A fragment is a group of triangles still joined by intact cohesive elements (so a
    multi-particle case starts with one fragment per particle).
    """
    n_tri = setup.particle_triangles.shape[0]
    if n_tri == 0:
        return 0, np.zeros(0, np.int64)
    sv = setup.solver
    pairs = np.asarray(sv.model.cohesive_triangles, np.int64) - setup.n_rail_triangles
    alive = sv.cohesive_in_model_order(setup.cd.coh_alive.copy())
    labels = triangle_fragments(n_tri, pairs, alive)
    return int(labels.max()) + 1, labels


def initial_wheel_state(setup: WheelRailSetup) -> np.ndarray:
    ws = np.zeros(W_SIZE)
    ws[W_Y] = setup.wp.radius
    return ws


def config_hash(config: dict) -> str:
    """Short SHA-256 of the config (sorted JSON)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()[:16]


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


def energies(setup: WheelRailSetup, st: ex.State, ws: np.ndarray) -> dict:
    """Energies (mJ) of the coupled system and the balance error.

    ``E_kinetic`` counts the nodes (mid-step velocities) and the wheel's vertical
    motion; ``W_external`` is the work of the agents that drive the wheel (x and
    rotation) and of the load. Balance: ``E_kin + E_strain + E_coh + E_contact +
    E_frac + E_visc + E_friction + E_damping - W_ext = 0``.
    """
    sv = setup.solver
    acc = st.acc
    m = sv.mass[:, None]
    ke_nodes = 0.5 * float(np.sum(m * st.v * st.v))
    nr = setup.n_rail_nodes
    ke_particle = 0.5 * float(np.sum(m[nr:] * st.v[nr:] * st.v[nr:]))
    ke_wheel = 0.5 * setup.wp.mass * ws[W_VY] ** 2
    e = {
        "E_kinetic": ke_nodes + ke_wheel,
        "E_kinetic_particle": ke_particle,
        "E_kinetic_rail": ke_nodes - ke_particle,
        "E_strain": float(acc[ex.ACC_E_STRAIN]),
        "E_cohesive": float(acc[ex.ACC_E_COH]),
        "E_fracture": float(st.dissipated.sum()),
        "E_viscous": float(acc[ex.ACC_E_VISC]),
        "E_contact": float(ws[W_E_PEN] + ws[W_E_STICK]),
        "E_friction": float(ws[W_FRICTION]),
        "E_damping": float(ws[W_DAMP]),
        "W_external": float(ws[W_WORK]),
    }
    total = (e["E_kinetic"] + e["E_strain"] + e["E_cohesive"] + e["E_contact"]
             + e["E_fracture"] + e["E_viscous"] + e["E_friction"] + e["E_damping"]
             - e["W_external"])
    scale = max(abs(e["W_external"]), e["E_strain"], e["E_kinetic"])
    # nothing loaded yet (t = 0): no error to speak of
    e["energy_balance_error"] = abs(total) / scale if scale > ENERGY_FLOOR else 0.0
    internal = e["E_strain"] + e["E_cohesive"]
    e["kinetic_to_internal"] = (ke_nodes / internal) if internal > 0 else 0.0
    return e




def record(setup: WheelRailSetup, st: ex.State, ws: np.ndarray, rows: list) -> dict:
    """Append one history row (dict of floats) and return it."""
    load = setup.wp.load
    sign = 1.0 if (setup.case is None or setup.case.operation == "traction") else -1.0
    if setup.case is None and setup.wp.slip_factor == 0.0:
        sign = -1.0
    n_frag, _ = fragments(setup)
    mu = sign * ws[W_FX] / load
    row = {
        "time": st.time,
        "wheel_displacement": float(ws[W_S]),
        "wheel_rotation": float(ws[W_THETA]),
        "wheel_y": float(ws[W_Y] - setup.wp.radius),
        "F_x": float(ws[W_FX]),
        "F_y": float(ws[W_FY]),
        "M_z": float(ws[W_MZ]),
        "mu": float(mu),
        "n_fragments": float(n_frag),
        "mu_per_fragment": float(mu / n_frag) if n_frag else float("nan"),
        "fraction_deleted": float(st.deleted.mean()) if st.deleted.size else 0.0,
        "max_penetration": float(ws[W_MAXPEN]),
        "max_penetration_wheel": float(ws[W_PEN_WHEEL]),
        "max_penetration_rail": float(ws[W_PEN_RAIL]),
        "max_penetration_fragment": float(ws[W_PEN_FRAGMENT]),
        "max_overlap_rail": float(ws[W_OVERLAP_RAIL]),
        "max_overlap_fragment": float(ws[W_OVERLAP_FRAGMENT]),
        "n_contacts": float(ws[W_NCONTACT]),
    }
    row.update(energies(setup, st, ws))
    rows.append(row)
    return row


def snapshot(setup: WheelRailSetup, st: ex.State, ws: np.ndarray) -> dict:
    """Particle state for the figures (model order)."""
    nr = setup.n_rail_nodes
    _, labels = fragments(setup)
    return {
        "time": st.time,
        "wheel_displacement": float(ws[W_S]),
        "wheel_centre": np.array([ws[W_X], ws[W_Y]]),
        "particle_x": st.x[nr:].copy(),
        "cohesive_deleted": setup.solver.cohesive_in_model_order(st.deleted.copy())
        if st.deleted.size else np.zeros(0, bool),
        "fragment_id": labels,
    }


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


# ----------------------------------------------------------------------------
# Python side: robustness (checkpoints, failure checks, resource estimate)
# ----------------------------------------------------------------------------

#: Defaults of the config's ``robustness`` block (the schema fills them; docs/robustness.md).
ROBUSTNESS_DEFAULTS = {
    "checkpoint": True,
    "checkpoint_interval_steps": None,
    "checkpoint_interval_minutes": 2.0,
    "checkpoint_dir": None,
    "energy_error_limit": 0.25,
    "penetration_limit": 0.1,
    "wall_time_limit_minutes": 240.0,
    "memory_limit_mb": None,
    "throughput": 2.0e7,
}

#: Memory (bytes) that building and writing the run file adds on top of the state:
#: xarray and netCDF4 imported and one file written, measured (docs/robustness.md).
OUTPUT_ALLOWANCE_BYTES = 60e6

#: Bytes one history row takes as a dict of Python floats (measured: about 2.4 kB).
ROW_BYTES = 3000

#: Names of the wheel-state entries (for messages).
WS_NAMES = (
    "x", "y", "v_y", "rotation", "F_x", "F_y", "M_z", "travel", "angular speed", "v_x",
    "work", "damping energy", "friction energy", "max penetration", "contacts", "rebuilds",
    "penalty energy", "stick energy", "pending dx", "pending drotation", "pending dy",
    "pending F_x", "pending M_z", "pending load 0", "pending load 1", "pending rebuild",
    "pending", "max penetration wheel", "max penetration rail", "max penetration fragment",
    "max overlap rail", "max overlap fragment",
)
assert len(WS_NAMES) == W_SIZE

#: Solver state fields saved in a checkpoint (all arrays of :class:`explicit.State`).
STATE_FIELDS = ("x", "v", "f", "history", "damage", "deleted", "dissipated", "reaction",
                "plane_force", "plane_disp", "visc_state", "acc")


def robustness_options(config: dict) -> dict:
    """The ``robustness`` block with its defaults (:data:`ROBUSTNESS_DEFAULTS`)."""
    out = dict(ROBUSTNESS_DEFAULTS)
    out.update(config.get("robustness") or {})
    return out


class RunFailure(RuntimeError):
    """A run stopped by a failure check; the message is one line.

    Attributes: ``step``, ``time`` (s), ``travel`` (mm), ``quantity``, ``value``,
    ``where`` (node or element), ``limit`` and ``limit_key`` (the config key), and
    ``files``, the diagnostic files written (a VTU snapshot and the history so far).
    """

    what = "run failed"

    def __init__(self, step: int, time: float, travel: float, quantity: str, value: float,
                 where: str, limit: float | None = None, limit_key: str | None = None):
        super().__init__()
        self.step, self.time, self.travel = int(step), float(time), float(travel)
        self.quantity, self.value, self.where = quantity, float(value), where
        self.limit, self.limit_key = limit, limit_key
        self.files: list[str] = []
        self.note = ""

    def __str__(self) -> str:
        text = (f"{self.what} at step {self.step} (t = {self.time:.6g} s, travel "
                f"{self.travel:.4f} mm): {self.quantity} = {self.value:.6g}")
        if self.limit is not None:
            text += f" > {self.limit:g} (robustness.{self.limit_key})"
        text += f" at {self.where}"
        if self.files:
            text += "; last state in " + ", ".join(self.files)
        return text + self.note


class NonFiniteState(RunFailure, FloatingPointError):
    """NaN or Inf in the positions, velocities, forces, wheel state or energies."""

    what = "non-finite state"


class InvertedElement(RunFailure):
    """A triangle whose signed area has reached zero or changed sign."""

    what = "inverted triangle"


class RunawayPenetration(RunFailure):
    """A contact penetration past ``robustness.penetration_limit`` (mm)."""

    what = "runaway contact penetration"


class EnergyBalanceFailure(RunFailure):
    """A relative energy balance error past ``robustness.energy_error_limit``."""

    what = "energy balance error past its limit"


class RunInterrupted(Exception):
    """The run stopped on request (SIGTERM, Ctrl-C) at a history row.

    ``step`` is the last step done; ``checkpoint`` the checkpoint written there (or None).
    """

    def __init__(self, step: int, checkpoint: str | None):
        self.step, self.checkpoint = step, checkpoint
        where = f"checkpoint {checkpoint}; rerun the same command to resume" if checkpoint \
            else "no checkpoint (checkpointing is off)"
        super().__init__(f"interrupted at step {step}: {where}")


def node_label(setup: WheelRailSetup, i: int) -> str:
    """``node i (particle node k)`` or ``node i (rail node)``: i is the VTU point index."""
    nr = setup.n_rail_nodes
    return f"node {i} (particle node {i - nr})" if i >= nr else f"node {i} (rail node)"


def triangle_label(setup: WheelRailSetup, t: int) -> str:
    """``triangle t (particle triangle k)`` or ``(rail)``: t is the VTU cell index."""
    mr = setup.n_rail_triangles
    return f"triangle {t} (particle triangle {t - mr})" if t >= mr else f"triangle {t} (rail)"


def signed_areas(x: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Signed area (mm^2) of each triangle at positions ``x`` (mm); > 0 counter-clockwise."""
    p = x[triangles]
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def deepest_contact(setup: WheelRailSetup, st: ex.State, ws: np.ndarray) -> tuple[int, float, str]:
    """The node in contact deepest now: ``(node, penetration mm, kind)``; node -1 if none.

    Wheel contact: ``R - |x - c|`` of the wheel's candidate nodes; node-to-segment
    contact: the last penetration the contact kernel kept per node (``cd.pen_off``).
    """
    cd = setup.cd
    best = (-1, 0.0, "none")
    wn = cd.wheel_nodes
    if wn.size:
        x = st.x[wn]
        pen = setup.wp.radius - np.hypot(x[:, 0] - ws[W_X], x[:, 1] - ws[W_Y])
        pen = np.where(np.isfinite(pen), pen, -np.inf)
        k = int(np.argmax(pen))
        if pen[k] > best[1]:
            best = (int(wn[k]), float(pen[k]), "wheel")
    seg = cd.pen_off[:, 1]
    seg = np.where(np.isfinite(seg), seg, -np.inf)
    k = int(np.argmax(seg))
    if seg[k] > best[1]:
        best = (k, float(seg[k]), "node-to-segment")
    return best


def check_state(setup: WheelRailSetup, st: ex.State, ws: np.ndarray, e: dict, limits: dict,
                orientation: np.ndarray) -> RunFailure | None:
    """The first failure the state shows, or None.

    Checked in this order: non-finite positions, velocities, forces (per node), wheel
    state and energies; a triangle whose signed area, times its initial orientation
    (``orientation``, +1 or -1 per model triangle), is <= 0; the largest penetration
    so far against ``limits["penetration_limit"]`` (mm); the energy balance error of
    ``e`` (:func:`energies`) against ``limits["energy_error_limit"]``.
    """
    step, t, s = st.step, st.time, float(ws[W_S])
    for name, arr in (("position", st.x), ("velocity", st.v), ("force", st.f)):
        bad = ~np.isfinite(arr)
        if bad.any():
            i, c = (int(a[0]) for a in np.nonzero(bad))
            return NonFiniteState(step, t, s, f"{name} {'xy'[c]}", float(arr[i, c]),
                                  node_label(setup, i))
    bad = ~np.isfinite(ws)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        name = WS_NAMES[k] if k < len(WS_NAMES) else f"state[{k}]"
        return NonFiniteState(step, t, s, f"wheel {name}", float(ws[k]), "the wheel")
    for key, val in e.items():
        energy = key.startswith(("E_", "W_")) or key == "energy_balance_error"
        if energy and not math.isfinite(val):
            return NonFiniteState(step, t, s, key, val, "the energy sums")
    area = signed_areas(st.x, setup.solver.model.triangles) * orientation
    if (area <= 0.0).any():
        k = int(np.argmin(area))
        n_bad = int((area <= 0.0).sum())
        where = triangle_label(setup, k) + (f", {n_bad} inverted in all" if n_bad > 1 else "")
        return InvertedElement(step, t, s, "signed area (mm^2)", float(area[k]), where)
    pen_limit = float(limits["penetration_limit"])
    if ws[W_MAXPEN] > pen_limit:
        i, depth, kind = deepest_contact(setup, st, ws)
        where = (f"the deepest contact now: {node_label(setup, i)}, {depth:.4g} mm ({kind})"
                 if i >= 0 else "no contact now")
        return RunawayPenetration(step, t, s, "max_penetration (mm)", float(ws[W_MAXPEN]),
                                  where, pen_limit, "penetration_limit")
    e_limit = float(limits["energy_error_limit"])
    if e.get("energy_balance_error", 0.0) > e_limit:
        speed = np.hypot(st.v[:, 0], st.v[:, 1])
        i = int(np.argmax(speed))
        where = f"the fastest {node_label(setup, i)}, |v| = {speed[i]:.3g} mm/s"
        return EnergyBalanceFailure(step, t, s, "energy_balance_error",
                                    float(e["energy_balance_error"]), where, e_limit,
                                    "energy_error_limit")
    return None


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
    from .checkpoint import CheckpointError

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
    from .outputs import write_netcdf, write_vtu
    from .run_output import run_dataset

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
    checkpoint : checkpoint file (:mod:`sandrepro.checkpoint`), or None for none. If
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

    from . import checkpoint as ckpt
    from .run_output import run_dataset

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
