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

Performance: one thread, 26 885 elements, 2-core Xeon VM: about 0.62 ms per call with
all elements elastic, about 1.5 ms with every point softening (worst case). The law is
compiled into these kernels; numba's cache is keyed on the whole package
(:mod:`sandrepro.numba_cache`), so an edit of the law recompiles them.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sandrepro.materials.traction_separation import traction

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
def midline(x, i1, i2, i3, i4):
    """Mid-line vector ``m_2 - m_1`` (mm, two components) and its length ``L`` (mm)."""
    tx = 0.5 * (x[i2, 0] + x[i3, 0] - x[i1, 0] - x[i4, 0])
    ty = 0.5 * (x[i2, 1] + x[i3, 1] - x[i1, 1] - x[i4, 1])
    return tx, ty, math.sqrt(tx * tx + ty * ty)


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def pair_openings(x, i1, i2, i3, i4, tx, ty, inv_length):
    """Element frame and the openings of the two node pairs (top minus bottom).

    ``(tx, ty)`` is the mid-line vector of :func:`midline` (mm) and ``inv_length``
    its inverse length (1/mm). Returns ``((t_x, t_y, n_x, n_y), d_n1, d_s1, d_n2,
    d_s2)``: the unit tangent and normal (-) and the normal and shear openings of
    pairs (1, 4) and (2, 3) (mm).
    """
    tx *= inv_length
    ty *= inv_length
    nx = -ty
    ny = tx
    ax = x[i4, 0] - x[i1, 0]
    ay = x[i4, 1] - x[i1, 1]
    bx = x[i3, 0] - x[i2, 0]
    by = x[i3, 1] - x[i2, 1]
    dn1 = ax * nx + ay * ny
    ds1 = ax * tx + ay * ty
    dn2 = bx * nx + by * ny
    ds2 = bx * tx + by * ty
    return (tx, ty, nx, ny), dn1, ds1, dn2, ds2


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def add_pair_forces(force, i1, i2, i3, i4, w, ee, inv_length, frame, point1, point2):
    """Add the nodal forces (N) of one element to ``force`` (module docstring).

    ``w`` is the point weight (mm^2), ``ee`` the element's recoverable energy (mJ),
    ``inv_length`` the inverse mid-line length (1/mm), ``frame`` the
    ``(t_x, t_y, n_x, n_y)`` of :func:`pair_openings`, and ``point1``, ``point2`` the
    ``(t_n, t_s, d_n, d_s)`` (MPa, MPa, mm, mm) of the two integration points.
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
    force[i1, 0] += f1x + gx
    force[i1, 1] += f1y + gy
    force[i4, 0] += -f1x + gx
    force[i4, 1] += -f1y + gy
    force[i2, 0] += f2x - gx
    force[i2, 1] += f2y - gy
    force[i3, 0] += -f2x - gx
    force[i3, 1] += -f2y - gy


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
        Recoverable energy of all intact elements after the update (mJ).
    newly_deleted : int
        Number of elements deleted in this call.
    """
    k_n, k_s, n_max, s_max, g_n, g_s, eta, thick, d_delete = kernel_parameters(params)
    energy = 0.0
    newly = 0
    for e in range(cohesive.shape[0]):
        if deleted[e]:
            continue
        # Unsigned indices skip numba's negative-index wrap-around (about 10 % faster).
        i1 = numba.uint64(cohesive[e, 0])
        i2 = numba.uint64(cohesive[e, 1])
        i3 = numba.uint64(cohesive[e, 2])
        i4 = numba.uint64(cohesive[e, 3])
        tx, ty, length = midline(x, i1, i2, i3, i4)
        if length <= MIN_LENGTH:
            continue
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
        # Recoverable energy w (psi_1 + psi_2); for this secant law psi = t . d / 2,
        # identical to traction_separation.elastic_energy_density.
        ee = 0.5 * w * (tn1 * dn1 + ts1 * ds1 + tn2 * dn2 + ts2 * ds2)
        if dm1 >= d_delete and dm2 >= d_delete:
            deleted[e] = 1
            newly += 1
            dissipated[e] += ee
            continue
        energy += ee
        add_pair_forces(force, i1, i2, i3, i4, w, ee, inv_length, frame,
                        (tn1, ts1, dn1, ds1), (tn2, ts2, dn2, ds2))
    return energy, newly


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
