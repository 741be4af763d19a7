"""Broad phase of the node-to-segment contact: candidate node-segment pairs by a cell list.

:func:`build_pairs` stores, for every slave node (the end nodes of the active segments, and
every node of a class other than the rail's that touches the wheel, ``k_node > 0``: each copy
of a particle node resists the rail as it resists the wheel, free face or not), the active
segments within the pair radius ``hypot(capture, ext_tol) + skin`` (:func:`pair_radius`) in
CSR form; :func:`needs_rebuild` says when a node has moved more than half the Verlet skin
since, so that the stored pairs may miss a contact. The cell grid is sized from the wider
search radius ``capture + ext_tol + skin`` (:func:`search_radius`). The kernels
read and write the arrays of a :class:`~sandrepro.contact.setup.ContactData` ``cd``.

Exclusions: a node ``i`` never pairs with segment ``s`` when
``contact_on[node_class[i], seg_class[s]]`` is false (e.g. rail-rail), when ``seg_active[s]``
is false (a particle interior face whose cohesive element is still intact), or when some
node ``j`` of the segment's owner triangle (``seg_excl[s]``) is ``i`` itself (its own
triangle) or a direct glue partner of ``i`` (``glue[i]``,
:func:`~sandrepro.contact.glue.glue_partners`). The slave nodes are found at every build,
so after any change of ``seg_active`` or ``glue`` the caller must rebuild the pairs.

Units: mm.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sandrepro.contact.surfaces import CLASS_RAIL

# Layout of the int64 ``meta`` array written by build_pairs.
META_N_SLAVES = 0  # number of slave nodes in slave_nodes
META_N_PAIRS = 1  # number of stored pairs
META_N_TESTS = 2  # node-segment distance tests done by the last build
META_N_BUILDS = 3  # builds so far
META_N_CELLS = 4  # cells of the last grid
META_N_ACTIVE_SEG = 5  # active segments listed in seg_list
META_FRESH = 6  # 1: the next force call is the first since faces appeared (seg_fresh)
META_N_BUSY = 7  # slaves listed in busy_slaves (with pairs or a contact state to release)
META_SIZE = 8
# Layout of the float64 ``fmeta`` array (the build writes the first two, the node-to-segment
# force call the others).
FMETA_CELL = 0  # cell size of the last build, mm
FMETA_RADIUS = 1  # pair radius of the last build (:func:`pair_radius`), mm
FMETA_PEN_RAIL = 2  # deepest penetration of the last force call, pairs with the rail, mm
FMETA_PEN_PARTICLE = 3  # the same for particle-particle (fragment) pairs, mm
FMETA_OVERLAP_RAIL = 4  # deepest overlap (inside the master body) beyond the pair's force-free
#                         zero, of the last call, rail pairs, mm
FMETA_OVERLAP_PARTICLE = 5  # the same for fragment pairs, mm
FMETA_RELEASED = 6  # penalty energy of pairs released before they opened, since the start, mJ
FMETA_OFFSET_RAIL = 7  # largest force-free zero (hand-over, pick-up) of the last call, rail, mm
FMETA_OFFSET_PARTICLE = 8  # the same for fragment pairs, mm
FMETA_OFFSET_WORK = 9  # work of loaded pairs' normal forces over the offset they took, mJ
FMETA_SIZE = 10


@numba.njit(cache=True)
def search_radius(capture, ext_tol, skin):
    """Radius (mm) the cell grid is sized from: ``capture + ext_tol + skin``.

    Cell size ``max(2 radius, mean segment length)`` and the margin each segment is binned
    with; the grid fixes the order of the slaves (:func:`order_slaves_by_cell`), hence the
    order of the contact sums, so it keeps this radius (the pair lists' radius was this one
    until session 17; :func:`pair_radius`).
    """
    return capture + ext_tol + skin


@numba.njit(cache=True)
def pair_radius(capture, ext_tol, skin):
    """Radius (mm) within which the pair list keeps a segment: ``hypot(capture, ext_tol) + skin``.

    The narrow phase (:func:`sandrepro.contact.node_to_segment.nearest_master`) accepts a
    listed segment only within ``capture`` of its line and ``ext_tol`` past its ends, so
    within ``hypot(capture, ext_tol)`` of the segment; between builds the node and every
    point of the segment move at most ``skin / 2`` each (:func:`needs_rebuild`). A segment
    farther than this radius at the build cannot be accepted before the next one (a pair's
    kept master is tested whether listed or not), so the lists hold only candidates that
    can be chosen: with the defaults 0.076 mm instead of ``search_radius``'s 0.095 mm, 0.64
    of the pairs. The kept pairs keep their relative order, so the choice (and every sum)
    is the one the wider lists gave. A relative margin of 1e-9 covers rounding.
    """
    return math.sqrt(capture * capture + ext_tol * ext_tol) * (1.0 + 1e-9) + skin


# ------------------------------------------------------------------ distance tests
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

    The arrays are the :class:`~sandrepro.contact.setup.ContactData` fields of those
    names. Excluded: the node's own triangle (``i`` is one of ``seg_excl[s]``) and a
    triangle that holds a copy glued to ``i`` directly by an intact cohesive element
    (``glue[i]``, :func:`~sandrepro.contact.glue.glue_partners`): the neighbours across
    the intact faces at the node's vertex. (Hot helpers take arrays, not the contact
    tuple: numba counts a reference for every array of a tuple passed to a function.)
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


# ------------------------------------------------------------------ segment geometry
@numba.njit(cache=True)
def segment_geometry(x, seg_nodes, seg_active, seg_excl, seg_list, n_list, seg_geom):
    """Fill ``seg_geom[s] = [x_a, y_a, t_x, t_y, |t|^2, x_c, y_c]`` for the listed segments.

    The first ``n_list`` entries of ``seg_list``; ``t = x_b - x_a`` (mm),
    ``c = seg_excl[s, 2]`` the opposite vertex (placed at 1e150 mm when there is none). An
    inactive segment gets ``|t|^2 = -1`` so that no test accepts it.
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

    Into ``node_normal``, over the first ``n_list`` segments of ``seg_list`` and the first
    ``n_slaves`` of ``slave_nodes``. Not normalised (only its direction is used); zero where
    the normals cancel. Each particle node copy belongs to one triangle, so its normal
    comes from that triangle's active edges at the node; a rail top node gets the rail's
    normal.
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


# ------------------------------------------------------------------ build pieces
@numba.njit(cache=True)
def list_active_segments(x, cd):
    """Mark the slave nodes (``cd.node_mark``) and list the active segments (``cd.seg_list``).

    Returns the summed length of the active segments (mm) and their number.
    """
    node_mark, seg_active, seg_list, seg_nodes = (
        cd.node_mark, cd.seg_active, cd.seg_list, cd.seg_nodes
    )
    for i in range(x.shape[0]):
        node_mark[i] = 0
    l_sum = 0.0
    n_act = 0
    for s in range(seg_nodes.shape[0]):
        if seg_active[s]:
            a = seg_nodes[s, 0]
            b = seg_nodes[s, 1]
            node_mark[a] = 1
            node_mark[b] = 1
            l_sum += math.hypot(x[b, 0] - x[a, 0], x[b, 1] - x[a, 1])
            seg_list[n_act] = s
            n_act += 1
    return l_sum, n_act


@numba.njit(cache=True)
def collect_slaves(x, cd):
    """List the marked nodes in ``cd.slave_nodes`` and keep their positions in ``cd.x_ref``.

    Returns their number and bounding box ``xmin, ymin, xmax, ymax`` (mm).
    """
    node_mark, slave_nodes, x_ref = cd.node_mark, cd.slave_nodes, cd.x_ref
    k_node, node_class = cd.k_node, cd.node_class
    n_slaves = 0
    xmin = np.inf
    ymin = np.inf
    xmax = -np.inf
    ymax = -np.inf
    for i in range(x.shape[0]):
        if node_mark[i] or (k_node[i] > 0.0 and node_class[i] != CLASS_RAIL):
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
    return n_slaves, xmin, ymin, xmax, ymax


@numba.njit(cache=True)
def segment_cells(x, a, b, margin, grid):
    """Cell index range ``i0, i1, j0, j1`` of segment ``a-b``'s box grown by ``margin`` (mm).

    ``grid = (x0, y0, h, nx, ny)``: origin and cell size (mm), cells along x and y.
    """
    x0, y0, h, nx, ny = grid
    i0 = int((min(x[a, 0], x[b, 0]) - margin - x0) / h)
    i1 = int((max(x[a, 0], x[b, 0]) + margin - x0) / h)
    j0 = int((min(x[a, 1], x[b, 1]) - margin - y0) / h)
    j1 = int((max(x[a, 1], x[b, 1]) + margin - y0) / h)
    i0 = min(max(i0, 0), nx - 1)
    i1 = min(max(i1, 0), nx - 1)
    j0 = min(max(j0, 0), ny - 1)
    j1 = min(max(j1, 0), ny - 1)
    return i0, i1, j0, j1


@numba.njit(cache=True)
def point_cell(px, py, grid):
    """Cell of the point ``(px, py)`` (mm) in ``grid = (x0, y0, h, nx, ny)``, clamped."""
    x0, y0, h, nx, ny = grid
    ii = min(max(int((px - x0) / h), 0), nx - 1)
    jj = min(max(int((py - y0) / h), 0), ny - 1)
    return jj * nx + ii


@numba.njit(cache=True)
def count_cell_items(x, cd, n_act, margin, grid):
    """Count the segments of each cell into ``cd.cell_start[1:]``; returns the total."""
    cell_start, seg_list, seg_nodes = cd.cell_start, cd.seg_list, cd.seg_nodes
    nx = grid[3]
    for c in range(nx * grid[4] + 1):
        cell_start[c] = 0
    n_items = 0
    for m in range(n_act):
        s = seg_list[m]
        i0, i1, j0, j1 = segment_cells(x, seg_nodes[s, 0], seg_nodes[s, 1], margin, grid)
        for jj in range(j0, j1 + 1):
            for ii in range(i0, i1 + 1):
                cell_start[jj * nx + ii + 1] += 1
        n_items += (i1 - i0 + 1) * (j1 - j0 + 1)
    return n_items


@numba.njit(cache=True)
def size_grid(x, cd, n_act, margin, x0, y0, width, height, h):
    """Grid over the box ``width x height`` at ``(x0, y0)`` with cells of at least ``h`` (mm).

    The cell size grows until the cells fit ``cd.cell_fill`` and their segment lists fit
    ``cd.cell_items``; the per-cell counts are left in ``cd.cell_start``. Returns the
    grid ``(x0, y0, h, nx, ny)``.
    """
    max_cells = cd.cell_fill.shape[0]
    max_items = cd.cell_items.shape[0]
    while True:
        nx = int(width / h) + 1
        ny = int(height / h) + 1
        if nx * ny > max_cells:
            h *= 1.05 * math.sqrt(nx * ny / max_cells)
            continue
        n_items = count_cell_items(x, cd, n_act, margin, (x0, y0, h, nx, ny))
        if n_items > max_items:
            h *= 1.5
            continue
        return x0, y0, h, nx, ny


@numba.njit(cache=True)
def fill_cells(x, cd, n_act, margin, grid):
    """CSR offsets of the cell lists (``cd.cell_start``) and the segments in them."""
    cell_fill, cell_items, cell_start, seg_list, seg_nodes = (
        cd.cell_fill, cd.cell_items, cd.cell_start, cd.seg_list, cd.seg_nodes
    )
    nx = grid[3]
    n_cells = nx * grid[4]
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
        cell_fill[c] = cell_start[c]
    for m in range(n_act):
        s = seg_list[m]
        i0, i1, j0, j1 = segment_cells(x, seg_nodes[s, 0], seg_nodes[s, 1], margin, grid)
        for jj in range(j0, j1 + 1):
            for ii in range(i0, i1 + 1):
                c = jj * nx + ii
                cell_items[cell_fill[c]] = s
                cell_fill[c] += 1


@numba.njit(cache=True)
def order_slaves_by_cell(x, cd, n_slaves, grid):
    """Sort ``cd.slave_nodes`` by cell (counting sort), so consecutive slaves share segments.

    ``node_mark`` holds each slave's cell and ``pair_ptr[1:]`` is scratch; both are left
    as the build expects them (``node_mark`` zero).
    """
    cell_fill, node_mark, pair_ptr, slave_nodes = (
        cd.cell_fill, cd.node_mark, cd.pair_ptr, cd.slave_nodes
    )
    n_cells = grid[3] * grid[4]
    for c in range(n_cells):
        cell_fill[c] = 0
    for k in range(n_slaves):
        i = slave_nodes[k]
        c = point_cell(x[i, 0], x[i, 1], grid)
        node_mark[k] = c
        cell_fill[c] += 1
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


@numba.njit(cache=True)
def query_pairs(x, cd, n_slaves, radius, grid):
    """Every slave node tests the segments of its own cell; the pairs go to ``cd.pair_seg``.

    Returns the number of pairs found (stored as far as ``pair_seg`` reaches) and of
    distance tests done.
    """
    # the arrays as locals: numba counts a reference for each array taken from the tuple
    slave_nodes, cell_start, cell_items = cd.slave_nodes, cd.cell_start, cd.cell_items
    seg_geom, pair_seg, pair_ptr = cd.seg_geom, cd.pair_seg, cd.pair_ptr
    node_class, seg_class, contact_on, glue, seg_excl = (cd.node_class, cd.seg_class,
                                                         cd.contact_on, cd.glue, cd.seg_excl)
    r2 = radius * radius
    n_pairs = 0
    n_tests = 0
    for k in range(n_slaves):
        i = slave_nodes[k]
        c = point_cell(x[i, 0], x[i, 1], grid)
        for q in range(cell_start[c], cell_start[c + 1]):
            s = cell_items[q]
            n_tests += 1
            if not _within(
                x[i, 0] - seg_geom[s, 0],
                x[i, 1] - seg_geom[s, 1],
                seg_geom[s, 2],
                seg_geom[s, 3],
                seg_geom[s, 4],
                r2,
            ):
                continue
            if not pair_allowed(i, s, node_class, seg_class, contact_on, glue, seg_excl):
                continue
            if n_pairs < pair_seg.shape[0]:
                pair_seg[n_pairs] = s
            n_pairs += 1
        pair_ptr[k + 1] = n_pairs
    return n_pairs, n_tests


# ------------------------------------------------------------------ build and rebuild
@numba.njit(cache=True)
def build_pairs(x, cd):
    """Candidate node-segment pairs within the pair radius by a binned cell list.

    Parameters
    ----------
    x : (n_nodes, 2) float64
        Nodal positions, mm.
    cd : :class:`~sandrepro.contact.setup.ContactData`
        Reads the surfaces (``seg_nodes``, ``seg_active``, ``seg_excl``, ``seg_class``,
        ``node_class``), ``contact_on``, ``glue``, the radii (:func:`pair_radius` for the
        pairs, :func:`search_radius` for the grid) and ``cell_size`` (0 picks ``max(2
        search radius, mean active segment length)``; the size grows by itself when the
        grid or the cell lists would overflow ``cell_fill`` or ``cell_items``). Writes
        ``seg_list`` (the active segments, ``meta[META_N_ACTIVE_SEG]`` of them),
        ``seg_geom``, ``slave_nodes`` (end nodes of the active segments, in cell order),
        ``pair_ptr`` and ``pair_seg`` (CSR: slave ``k`` owns
        ``pair_seg[pair_ptr[k]:pair_ptr[k+1]]``), ``x_ref`` (the slave positions, for
        :func:`needs_rebuild`), the ``META_*`` counters and ``FMETA_CELL``,
        ``FMETA_RADIUS``, and ``busy_slaves`` (:func:`list_busy_slaves`).

    Returns
    -------
    n_pairs : int
        Number of pairs, or ``-n_needed`` when ``pair_seg`` is too short (grow it,
        :func:`grow_pair_list`, and build again).

    Notes
    -----
    A pair ``(i, s)`` is stored iff ``s`` is active, the pair is allowed
    (:func:`pair_allowed`) and the distance from ``x_i`` to the segment is at most the pair
    radius (:func:`within_distance`), i.e. the same set as the brute-force double loop. Each
    active segment is put in every cell that its bounding box, grown by the search radius,
    overlaps; a node tests only the segments of its own cell, so the cost is
    O(n_slaves + n_seg) per build for a bounded surface density.
    """
    radius = search_radius(cd.capture, cd.ext_tol, cd.skin)  # the grid's
    r_pairs = pair_radius(cd.capture, cd.ext_tol, cd.skin)
    meta = cd.meta
    fmeta = cd.fmeta
    l_sum, n_act = list_active_segments(x, cd)
    meta[META_N_ACTIVE_SEG] = n_act
    segment_geometry(x, cd.seg_nodes, cd.seg_active, cd.seg_excl, cd.seg_list, n_act, cd.seg_geom)
    n_slaves, xmin, ymin, xmax, ymax = collect_slaves(x, cd)
    meta[META_N_SLAVES] = n_slaves
    meta[META_N_BUILDS] += 1
    fmeta[FMETA_RADIUS] = r_pairs
    cd.pair_ptr[0] = 0
    if n_slaves == 0:
        meta[META_N_BUSY] = 0
        meta[META_N_PAIRS] = 0
        meta[META_N_TESTS] = 0
        meta[META_N_CELLS] = 0
        fmeta[FMETA_CELL] = 0.0
        return 0
    # Grid over the bounding box grown by the radius (plus a rounding margin).
    margin = radius * (1.0 + 1e-9) + 1e-12 * (1.0 + abs(xmax) + abs(ymax))
    h = cd.cell_size
    if h <= 0.0:
        h = max(2.0 * radius, l_sum / n_act)
    if h <= 0.0:
        h = 1.0
    grid = size_grid(x, cd, n_act, margin, xmin - margin, ymin - margin,
                     xmax - xmin + 2.0 * margin, ymax - ymin + 2.0 * margin, h)
    fill_cells(x, cd, n_act, margin, grid)
    order_slaves_by_cell(x, cd, n_slaves, grid)
    n_pairs, n_tests = query_pairs(x, cd, n_slaves, r_pairs, grid)
    meta[META_N_PAIRS] = n_pairs
    meta[META_N_TESTS] = n_tests
    meta[META_N_CELLS] = grid[3] * grid[4]
    fmeta[FMETA_CELL] = grid[2]
    if n_pairs > cd.pair_seg.shape[0]:
        return -n_pairs
    list_busy_slaves(cd)
    return n_pairs


@numba.njit(cache=True)
def list_busy_slaves(cd):
    """List in ``cd.busy_slaves`` the slaves the force calls until the next build visit.

    Those with a pair, and those whose contact state is not the released one in either
    master slot (:func:`sandrepro.contact.node_to_segment.release_pair`: no stick, no
    penalty energy, ``last_pen`` -1, no offset; ``k_scale`` 1). Any other slave has no
    master to find before the next build and nothing to release, so skipping it changes
    nothing, not even the order of the sums. Returns their number (also in
    ``meta[META_N_BUSY]``).
    """
    pair_ptr, slave_nodes, busy = cd.pair_ptr, cd.slave_nodes, cd.busy_slaves
    slip, kt_used, k_scale = cd.slip_seg, cd.kt_used, cd.k_scale
    last_pen, pen_off, e_pen_last = cd.last_pen, cd.pen_off, cd.e_pen_last
    n = k_scale.shape[0]
    nb = 0
    for k in range(cd.meta[META_N_SLAVES]):
        i = slave_nodes[k]
        held = pair_ptr[k + 1] > pair_ptr[k] or k_scale[i] != 1.0
        for r in (i, i + n):
            held = held or (e_pen_last[r] != 0.0 or slip[r, 0] != 0.0 or slip[r, 1] != 0.0
                            or kt_used[r] != 0.0 or last_pen[r] != -1.0 or pen_off[r] != 0.0)
        if held:
            busy[nb] = k
            nb += 1
    cd.meta[META_N_BUSY] = nb
    return nb


@numba.njit(cache=True)
def needs_rebuild(x, cd):
    """True when a slave node has moved more than ``cd.skin / 2`` (mm) since the last build.

    Also true before the first build. Pairs stored with the radius
    ``hypot(capture, ext_tol) + skin`` (:func:`pair_radius`) then still contain every pair
    the narrow phase can accept: node and segment each moved at most ``skin / 2``. A change of
    ``seg_active`` also requires a rebuild; this check does not see it.
    """
    if cd.meta[META_N_BUILDS] == 0:
        return True
    slave_nodes, x_ref = cd.slave_nodes, cd.x_ref
    lim2 = 0.25 * cd.skin * cd.skin
    for k in range(cd.meta[META_N_SLAVES]):
        i = slave_nodes[k]
        dx = x[i, 0] - x_ref[i, 0]
        dy = x[i, 1] - x_ref[i, 1]
        if dx * dx + dy * dy > lim2:
            return True
    return False


# ------------------------------------------------------------------ pair-list arrays
def pair_work_arrays(
    n_nodes: int,
    n_segments: int,
    pairs_per_node: int = 16,
    items_per_segment: int = 16,
    max_cells: int | None = None,
) -> dict[str, np.ndarray]:
    """Work arrays of the pair list for ``n_nodes`` nodes and ``n_segments`` segments.

    Keyed by their :class:`~sandrepro.contact.setup.ContactData` field names.
    ``pairs_per_node`` sizes ``pair_seg``: a fully fragmented 0.1 mm mesh needed about 10
    pairs per slave (12 at most) with a 0.05 mm radius; the crushed 2.00 mm particle's busy
    slaves hold 7.6 on average (39 at most) within the default pair radius, 0.076 mm (the
    list grows itself, :func:`grow_pair_list`). ``items_per_segment``
    sizes the cell lists, ``max_cells`` the grid (default ``max(1024, 4 n_segments)``).
    """
    n_items = max(4, items_per_segment) * max(n_segments, 1)
    if max_cells is None:
        max_cells = max(1024, 4 * n_segments)
    return dict(
        node_mark=np.zeros(n_nodes, np.int64),
        cell_start=np.zeros(max_cells + 1, np.int64),
        cell_fill=np.zeros(max_cells, np.int64),
        cell_items=np.zeros(n_items, np.int64),
        seg_list=np.zeros(max(n_segments, 1), np.int64),
        seg_geom=np.zeros((max(n_segments, 1), 7), np.float64),
        node_normal=np.zeros((n_nodes, 2), np.float64),
        slave_nodes=np.zeros(n_nodes, np.int64),
        busy_slaves=np.zeros(n_nodes, np.int64),
        pair_ptr=np.zeros(n_nodes + 1, np.int64),
        pair_seg=np.zeros(max(16, pairs_per_node * n_nodes), np.int64),
        x_ref=np.zeros((n_nodes, 2), np.float64),
        meta=np.zeros(META_SIZE, np.int64),
        fmeta=np.zeros(FMETA_SIZE, np.float64),
    )


def grow_pair_list(cd, n_needed: int):
    """``cd`` with a ``pair_seg`` that has room for at least ``n_needed`` pairs."""
    return cd._replace(pair_seg=np.zeros(int(1.5 * n_needed) + 16, dtype=np.int64))


def build_pairs_grow(x, cd):
    """:func:`build_pairs`, growing the pair list until it fits: returns ``(n_pairs, cd)``."""
    while True:
        n = build_pairs(x, cd)
        if n >= 0:
            return n, cd
        cd = grow_pair_list(cd, -n)
