"""Penalty contact with regularised Coulomb friction: numba kernels over flat arrays.

Two kinds of contact, each a kernel that *adds* nodal forces to a preallocated
``force`` array once per explicit time step (no allocation, no Python objects):

* :func:`wheel_contact_forces` -- the rigid analytic wheel (a circle) against nodes;
* :func:`segment_contact_forces` -- node-to-segment penalty between deformable
  surfaces (particle-rail, particle-particle, fragment-fragment), two-pass, with
  the candidate node-segment pairs found by a binned cell list
  (:func:`build_pairs`) that is rebuilt only when a node has moved more than half
  the Verlet skin (:func:`needs_rebuild`). :func:`segment_contact_step` does
  check-rebuild-forces in one call.

Units: mm, N, MPa, t, s. Plane strain, out-of-plane thickness 1 mm: every force is
per mm of thickness, a penalty stiffness ``k`` in N/mm is force per mm of
penetration of one node.

Sign conventions
----------------
* Gap ``g``: signed distance, positive when separated, negative when penetrating.
  Penetration is ``-g``.
* Wheel: outward normal ``n = (x - c) / |x - c|`` from the centre ``c`` to the node;
  tangent ``t = (-n_y, n_x)`` (counter-clockwise round the wheel). Positive
  ``omega`` is counter-clockwise (about +z): a wheel rolling towards +x on a rail
  below it has ``omega = -v_x / R``.
* Segment ``a -> b``: unit tangent ``e = (x_b - x_a) / L``, outward normal
  ``n = (e_y, -e_x)`` (the solid lies on the left of ``a -> b``).
* Forces in ``force`` are forces *on the nodes*. The wheel's reaction is added to
  ``wheel_force = [F_x, F_y, M_z]`` (N, N, N mm), the force and moment *on the
  wheel* about its centre, moment positive counter-clockwise.
* Friction: elastic stick spring plus return mapping. With ``w_t`` the relative
  tangential velocity of the node with respect to the other surface,
  ``f_t_trial = f_t_old - k_t w_t dt`` (the force on the node opposes the elastic
  slip), then ``|f_t| <= mu f_n``. The tangential force history is stored per node
  as a 2-vector (N) and projected onto the current tangent at every step, so it
  follows a rotating surface.
* ``slip`` arrays (n_nodes, 2) hold that history; they are zeroed whenever the node
  is out of contact. Use one array for the wheel and another for the segments: a
  node can touch the wheel and the rail in the same step.

Exclusions (node-to-segment)
----------------------------
A node ``i`` never pairs with segment ``s`` when

* ``contact_on[node_class[i], seg_class[s]]`` is false (e.g. rail-rail);
* ``seg_active[s]`` is false (a particle interior face whose cohesive element is
  still intact; it becomes active when the element is deleted);
* some node ``j`` of the segment's owner triangle (``seg_excl[s]``) is ``i`` itself
  (its own triangle) or a direct glue partner of ``i`` (``glue[i]``,
  :func:`glue_partners`: the copy joined to ``i`` by an intact cohesive element).
  The faces of a deleted cohesive element therefore contact at once, even while
  their vertices are still glued round the vertex fans (whole glue groups,
  :func:`glue_groups`, used to exclude them and the element's compression vanished).

and a candidate is only taken when the node is behind the segment by at most
``capture``, projects within ``ext_tol`` of its extent, the two surfaces face each
other (slave normal against segment normal) and the node is farther from the
opposite vertex of the segment's triangle than its depth
(:func:`segment_contact_forces`).

The slave nodes are the end nodes of the active segments; they are found at every
build, so after any change of ``seg_active`` the caller must rebuild the pairs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from sandrepro.geometry.cohesive_insertion import CohesiveMesh

# Layout of the int64 ``meta`` array written by build_pairs.
META_N_SLAVES = 0  # number of slave nodes in slave_nodes
META_N_PAIRS = 1  # number of stored pairs
META_N_TESTS = 2  # node-segment distance tests done by the last build
META_N_BUILDS = 3  # builds so far
META_N_CELLS = 4  # cells of the last grid
META_N_ACTIVE_SEG = 5  # active segments listed in seg_list
META_SIZE = 8
# Layout of the float64 ``fmeta`` array.
FMETA_CELL = 0  # cell size of the last build, mm
FMETA_RADIUS = 1  # search radius of the last build, mm
FMETA_PEN_RAIL = 2  # deepest penetration of the last force call, pairs with the rail, mm
FMETA_PEN_PARTICLE = 3  # the same for particle-particle (fragment) pairs, mm
FMETA_OVERLAP_RAIL = 4  # deepest overlap (inside the master body) of the last call, rail pairs, mm
FMETA_OVERLAP_PARTICLE = 5  # the same for fragment pairs, mm
FMETA_SIZE = 6

#: Depth, as a share of the capture depth, up to which a node-to-segment contact picked
#: up by a node that was out of contact acts at once; the excess becomes the node's
#: penetration offset (``pen_off``, :func:`segment_contact_forces`).
PICKUP_ALLOWANCE = 0.1

CLASS_RAIL = 0
CLASS_PARTICLE = 1


# ------------------------------------------------------------------- friction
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
def _release(slip, i, kt):
    """Zero the history of a node out of contact; return the stick energy it held (mJ)."""
    e = 0.0
    if kt > 0.0:
        e = 0.5 * (slip[i, 0] * slip[i, 0] + slip[i, 1] * slip[i, 1]) / kt
    slip[i, 0] = 0.0
    slip[i, 1] = 0.0
    return e


# --------------------------------------------------------------------------- wheel
@numba.njit(cache=True)
def wheel_contact_forces(
    x,
    v,
    candidate_nodes,
    centre,
    radius,
    wheel_velocity,
    omega,
    k_node,
    kt_node,
    mu_node,
    slip,
    dt,
    force,
    wheel_force,
    mass,
    damping_ratio,
):
    """Penalty contact of a rigid analytic circle (the wheel) with nodes.

    Parameters
    ----------
    x, v : (n_nodes, 2) float64
        Current nodal positions (mm) and velocities (mm/s).
    candidate_nodes : (m,) int64
        Nodes that may touch the wheel (e.g. rail top nodes and particle nodes).
    centre : (2,) float64
        Wheel centre, mm.
    radius : float
        Wheel radius R, mm.
    wheel_velocity : (2,) float64
        Velocity of the wheel centre, mm/s.
    omega : float
        Wheel angular velocity, rad/s, positive counter-clockwise.
    k_node : (n_nodes,) float64
        Normal penalty stiffness per node, N/mm (scale by tributary length).
    kt_node : (n_nodes,) float64
        Tangential stick stiffness per node, N/mm.
    mu_node : (n_nodes,) float64
        Friction coefficient per node (0 for rail nodes: wheel-rail is frictionless).
    slip : (n_nodes, 2) float64
        Tangential force history on each node, N; read and updated.
    dt : float
        Time increment, s.
    force : (n_nodes, 2) float64
        Nodal forces, N; the contact forces are *added*.
    wheel_force : (3,) float64
        ``[F_x, F_y, M_z]`` on the wheel about its centre (N, N, N mm); the
        reactions are *added*.
    mass : (n_nodes,) float64
        Nodal masses, t (for the contact damping).
    damping_ratio : float
        Contact damping as a fraction of critical: a node in contact also gets
        ``-c (w . n) n`` with ``c = 2 zeta sqrt(k m)`` and ``w`` its velocity relative
        to the other surface, the total normal force kept >= 0 (LS-DYNA's VDC; it
        damps the penalty oscillation and the friction flutter of fragments pinched
        under the wheel). Its dissipation is booked in ``d_friction``.

    Returns
    -------
    max_penetration : float
        Largest ``R - |x - c|`` over the nodes in contact, mm (0 if none).
    n_active : int
        Number of nodes in contact.
    e_penalty : float
        Normal penalty energy ``sum k g^2 / 2``, mJ (a state function).
    e_stick : float
        Energy in the stick springs ``sum f_t^2 / (2 k_t)``, mJ (a state function).
    d_friction : float
        Energy dissipated by friction and contact damping in this call, mJ
        (accumulate it), including the stick energy of nodes that left the wheel
        (:func:`coulomb_return_map`).

    Notes
    -----
    For a node with ``g = |x - c| - R < 0``: ``f_n = k |g|`` along ``n``; the
    relative velocity is ``v - (v_c + omega x R n)`` and
    ``f_t = clip(f_t_old . t - k_t (w . t) dt, -mu f_n, mu f_n)``. The wheel gets
    ``-f`` and the moment ``(x - c) x (-f)``, so linear and angular momentum
    balance exactly. Equivalent numpy for the normal part:
    ``r = x[c_n] - centre; d = |r|; f = k (R - d) r / d`` where ``d < R``.
    """
    cx = centre[0]
    cy = centre[1]
    r2 = radius * radius
    max_pen = 0.0
    n_active = 0
    e_pen = 0.0
    e_stick = 0.0
    d_fric = 0.0
    for idx in range(candidate_nodes.shape[0]):
        i = candidate_nodes[idx]
        rx = x[i, 0] - cx
        ry = x[i, 1] - cy
        d2 = rx * rx + ry * ry
        if d2 >= r2 or d2 == 0.0:
            if slip[i, 0] != 0.0 or slip[i, 1] != 0.0:
                d_fric += _release(slip, i, kt_node[i])
            continue
        d = math.sqrt(d2)
        pen = radius - d
        nx = rx / d
        ny = ry / d
        tx = -ny
        ty = nx
        fn = k_node[i] * pen
        # Wheel surface velocity at the contact point c + R n.
        vsx = wheel_velocity[0] - omega * radius * ny
        vsy = wheel_velocity[1] + omega * radius * nx
        wt = (v[i, 0] - vsx) * tx + (v[i, 1] - vsy) * ty
        wn = (v[i, 0] - vsx) * nx + (v[i, 1] - vsy) * ny
        fd = -2.0 * damping_ratio * math.sqrt(k_node[i] * mass[i]) * wn
        fd = max(fd, -fn)
        d_fric -= fd * wn * dt
        ft, es, df = coulomb_return_map(
            slip[i, 0], slip[i, 1], tx, ty, wt * dt, kt_node[i], mu_node[i] * fn
        )
        slip[i, 0] = ft * tx
        slip[i, 1] = ft * ty
        fx = (fn + fd) * nx + ft * tx
        fy = (fn + fd) * ny + ft * ty
        force[i, 0] += fx
        force[i, 1] += fy
        wheel_force[0] -= fx
        wheel_force[1] -= fy
        wheel_force[2] -= rx * fy - ry * fx
        n_active += 1
        e_pen += 0.5 * fn * pen
        e_stick += es
        d_fric += df
        if pen > max_pen:
            max_pen = pen
    return max_pen, n_active, e_pen, e_stick, d_fric


# ------------------------------------------------------------------ glue and flags
@numba.njit(cache=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@numba.njit(cache=True)
def _union(parent, i, j):
    ri = _find(parent, i)
    rj = _find(parent, j)
    if ri < rj:
        parent[rj] = ri
    elif rj < ri:
        parent[ri] = rj


@numba.njit(cache=True)
def glue_groups(cohesive, cohesive_alive, group):
    """Label node copies joined through intact cohesive elements.

    Parameters
    ----------
    cohesive : (n_coh, 4) int64
        COH2D4 connectivity in *global* node numbers (nodes 1-4 as in
        :mod:`sandrepro.geometry.cohesive_insertion`: node 0 sits on node 3, node 1 on node 2).
    cohesive_alive : (n_coh,) bool
        True while the element is intact (not deleted).
    group : (n_nodes,) int64
        Output: the smallest node index of each node's glue group. Nodes outside
        every cohesive element (rail nodes) are their own group.

    Notes
    -----
    Union-find with path halving, O(n) per call. Call it after every deletion.
    """
    n = group.shape[0]
    for i in range(n):
        group[i] = i
    for e in range(cohesive.shape[0]):
        if cohesive_alive[e]:
            _union(group, cohesive[e, 0], cohesive[e, 3])
            _union(group, cohesive[e, 1], cohesive[e, 2])
    for i in range(n):
        group[i] = _find(group, i)


@numba.njit(cache=True)
def glue_partners(cohesive, cohesive_alive, partner):
    """The node copies glued *directly* to each node by intact cohesive elements.

    Parameters
    ----------
    cohesive : (n_coh, 4) int64
        COH2D4 connectivity in global node numbers (node 0 on node 3, 1 on 2).
    cohesive_alive : (n_coh,) bool
        True while the element is intact.
    partner : (n_nodes, 2) int64
        Output: up to two partners per node, -1 where none. A particle node copy
        belongs to one triangle and has two edges at its vertex, hence at most two
        partners (a third, impossible in a valid mesh, is ignored).

    Notes
    -----
    This is the contact exclusion (:func:`pair_allowed`): unlike the glue groups
    (:func:`glue_groups`) it is not transitive, so the two faces of a deleted
    cohesive element contact at once, even while their vertices are still joined
    round the vertex fans by intact elements.
    """
    for i in range(partner.shape[0]):
        partner[i, 0] = -1
        partner[i, 1] = -1
    for e in range(cohesive.shape[0]):
        if cohesive_alive[e]:
            _add_partner(partner, cohesive[e, 0], cohesive[e, 3])
            _add_partner(partner, cohesive[e, 3], cohesive[e, 0])
            _add_partner(partner, cohesive[e, 1], cohesive[e, 2])
            _add_partner(partner, cohesive[e, 2], cohesive[e, 1])


@numba.njit(cache=True)
def _add_partner(partner, i, j):
    if partner[i, 0] < 0:
        partner[i, 0] = j
    elif partner[i, 1] < 0 and partner[i, 0] != j:
        partner[i, 1] = j


@numba.njit(cache=True)
def update_segment_active(seg_cohesive, cohesive_alive, seg_active):
    """Activate the segments whose cohesive element has been deleted.

    Parameters
    ----------
    seg_cohesive : (n_seg,) int64
        Cohesive element of an interior face, -1 for an outer surface segment.
    cohesive_alive : (n_coh,) bool
        True while the element is intact.
    seg_active : (n_seg,) bool
        Updated in place: ``seg_cohesive < 0 or not cohesive_alive[seg_cohesive]``.

    Returns
    -------
    changed : bool
        True when some flag changed (the pairs must then be rebuilt).
    """
    changed = False
    for s in range(seg_cohesive.shape[0]):
        e = seg_cohesive[s]
        on = True if e < 0 else not cohesive_alive[e]
        if on != seg_active[s]:
            seg_active[s] = on
            changed = True
    return changed


@numba.njit(cache=True)
def tributary_lengths(x, seg_nodes, seg_active, out):
    """Half the summed length of the active segments at each node, mm (into ``out``)."""
    out[:] = 0.0
    for s in range(seg_nodes.shape[0]):
        if not seg_active[s]:
            continue
        a = seg_nodes[s, 0]
        b = seg_nodes[s, 1]
        half = 0.5 * math.hypot(x[b, 0] - x[a, 0], x[b, 1] - x[a, 1])
        out[a] += half
        out[b] += half


# ------------------------------------------------------------------- broad phase
@numba.njit(cache=True)
def point_segment_distance2(px, py, ax, ay, bx, by):
    """Squared distance (mm^2) from point p to the segment a-b (clamped projection)."""
    tx = bx - ax
    ty = by - ay
    dx = px - ax
    dy = py - ay
    l2 = tx * tx + ty * ty
    if l2 > 0.0:
        s = (dx * tx + dy * ty) / l2
        if s < 0.0:
            s = 0.0
        elif s > 1.0:
            s = 1.0
        dx -= s * tx
        dy -= s * ty
    return dx * dx + dy * dy


@numba.njit(cache=True)
def _within(dx, dy, tx, ty, l2, r2):
    # d = p - a, t = b - a, l2 = |t|^2.
    dot = dx * tx + dy * ty
    if dot <= 0.0:
        return dx * dx + dy * dy <= r2
    if dot >= l2:
        ex = dx - tx
        ey = dy - ty
        return ex * ex + ey * ey <= r2
    cross = dx * ty - dy * tx
    return cross * cross <= r2 * l2


@numba.njit(cache=True)
def within_distance(px, py, ax, ay, bx, by, r2):
    """True when the distance from p to the segment a-b is at most ``sqrt(r2)`` (mm).

    The broad phase's test, bit for bit; equivalent to
    ``point_segment_distance2(...) <= r2`` up to rounding, without a division.
    """
    tx = bx - ax
    ty = by - ay
    return _within(px - ax, py - ay, tx, ty, tx * tx + ty * ty, r2)


@numba.njit(cache=True)
def pair_allowed(i, s, node_class, seg_class, contact_on, glue, seg_excl):
    """True when node ``i`` may contact segment ``s`` (class switch and direct glue).

    Excluded: the node's own triangle (``i`` is one of ``seg_excl[s]``) and a
    triangle that holds a copy glued to ``i`` directly by an intact cohesive element
    (``glue[i]``, :func:`glue_partners`): the neighbours across the intact faces at
    the node's vertex.
    """
    if not contact_on[node_class[i], seg_class[s]]:
        return False
    g0 = glue[i, 0]
    g1 = glue[i, 1]
    for m in range(seg_excl.shape[1]):
        j = seg_excl[s, m]
        if j >= 0 and (j == i or j == g0 or j == g1):
            return False
    return True


@numba.njit(cache=True)
def segment_geometry(x, seg_nodes, seg_active, seg_excl, seg_list, n_list, seg_geom):
    """Fill ``seg_geom[s] = [x_a, y_a, t_x, t_y, |t|^2, x_c, y_c]`` for the listed segments.

    ``t = x_b - x_a`` (mm), ``c = seg_excl[s, 2]`` the opposite vertex (placed at
    1e150 mm when there is none). An inactive segment gets ``|t|^2 = -1`` so that
    no test accepts it.
    """
    for m in range(n_list):
        s = seg_list[m]
        a = seg_nodes[s, 0]
        b = seg_nodes[s, 1]
        ax = x[a, 0]
        ay = x[a, 1]
        tx = x[b, 0] - ax
        ty = x[b, 1] - ay
        seg_geom[s, 0] = ax
        seg_geom[s, 1] = ay
        seg_geom[s, 2] = tx
        seg_geom[s, 3] = ty
        seg_geom[s, 4] = tx * tx + ty * ty if seg_active[s] else -1.0
        c = seg_excl[s, 2]
        if c >= 0:
            seg_geom[s, 5] = x[c, 0]
            seg_geom[s, 6] = x[c, 1]
        else:
            seg_geom[s, 5] = 1e150
            seg_geom[s, 6] = 1e150


@numba.njit(cache=True)
def slave_normals(x, seg_nodes, seg_list, n_list, slave_nodes, n_slaves, node_normal):
    """Outward normal of each slave node: the sum of the unit normals of its active segments.

    Not normalised (only its direction is used); zero where the normals cancel.
    Each particle node copy belongs to one triangle, so its normal comes from that
    triangle's active edges at the node; a rail top node gets the rail's normal.
    """
    for k in range(n_slaves):
        i = slave_nodes[k]
        node_normal[i, 0] = 0.0
        node_normal[i, 1] = 0.0
    for m in range(n_list):
        s = seg_list[m]
        a = seg_nodes[s, 0]
        b = seg_nodes[s, 1]
        tx = x[b, 0] - x[a, 0]
        ty = x[b, 1] - x[a, 1]
        seg_len = math.sqrt(tx * tx + ty * ty)
        if seg_len <= 0.0:
            continue
        nx = ty / seg_len
        ny = -tx / seg_len
        node_normal[a, 0] += nx
        node_normal[a, 1] += ny
        node_normal[b, 0] += nx
        node_normal[b, 1] += ny


@numba.njit(cache=True)
def build_pairs(
    x,
    seg_nodes,
    seg_active,
    seg_excl,
    seg_class,
    node_class,
    contact_on,
    glue,
    radius,
    cell_size,
    node_mark,
    cell_start,
    cell_fill,
    cell_items,
    seg_list,
    seg_geom,
    slave_nodes,
    pair_ptr,
    pair_seg,
    x_ref,
    meta,
    fmeta,
):
    """Candidate node-segment pairs within ``radius`` by a binned cell list.

    Parameters
    ----------
    x : (n_nodes, 2) float64
        Nodal positions, mm.
    seg_nodes : (n_seg, 2) int64
        Segment end nodes ``a, b``, solid on the left of ``a -> b``.
    seg_active : (n_seg,) bool
        Active surface segments.
    seg_excl : (n_seg, 3) int64
        ``(a, b, c)``: end nodes and the opposite vertex ``c`` of the segment's
        owner triangle (-1 where none); with ``glue`` they define the
        exclusions (module docstring); ``c`` also feeds the opposite-vertex test.
    seg_class, node_class : (n_seg,), (n_nodes,) int64
        Body classes (0 rail, 1 particle by default).
    contact_on : (n_class, n_class) bool
        ``contact_on[node_class, seg_class]``: which classes contact.
    glue : (n_nodes, 2) int64
        Direct glue partners (:func:`glue_partners`), -1 where none.
    radius : float
        Search radius, mm: ``capture + ext_tol + skin`` (:func:`search_radius`).
    cell_size : float
        Cell size, mm; 0 picks ``max(2 radius, mean active segment length)``. The
        size grows by itself when the grid or the cell lists would overflow.
    node_mark : (n_nodes,) int64
        Work array.
    cell_start : (max_cells + 1,) int64
        Work array (CSR offsets of the cell lists).
    cell_fill : (max_cells,) int64
        Work array; its length is the most cells allowed.
    cell_items : (max_items,) int64
        Work array for the segments binned into cells; ``max_items >= 4 n_seg``
        always fits (a longer array allows smaller cells).
    seg_list : (n_seg,) int64
        Output: the active segments (``meta[META_N_ACTIVE_SEG]`` of them).
    seg_geom : (n_seg, 7) float64
        Work array (:func:`segment_geometry`), shared with the narrow phase.
    slave_nodes : (n_nodes,) int64
        Output: the slave nodes (end nodes of active segments), in cell order.
    pair_ptr : (n_nodes + 1,) int64
        Output: CSR offsets; slave ``k`` owns ``pair_seg[pair_ptr[k]:pair_ptr[k+1]]``.
    pair_seg : (max_pairs,) int64
        Output: candidate segments.
    x_ref : (n_nodes, 2) float64
        Output: the slave positions at this build (for :func:`needs_rebuild`).
    meta : (8,) int64
        Output: ``META_*`` counters.
    fmeta : (4,) float64
        Output: ``FMETA_*`` values.

    Returns
    -------
    n_pairs : int
        Number of pairs, or ``-n_needed`` when ``pair_seg`` is too short (grow it
        and build again).

    Notes
    -----
    A pair ``(i, s)`` is stored iff ``s`` is active, the pair is allowed and the
    distance from ``x_i`` to the segment is ``<= radius`` (:func:`within_distance`),
    i.e. the same set as the brute-force double loop. Each active segment is put
    in every cell that its bounding box, grown by ``radius``, overlaps; a node
    tests only the segments of its own cell, so the cost is O(n_slaves + n_seg)
    per build for a bounded surface density.
    """
    n_nodes = x.shape[0]
    n_seg = seg_nodes.shape[0]
    # Slave nodes: end nodes of the active segments.
    for i in range(n_nodes):
        node_mark[i] = 0
    l_sum = 0.0
    n_act = 0
    for s in range(n_seg):
        if seg_active[s]:
            a = seg_nodes[s, 0]
            b = seg_nodes[s, 1]
            node_mark[a] = 1
            node_mark[b] = 1
            l_sum += math.hypot(x[b, 0] - x[a, 0], x[b, 1] - x[a, 1])
            seg_list[n_act] = s
            n_act += 1
    meta[META_N_ACTIVE_SEG] = n_act
    segment_geometry(x, seg_nodes, seg_active, seg_excl, seg_list, n_act, seg_geom)
    n_slaves = 0
    xmin = np.inf
    ymin = np.inf
    xmax = -np.inf
    ymax = -np.inf
    for i in range(n_nodes):
        if node_mark[i]:
            slave_nodes[n_slaves] = i
            n_slaves += 1
            xi = x[i, 0]
            yi = x[i, 1]
            if xi < xmin:
                xmin = xi
            if xi > xmax:
                xmax = xi
            if yi < ymin:
                ymin = yi
            if yi > ymax:
                ymax = yi
            x_ref[i, 0] = xi
            x_ref[i, 1] = yi
    meta[META_N_SLAVES] = n_slaves
    meta[META_N_BUILDS] += 1
    fmeta[FMETA_RADIUS] = radius
    pair_ptr[0] = 0
    if n_slaves == 0:
        meta[META_N_PAIRS] = 0
        meta[META_N_TESTS] = 0
        meta[META_N_CELLS] = 0
        fmeta[FMETA_CELL] = 0.0
        return 0

    # Grid over the bounding box grown by the radius (plus a rounding margin).
    margin = radius * (1.0 + 1e-9) + 1e-12 * (1.0 + abs(xmax) + abs(ymax))
    x0 = xmin - margin
    y0 = ymin - margin
    width = xmax - xmin + 2.0 * margin
    height = ymax - ymin + 2.0 * margin
    h = cell_size
    if h <= 0.0:
        h = max(2.0 * radius, l_sum / n_act)
    if h <= 0.0:
        h = 1.0
    max_cells = cell_fill.shape[0]
    max_items = cell_items.shape[0]
    nx = 1
    ny = 1
    while True:
        nx = int(width / h) + 1
        ny = int(height / h) + 1
        if nx * ny > max_cells:
            h *= 1.05 * math.sqrt(nx * ny / max_cells)
            continue
        for c in range(nx * ny + 1):
            cell_start[c] = 0
        n_items = 0
        for m in range(n_act):
            s = seg_list[m]
            a = seg_nodes[s, 0]
            b = seg_nodes[s, 1]
            i0 = int((min(x[a, 0], x[b, 0]) - margin - x0) / h)
            i1 = int((max(x[a, 0], x[b, 0]) + margin - x0) / h)
            j0 = int((min(x[a, 1], x[b, 1]) - margin - y0) / h)
            j1 = int((max(x[a, 1], x[b, 1]) + margin - y0) / h)
            i0 = min(max(i0, 0), nx - 1)
            i1 = min(max(i1, 0), nx - 1)
            j0 = min(max(j0, 0), ny - 1)
            j1 = min(max(j1, 0), ny - 1)
            for jj in range(j0, j1 + 1):
                for ii in range(i0, i1 + 1):
                    cell_start[jj * nx + ii + 1] += 1
            n_items += (i1 - i0 + 1) * (j1 - j0 + 1)
        if n_items > max_items:
            h *= 1.5
            continue
        break
    n_cells = nx * ny
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
        cell_fill[c] = cell_start[c]
    for m in range(n_act):
        s = seg_list[m]
        a = seg_nodes[s, 0]
        b = seg_nodes[s, 1]
        i0 = int((min(x[a, 0], x[b, 0]) - margin - x0) / h)
        i1 = int((max(x[a, 0], x[b, 0]) + margin - x0) / h)
        j0 = int((min(x[a, 1], x[b, 1]) - margin - y0) / h)
        j1 = int((max(x[a, 1], x[b, 1]) + margin - y0) / h)
        i0 = min(max(i0, 0), nx - 1)
        i1 = min(max(i1, 0), nx - 1)
        j0 = min(max(j0, 0), ny - 1)
        j1 = min(max(j1, 0), ny - 1)
        for jj in range(j0, j1 + 1):
            for ii in range(i0, i1 + 1):
                c = jj * nx + ii
                cell_items[cell_fill[c]] = s
                cell_fill[c] += 1

    # Order the slaves by cell (counting sort; node_mark holds each slave's cell,
    # pair_ptr[1:] is scratch) so that consecutive slaves test the same segments.
    for c in range(n_cells):
        cell_fill[c] = 0
    for k in range(n_slaves):
        i = slave_nodes[k]
        ii = min(max(int((x[i, 0] - x0) / h), 0), nx - 1)
        jj = min(max(int((x[i, 1] - y0) / h), 0), ny - 1)
        node_mark[k] = jj * nx + ii
        cell_fill[jj * nx + ii] += 1
    run = 0
    for c in range(n_cells):
        cnt = cell_fill[c]
        cell_fill[c] = run
        run += cnt
    for k in range(n_slaves):
        c = node_mark[k]
        pair_ptr[1 + cell_fill[c]] = slave_nodes[k]
        cell_fill[c] += 1
    for k in range(n_slaves):
        slave_nodes[k] = pair_ptr[1 + k]
        node_mark[k] = 0

    # Query: every slave node tests the segments of its own cell.
    r2 = radius * radius
    max_pairs = pair_seg.shape[0]
    n_pairs = 0
    n_tests = 0
    for k in range(n_slaves):
        i = slave_nodes[k]
        px = x[i, 0]
        py = x[i, 1]
        ii = min(max(int((px - x0) / h), 0), nx - 1)
        jj = min(max(int((py - y0) / h), 0), ny - 1)
        c = jj * nx + ii
        for q in range(cell_start[c], cell_start[c + 1]):
            s = cell_items[q]
            n_tests += 1
            if not _within(
                px - seg_geom[s, 0],
                py - seg_geom[s, 1],
                seg_geom[s, 2],
                seg_geom[s, 3],
                seg_geom[s, 4],
                r2,
            ):
                continue
            if not pair_allowed(i, s, node_class, seg_class, contact_on, glue, seg_excl):
                continue
            if n_pairs < max_pairs:
                pair_seg[n_pairs] = s
            n_pairs += 1
        pair_ptr[k + 1] = n_pairs
    meta[META_N_PAIRS] = n_pairs
    meta[META_N_TESTS] = n_tests
    meta[META_N_CELLS] = n_cells
    fmeta[FMETA_CELL] = h
    if n_pairs > max_pairs:
        return -n_pairs
    return n_pairs


@numba.njit(cache=True)
def needs_rebuild(x, x_ref, slave_nodes, meta, skin):
    """True when a slave node has moved more than ``skin / 2`` (mm) since the last build.

    Also true before the first build. Pairs stored with radius
    ``capture + ext_tol + skin`` then still contain every pair the narrow phase
    can accept: node and segment each moved at most ``skin / 2``. A change of
    ``seg_active`` also requires a rebuild; this check does not see it.
    """
    if meta[META_N_BUILDS] == 0:
        return True
    lim2 = 0.25 * skin * skin
    for k in range(meta[META_N_SLAVES]):
        i = slave_nodes[k]
        dx = x[i, 0] - x_ref[i, 0]
        dy = x[i, 1] - x_ref[i, 1]
        if dx * dx + dy * dy > lim2:
            return True
    return False


# ------------------------------------------------------------------ narrow phase
@numba.njit(cache=True)
def segment_contact_forces(
    x,
    v,
    seg_nodes,
    seg_active,
    seg_excl,
    seg_class,
    node_class,
    mu_matrix,
    k_class,
    k_node,
    kt_node,
    k_scale,
    capture,
    ext_tol,
    dt,
    seg_list,
    seg_geom,
    node_normal,
    slave_nodes,
    pair_ptr,
    pair_seg,
    meta,
    fmeta,
    slip,
    force,
    pen_off,
    kt_used,
    mass,
    damping_ratio,
):
    """Node-to-segment penalty forces with Coulomb friction over the stored pairs.

    Parameters
    ----------
    x, v : (n_nodes, 2) float64
        Positions (mm) and velocities (mm/s).
    seg_nodes, seg_active, seg_class, node_class
        As in :func:`build_pairs`.
    mu_matrix : (n_class, n_class) float64
        Friction coefficient ``mu_matrix[node_class, seg_class]``.
    k_class : (n_class, n_class) float64
        Factor on ``k_node`` and ``kt_node`` for each ``[node_class, seg_class]``
        (a stiffer penalty against the rail than between fragments). ``k_scale``
        (the hand-over softening of freshly deleted faces) applies only to pairs of
        one class. Rail segments rank first among a slave's candidates (a fragment
        node wedged between another fragment and the rail holds on to the rail, the
        contact whose loss lets it sink through), then the nearest is taken.
    k_node, kt_node : (n_nodes,) float64
        Normal penalty and tangential stick stiffness of each slave node, N/mm.
    capture : float
        Deepest penetration taken as contact, mm (deeper ones are ignored, which
        keeps a node from grabbing the far face of a thin fragment). A node in contact
        at the last call (``pen_off[i, 1] > -1``) is followed deeper, down to its last
        penetration plus ``PICKUP_ALLOWANCE * capture``: dropping a loaded contact
        releases its load and energy at once.
    ext_tol : float
        Tolerance on the segment's extent, mm: the projection may fall up to
        ``ext_tol`` beyond either end.
    dt : float
        Time increment, s.
    seg_excl : (n_seg, 3) int64
        As in :func:`build_pairs` (column 2: the opposite vertex).
    seg_list, seg_geom, slave_nodes, pair_ptr, pair_seg, meta
        From :func:`build_pairs`; ``seg_geom`` is refreshed here for the current ``x``.
    fmeta : (FMETA_SIZE,) float64
        ``FMETA_PEN_RAIL`` and ``FMETA_PEN_PARTICLE`` are set to the deepest
        penetration of this call between classes (particle on rail, rail on
        particle) and within one class (fragment on fragment), mm;
        ``FMETA_OVERLAP_RAIL`` and ``FMETA_OVERLAP_PARTICLE`` to the deepest overlap,
        mm: how far a node is inside the master's body, the owner triangle of a
        fragment face (the least inward distance to its three edges) or the half-space
        under a rail face. The penetration is the distance behind the face's line; a
        node in the notch between two fragments, behind a face's line but past its end
        (``ext_tol``), has a penetration and no overlap.
    node_normal : (n_nodes, 2) float64
        Work array: slave normals (:func:`slave_normals`), refreshed here.
    slip : (n_nodes, 2) float64
        Tangential force history of each slave node, N; read and updated.
    force : (n_nodes, 2) float64
        Nodal forces, N; contact forces are *added*.
    pen_off : (n_nodes, 2) float64
        Per slave node ``[offset, last penetration]`` (mm); read and updated. The
        penalty acts on ``pen - offset``. Last penetration ``-1``: out of contact at
        the last call; ``<= -2``: take the contact as it is (no offset; the initial
        state, and what :func:`wheel_rail.refresh_surfaces` sets on the copies of a
        freshly deleted element, whose faces must carry its compression at once).
        When the penetration grows by more than ``PICKUP_ALLOWANCE * capture`` in one
        call (a contact picked up deep by a node that had passed beyond the capture
        depth, or the nearest segment or a candidate rule switching to a much deeper
        gap), the jump is added to the offset, so the force and the penalty energy
        stay continuous and no energy is created; the offset never exceeds the
        penetration (``min(offset, pen)``, applied where the force is zero, does no
        work), so it goes away as the node moves out.
    kt_used : (n_nodes,) float64
        Stick stiffness each slave node had at its last contact, N/mm (read and
        updated): the stick energy released when the node leaves is
        ``|f_t|^2 / (2 kt_used)``. When a node's stick stiffness changes between calls
        (another master class, the hand-over softening), its force history is scaled by
        ``sqrt(k_new / k_old)`` onto a softer spring (same stick energy) and kept onto a
        stiffer one (the energy it no longer holds is booked as dissipated): with the
        history kept as it was, a switch from the rail (20 x) to a freshly deleted face
        (k_scale down to a few %) booked |f_t|^2 / (2 k_new), up to hundreds of times
        the stored energy, as friction dissipation (a 2 mm crushing run: 2,800 mJ within
        1 mm of travel, balance error 0.02 -> 0.19).
    mass, damping_ratio
        Nodal masses (t) and the contact damping ratio, as in
        :func:`wheel_contact_forces`, on the normal velocity relative to the segment
        (``c = 2 zeta sqrt(k m_pair)``, ``1 / m_pair = 1 / m_i + N_a^2 / m_a + N_b^2 /
        m_b``: the mass that velocity sees); the dissipation is in ``d_friction``.

    Returns
    -------
    max_penetration : float
        Largest ``-g`` over the active contacts, mm (0 if none).
    n_active : int
        Number of slave nodes in contact.
    e_penalty, e_stick, d_friction : float
        Penalty and stick energies (state functions) and the friction dissipation
        of this call, mJ, as in :func:`wheel_contact_forces`.

    Notes
    -----
    A candidate counts when ``-capture <= g < 0``, its projection is within
    ``ext_tol`` of the extent, the two surfaces face each other
    (``m_i . n_s <= 0`` with ``m_i`` the slave normal, :func:`slave_normals`) and
    the node is farther from the owner triangle's opposite vertex ``c`` than its
    depth ``|g|``; each slave takes the nearest one (smallest point-to-segment
    distance). Rail segments skip the facing test: the rail is a half-space, and a
    fragment corner standing on it (its node normal pointing sideways) must not sink in
    unresisted. The facing test rejects a node that lies behind the line of a
    face turned away from it (a rail node under the corner of a fragment, behind
    the fragment's steep side face but really under its bottom face). The
    opposite-vertex test rejects the copy of a vertex left by a separated
    neighbour, which sits at the apex ``c`` of a thin triangle and would
    otherwise read as the triangle's height deep behind its base. With ``xi`` the
    projection clamped to [0, 1], ``N_a = 1 - xi``, ``N_b = xi`` and
    ``p = N_a x_a + N_b x_b``: the node gets
    ``f = k |g| n + f_t e``; the segment nodes get ``-N_a f - c n`` and
    ``-N_b f + c n`` with ``c = ((x_i - p) x f) / L``, the couple that makes the
    moments balance exactly (it vanishes for a frictionless contact inside the
    extent). The friction uses the velocity relative to ``N_a v_a + N_b v_b``.
    """
    n_list = meta[META_N_ACTIVE_SEG]
    n_slaves = meta[META_N_SLAVES]
    segment_geometry(x, seg_nodes, seg_active, seg_excl, seg_list, n_list, seg_geom)
    slave_normals(x, seg_nodes, seg_list, n_list, slave_nodes, n_slaves, node_normal)
    cap2 = capture * capture
    tol2 = ext_tol * ext_tol
    max_pen = 0.0
    n_active = 0
    e_pen = 0.0
    e_stick = 0.0
    d_fric = 0.0
    pen_same = 0.0
    pen_cross = 0.0
    ov_same = 0.0
    ov_cross = 0.0
    for k in range(n_slaves):
        i = slave_nodes[k]
        px = x[i, 0]
        py = x[i, 1]
        mx = node_normal[i, 0]
        my = node_normal[i, 1]
        # A node in contact at the last call is followed below the capture depth as
        # long as its penetration grows by at most the pick-up allowance per call:
        # dropping a loaded contact there releases its load (and energy) at once.
        last = pen_off[i, 1]
        capi2 = cap2
        if last > -1.0:
            capi = max(capture, last + PICKUP_ALLOWANCE * capture)
            capi2 = capi * capi
        # Selection without data-dependent branches: cross = g L, dot = along L,
        # distances num / l2 compared by cross-multiplication.
        best = -1
        best_num = 1.0
        best_l2 = 0.0
        best_rank = -1.0
        nci = node_class[i]
        for q in range(pair_ptr[k], pair_ptr[k + 1]):
            s = pair_seg[q]
            rank = 1.0 if seg_class[s] == CLASS_RAIL else 0.0
            dx = px - seg_geom[s, 0]
            dy = py - seg_geom[s, 1]
            tx = seg_geom[s, 2]
            ty = seg_geom[s, 3]
            l2 = seg_geom[s, 4]
            vx = px - seg_geom[s, 5]
            vy = py - seg_geom[s, 6]
            cross = dx * ty - dy * tx
            dot = dx * tx + dy * ty
            over = min(dot, 0.0) + max(dot - l2, 0.0)
            num = cross * cross + over * over
            ok = (
                (cross < 0.0)
                & (cross * cross <= capi2 * l2)
                & (over * over <= tol2 * l2)
                & ((vx * vx + vy * vy) * l2 > cross * cross)
                & ((mx * ty - my * tx <= 0.0) | (seg_class[s] == CLASS_RAIL))
                & ((rank > best_rank) | ((rank == best_rank) & (num * best_l2 < best_num * l2)))
            )
            best = s if ok else best
            best_num = num if ok else best_num
            best_l2 = l2 if ok else best_l2
            best_rank = rank if ok else best_rank
        if best < 0:
            if slip[i, 0] != 0.0 or slip[i, 1] != 0.0:
                d_fric += _release(slip, i, kt_used[i])
            kt_used[i] = 0.0
            k_scale[i] = 1.0
            pen_off[i, 0] = 0.0
            pen_off[i, 1] = -1.0
            continue
        s = best
        a = seg_nodes[s, 0]
        b = seg_nodes[s, 1]
        ax = seg_geom[s, 0]
        ay = seg_geom[s, 1]
        seg_len = math.sqrt(best_l2)
        inv_l = 1.0 / seg_len
        ex = seg_geom[s, 2] * inv_l
        ey = seg_geom[s, 3] * inv_l
        nx = ey
        ny = -ex
        dx = px - ax
        dy = py - ay
        pen = -(dx * nx + dy * ny)
        xi = (dx * ex + dy * ey) * inv_l
        if xi < 0.0:
            xi = 0.0
        elif xi > 1.0:
            xi = 1.0
        na = 1.0 - xi
        nb = xi
        # penetration offset: no energy is created by a contact picked up deep or
        # by a jump of the gap (the nearest segment or a candidate rule switching)
        if last <= -2.0:
            off = 0.0  # taken as it is (initial state, freshly deleted faces)
        else:
            off = pen_off[i, 0] if last > -1.0 else 0.0
            jump = pen - (last if last > -1.0 else 0.0)
            if jump > PICKUP_ALLOWANCE * capture:
                off += jump
            off = min(max(off, 0.0), pen)
        pen_e = pen - off
        # class-pair factor; the hand-over softening concerns faces of one body class
        scale = k_class[node_class[i], seg_class[s]]
        if node_class[i] == seg_class[s]:
            scale *= k_scale[i]
        kn_i = k_node[i] * scale
        kt_i = kt_node[i] * scale
        pen_off[i, 0] = off
        pen_off[i, 1] = pen
        fn = kn_i * pen_e
        wx = v[i, 0] - na * v[a, 0] - nb * v[b, 0]
        wy = v[i, 1] - na * v[a, 1] - nb * v[b, 1]
        wt = wx * ex + wy * ey
        wn = wx * nx + wy * ny
        # critical damping of the pair: the mass the relative normal velocity sees,
        # 1 / m = 1 / m_i + N_a^2 / m_a + N_b^2 / m_b (a heavy rail node pressing a
        # light fragment corner: with m_i alone the damper outran the increment)
        inv_m = 1.0 / mass[i] + na * na / mass[a] + nb * nb / mass[b]
        fd = -2.0 * damping_ratio * math.sqrt(kn_i / inv_m) * wn
        fd = max(fd, -fn)
        d_fric -= fd * wn * dt
        # the stick history carried over a change of stick stiffness (another master class,
        # the hand-over softening) must not gain energy: onto a softer spring the force is
        # scaled to keep |s|^2 / (2 k_t); onto a stiffer one it is kept and the energy the
        # stiffer spring no longer holds is dissipated
        sx = slip[i, 0]
        sy = slip[i, 1]
        k_old = kt_used[i]
        if k_old > 0.0 and kt_i > 0.0 and kt_i != k_old and (sx != 0.0 or sy != 0.0):
            if kt_i < k_old:
                r = math.sqrt(kt_i / k_old)
                sx *= r
                sy *= r
            else:
                d_fric += 0.5 * (sx * sx + sy * sy) * (1.0 / k_old - 1.0 / kt_i)
        ft, es, df = coulomb_return_map(
            sx,
            sy,
            ex,
            ey,
            wt * dt,
            kt_i,
            mu_matrix[node_class[i], seg_class[s]] * fn,
        )
        kt_used[i] = kt_i
        e_pen += 0.5 * fn * pen_e
        e_stick += es
        d_fric += df
        slip[i, 0] = ft * ex
        slip[i, 1] = ft * ey
        fx = (fn + fd) * nx + ft * ex
        fy = (fn + fd) * ny + ft * ey
        force[i, 0] += fx
        force[i, 1] += fy
        # Lever of the node about the interpolated point p = a + xi t.
        lx = dx - xi * seg_geom[s, 2]
        ly = dy - xi * seg_geom[s, 3]
        couple = (lx * fy - ly * fx) * inv_l
        force[a, 0] += -na * fx - couple * nx
        force[a, 1] += -na * fy - couple * ny
        force[b, 0] += -nb * fx + couple * nx
        force[b, 1] += -nb * fy + couple * ny
        n_active += 1
        if pen > max_pen:
            max_pen = pen
        # overlap: inside the owner triangle of a fragment face (inward distances to
        # its edges b -> c and c -> a, the solid on the left as for a -> b)
        ov = pen
        c = seg_excl[s, 2]
        if seg_class[s] != CLASS_RAIL and c >= 0:
            bx = ax + seg_geom[s, 2]
            by = ay + seg_geom[s, 3]
            ux = x[c, 0] - bx
            uy = x[c, 1] - by
            u2 = ux * ux + uy * uy
            if u2 > 0.0:  # a collapsed edge tells nothing
                ov = min(ov, (ux * (py - by) - uy * (px - bx)) / math.sqrt(u2))
            ux = ax - x[c, 0]
            uy = ay - x[c, 1]
            u2 = ux * ux + uy * uy
            if u2 > 0.0:
                ov = min(ov, (ux * (py - x[c, 1]) - uy * (px - x[c, 0])) / math.sqrt(u2))
        ov = max(ov, 0.0)
        if nci == seg_class[s]:
            pen_same = max(pen_same, pen)
            ov_same = max(ov_same, ov)
        else:
            pen_cross = max(pen_cross, pen)
            ov_cross = max(ov_cross, ov)
    fmeta[FMETA_PEN_RAIL] = pen_cross
    fmeta[FMETA_PEN_PARTICLE] = pen_same
    fmeta[FMETA_OVERLAP_RAIL] = ov_cross
    fmeta[FMETA_OVERLAP_PARTICLE] = ov_same
    return max_pen, n_active, e_pen, e_stick, d_fric


@numba.njit(cache=True)
def segment_contact_step(
    x,
    v,
    dt,
    seg_nodes,
    seg_active,
    seg_excl,
    seg_class,
    node_class,
    contact_on,
    mu_matrix,
    k_class,
    glue,
    k_node,
    kt_node,
    k_scale,
    capture,
    ext_tol,
    skin,
    cell_size,
    force_rebuild,
    node_mark,
    cell_start,
    cell_fill,
    cell_items,
    seg_list,
    seg_geom,
    node_normal,
    slave_nodes,
    pair_ptr,
    pair_seg,
    x_ref,
    meta,
    fmeta,
    slip,
    force,
    pen_off,
    kt_used,
    mass,
    damping_ratio,
):
    """One step of node-to-segment contact: rebuild the pairs if needed, add the forces.

    Arguments are those of :func:`build_pairs` and :func:`segment_contact_forces`;
    ``force_rebuild`` (bool) forces a build (pass True after any change of
    ``seg_active`` or ``glue``). The search radius is
    ``capture + ext_tol + skin``.

    Returns
    -------
    max_penetration : float
        mm; -1.0 when the pair array overflowed (nothing was added).
    n : int
        Contacts, or ``-n_needed`` pairs on overflow (grow ``pair_seg``, call again).
    rebuilt : bool
        Whether the pairs were rebuilt in this call.
    e_penalty, e_stick, d_friction : float
        As returned by :func:`segment_contact_forces`, mJ (0 on overflow).
    """
    rebuilt = False
    if force_rebuild or needs_rebuild(x, x_ref, slave_nodes, meta, skin):
        n_pairs = build_pairs(
            x,
            seg_nodes,
            seg_active,
            seg_excl,
            seg_class,
            node_class,
            contact_on,
            glue,
            capture + ext_tol + skin,
            cell_size,
            node_mark,
            cell_start,
            cell_fill,
            cell_items,
            seg_list,
            seg_geom,
            slave_nodes,
            pair_ptr,
            pair_seg,
            x_ref,
            meta,
            fmeta,
        )
        rebuilt = True
        if n_pairs < 0:
            meta[META_N_BUILDS] = 0  # forces the next call to build again
            return -1.0, n_pairs, rebuilt, 0.0, 0.0, 0.0
    max_pen, n_active, e_pen, e_stick, d_fric = segment_contact_forces(
        x,
        v,
        seg_nodes,
        seg_active,
        seg_excl,
        seg_class,
        node_class,
        mu_matrix,
        k_class,
        k_node,
        kt_node,
        k_scale,
        capture,
        ext_tol,
        dt,
        seg_list,
        seg_geom,
        node_normal,
        slave_nodes,
        pair_ptr,
        pair_seg,
        meta,
        fmeta,
        slip,
        force,
        pen_off,
        kt_used,
        mass,
        damping_ratio,
    )
    return max_pen, n_active, rebuilt, e_pen, e_stick, d_fric


# ----------------------------------------------------------- Python-side set-up
def search_radius(capture: float, ext_tol: float, skin: float) -> float:
    """Search radius (mm) of the pair list: ``capture + ext_tol + skin``."""
    return float(capture + ext_tol + skin)


@dataclass
class Segments:
    """Flat arrays describing the contact segments of all bodies.

    Attributes
    ----------
    nodes : (n_seg, 2) int64, global end nodes ``a, b`` (solid on the left).
    excl : (n_seg, 3) int64, ``(a, b, c)``: the segment's end nodes and the vertex
        opposite the segment in its owner triangle (-1 where there is none, e.g. the
        rail); used by the glue exclusion and the opposite-vertex test.
    cls : (n_seg,) int64, body class of the segment.
    cohesive : (n_seg,) int64, cohesive element of an interior face, -1 for a surface.
    """

    nodes: np.ndarray
    excl: np.ndarray
    cls: np.ndarray
    cohesive: np.ndarray

    @property
    def n(self) -> int:
        return int(self.nodes.shape[0])

    def active(self, cohesive_alive: np.ndarray | None = None) -> np.ndarray:
        """Active flags: outer surfaces always, interior faces once their element is deleted."""
        act = np.ones(self.n, dtype=np.bool_)
        if cohesive_alive is not None and self.n:
            update_segment_active(self.cohesive, np.asarray(cohesive_alive, np.bool_), act)
        else:
            act[:] = self.cohesive < 0
        return act

    @staticmethod
    def concatenate(parts: list[Segments]) -> Segments:
        return Segments(
            np.concatenate([p.nodes for p in parts]).astype(np.int64),
            np.concatenate([p.excl for p in parts]).astype(np.int64),
            np.concatenate([p.cls for p in parts]).astype(np.int64),
            np.concatenate([p.cohesive for p in parts]).astype(np.int64),
        )


def particle_segments(
    mesh: CohesiveMesh,
    node_offset: int = 0,
    cohesive_offset: int = 0,
    cls: int = CLASS_PARTICLE,
) -> Segments:
    """Contact segments of a particle: its outer edges and both faces of every cohesive element.

    The bottom face of cohesive element ``e`` is triangle A's edge ``coh[e,1] -> coh[e,0]``
    and the top face is triangle B's ``coh[e,3] -> coh[e,2]``; each is counter-clockwise
    in its own triangle (solid on the left). ``node_offset`` and ``cohesive_offset``
    map the mesh's numbers to the global ones.
    """
    tri = mesh.triangles
    be = mesh.boundary_edges
    coh = mesh.cohesive
    ct = mesh.cohesive_triangles
    n_b, n_c = be.shape[0], coh.shape[0]
    nodes = np.concatenate(
        [be, np.stack([coh[:, 1], coh[:, 0]], 1), np.stack([coh[:, 3], coh[:, 2]], 1)]
    ).astype(np.int64)
    owner = np.concatenate([be[:, 0] // 3, ct[:, 0], ct[:, 1]]).astype(np.int64)
    cohesive = np.concatenate([-np.ones(n_b, np.int64), np.arange(n_c), np.arange(n_c)]).astype(
        np.int64
    )
    cohesive[n_b:] += cohesive_offset
    # Exclusion nodes (a, b, c): the segment's ends and the opposite vertex of its triangle.
    opposite = tri[owner].sum(axis=1) - nodes[:, 0] - nodes[:, 1]
    excl = np.concatenate([nodes, opposite[:, None]], axis=1)
    return Segments(
        nodes + node_offset,
        excl + node_offset,
        np.full(nodes.shape[0], cls, np.int64),
        cohesive,
    )


def rail_segments(top_edges: np.ndarray, node_offset: int = 0, cls: int = CLASS_RAIL) -> Segments:
    """Contact segments of the rail top (``RailMesh.top_edges``, rail on their left)."""
    e = np.asarray(top_edges, np.int64) + node_offset
    excl = np.concatenate([e, -np.ones((e.shape[0], 1), np.int64)], axis=1)
    return Segments(e, excl, np.full(e.shape[0], cls, np.int64), -np.ones(e.shape[0], np.int64))


def default_class_tables(mu: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """``contact_on`` and ``mu_matrix`` for classes 0 = rail, 1 = particle.

    Rail-rail is off; particle-rail and particle-particle (fragments) are on with ``mu``.
    """
    on = np.array([[False, True], [True, True]])
    mu_m = np.array([[0.0, mu], [mu, mu]], dtype=np.float64)
    return on, mu_m


@dataclass
class PairWork:
    """Preallocated arrays of the pair list (pass them to the kernels field by field)."""

    node_mark: np.ndarray
    cell_start: np.ndarray
    cell_fill: np.ndarray
    cell_items: np.ndarray
    seg_list: np.ndarray
    seg_geom: np.ndarray
    node_normal: np.ndarray
    slave_nodes: np.ndarray
    pair_ptr: np.ndarray
    pair_seg: np.ndarray
    x_ref: np.ndarray
    meta: np.ndarray
    fmeta: np.ndarray

    def grow_pairs(self, n_needed: int) -> None:
        """Replace ``pair_seg`` by one with room for at least ``n_needed`` pairs."""
        self.pair_seg = np.zeros(int(1.5 * n_needed) + 16, dtype=np.int64)

    @property
    def n_slaves(self) -> int:
        return int(self.meta[META_N_SLAVES])

    @property
    def n_pairs(self) -> int:
        return int(self.meta[META_N_PAIRS])


def allocate_pair_work(
    n_nodes: int,
    n_segments: int,
    pairs_per_node: int = 16,
    items_per_segment: int = 16,
    max_cells: int | None = None,
) -> PairWork:
    """Work arrays for :func:`build_pairs` for ``n_nodes`` nodes and ``n_segments`` segments.

    ``pairs_per_node`` sizes ``pair_seg``: a fully fragmented 0.1 mm mesh needs
    about 10 pairs per slave (12 at most) with a 0.05 mm search radius.
    """
    n_items = max(4, items_per_segment) * max(n_segments, 1)
    if max_cells is None:
        max_cells = max(1024, 4 * n_segments)
    return PairWork(
        node_mark=np.zeros(n_nodes, np.int64),
        cell_start=np.zeros(max_cells + 1, np.int64),
        cell_fill=np.zeros(max_cells, np.int64),
        cell_items=np.zeros(n_items, np.int64),
        seg_list=np.zeros(max(n_segments, 1), np.int64),
        seg_geom=np.zeros((max(n_segments, 1), 7), np.float64),
        node_normal=np.zeros((n_nodes, 2), np.float64),
        slave_nodes=np.zeros(n_nodes, np.int64),
        pair_ptr=np.zeros(n_nodes + 1, np.int64),
        pair_seg=np.zeros(max(16, pairs_per_node * n_nodes), np.int64),
        x_ref=np.zeros((n_nodes, 2), np.float64),
        meta=np.zeros(META_SIZE, np.int64),
        fmeta=np.zeros(FMETA_SIZE, np.float64),
    )


def build_pairs_grow(
    x,
    seg: Segments,
    seg_active,
    node_class,
    contact_on,
    glue,
    radius,
    work: PairWork,
    cell_size: float = 0.0,
) -> int:
    """Python wrapper of :func:`build_pairs` that grows ``work.pair_seg`` until it fits."""
    while True:
        n = build_pairs(
            x,
            seg.nodes,
            seg_active,
            seg.excl,
            seg.cls,
            node_class,
            contact_on,
            glue,
            float(radius),
            float(cell_size),
            work.node_mark,
            work.cell_start,
            work.cell_fill,
            work.cell_items,
            work.seg_list,
            work.seg_geom,
            work.slave_nodes,
            work.pair_ptr,
            work.pair_seg,
            work.x_ref,
            work.meta,
            work.fmeta,
        )
        if n >= 0:
            return n
        work.grow_pairs(-n)


# ---------------------------------------------- penalty stiffness and stable step
def penalty_per_node(
    youngs_modulus,
    element_size,
    tributary_length,
    thickness: float = 1.0,
    factor: float = 2.0,
):
    """Normal penalty stiffness of a node, N/mm.

    ``k = factor * E / h * l_trib * t``: a pressure penalty ``factor E / h``
    (N/mm^3, the stiffness of a layer one element ``h`` thick) times the node's
    tributary area ``l_trib t``. A uniform contact pressure ``p`` then
    penetrates by ``delta = p h / (factor E)`` (:func:`penalty_penetration`), i.e.
    ``delta / h = p / (factor E)`` whatever the tributary length.

    Parameters
    ----------
    youngs_modulus : float or array, MPa (use the softer body of the pair).
    element_size : float or array, mm, the element size ``h`` under the surface.
    tributary_length : float or array, mm (:func:`tributary_lengths`).
    thickness : float, mm (1 in plane strain).
    factor : float, dimensionless; 2 keeps ``delta / h`` below 5 % up to
        ``p = 0.1 E`` (6.3 GPa for quartz).
    """
    return factor * np.asarray(youngs_modulus) / element_size * tributary_length * thickness


def penalty_penetration(pressure, youngs_modulus, element_size, factor: float = 2.0):
    """Penetration (mm) under a contact pressure ``p`` (MPa): ``p h / (factor E)``."""
    return np.asarray(pressure) * element_size / (factor * np.asarray(youngs_modulus))


def penalty_factor_for(pressure, youngs_modulus, penetration_ratio: float = 0.05):
    """Smallest ``factor`` keeping ``delta / h <= penetration_ratio`` at pressure ``p`` (MPa)."""
    return np.asarray(pressure) / (penetration_ratio * np.asarray(youngs_modulus))


def penalty_stable_dt(k, m_slave, m_master=np.inf, safety: float = 0.9):
    """Largest stable central-difference step (s) of a penalty spring ``k`` (N/mm).

    ``dt = safety * 2 / omega`` with ``omega^2 = k (1 / m_slave + 1 / m_master)``
    (masses in t; ``m_master = inf`` for the rigid wheel). The undamped
    two-mass oscillator is stable for ``omega dt <= 2``; ``safety`` covers a node
    touching two surfaces at once (the stiffnesses add) and the bulk viscosity.
    Combine it with the element limit by :func:`combined_stable_dt`.
    """
    inv_m = 1.0 / np.asarray(m_slave, dtype=np.float64) + 1.0 / np.asarray(
        m_master, dtype=np.float64
    )
    return safety * 2.0 / np.sqrt(np.asarray(k, dtype=np.float64) * inv_m)


def combined_stable_dt(dt_element, dt_contact):
    """Stable step (s) of a node with both element and contact stiffness.

    Frequencies add in square: ``dt = (dt_e^-2 + dt_c^-2)^(-1/2)``.
    """
    de = np.asarray(dt_element, dtype=np.float64)
    dc = np.asarray(dt_contact, dtype=np.float64)
    return 1.0 / np.sqrt(1.0 / de**2 + 1.0 / dc**2)
