"""Narrow phase of the node-to-segment contact: penalty forces with Coulomb friction.

Two-pass node-to-segment penalty between deformable surfaces (particle-rail,
particle-particle, fragment-fragment) over the candidate pairs of the broad phase
(:mod:`sandrepro.contact.broad_phase`). :func:`segment_contact_step` does
check-rebuild-forces in one call, once per explicit time step; the kernels *add* nodal
forces to a preallocated ``force`` array (no allocation, no Python objects).

Units: mm, N, MPa, t, s; energy mJ. Plane strain, out-of-plane thickness 1 mm: every force
is per mm of thickness, a penalty stiffness in N/mm is force per mm of penetration of one
node.

Sign conventions
----------------
* Gap ``g``: signed distance, positive when separated, negative when penetrating.
  Penetration is ``-g``.
* Segment ``a -> b``: unit tangent ``e = (x_b - x_a) / L``, outward normal
  ``n = (e_y, -e_x)`` (the solid lies on the left of ``a -> b``).
* Forces in ``force`` are forces *on the nodes*.
* Friction: :mod:`sandrepro.contact.friction`, with the relative velocity of the node
  with respect to the segment.

Which pairs count
-----------------
Besides the exclusions of the broad phase (class switch, inactive faces, own triangle and
direct glue partners), a candidate counts when ``-capture <= g < 0``, its projection is
within ``ext_tol`` of the extent, the two surfaces face each other (``m_i . n_s <= 0`` with
``m_i`` the slave normal, :func:`~sandrepro.contact.broad_phase.slave_normals`) and the
node is farther from the owner triangle's opposite vertex ``c`` than its depth ``|g|``.
Rail segments rank first among a slave's candidates (a fragment node wedged between
another fragment and the rail holds on to the rail, the contact whose loss lets it sink
through), then the nearest (smallest point-to-segment distance) is taken
(:func:`nearest_master`). The faces of a deleted cohesive element therefore contact at
once, even while their vertices are still glued round the vertex fans.

With ``cd.masters`` 2 (the default) a second master is chosen the same way among the
candidates that share no node, up to glue (``node_group``), with the first: a node squeezed
between two bodies (a fragment and the rail, two fragments) is held by both, instead of
drifting unresisted into the second and taking its spring at that depth when it changes
master (the energy jump that made the stiff-penalty runs gain energy, docs/contact.md).
Each pair keeps its state in its master slot (row ``i`` or ``n + i`` of the pair-state
arrays); a pair that becomes the first master moves to the first slot with its state, and a
new first master on another surface moves the old pair to a free second slot.

* Rail segments skip the facing test: the rail is a half-space, and a fragment corner
  standing on it (its node normal pointing sideways) must not sink in unresisted.
* The facing test rejects a node that lies behind the line of a face turned away from it
  (a rail node under the corner of a fragment, behind the fragment's steep side face but
  really under its bottom face).
* The opposite-vertex test rejects the copy of a vertex left by a separated neighbour,
  which sits at the apex ``c`` of a thin triangle and would otherwise read as the
  triangle's height deep behind its base.
* ``capture`` is the deepest penetration taken as contact (deeper ones are ignored, which
  keeps a node from grabbing the far face of a thin fragment), measured from the pair's
  force-free zero for the segment the node pressed at the last call (``last_seg``).
* The segment pressed at the last call ranks first within its class and skips the
  facing test: a pressed pair keeps its master while the node stays in its extent.
* Past an end of a fragment face a node counts only inside the face's triangle edge at
  that end (:func:`corner_side`): outside a convex corner it is outside the body.
* A node without a free face (``k_seg`` 0: a copy of a particle node inside the body or
  behind a neighbour's face) takes rail segments only.
* Force-free offsets only where a face first appears: the nodes of a cohesive element
  deleted under compression hand its compression over (the element's share ``k_scale``
  of the penalty, :func:`sandrepro.solver.wheel_contact.refresh_surfaces`, gives the
  force at the first call; the pair then carries that force at its full penalty from the
  zero :func:`hand_over_zero`, and ``k_scale`` is 1 again); any other node that the first
  call after the deletion finds inside one of the new faces (``seg_fresh``, the closure of
  the compressed cohesive layers, up to ``t / k_n``) takes that penetration as its pair's
  zero (``pen_off``), which shrinks as the node moves out (``min(offset, pen)``, applied
  where the force is zero, does no work) and ends when the pair does. The same for a pair
  whose penetration grows by more than ``pickup_depth`` in one call (on a rail pair:
  beyond the node's approach in that call; a numerical device, config
  ``simulation.contact_pickup_depth``; inf turns it off).

The force of a pair
-------------------
With ``xi`` the projection clamped to [0, 1], ``N_a = 1 - xi``, ``N_b = xi`` and
``p = N_a x_a + N_b x_b``: the node gets ``f = k |g| n + f_t e``; the segment nodes get
``-N_a f - c n`` and ``-N_b f + c n`` with ``c = ((x_i - p) x f) / L``, the couple that
makes the moments balance exactly (it vanishes for a frictionless contact inside the
extent). The friction uses the velocity relative to ``N_a v_a + N_b v_b``.
"""

from __future__ import annotations

import math

import numba

from sandrepro.contact.broad_phase import (
    FMETA_OFFSET_PARTICLE,
    FMETA_OFFSET_RAIL,
    FMETA_OFFSET_WORK,
    FMETA_OVERLAP_PARTICLE,
    FMETA_OVERLAP_RAIL,
    FMETA_PEN_PARTICLE,
    FMETA_PEN_RAIL,
    FMETA_RELEASED,
    META_FRESH,
    META_N_ACTIVE_SEG,
    META_N_BUILDS,
    META_N_BUSY,
    META_N_SLAVES,
    build_pairs,
    needs_rebuild,
    segment_geometry,
    slave_normals,
)
from sandrepro.contact.friction import coulomb_return_map, release_stick
from sandrepro.contact.surfaces import CLASS_RAIL


# ------------------------------------------------------------------ candidate choice
@numba.njit(cache=True, inline="always")
def nearest_master(pair_ptr, pair_seg, seg_class, seg_geom, k, px, py, mx, my, capi2, tol2,
                   faces, kept, kept_capi2, seg_nodes, node_group, other_a, other_b, seg_side,
                   seg_active):
    """The segment slave ``k`` (at ``(px, py)``, normal ``(mx, my)``) contacts, or -1.

    A second master is searched with ``other_a``, ``other_b`` the glue groups
    (``node_group``: a vertex's node copies joined by intact cohesive elements) of the
    first master's nodes (-1, -1 for the first): a candidate with a node in either group is
    skipped (the first master itself, or the next face of the same surface, whose end is
    another copy of the same vertex on an intact particle), so the second is a face of
    another body, or across a crack of the same one, that the node also presses.

    Rail segments rank first; within a class the segment the slave pressed at the last
    call (``kept``, -1: none) comes before the others, then the nearest accepted candidate
    wins; a slave without a free face (``faces`` False) takes rail segments only. The kept
    segment also skips the facing test, and its capture depth is measured from its
    force-free zero (``kept_capi2``: the squared capture plus offset, mm^2): a pair carrying
    an offset of 0.046 mm was dropped at 400 N when its penetration reached the capture
    depth, 0.004 mm past its zero. The kept segment is tested even when the pair list
    (``pair_seg[pair_ptr[k]:pair_ptr[k + 1]]``) does not hold it. So a loaded pair does not
    vanish because the slave's corner normal turned past the perpendicular of its master
    (on the 0.71 mm particle a corner at 218 N lost its pair that way, was thrown and went
    through the rail), and a node at the corner of two faces does not switch between them
    at every step (two fragment corners pressed together did, the force turning by the
    corner's angle at each switch: a period-two oscillation at 300 m/s). Returns the
    segment and its squared length ``|t|^2`` (mm^2). One branch: a candidate the node is
    outside of or deeper behind than the capture is skipped before the other tests (most
    candidates are; 0.83 of the time of the node-to-segment forces on the crushed 2.00 mm
    particle, the same choice); the rest of the selection runs without data-dependent
    branches (but for the triangle-side test :func:`owner_sides`, which ``seg_side`` (the
    segments on the face triangle's other edges, -1 unless contact rule 6 is on) and
    ``seg_active`` feed): ``cross = g L``, ``dot`` along ``L``, distances ``num / l2`` compared by
    cross-multiplication. (The hot helpers take arrays, not the contact tuple:
    numba counts a reference for every array of a tuple passed to a function.)
    """
    best = -1
    best_num = 1.0
    best_l2 = 0.0
    best_rank = -1.0
    end = pair_ptr[k + 1]
    for q in range(pair_ptr[k], end + 1):
        # the kept segment once more after the listed ones: a pair held past the capture
        # depth (to its zero plus the capture) may be farther than the pair radius of
        # the pair list, and a rebuild would leave it out
        s = pair_seg[q] if q < end else kept
        if s < 0:
            break
        dx = px - seg_geom[s, 0]
        dy = py - seg_geom[s, 1]
        tx = seg_geom[s, 2]
        ty = seg_geom[s, 3]
        l2 = seg_geom[s, 4]
        cross = dx * ty - dy * tx
        if not ((cross < 0.0) & (cross * cross <= (kept_capi2 if s == kept else capi2) * l2)):
            continue  # outside the body or deeper than the capture: the cheap tests first
        rank = (1.0 if seg_class[s] == CLASS_RAIL else 0.0) + (0.5 if s == kept else 0.0)
        vx = px - seg_geom[s, 5]
        vy = py - seg_geom[s, 6]
        dot = dx * tx + dy * ty
        over = min(dot, 0.0) + max(dot - l2, 0.0)
        num = cross * cross + over * over
        # a fragment face: on the body's side of its triangle's other edge at an end the
        # node is past, and not across another edge that is a free face (:func:`owner_sides`)
        allowed = owner_sides(seg_geom, seg_side, seg_active, s, px, py, dot, l2, over, cross)
        apart = not shares_group(node_group[seg_nodes[s, 0]], node_group[seg_nodes[s, 1]],
                                 other_a, other_b)
        ok = (
            apart
            & (over * over <= tol2 * l2)
            & ((seg_class[s] == CLASS_RAIL) | allowed)
            & ((vx * vx + vy * vy) * l2 > cross * cross)
            & ((mx * ty - my * tx <= 0.0) | (seg_class[s] == CLASS_RAIL) | (s == kept))
            & (faces | (seg_class[s] == CLASS_RAIL))
            & ((rank > best_rank) | ((rank == best_rank) & (num * best_l2 < best_num * l2)))
        )
        best = s if ok else best
        best_num = num if ok else best_num
        best_l2 = l2 if ok else best_l2
        best_rank = rank if ok else best_rank
    return best, best_l2


@numba.njit(cache=True, inline="always")
def shares_group(ga, gb, ha, hb):
    """Whether the glue groups ``ga, gb`` of one segment's nodes meet ``ha, hb`` of another's
    (-1 meets nothing)."""
    return ga == ha or ga == hb or gb == ha or gb == hb


@numba.njit(cache=True, inline="always")
def same_surface(seg_nodes, node_group, s, t):
    """Whether segments ``s`` and ``t`` share a node, up to glue (``node_group``): the same
    face, or two faces of one surface meeting at a vertex."""
    return shares_group(node_group[seg_nodes[s, 0]], node_group[seg_nodes[s, 1]],
                        node_group[seg_nodes[t, 0]], node_group[seg_nodes[t, 1]])


@numba.njit(cache=True, inline="always")
def end_edge(seg_geom, s, past_b):
    """The owner triangle's other edge at an end of segment ``s = a -> b``: its start and
    direction ``(o_x, o_y, u_x, u_y)`` (mm), ``b -> c`` at ``b`` (``past_b``), else ``c -> a``
    (the triangle ``(a, b, c)`` has its solid on the left of each edge)."""
    ax = seg_geom[s, 0]
    ay = seg_geom[s, 1]
    cx = seg_geom[s, 5]
    cy = seg_geom[s, 6]
    if past_b:
        ox = ax + seg_geom[s, 2]
        oy = ay + seg_geom[s, 3]
        return ox, oy, cx - ox, cy - oy
    return cx, cy, ax - cx, ay - cy


@numba.njit(cache=True, inline="always")
def corner_side(seg_geom, s, px, py, past_b):
    """Which side of the owner triangle's edge at an end of segment ``s = a -> b``
    (:func:`end_edge`) the point ``(px, py)`` lies on: > 0 inside (mm^2, twice a signed
    area). A segment without a triangle (``c`` at 1e150) reads as inside.
    """
    if seg_geom[s, 5] > 1e149:
        return 1.0
    ox, oy, ux, uy = end_edge(seg_geom, s, past_b)
    return ux * (py - oy) - uy * (px - ox)


@numba.njit(cache=True, inline="always")
def beside_free_side(seg_geom, s, px, py, at_b, pen):
    """Whether a node at ``(px, py)``, ``pen`` (mm) behind the line of fragment face
    ``s = a -> b`` and across its owner triangle's other edge at ``b`` (``at_b``) or ``a``,
    lies beside that edge rather than at the shared corner: its distance from the corner
    along the edge is more than ``pen``. A node pressed straight into the face at its
    corner (the copy of the vertex across a crack, ``pen`` behind it) is ``pen sin(angle)``
    along the edge, never more than ``pen``; a node in a crack beside the middle of the
    edge is farther along it than it is deep.
    """
    if at_b:
        vx = seg_geom[s, 0] + seg_geom[s, 2]
        vy = seg_geom[s, 1] + seg_geom[s, 3]
    else:
        vx = seg_geom[s, 0]
        vy = seg_geom[s, 1]
    wx = seg_geom[s, 5] - vx
    wy = seg_geom[s, 6] - vy
    w = math.sqrt(wx * wx + wy * wy)
    return w > 0.0 and (px - vx) * wx + (py - vy) * wy > pen * w


@numba.njit(cache=True, inline="always")
def owner_sides(seg_geom, seg_side, seg_active, s, px, py, dot, l2, over, cross):
    """What the owner triangle ``(a, b, c)`` of fragment face ``s = a -> b`` tells of a node
    at ``(px, py)`` behind the face's line (``cross = -depth L``, mm^2): whether the node
    may press it.

    It may when it is on the inner side (:func:`corner_side`) of the triangle's other
    edge at an end it is past (``dot`` along the face, mm^2, beyond ``l2`` or below 0 by
    more than round-off, ``over``: a node outside a convex corner, behind the face's
    extended line only, is outside the body), and not across another edge that is a free
    face itself (``seg_side``, active in ``seg_active``) beside it
    (:func:`beside_free_side`): such a node is outside the triangle's body, however far
    behind the line of ``s`` it is (a node in a crack beside the triangle's edge
    ``c -> a`` read as 0.05 mm deep behind ``a -> b`` where the triangle's angle at ``a``
    is acute, and was thrown out with the whole penalty force).
    """
    past = over * over > 1e-18 * l2
    allowed = True
    for side in range(2):  # 0: the edge b -> c at b; 1: the edge c -> a at a
        at_b = side == 0
        t = seg_side[s, side]
        past_here = past and (dot > l2) == at_b
        # the edge's side is computed only where it matters (past that end, or a free edge)
        if (past_here or (t >= 0 and seg_active[t])) and corner_side(
                seg_geom, s, px, py, at_b) < 0.0:
            if past_here or beside_free_side(seg_geom, s, px, py, at_b,
                                             -cross / math.sqrt(l2)):
                allowed = False
    return allowed


@numba.njit(cache=True, inline="always")
def release_pair(slip, kt_used, last_pen, last_seg, pen_off, e_pen_last, r, d_fric):
    """The pair of row ``r`` (node and master slot, :data:`~sandrepro.contact.setup.ContactData`)
    is out of contact: release its stick, reset its state.

    Returns ``d_fric`` and the penalty energy released (mJ). The stick energy the pair held
    and its penalty energy at the last call (``e_pen_last``: a pair lost while still
    pressed, past the capture depth or out of a face's extent, takes it with it; the caller
    sets it to 0 for a node that moved out of its spring, :func:`left_the_face`) are added
    to ``d_fric``; ``last_pen`` and ``last_seg`` go back to -1 (out of contact) and
    ``pen_off`` to 0. (The node's hand-over softening ``k_scale`` is the caller's.)
    """
    released = e_pen_last[r]
    e_pen_last[r] = 0.0
    d_fric += released
    if slip[r, 0] != 0.0 or slip[r, 1] != 0.0:
        d_fric += release_stick(slip, r, kt_used[r])
    kt_used[r] = 0.0
    last_pen[r] = -1.0
    last_seg[r] = -1
    pen_off[r] = 0.0
    return d_fric, released


@numba.njit(cache=True, inline="always")
def swap_pair_rows(slip, kt_used, last_pen, last_seg, pen_off, e_pen_last, r, q):
    """Swap the pair states of rows ``r`` and ``q`` (a pair moves to the other master slot
    with its state: offset, stick history, last penetration and energy)."""
    for arr in (kt_used, last_pen, pen_off, e_pen_last):
        arr[r], arr[q] = arr[q], arr[r]
    last_seg[r], last_seg[q] = last_seg[q], last_seg[r]
    for c in range(2):
        slip[r, c], slip[q, c] = slip[q, c], slip[r, c]


@numba.njit(cache=True, inline="always")
def left_the_face(seg_geom, seg_active, s, px, py, off):
    """Whether the node at ``(px, py)`` (mm) is out of the spring of its last master ``s``.

    True when ``s`` is active and the node's depth behind its line, ``-g`` (mm), is at most
    the pair's force-free zero ``off`` (mm): the spring unloaded to zero force while the node
    moved out, so its penalty energy went back into motion through the force's work and
    nothing is released, whatever test dropped the pair. A node still behind that zero (a
    pair lost past the capture depth, or out of the face's extent or to the opposite-vertex
    test while pressed) or on a face that no longer exists leaves with its pair's energy
    (:func:`release_pair`).
    """
    if not seg_active[s] or seg_geom[s, 4] <= 0.0:
        return False
    depth, _ = pair_frame(seg_geom, s, seg_geom[s, 4], px, py)
    return depth <= off


@numba.njit(cache=True, inline="always")
def face_offset(pen_off, i, pen, last, approach, fresh_face, handed_over, pickup_depth):
    """Force-free offset (mm) of slave ``i`` at penetration ``pen`` (last call ``last``).

    The penetration gained since the last call (all of it for a node out of contact) is
    added to the offset on the first call after faces appeared, for a pair on a new face
    (``fresh_face``) unless the node hands a deleted element's compression over itself
    (``handed_over``). On any other call, the part of the gain that the motion of the
    step does not explain (``approach``: the node's approach to the face in the step,
    mm, :func:`approach_depth`; the caller passes 0 for fragment faces) is added when it
    exceeds ``pickup_depth`` (mm; inf:
    never): a pair picked up that deep (a node sliding into a face's extent far behind
    its line) would be thrown out with the whole penalty force at once, while a node that
    moves into a face, however fast, meets its full penalty (an offset there let a node
    at 1 km/s pass through the rail: each step's gain of 0.005 mm became offset).
    Otherwise the offset carried is kept. Never more than ``pen``.
    """
    off = pen_off[i] if last >= 0.0 else 0.0
    jump = pen - max(last, 0.0)
    if fresh_face and not handed_over:
        off += max(jump, 0.0)
    elif jump - approach > pickup_depth:
        off += jump - approach
    return min(max(off, 0.0), pen)


@numba.njit(cache=True, inline="always")
def hand_over_zero(kn_soft, kn_full, pen, off):
    """Zero (mm) of a handed-over pair at its full penalty, and the energy it gives up (mJ).

    A node of a cohesive element deleted under compression takes over the element's
    compression at its node pair: the force ``f = kn_soft (pen - off)`` (N; ``kn_soft`` is
    the element's share, :func:`sandrepro.solver.wheel_contact.refresh_surfaces`). Its pair
    carries that force at the full penalty ``kn_full`` (N/mm) from the zero
    ``pen - f / kn_full``: the force is continuous, and any further compression meets the
    full penalty (a pair kept at the element's stiffness, 1/20 of the penalty, sank
    0.016 mm into a fragment under 26 N). The penalty energy falls from ``f (pen - off) / 2``
    to ``f^2 / (2 kn_full)``; the difference is returned, booked as dissipated by the
    caller.
    """
    depth = max(pen - off, 0.0)
    f = kn_soft * depth
    return pen - f / kn_full, 0.5 * f * (depth - f / kn_full)


@numba.njit(cache=True, inline="always")
def approach_depth(v, dt, i, a, b, xi, nx, ny):
    """How far slave ``i`` moved into the line of segment ``a -> b`` in the step, mm.

    ``-(w . n) dt``, at least 0, with ``w`` the velocity of the node relative to the
    point ``xi`` of the segment (mid-step velocities: the positions moved by ``v dt``)
    and ``n`` the outward normal.
    """
    wx = v[i, 0] - (1.0 - xi) * v[a, 0] - xi * v[b, 0]
    wy = v[i, 1] - (1.0 - xi) * v[a, 1] - xi * v[b, 1]
    return max(-(wx * nx + wy * ny) * dt, 0.0)


@numba.njit(cache=True, inline="always")
def pair_frame(seg_geom, s, l2, px, py):
    """Frame of the node ``(px, py)`` on segment ``s`` (squared length ``l2``, mm^2).

    Returns the penetration ``-g`` (mm) and the frame ``(1 / L, e_x, e_y, d_x, d_y, xi,
    t_x, t_y)``: the inverse length (1/mm), the unit tangent, ``d = p - x_a`` (mm), the
    projection ``xi`` clamped to [0, 1] and ``t = x_b - x_a`` (mm).
    """
    seg_len = math.sqrt(l2)
    inv_l = 1.0 / seg_len
    ex = seg_geom[s, 2] * inv_l
    ey = seg_geom[s, 3] * inv_l
    nx = ey
    ny = -ex
    dx = px - seg_geom[s, 0]
    dy = py - seg_geom[s, 1]
    pen = -(dx * nx + dy * ny)
    xi = (dx * ex + dy * ey) * inv_l
    if xi < 0.0:
        xi = 0.0
    elif xi > 1.0:
        xi = 1.0
    return pen, (inv_l, ex, ey, dx, dy, xi, seg_geom[s, 2], seg_geom[s, 3])


@numba.njit(cache=True, inline="always")
def pair_stiffness(k_class, node_class, seg_class, k_scale, k_seg, kt_seg, k_master, k_node, i,
                   s, a, b):
    """Normal penalty and stick stiffness (N/mm) of slave ``i`` on segment ``s`` = ``a -> b``.

    The slave's penalty times the class-pair factor ``k_class``; on a face of another body
    class (the rail) at least its wheel penalty ``k_node[i]``, free face or not; at most the
    penalty of either master node, ``k_master[a]`` and ``k_master[b]`` (LS-DYNA's rule, the
    smaller of slave and master: a stiff rail node pressing a light fragment face must not
    outrun the increment on the fragment's side); between faces of one body class, times
    ``k_scale[i]`` (below 1 only at the first call of a hand-over, :func:`hand_over_zero`).
    The stick stiffness takes the same factors.
    """
    scale = k_class[node_class[i], seg_class[s]]
    if node_class[i] == seg_class[s]:
        scale *= k_scale[i]
    kn = k_seg[i] * scale
    kt = kt_seg[i] * scale
    if node_class[i] != seg_class[s] and k_node[i] > kn:
        kn = k_node[i]
        kt = k_node[i]
    cap = min(k_master[a], k_master[b])
    if kn > cap:
        kt *= cap / kn
        kn = cap
    return kn, kt


@numba.njit(cache=True, inline="always")
def pair_damping(v, mass, i, a, b, na, nb, ex, ey, nx, ny, kn_i, fn, damping_ratio):
    """Relative velocity of slave ``i`` to ``N_a v_a + N_b v_b`` and the contact damping.

    Returns its tangential and normal parts ``w_t, w_n`` (mm/s) and the damping force
    ``f_d`` (N), critical for the pair: the mass the relative normal velocity sees,
    ``1 / m = 1 / m_i + N_a^2 / m_a + N_b^2 / m_b`` (a heavy rail node pressing a light
    fragment corner: with ``m_i`` alone the damper outran the increment); ``f_d >= -f_n``.
    """
    wx = v[i, 0] - na * v[a, 0] - nb * v[b, 0]
    wy = v[i, 1] - na * v[a, 1] - nb * v[b, 1]
    wt = wx * ex + wy * ey
    wn = wx * nx + wy * ny
    inv_m = 1.0 / mass[i] + na * na / mass[a] + nb * nb / mass[b]
    fd = -2.0 * damping_ratio * math.sqrt(kn_i / inv_m) * wn
    fd = max(fd, -fn)
    return wt, wn, fd


@numba.njit(cache=True, inline="always")
def carry_stick_history(sx, sy, k_old, kt_i, d_fric):
    """The stick history ``(sx, sy)`` (N) carried from stick stiffness ``k_old`` to ``kt_i``.

    ``k_old`` is ``kt_used``, the stick stiffness the node had at its last contact (N/mm):
    the stick energy released when the node leaves is ``|f_t|^2 / (2 kt_used)``. The
    history must not gain energy when the stiffness changes (another master class, the
    hand-over softening): onto a softer spring the force is scaled by
    ``sqrt(k_new / k_old)`` (same stick energy); onto a stiffer one it is kept and the
    energy the stiffer spring no longer holds is added to ``d_fric`` (mJ). With the history
    kept as it was, a switch from the rail (20 x) to a freshly deleted face (k_scale down
    to a few %) booked |f_t|^2 / (2 k_new), up to hundreds of times the stored energy, as
    friction dissipation (a 2 mm crushing run: 2,800 mJ within 1 mm of travel, balance
    error 0.02 -> 0.19). Returns ``sx, sy, d_fric``.
    """
    if k_old > 0.0 and kt_i > 0.0 and kt_i != k_old and (sx != 0.0 or sy != 0.0):
        if kt_i < k_old:
            r = math.sqrt(kt_i / k_old)
            sx *= r
            sy *= r
        else:
            d_fric += 0.5 * (sx * sx + sy * sy) * (1.0 / k_old - 1.0 / kt_i)
    return sx, sy, d_fric


@numba.njit(cache=True, inline="always")
def add_pair_force(force, i, a, b, fx, fy, na, nb, couple, nx, ny):
    """Add ``f`` on slave ``i`` and ``-N_a f - c n``, ``-N_b f + c n`` on ``a``, ``b`` (N)."""
    force[i, 0] += fx
    force[i, 1] += fy
    force[a, 0] += -na * fx - couple * nx
    force[a, 1] += -na * fy - couple * ny
    force[b, 0] += -nb * fx + couple * nx
    force[b, 1] += -nb * fy + couple * ny


@numba.njit(cache=True, inline="always")
def slave_contact_force(v, dt, mass, force, slip, kt_used, i, r, a, b, frame, fn, kn_i, kt_i,
                        mu_i, damping_ratio, d_fric):
    """Normal, damping and friction force of slave ``i`` on segment ``a -> b``, added to ``force``.

    ``frame`` from :func:`pair_frame`, ``fn`` the penalty force (N), ``kn_i``, ``kt_i`` the
    pair's stiffnesses (N/mm), ``mu_i`` its friction coefficient. Updates the pair's stick
    history ``slip[r]`` and ``kt_used[r]`` (``r`` its pair-state row). Returns the stick
    energy (mJ) and ``d_fric`` (mJ) with the damping and friction dissipation of the pair
    added and the work of the moment couple
    ``c n (v_b - v_a) dt`` taken off.
    """
    inv_l, ex, ey, dx, dy, xi, tx, ty = frame
    nx = ey
    ny = -ex
    na = 1.0 - xi
    nb = xi
    wt, wn, fd = pair_damping(v, mass, i, a, b, na, nb, ex, ey, nx, ny, kn_i, fn, damping_ratio)
    d_fric -= fd * wn * dt
    sx, sy, d_fric = carry_stick_history(slip[r, 0], slip[r, 1], kt_used[r], kt_i, d_fric)
    ft, es, df = coulomb_return_map(sx, sy, ex, ey, wt * dt, kt_i, mu_i * fn)
    kt_used[r] = kt_i
    slip[r, 0] = ft * ex
    slip[r, 1] = ft * ey
    fx = (fn + fd) * nx + ft * ex
    fy = (fn + fd) * ny + ft * ey
    # Lever of the node about the interpolated point p = a + xi t.
    lx = dx - xi * tx
    ly = dy - xi * ty
    couple = (lx * fy - ly * fx) * inv_l
    add_pair_force(force, i, a, b, fx, fy, na, nb, couple, nx, ny)
    # the couple's forces -c n on a and c n on b do work at the segment's rotation rate,
    # which no energy holds: it is taken off the contact dissipation
    d_fric -= couple * ((v[b, 0] - v[a, 0]) * nx + (v[b, 1] - v[a, 1]) * ny) * dt
    return es, d_fric + df


@numba.njit(cache=True, inline="always")
def overlap_depth(seg_geom, seg_excl, seg_class, s, px, py, pen):
    """How far the node ``(px, py)`` at penetration ``pen`` is inside segment ``s``'s body, mm.

    Inside the owner triangle of a fragment face: the least inward distance to its three
    edges (the solid on the left as for ``a -> b``), zero outside; the penetration for a
    rail face (a half-space) or a face without a triangle. The penetration is the distance
    behind the face's line: a node in the notch between two fragments, behind a face's line
    but past its end (``ext_tol``), has a penetration and no overlap.
    """
    ov = pen
    if seg_class[s] != CLASS_RAIL and seg_excl[s, 2] >= 0:
        for past_b in (True, False):  # the edges b -> c and c -> a (:func:`end_edge`)
            ox, oy, ux, uy = end_edge(seg_geom, s, past_b)
            u2 = ux * ux + uy * uy
            if u2 > 0.0:  # a collapsed edge tells nothing
                ov = min(ov, (ux * (py - oy) - uy * (px - ox)) / math.sqrt(u2))
    return max(ov, 0.0)


@numba.njit(cache=True, inline="always")
def deepest_update(deepest, same_class, pen, ov, off):
    """``deepest = (pen_cross, pen_same, ov_cross, ov_same, off_cross, off_same)`` (mm) with
    one more pair: its penetration, its overlap beyond the pair's force-free zero
    (``max(ov - off, 0)``) and that zero ``off``."""
    pen_cross, pen_same, ov_cross, ov_same, off_cross, off_same = deepest
    beyond = max(ov - off, 0.0)
    if same_class:
        pen_same = max(pen_same, pen)
        ov_same = max(ov_same, beyond)
        off_same = max(off_same, off)
    else:
        pen_cross = max(pen_cross, pen)
        ov_cross = max(ov_cross, beyond)
        off_cross = max(off_cross, off)
    return pen_cross, pen_same, ov_cross, ov_same, off_cross, off_same


# ------------------------------------------------------------------ kernels
@numba.njit(cache=True)
def segment_contact_forces(x, v, dt, cd, force, mass):
    """Node-to-segment penalty forces with Coulomb friction over the stored pairs.

    Parameters
    ----------
    x, v : (n_nodes, 2) float64
        Positions (mm) and velocities (mm/s).
    dt : float
        Time increment, s.
    cd : :class:`~sandrepro.contact.setup.ContactData`
        The pairs of the last build (:func:`build_pairs`); ``seg_geom`` and ``node_normal``
        are refreshed here. Penalty ``k_seg``, stick stiffness ``kt_seg`` (N/mm) times
        ``k_class[node_class, seg_class]`` and, within one class, ``k_scale``
        and at most ``k_master`` of the master nodes (:func:`pair_stiffness`); friction
        ``mu_matrix``; up to ``masters`` pairs per slave. Updates, per pair-state row (node
        and master slot), ``slip_seg`` (N), ``last_pen`` (mm, -1 out of contact),
        ``last_seg`` (the master chosen, -1 none), ``pen_off`` (:func:`face_offset`),
        ``e_pen_last`` (mJ; a pair lost while pressed
        adds it to ``fmeta[FMETA_RELEASED]`` and to the dissipation; a pair that keeps its
        segment and takes part of its penetration gain as offset adds the work of its
        normal force over that part, trapezoidal, to ``fmeta[FMETA_OFFSET_WORK]`` and to the
        dissipation), ``kt_used``
        (:func:`carry_stick_history`)
        and the deepest penetration, overlap beyond the pair's force-free zero
        (:func:`overlap_depth` less ``pen_off``) and zero of the call, across classes and
        within one, in ``fmeta[FMETA_PEN_RAIL:FMETA_OVERLAP_PARTICLE + 1]`` and
        ``fmeta[FMETA_OFFSET_RAIL:FMETA_OFFSET_PARTICLE + 1]`` (mm).
    force : (n_nodes, 2) float64
        Nodal forces, N; contact forces are *added*.
    mass : (n_nodes,) float64
        Nodal masses, t, for the contact damping ``cd.contact_damping`` (:func:`pair_damping`).

    Returns
    -------
    max_penetration : float
        Largest ``-g`` over the active contacts, mm (0 if none).
    n_active : int
        Number of pairs in contact (a node with two masters counts twice).
    e_penalty, e_stick, d_friction : float
        Penalty and stick energies (state functions) and the dissipation by friction and
        contact damping in this call, mJ.

    The candidates and the force of a pair: module docstring.
    """
    n_list = cd.meta[META_N_ACTIVE_SEG]
    n_slaves = cd.meta[META_N_SLAVES]
    # the arrays as locals: numba counts a reference for each array taken from the tuple
    seg_nodes, seg_geom, seg_class, seg_excl = cd.seg_nodes, cd.seg_geom, cd.seg_class, cd.seg_excl
    node_class, slave_nodes, node_normal = cd.node_class, cd.slave_nodes, cd.node_normal
    pair_ptr, pair_seg, last_pen, slip, kt_used = (cd.pair_ptr, cd.pair_seg, cd.last_pen,
                                                   cd.slip_seg, cd.kt_used)
    k_class, k_scale, k_seg, kt_seg, mu_matrix = (cd.k_class, cd.k_scale, cd.k_seg, cd.kt_seg,
                                                  cd.mu_matrix)
    k_master, k_node, pen_off, seg_fresh = cd.k_master, cd.k_node, cd.pen_off, cd.seg_fresh
    node_group, seg_side, seg_active = cd.node_group, cd.seg_side, cd.seg_active
    last_seg = cd.last_seg
    e_pen_last = cd.e_pen_last
    e_released = 0.0
    e_offset = 0.0
    first_call = cd.meta[META_FRESH] == 1
    pickup_depth = cd.pickup_depth
    capi2, damping_ratio = cd.capture * cd.capture, cd.contact_damping
    segment_geometry(x, seg_nodes, seg_active, seg_excl, cd.seg_list, n_list, seg_geom)
    slave_normals(x, seg_nodes, cd.seg_list, n_list, slave_nodes, n_slaves, node_normal)
    tol2 = cd.ext_tol * cd.ext_tol
    max_pen = 0.0
    n_active = 0
    e_pen = 0.0
    e_stick = 0.0
    d_fric = 0.0
    # penetration, overlap beyond the zero, force-free zero: across classes, within one
    deepest = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    busy = cd.busy_slaves
    n = node_class.shape[0]
    masters = cd.masters
    for q in range(cd.meta[META_N_BUSY]):
        k = busy[q]
        i = slave_nodes[k]
        px = x[i, 0]
        py = x[i, 1]
        other_a = -1
        other_b = -1
        for slot in range(masters):
            r = i + slot * n  # the pair-state row of this node and slot
            s = -1
            l2 = 0.0
            if slot == 0 or other_a >= 0:  # a second master only beside a first
                s, l2 = nearest_master(pair_ptr, pair_seg, seg_class, seg_geom, k, px, py,
                                       node_normal[i, 0], node_normal[i, 1], capi2, tol2,
                                       k_seg[i] > 0.0, last_seg[r], (cd.capture + pen_off[r]) ** 2,
                                       seg_nodes, node_group, other_a, other_b,
                                       seg_side, seg_active)
            if slot == 0 and masters > 1 and s >= 0 and s != last_seg[i] and (
                    s == last_seg[i + n] or (last_seg[i + n] < 0 and last_seg[i] >= 0 and not
                                             same_surface(seg_nodes, node_group, s, last_seg[i]))):
                # the first master is the pair of the second slot (it keeps its state), or a
                # face of another surface while the second slot is free (the old pair may go
                # on there); the next face of the same surface takes the pair over in its slot
                swap_pair_rows(slip, kt_used, last_pen, last_seg, pen_off, e_pen_last, i, i + n)
            if s < 0:
                if last_seg[r] >= 0 and left_the_face(seg_geom, seg_active, last_seg[r], px,
                                                      py, pen_off[r]):
                    e_pen_last[r] = 0.0  # separated: the spring's energy is the node's motion now
                d_fric, released = release_pair(slip, kt_used, last_pen, last_seg, pen_off,
                                                e_pen_last, r, d_fric)
                if slot == 0:
                    k_scale[i] = 1.0
                e_released += released
                continue
            pen, frame = pair_frame(seg_geom, s, l2, px, py)
            a = seg_nodes[s, 0]
            b = seg_nodes[s, 1]
            other_a = node_group[a]
            other_b = node_group[b]
            kn_i, kt_i = pair_stiffness(k_class, node_class, seg_class, k_scale, k_seg, kt_seg,
                                        k_master, k_node, i, s, a, b)
            approach = 0.0  # fragment faces: the whole jump (docs/contact.md says why)
            if seg_class[s] == CLASS_RAIL:
                approach = approach_depth(v, dt, i, a, b, frame[5], frame[2], -frame[1])
            off_old = pen_off[r] if last_pen[r] >= 0.0 else 0.0
            off = face_offset(pen_off, r, pen, last_pen[r], approach,
                              first_call and seg_fresh[s], k_scale[i] < 1.0, pickup_depth)
            if off > off_old and s == last_seg[r]:
                # a loaded pair that takes part of its penetration gain as offset: its normal
                # force worked over that gain and no penalty energy holds it (the pick-up
                # device dissipates it): booked by the trapezoidal rule on the force before
                # and after
                w_off = 0.5 * kn_i * (max(last_pen[r] - off_old, 0.0) + max(pen - off, 0.0)) * (
                    off - off_old)
                d_fric += w_off
                e_offset += w_off
            if k_scale[i] < 1.0:
                # the first call of a node of a cohesive element deleted under compression
                # (first slot; the second sees k_scale 1): on a face of its own body its pair
                # takes the element's compression, then its full penalty from the zero that
                # keeps that force (:func:`hand_over_zero`)
                k_scale[i] = 1.0
                if node_class[i] == seg_class[s]:
                    kn_soft = kn_i
                    kn_i, kt_i = pair_stiffness(k_class, node_class, seg_class, k_scale, k_seg,
                                                kt_seg, k_master, k_node, i, s, a, b)
                    off, w_hand = hand_over_zero(kn_soft, kn_i, pen, off)
                    d_fric += w_hand
                    e_offset += w_hand
            pen_off[r] = off
            last_pen[r] = pen
            last_seg[r] = s
            pen_e = pen - off
            fn = kn_i * pen_e
            es, d_fric = slave_contact_force(v, dt, mass, force, slip, kt_used, i, r, a, b, frame,
                                             fn, kn_i, kt_i,
                                             mu_matrix[node_class[i], seg_class[s]],
                                             damping_ratio, d_fric)
            e_pen_last[r] = 0.5 * fn * pen_e
            e_pen += e_pen_last[r]
            e_stick += es
            n_active += 1
            if pen > max_pen:
                max_pen = pen
            ov = overlap_depth(seg_geom, seg_excl, seg_class, s, px, py, pen)
            deepest = deepest_update(deepest, node_class[i] == seg_class[s], pen, ov, off)
    cd.meta[META_FRESH] = 0
    cd.fmeta[FMETA_PEN_RAIL] = deepest[0]
    cd.fmeta[FMETA_PEN_PARTICLE] = deepest[1]
    cd.fmeta[FMETA_OVERLAP_RAIL] = deepest[2]
    cd.fmeta[FMETA_OVERLAP_PARTICLE] = deepest[3]
    cd.fmeta[FMETA_OFFSET_RAIL] = deepest[4]
    cd.fmeta[FMETA_OFFSET_PARTICLE] = deepest[5]
    cd.fmeta[FMETA_RELEASED] += e_released
    cd.fmeta[FMETA_OFFSET_WORK] += e_offset
    return max_pen, n_active, e_pen, e_stick, d_fric


@numba.njit(cache=True)
def segment_contact_step(x, v, dt, cd, force_rebuild, force, mass):
    """One step of node-to-segment contact: rebuild the pairs if needed, add the forces.

    Arguments are those of :func:`build_pairs` and :func:`segment_contact_forces`;
    ``force_rebuild`` (bool) forces a build (pass True after any change of
    ``cd.seg_active`` or ``cd.glue``). The pairs are those within
    :func:`~sandrepro.contact.broad_phase.pair_radius`.

    Returns
    -------
    max_penetration : float
        mm; -1.0 when the pair array overflowed (nothing was added).
    n : int
        Contacts, or ``-n_needed`` pairs on overflow (grow ``pair_seg``,
        :func:`~sandrepro.contact.broad_phase.grow_pair_list`, call again).
    rebuilt : bool
        Whether the pairs were rebuilt in this call.
    e_penalty, e_stick, d_friction : float
        As returned by :func:`segment_contact_forces`, mJ (0 on overflow).
    """
    rebuilt = False
    if force_rebuild or needs_rebuild(x, cd):
        n_pairs = build_pairs(x, cd)
        rebuilt = True
        if n_pairs < 0:
            cd.meta[META_N_BUILDS] = 0  # forces the next call to build again
            return -1.0, n_pairs, rebuilt, 0.0, 0.0, 0.0
    max_pen, n_active, e_pen, e_stick, d_fric = segment_contact_forces(x, v, dt, cd, force, mass)
    return max_pen, n_active, rebuilt, e_pen, e_stick, d_fric
