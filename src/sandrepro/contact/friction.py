"""Regularised Coulomb friction of one contact node: elastic stick spring and return map.

Units: mm, N, s; energy mJ.

With ``w_t`` the relative tangential velocity of the node with respect to the other
surface, ``f_t_trial = f_t_old - k_t w_t dt`` (the force on the node opposes the elastic
slip), then ``|f_t| <= mu f_n``. The tangential force history is stored per node as a
2-vector (N) and projected onto the current tangent at every step, so it follows a
rotating surface.

``slip`` arrays (n_nodes, 2) hold that history; they are zeroed whenever the node is out
of contact (:func:`release_stick`). Use one array for the wheel and another for the
segments: a node can touch the wheel and the rail in the same step.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True)
def coulomb_return_map(sx, sy, tx, ty, du, kt, cap):
    """Elastic stick spring with a Coulomb cap, for one node and one step.

    Parameters
    ----------
    sx, sy : float
        Stored tangential force history on the node, N (a 2-vector).
    tx, ty : float
        Current unit tangent.
    du : float
        Relative tangential displacement of the node over the step, mm
        (``w_t dt``, node minus the other surface).
    kt : float
        Stick stiffness, N/mm.
    cap : float
        ``mu f_n``, N.

    Returns
    -------
    ft : float
        Tangential force on the node along ``t``, N:
        ``clip(s . t - k_t du, -cap, cap)``.
    e_stick : float
        Elastic energy in the stick spring, ``ft^2 / (2 k_t)``, mJ.
    d_fric : float
        Energy dissipated in the step, mJ: the trapezoidal work
        ``-(f_old + ft) du / 2`` minus the change of stick energy, plus the part of
        the history that does not lie along the new tangent. Zero while sticking,
        ``cap |du|`` while sliding at a constant cap, never negative.
    """
    f_old = sx * tx + sy * ty
    ft = f_old - kt * du
    if ft > cap:
        ft = cap
    elif ft < -cap:
        ft = -cap
    if kt > 0.0:
        inv2k = 0.5 / kt
        e_stick = ft * ft * inv2k
        lost = (sx * sx + sy * sy - f_old * f_old) * inv2k
        d_fric = -0.5 * (f_old + ft) * du - (ft * ft - f_old * f_old) * inv2k + lost
    else:
        e_stick = 0.0
        d_fric = 0.0
    return ft, e_stick, d_fric


@numba.njit(cache=True)
def release_stick(slip, i, kt):
    """Zero the history of node ``i``, out of contact; return the stick energy it held (mJ).

    ``slip`` (n_nodes, 2) is the force history (N), ``kt`` the node's stick stiffness
    (N/mm); the energy ``|s|^2 / (2 k_t)`` is dissipated.
    """
    e = 0.0
    if kt > 0.0:
        e = 0.5 * (slip[i, 0] * slip[i, 0] + slip[i, 1] * slip[i, 1]) / kt
    slip[i, 0] = 0.0
    slip[i, 1] = 0.0
    return e
