r"""Verification of the bulk element and the explicit integrator.

Cases (physical parameters are keyword arguments, paper quartz by default:
``E = 63000`` MPa, ``nu = 0.22``, ``rho = 2.5e-9`` t/mm^3):

``patch``
    An affine displacement ``u = H X`` on an irregular gmsh disc (shared nodes,
    several colours). Checks: with the affine field on every node the internal
    force vanishes at every interior node (relative to the boundary forces, 1e-10);
    every element's Cauchy stress equals the stress of the same law evaluated
    independently from ``F = I + H`` with an SVD polar decomposition (1e-10);
    it equals small-strain plane-strain Hooke of ``sym(H)`` to first order (the
    difference is geometric, bounded by ``3 |H|``); and with ``u`` imposed on the
    boundary only, dynamic relaxation of the interior recovers ``H X`` (1e-8).
``rigid-rotation``
    A mesh rotated rigidly by 90 degrees (and translated) carries no stress
    (``max |sigma| < 1e-10 E``) and no nodal force; a pre-stretched mesh rotated
    rigidly carries the rotated stress (objectivity, 1e-10).
``wave-speed``
    A 1D-strain strip (y fixed on top and bottom) hit by a velocity step at its
    left end; the arrival of half the velocity at two stations gives the P-wave
    speed, compared with ``sqrt((lambda + 2 mu) / rho)`` (2 %), no viscosity.
``energy``
    Free vibration of a free disc started with a deformation-plus-spin velocity
    field, no viscosity: the total energy stays within 0.5 % over 10,000 steps.
``stable-increment``
    The estimated stable increment is below the exact critical increment
    ``2 / omega_max`` of the lumped-mass mesh (power iteration), and not far below.
"""

from __future__ import annotations

import math

import numpy as np

from sandrepro.elements import triangle as bk
from sandrepro.geometry.cohesive_insertion import insert_cohesive
from sandrepro.geometry.gmsh_session import gmsh_session, triangles_from_gmsh
from sandrepro.geometry.particles import mesh_ellipse
from sandrepro.geometry.triangle_mesh import orient_counterclockwise
from sandrepro.solver.integrator import initialize
from sandrepro.solver.model import Model
from sandrepro.solver.solver import Solver
from sandrepro.verify import check, register, result

QUARTZ = {"E": 63000.0, "nu": 0.22, "rho": 2.5e-9}


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------


def lame(E: float, nu: float) -> tuple[float, float]:
    """Plane-strain Lame constants (MPa)."""
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def reference_stress(F: np.ndarray, E: float, nu: float) -> np.ndarray:
    """Cauchy stress ``[xx, yy, xy, zz]`` (MPa) of the corotational law, via SVD.

    ``F = W S V^T``, ``R = W V^T``, ``U = V S V^T``, ``e = U - I``,
    ``T = lam tr(e) I + 2 mu e``, ``sigma = R T U R^T / det F``; independent of the
    closed-form polar decomposition in the kernel.
    """
    lam, mu = lame(E, nu)
    w, s, vt = np.linalg.svd(F)
    r = w @ vt
    u = vt.T @ np.diag(s) @ vt
    e = u - np.eye(2)
    t = lam * np.trace(e) * np.eye(2) + 2 * mu * e
    sig = r @ t @ u @ r.T / np.linalg.det(F)
    return np.array([sig[0, 0], sig[1, 1], sig[0, 1], lam * np.trace(e) / np.linalg.det(F)])


def boundary_nodes(triangles: np.ndarray) -> np.ndarray:
    """Nodes on edges that belong to one triangle only."""
    e = np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]],
                                triangles[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    return np.unique(uniq[count == 1])


def mesh_rectangle(length: float, height: float, size: float) -> tuple[np.ndarray, np.ndarray]:
    """Frontal-Delaunay triangle mesh of ``[0, length] x [-height/2, height/2]`` (mm)."""
    with gmsh_session("strip") as gmsh:
        gmsh.model.occ.addRectangle(0.0, -height / 2, 0.0, length, height)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMin", size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.model.mesh.generate(2)
        nodes, tri = triangles_from_gmsh(gmsh)
    return nodes, orient_counterclockwise(nodes, tri)


def bulk_arrays(nodes, triangles, E, nu, rho, thickness=1.0, b=(0.0, 0.0)):
    """Colour-ordered bulk arrays for direct kernel calls."""
    n = nodes.shape[0]
    order, ptr = bk.greedy_colouring(triangles, n)
    tri = np.ascontiguousarray(triangles[order])
    grad, area, length = bk.reference_geometry(nodes, tri)
    m = tri.shape[0]
    mid = np.zeros(m, np.int64)
    mats = np.array([[E, nu, rho]])
    visc = bk.viscosity_coefficients(length, mid, mats, np.full(m, rho), thickness, b[0], b[1])
    lt = np.array([bk.lame(E, nu)])
    return {"tri": tri, "order": order, "ptr": ptr, "grad": grad, "vol": area * thickness,
            "mid": mid, "lame": lt, "visc": visc, "area": area, "length": length}


def internal_force(arr, x, v=None):
    """Nodal internal force ``f_int`` (N, the negative of the force on the nodes)."""
    f = np.zeros_like(x)
    v = np.zeros_like(x) if v is None else v
    energy, _, _ = bk.internal_forces(x, v, arr["tri"], arr["grad"], arr["vol"], arr["mid"],
                                      arr["lame"], arr["visc"], arr["ptr"], f,
                                      np.zeros((arr["tri"].shape[0], 2)), 0.0)
    return -f, energy


def element_stress(arr, x):
    s, _, _ = bk.element_stress(x, arr["tri"], arr["grad"], arr["mid"], arr["lame"])
    return s


# ----------------------------------------------------------------------------
# patch
# ----------------------------------------------------------------------------


@register("patch")
def patch(E: float = QUARTZ["E"], nu: float = QUARTZ["nu"], rho: float = QUARTZ["rho"],
          diameter: float = 1.0, size: float = 0.2, strain: float = 1e-3) -> dict:
    """Uniform-strain patch test on an irregular disc mesh (see module docstring).

    Parameters
    ----------
    E, nu, rho : MPa, -, t/mm^3.
    diameter, size : disc diameter and element size, mm.
    strain : magnitude of the displacement gradient ``H`` (-).
    """
    nodes, tri = mesh_ellipse(diameter, diameter, size)
    arr = bulk_arrays(nodes, tri, E, nu, rho)
    H = strain * np.array([[1.0, 0.4], [-0.7, -0.6]])
    x = nodes + nodes @ H.T
    f, _ = internal_force(arr, x)
    bnd = boundary_nodes(tri)
    interior = np.setdiff1d(np.arange(nodes.shape[0]), bnd)
    f_scale = np.abs(f[bnd]).max()
    f_int = np.abs(f[interior]).max() / f_scale
    sig = element_stress(arr, x)
    ref = reference_stress(np.eye(2) + H, E, nu)
    err_exact = np.abs(sig - ref).max() / np.abs(ref).max()
    lam, mu = lame(E, nu)
    eps = 0.5 * (H + H.T)
    lin = np.array([lam * np.trace(eps) + 2 * mu * eps[0, 0], lam * np.trace(eps)
                    + 2 * mu * eps[1, 1], 2 * mu * eps[0, 1], lam * np.trace(eps)])
    err_lin = np.abs(sig - lin).max() / np.abs(lin).max()
    du_rel, iters = _dynamic_relaxation_patch(arr, nodes, H, bnd, interior, E, nu, rho)
    checks = [
        check("max interior nodal force / max boundary force", f_int, 0.0, 1e-10, absolute=True),
        check("max stress error vs SVD finite-strain reference (rel.)", err_exact, 0.0, 1e-10,
              absolute=True),
        check("max stress error vs small-strain Hooke (rel.)", err_lin, 0.0, 3 * strain,
              absolute=True),
        check("dynamic relaxation: max interior |u - H X| / max |H X|", du_rel, 0.0, 1e-8,
              absolute=True),
    ]
    return result("patch", checks, n_triangles=int(tri.shape[0]), n_interior=int(interior.size),
                  relaxation_iterations=iters)


def _dynamic_relaxation_patch(arr, nodes, H, bnd, interior, E, nu, rho, tol=1e-12,
                              max_iter=200000):
    """Relax the interior with the boundary held at ``H X``; returns the error and iterations.

    Damped explicit iteration with fictitious lumped masses ``m = rho A / 3`` and a
    damping chosen from the lowest mode estimate (Rayleigh quotient of the
    current residual); stops when the residual is ``tol`` times the boundary force.
    """
    n = nodes.shape[0]
    mass = bk.lumped_mass(arr["tri"], arr["area"], np.full(arr["tri"].shape[0], rho), 1.0, n)
    u_exact = nodes @ H.T
    x = nodes.copy()
    x[bnd] += u_exact[bnd]
    free = np.zeros(n, bool)
    free[interior] = True
    lam, mu = lame(E, nu)
    dt_e = arr["length"] / math.sqrt((lam + 2 * mu) / rho)
    dt = 0.5 * dt_e.min()
    f0, _ = internal_force(arr, nodes + u_exact)
    scale = np.abs(f0[bnd]).max()
    v = np.zeros_like(x)
    # critical damping of the lowest mode: omega_min ~ pi c / D
    c = 2 * math.pi * math.sqrt((lam + 2 * mu) / rho) / (np.ptp(nodes[:, 0]) + 1e-30)
    damp = 1.0 / (1.0 + c * dt)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        f, _ = internal_force(arr, x)
        res = np.abs(f[free]).max()
        if res < tol * scale:
            break
        a = -f / mass[:, None]
        v[free] = damp * (v[free] + dt * a[free])
        x[free] += dt * v[free]
    du = np.abs((x - nodes)[interior] - u_exact[interior]).max() / np.abs(u_exact).max()
    return float(du), it


# ----------------------------------------------------------------------------
# rigid rotation
# ----------------------------------------------------------------------------


@register("rigid-rotation")
def rigid_rotation(E: float = QUARTZ["E"], nu: float = QUARTZ["nu"], rho: float = QUARTZ["rho"],
                   diameter: float = 1.0, size: float = 0.1, angle_deg: float = 90.0,
                   stretch: float = 1e-3) -> dict:
    """Rigid rotation of a disc mesh: zero stress, zero force; objectivity of a pre-stretch."""
    nodes, tri = mesh_ellipse(diameter, diameter, size)
    arr = bulk_arrays(nodes, tri, E, nu, rho)
    th = math.radians(angle_deg)
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    shift = np.array([3.0, -2.0])
    x = nodes @ R.T + shift
    f, energy = internal_force(arr, x)
    sig = element_stress(arr, x)
    h = arr["length"].mean()
    # pre-stretched, then rotated: sigma(R F) = R sigma(F) R^T
    F = np.array([[1 + stretch, 0.3 * stretch], [0.1 * stretch, 1 - 0.5 * stretch]])
    s0 = element_stress(arr, nodes @ F.T)
    s1 = element_stress(arr, nodes @ (R @ F).T + shift)
    rotated = np.empty_like(s0)
    for k in range(s0.shape[0]):
        m0 = np.array([[s0[k, 0], s0[k, 2]], [s0[k, 2], s0[k, 1]]])
        m1 = R @ m0 @ R.T
        rotated[k] = [m1[0, 0], m1[1, 1], m1[0, 1], s0[k, 3]]
    obj = np.abs(s1 - rotated).max() / np.abs(s0).max()
    checks = [
        check("max |stress| / E after rigid rotation", np.abs(sig).max() / E, 0.0, 1e-10,
              absolute=True),
        check("max |nodal force| / (E h t)", np.abs(f).max() / (E * h), 0.0, 1e-10, absolute=True),
        check("strain energy / (E area)", energy / (E * arr["area"].sum()), 0.0, 1e-20,
              absolute=True),
        check("objectivity: max |sigma(RF) - R sigma(F) R^T| / max |sigma(F)|", obj, 0.0, 1e-10,
              absolute=True),
    ]
    return result("rigid-rotation", checks, angle_deg=angle_deg)


# ----------------------------------------------------------------------------
# wave speed
# ----------------------------------------------------------------------------


def _crossing_time(t: np.ndarray, signal: np.ndarray, level: float) -> float:
    """First time ``signal`` reaches ``level`` (linear interpolation), s."""
    above = np.flatnonzero(signal >= level)
    if above.size == 0:
        return float("nan")
    k = int(above[0])
    if k == 0:
        return float(t[0])
    s0, s1 = signal[k - 1], signal[k]
    return float(t[k - 1] + (level - s0) / (s1 - s0) * (t[k] - t[k - 1]))


@register("wave-speed")
def wave_speed(E: float = QUARTZ["E"], nu: float = QUARTZ["nu"], rho: float = QUARTZ["rho"],
               length: float = 20.0, height: float = 1.0, size: float = 0.1,
               velocity: float = 1000.0, stations: tuple[float, float] = (5.0, 15.0),
               tolerance: float = 0.02, subcycled_beyond: float | None = None,
               level: int = 2) -> dict:
    """P-wave speed in a 1D-strain strip (see module docstring).

    Parameters
    ----------
    length, height, size : strip length and height, element size, mm.
    velocity : imposed x-velocity of the left end, mm/s.
    stations : x positions (mm) where the arrival of ``velocity / 2`` is timed.
    subcycled_beyond : mm, optional. The nodes with ``x`` beyond it step at ``2^level``
        increments (multi-time-step integration, docs/solver.md), the increment being the
        safe one over ``2^level``: the far part runs at its own safe increment.
    """
    nodes, tri = mesh_rectangle(length, height, size)
    n = nodes.shape[0]
    tol = 1e-9 * max(length, height)
    fixed = np.zeros((n, 2), bool)
    fixed[np.abs(np.abs(nodes[:, 1]) - height / 2) < tol, 1] = True
    pres = np.zeros((n, 2), bool)
    vel = np.zeros((n, 2))
    left = np.abs(nodes[:, 0]) < tol
    pres[left, 0] = True
    vel[left, 0] = velocity
    fixed[left, 1] = True
    model = Model(nodes, tri, np.array([[E, nu, rho]]), fixed=fixed, prescribed=pres,
                  prescribed_velocity=vel, bulk_viscosity=(0.0, 0.0))
    solver = Solver(model)
    if subcycled_beyond is not None:
        node_level = np.where(nodes[:, 0] > subcycled_beyond, level, 0).astype(np.int64)
        solver = Solver(model, dt=solver.dt / 2 ** level, node_level=node_level)
    lam, mu = lame(E, nu)
    c_ref = math.sqrt((lam + 2 * mu) / rho)
    t_end = (stations[1] + 0.5 * (length - stations[1])) / c_ref
    bands = [np.flatnonzero(np.abs(nodes[:, 0] - s) < 0.75 * size) for s in stations]

    def probe(sv, st):
        v = sv.velocity(st)
        return {"station_velocity": np.array([v[b, 0].mean() for b in bands])}

    st = solver.initial_state()
    n_steps = int(math.ceil(t_end / solver.dt))
    hist = solver.run(st, n_steps, 1, callback=probe)
    t = hist["time"]
    sv = hist["station_velocity"]
    t1 = _crossing_time(t, sv[:, 0], 0.5 * velocity)
    t2 = _crossing_time(t, sv[:, 1], 0.5 * velocity)
    c = (stations[1] - stations[0]) / (t2 - t1)
    checks = [check("P-wave speed (mm/s), constrained modulus sqrt((lam+2mu)/rho)", c, c_ref,
                    tolerance)]
    return result("wave-speed", checks, dt=solver.dt, n_steps=n_steps,
                  n_triangles=int(tri.shape[0]), arrival_times=[t1, t2])


# ----------------------------------------------------------------------------
# energy conservation
# ----------------------------------------------------------------------------


def vibration_velocity(nodes: np.ndarray, amplitude: float, spin: float) -> np.ndarray:
    """Initial velocity (mm/s): a smooth deformation mode plus a rigid spin (rad/s)."""
    c = nodes.mean(axis=0)
    r = nodes - c
    scale = np.abs(r).max()
    v = np.empty_like(nodes)
    v[:, 0] = amplitude * (r[:, 0] / scale + 0.5 * (r[:, 1] / scale) ** 2)
    v[:, 1] = amplitude * (-0.8 * r[:, 1] / scale + 0.3 * r[:, 0] * r[:, 1] / scale**2)
    v[:, 0] += -spin * r[:, 1]
    v[:, 1] += spin * r[:, 0]
    return v


@register("energy")
def energy(E: float = QUARTZ["E"], nu: float = QUARTZ["nu"], rho: float = QUARTZ["rho"],
           diameter: float = 1.0, size: float = 0.1, steps: int = 10000,
           amplitude: float = 1e4, spin: float = 2e4, tolerance: float = 5e-3) -> dict:
    """Free vibration of a free disc without viscosity: energy conservation.

    Parameters
    ----------
    amplitude : velocity amplitude of the deformation mode, mm/s.
    spin : rigid angular velocity, rad/s (the disc turns by ``spin * t``).
    steps : number of steps.
    """
    nodes, tri = mesh_ellipse(diameter, diameter, size)
    model = Model(nodes, tri, np.array([[E, nu, rho]]), bulk_viscosity=(0.0, 0.0),
                  initial_velocity=vibration_velocity(nodes, amplitude, spin))
    solver = Solver(model)
    st = solver.initial_state()
    hist = solver.run(st, steps, max(1, steps // 200))
    e_tot = hist["kinetic"] + hist["strain"]
    drift = np.abs(e_tot - e_tot[0]).max() / e_tot[0]
    exchange = hist["strain"].max() / e_tot[0]
    checks = [
        check("max |E_total - E_total(0)| / E_total(0)", drift, 0.0, tolerance, absolute=True),
        check("energy balance error (driver's bookkeeping)", hist["balance_error"].max(), 0.0,
              tolerance, absolute=True),
    ]
    return result("energy", checks, steps=steps, dt=solver.dt,
                  rotation_rad=float(spin * steps * solver.dt),
                  max_strain_energy_fraction=float(exchange))


# ----------------------------------------------------------------------------
# stable increment
# ----------------------------------------------------------------------------


def critical_increment(solver, iterations: int = 500, seed: int = 0) -> float:
    """Exact critical increment ``2 / omega_max`` (s) of a prepared model.

    Power iteration on ``M^-1 K`` over the free dofs, with ``K u`` from every force
    kernel of the driver (bulk, cohesive, platens) at a small amplitude about the
    reference state (linearised; no damage is reached). Viscosity is not included.
    """
    m = solver.model
    rng = np.random.default_rng(seed)
    free = solver.inv_mass > 0
    mass = np.repeat(solver.mass[:, None], 2, axis=1)
    u = rng.standard_normal((m.n_nodes, 2)) * free
    eps = 1e-7 * max(1.0, np.abs(m.nodes).max())
    lam_est = 0.0
    st = solver.initial_state()
    for _ in range(iterations):
        u /= np.sqrt(np.sum(mass * u * u))
        st.x[:] = m.nodes + eps * u
        st.v[:] = 0.0
        initialize(solver.bulk, solver.bc, solver.coh, solver.pl, st.arrays(), st.acc, solver.dt)
        ku = -st.f / eps * free
        lam_est = float(np.sum(u * ku))  # Rayleigh quotient, u^T M u = 1
        u = ku / mass
    return 2.0 / math.sqrt(lam_est)


@register("stable-increment")
def stable_increment(E: float = QUARTZ["E"], nu: float = QUARTZ["nu"],
                     rho: float = QUARTZ["rho"], diameter: float = 1.0,
                     size: float = 0.1, cohesive: bool = True) -> dict:
    """The driver's stable increment against the exact critical increment of the mesh.

    Checked on the conforming disc (bulk only) and, with ``cohesive``, on the same
    disc with a cohesive element (paper law) on every interior edge. The used
    increment must be below the critical one; the estimate (before the safety
    factor) should not be far below it either (within 35 %).
    """
    nodes, tri = mesh_ellipse(diameter, diameter, size)
    meshes = {"bulk": (nodes, tri)}
    if cohesive:
        meshes["cohesive"] = insert_cohesive(nodes, tri)
    checks, extra = [], {}
    for name, mesh in meshes.items():
        model = Model.from_mesh(mesh, E, nu, rho, bulk_viscosity=(0.0, 0.0))
        solver = Solver(model)
        dt_crit = critical_increment(solver)
        checks.append(check(f"{name}: used increment / exact critical increment (in (0, 1])",
                            solver.dt / dt_crit, 0.5, 0.5, absolute=True))
        checks.append(check(f"{name}: stable estimate / exact critical increment",
                            solver.dt_stable / dt_crit, 1.0, 0.35))
        extra[name] = {"dt_critical": dt_crit, "dt_estimate": solver.dt_stable,
                       "dt_bulk": solver.dt_bulk, "dt_cohesive": solver.dt_cohesive,
                       "dt_used": solver.dt, "safety": solver.safety}
    return result("stable-increment", checks, **extra)
