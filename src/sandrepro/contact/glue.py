"""Which surfaces exist: glue groups, glue partners, segment activation, tributary lengths.

A particle is meshed with a copy of every vertex per triangle, joined by COH2D4 cohesive
elements (:mod:`sandrepro.geometry.cohesive_insertion`: node 0 sits on node 3, node 1 on
node 2). While an element is intact its two faces are glued and do not contact; when it is
deleted its faces become contact segments. The kernels here keep the flags and groups that
follow from the intact elements; call them after every deletion. Lengths in mm.
"""

from __future__ import annotations

import math

import numba


# ------------------------------------------------------------------ union-find
@numba.njit(cache=True)
def find_root(parent, i):
    """Root of ``i`` in the union-find forest ``parent`` (int64 array), with path halving."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@numba.njit(cache=True)
def join_sets(parent, i, j):
    """Merge the sets of ``i`` and ``j`` in ``parent``; the smaller root becomes the root."""
    ri = find_root(parent, i)
    rj = find_root(parent, j)
    if ri < rj:
        parent[rj] = ri
    elif rj < ri:
        parent[ri] = rj


# ------------------------------------------------------------------ glue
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
            join_sets(group, cohesive[e, 0], cohesive[e, 3])
            join_sets(group, cohesive[e, 1], cohesive[e, 2])
    for i in range(n):
        group[i] = find_root(group, i)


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
    This is the contact exclusion (:func:`sandrepro.contact.broad_phase.pair_allowed`):
    unlike the glue groups (:func:`glue_groups`) it is not transitive, so the two faces
    of a deleted cohesive element contact at once, even while their vertices are still
    joined round the vertex fans by intact elements.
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


# ------------------------------------------------------------------ segments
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
