"""What a wheel-rail run records: energies, history rows (adhesion enhancement mu), snapshots.

Units: mm, N, s; energy mJ.
"""

from __future__ import annotations

import numpy as np

from sandrepro.contact.broad_phase import FMETA_OFFSET_WORK, FMETA_RELEASED
from sandrepro.solver.state import ACC_E_COH, ACC_E_STRAIN, ACC_E_VISC, State
from sandrepro.solver.wheel_contact import (
    W_DAMP,
    W_E_PEN,
    W_E_STICK,
    W_FRICTION,
    W_FX,
    W_FY,
    W_MAXPEN,
    W_MZ,
    W_NCONTACT,
    W_OFFSET_FRAGMENT,
    W_OFFSET_RAIL,
    W_OVERLAP_FRAGMENT,
    W_OVERLAP_RAIL,
    W_PEN_FRAGMENT,
    W_PEN_RAIL,
    W_PEN_WHEEL,
    W_S,
    W_THETA,
    W_VY,
    W_WORK,
    W_X,
    W_Y,
)
from sandrepro.wheel_rail.fragment_labels import fragments
from sandrepro.wheel_rail.setup import WheelRailSetup

#: Energies below this (mJ) count as nothing loaded yet (no balance error).
ENERGY_FLOOR = 1e-9


def energies(setup: WheelRailSetup, st: State, ws: np.ndarray) -> dict:
    """Energies (mJ) of the coupled system and the balance error.

    ``E_kinetic`` counts the nodes (mid-step velocities) and the wheel's vertical
    motion; ``W_external`` is the work of the agents that drive the wheel (x and
    rotation) and of the load. Balance: ``E_kin + E_strain + E_coh + E_contact +
    E_frac + E_visc + E_friction + E_damping - W_ext = 0``. ``E_contact_release``, the
    penalty energy of node-to-segment pairs lost while still pressed, and
    ``E_contact_offset``, the work of loaded pairs' normal forces over the penetration the
    pick-up device took as offset, are parts of ``E_friction`` (reported apart, not added
    again).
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
        "E_strain": float(acc[ACC_E_STRAIN]),
        "E_cohesive": float(acc[ACC_E_COH]),
        "E_fracture": float(st.dissipated.sum()),
        "E_viscous": float(acc[ACC_E_VISC]),
        "E_contact": float(ws[W_E_PEN] + ws[W_E_STICK]),
        "E_friction": float(ws[W_FRICTION]),
        "E_contact_release": float(setup.cd.fmeta[FMETA_RELEASED]),
        "E_contact_offset": float(setup.cd.fmeta[FMETA_OFFSET_WORK]),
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


def adhesion_enhancement(f_x: float, load: float, traction: bool) -> float:
    """The adhesion enhancement ``mu = s_op F_x / N`` (-) of the paper.

    ``F_x`` (N) is the contact force on the wheel along the rail, ``N`` (N) the wheel
    load; ``s_op = +1`` in traction (the force drives the wheel on) and ``-1`` in
    braking (it holds the wheel back), so ``mu > 0`` when the contact resists the
    operation. (Not the friction coefficient of the contact, ``friction.particle``.)
    """
    s_op = 1.0 if traction else -1.0
    return s_op * f_x / load


def is_traction(setup: WheelRailSetup) -> bool:
    """Traction (the wheel turns faster than it rolls) or braking; a run without particle
    says it by its slip."""
    if setup.case is None:
        return setup.wp.slip_factor != 0.0
    return setup.case.operation == "traction"


def record(setup: WheelRailSetup, st: State, ws: np.ndarray, rows: list) -> dict:
    """Append one history row (dict of floats) and return it."""
    n_frag, _ = fragments(setup)
    mu = adhesion_enhancement(ws[W_FX], setup.wp.load, is_traction(setup))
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
        "max_contact_offset_rail": float(ws[W_OFFSET_RAIL]),
        "max_contact_offset_fragment": float(ws[W_OFFSET_FRAGMENT]),
        "n_contacts": float(ws[W_NCONTACT]),
    }
    row.update(energies(setup, st, ws))
    rows.append(row)
    return row


def snapshot(setup: WheelRailSetup, st: State, ws: np.ndarray) -> dict:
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


def particle_nodes_out(setup: WheelRailSetup, st: State,
                       margin: float = 1.0) -> tuple[int, int]:
    """Particle nodes that passed through the rail, and those that left the model.

    Returns ``(in_rail, off_model)``. ``in_rail``: inside a rail triangle that has no node
    on the rail's top surface (deeper than the top row, where no contact pair holds it: the
    node-to-segment contact only knows the top surface; a contact defect). ``off_model``:
    outside the model's box, beyond either end of the rail or below its encastre bottom by
    more than ``margin`` mm (in the braking runs, fragments squeezed out ahead of the
    wheel and thrown past the rail's end at 15-60 m/s). A node pressed into the top row
    within the capture depth is in neither.
    """
    nr, mr = setup.n_rail_nodes, setup.n_rail_triangles
    p = st.x[nr:]
    if p.shape[0] == 0:
        return 0, 0
    x_rail = st.x[:nr]
    lo = x_rail.min(axis=0) - margin
    hi = x_rail.max(axis=0) + margin
    outside = (p[:, 0] < lo[0]) | (p[:, 0] > hi[0]) | (p[:, 1] < lo[1])
    # rail triangles of no top node, in the model's order
    tri = setup.solver.model.triangles[:mr]
    top = np.zeros(nr, bool)
    top[setup.rail_top_nodes] = True
    tri = tri[~top[tri].any(axis=1)]
    a, b, c = st.x[tri[:, 0]], st.x[tri[:, 1]], st.x[tri[:, 2]]
    inside = np.zeros(p.shape[0], bool)
    box_lo = np.minimum(np.minimum(a, b), c)
    box_hi = np.maximum(np.maximum(a, b), c)
    for k in np.flatnonzero(~outside):
        q = p[k]
        cand = np.flatnonzero(np.all((box_lo <= q) & (q <= box_hi), axis=1))
        if cand.size == 0:
            continue
        pa, pb, pc = a[cand], b[cand], c[cand]
        s1, s2, s3 = _side(pa, pb, q), _side(pb, pc, q), _side(pc, pa, q)
        if np.any(((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))):
            inside[k] = True
    return int(inside.sum()), int(outside.sum())


def _side(u: np.ndarray, w: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Twice the signed area of the triangles ``(u_k, w_k, q)`` (mm^2): > 0 with ``q`` left
    of ``u -> w``."""
    return (w[:, 0] - u[:, 0]) * (q[1] - u[:, 1]) - (w[:, 1] - u[:, 1]) * (q[0] - u[:, 0])
