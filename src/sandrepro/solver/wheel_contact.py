"""The rigid wheel and the contact of the deformable bodies, as steps of the integrator (numba).

The integrator (:mod:`sandrepro.solver.integrator`) calls, in each step that has a
wheel: :func:`move_wheel` (the wheel's leapfrog: vertical motion under contact force,
load and preload damping; travel and rotation prescribed), :func:`open_new_surfaces`
(after cohesive deletions: the exposed faces, glue groups and penalties) and
:func:`contact_step` (node-to-segment and wheel contact forces, preload damping of the
nodes, the wheel's work). The wheel state ``ws`` is one float64 array (layout
``W_*``, names :data:`WS_NAMES`); :data:`WheelParams` and :data:`ContactData` are the
wheel's parameters and the contact arrays.

Units: mm, N, MPa, t, s; energy mJ.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from sandrepro import contact as ct
from sandrepro.solver.amplitude import smooth_step
from sandrepro.solver.state import ACC_TIME

# Wheel state ``ws`` (float64 array) layout.
W_X, W_Y, W_VY, W_THETA, W_FX, W_FY, W_MZ, W_S, W_OMEGA, W_VX = range(10)


W_WORK, W_DAMP, W_FRICTION, W_MAXPEN, W_NCONTACT, W_REBUILDS, W_E_PEN, W_E_STICK = range(10, 18)


W_P_DX, W_P_DTH, W_P_DY, W_P_FX0, W_P_MZ0, W_P_L0, W_P_L1, W_P_REBUILD = range(18, 26)


W_PENDING = 26


W_PEN_WHEEL, W_PEN_RAIL, W_PEN_FRAGMENT, W_OVERLAP_RAIL, W_OVERLAP_FRAGMENT = range(27, 32)


W_OFFSET_RAIL, W_OFFSET_FRAGMENT = 32, 33


W_SIZE = 34


WheelParams = namedtuple(
    "WheelParams",
    "radius mass load load_ramp_time preload_time accel_time speed slip_factor damping",
)


@numba.njit(cache=True)
def wheel_kinematics(t, wp):
    """Travel s (mm), speed v_x (mm/s), rotation (rad), angular speed (rad/s) at time t (s)."""
    if t <= wp.preload_time:
        return 0.0, 0.0, 0.0, 0.0
    amp, _, d = smooth_step(t - wp.preload_time, wp.accel_time)
    s = wp.speed * d
    vx = wp.speed * amp
    return s, vx, -wp.slip_factor * s / wp.radius, -wp.slip_factor * vx / wp.radius


@numba.njit(cache=True, inline="always")
def cohesive_midline(x, coh_conn, e):
    """Nodes of cohesive element ``e`` and its midline vector ``(tx, ty)`` (mm).

    ``t = (x_2 + x_3 - x_1 - x_4) / 2``: the mean of its two faces, nodes 1-4 in
    COH2D4 order (face 1-2 on face 4-3).
    """
    i1 = coh_conn[e, 0]
    i2 = coh_conn[e, 1]
    i3 = coh_conn[e, 2]
    i4 = coh_conn[e, 3]
    tx = 0.5 * (x[i2, 0] + x[i3, 0] - x[i1, 0] - x[i4, 0])
    ty = 0.5 * (x[i2, 1] + x[i3, 1] - x[i1, 1] - x[i4, 1])
    return i1, i2, i3, i4, tx, ty


@numba.njit(cache=True)
def refresh_surfaces(x, coh_conn, deleted, cd, k_n=0.0, thickness=1.0):
    """After deletions: activate the exposed faces, regroup glued nodes, update penalties.

    The node copies of a cohesive element deleted now (``deleted`` but still alive
    in ``cd.coh_alive``) take over its compression: at the next contact call each of
    the two passes carries ``k_n w / 2`` times its penetration (``w`` = half the
    element's length times the thickness), so that the two passes together give back
    exactly the compression the element carried at its node pair (``k_n w``).
    ``cd.k_scale`` holds that share of the penalty (``<= 1``) for that one call; the
    contact kernel then carries the same force at the full penalty from a zero
    (:func:`sandrepro.contact.node_to_segment.hand_over_zero`) and sets ``k_scale``
    back to 1. ``k_n <= 0`` takes
    ``cd.coef_seg`` for ``k_n``. The faces of the elements deleted now are marked in
    ``cd.seg_fresh`` for the next contact call (:func:`sandrepro.contact.node_to_segment.
    face_offset`).
    """
    n = cd.k_seg.shape[0]
    # absolute soft stiffness held so far (kt_seg as scratch)
    for i in range(n):
        cd.kt_seg[i] = cd.k_seg[i] * cd.k_scale[i] if cd.k_scale[i] < 1.0 else 0.0
    for e in range(coh_conn.shape[0]):
        if deleted[e] and cd.coh_alive[e]:
            i1, i2, i3, i4, tx, ty = cohesive_midline(x, coh_conn, e)
            w = 0.5 * math.sqrt(tx * tx + ty * ty) * thickness
            for i in (i1, i2, i3, i4):
                kn = k_n if k_n > 0.0 else cd.coef_seg[i]
                cd.kt_seg[i] += 0.5 * kn * w
                cd.k_scale[i] = -1.0
    fresh = False
    for s in range(cd.seg_cohesive.shape[0]):
        e = cd.seg_cohesive[s]
        cd.seg_fresh[s] = e >= 0 and deleted[e] and cd.coh_alive[e]
        fresh = fresh or cd.seg_fresh[s]
    if fresh:
        cd.meta[ct.META_FRESH] = 1
    for e in range(coh_conn.shape[0]):
        cd.coh_alive[e] = not deleted[e]
    ct.update_segment_active(cd.seg_cohesive, cd.coh_alive, cd.seg_active)
    ct.glue_groups(coh_conn, cd.coh_alive, cd.node_group)
    ct.glue_partners(coh_conn, cd.coh_alive, cd.glue)
    ct.tributary_lengths(x, cd.seg_nodes, cd.seg_active, cd.l_trib)
    for i in range(n):
        # wheel contact: a fixed stiffness per node (coef_node, N/mm), so a node copy
        # with no free face yet still resists the wheel and is never found deep inside
        cd.k_node[i] = cd.coef_node[i]
        cd.kt_node[i] = cd.coef_node[i]
        cd.k_seg[i] = cd.coef_seg[i] * cd.l_trib[i]
        if cd.k_scale[i] < 1.0:
            soft = cd.kt_seg[i]
            cd.k_scale[i] = min(1.0, soft / cd.k_seg[i]) if cd.k_seg[i] > 0.0 else 1.0
        cd.kt_seg[i] = cd.k_seg[i]


@numba.njit(cache=True)
def hand_over_compression(x, coh_conn, deleted, coh_alive, dissipated, k_n, thickness):
    """Book the compression energy of elements deleted now as handed over, not dissipated.

    The cohesive kernel adds an element's recoverable energy to its dissipation when
    it deletes it; the compressive part ``k_n <-d_n>^2 w / 2`` at each node pair is
    taken over by the contact penalty of the faces (:func:`refresh_surfaces`), which
    stores it again, so it is taken back out of ``dissipated`` here. Returns the
    energy handed over (mJ).
    """
    total = 0.0
    for e in range(coh_conn.shape[0]):
        if not (deleted[e] and coh_alive[e]):
            continue
        i1, i2, i3, i4, tx, ty = cohesive_midline(x, coh_conn, e)
        length = math.sqrt(tx * tx + ty * ty)
        if length <= 0.0:
            continue
        nx = -ty / length
        ny = tx / length
        dn1 = min((x[i4, 0] - x[i1, 0]) * nx + (x[i4, 1] - x[i1, 1]) * ny, 0.0)
        dn2 = min((x[i3, 0] - x[i2, 0]) * nx + (x[i3, 1] - x[i2, 1]) * ny, 0.0)
        ee = 0.5 * k_n * 0.5 * length * thickness * (dn1 * dn1 + dn2 * dn2)
        ee = min(ee, dissipated[e])
        dissipated[e] -= ee
        total += ee
    return total


@numba.njit(cache=True)
def contact_step(dt, st, acc, ws, wp, cd, mass):
    """Contact forces, preload damping and the wheel's work of the step in progress.

    Returns 0, or ``-n_needed`` when the pair list overflowed (nothing changed:
    grow ``pair_seg`` with :func:`sandrepro.contact.grow_pair_list` and call again).
    """
    wf = np.zeros(3)
    centre = np.array([ws[W_X], ws[W_Y]])
    wvel = np.array([ws[W_VX], ws[W_VY]])
    rebuild = ws[W_P_REBUILD] > 0.0
    # node-to-segment first: on overflow nothing has been added yet
    pen_s, n_s, rebuilt, e_ps, e_ss, d_s = ct.segment_contact_step(
        st.x, st.v, dt, cd, rebuild, st.f, mass)
    if n_s < 0:
        return n_s
    pen_w, n_w, e_pw, e_sw, d_w = ct.wheel_contact_forces(
        st.x, st.v, dt, cd, centre, wp.radius, wvel, ws[W_OMEGA], st.f, wf, mass)
    if acc[ACC_TIME] <= wp.preload_time:
        c = wp.damping
        e = 0.0
        for i in range(st.f.shape[0]):
            fx = c * mass[i] * st.v[i, 0]
            fy = c * mass[i] * st.v[i, 1]
            st.f[i, 0] -= fx
            st.f[i, 1] -= fy
            e += (fx * st.v[i, 0] + fy * st.v[i, 1]) * dt
        ws[W_DAMP] += e
    # trapezoidal work of the agents driving the wheel: -F_x dx - M_z dtheta - N dy
    ws[W_WORK] += (-0.5 * (ws[W_P_FX0] + wf[0]) * ws[W_P_DX]
                   - 0.5 * (ws[W_P_MZ0] + wf[2]) * ws[W_P_DTH]
                   - 0.5 * (ws[W_P_L0] + ws[W_P_L1]) * ws[W_P_DY])
    ws[W_FX] = wf[0]
    ws[W_FY] = wf[1]
    ws[W_MZ] = wf[2]
    ws[W_MAXPEN] = max(ws[W_MAXPEN], pen_w, pen_s)
    ws[W_PEN_WHEEL] = max(ws[W_PEN_WHEEL], pen_w)
    ws[W_PEN_RAIL] = max(ws[W_PEN_RAIL], cd.fmeta[ct.FMETA_PEN_RAIL])
    ws[W_PEN_FRAGMENT] = max(ws[W_PEN_FRAGMENT], cd.fmeta[ct.FMETA_PEN_PARTICLE])
    ws[W_OVERLAP_RAIL] = max(ws[W_OVERLAP_RAIL], cd.fmeta[ct.FMETA_OVERLAP_RAIL])
    ws[W_OVERLAP_FRAGMENT] = max(ws[W_OVERLAP_FRAGMENT], cd.fmeta[ct.FMETA_OVERLAP_PARTICLE])
    ws[W_OFFSET_RAIL] = max(ws[W_OFFSET_RAIL], cd.fmeta[ct.FMETA_OFFSET_RAIL])
    ws[W_OFFSET_FRAGMENT] = max(ws[W_OFFSET_FRAGMENT], cd.fmeta[ct.FMETA_OFFSET_PARTICLE])
    ws[W_NCONTACT] = n_w + n_s
    ws[W_E_PEN] = e_pw + e_ps
    ws[W_E_STICK] = e_sw + e_ss
    ws[W_FRICTION] += d_w + d_s
    if rebuilt:
        ws[W_REBUILDS] += 1.0
    ws[W_PENDING] = 0.0
    return 0


@numba.njit(cache=True)
def move_wheel(dt, t0, t1, ws, wp):
    """The wheel's step from ``t0`` to ``t1`` (s): leapfrog in y, travel and rotation prescribed.

    The vertical motion takes the contact force of the last step, the ramped load and
    (during the preload) the wheel's damping; what the agents driving the wheel do in
    this step is kept in the ``W_P_*`` slots for :func:`contact_step`.
    """
    lam0, _, _ = smooth_step(t0, wp.load_ramp_time)
    lam1, _, _ = smooth_step(t1, wp.load_ramp_time)
    # wheel y: leapfrog under contact force, load and (preload) damping
    fy = ws[W_FY] - lam0 * wp.load
    if t0 < wp.preload_time:
        vy = ws[W_VY]
        fy -= wp.damping * wp.mass * vy
        ws[W_DAMP] += wp.damping * wp.mass * vy * vy * dt
    ws[W_VY] += dt * fy / wp.mass
    dy = dt * ws[W_VY]
    s1, vx1, th1, om1 = wheel_kinematics(t1, wp)
    ws[W_P_DX] = s1 - ws[W_S]
    ws[W_P_DTH] = th1 - ws[W_THETA]
    ws[W_P_DY] = dy
    ws[W_P_FX0] = ws[W_FX]
    ws[W_P_MZ0] = ws[W_MZ]
    ws[W_P_L0] = lam0 * wp.load
    ws[W_P_L1] = lam1 * wp.load
    ws[W_X] += s1 - ws[W_S]
    ws[W_Y] += dy
    ws[W_S] = s1
    ws[W_THETA] = th1
    ws[W_OMEGA] = om1
    ws[W_VX] = vx1


@numba.njit(cache=True)
def open_new_surfaces(coh, st, ws, cd, deleted_now):
    """After the cohesive forces of a step: faces of the elements deleted now (if any).

    Their compression is handed over to the contact (:func:`hand_over_compression`),
    the surfaces refreshed (:func:`refresh_surfaces`) and the pair list marked for a
    rebuild; the step is marked pending until :func:`contact_step` ends it.
    """
    ws[W_P_REBUILD] = 0.0
    if deleted_now:
        k_n = coh.params[0, 0]
        thick = coh.params[0, 7]
        hand_over_compression(st.x, coh.conn, st.deleted, cd.coh_alive, st.dissipated, k_n, thick)
        refresh_surfaces(st.x, coh.conn, st.deleted, cd, k_n, thick)
        ws[W_P_REBUILD] = 1.0
    ws[W_PENDING] = 1.0


#: Names of the wheel-state slots (failure messages).
WS_NAMES = (
    "x", "y", "v_y", "rotation", "F_x", "F_y", "M_z", "travel", "angular speed", "v_x",
    "work", "damping energy", "friction energy", "max penetration", "contacts", "rebuilds",
    "penalty energy", "stick energy", "pending dx", "pending drotation", "pending dy",
    "pending F_x", "pending M_z", "pending load 0", "pending load 1", "pending rebuild",
    "pending", "max penetration wheel", "max penetration rail", "max penetration fragment",
    "max overlap rail", "max overlap fragment", "max contact offset rail",
    "max contact offset fragment",
)
assert len(WS_NAMES) == W_SIZE
