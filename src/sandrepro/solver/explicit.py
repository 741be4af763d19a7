r"""Explicit dynamics driver: central differences (velocity Verlet) with lumped mass.

Units: mm, N, MPa, t, s; energy mJ (N mm). Plane strain, thickness ``t`` (1 mm).

Structure
---------
* :class:`Model` -- what to solve: reference nodes, CPE3 triangles with a material
  table, cohesive elements (COH2D4 order) with their law parameters, boundary
  conditions (fixed dofs, prescribed velocities, constant nodal forces, all
  ramped by a smooth step) and rigid flat platens (frictionless penalty).
* :class:`Solver` -- the prepared, flat-array form of a model: colourings for a
  race-free parallel scatter, shape-function gradients, lumped (optionally
  mass-scaled) masses, the stable increment. ``Solver.initial_state()`` gives a
  :class:`State`; ``Solver.run(state, n_steps, output_every)`` advances it and
  records a :class:`sandrepro.solver.history.History`.
* :func:`run_steps` -- ONE ``numba.njit`` call that advances ``n_steps`` steps
  (no Python per step or per element). Each step is :func:`_step`: prescribed
  velocities, platen motion, :func:`_update_and_forces` (kick and drift of the
  nodes fused with the bulk forces of the triangles that own their nodes, then the
  other nodes and triangles, then :func:`_other_forces`: cohesive and contact),
  loads, reactions and the energy bookkeeping.

Adding contact (the next issue)
-------------------------------
All force kernels add *forces on the nodes* into one array ``f`` (the convention of
:mod:`sandrepro.elements.cohesive` and :mod:`sandrepro.contact`), so
``M a = f + f_ext``. A new contact kind is one more call in :func:`_other_forces`
after :func:`_plane_contact` with its own namedtuple of arrays (like :data:`Planes`)
passed through :func:`run_steps`, :func:`_step`, :func:`_update_and_forces` and
:func:`_forces`; the rigid platen
(:func:`_plane_contact`) is the template: it returns its stored penalty energy and
the force it puts on the body, and the work the (prescribed) rigid body does is
added to the external work with the trapezoidal rule in :func:`_step`.

Time integration (leapfrog form of central differences, step ``n -> n+1``)
-------------------------------------------------------------------------
::

    v^{n+1/2} = v^{n-1/2} + dt (f^n + f_ext^n) / m     (1/m = 0 on constrained dofs)
    x^{n+1}   = x^n + dt v^{n+1/2}
    f^{n+1}   = f(x^{n+1}, v^{n+1/2})                  (bulk viscosity uses v^{n+1/2})

The state holds ``x^n``, ``v^{n-1/2}`` and the total force ``f^n``; the whole-step
velocity is ``v^n = (v^{n-1/2} + v^{n+1/2}) / 2``. Fixed dofs have ``1/m = 0`` and
start at rest, so they never move. A prescribed dof gets the mid-step velocity
``v_p (D(t^{n+1}) - D(t^n)) / dt`` (``D`` the integral of the smooth-step amplitude),
so its displacement is exactly ``v_p D(t)``; its reaction is
``r^n = m (v^{n+1/2} - v^{n-1/2}) / dt - f^n``.

Energies
--------
``kinetic = sum m |v^n|^2 / 2`` and ``kinetic_cd = sum m v^{n-1/2} . v^{n+1/2} / 2``
(the kinetic energy of the exact discrete work identity); ``strain``, ``cohesive``
(recoverable) and ``contact`` (penalty) are state functions evaluated every step;
``fracture = sum(dissipated)``; ``viscous`` accumulates the trapezoidal work of the
viscous forces; ``external_work += (F^n + F^{n+1}) . dx / 2`` over loaded dofs,
prescribed dofs (reactions) and platens. ``total = kinetic_cd + strain + cohesive +
contact + fracture + viscous - external_work`` is constant; the reported error is
``|total - total(0)| / max(kinetic, strain, |external_work|, |total(0)|, tiny)``.
See docs/solver.md.
"""

from __future__ import annotations

import math
import time as _time
from collections import namedtuple
from dataclasses import dataclass, field

import numba
import numpy as np
from numba import prange

from sandrepro.elements import triangle as bk
from sandrepro.elements.cohesive import cohesive_forces, cohesive_stiffness_dt
from sandrepro.elements.triangle import FASTMATH

#: Default safety factor on the combined stable estimate. Measured against the exact
#: critical increment of the lumped-mass meshes (power iteration, verify case
#: ``stable-increment``, docs/solver.md): the estimate is 0.67-0.78 of it for bulk-only
#: meshes and 0.94-1.07 with cohesive elements everywhere, so 0.8 keeps the used
#: increment at or below 0.86 of the exact limit.
DEFAULT_SAFETY = 0.8
#: Abaqus/Explicit bulk-viscosity defaults (linear, quadratic).
DEFAULT_BULK_VISCOSITY = (0.06, 1.2)
#: Cohesive elements per parallel work item.
COHESIVE_CHUNK = 512
#: Models with fewer elements (triangles + cohesive) run on one thread by default:
#: a parallel region costs a few microseconds on an idle machine but a scheduler
#: time slice when the cores are shared (40 times slower measured on a loaded
#: 2-core machine for a 1,800-element disc).
PARALLEL_MIN_ELEMENTS = 20000
TINY = 1e-300

# Layout of the float64 accumulator ``acc`` carried through run_steps.
ACC_TIME = 0  # s
ACC_STEP = 1  # steps taken
ACC_W_EXT = 2  # mJ, work of external forces, reactions and platens
ACC_E_VISC = 3  # mJ, bulk-viscosity dissipation
ACC_E_STRAIN = 4  # mJ, bulk strain energy (last evaluation)
ACC_E_COH = 5  # mJ, cohesive recoverable energy (last evaluation)
ACC_E_CONTACT = 6  # mJ, penalty energy of the platens (last evaluation)
ACC_N_DELETED = 7  # cohesive elements deleted so far
ACC_SIZE = 8

# Flat-array bundles passed to the numba functions (numba supports namedtuples).
Bulk = namedtuple(
    "Bulk",
    "triangles grad vol material_id lame visc colour_ptr shared_ptr n_owned other_nodes "
    "inv_mass mass",
)
Boundary = namedtuple(
    "Boundary",
    "pres_dofs pres_vel load_dofs load_val ramp_time load_ramp_time",
)
Cohesive = namedtuple("Cohesive", "conn params chunk_ptr colour_chunk_ptr chunk_set")
Planes = namedtuple("Planes", "point normal velocity stiffness node_ptr nodes")
Arrays = namedtuple(
    "Arrays",
    "x v f history damage deleted dissipated reaction plane_force plane_disp visc_state",
)


# ----------------------------------------------------------------------------
# Amplitude
# ----------------------------------------------------------------------------


@numba.njit(cache=True)
def smooth_step(t, t_ramp):
    """Smooth-step amplitude ``A(t)``, its rate ``A'(t)`` (1/s) and integral ``D(t)`` (s).

    ``A = xi^3 (10 - 15 xi + 6 xi^2)`` with ``xi = t / t_ramp`` for ``t < t_ramp``,
    then 1 (Abaqus' SMOOTH STEP); ``t_ramp <= 0`` is a step (``A = 1``).
    ``D(t) = t_ramp (2.5 xi^4 - 3 xi^5 + xi^6)``, then ``t_ramp / 2 + (t - t_ramp)``.
    """
    if t_ramp <= 0.0 or t >= t_ramp:
        return 1.0, 0.0, t - 0.5 * t_ramp if t_ramp > 0.0 else t
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    xi = t / t_ramp
    xi2 = xi * xi
    amp = xi2 * xi * (10.0 - 15.0 * xi + 6.0 * xi2)
    rate = 30.0 * xi2 * (1.0 - xi) * (1.0 - xi) / t_ramp
    integral = t_ramp * xi2 * xi2 * (2.5 - 3.0 * xi + xi2)
    return amp, rate, integral


# ----------------------------------------------------------------------------
# Step pieces
# ----------------------------------------------------------------------------


@numba.njit(cache=True, parallel=True, fastmath=FASTMATH)
def _kick_drift(x, v, f, inv_mass, dt):
    """``v += dt f / m; x += dt v; f = 0`` for every dof (prange over nodes).

    ``1/m = 0`` on fixed and prescribed dofs, so their velocity is unchanged here.
    numpy equivalent: ``v += dt * f * inv_mass; x += dt * v; f[:] = 0``. Together
    with :func:`_forces` it is the unfused form of :func:`_update_and_forces`
    (used by :mod:`sandrepro.wheel_rail`).
    """
    for i in prange(x.shape[0]):
        vx = v[i, 0] + dt * f[i, 0] * inv_mass[i, 0]
        vy = v[i, 1] + dt * f[i, 1] * inv_mass[i, 1]
        v[i, 0] = vx
        v[i, 1] = vy
        x[i, 0] += dt * vx
        x[i, 1] += dt * vy
        f[i, 0] = 0.0
        f[i, 1] = 0.0


@numba.njit(cache=True, parallel=True, fastmath=FASTMATH)
def _kick_drift_nodes(x, v, f, inv_mass, dt, nodes):
    """``v += dt f / m; x += dt v; f = 0`` for ``nodes`` (those owned by no triangle).

    ``1/m = 0`` on fixed and prescribed dofs, so their velocity is unchanged here.
    numpy equivalent: ``v[nodes] += dt * f[nodes] * inv_mass[nodes];
    x[nodes] += dt * v[nodes]; f[nodes] = 0``.
    """
    for q in prange(nodes.shape[0]):
        i = nodes[q]
        vx = v[i, 0] + dt * f[i, 0] * inv_mass[i, 0]
        vy = v[i, 1] + dt * f[i, 1] * inv_mass[i, 1]
        v[i, 0] = vx
        v[i, 1] = vy
        x[i, 0] += dt * vx
        x[i, 1] += dt * vy
        f[i, 0] = 0.0
        f[i, 1] = 0.0


@numba.njit(cache=True, parallel=True)
def _cohesive(x, coh, st):
    """Cohesive forces by colour; chunks of one colour share no node (race-free)."""
    energy = 0.0
    newly = 0
    cp = coh.chunk_ptr
    ccp = coh.colour_chunk_ptr
    conn = coh.conn
    params = coh.params
    chunk_set = coh.chunk_set
    f = st.f
    deleted = st.deleted
    history = st.history
    damage = st.damage
    dissipated = st.dissipated
    for col in range(ccp.shape[0] - 1):
        for ch in prange(ccp[col], ccp[col + 1]):
            s = cp[ch]
            e = cp[ch + 1]
            en, nd = cohesive_forces(x, conn[s:e], deleted[s:e], history[s:e], damage[s:e],
                                     params[chunk_set[ch]], f, dissipated[s:e])
            energy += en
            newly += nd
    return energy, newly


@numba.njit(cache=True)
def _plane_contact(x, pl, st):
    """Frictionless penalty of rigid flat platens against their candidate nodes.

    A node ``i`` of platen ``p`` has the gap ``g = (x_i - c_p) . n_p`` (``c_p`` the
    platen's current point, ``n_p`` its unit normal pointing into the body);
    ``g < 0`` gives the force ``-k_p g n_p`` on the node and the energy
    ``k_p g^2 / 2``. Writes the force each platen puts on the body into
    ``st.plane_force``; returns the penalty energy (mJ).
    """
    energy = 0.0
    f = st.f
    for p in range(pl.stiffness.shape[0]):
        cx = pl.point[p, 0] + st.plane_disp[p, 0]
        cy = pl.point[p, 1] + st.plane_disp[p, 1]
        nx = pl.normal[p, 0]
        ny = pl.normal[p, 1]
        k = pl.stiffness[p]
        fx = 0.0
        fy = 0.0
        for q in range(pl.node_ptr[p], pl.node_ptr[p + 1]):
            i = pl.nodes[q]
            g = (x[i, 0] - cx) * nx + (x[i, 1] - cy) * ny
            if g < 0.0:
                fn = -k * g
                f[i, 0] += fn * nx
                f[i, 1] += fn * ny
                fx += fn * nx
                fy += fn * ny
                energy += 0.5 * k * g * g
        st.plane_force[p, 0] = fx
        st.plane_force[p, 1] = fy
    return energy


@numba.njit(cache=True)
def _forces(bulk, coh, pl, st, acc, dt):
    """All forces on the nodes at the current ``st.x`` (``st.v`` for the viscosity).

    ``st.f`` must be zero on entry; ``dt`` is the increment since the previous call
    (0 for the first). Stores the state-function energies in ``acc`` and returns
    the trapezoidal viscous work of the step (mJ).
    """
    e_strain, _, visc_work = bk.internal_forces(st.x, st.v, bulk.triangles, bulk.grad,
                                                bulk.vol, bulk.material_id, bulk.lame,
                                                bulk.visc, bulk.colour_ptr, st.f,
                                                st.visc_state, dt)
    return _other_forces(coh, pl, st, acc, e_strain, visc_work)


@numba.njit(cache=True)
def _update_and_forces(bulk, coh, pl, st, acc, dt):
    """Kick-drift of every dof and all forces at the new positions (one time step).

    Owned triangles: fused update + forces (:func:`bulk_kernels.owned_update_and_forces`);
    the other nodes: :func:`_kick_drift_nodes`, then the shared-node triangles by
    colour. Prescribed velocities must be set in ``st.v`` beforehand.
    """
    x = st.x
    v = st.v
    f = st.f
    e1, _, w1 = bk.owned_update_and_forces(x, v, f, bulk.inv_mass, dt, bulk.triangles,
                                           bulk.grad, bulk.vol, bulk.material_id, bulk.lame,
                                           bulk.visc, bulk.n_owned, st.visc_state)
    _kick_drift_nodes(x, v, f, bulk.inv_mass, dt, bulk.other_nodes)
    e2, _, w2 = bk.internal_forces(x, v, bulk.triangles, bulk.grad, bulk.vol,
                                   bulk.material_id, bulk.lame, bulk.visc, bulk.shared_ptr,
                                   f, st.visc_state, dt)
    return _other_forces(coh, pl, st, acc, e1 + e2, w1 + w2)


@numba.njit(cache=True)
def _other_forces(coh, pl, st, acc, e_strain, visc_work):
    """Cohesive and contact forces (added to ``st.f``); energies into ``acc``."""
    e_coh, newly = _cohesive(st.x, coh, st)
    e_contact = _plane_contact(st.x, pl, st)
    # (further contact kinds go here, adding into st.f)
    acc[ACC_E_STRAIN] = e_strain
    acc[ACC_E_COH] = e_coh
    acc[ACC_E_CONTACT] = e_contact
    acc[ACC_N_DELETED] += newly
    return visc_work


@numba.njit(cache=True)
def _step(dt, bulk, bc, coh, pl, st, acc):
    """Advance one step ``n -> n+1`` (leapfrog form of the module docstring).

    On entry ``st.v`` is ``v^{n-1/2}`` and ``st.f`` the total force at ``x^n`` (loads
    included); on exit ``st.v = v^{n+1/2}``, ``st.f`` the force at ``x^{n+1}``.
    """
    v = st.v
    f = st.f
    t0 = acc[ACC_TIME]
    t1 = t0 + dt
    _, _, int0 = smooth_step(t0, bc.ramp_time)
    _, _, int1 = smooth_step(t1, bc.ramp_time)
    _, _, int2 = smooth_step(t1 + dt, bc.ramp_time)
    lamp0, _, _ = smooth_step(t0, bc.load_ramp_time)
    lamp1, _, _ = smooth_step(t1, bc.load_ramp_time)
    dint = int1 - int0
    # 1. prescribed dofs (1/m = 0): the mid-step velocity that gives the exact
    #    displacement increment of the ramped velocity, set before the drift
    pd = bc.pres_dofs
    for q in range(pd.shape[0]):
        v[pd[q] // 2, pd[q] % 2] = bc.pres_vel[q] * dint / dt
    # 2. platens move; first half of their trapezoidal work
    work = 0.0
    for p in range(pl.stiffness.shape[0]):
        dx = pl.velocity[p, 0] * dint
        dy = pl.velocity[p, 1] * dint
        st.plane_disp[p, 0] += dx
        st.plane_disp[p, 1] += dy
        work += 0.5 * (st.plane_force[p, 0] * dx + st.plane_force[p, 1] * dy)
    acc[ACC_TIME] = t1
    # 3. kick and drift of every dof, forces at x^{n+1} (viscosity with v^{n+1/2})
    acc[ACC_E_VISC] += _update_and_forces(bulk, coh, pl, st, acc, dt)
    # 4. external work (trapezoidal) over dx = dt v^{n+1/2}
    for p in range(pl.stiffness.shape[0]):
        work += 0.5 * (st.plane_force[p, 0] * pl.velocity[p, 0]
                       + st.plane_force[p, 1] * pl.velocity[p, 1]) * dint
    ld = bc.load_dofs
    for q in range(ld.shape[0]):
        i = ld[q] // 2
        c = ld[q] % 2
        work += 0.5 * (lamp0 + lamp1) * bc.load_val[q] * dt * v[i, c]
        f[i, c] += lamp1 * bc.load_val[q]
    for q in range(pd.shape[0]):
        i = pd[q] // 2
        c = pd[q] % 2
        # reaction consistent with the discrete update: m (v^{n+3/2} - v^{n+1/2}) / dt - f
        r_new = bulk.mass[i] * bc.pres_vel[q] * ((int2 - int1) - dint) / (dt * dt) - f[i, c]
        work += 0.5 * (st.reaction[q] + r_new) * dt * v[i, c]
        st.reaction[q] = r_new
    acc[ACC_W_EXT] += work
    acc[ACC_STEP] += 1.0


@numba.njit(cache=True)
def run_steps(n_steps, dt, bulk, bc, coh, pl, st, acc):
    """Advance ``n_steps`` central-difference steps of size ``dt`` (s) in one call.

    Parameters
    ----------
    n_steps : int
    dt : float, s.
    bulk, bc, coh, pl : :data:`Bulk`, :data:`Boundary`, :data:`Cohesive`, :data:`Planes`
        Flat arrays of the prepared model (:class:`Solver`).
    st : :data:`Arrays`
        State arrays, updated in place (``st.v`` holds the mid-step velocity).
    acc : (ACC_SIZE,) float64
        Time, step count and energy accumulators, updated in place.
    """
    for _ in range(n_steps):
        _step(dt, bulk, bc, coh, pl, st, acc)


@numba.njit(cache=True)
def initialize(bulk, bc, coh, pl, st, acc, dt):
    """Forces at the current state; ``st.v`` holds the whole-step velocity on entry.

    Zeroes ``st.f``, evaluates the forces (viscosity with ``st.v``), adds the loads
    and sets the reactions (with the increment ``dt`` the run will use) and the
    velocities of the prescribed dofs.
    """
    f = st.f
    for i in range(f.shape[0]):
        f[i, 0] = 0.0
        f[i, 1] = 0.0
    t = acc[ACC_TIME]
    amp, _, d0 = smooth_step(t, bc.ramp_time)
    _, _, dm = smooth_step(t - dt, bc.ramp_time)
    _, _, dp = smooth_step(t + dt, bc.ramp_time)
    lamp, _, _ = smooth_step(t, bc.load_ramp_time)
    pd = bc.pres_dofs
    for q in range(pd.shape[0]):
        st.v[pd[q] // 2, pd[q] % 2] = bc.pres_vel[q] * amp
    _forces(bulk, coh, pl, st, acc, 0.0)
    for q in range(pd.shape[0]):
        i = pd[q] // 2
        c = pd[q] % 2
        st.reaction[q] = bulk.mass[i] * bc.pres_vel[q] * ((dp - d0) - (d0 - dm)) / (dt * dt) \
            - f[i, c]
    ld = bc.load_dofs
    for q in range(ld.shape[0]):
        f[ld[q] // 2, ld[q] % 2] += lamp * bc.load_val[q]


# ----------------------------------------------------------------------------
# Python side
# ----------------------------------------------------------------------------


@dataclass
class RigidPlane:
    """A rigid flat platen in frictionless penalty contact with some nodes.

    Attributes
    ----------
    point : (2,) a point of the plane at t = 0, mm.
    normal : (2,) normal pointing into the body (normalised here).
    nodes : node indices that may touch it.
    stiffness : penalty per node, N/mm.
    velocity : (2,) platen velocity at full amplitude, mm/s (ramped like the
        prescribed velocities).
    """

    point: np.ndarray
    normal: np.ndarray
    nodes: np.ndarray
    stiffness: float
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))


@dataclass
class Model:
    """An explicit model over flat arrays (units mm, N, MPa, t, s).

    Attributes
    ----------
    nodes : (n, 2) reference coordinates, mm.
    triangles : (m, 3) CPE3 connectivity, counter-clockwise.
    materials : (n_mat, 3) rows ``[E (MPa), nu (-), rho (t/mm^3)]``.
    material_id : (m,) row of ``materials`` per triangle (default all 0).
    cohesive : (k, 4) COH2D4 connectivity (may be empty).
    cohesive_params : (8,) or (9,) ``[k_n, k_s, N_max, S_max, G_n, G_s, eta, t]``
        (:func:`sandrepro.materials.traction_separation.params_array`), or one such row per cohesive
        set, (n_sets, 8 or 9).
    cohesive_set : (k,) row of ``cohesive_params`` for each cohesive element
        (default all 0).
    cohesive_triangles : (k, 2) triangles on either side (outputs only), optional.
    thickness : out-of-plane thickness, mm.
    fixed : (n, 2) bool, dofs held at zero displacement.
    prescribed : (n, 2) bool, dofs with a prescribed velocity.
    prescribed_velocity : (n, 2) the velocity at full amplitude, mm/s.
    external_force : (n, 2) constant nodal forces at full amplitude, N.
    ramp_time : s, smooth-step rise of prescribed velocities and platen velocities
        (0 = step).
    load_ramp_time : s, smooth-step rise of the external forces (0 = step).
    bulk_viscosity : ``(b1, b2)``, linear and quadratic coefficients (Abaqus
        defaults 0.06, 1.2; ``(0, 0)`` switches it off).
    planes : rigid platens.
    initial_velocity : (n, 2) mm/s, optional.
    """

    nodes: np.ndarray
    triangles: np.ndarray
    materials: np.ndarray
    material_id: np.ndarray | None = None
    cohesive: np.ndarray | None = None
    cohesive_params: np.ndarray | None = None
    cohesive_set: np.ndarray | None = None
    cohesive_triangles: np.ndarray | None = None
    thickness: float = 1.0
    fixed: np.ndarray | None = None
    prescribed: np.ndarray | None = None
    prescribed_velocity: np.ndarray | None = None
    external_force: np.ndarray | None = None
    ramp_time: float = 0.0
    load_ramp_time: float = 0.0
    bulk_viscosity: tuple[float, float] = DEFAULT_BULK_VISCOSITY
    planes: list[RigidPlane] = field(default_factory=list)
    initial_velocity: np.ndarray | None = None

    def __post_init__(self):
        self.nodes = np.ascontiguousarray(self.nodes, dtype=np.float64)[:, :2].copy()
        n = self.nodes.shape[0]
        self.triangles = np.ascontiguousarray(self.triangles, dtype=np.int64)
        m = self.triangles.shape[0]
        self.materials = np.atleast_2d(np.asarray(self.materials, dtype=np.float64))
        if self.material_id is None:
            self.material_id = np.zeros(m, dtype=np.int64)
        self.material_id = np.ascontiguousarray(self.material_id, dtype=np.int64)
        if self.cohesive is None:
            self.cohesive = np.zeros((0, 4), dtype=np.int64)
        self.cohesive = np.ascontiguousarray(self.cohesive, dtype=np.int64).reshape(-1, 4)
        if self.cohesive_params is None:
            from sandrepro.materials.traction_separation import params_array

            self.cohesive_params = params_array(thickness=self.thickness)
        self.cohesive_params = np.asarray(self.cohesive_params, dtype=np.float64)
        if self.cohesive_set is None:
            self.cohesive_set = np.zeros(self.cohesive.shape[0], dtype=np.int64)
        self.cohesive_set = np.ascontiguousarray(self.cohesive_set, dtype=np.int64)
        n_sets = 1 if self.cohesive_params.ndim == 1 else self.cohesive_params.shape[0]
        cs = self.cohesive_set
        if cs.shape != (self.cohesive.shape[0],) or (
                cs.size and not 0 <= cs.min() <= cs.max() < n_sets):
            raise ValueError("cohesive_set must give a row of cohesive_params per element")
        for name in ("fixed", "prescribed"):
            val = getattr(self, name)
            setattr(self, name, np.zeros((n, 2), bool) if val is None else np.asarray(val, bool))
        for name in ("prescribed_velocity", "external_force", "initial_velocity"):
            val = getattr(self, name)
            setattr(self, name, np.zeros((n, 2)) if val is None
                    else np.asarray(val, dtype=np.float64).reshape(n, 2))
        if (self.fixed & self.prescribed).any():
            raise ValueError("a dof is both fixed and prescribed")
        if self.material_id.max(initial=0) >= self.materials.shape[0]:
            raise ValueError("material_id refers to a missing material")

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def n_cohesive(self) -> int:
        return int(self.cohesive.shape[0])

    @classmethod
    def from_mesh(cls, mesh, E: float = 63000.0, nu: float = 0.22, rho: float = 2.5e-9,
                  cohesive: bool = True, **kwargs) -> Model:
        """Model of one material on a :class:`~sandrepro.geometry.cohesive_insertion.CohesiveMesh`.

        Parameters
        ----------
        mesh : CohesiveMesh, or a ``(nodes, triangles)`` tuple (no cohesive elements).
        E, nu, rho : MPa, -, t/mm^3 (paper quartz by default).
        cohesive : keep the mesh's cohesive elements.
        kwargs : further :class:`Model` fields.
        """
        if isinstance(mesh, tuple):
            nodes, tri = mesh
            return cls(nodes, tri, np.array([[E, nu, rho]]), **kwargs)
        return cls(mesh.nodes, mesh.triangles, np.array([[E, nu, rho]]),
                   cohesive=mesh.cohesive if cohesive else None,
                   cohesive_triangles=mesh.cohesive_triangles if cohesive else None,
                   **kwargs)


@dataclass
class State:
    """Solution state (internal element order of the :class:`Solver`).

    Attributes
    ----------
    x : (n, 2) positions at the current step, mm.
    v : (n, 2) mid-step velocity ``v^{n-1/2}`` (leapfrog), mm/s; the whole-step
        velocity is :meth:`Solver.velocity`.
    f : (n, 2) total nodal force at ``x`` (internal, contact and loads), N.
    dt : the increment ``v`` was staggered with, s.
    history, damage : (k, 2) cohesive history opening (mm) and damage (-).
    deleted : (k,) bool, deleted cohesive elements.
    dissipated : (k,) fracture energy per cohesive element, mJ.
    reaction : (p,) reactions of the prescribed dofs, N.
    plane_force, plane_disp : (n_planes, 2) force on the body (N) and platen
        displacement (mm).
    visc_state : (m, 2) ``[q t, A]`` of each triangle at the last force evaluation
        (for the trapezoidal viscous work).
    acc : (ACC_SIZE,) time, step count and energy accumulators.
    e_total0 : total energy at the start, mJ.
    """

    x: np.ndarray
    v: np.ndarray
    f: np.ndarray
    history: np.ndarray
    damage: np.ndarray
    deleted: np.ndarray
    dissipated: np.ndarray
    reaction: np.ndarray
    plane_force: np.ndarray
    plane_disp: np.ndarray
    visc_state: np.ndarray
    acc: np.ndarray
    dt: float = 0.0
    e_total0: float = 0.0

    @property
    def time(self) -> float:
        return float(self.acc[ACC_TIME])

    @property
    def step(self) -> int:
        return int(self.acc[ACC_STEP])

    def arrays(self) -> Arrays:
        return Arrays(self.x, self.v, self.f, self.history, self.damage, self.deleted,
                      self.dissipated, self.reaction, self.plane_force, self.plane_disp,
                      self.visc_state)


@dataclass
class MassScaling:
    """Result of fixed mass scaling: ``factor`` per triangle, added mass (t and %)."""

    target_dt: float
    factor: np.ndarray
    added_mass: float
    added_percent: float
    n_scaled: int


def _chunks(ptr: np.ndarray, sets: np.ndarray, size: int):
    """Split each colour block into chunks of at most ``size`` elements of one set.

    ``sets`` is the set of each element, sorted within each colour block. Returns
    chunk boundaries, the first chunk of each colour and the set of each chunk.
    """
    bounds = [0]
    colour_chunks = [0]
    chunk_set = []
    for c in range(ptr.shape[0] - 1):
        s, e = int(ptr[c]), int(ptr[c + 1])
        cuts = [s] + [s + int(i) + 1 for i in np.flatnonzero(np.diff(sets[s:e]))] + [e]
        for a, b in zip(cuts[:-1], cuts[1:]):
            for lo in range(a, b, size):
                bounds.append(min(lo + size, b))
                chunk_set.append(int(sets[a]))
        colour_chunks.append(len(bounds) - 1)
    return (np.asarray(bounds, np.int64), np.asarray(colour_chunks, np.int64),
            np.asarray(chunk_set, np.int64))


def _params_table(params: np.ndarray) -> np.ndarray:
    """Cohesive parameters as (n_sets, 9), the deletion threshold filled in."""
    from sandrepro.elements.cohesive import DAMAGE_DELETE

    p = np.atleast_2d(np.asarray(params, dtype=np.float64))
    if p.shape[1] == 8:
        p = np.hstack([p, np.full((p.shape[0], 1), DAMAGE_DELETE)])
    return np.ascontiguousarray(p)


class Solver:
    """A :class:`Model` prepared for :func:`run_steps`.

    Parameters
    ----------
    model : Model
    safety : float
        Safety factor on the estimated stable increment (default
        :data:`DEFAULT_SAFETY`).
    dt : float, optional
        Time increment (s); default ``safety * dt_estimate``. A larger value than the
        stable estimate raises unless ``allow_unstable``.
    threads : int, optional
        numba threads for :meth:`advance`; default 1 below
        :data:`PARALLEL_MIN_ELEMENTS` elements, else the current numba setting.
    mass_scaling_dt : float, optional
        Target increment (s) for fixed mass scaling: every triangle whose
        ``safety * dt_e`` is below it gets its density scaled by
        ``(target / (safety dt_e))^2``; if the cohesive or contact springs still
        limit, all densities are scaled uniformly until they do not.

    Attributes
    ----------
    dt_bulk, dt_cohesive, dt_contact : float
        Stable estimates (s) of the triangles (``min_e L_e / c_d`` with the
        bulk-viscosity factor), of the cohesive springs and of the platens.
    dt_stable : float
        Combined estimate ``(dt_bulk^-2 + dt_cohesive^-2 + dt_contact^-2)^-1/2``
        (the frequencies of the element, cohesive and contact springs meeting at a
        node add in square), before the safety factor.
    dt : float
        The increment used.
    mass_scaling : MassScaling or None
    """

    def __init__(self, model: Model, safety: float = DEFAULT_SAFETY, dt: float | None = None,
                 mass_scaling_dt: float | None = None, allow_unstable: bool = False,
                 threads: int | None = None):
        self.model = model
        self.threads = threads
        self.safety = float(safety)
        n = model.n_nodes
        t = float(model.thickness)
        b1, b2 = (float(b) for b in model.bulk_viscosity)
        # colour the triangles and cohesive elements (stable order within a colour)
        self.tri_order, tri_ptr, other_nodes = bk.order_triangles(model.triangles, n)
        self.coh_order, coh_ptr = bk.greedy_colouring(model.cohesive, n)
        for c in range(coh_ptr.size - 1):  # sets contiguous within each colour
            blk = self.coh_order[coh_ptr[c]:coh_ptr[c + 1]]
            self.coh_order[coh_ptr[c]:coh_ptr[c + 1]] = blk[
                np.argsort(model.cohesive_set[blk], kind="stable")]
        self.coh_params = _params_table(model.cohesive_params)
        tri = model.triangles[self.tri_order]
        mat_id = model.material_id[self.tri_order]
        grad, area, length = bk.reference_geometry(model.nodes, tri)
        if (area <= 0).any():
            raise ValueError(f"{int((area <= 0).sum())} triangles have non-positive area")
        self.area = area
        self.length = length
        rho = model.materials[mat_id, 2].copy()
        self.density = rho
        self.mass_scaling = None
        dt_e = bk.stable_increments(length, mat_id, model.materials, rho, b1)
        coh = np.ascontiguousarray(model.cohesive[self.coh_order])
        mass = bk.lumped_mass(tri, area, rho, t, n)
        if mass_scaling_dt is not None:
            target = float(mass_scaling_dt)
            factor = np.maximum(1.0, (target / (self.safety * dt_e)) ** 2)
            for _ in range(20):
                rho = model.materials[mat_id, 2] * factor
                mass = bk.lumped_mass(tri, area, rho, t, n)
                dt_e = bk.stable_increments(length, mat_id, model.materials, rho, b1)
                est = self._combined(dt_e, coh, mass, model)
                if self.safety * est >= target * (1 - 1e-9):
                    break
                factor = factor * (target / (self.safety * est)) ** 2 * (1 + 1e-6)
            m0 = float(bk.lumped_mass(tri, area, model.materials[mat_id, 2], t, n).sum())
            self.density = rho
            self.mass_scaling = MassScaling(target, factor, float(mass.sum()) - m0,
                                            100.0 * (float(mass.sum()) - m0) / m0,
                                            int((factor > 1.0).sum()))
        self.dt_bulk = float(dt_e.min()) if dt_e.size else np.inf
        self.dt_cohesive = self._cohesive_dt(coh, mass)
        self.dt_contact = self._contact_dt(mass, model)
        self.dt_stable = 1.0 / math.sqrt(self.dt_bulk ** -2 + self.dt_cohesive ** -2
                                         + self.dt_contact ** -2)
        if dt is None:
            dt = self.safety * self.dt_stable
        elif dt > self.dt_stable and not allow_unstable:
            raise ValueError(f"dt = {dt:.4g} s exceeds the stable estimate {self.dt_stable:.4g} s")
        self.dt = float(dt)
        self.mass = mass
        inv_mass = np.repeat((1.0 / mass)[:, None], 2, axis=1)
        inv_mass[model.fixed | model.prescribed] = 0.0
        self.inv_mass = inv_mass
        lame = np.array([bk.lame(E, nu) for E, nu in model.materials[:, :2]]).reshape(-1, 2)
        visc = bk.viscosity_coefficients(length, mat_id, model.materials, rho, t, b1, b2)
        self.bulk = Bulk(tri, grad, area * t, mat_id, lame, visc, tri_ptr, tri_ptr[1:].copy(),
                         int(tri_ptr[1]), other_nodes, inv_mass, mass)
        pres = np.flatnonzero(model.prescribed.ravel()).astype(np.int64)
        loads = np.flatnonzero((model.external_force.ravel() != 0)
                               & ~model.fixed.ravel() & ~model.prescribed.ravel())
        self.bc = Boundary(pres, model.prescribed_velocity.ravel()[pres].copy(),
                           loads.astype(np.int64), model.external_force.ravel()[loads].copy(),
                           float(model.ramp_time), float(model.load_ramp_time))
        chunk_ptr, colour_chunk, chunk_set = _chunks(
            coh_ptr, model.cohesive_set[self.coh_order], COHESIVE_CHUNK)
        self.coh = Cohesive(coh, self.coh_params, chunk_ptr, colour_chunk, chunk_set)
        planes = model.planes
        node_ptr = np.zeros(len(planes) + 1, np.int64)
        node_ptr[1:] = np.cumsum([len(p.nodes) for p in planes])
        self.pl = Planes(
            np.array([p.point for p in planes], np.float64).reshape(-1, 2),
            np.array([np.asarray(p.normal, float) / np.linalg.norm(p.normal) for p in planes],
                     np.float64).reshape(-1, 2),
            np.array([p.velocity for p in planes], np.float64).reshape(-1, 2),
            np.array([p.stiffness for p in planes], np.float64),
            node_ptr,
            np.concatenate([np.asarray(p.nodes, np.int64) for p in planes])
            if planes else np.zeros(0, np.int64),
        )
        self.n_owned_triangles = int(tri_ptr[1])
        self.n_tri_colours = int(tri_ptr.size - 2)  # colours of the shared-node triangles
        self.n_coh_colours = int(coh_ptr.size - 1)
        self.timing = {"bulk": 0.0, "cohesive": 0.0, "run": 0.0}

    # -- stable increment --------------------------------------------------------
    def _combined(self, dt_e, coh, mass, model) -> float:
        db = float(dt_e.min()) if dt_e.size else np.inf
        dc = self._cohesive_dt(coh, mass)
        dp = self._contact_dt(mass, model)
        return 1.0 / math.sqrt(db ** -2 + dc ** -2 + dp ** -2)

    def _cohesive_dt(self, coh, mass) -> float:
        sets = self.model.cohesive_set[self.coh_order]
        dt = np.inf
        for k in np.unique(sets):
            dt = min(dt, float(cohesive_stiffness_dt(self.model.nodes, coh[sets == k], mass,
                                                     self.coh_params[k])))
        return dt

    @staticmethod
    def _contact_dt(mass, model) -> float:
        dt = np.inf
        for p in model.planes:
            if len(p.nodes) and p.stiffness > 0:
                dt = min(dt, 2.0 * math.sqrt(float(mass[np.asarray(p.nodes)].min()) / p.stiffness))
        return dt

    # -- state -------------------------------------------------------------------
    def initial_state(self) -> State:
        """State at t = 0: reference positions, initial velocities, forces evaluated."""
        m = self.model
        n, k = m.n_nodes, m.n_cohesive
        st = State(
            x=m.nodes.copy(), v=m.initial_velocity.copy(), f=np.zeros((n, 2)),
            history=np.zeros((k, 2)), damage=np.zeros((k, 2)), deleted=np.zeros(k, np.bool_),
            dissipated=np.zeros(k), reaction=np.zeros(self.bc.pres_dofs.size),
            plane_force=np.zeros((len(m.planes), 2)), plane_disp=np.zeros((len(m.planes), 2)),
            visc_state=np.zeros((m.n_triangles, 2)), acc=np.zeros(ACC_SIZE),
        )
        st.v[m.fixed] = 0.0
        initialize(self.bulk, self.bc, self.coh, self.pl, st.arrays(), st.acc, self.dt)
        # stagger: v^{-1/2} = v^0 - dt/2 a^0 (constrained dofs have 1/m = 0)
        st.v -= 0.5 * self.dt * st.f * self.inv_mass
        pd = self.bc.pres_dofs
        if pd.size:
            d0 = smooth_step(0.0, self.bc.ramp_time)[2]
            dm = smooth_step(-self.dt, self.bc.ramp_time)[2]
            st.v.reshape(-1)[pd] = self.bc.pres_vel * (d0 - dm) / self.dt
        st.dt = self.dt
        e = self.energies(st)
        st.e_total0 = e["kinetic_cd"] + e["strain"] + e["cohesive"] + e["contact"]
        return st

    def half_step_velocities(self, st: State) -> tuple[np.ndarray, np.ndarray]:
        """``(v^{n-1/2}, v^{n+1/2})`` at the current step ``n`` (mm/s)."""
        v_plus = st.v + st.dt * st.f * self.inv_mass
        pd = self.bc.pres_dofs
        if pd.size:
            d1 = smooth_step(st.time, self.bc.ramp_time)[2]
            d2 = smooth_step(st.time + st.dt, self.bc.ramp_time)[2]
            v_plus.reshape(-1)[pd] = self.bc.pres_vel * (d2 - d1) / st.dt
        return st.v, v_plus

    def velocity(self, st: State) -> np.ndarray:
        """Whole-step velocity ``v^n = (v^{n-1/2} + v^{n+1/2}) / 2`` (mm/s)."""
        vm, vp = self.half_step_velocities(st)
        return 0.5 * (vm + vp)

    def energies(self, st: State) -> dict:
        """Energies (mJ) and the balance error of a state.

        ``kinetic`` is ``sum m |v^n|^2 / 2`` with the whole-step velocity;
        ``kinetic_cd`` is ``sum m v^{n-1/2} . v^{n+1/2} / 2``, the kinetic energy for
        which the central-difference update is an exact work identity
        (``kinetic_cd^{n+1} - kinetic_cd^n = (F^n + F^{n+1}) . dx / 2``); it differs from
        ``kinetic`` by ``dt^2 sum |f|^2 / (8 m)``. The balance uses ``kinetic_cd``, so
        its error measures the accounting (trapezoidal work of nonlinear forces,
        cohesive and contact bookkeeping), not the O(dt^2) oscillation of the
        whole-step kinetic energy.
        """
        acc = st.acc
        vm, vp = self.half_step_velocities(st)
        v = 0.5 * (vm + vp)
        m = self.mass[:, None]
        e = {
            "kinetic": 0.5 * float(np.sum(m * v * v)),
            "kinetic_cd": 0.5 * float(np.sum(m * vm * vp)),
            "strain": float(acc[ACC_E_STRAIN]),
            "cohesive": float(acc[ACC_E_COH]),
            "contact": float(acc[ACC_E_CONTACT]),
            "fracture": float(st.dissipated.sum()),
            "viscous": float(acc[ACC_E_VISC]),
            "external_work": float(acc[ACC_W_EXT]),
        }
        total = (e["kinetic_cd"] + e["strain"] + e["cohesive"] + e["contact"] + e["fracture"]
                 + e["viscous"] - e["external_work"])
        e["total"] = total
        scale = max(e["kinetic"], e["strain"], abs(e["external_work"]), abs(st.e_total0), TINY)
        e["balance_error"] = abs(total - st.e_total0) / scale
        return e

    # -- stepping ----------------------------------------------------------------
    def advance(self, st: State, n_steps: int) -> None:
        """Advance ``n_steps`` steps in one numba call."""
        if st.dt != self.dt:
            raise ValueError(f"the state was staggered with dt = {st.dt:.6g} s, the solver "
                             f"now has {self.dt:.6g} s: set Solver.dt before initial_state()")
        saved = numba.get_num_threads()
        threads = self.threads
        if threads is None:
            n_el = self.model.n_triangles + self.model.n_cohesive
            threads = 1 if n_el < PARALLEL_MIN_ELEMENTS else saved
        t0 = _time.perf_counter()
        try:
            numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
            run_steps(int(n_steps), self.dt, self.bulk, self.bc, self.coh, self.pl,
                      st.arrays(), st.acc)
        finally:
            numba.set_num_threads(saved)
        self.timing["run"] += _time.perf_counter() - t0

    def run(self, st: State, n_steps: int, output_every: int, history=None, callback=None,
            snapshot_every: int | None = None, snapshots=None):
        """Advance ``n_steps`` steps, recording every ``output_every`` steps.

        Parameters
        ----------
        st : State, advanced in place.
        n_steps, output_every : int.
        history : :class:`sandrepro.solver.history.History`, optional (created if None);
            the initial state is recorded when it is empty.
        callback : callable ``(solver, state) -> dict | None``, optional; a dict it
            returns is recorded in the history as extra variables.
        snapshot_every : int, optional; record :meth:`snapshot` into ``snapshots``
            (a list) every so many steps.

        Returns
        -------
        History
        """
        from sandrepro.solver.history import History

        if history is None:
            history = History()
        if not len(history):
            history.record(self, st, callback(self, st) if callback else None)
        if snapshots is not None and not snapshots:
            snapshots.append(self.snapshot(st))
        done = 0
        while done < n_steps:
            chunk = min(output_every, n_steps - done)
            self.advance(st, chunk)
            done += chunk
            history.record(self, st, callback(self, st) if callback else None)
            if snapshots is not None and snapshot_every and st.step % snapshot_every == 0:
                snapshots.append(self.snapshot(st))
        return history

    # -- model-order views (for outputs) -------------------------------------------
    def cohesive_in_model_order(self, values: np.ndarray) -> np.ndarray:
        """Map an array over the solver's cohesive order back to the model's order."""
        out = np.empty_like(values)
        out[self.coh_order] = values
        return out

    def triangles_in_model_order(self, values: np.ndarray) -> np.ndarray:
        out = np.empty_like(values)
        out[self.tri_order] = values
        return out

    def stress(self, st: State) -> np.ndarray:
        """Cauchy stress ``[s_xx, s_yy, s_xy, s_zz]`` (MPa) per triangle, model order."""
        s, _, _ = bk.element_stress(st.x, self.bulk.triangles, self.bulk.grad,
                                    self.bulk.material_id, self.bulk.lame)
        return self.triangles_in_model_order(s)

    def snapshot(self, st: State) -> dict:
        """Copy of the state for output, arrays in the model's element order."""
        return {
            "time": st.time,
            "step": st.step,
            "x": st.x.copy(),
            "v": self.velocity(st),
            "damage": self.cohesive_in_model_order(st.damage.max(axis=1) if st.damage.size
                                                   else np.zeros(0)),
            "deleted": self.cohesive_in_model_order(st.deleted.copy()),
            "stress": self.stress(st),
        }
