"""Wheel-rail set-up: the prepared model, wheel and contact arrays of one case.

Units: mm, N, MPa, t, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sandrepro import contact as ct
from sandrepro.config import Case, get_case
from sandrepro.elements import triangle as bk
from sandrepro.geometry.case_layout import case_particle_mesh, rail_mesh
from sandrepro.geometry.cohesive_insertion import CohesiveMesh
from sandrepro.geometry.rail import RailMesh
from sandrepro.materials.traction_separation import params_array
from sandrepro.solver import watch as failure_watch
from sandrepro.solver.model import Model
from sandrepro.solver.solver import Solver, spring_stable_dt
from sandrepro.solver.wheel_contact import W_SIZE, W_Y, WheelParams, refresh_surfaces

#: Cohesive-law keys of the config, in the kernel's order.
COHESIVE_KEYS = ("k_n", "k_s", "N_max", "S_max", "G_n", "G_s", "eta")


@dataclass
class WheelRailSetup:
    """Everything a run needs, prepared once.

    Attributes
    ----------
    config : the validated config (with the simulation block filled in).
    case : the :class:`~sandrepro.config.Case`, or None for a run without particle.
    solver : :class:`sandrepro.solver.solver.Solver` over rail (nodes first) and particle.
    n_rail_nodes, n_rail_triangles : sizes of the rail part.
    particle_triangles : (m_p, 3) particle triangles in global node numbers.
    particle_cohesive : number of cohesive elements.
    wp : :data:`WheelParams`; cd : :data:`sandrepro.contact.ContactData`.
    rail_top_nodes : global indices of the rail top nodes, sorted by x.
    added_mass_percent : mass added by the optional uniform mass factors
        (``simulation.mass_factor``) and fixed mass scaling (``simulation.mass_scaling_dt``),
        % of the model's physical mass.
    dt_contact : stable increment of the stiffest node's contact springs (s).
    added_mass_particle, added_mass_rail : mass added to each body over that body's
        physical mass (density x area x thickness): a fraction, 0 where nothing is added
        (the default, and for the particle of a run without one).
    contact_penalty : (n_nodes,) penalty of each node in every contact pair, N/mm
        (:func:`contact_penalties`).
    watch : the failure watch the steps update (:data:`sandrepro.solver.watch.Watch`, its
        limit ``robustness.energy_error_limit``).
    """

    config: dict
    case: Case | None
    solver: Solver
    n_rail_nodes: int
    n_rail_triangles: int
    particle_triangles: np.ndarray
    particle_cohesive: int
    wp: tuple
    cd: tuple
    rail_top_nodes: np.ndarray
    added_mass_percent: float
    dt_contact: float
    added_mass_particle: float
    added_mass_rail: float
    contact_penalty: np.ndarray
    watch: tuple | None = None


def simulation_options(config: dict) -> dict:
    """A copy of the validated config's ``simulation`` block (the schema fills its defaults)."""
    return dict(config["simulation"])


def _max_tributary(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Largest possible tributary length (mm) of each node: half its two triangle edges."""
    p = nodes[triangles]
    edge = np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2)
    out = np.zeros(nodes.shape[0])
    for k in range(3):
        np.add.at(out, triangles[:, k], 0.5 * (edge[:, k] + edge[:, (k + 2) % 3]))
    return out


def build(config: dict, case: str | Case | None, operation: str | None = None, *,
          particle_mesh: CohesiveMesh | None = None,
          rail: RailMesh | None = None) -> WheelRailSetup:
    """Assemble rail, particle (optional), wheel and contact for one run.

    Parameters
    ----------
    config : validated config.
    case : case name or Case; None runs the wheel on the rail alone (``operation``
        then says traction or braking).
    particle_mesh, rail : the case's particles on the rail and the rail, as the workflow's
        mesh rules wrote them (:mod:`sandrepro.io.mesh_files`); each one not given is
        meshed here with gmsh from the config.
    """
    sim = simulation_options(config)
    if isinstance(case, str):
        case = get_case(config, case)
    operation = case.operation if case is not None else (operation or "braking")
    rail = rail if rail is not None else rail_mesh(config)
    pm = None
    if case is not None:
        pm = particle_mesh if particle_mesh is not None else case_particle_mesh(config, case)
    nodes, tri, coh, coh_tri, mat_id = _assemble(rail, pm)
    n = nodes.shape[0]
    nr, mr = rail.n_nodes, rail.n_triangles
    fixed = np.zeros((n, 2), bool)
    fixed[rail.bottom_nodes] = True
    mat_r = config["materials"]["rail"]
    mat_p = config["materials"]["particle"]
    rho = np.array([mat_r["density"], mat_p["density"]])
    factor = sim["mass_factor"]
    rho_model = rho * np.array([factor["rail"], factor["particle"]])
    target = sim["mass_scaling_dt"]
    safety = float(sim["safety"])
    base_mass = np.zeros(n)
    np.add.at(base_mass, tri.ravel(), np.repeat(_areas(nodes, tri) * rho[mat_id] / 3.0, 3))
    cp = config["cohesive"]
    model = Model(
        nodes, tri,
        np.array([[mat_r["E"], mat_r["nu"], rho_model[0]],
                  [mat_p["E"], mat_p["nu"], rho_model[1]]]),
        material_id=mat_id, cohesive=coh,
        cohesive_params=params_array(1.0, **{k: cp[k] for k in COHESIVE_KEYS}),
        cohesive_triangles=coh_tri, fixed=fixed,
        bulk_viscosity=tuple(sim["bulk_viscosity"]),
    )
    zeta = float(sim["contact_damping"])
    probe = Solver(model, safety=safety, mass_scaling_dt=target)
    penalty = contact_penalties(probe, float(sim["contact_penalty_scale"]))
    contact_node = np.zeros(n, bool)
    contact_node[rail.top_nodes] = True
    contact_node[nr:] = True
    solver, dt_contact = _solver(model, probe, penalty, float(sim["contact_springs_per_node"]),
                                 zeta, safety, target, int(sim["subcycling_levels"]),
                                 contact_node)
    m0 = float(base_mass.sum())
    added = 100.0 * (float(solver.mass.sum()) - m0) / m0
    added_rail = added_mass_fraction(solver.mass[:nr], base_mass[:nr])
    added_particle = added_mass_fraction(solver.mass[nr:], base_mass[nr:])
    cd = _contact_data(config, sim, rail, pm, nodes, coh, solver, penalty, zeta)
    return WheelRailSetup(
        config, case, solver, nr, mr,
        pm.triangles + nr if pm is not None else np.zeros((0, 3), np.int64),
        int(coh.shape[0]), _wheel_params(config, sim, operation), cd,
        rail.top_nodes.astype(np.int64), added, dt_contact, added_particle, added_rail,
        penalty,
        failure_watch.new(failure_watch.orientation(solver.model.nodes, solver.bulk.triangles),
                          float(config.get("robustness", {}).get("energy_error_limit", np.inf))),
    )


def added_mass_fraction(mass: np.ndarray, physical_mass: np.ndarray) -> float:
    """Mass added to a body over its physical mass (t / t); 0 for a body with no mass."""
    m0 = float(physical_mass.sum())
    return (float(mass.sum()) - m0) / m0 if m0 > 0.0 else 0.0


def _assemble(rail, pm):
    """Rail nodes first, then the particle's.

    Returns nodes, triangles, cohesive elements, their triangles and material ids.
    """
    nr, mr = rail.n_nodes, rail.n_triangles
    if pm is None:
        return (rail.nodes.copy(), rail.triangles.copy(), np.zeros((0, 4), np.int64),
                np.zeros((0, 2), np.int64), np.zeros(mr, np.int64))
    nodes = np.vstack([rail.nodes, pm.nodes])
    tri = np.vstack([rail.triangles, pm.triangles + nr])
    mat_id = np.concatenate([np.zeros(mr, np.int64), np.ones(pm.n_triangles, np.int64)])
    return nodes, tri, pm.cohesive + nr, pm.cohesive_triangles + mr, mat_id


def contact_penalties(solver: Solver, scale: float) -> np.ndarray:
    """Penalty of each node in every contact pair (N/mm): ``k_i = scale m_i (2 / dt_i)^2``.

    ``m_i`` is the node's mass (t) and ``dt_i`` the smallest stable increment (s) of the
    triangles it belongs to (:func:`sandrepro.elements.triangle.stable_increments`), so
    ``m_i (2 / dt_i)^2`` is the stiffness of the node's stiffest element, of the order of
    ``E t`` for any element size: one rule for the wheel, the rail and the fragments, as
    Abaqus/Explicit's default penalty follows the stiffness of the elements underneath.
    A spring of this size alone is stable at ``dt_i / sqrt(scale)``.
    """
    model = solver.model
    tri = model.triangles[solver.tri_order]
    dt_e = solver.triangle_increments()
    omega2 = np.zeros(model.n_nodes)
    for k in range(3):
        np.maximum.at(omega2, tri[:, k], (2.0 / dt_e) ** 2)
    return scale * solver.mass * omega2


def _solver(model: Model, probe: Solver, penalty, springs: float, zeta: float, safety: float,
            target, max_level: int = 0, keep_level0=None) -> tuple[Solver, float]:
    """The solver at the increment the bulk and the contact springs allow, and the latter (s).

    Each node may carry ``springs`` contact springs of its penalty at once. A damped
    spring (ratio ``zeta``) is stable for ``dt <= (2 / omega) (sqrt(1 + zeta^2) - zeta)``.
    With ``max_level`` > 0 the nodes step at their own increments
    (:func:`~sandrepro.elements.triangle.subcycling_levels`, ``safety`` times the stable
    increment of the triangles around them), except those marked in ``keep_level0``
    (the contact nodes: the rail's top and the particles').
    """
    sel = np.flatnonzero(penalty > 0)
    dt_contact = (float(np.min(spring_stable_dt(probe.mass[sel], springs * penalty[sel])))
                  if sel.size else np.inf)
    dt_contact *= math.sqrt(1.0 + zeta * zeta) - zeta
    dt = safety / math.sqrt(probe.dt_stable ** -2 + dt_contact ** -2)
    level = None
    if max_level > 0:
        dt_e = np.empty(model.n_triangles)
        dt_e[probe.tri_order] = probe.triangle_increments()
        level, _ = bk.subcycling_levels(model.triangles, safety * dt_e, dt, max_level,
                                        model.n_nodes, keep_level0)
    solver = Solver(model, safety=safety, dt=dt, mass_scaling_dt=target, node_level=level)
    return solver, dt_contact


def _contact_data(config, sim, rail, pm, nodes, coh, solver, penalty, zeta) -> tuple:
    """The :data:`ContactData` of the run: segments, classes, penalties, pair work arrays."""
    nr = rail.n_nodes
    n = nodes.shape[0]
    h_ref = float(config["mesh"]["element_size"])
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
    mu_node[:nr] = float(config["friction"]["wheel_rail"])
    wheel_nodes = np.concatenate([rail.top_nodes, np.arange(nr, n)]).astype(np.int64)
    capture = float(sim["contact_capture"])
    skin = float(sim["contact_skin"])
    ext_tol = float(sim.get("contact_ext_tol", 0.25 * h_ref))
    coh_conn = solver.coh.conn
    # node-to-segment penalty as a pressure penalty (N/mm^3) on the node's free faces:
    # the whole penalty when all of the node's largest tributary length is exposed
    l_max = np.zeros(n)
    rail_seg = ct.rail_segments(rail.top_edges, 0)
    ct.tributary_lengths(nodes, rail_seg.nodes, np.ones(rail_seg.n, np.bool_), l_max)
    if pm is not None:
        l_max[nr:] = _max_tributary(nodes[nr:], pm.triangles)
    coef_seg = np.divide(penalty, l_max, out=np.zeros(n), where=l_max > 0)
    cd = ct.contact_data(
        node_class=node_class, segments=seg, contact_on=contact_on, mu_matrix=mu_matrix,
        capture=capture, ext_tol=ext_tol, skin=skin, n_cohesive=coh.shape[0],
        wheel_nodes=wheel_nodes, coef_node=penalty, mu_node=mu_node, coef_seg=coef_seg,
        k_master=penalty, damping_ratio=zeta,
        pickup_depth=(np.inf if sim["contact_pickup_depth"] is None
                      else float(sim["contact_pickup_depth"])),
        masters=int(sim["contact_masters_per_node"]),
        free_sides=bool(sim["contact_free_sides"]),
    )
    refresh_surfaces(nodes, coh_conn, np.zeros(coh.shape[0], np.bool_), cd)
    return cd


def _wheel_params(config: dict, sim: dict, operation: str) -> tuple:
    """:data:`WheelParams` from the config; ``slip_factor`` 0 in braking."""
    w = config["wheel"]
    ref = w["slip_reference_travel"]
    slip_factor = w["slip_rotation"] * w["radius"] / ref if operation == "traction" else 0.0
    return WheelParams(
        float(w["radius"]), float(sim["wheel_mass"]), float(w["load"]),
        float(sim["load_ramp_time"]), float(sim["preload_time"]), float(sim["accel_time"]),
        float(sim["wheel_speed"]), float(slip_factor), float(sim["preload_damping"]),
    )


def _areas(nodes, tri):
    p = nodes[tri]
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    return 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def initial_wheel_state(setup: WheelRailSetup) -> np.ndarray:
    ws = np.zeros(W_SIZE)
    ws[W_Y] = setup.wp.radius
    return ws
