r"""Zero-thickness 4-node cohesive element (COH2D4 equivalent): numba kernels.

Node order and frame (see :mod:`sandrepro.geometry.cohesive_insertion`): element nodes
``[1, 2, 3, 4] = [b_A, a_A, a_B, b_B]``; nodes 1-2 are the bottom face (triangle A),
3-4 the top face (triangle B), node 3 sits on node 2 and node 4 on node 1.

Kinematics (current configuration, mm)::

    m_1 = (x_1 + x_4) / 2,  m_2 = (x_2 + x_3) / 2          mid-line end points
    L = |m_2 - m_1|,  t = (m_2 - m_1) / L,  n = (-t_y, t_x)  n: bottom -> top
    Delta_1 = x_4 - x_1,  Delta_2 = x_3 - x_2               top minus bottom
    d_n,p = Delta_p . n,  d_s,p = Delta_p . t               p = 1, 2

Integration is nodal (Newton-Cotes / Lobatto): point 1 at pair (1, 4), point 2 at
pair (2, 3), each with weight ``w = L h / 2`` (mm^2, ``h`` the thickness in mm).
Nodal integration decouples the two node pairs and avoids the traction oscillations
of Gauss integration in stiff cohesive layers.

Forces (N) are the exact negative gradient of the element's recoverable energy
``E = w (psi_1 + psi_2)`` (mJ) with the damage frozen at its updated value, the
frame rotation and the current length included::

    T_p   = t_n,p n + t_s,p t                       traction vector (MPa)
    M     = w sum_p (t_s,p d_n,p - t_n,p d_s,p)     dE/dtheta (N mm)
    f_1 = +w T_1 + (M n + E t) / (2 L)              f_4 = -w T_1 + (M n + E t) / (2 L)
    f_2 = +w T_2 - (M n + E t) / (2 L)              f_3 = -w T_2 - (M n + E t) / (2 L)

so an opening pulls the faces together, the forces sum to zero, their moment is
zero, and a rigid motion of the element changes nothing. The terms in ``M`` and ``E``
are of relative size ``d / L``; without them the force couple of a mixed-mode
opening with ``k_n != k_s`` would not balance.

Dissipation: when the damage of a point rises from ``D_old`` to ``D`` the element
gains ``w Y (D - D_old)``, ``Y = (k_n <d_n>^2 + k_s d_s^2) / 2`` over the update,
the recoverable energy that the rise removes
(:mod:`sandrepro.materials.traction_separation`). On a radial path the sum equals
``w G_c`` at separation (the closed form of
:func:`~sandrepro.materials.traction_separation.dissipated_energy_density`) to second
order in the opening increment. When an element is deleted the
recoverable energy it still held (zero at ``D = 1``) is added too, so that work
= elastic + dissipated stays continuous across deletion. An element whose
current mid-line is shorter than ``MIN_LENGTH`` (1e-12 mm) is degenerate and
skipped in that call (state untouched).

Tractions, damage and energies per point come from
:mod:`sandrepro.materials.traction_separation` (``traction`` is inlined into the kernel).
The helpers :func:`midline`, :func:`pair_openings` and :func:`add_pair_forces` are
inlined too (``inline="always"``, the kernel's fast-math flags).

Performance: :func:`cohesive_forces` works in blocks of :data:`BLOCK` elements
(:func:`cohesive_forces_blocked`): a vectorised elastic trial for the whole block, the full
law (:func:`element_update`) only where the trial flags it, the results those of the
one-by-one loop bit for bit. One thread, the 27,227 elements of ``bench solver``'s disc, all
elastic: about 25 ns per element (39.5 ns one by one; docs/performance.md). The law is
compiled into these kernels; numba's cache is keyed on the whole package
(:mod:`sandrepro.numba_cache`), so an edit of the law recompiles them.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sandrepro.materials.traction_separation import (
    opening_state,
    past_onset,
    secant_tractions,
    traction,
)

#: Default damage (-) at which an element is deleted (all its integration points).
DAMAGE_DELETE = 1.0 - 1e-9

#: Mid-line length (mm) below which an element is treated as degenerate and skipped.
MIN_LENGTH = 1e-12


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def kernel_parameters(params):
    """Unpack the ``params`` array of :func:`cohesive_forces` into a tuple.

    Returns ``(k_n, k_s, N_max, S_max, G_n, G_s, eta, thickness, damage_delete)``
    (N/mm^3, N/mm^3, MPa, MPa, N/mm, N/mm, -, mm, -); the deletion threshold is
    ``DAMAGE_DELETE`` when ``params`` has only eight entries.
    """
    k_n = params[0]
    k_s = params[1]
    n_max = params[2]
    s_max = params[3]
    g_n = params[4]
    g_s = params[5]
    eta = params[6]
    thick = params[7]
    d_delete = params[8] if params.shape[0] > 8 else DAMAGE_DELETE
    return k_n, k_s, n_max, s_max, g_n, g_s, eta, thick, d_delete


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def midline_of(x1, y1, x2, y2, x3, y3, x4, y4):
    """Mid-line vector ``m_2 - m_1`` (mm, two components) and its length ``L`` (mm).

    From the four node positions (mm) in element order.
    """
    tx = 0.5 * (x2 + x3 - x1 - x4)
    ty = 0.5 * (y2 + y3 - y1 - y4)
    return tx, ty, math.sqrt(tx * tx + ty * ty)


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def midline(x, i1, i2, i3, i4):
    """:func:`midline_of` for the nodes ``i1 .. i4`` of the positions ``x`` (mm)."""
    return midline_of(x[i1, 0], x[i1, 1], x[i2, 0], x[i2, 1], x[i3, 0], x[i3, 1],
                      x[i4, 0], x[i4, 1])


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def pair_openings_of(x1, y1, x2, y2, x3, y3, x4, y4, tx, ty, inv_length):
    """Element frame and the openings of the two node pairs (top minus bottom).

    ``x1 .. y4`` are the node positions (mm) in element order, ``(tx, ty)`` the mid-line
    vector of :func:`midline_of` (mm) and ``inv_length`` its inverse length (1/mm).
    Returns ``((t_x, t_y, n_x, n_y), d_n1, d_s1, d_n2, d_s2)``: the unit tangent and
    normal (-) and the normal and shear openings of pairs (1, 4) and (2, 3) (mm).
    """
    tx *= inv_length
    ty *= inv_length
    nx = -ty
    ny = tx
    ax = x4 - x1
    ay = y4 - y1
    bx = x3 - x2
    by = y3 - y2
    dn1 = ax * nx + ay * ny
    ds1 = ax * tx + ay * ty
    dn2 = bx * nx + by * ny
    ds2 = bx * tx + by * ty
    return (tx, ty, nx, ny), dn1, ds1, dn2, ds2


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def pair_openings(x, i1, i2, i3, i4, tx, ty, inv_length):
    """:func:`pair_openings_of` for the nodes ``i1 .. i4`` of the positions ``x`` (mm)."""
    return pair_openings_of(x[i1, 0], x[i1, 1], x[i2, 0], x[i2, 1], x[i3, 0], x[i3, 1],
                            x[i4, 0], x[i4, 1], tx, ty, inv_length)


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def pair_forces(w, ee, inv_length, frame, point1, point2):
    """The nodal forces (N) of one element (module docstring).

    ``w`` is the point weight (mm^2), ``ee`` the element's recoverable energy (mJ),
    ``inv_length`` the inverse mid-line length (1/mm), ``frame`` the
    ``(t_x, t_y, n_x, n_y)`` of :func:`pair_openings`, and ``point1``, ``point2`` the
    ``(t_n, t_s, d_n, d_s)`` (MPa, MPa, mm, mm) of the two integration points. Returns
    the x and y forces on nodes 1, 4, 2 and 3, in that order.
    """
    tx, ty, nx, ny = frame
    tn1, ts1, dn1, ds1 = point1
    tn2, ts2, dn2, ds2 = point2
    # Traction vectors (MPa) times weight (mm^2): direct pair forces (N).
    f1x = w * (tn1 * nx + ts1 * tx)
    f1y = w * (tn1 * ny + ts1 * ty)
    f2x = w * (tn2 * nx + ts2 * tx)
    f2y = w * (tn2 * ny + ts2 * ty)
    # Frame rotation (dE/dtheta) and current-length terms.
    mom = w * (ts1 * dn1 - tn1 * ds1 + ts2 * dn2 - tn2 * ds2)
    inv = 0.5 * inv_length
    gx = (mom * nx + ee * tx) * inv
    gy = (mom * ny + ee * ty) * inv
    return (f1x + gx, f1y + gy, -f1x + gx, -f1y + gy,
            f2x - gx, f2y - gy, -f2x - gx, -f2y - gy)


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def recoverable_energy(w, point1, point2):
    """Recoverable energy ``w (psi_1 + psi_2)`` (mJ) of one element.

    ``w`` the point weight (mm^2), ``point1``, ``point2`` the ``(t_n, t_s, d_n, d_s)``
    (MPa, MPa, mm, mm) of the two points; for this secant law ``psi = t . d / 2``, equal
    to :func:`~sandrepro.materials.traction_separation.elastic_energy_density`.
    """
    tn1, ts1, dn1, ds1 = point1
    tn2, ts2, dn2, ds2 = point2
    return 0.5 * w * (tn1 * dn1 + ts1 * ds1 + tn2 * dn2 + ts2 * ds2)


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def add_pair_forces(force, i1, i2, i3, i4, w, ee, inv_length, frame, point1, point2):
    """Add the :func:`pair_forces` of one element to ``force`` (N)."""
    f = pair_forces(w, ee, inv_length, frame, point1, point2)
    force[i1, 0] += f[0]
    force[i1, 1] += f[1]
    force[i4, 0] += f[2]
    force[i4, 1] += f[3]
    force[i2, 0] += f[4]
    force[i2, 1] += f[5]
    force[i3, 0] += f[6]
    force[i3, 1] += f[7]


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def element_update(x, cohesive, deleted, history, damage, force, dissipated, e, k_n, k_s,
                   n_max, s_max, g_n, g_s, eta, thick, d_delete):
    """Update cohesive element ``e`` and add its forces, as :func:`cohesive_forces` does.

    The law parameters as :func:`kernel_parameters` returns them; the arrays as
    :func:`cohesive_forces` takes them. Returns the recoverable energy the element adds
    to the sum (mJ; 0 when it is deleted, now or before, or degenerate) and 1 when it
    is deleted now (else 0).
    """
    if deleted[e]:
        return 0.0, 0
    # Unsigned indices skip numba's negative-index wrap-around (about 10 % faster).
    i1 = numba.uint64(cohesive[e, 0])
    i2 = numba.uint64(cohesive[e, 1])
    i3 = numba.uint64(cohesive[e, 2])
    i4 = numba.uint64(cohesive[e, 3])
    tx, ty, length = midline(x, i1, i2, i3, i4)
    if length <= MIN_LENGTH:
        return 0.0, 0
    inv_length = 1.0 / length
    frame, dn1, ds1, dn2, ds2 = pair_openings(x, i1, i2, i3, i4, tx, ty, inv_length)
    tn1, ts1, h1, dm1, dphi1 = traction(
        dn1, ds1, history[e, 0], damage[e, 0], k_n, k_s, n_max, s_max, g_n, g_s, eta
    )
    tn2, ts2, h2, dm2, dphi2 = traction(
        dn2, ds2, history[e, 1], damage[e, 1], k_n, k_s, n_max, s_max, g_n, g_s, eta
    )
    history[e, 0] = h1
    history[e, 1] = h2
    damage[e, 0] = dm1
    damage[e, 1] = dm2
    w = 0.5 * length * thick
    if dphi1 != 0.0 or dphi2 != 0.0:
        dissipated[e] += w * (dphi1 + dphi2)
    ee = recoverable_energy(w, (tn1, ts1, dn1, ds1), (tn2, ts2, dn2, ds2))
    if dm1 >= d_delete and dm2 >= d_delete:
        deleted[e] = 1
        dissipated[e] += ee
        return 0.0, 1
    add_pair_forces(force, i1, i2, i3, i4, w, ee, inv_length, frame,
                    (tn1, ts1, dn1, ds1), (tn2, ts2, dn2, ds2))
    return ee, 0


#: Cohesive elements per block of :func:`cohesive_forces_blocked`.
BLOCK = 128
#: Rows of the flat block buffer (row ``r`` of element ``q`` is ``buf[r * BLOCK + q]``):
#: 0-7 the node positions ``x1 y1 x2 y2 x3 y3 x4 y4`` (mm), 8-9 the history openings and
#: 10-11 the damages of the two points (:func:`gather_block`); then the results of
#: :func:`block_trial`: 12-19 the forces of :func:`pair_forces` (N), 20 the recoverable
#: energy (mJ), 21-22 the updated history openings (mm), 23 the flag (1: the element
#: takes the full law, :func:`element_update`).
BLOCK_INPUTS = 12
BLOCK_ROWS = BLOCK_INPUTS + 12


@numba.njit(cache=True)
def block_buffer():
    """A work buffer for :func:`cohesive_forces_blocked` (float64, ``BLOCK_ROWS * BLOCK``)."""
    return np.empty(BLOCK_ROWS * BLOCK)


@numba.njit(cache=True, fastmath=False)
def gather_block(x, cohesive, history, damage, s, n, buf):
    """Copy the positions (mm), histories (mm) and damages (-) of elements ``s .. s + n - 1``.

    Into rows 0-11 of ``buf`` (:data:`BLOCK_ROWS`), the first ``n`` entries of each row.
    numpy equivalent: rows 0-7 ``x[cohesive[s:s+n]].reshape(n, 8).T``, rows 8-9
    ``history[s:s+n].T``, rows 10-11 ``damage[s:s+n].T``.
    """
    for q in range(n):
        e = s + q
        i1 = cohesive[e, 0]
        i2 = cohesive[e, 1]
        i3 = cohesive[e, 2]
        i4 = cohesive[e, 3]
        buf[q] = x[i1, 0]
        buf[BLOCK + q] = x[i1, 1]
        buf[2 * BLOCK + q] = x[i2, 0]
        buf[3 * BLOCK + q] = x[i2, 1]
        buf[4 * BLOCK + q] = x[i3, 0]
        buf[5 * BLOCK + q] = x[i3, 1]
        buf[6 * BLOCK + q] = x[i4, 0]
        buf[7 * BLOCK + q] = x[i4, 1]
        buf[8 * BLOCK + q] = history[e, 0]
        buf[9 * BLOCK + q] = history[e, 1]
        buf[10 * BLOCK + q] = damage[e, 0]
        buf[11 * BLOCK + q] = damage[e, 1]


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def elastic_point(d_n, d_s, d_max_old, damage_old, k_n, k_s, n_max, s_max):
    """:func:`~sandrepro.materials.traction_separation.traction` of a point whose damage
    does not grow: its helpers (``opening_state``, ``past_onset``, ``secant_tractions``),
    without the softening branch.

    Returns ``(t_n, t_s, d_max, onset)``: the tractions (MPa) at the damage
    ``damage_old``, the updated history opening (mm), and ``True`` where the history
    opening is past the onset of the current mode mix (there the damage may grow and
    the full law must run).
    """
    dp, dc, dm2, d_max = opening_state(d_n, d_s, d_max_old)
    onset = past_onset(dp, d_s, dm2, d_max, k_n, k_s, n_max, s_max)
    t_n, t_s = secant_tractions(dp, dc, d_s, damage_old, k_n, k_s)
    return t_n, t_s, d_max, onset


@numba.njit(cache=True, error_model="numpy", fastmath={"contract"})
def block_trial(buf, n, k_n, k_s, n_max, s_max, thick, d_delete):
    """Forces, energy and histories of the ``n`` gathered elements, as if none softened.

    One loop over the contiguous rows of ``buf`` (:data:`BLOCK_ROWS`), which LLVM
    vectorises: the kinematics of :func:`midline_of` and :func:`pair_openings_of`, the
    tractions of :func:`elastic_point` and the forces of :func:`pair_forces`, the same
    operations as :func:`element_update`. An element is flagged (row 23) where these are
    not its update: a damaged point, a point past onset, a degenerate mid-line, or damages
    at the deletion threshold ``d_delete`` (-) already (a threshold of 0 or below).
    ``error_model="numpy"``: a degenerate element divides by zero here harmlessly (it is
    flagged).
    """
    o = BLOCK_INPUTS * BLOCK
    for q in range(n):
        x1 = buf[q]
        y1 = buf[BLOCK + q]
        x2 = buf[2 * BLOCK + q]
        y2 = buf[3 * BLOCK + q]
        x3 = buf[4 * BLOCK + q]
        y3 = buf[5 * BLOCK + q]
        x4 = buf[6 * BLOCK + q]
        y4 = buf[7 * BLOCK + q]
        dmg1 = buf[10 * BLOCK + q]
        dmg2 = buf[11 * BLOCK + q]
        tx, ty, length = midline_of(x1, y1, x2, y2, x3, y3, x4, y4)
        inv_length = 1.0 / length
        frame, dn1, ds1, dn2, ds2 = pair_openings_of(x1, y1, x2, y2, x3, y3, x4, y4,
                                                     tx, ty, inv_length)
        tn1, ts1, h1, onset1 = elastic_point(dn1, ds1, buf[8 * BLOCK + q], dmg1,
                                             k_n, k_s, n_max, s_max)
        tn2, ts2, h2, onset2 = elastic_point(dn2, ds2, buf[9 * BLOCK + q], dmg2,
                                             k_n, k_s, n_max, s_max)
        w = 0.5 * length * thick
        ee = recoverable_energy(w, (tn1, ts1, dn1, ds1), (tn2, ts2, dn2, ds2))
        f = pair_forces(w, ee, inv_length, frame, (tn1, ts1, dn1, ds1),
                        (tn2, ts2, dn2, ds2))
        full = (onset1 | onset2 | (dmg1 != 0.0) | (dmg2 != 0.0) | (length <= MIN_LENGTH)
                | ((dmg1 >= d_delete) & (dmg2 >= d_delete)))
        # written out: a loop over the tuple's items leaves the loop scalar
        buf[o + q] = f[0]
        buf[o + BLOCK + q] = f[1]
        buf[o + 2 * BLOCK + q] = f[2]
        buf[o + 3 * BLOCK + q] = f[3]
        buf[o + 4 * BLOCK + q] = f[4]
        buf[o + 5 * BLOCK + q] = f[5]
        buf[o + 6 * BLOCK + q] = f[6]
        buf[o + 7 * BLOCK + q] = f[7]
        buf[o + 8 * BLOCK + q] = ee
        buf[o + 9 * BLOCK + q] = h1
        buf[o + 10 * BLOCK + q] = h2
        buf[o + 11 * BLOCK + q] = 1.0 if full else 0.0


@numba.njit(cache=True, fastmath={"contract"})
def cohesive_forces_blocked(x, cohesive, deleted, history, damage, params, force,
                            dissipated, buf):
    """:func:`cohesive_forces` in blocks of :data:`BLOCK` elements, in the buffer ``buf``.

    ``buf``: :func:`block_buffer` (its contents are overwritten). Each block is gathered
    (:func:`gather_block`), its elastic update computed in one vectorised loop
    (:func:`block_trial`), and written back in element order: an element the trial
    flagged takes the full law there (:func:`element_update`, which reads only positions
    and its own state), every other one its trial forces and histories. The trial is the
    full law's operations for a point whose damage does not grow, compiled with the same
    flags; that LLVM then rounds the vectorised loop as the scalar law is not guaranteed but
    verified: forces, states and the energy sum equal the one-by-one loop's bit for bit in
    tests/test_cohesive_element.py and on full paper runs (docs/performance.md).
    """
    k_n, k_s, n_max, s_max, g_n, g_s, eta, thick, d_delete = kernel_parameters(params)
    energy = 0.0
    newly = 0
    o = BLOCK_INPUTS * BLOCK
    m = cohesive.shape[0]
    for s in range(0, m, BLOCK):
        n = min(BLOCK, m - s)
        gather_block(x, cohesive, history, damage, s, n, buf)
        block_trial(buf, n, k_n, k_s, n_max, s_max, thick, d_delete)
        for q in range(n):
            e = s + q
            if deleted[e]:
                continue
            if buf[o + 11 * BLOCK + q] != 0.0:
                ee, nd = element_update(x, cohesive, deleted, history, damage, force,
                                        dissipated, e, k_n, k_s, n_max, s_max, g_n, g_s,
                                        eta, thick, d_delete)
                energy += ee
                newly += nd
                continue
            i1 = numba.uint64(cohesive[e, 0])
            i2 = numba.uint64(cohesive[e, 1])
            i3 = numba.uint64(cohesive[e, 2])
            i4 = numba.uint64(cohesive[e, 3])
            history[e, 0] = buf[o + 9 * BLOCK + q]
            history[e, 1] = buf[o + 10 * BLOCK + q]
            energy += buf[o + 8 * BLOCK + q]
            force[i1, 0] += buf[o + q]
            force[i1, 1] += buf[o + BLOCK + q]
            force[i4, 0] += buf[o + 2 * BLOCK + q]
            force[i4, 1] += buf[o + 3 * BLOCK + q]
            force[i2, 0] += buf[o + 4 * BLOCK + q]
            force[i2, 1] += buf[o + 5 * BLOCK + q]
            force[i3, 0] += buf[o + 6 * BLOCK + q]
            force[i3, 1] += buf[o + 7 * BLOCK + q]
    return energy, newly


@numba.njit(cache=True, fastmath={"contract"})
def cohesive_forces(x, cohesive, deleted, history, damage, params, force, dissipated):
    """Add cohesive nodal forces, update damage and history, delete failed elements.

    Parameters
    ----------
    x : (n_nodes, 2) float64
        Current nodal positions (mm).
    cohesive : (n_coh, 4) int64
        COH2D4 connectivity ``[b_A, a_A, a_B, b_B]`` (module docstring).
    deleted : (n_coh,) bool or uint8, in/out
        Deleted flags. A deleted element is skipped (no force, no energy). An element
        whose damage reaches the deletion threshold at both points is flagged here.
    history : (n_coh, 2) float64, in/out
        History maximum of the effective opening ``d_m`` at the two points (mm);
        start at zero.
    damage : (n_coh, 2) float64, in/out
        Damage at the two points (-). Written every call; the value passed in is a
        lower bound (damage never decreases), so keep the array between calls and
        start it at zero.
    params : (8,) or (9,) float64
        ``[k_n, k_s, N_max, S_max, G_n, G_s, eta, thickness]`` in N/mm^3, N/mm^3,
        MPa, MPa, N/mm, N/mm, -, mm; an optional ninth entry is the deletion damage
        threshold (default ``1 - 1e-9``).
    force : (n_nodes, 2) float64, in/out
        Internal nodal forces (N) are ADDED to it (the caller zeroes it).
    dissipated : (n_coh,) float64, in/out
        Fracture energy dissipated by each element (mJ = N mm); start at zero.

    Returns
    -------
    elastic_energy : float
        Recoverable energy of all intact elements after the update (mJ), summed in
        element order.
    newly_deleted : int
        Number of elements deleted in this call.

    The work is :func:`cohesive_forces_blocked` with a buffer of its own; a caller that
    calls it often passes one buffer to that function instead.
    """
    return cohesive_forces_blocked(x, cohesive, deleted, history, damage, params, force,
                                   dissipated, block_buffer())


@numba.njit(cache=True)
def cohesive_stiffness_dt(x, cohesive, nodal_mass, params):
    """Largest stable explicit increment (s) that the cohesive springs alone allow.

    Each node pair (1, 4) and (2, 3) of every element is treated as two free masses
    ``m_a, m_b`` (tonne) joined by a spring ``k = max(k_n, k_s) L h / 2`` (N/mm)
    with ``L`` the current mid-line length (mm) and ``h`` the thickness (mm):
    ``omega = sqrt(k (1/m_a + 1/m_b))`` (rad/s) and ``dt = 2 / omega``. The minimum
    over all pairs is returned (``inf`` without elements). For the paper's values
    ``max(k_n, k_s) = k_n``.

    Parameters
    ----------
    x : (n_nodes, 2) float64
        Current nodal positions (mm).
    cohesive : (n_coh, 4) int64
        COH2D4 connectivity.
    nodal_mass : (n_nodes,) float64
        Lumped nodal masses (tonne).
    params : float64 array
        Kernel parameters (see :func:`cohesive_forces`).

    Notes
    -----
    This is the two-body bound of the brief, not a global one: a node that also
    belongs to the neighbouring cohesive element and to its triangle sees a stiffer
    system, so the driver should combine it with the bulk increment and apply its
    usual safety factor. Deleted elements are not excluded (conservative).
    """
    k = max(params[0], params[1])
    thick = params[7]
    w2_max = 0.0
    for e in range(cohesive.shape[0]):
        i1 = cohesive[e, 0]
        i2 = cohesive[e, 1]
        i3 = cohesive[e, 2]
        i4 = cohesive[e, 3]
        length = midline(x, i1, i2, i3, i4)[2]
        spring = k * 0.5 * length * thick
        # omega^2 = k (1/m_a + 1/m_b) = k (m_a + m_b) / (m_a m_b)
        ma = nodal_mass[i1]
        mb = nodal_mass[i4]
        w2 = spring * (ma + mb) / (ma * mb)
        if w2 > w2_max:
            w2_max = w2
        ma = nodal_mass[i2]
        mb = nodal_mass[i3]
        w2 = spring * (ma + mb) / (ma * mb)
        if w2 > w2_max:
            w2_max = w2
    if w2_max <= 0.0:
        return np.inf
    return 2.0 / math.sqrt(w2_max)
