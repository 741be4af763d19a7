"""Wheel-rail set-up: the prepared model, wheel and contact arrays of one case.

Units: mm, N, MPa, t, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sandrepro import contact as ct
from sandrepro.config import Case, get_case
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


#: Contacts a node may carry at once (wheel and two segments) in the stable-increment
#: estimate of the contact springs.
CONTACT_MULTIPLICITY = 3.0


#: The same for rail top nodes, masters of every fragment node copy piled on their two
#: segments. With 8 the braking runs' energy balance drifted off (the pile's springs
#: outran the increment; halving dt cured it); 64 keeps the increment and adds about 8 % to
#: the model mass, all in the rail's top row (measurements: docs/wheel_rail.md).
RAIL_CONTACT_MULTIPLICITY = 64.0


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
    added_mass_percent : mass added by mass scaling, % of the model's physical mass.
    added_mass_particle, added_mass_rail : mass added to each body (contact-spring and
        fixed mass scaling), over that body's physical mass (density x area x thickness):
        a fraction, 0 where nothing is added (and for the particle of a run without one).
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
    coef, l_max, k_max = _contact_springs(config, sim, rail, pm, nodes)
    mat_r = config["materials"]["rail"]
    mat_p = config["materials"]["particle"]
    rho = np.array([mat_r["density"], mat_p["density"]])
    target = sim.get("mass_scaling_dt")
    safety = float(sim["safety"])
    base_mass = np.zeros(n)
    np.add.at(base_mass, tri.ravel(), np.repeat(_areas(nodes, tri) * rho[mat_id] / 3.0, 3))
    material_rows, mat_id = _contact_mass_scaling(
        np.array([[mat_r["E"], mat_r["nu"], rho[0]], [mat_p["E"], mat_p["nu"], rho[1]]]),
        mat_id, tri, base_mass, k_max, target, safety)
    cp = config["cohesive"]
    model = Model(
        nodes, tri, material_rows, material_id=mat_id, cohesive=coh,
        cohesive_params=params_array(1.0, **{k: cp[k] for k in COHESIVE_KEYS}),
        cohesive_triangles=coh_tri, fixed=fixed,
        bulk_viscosity=tuple(sim["bulk_viscosity"]),
    )
    zeta = float(sim["contact_damping"])
    solver, dt_contact = _solver(model, k_max, zeta, safety, target)
    m0 = float(base_mass.sum())
    added = 100.0 * (float(solver.mass.sum()) - m0) / m0
    added_rail = added_mass_fraction(solver.mass[:nr], base_mass[:nr])
    added_particle = added_mass_fraction(solver.mass[nr:], base_mass[nr:])
    cd = _contact_data(config, sim, rail, pm, nodes, coh, solver, coef, l_max, zeta)
    return WheelRailSetup(
        config, case, solver, nr, mr,
        pm.triangles + nr if pm is not None else np.zeros((0, 3), np.int64),
        int(coh.shape[0]), _wheel_params(config, sim, operation), cd,
        rail.top_nodes.astype(np.int64), added, dt_contact, added_particle, added_rail,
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


def _contact_springs(config, sim, rail, pm, nodes):
    """Pressure penalty per node (N/mm^3), largest tributary length (mm), stiffest spring (N/mm).

    ``k_i = factor E / h_ref * l_i``: one pressure penalty for every node, from the
    softer material (a node-segment pair acts with the slave's stiffness on the
    master's nodes, so a stiffer rail node would overload the light particle nodes).
    """
    n = nodes.shape[0]
    nr = rail.n_nodes
    factor = float(sim["penalty_factor"])
    h_ref = float(config["mesh"]["element_size"])
    mat_r = config["materials"]["rail"]
    mat_p = config["materials"]["particle"]
    e_contact = min(mat_r["E"], mat_p["E"]) if pm is not None else mat_r["E"]
    coef = np.full(n, factor * e_contact / h_ref)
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
    return coef, l_max, k_max


def _solver(model: Model, k_max, zeta: float, safety: float, target) -> tuple[Solver, float]:
    """The solver at the increment the bulk and the contact springs allow, and the latter (s).

    A damped spring (ratio ``zeta``) is stable for ``dt <= (2 / omega) (sqrt(1 + zeta^2)
    - zeta)``. The wheel-rail runs keep the unfused update (``fuse_owned=False``).
    """
    probe = Solver(model, safety=safety, mass_scaling_dt=target, fuse_owned=False)
    mass = probe.mass
    sel = np.flatnonzero(k_max > 0)
    dt_contact = float(np.min(spring_stable_dt(mass[sel], k_max[sel]))) if sel.size else np.inf
    dt_contact *= math.sqrt(1.0 + zeta * zeta) - zeta
    dt = safety / math.sqrt(probe.dt_stable ** -2 + dt_contact ** -2)
    solver = Solver(model, safety=safety, dt=dt, mass_scaling_dt=target, fuse_owned=False)
    return solver, dt_contact


def _contact_data(config, sim, rail, pm, nodes, coh, solver, coef, l_max, zeta) -> tuple:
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
    # node-to-segment penalty: the cohesive normal stiffness (N/mm^3), so a face's
    # normal compression carries on unchanged when its cohesive element is deleted
    coef_seg = np.full(n, float(config["cohesive"]["k_n"]) * float(sim["segment_penalty_factor"]))
    # a particle node on the rail gets the wheel's pressure penalty (and the rail ranks
    # first among its candidates): the fragments there carry the Hertz pressure (~3 GPa),
    # which the fragment penalty k_n would let sink half an element deep
    k_class = np.ones((2, 2))
    k_class[ct.CLASS_PARTICLE, ct.CLASS_RAIL] = float(coef[-1]) / float(coef_seg[-1])
    cd = ct.contact_data(
        node_class=node_class, segments=seg, contact_on=contact_on, mu_matrix=mu_matrix,
        capture=capture, ext_tol=ext_tol, skin=skin, n_cohesive=coh.shape[0], k_class=k_class,
        wheel_nodes=wheel_nodes, coef_node=coef * l_max, mu_node=mu_node, coef_seg=coef_seg,
        damping_ratio=zeta,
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


def initial_wheel_state(setup: WheelRailSetup) -> np.ndarray:
    ws = np.zeros(W_SIZE)
    ws[W_Y] = setup.wp.radius
    return ws
