r"""The one explicit integrator: central differences (leapfrog) with lumped mass, compiled.

Units: mm, N, MPa, t, s; energy mJ (N mm).

Every run steps through :func:`run_steps`: :meth:`Solver.run <sandrepro.solver.solver.Solver.run>`
and :meth:`~sandrepro.solver.solver.Solver.advance` (verification cases, ``sandrepro bench
solver``), the wheel-rail runs (:func:`sandrepro.wheel_rail.advance`, ``sandrepro bench
case``) and ``verify sliding-friction``. One call advances any number of steps with no
Python per step; :func:`advance` is its Python driver (it grows the contact pair list
when it overflows).

One step ``n -> n+1``
---------------------
:func:`step_to_contact`, then the contact (:func:`sandrepro.solver.wheel_contact.contact_step`,
only with a wheel), then :func:`complete_step`:

1. prescribed dofs get the mid-step velocity of their ramped velocity;
2. the platens move (first half of their trapezoidal work);
3. :func:`update_and_forces`: kick and drift of every dof, then the bulk forces of the
   triangles by colour, then the cohesive forces (by colour) and the platen contact;
4. with a wheel (:data:`WheelStep`): the wheel moves, the faces of the cohesive
   elements deleted in this step open, then the node-to-segment and wheel contact
   forces and the preload damping are added;
5. loads, reactions of the prescribed dofs and the external work.

The contact of step 4 can overflow its pair list: :func:`run_steps` then returns with
the step pending (its start time and the platens' first half-work kept in ``acc``);
grow the list and call :func:`finish_pending_step`. Without a wheel (``wheel=None``)
numba compiles the loop without step 4.

All force kernels add *forces on the nodes* into one array ``st.f`` (the convention of
:mod:`sandrepro.elements` and :mod:`sandrepro.contact`), so ``M a = f + f_ext``. A new
kind of contact is one more call next to the wheel's, with its arrays in a namedtuple.

Multi-time-step integration (``bulk.node_level`` not empty, docs/solver.md): in step 3 a node
of level ``l`` is kicked only at the multiples of ``2^l`` (with ``2^l dt``) and every node
drifts, then :func:`slow_forces` evaluates the triangles of the levels due at ``n + 1``.
With one numba thread (``bulk.serial``, set by :func:`advance`) the loops of step 3 run
without parallel regions; the forces are the same bit for bit.

The nodal forces are summed in a fixed order: bulk (the triangles that own their nodes
as the first colour, then the other colours), cohesive, platens, segment contact, wheel
contact, damping, loads. Every model takes this one path: a fused pass that kicked and
drifted the nodes of the owned triangles together with their forces (the default of the
verification cases and ``bench solver`` until 2026-12) was slower than the kick-drift
pass plus the blocked triangle loop (docs/performance.md).

Time integration (leapfrog form of central differences)
-------------------------------------------------------
::

    v^{n+1/2} = v^{n-1/2} + dt (f^n + f_ext^n) / m     (1/m = 0 on constrained dofs)
    x^{n+1}   = x^n + dt v^{n+1/2}
    f^{n+1}   = f(x^{n+1}, v^{n+1/2})                  (bulk viscosity uses v^{n+1/2})

The state holds ``x^n``, ``v^{n-1/2}`` and the total force ``f^n``; the whole-step
velocity is ``v^n = (v^{n-1/2} + v^{n+1/2}) / 2``. Fixed dofs have ``1/m = 0`` and
start at rest, so they never move. A prescribed dof gets the mid-step velocity
``v_p (D(t^{n+1}) - D(t^n)) / dt`` (``D`` the integral of the smooth-step amplitude,
started at ``ramp_start``), so its displacement is exactly ``v_p D(t)``; its reaction
is ``r^n = m (v^{n+1/2} - v^{n-1/2}) / dt - f^n``.

Energies
--------
``strain``, ``cohesive`` (recoverable) and ``contact`` (platen penalty) are state
functions stored in ``acc`` every step; ``viscous`` accumulates the trapezoidal work of
the viscous forces; ``external_work += (F^n + F^{n+1}) . dx / 2`` over loaded dofs,
prescribed dofs (reactions) and platens. The kinetic energies and the balance are
:meth:`Solver.energies <sandrepro.solver.solver.Solver.energies>`; the wheel's energies
are in its state ``ws``. See docs/solver.md.
"""

from __future__ import annotations

from collections import namedtuple

import numba
from numba import prange

from sandrepro import contact as ct
from sandrepro.elements import cohesive as ce
from sandrepro.elements import triangle as bk
from sandrepro.elements.triangle import FASTMATH
from sandrepro.solver.amplitude import smooth_step
from sandrepro.solver.state import (
    ACC_E_COH,
    ACC_E_CONTACT,
    ACC_E_LEVEL,
    ACC_E_STRAIN,
    ACC_E_VISC,
    ACC_N_DELETED,
    ACC_PLATEN_WORK,
    ACC_STEP,
    ACC_STEP_START,
    ACC_TIME,
    ACC_W_EXT,
)
from sandrepro.solver.watch import observe
from sandrepro.solver.wheel_contact import (
    W_S,
    contact_step,
    move_wheel,
    open_new_surfaces,
)

# Flat-array bundles passed to the numba functions (numba supports namedtuples).
# Bulk.constants is elements.triangle.element_constants of grad, vol, lame and visc (rows,
# for the one-thread loop): build it again whenever one of those changes.
Bulk = namedtuple(
    "Bulk",
    "triangles grad vol material_id lame visc colour_ptr "
    "inv_mass mass node_level slow_ptr level_colour_ptr serial constants",
)
Boundary = namedtuple(
    "Boundary",
    "pres_dofs pres_vel load_dofs load_val ramp_time ramp_start load_ramp_time",
)
Cohesive = namedtuple("Cohesive", "conn params chunk_ptr colour_chunk_ptr chunk_set")
Planes = namedtuple("Planes", "point normal velocity stiffness node_ptr nodes")
#: The rigid wheel and the contact of one run: wheel state ``ws`` (float64,
#: :mod:`~sandrepro.solver.wheel_contact` layout), :data:`WheelParams`,
#: :data:`ContactData`, the travel (mm) after which :func:`run_steps` stops, and the
#: failure watch (:data:`sandrepro.solver.watch.Watch`) it updates after every step.
WheelStep = namedtuple("WheelStep", "state params contact travel_end watch")

#: :func:`run_steps` status: all steps done; the wheel reached ``travel_end``.
DONE = 0
TRAVEL_REACHED = 1


# ----------------------------------------------------------------------------
# Force pieces
# ----------------------------------------------------------------------------


@numba.njit(cache=True, parallel=True, fastmath=FASTMATH)
def kick_drift_nodes(x, v, f, inv_mass, dt, serial=False):
    """``v += dt f / m; x += dt v; f = 0`` for every dof (central differences, one rate).

    ``x`` (mm), ``v`` (mm/s), ``f`` (N) and ``inv_mass`` (1/t) are (n, 2) C-contiguous
    (numba refuses others); ``dt`` in s. ``1/m = 0`` on fixed and prescribed dofs, so their
    velocity is unchanged here. One flat loop over the ``2 n`` dofs, which LLVM vectorises
    (a loop over a node index array took about 5 times as long: 0.26 against 0.05 ms for
    54,768 nodes, timed alone); the arithmetic per dof is the same. numpy equivalent:
    ``v += dt * f * inv_mass; x += dt * v; f[:] = 0``.
    """
    xr = x.reshape(-1)
    vr = v.reshape(-1)
    fr = f.reshape(-1)
    mr = inv_mass.reshape(-1)
    if serial:  # one thread: no parallel region (the same arithmetic)
        for k in range(xr.shape[0]):
            kick_drift_dof(xr, vr, fr, mr, dt, k)
        return
    for k in prange(xr.shape[0]):
        kick_drift_dof(xr, vr, fr, mr, dt, k)


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def kick_drift_dof(x, v, f, inv_mass, dt, k):
    """:func:`kick_drift_nodes` for dof ``k`` of the flat arrays."""
    vk = v[k] + dt * f[k] * inv_mass[k]
    v[k] = vk
    x[k] += dt * vk
    f[k] = 0.0


@numba.njit(cache=True)
def bulk_forces(bulk, st, colour_ptr, dt):
    """Bulk forces of the triangles of ``colour_ptr`` at ``st.x`` (``st.v``), added to ``st.f``.

    One thread (``bulk.serial``): :func:`~sandrepro.elements.triangle.blocked_forces` with
    the solver's ``bulk.constants``; otherwise the parallel loop of
    :func:`~sandrepro.elements.triangle.internal_forces` (the same forces bit for bit).
    ``dt``: the increment since the triangles' previous evaluation (s). Returns the strain
    energy (mJ), viscous power (mJ/s) and viscous work (mJ).
    """
    if bulk.serial:
        return bk.blocked_forces(st.x, st.v, bulk.triangles, bulk.constants, colour_ptr,
                                 st.f, st.visc_state, dt)
    return bk.internal_forces(st.x, st.v, bulk.triangles, bulk.grad, bulk.vol,
                              bulk.material_id, bulk.lame, bulk.visc, colour_ptr, st.f,
                              st.visc_state, dt, False)


@numba.njit(cache=True, parallel=True)
def cohesive_by_colour(x, coh, st, serial=False):
    """Cohesive forces by colour; chunks of one colour share no node (race-free).

    Returns the recoverable energy (mJ) and the number of elements deleted now. ``serial``:
    plain loops (one thread; the same sums), with one block buffer for all chunks (the
    parallel loop allocates one per chunk).
    """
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
    if serial:
        buf = ce.block_buffer()
        for col in range(ccp.shape[0] - 1):
            for ch in range(ccp[col], ccp[col + 1]):
                s = cp[ch]
                e = cp[ch + 1]
                en, nd = ce.cohesive_forces_blocked(x, conn[s:e], deleted[s:e], history[s:e],
                                                    damage[s:e], params[chunk_set[ch]],
                                                    f, dissipated[s:e], buf)
                energy += en
                newly += nd
        return energy, newly
    for col in range(ccp.shape[0] - 1):
        for ch in prange(ccp[col], ccp[col + 1]):
            s = cp[ch]
            e = cp[ch + 1]
            en, nd = ce.cohesive_forces(x, conn[s:e], deleted[s:e], history[s:e],
                                        damage[s:e], params[chunk_set[ch]], f,
                                        dissipated[s:e])
            energy += en
            newly += nd
    return energy, newly


@numba.njit(cache=True)
def plane_contact(x, pl, st):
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
def cohesive_and_platen_forces(coh, pl, st, acc, e_strain, visc_work, serial=False):
    """Cohesive and platen forces (added to ``st.f``); energies into ``acc``.

    Returns ``visc_work`` (the bulk's viscous work of the step, mJ) unchanged.
    """
    e_coh, newly = cohesive_by_colour(st.x, coh, st, serial)
    e_contact = plane_contact(st.x, pl, st)
    acc[ACC_E_STRAIN] = e_strain
    acc[ACC_E_COH] = e_coh
    acc[ACC_E_CONTACT] = e_contact
    acc[ACC_N_DELETED] += newly
    return visc_work


@numba.njit(cache=True)
def evaluate_forces(bulk, coh, pl, st, acc, dt):
    """Bulk, cohesive and platen forces at the current ``st.x`` (``st.v`` for the viscosity).

    ``st.f`` must be zero on entry; ``dt`` is the increment since the previous call
    (0 for the first). Stores the state-function energies in ``acc`` and returns
    the trapezoidal viscous work (mJ).
    """
    e_strain, _, visc_work = bulk_forces(bulk, st, bulk.colour_ptr, dt)
    # every subcycled level acts at step 0 of its cycle (the next steps count from here)
    e_slow, w_slow = slow_forces(bulk, st, acc, dt, 0)
    return cohesive_and_platen_forces(coh, pl, st, acc, e_strain + e_slow,
                                      visc_work + w_slow, bulk.serial)


@numba.njit(cache=True)
def slow_forces(bulk, st, acc, dt, step):
    """Forces of the subcycled triangles due at ``step`` (multi-time-step integration).

    The triangles of level ``l`` (``bulk.slow_ptr`` colours
    ``level_colour_ptr[l]:level_colour_ptr[l+1]``) are evaluated at the steps that are
    multiples of ``2^l`` with the increment ``2^l dt`` (their viscous work covers it);
    their strain energy is kept in ``acc[ACC_E_LEVEL + l]`` in between. Returns the strain
    energy of every level and the viscous work of the ones evaluated (mJ); (0, 0)
    without subcycling.
    """
    if bulk.node_level.shape[0] == 0:
        return 0.0, 0.0
    lcp = bulk.level_colour_ptr
    energy = 0.0
    work = 0.0
    for lv in range(1, lcp.shape[0] - 1):
        a = lcp[lv]
        b = lcp[lv + 1]
        if b > a and step % (1 << lv) == 0:
            e, _, w = bulk_forces(bulk, st, bulk.slow_ptr[a:b + 1], (1 << lv) * dt)
            acc[ACC_E_LEVEL + lv] = e
            work += w
        energy += acc[ACC_E_LEVEL + lv]
    return energy, work


@numba.njit(cache=True)
def update_and_forces(bulk, coh, pl, st, acc, dt):
    """Kick-drift of every dof and the bulk, cohesive and platen forces at the new positions.

    :func:`update_and_bulk_forces`, then the cohesive elements and platens. Prescribed
    velocities must be set in ``st.v`` beforehand. Returns the viscous work of the
    step (mJ).
    """
    e_strain, visc_work = update_and_bulk_forces(bulk, st, acc, dt)
    return cohesive_and_platen_forces(coh, pl, st, acc, e_strain, visc_work, bulk.serial)


@numba.njit(cache=True)
def update_and_bulk_forces(bulk, st, acc, dt):
    """Kick-drift of every dof, then the bulk forces at the new positions.

    The kick and drift of every node (:func:`kick_drift_nodes`, or with subcycling
    :func:`~sandrepro.elements.triangle.kick_drift_levels`), then the triangles by
    colour (:func:`bulk_forces`) and those of the subcycled levels due now
    (:func:`slow_forces`). Returns the strain energy (mJ) and the viscous work of the
    step (mJ).
    """
    x = st.x
    v = st.v
    f = st.f
    if bulk.node_level.shape[0] == 0:
        kick_drift_nodes(x, v, f, bulk.inv_mass, dt, bulk.serial)
    else:
        bk.kick_drift_levels(x, v, f, bulk.inv_mass, dt, bulk.node_level, int(acc[ACC_STEP]),
                             bulk.serial)
    e2, _, w2 = bulk_forces(bulk, st, bulk.colour_ptr, dt)
    e3, w3 = slow_forces(bulk, st, acc, dt, int(acc[ACC_STEP]) + 1)
    return e2 + e3, w2 + w3


# ----------------------------------------------------------------------------
# The step
# ----------------------------------------------------------------------------


@numba.njit(cache=True)
def step_to_contact(dt, bulk, bc, coh, pl, st, acc, wheel):
    """Steps 1-4 of the module docstring up to the contact forces (of step ``n -> n+1``).

    On entry ``st.v`` is ``v^{n-1/2}`` and ``st.f`` the total force at ``x^n`` (loads
    included). Keeps ``t^n`` and the platens' first half-work in ``acc`` for
    :func:`complete_step`.
    """
    v = st.v
    t0 = acc[ACC_TIME]
    t1 = t0 + dt
    _, _, int0 = smooth_step(t0 - bc.ramp_start, bc.ramp_time)
    _, _, int1 = smooth_step(t1 - bc.ramp_start, bc.ramp_time)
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
    acc[ACC_STEP_START] = t0
    acc[ACC_PLATEN_WORK] = work
    # 3. kick and drift of every dof, forces at x^{n+1} (viscosity with v^{n+1/2})
    n_deleted = acc[ACC_N_DELETED]
    acc[ACC_E_VISC] += update_and_forces(bulk, coh, pl, st, acc, dt)
    # 4. the wheel moves; faces of the cohesive elements deleted now open
    if wheel is not None:
        move_wheel(dt, t0, t1, wheel.state, wheel.params)
        open_new_surfaces(coh, st, wheel.state, wheel.contact, acc[ACC_N_DELETED] != n_deleted)


@numba.njit(cache=True)
def complete_step(dt, bulk, bc, pl, st, acc):
    """Step 5 of the module docstring: loads, reactions, external work; the step count.

    On exit ``st.v = v^{n+1/2}`` and ``st.f`` is the total force at ``x^{n+1}``.
    """
    v = st.v
    f = st.f
    t0 = acc[ACC_STEP_START]
    t1 = t0 + dt
    _, _, int0 = smooth_step(t0 - bc.ramp_start, bc.ramp_time)
    _, _, int1 = smooth_step(t1 - bc.ramp_start, bc.ramp_time)
    _, _, int2 = smooth_step(t1 + dt - bc.ramp_start, bc.ramp_time)
    lamp0, _, _ = smooth_step(t0, bc.load_ramp_time)
    lamp1, _, _ = smooth_step(t1, bc.load_ramp_time)
    dint = int1 - int0
    work = acc[ACC_PLATEN_WORK]
    # external work (trapezoidal) over dx = dt v^{n+1/2}
    for p in range(pl.stiffness.shape[0]):
        work += 0.5 * (st.plane_force[p, 0] * pl.velocity[p, 0]
                       + st.plane_force[p, 1] * pl.velocity[p, 1]) * dint
    ld = bc.load_dofs
    for q in range(ld.shape[0]):
        i = ld[q] // 2
        c = ld[q] % 2
        work += 0.5 * (lamp0 + lamp1) * bc.load_val[q] * dt * v[i, c]
        f[i, c] += lamp1 * bc.load_val[q]
    pd = bc.pres_dofs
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
def run_steps(n_steps, dt, bulk, bc, coh, pl, st, acc, wheel):
    """Advance up to ``n_steps`` central-difference steps of size ``dt`` (s) in one call.

    Parameters
    ----------
    n_steps : int
    dt : float, s.
    bulk, bc, coh, pl : :data:`Bulk`, :data:`Boundary`, :data:`Cohesive`, :data:`Planes`
        Flat arrays of the prepared model (:class:`~sandrepro.solver.solver.Solver`).
    st : :data:`~sandrepro.solver.state.Arrays`
        State arrays, updated in place (``st.v`` holds the mid-step velocity).
    acc : (ACC_SIZE,) float64
        Time, step count and energy accumulators, updated in place.
    wheel : :data:`WheelStep` or None
        The rigid wheel and the contact arrays; None for a model without them.

    Returns
    -------
    (steps_done, status)
        ``status`` is :data:`DONE`, :data:`TRAVEL_REACHED` (the wheel's travel reached
        ``wheel.travel_end`` in the last step done) or ``-n_needed`` when the contact
        pair list overflowed: step ``steps_done + 1`` is pending (grow
        ``wheel.contact.pair_seg``, then :func:`finish_pending_step`).
    """
    for k in range(n_steps):
        step_to_contact(dt, bulk, bc, coh, pl, st, acc, wheel)
        if wheel is not None:
            status = contact_step(dt, st, acc, wheel.state, wheel.params, wheel.contact,
                                  bulk.mass)
            if status < 0:
                return k, status
        complete_step(dt, bulk, bc, pl, st, acc)
        if wheel is not None:
            observe(wheel.watch, st, acc, wheel.state, wheel.params.mass, bulk.mass)
            if wheel.state[W_S] >= wheel.travel_end:
                return k + 1, TRAVEL_REACHED
    return n_steps, DONE


@numba.njit(cache=True)
def finish_pending_step(dt, bulk, bc, pl, st, acc, wheel):
    """Finish the step :func:`run_steps` left pending: contact forces, then step 5.

    Returns 0, or ``-n_needed`` when the pair list is still too short (nothing changed).
    """
    status = contact_step(dt, st, acc, wheel.state, wheel.params, wheel.contact, bulk.mass)
    if status < 0:
        return status
    complete_step(dt, bulk, bc, pl, st, acc)
    observe(wheel.watch, st, acc, wheel.state, wheel.params.mass, bulk.mass)
    return 0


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
    amp, _, d0 = smooth_step(t - bc.ramp_start, bc.ramp_time)
    _, _, dm = smooth_step(t - dt - bc.ramp_start, bc.ramp_time)
    _, _, dp = smooth_step(t + dt - bc.ramp_start, bc.ramp_time)
    lamp, _, _ = smooth_step(t, bc.load_ramp_time)
    pd = bc.pres_dofs
    for q in range(pd.shape[0]):
        st.v[pd[q] // 2, pd[q] % 2] = bc.pres_vel[q] * amp
    evaluate_forces(bulk, coh, pl, st, acc, 0.0)
    for q in range(pd.shape[0]):
        i = pd[q] // 2
        c = pd[q] % 2
        st.reaction[q] = bulk.mass[i] * bc.pres_vel[q] * ((dp - d0) - (d0 - dm)) / (dt * dt) \
            - f[i, c]
    ld = bc.load_dofs
    for q in range(ld.shape[0]):
        f[ld[q] // 2, ld[q] % 2] += lamp * bc.load_val[q]


# ----------------------------------------------------------------------------
# Python driver
# ----------------------------------------------------------------------------


def advance(n_steps: int, dt: float, bulk, bc, coh, pl, st, acc,
            wheel: WheelStep | None = None) -> tuple[int, bool, WheelStep | None]:
    """Advance up to ``n_steps`` steps through :func:`run_steps`, growing the pair list.

    Returns ``(steps done, travel reached, wheel)``; ``wheel`` is the one passed in,
    or a copy with a longer contact pair list (keep it).
    """
    one = numba.get_num_threads() == 1
    if bulk.serial != one:  # one thread: the loops without parallel regions (same sums)
        bulk = bulk._replace(serial=one)
    done = 0
    while done < n_steps:
        k, status = run_steps(n_steps - done, dt, bulk, bc, coh, pl, st, acc, wheel)
        done += k
        if status == TRAVEL_REACHED:
            return done, True, wheel
        if status < 0:
            wheel = wheel._replace(contact=ct.grow_pair_list(wheel.contact, -status))
            if finish_pending_step(dt, bulk, bc, pl, st, acc, wheel) < 0:
                raise RuntimeError("contact pair list keeps overflowing")
            done += 1
            if wheel.state[W_S] >= wheel.travel_end:
                return done, True, wheel
    return done, False, wheel
