r"""CPE3 bulk element: 3-node plane-strain triangle, corotational, linear elastic.

Every function is an ``@numba.njit(cache=True)`` loop over flat arrays; the force
kernel runs over element *colours* (blocks of triangles that share no node, see
:func:`greedy_colouring`) with ``numba.prange`` inside a colour, so the scatter to
the nodes is race-free and the result does not depend on the number of threads.

Units: lengths mm, forces N, stresses MPa, densities t/mm^3, time s, energy mJ.

Formulation (why corotational)
------------------------------
The deformation gradient of a linear triangle is constant,
``F = sum_a x_a (x) dN_a/dX`` (2 x 2). Its polar decomposition ``F = R U`` has, in
2D, the closed form

    R = [[c, -s], [s, c]],   (c, s) = (F11 + F22, F21 - F12) / |(F11 + F22, F21 - F12)|

(no trigonometric call, no eigen-solve). The strain is the Biot strain
``e = U - I`` (``U = R^T F``, symmetric by construction), the stress in the rotated
frame is small-strain plane-strain Hooke ``T = lam tr(e) I + 2 mu e`` and the
first Piola-Kirchhoff stress is ``P = R T``. The strain energy density is
``W = lam tr(e)^2 / 2 + mu e:e``. Because ``T`` is an isotropic function of ``U`` it
commutes with ``U``, and then ``P = R T`` is exactly ``dW/dF``: the element is
hyperelastic, its nodal forces are the exact gradient of its energy, and explicit
integration conserves energy to the time-integration error.

Chosen over St Venant-Kirchhoff because:

* rigid rotations of any size give exactly zero strain and stress (``U = I``),
  which is what a tumbling fragment needs;
* for small strains ``e`` is the engineering strain of the rotated element, so the
  response is Abaqus' linear elastic CPE3 (Abaqus/Explicit with NLGEOM integrates a
  hypoelastic Jaumann rate; the two agree to first order in the strain, and for a
  fracture-dominated problem at strains of 1e-3 the difference is of order 1e-3);
* St Venant-Kirchhoff softens in compression and loses stability at a stretch of
  ``1/sqrt(3)``; crushing grains are loaded in compression;
* cost: one square root and a few dozen multiplications per element.

Bulk viscosity (Abaqus/Explicit form)
-------------------------------------
With the volumetric strain rate ``eps_v' = A' / A`` (current area ``A``; plane
strain has no out-of-plane rate) a pressure-like stress ``q I`` (MPa, positive in
expansion, so it always opposes the volume change) is added::

    q = b1 rho c_d L_e eps_v' + b2^2 rho L_e^2 eps_v' |min(eps_v', 0)|

``b1`` (default 0.06) is linear, ``b2`` (default 1.2) quadratic and only acts in
compression. Its nodal force is ``f_a = q t dA/dx_a`` and its dissipated power is
``q t A' >= 0``. ``rho`` is the (possibly mass-scaled) element density, ``c_d`` the
plane-strain P-wave speed and ``L_e`` the element characteristic length; the
kernel takes the two products as precomputed per-element coefficients
``visc[e] = (b1 rho c_d L_e t, b2^2 rho L_e^2 t)``.

One triangle, numpy equivalent
------------------------------
With ``X`` and ``V`` its (3, 2) current positions and velocities, ``g`` its (3, 2)
reference gradients and ``vol`` its reference volume (:func:`triangle_force`)::

    F = X.T @ g                                  # 2 x 2
    c, s = F[0,0] + F[1,1], F[1,0] - F[0,1]
    R = np.array([[c, -s], [s, c]]) / np.hypot(c, s)
    e = R.T @ F - np.eye(2)                      # Biot strain, symmetric
    T = lam * np.trace(e) * np.eye(2) + 2 * mu * e
    f_int = vol * g @ (R @ T).T                  # (3, 2): f_a = vol P g_a
    dA = 0.5 * np.array([[X[1,1]-X[2,1], X[2,0]-X[1,0]],
                         [X[2,1]-X[0,1], X[0,0]-X[2,0]],
                         [X[0,1]-X[1,1], X[1,0]-X[0,0]]])   # dA/dx_a
    A = 0.5 * ((X[1,0]-X[0,0])*(X[2,1]-X[0,1]) - (X[2,0]-X[0,0])*(X[1,1]-X[0,1]))
    Adot = np.sum(dA * V)
    rate = Adot / A
    q_t = visc[0] * rate + visc[1] * rate * abs(min(rate, 0))  # q * t
    f_int += q_t * dA
    energy = vol * (0.5 * lam * np.trace(e)**2 + mu * np.sum(e * e))
    power = q_t * Adot
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

# ----------------------------------------------------------------------------
# Setup kernels (once per model)
# ----------------------------------------------------------------------------


@numba.njit(cache=True)
def reference_geometry(nodes, triangles):
    """Shape-function gradients, areas and characteristic lengths in the reference state.

    Parameters
    ----------
    nodes : (n, 2) float64
        Reference coordinates, mm.
    triangles : (m, 3) int64
        Counter-clockwise node indices.

    Returns
    -------
    grad : (m, 6) float64
        ``[dN1/dX, dN1/dY, dN2/dX, dN2/dY, dN3/dX, dN3/dY]``, 1/mm.
    area : (m,) float64
        Reference area, mm^2 (negative if a triangle is clockwise).
    length : (m,) float64
        Characteristic length ``2 area / longest edge`` (the smallest altitude), mm.

    Notes
    -----
    numpy equivalent::

        p = nodes[triangles]                                  # (m, 3, 2)
        x, y = p[..., 0], p[..., 1]
        area = 0.5 * ((x[:,1]-x[:,0])*(y[:,2]-y[:,0]) - (x[:,2]-x[:,0])*(y[:,1]-y[:,0]))
        b = np.stack([y[:,1]-y[:,2], y[:,2]-y[:,0], y[:,0]-y[:,1]], 1) / (2*area[:,None])
        c = np.stack([x[:,2]-x[:,1], x[:,0]-x[:,2], x[:,1]-x[:,0]], 1) / (2*area[:,None])
        grad = np.stack([b, c], 2).reshape(-1, 6)
        edges = np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2)
        length = 2 * area / edges.max(1)
    """
    m = triangles.shape[0]
    grad = np.empty((m, 6))
    area = np.empty(m)
    length = np.empty(m)
    for e in range(m):
        i, j, k = triangles[e, 0], triangles[e, 1], triangles[e, 2]
        x1, y1 = nodes[i, 0], nodes[i, 1]
        x2, y2 = nodes[j, 0], nodes[j, 1]
        x3, y3 = nodes[k, 0], nodes[k, 1]
        a2 = (x2 - x1) * (y3 - y1) - (x3 - x1) * (y2 - y1)
        inv = 1.0 / a2
        grad[e, 0] = (y2 - y3) * inv
        grad[e, 1] = (x3 - x2) * inv
        grad[e, 2] = (y3 - y1) * inv
        grad[e, 3] = (x1 - x3) * inv
        grad[e, 4] = (y1 - y2) * inv
        grad[e, 5] = (x2 - x1) * inv
        area[e] = 0.5 * a2
        l12 = math.hypot(x2 - x1, y2 - y1)
        l23 = math.hypot(x3 - x2, y3 - y2)
        l31 = math.hypot(x1 - x3, y1 - y3)
        length[e] = abs(a2) / max(l12, max(l23, l31))
    return grad, area, length


@numba.njit(cache=True)
def lumped_mass(triangles, area, density, thickness, n_nodes):
    """Row-sum lumped nodal masses, ``area * rho * t / 3`` per corner (t).

    Parameters
    ----------
    triangles : (m, 3) int64
    area : (m,) float64, mm^2.
    density : (m,) float64
        Per-triangle density, t/mm^3 (mass-scaled where scaling applies).
    thickness : float
        Out-of-plane thickness, mm.
    n_nodes : int

    Returns
    -------
    mass : (n_nodes,) float64, t.

    Notes
    -----
    numpy equivalent::

        mass = np.zeros(n_nodes)
        np.add.at(mass, triangles.ravel(), np.repeat(area * density * thickness / 3, 3))
    """
    mass = np.zeros(n_nodes)
    for e in range(triangles.shape[0]):
        me = abs(area[e]) * density[e] * thickness / 3.0
        for k in range(3):
            mass[triangles[e, k]] += me
    return mass


@numba.njit(cache=True)
def lame(E, nu):
    """Lame constants ``(lambda, mu)`` (MPa) from E (MPa) and nu (-).

    ``lambda = E nu / ((1 + nu)(1 - 2 nu))``, ``mu = E / (2 (1 + nu))``; in plane strain
    the P-wave (constrained) modulus is ``M = lambda + 2 mu``.
    """
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


@numba.njit(cache=True)
def stable_increments(length, material_id, materials, density, b1):
    """Per-triangle stable increment ``dt_e = (L_e / c_d) (sqrt(1 + xi^2) - xi)``, s.

    Parameters
    ----------
    length : (m,) float64
        Characteristic length (smallest altitude), mm.
    material_id : (m,) int64
        Row of ``materials`` for each triangle.
    materials : (n_mat, 3) float64
        ``[E (MPa), nu (-), rho (t/mm^3)]``; ``rho`` here is unused (see ``density``).
    density : (m,) float64
        Per-triangle (possibly mass-scaled) density, t/mm^3.
    b1 : float
        Linear bulk-viscosity coefficient; ``xi = b1`` is the damping fraction it
        gives the highest element mode (Abaqus' estimate). 0 gives ``L_e / c_d``.

    Returns
    -------
    dt : (m,) float64, s.

    Notes
    -----
    ``c_d = sqrt((lambda + 2 mu) / rho)`` is the plane-strain P-wave speed.
    numpy equivalent::

        E, nu = materials[material_id, 0], materials[material_id, 1]
        lam, mu = E*nu/((1+nu)*(1-2*nu)), E/(2*(1+nu))
        dt = length / np.sqrt((lam + 2*mu) / density) * (np.sqrt(1 + b1**2) - b1)
    """
    m = length.shape[0]
    out = np.empty(m)
    factor = math.sqrt(1.0 + b1 * b1) - b1
    for e in range(m):
        lam, mu = lame(materials[material_id[e], 0], materials[material_id[e], 1])
        cd = math.sqrt((lam + 2.0 * mu) / density[e])
        out[e] = length[e] / cd * factor
    return out


@numba.njit(cache=True)
def viscosity_coefficients(length, material_id, materials, density, thickness, b1, b2):
    """Per-triangle bulk-viscosity coefficients ``(b1 rho c_d L_e t, b2^2 rho L_e^2 t)``.

    Units: the first is N s/mm^2 (times a strain rate 1/s and an area rate it gives
    a power), the second N s^2/mm. See the module docstring for ``q``.

    Notes
    -----
    numpy equivalent::

        cd = np.sqrt((lam + 2*mu) / density)
        visc = np.stack([b1*density*cd*length*t, b2**2*density*length**2*t], 1)
    """
    m = length.shape[0]
    out = np.empty((m, 2))
    for e in range(m):
        lam, mu = lame(materials[material_id[e], 0], materials[material_id[e], 1])
        rho = density[e]
        cd = math.sqrt((lam + 2.0 * mu) / rho)
        out[e, 0] = b1 * rho * cd * length[e] * thickness
        out[e, 1] = b2 * b2 * rho * length[e] * length[e] * thickness
    return out


def greedy_colouring(connectivity: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Order elements so that each colour block touches every node at most once.

    Parameters
    ----------
    connectivity : (m, k) int64
        Node indices of each element.
    n_nodes : int

    Returns
    -------
    order : (m,) int64
        Element indices sorted by colour, ascending index within a colour.
    colour_ptr : (n_colours + 1,) int64
        Colour ``c`` holds ``order[colour_ptr[c]:colour_ptr[c + 1]]``.

    Notes
    -----
    A mesh whose triangles own their nodes (after cohesive insertion) gets one
    colour. Greedy first-fit: an element with ``k`` nodes each in at most ``d``
    elements needs at most ``k (d - 1) + 1`` colours.
    """
    colour = _greedy_colour(np.ascontiguousarray(connectivity, dtype=np.int64), n_nodes)
    order = np.argsort(colour, kind="stable").astype(np.int64)
    n_col = int(colour.max()) + 1 if colour.size else 0
    ptr = np.zeros(n_col + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(np.bincount(colour, minlength=n_col))
    return order, ptr


@numba.njit(cache=True)
def _greedy_colour(conn, n_nodes):
    m, k = conn.shape
    colour = np.empty(m, dtype=np.int64)
    # used[node] is a bit mask of the colours already touching the node (<= 63 colours
    # in the fast path; more fall back to a list scan, which never happens for meshes).
    used = np.zeros(n_nodes, dtype=np.int64)
    for e in range(m):
        mask = np.int64(0)
        for j in range(k):
            mask |= used[conn[e, j]]
        c = 0
        while c < 63 and (mask >> c) & 1:
            c += 1
        if c == 63:
            raise ValueError("more than 63 colours needed")
        colour[e] = c
        for j in range(k):
            used[conn[e, j]] |= np.int64(1) << c
    return colour


# ----------------------------------------------------------------------------
# Per-step kernel
# ----------------------------------------------------------------------------


#: LLVM fast-math flags for the per-step kernels: FMA contraction, reassociation and
#: reciprocal approximations are allowed; NaN and infinity semantics are kept, so a
#: collapsed element still shows up as NaN instead of being optimised away.
FASTMATH = {"contract", "reassoc", "arcp", "nsz"}


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def triangle_force(x1, y1, x2, y2, x3, y3, vx1, vy1, vx2, vy2, vx3, vy3,
                   g1x, g1y, g2x, g2y, g3x, g3y, w, lam, mu, cv1, cv2):
    """Nodal internal forces, strain energy and viscous power of one triangle.

    Parameters
    ----------
    x1 ... y3 : float
        Current corner positions, mm.
    vx1 ... vy3 : float
        Corner velocities, mm/s.
    g1x ... g3y : float
        Reference shape-function gradients, 1/mm.
    w : float
        Reference volume (area times thickness), mm^3.
    lam, mu : float
        Lame constants, MPa.
    cv1, cv2 : float
        Bulk-viscosity coefficients ``b1 rho c_d L_e t`` and ``b2^2 rho L_e^2 t``.

    Returns
    -------
    tuple
        ``(fx1, fy1, fx2, fy2, fx3, fy3, energy, power, qt, area, adot)``: internal
        forces ``f_int = dW/dx + f_visc`` (N, the force the element exerts on a node is
        ``-f_int``), strain energy (mJ), viscous power (mJ/s), ``q t`` (N/mm), current
        area (mm^2) and area rate (mm^2/s).

    """
    f11 = x1 * g1x + x2 * g2x + x3 * g3x
    f12 = x1 * g1y + x2 * g2y + x3 * g3y
    f21 = y1 * g1x + y2 * g2x + y3 * g3x
    f22 = y1 * g1y + y2 * g2y + y3 * g3y
    # polar decomposition F = R U in closed form
    c = f11 + f22
    s = f21 - f12
    rinv = 1.0 / math.sqrt(c * c + s * s)
    c *= rinv
    s *= rinv
    # Biot strain e = U - I, U = R^T F (symmetric)
    e11 = c * f11 + s * f21 - 1.0
    e22 = c * f22 - s * f12 - 1.0
    e12 = c * f12 + s * f22
    tr = e11 + e22
    t11 = lam * tr + 2.0 * mu * e11
    t22 = lam * tr + 2.0 * mu * e22
    t12 = 2.0 * mu * e12
    energy = w * (0.5 * lam * tr * tr + mu * (e11 * e11 + e22 * e22 + 2.0 * e12 * e12))
    # first Piola-Kirchhoff stress P = R T, times the reference volume
    p11 = w * (c * t11 - s * t12)
    p12 = w * (c * t12 - s * t22)
    p21 = w * (s * t11 + c * t12)
    p22 = w * (s * t12 + c * t22)
    # bulk viscosity: dA/dx_a (mm), area rate A' (mm^2/s), q t (N/mm)
    ax1 = 0.5 * (y2 - y3)
    ay1 = 0.5 * (x3 - x2)
    ax2 = 0.5 * (y3 - y1)
    ay2 = 0.5 * (x1 - x3)
    ax3 = 0.5 * (y1 - y2)
    ay3 = 0.5 * (x2 - x1)
    adot = ax1 * vx1 + ay1 * vy1 + ax2 * vx2 + ay2 * vy2 + ax3 * vx3 + ay3 * vy3
    area = 0.5 * ((x2 - x1) * (y3 - y1) - (x3 - x1) * (y2 - y1))
    rate = adot / area
    qt = cv1 * rate - cv2 * rate * min(rate, 0.0)
    power = qt * adot
    return (p11 * g1x + p12 * g1y + qt * ax1,
            p21 * g1x + p22 * g1y + qt * ay1,
            p11 * g2x + p12 * g2y + qt * ax2,
            p21 * g2x + p22 * g2y + qt * ay2,
            p11 * g3x + p12 * g3y + qt * ax3,
            p21 * g3x + p22 * g3y + qt * ay3,
            energy, power, qt, area, adot)


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def viscous_step_work(visc_state, e, qt, area, adot, dt):
    """Trapezoidal viscous work (mJ) of triangle ``e`` over the step; store its new state.

    ``qt`` (N/mm), ``area`` (mm^2) and ``adot`` (mm^2/s) are the current values from
    :func:`triangle_force`, ``dt`` (s) the increment; ``visc_state[e]`` holds
    ``[q t, A]`` of the previous call on entry and the current ones on exit. The work is
    ``(qt_old (2 (A - A_old) - dt A') + qt dt A') / 2`` (see :func:`internal_forces`).
    """
    s1 = dt * adot
    work = 0.5 * (visc_state[e, 0] * (2.0 * (area - visc_state[e, 1]) - s1) + qt * s1)
    visc_state[e, 0] = qt
    visc_state[e, 1] = area
    return work


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def scatter_triangle(x, v, triangles, grad, vol, material_id, lame_table, visc, force,
                     visc_state, dt, e):
    """Forces of triangle ``e`` subtracted from ``force``; its state stored.

    Returns its strain energy (mJ), viscous power (mJ/s) and viscous work of the step
    (mJ), for :func:`internal_forces`.
    """
    i = triangles[e, 0]
    j = triangles[e, 1]
    k = triangles[e, 2]
    mat = material_id[e]
    r = triangle_force(x[i, 0], x[i, 1], x[j, 0], x[j, 1], x[k, 0], x[k, 1],
                       v[i, 0], v[i, 1], v[j, 0], v[j, 1], v[k, 0], v[k, 1],
                       grad[e, 0], grad[e, 1], grad[e, 2], grad[e, 3],
                       grad[e, 4], grad[e, 5], vol[e],
                       lame_table[mat, 0], lame_table[mat, 1], visc[e, 0], visc[e, 1])
    work = viscous_step_work(visc_state, e, r[8], r[9], r[10], dt)
    force[i, 0] -= r[0]
    force[i, 1] -= r[1]
    force[j, 0] -= r[2]
    force[j, 1] -= r[3]
    force[k, 0] -= r[4]
    force[k, 1] -= r[5]
    return r[6], r[7], work


#: Triangles per block of the one-thread force loop (:func:`blocked_forces`).
BLOCK = 128
#: Rows of the flat block buffer: the 12 corner positions and velocities
#: (:func:`gather_corners`), then the 11 results of :func:`triangle_force`
#: (:func:`block_forces`); row ``r`` of triangle ``q`` of a block is ``buf[r * BLOCK + q]``.
BLOCK_CORNERS = 12
BLOCK_ROWS = BLOCK_CORNERS + 11
#: Rows of :func:`element_constants`.
N_CONSTANTS = 11


@numba.njit(cache=True, fastmath=False)
def element_constants(grad, vol, material_id, lame_table, visc):
    """The per-triangle constants of :func:`triangle_force` as rows, for :func:`blocked_forces`.

    Returns an (11, m) float64 array: rows 0-5 the reference gradients (1/mm), 6 the
    reference volume (mm^3), 7-8 ``lam`` and ``mu`` (MPa), 9-10 the two bulk-viscosity
    coefficients (:func:`internal_forces` describes each input). numpy equivalent:
    ``np.vstack([grad.T, vol, lame_table[material_id].T, visc.T])``.
    """
    m = grad.shape[0]
    out = np.empty((N_CONSTANTS, m))
    for e in range(m):
        for c in range(6):
            out[c, e] = grad[e, c]
        out[6, e] = vol[e]
        out[7, e] = lame_table[material_id[e], 0]
        out[8, e] = lame_table[material_id[e], 1]
        out[9, e] = visc[e, 0]
        out[10, e] = visc[e, 1]
    return out


@numba.njit(cache=True, fastmath=False)
def gather_corners(x, v, triangles, s, n, buf):
    """Copy the corner positions (mm) and velocities (mm/s) of triangles ``s .. s + n - 1``.

    Into rows 0-11 of the block buffer, in the argument order of :func:`triangle_force`
    (``x1 y1 x2 y2 x3 y3`` then ``vx1 .. vy3``).
    """
    for q in range(n):
        e = s + q
        i = triangles[e, 0]
        j = triangles[e, 1]
        k = triangles[e, 2]
        buf[q] = x[i, 0]
        buf[BLOCK + q] = x[i, 1]
        buf[2 * BLOCK + q] = x[j, 0]
        buf[3 * BLOCK + q] = x[j, 1]
        buf[4 * BLOCK + q] = x[k, 0]
        buf[5 * BLOCK + q] = x[k, 1]
        buf[6 * BLOCK + q] = v[i, 0]
        buf[7 * BLOCK + q] = v[i, 1]
        buf[8 * BLOCK + q] = v[j, 0]
        buf[9 * BLOCK + q] = v[j, 1]
        buf[10 * BLOCK + q] = v[k, 0]
        buf[11 * BLOCK + q] = v[k, 1]


@numba.njit(cache=True, error_model="numpy", fastmath=False)
def block_forces(buf, constants, s, n):
    """:func:`triangle_force` of the ``n`` gathered triangles ``s ..``; results into rows 12-22.

    One loop over contiguous rows, so LLVM vectorises it (four triangles per AVX2
    instruction); the buffer is one flat array with rows a compile-time ``BLOCK`` apart,
    which leaves LLVM one run-time alias check (against ``constants``) instead of one per
    row pair, past its limit. ``error_model="numpy"`` drops the zero-division branches
    that would stop it (a collapsed triangle gives inf or NaN, which the run's failure
    watch reports). No ``fastmath``: every operation is the one-by-one loop's IEEE
    operation, so the results are the same bit for bit.
    """
    c = constants
    o = BLOCK_CORNERS * BLOCK
    for q in range(n):
        e = s + q
        r = triangle_force(buf[q], buf[BLOCK + q], buf[2 * BLOCK + q], buf[3 * BLOCK + q],
                           buf[4 * BLOCK + q], buf[5 * BLOCK + q], buf[6 * BLOCK + q],
                           buf[7 * BLOCK + q], buf[8 * BLOCK + q], buf[9 * BLOCK + q],
                           buf[10 * BLOCK + q], buf[11 * BLOCK + q], c[0, e], c[1, e],
                           c[2, e], c[3, e], c[4, e], c[5, e], c[6, e], c[7, e], c[8, e],
                           c[9, e], c[10, e])
        # written out: a loop over the tuple's items left the whole loop scalar
        buf[o + q] = r[0]
        buf[o + BLOCK + q] = r[1]
        buf[o + 2 * BLOCK + q] = r[2]
        buf[o + 3 * BLOCK + q] = r[3]
        buf[o + 4 * BLOCK + q] = r[4]
        buf[o + 5 * BLOCK + q] = r[5]
        buf[o + 6 * BLOCK + q] = r[6]
        buf[o + 7 * BLOCK + q] = r[7]
        buf[o + 8 * BLOCK + q] = r[8]
        buf[o + 9 * BLOCK + q] = r[9]
        buf[o + 10 * BLOCK + q] = r[10]


@numba.njit(cache=True, fastmath=False)
def scatter_block(buf, triangles, force, visc_state, dt, s, n, energy, power, work):
    """Subtract the block's forces from ``force``, store its viscous states, add its sums.

    In triangle order, as :func:`scatter_triangle` does one by one: the running sums
    ``energy`` (mJ), ``power`` (mJ/s) and ``work`` (mJ) come in and go out, so they are
    associated as in the one-by-one loop.
    """
    o = BLOCK_CORNERS * BLOCK
    for q in range(n):
        e = s + q
        i = triangles[e, 0]
        j = triangles[e, 1]
        k = triangles[e, 2]
        work += viscous_step_work(visc_state, e, buf[o + 8 * BLOCK + q],
                                  buf[o + 9 * BLOCK + q], buf[o + 10 * BLOCK + q], dt)
        force[i, 0] -= buf[o + q]
        force[i, 1] -= buf[o + BLOCK + q]
        force[j, 0] -= buf[o + 2 * BLOCK + q]
        force[j, 1] -= buf[o + 3 * BLOCK + q]
        force[k, 0] -= buf[o + 4 * BLOCK + q]
        force[k, 1] -= buf[o + 5 * BLOCK + q]
        energy += buf[o + 6 * BLOCK + q]
        power += buf[o + 7 * BLOCK + q]
    return energy, power, work


@numba.njit(cache=True, fastmath=False)
def blocked_forces(x, v, triangles, constants, colour_ptr, force, visc_state, dt):
    """:func:`internal_forces` on one thread, in blocks of :data:`BLOCK` triangles.

    ``constants``: :func:`element_constants` of the triangles (the solver keeps them in
    ``Bulk.constants``); the other arguments and the returns as :func:`internal_forces`.
    Each block is gathered into a flat buffer (:func:`gather_corners`), computed in one
    vectorised loop (:func:`block_forces`) and scattered in triangle order
    (:func:`scatter_block`); plain loops, because a parallel loop costs a few microseconds
    to start even on one thread, once per colour (a fifth of a subcycled wheel-rail
    step). The forces and element states are those of the parallel loop of
    :func:`internal_forces` bit for bit, and the sums those of a one-by-one loop in
    triangle order (the parallel loop associates them per thread chunk); both are compiled
    without ``fastmath`` (with reassociation and contraction allowed, LLVM compiled loop
    bodies differently, a last bit in 22 of 12,944 force components of the 0.71 mm case).
    The time is 0.70-0.72 of the one-by-one loop's on the paper case's rail
    (docs/performance.md). On one thread a triangle of zero area gives NaN forces (the
    one-by-one loop raised ``ZeroDivisionError``), as the parallel loop does.
    """
    energy = 0.0
    power = 0.0
    work = 0.0
    buf = np.empty(BLOCK_ROWS * BLOCK)
    for col in range(colour_ptr.shape[0] - 1):
        end = colour_ptr[col + 1]
        for s in range(colour_ptr[col], end, BLOCK):
            n = min(BLOCK, end - s)
            gather_corners(x, v, triangles, s, n, buf)
            block_forces(buf, constants, s, n)
            energy, power, work = scatter_block(buf, triangles, force, visc_state, dt, s, n,
                                                energy, power, work)
    return energy, power, work


@numba.njit(cache=True, parallel=True)
def internal_forces(x, v, triangles, grad, vol, material_id, lame_table, visc, colour_ptr,
                    force, visc_state, dt, serial=False):
    """Add the bulk internal forces to ``force``; return the energies.

    Parameters
    ----------
    x : (n, 2) float64
        Current positions, mm.
    v : (n, 2) float64
        Velocities used by the bulk viscosity, mm/s (the mid-step velocity in the
        central-difference loop).
    triangles : (m, 3) int64
    grad : (m, 6) float64
        Reference shape-function gradients, 1/mm (:func:`reference_geometry`).
    vol : (m,) float64
        Reference area times thickness, mm^3.
    material_id : (m,) int64
    lame_table : (n_mat, 2) float64
        ``[lambda, mu]`` per material, MPa.
    visc : (m, 2) float64
        Bulk-viscosity coefficients (:func:`viscosity_coefficients`); zeros switch
        it off.
    colour_ptr : (n_colours + 1,) int64
        Triangles ``colour_ptr[c]:colour_ptr[c+1]`` share no node (the triangle
        arrays must be in colour order, :func:`greedy_colouring`).
    force : (n, 2) float64
        Nodal force array, N, in the convention of the other kernels
        (:mod:`sandrepro.elements.cohesive`, :mod:`sandrepro.contact`): forces *on the
        nodes*, ``M a = force + f_ext``. The bulk internal force
        ``f_int = dW/dx + f_visc`` is SUBTRACTED from it.
    visc_state : (m, 2) float64, in/out
        ``[q t, A]`` of the previous call (N/mm, mm^2); start at zero. Used for the
        trapezoidal viscous work and overwritten with the current values.
    dt : float
        Increment since the previous call, s (the positions moved by
        ``dt * v``); 0 for a call that is not a time step.
    serial : bool
        :func:`blocked_forces` instead of ``prange`` (for one thread: the same result,
        bit for bit, without a parallel region per colour; it builds the
        :func:`element_constants` of every call, which the solver keeps instead).

    Returns
    -------
    strain_energy : float
        ``sum_e vol_e (lam tr(e)^2 / 2 + mu e:e)``, mJ.
    viscous_power : float
        ``sum_e q_e t A'_e``, mJ/s (>= 0).
    viscous_work : float
        Trapezoidal work of the viscous forces over the step,
        ``sum_e (f_v^old . dx + f_v . dx) / 2`` (mJ), evaluated per element as
        ``(qt_old (2 (A - A_old) - dt A') + qt dt A') / 2``: exact because ``A`` is
        quadratic in the nodal positions, so ``dA/dx(x_old) . dx = 2 dA - dA/dx(x) . dx``.
        This is the energy the central-difference update actually removes.

    Notes
    -----
    numpy equivalent: the module docstring's one-triangle expressions, then
    ``force[tri] -= f_int`` for every triangle ``tri``.
    """
    energy = 0.0
    power = 0.0
    work = 0.0
    if serial:
        return blocked_forces(x, v, triangles,
                              element_constants(grad, vol, material_id, lame_table, visc),
                              colour_ptr, force, visc_state, dt)
    for col in range(colour_ptr.shape[0] - 1):
        for e in prange(colour_ptr[col], colour_ptr[col + 1]):
            de, dp, dw = scatter_triangle(x, v, triangles, grad, vol, material_id,
                                          lame_table, visc, force, visc_state, dt, e)
            energy += de
            power += dp
            work += dw
    return energy, power, work


@numba.njit(cache=True, parallel=True, fastmath=FASTMATH)
def kick_drift_levels(x, v, f, inv_mass, dt, node_level, step, serial=False):
    """Central-difference update with a cadence per node (multi-time-step integration).

    A node of level ``l`` is kicked at the steps ``step`` that are multiples of
    ``r = 2^l`` with its own increment: ``v += r dt f / m``; every node drifts every
    step, ``x += dt v``, so between its kicks a slow node moves on a straight line (the
    linear interpolation the faster triangles around it see). ``f = 0`` afterwards.
    numpy equivalent: ``r = 2 ** node_level; on = step % r == 0;
    v[on] += (r dt)[on, None] * f[on] * inv_mass[on]; x += dt * v; f[:] = 0``.
    """
    if serial:
        for i in range(x.shape[0]):
            kick_drift_level(x, v, f, inv_mass, dt, node_level, step, i)
        return
    for i in prange(x.shape[0]):
        kick_drift_level(x, v, f, inv_mass, dt, node_level, step, i)


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def kick_drift_level(x, v, f, inv_mass, dt, node_level, step, i):
    """:func:`kick_drift_levels` for node ``i``."""
    ratio = 1 << node_level[i]
    if step % ratio == 0:
        h = ratio * dt
        v[i, 0] += h * f[i, 0] * inv_mass[i, 0]
        v[i, 1] += h * f[i, 1] * inv_mass[i, 1]
    x[i, 0] += dt * v[i, 0]
    x[i, 1] += dt * v[i, 1]
    f[i, 0] = 0.0
    f[i, 1] = 0.0


def subcycling_levels(triangles: np.ndarray, dt_e: np.ndarray, dt: float, max_level: int,
                      n_nodes: int, keep: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Levels of the nodes and of the triangles for multi-time-step integration.

    A node steps at ``2^l dt``, ``l`` the largest level (at most ``max_level``) with
    ``2^l dt <= dt_e`` for every triangle around it (``dt_e``: each triangle's own stable
    increment in s, with the safety factor applied by the caller); nodes marked in
    ``keep`` (bool per node: those that carry contact springs) stay at level 0. A
    triangle is evaluated at the cadence of its fastest node (the smallest level of its
    corners), so every node finds all its forces at its own steps. Returns
    ``(node_level, triangle_level)``, int64.
    """
    tri = np.asarray(triangles, np.int64)
    dt_e = np.asarray(dt_e, dtype=np.float64)
    own = np.zeros(dt_e.size, np.int64)
    if max_level > 0 and dt_e.size:
        own = np.clip(np.floor(np.log2(np.maximum(dt_e / dt, 1.0))), 0,
                      int(max_level)).astype(np.int64)
    node = np.full(n_nodes, int(max(max_level, 0)), np.int64)
    for k in range(3):
        np.minimum.at(node, tri[:, k], own)
    node[np.bincount(tri.ravel(), minlength=n_nodes) == 0] = 0
    if keep is not None:
        node[np.asarray(keep, bool)] = 0
    return node, cadence_levels(tri, node)


def cadence_levels(triangles: np.ndarray, node_level: np.ndarray) -> np.ndarray:
    """Level each triangle is evaluated at: the smallest of its nodes' (int64)."""
    tri = np.asarray(triangles, np.int64)
    if tri.size == 0:
        return np.zeros(tri.shape[0], np.int64)
    return np.asarray(node_level, np.int64)[tri].min(axis=1)


def order_triangles(triangles: np.ndarray, n_nodes: int):
    """Triangle order for the driver: triangles that own their nodes first, then colours.

    Returns
    -------
    order : (m,) int64
        New order of the triangles.
    colour_ptr : (n_colours + 2,) int64
        ``[0, n_owned, ...]``: block 0 holds the owned triangles (no node shared
        with any other triangle; possibly empty), the following blocks are greedy
        colours of the remaining triangles. Every block is race-free for a parallel
        loop.
    """
    tri = np.ascontiguousarray(triangles, dtype=np.int64)
    count = np.bincount(tri.ravel(), minlength=n_nodes)
    owned = np.all(count[tri] == 1, axis=1) if tri.size else np.zeros(0, bool)
    own_idx = np.flatnonzero(owned)
    rest_idx = np.flatnonzero(~owned)
    rest_order, rest_ptr = greedy_colouring(tri[rest_idx], n_nodes)
    order = np.concatenate([own_idx, rest_idx[rest_order]]).astype(np.int64)
    ptr = np.concatenate([[0], own_idx.size + rest_ptr]).astype(np.int64)
    return order, ptr


@numba.njit(cache=True)
def element_stress(x, triangles, grad, material_id, lame_table):
    """Cauchy stress and Biot strain of every triangle (output only).

    Parameters
    ----------
    x : (n, 2) float64, current positions, mm.
    triangles, grad, material_id, lame_table : as in :func:`internal_forces`.

    Returns
    -------
    stress : (m, 4) float64
        Cauchy ``[s_xx, s_yy, s_xy, s_zz]``, MPa; ``sigma = R T U R^T / J`` and the
        plane-strain ``s_zz = lam tr(e) / J``.
    strain : (m, 3) float64
        Biot strain in the rotated frame ``[e_11, e_22, e_12]`` (tensor shear), -.
    rotation : (m,) float64
        Rotation angle of ``R``, rad.

    Notes
    -----
    numpy equivalent per triangle: ``R, U`` from the polar decomposition of ``F``,
    ``T = lam tr(U - I) I + 2 mu (U - I)``, ``sigma = R @ T @ U @ R.T / det(F)``.
    """
    m = triangles.shape[0]
    stress = np.empty((m, 4))
    strain = np.empty((m, 3))
    rot = np.empty(m)
    for e in range(m):
        f11 = 0.0
        f12 = 0.0
        f21 = 0.0
        f22 = 0.0
        for a in range(3):
            n = triangles[e, a]
            f11 += x[n, 0] * grad[e, 2 * a]
            f12 += x[n, 0] * grad[e, 2 * a + 1]
            f21 += x[n, 1] * grad[e, 2 * a]
            f22 += x[n, 1] * grad[e, 2 * a + 1]
        c = f11 + f22
        s = f21 - f12
        r = math.sqrt(c * c + s * s)
        c /= r
        s /= r
        u11 = c * f11 + s * f21
        u22 = -s * f12 + c * f22
        u12 = c * f12 + s * f22
        e11, e22, e12 = u11 - 1.0, u22 - 1.0, u12
        lam = lame_table[material_id[e], 0]
        mu = lame_table[material_id[e], 1]
        tr = e11 + e22
        t11 = lam * tr + 2.0 * mu * e11
        t22 = lam * tr + 2.0 * mu * e22
        t12 = 2.0 * mu * e12
        jac = f11 * f22 - f12 * f21
        # S = T U (symmetric since T and U commute), sigma = R S R^T / J
        s11 = t11 * u11 + t12 * u12
        s22 = t12 * u12 + t22 * u22
        s12 = t11 * u12 + t12 * u22
        a11 = c * s11 - s * s12
        a12 = c * s12 - s * s22
        a21 = s * s11 + c * s12
        a22 = s * s12 + c * s22
        stress[e, 0] = (a11 * c - a12 * s) / jac
        stress[e, 1] = (a21 * s + a22 * c) / jac
        stress[e, 2] = (a11 * s + a12 * c) / jac
        stress[e, 3] = lam * tr / jac
        strain[e, 0] = e11
        strain[e, 1] = e22
        strain[e, 2] = e12
        rot[e] = math.atan2(s, c)
    return stress, strain, rot
