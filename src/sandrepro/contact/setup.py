"""The contact object: every array the contact kernels read and write, built in one place.

:data:`ContactData` is a flat named tuple (numba passes it to the kernels as one
argument); :func:`contact_data` builds it by keyword for any model (the wheel-rail case,
the verification cases, the tests). Units: mm, N, MPa, t, s.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from sandrepro.contact.broad_phase import pair_work_arrays
from sandrepro.contact.surfaces import Segments, owner_edge_segments

#: Every array (and the few numbers) of the contact of one model, n nodes.
#:
#: Wheel contact: ``wheel_nodes`` (nodes that may touch the wheel), ``coef_node`` (their
#: fixed penalty, N/mm), ``k_node``, ``kt_node`` (penalty and stick stiffness in use,
#: N/mm), ``mu_node`` (friction coefficient), ``slip_wheel`` (n, 2) (stick history, N).
#:
#: Node-to-segment penalty per slave node: ``coef_seg`` (pressure penalty, N/mm^3),
#: ``k_seg``, ``kt_seg`` (penalty and stick stiffness, N/mm), ``k_master`` (the largest
#: penalty of a pair with the node as a master node, N/mm; inf: no limit), ``k_scale`` (hand-over
#: softening, <= 1), ``l_trib`` (tributary length, mm). A node holds up to ``masters``
#: pairs at once (a node squeezed between two bodies is held by both); each pair's state
#: has a row of the pair-state arrays, row ``i`` for node ``i``'s first master and row
#: ``n + i`` for its second (length ``2 n``): ``kt_used`` (stick stiffness at the last
#: contact, N/mm), ``last_pen`` (penetration at the last call, mm; -1 out of contact),
#: ``last_seg`` (the segment pressed at the last call; -1 out of contact), ``pen_off``
#: (force-free offset where a face first appeared, mm), ``e_pen_last`` (penalty energy of
#: the pair at the last call, mJ; 0 out of contact), ``slip_seg`` (2 n, 2) (stick history, N).
#:
#: Surfaces (:class:`~sandrepro.contact.surfaces.Segments`): ``seg_nodes``,
#: ``seg_active``, ``seg_fresh`` (faces that appeared at the last deletion), ``seg_excl``,
#: ``seg_side`` (the segments on the owner triangle's other edges,
#: :func:`~sandrepro.contact.surfaces.owner_edge_segments`; all -1 unless ``free_sides``),
#: ``seg_class``, ``seg_cohesive``, ``node_class``; class
#: tables ``contact_on``, ``mu_matrix``, ``k_class`` (penalty factor per class pair); glue
#: ``node_group`` (:func:`~sandrepro.contact.glue.glue_groups`), ``glue`` (direct partners,
#: :func:`~sandrepro.contact.glue.glue_partners`), ``coh_alive`` (intact cohesive elements).
#:
#: Numbers: ``capture``, ``ext_tol``, ``skin``, ``cell_size`` (mm, 0: automatic),
#: ``contact_damping`` (fraction of critical), ``pickup_depth`` (mm, inf: none; the
#: deepest jump of a pair's penetration taken without an offset) and ``masters`` (1 or 2:
#: the masters a node may press at once).
#:
#: Pair list (:mod:`sandrepro.contact.broad_phase`): ``node_mark``, ``cell_start``,
#: ``cell_fill``, ``cell_items``, ``seg_list``, ``seg_geom``, ``node_normal``,
#: ``slave_nodes``, ``busy_slaves`` (the slaves the force call visits, listed after each
#: build), ``pair_ptr``, ``pair_seg``, ``x_ref``, ``meta``, ``fmeta``.
ContactData = namedtuple(
    "ContactData",
    "wheel_nodes coef_node k_node kt_node mu_node slip_wheel "
    "coef_seg k_seg kt_seg k_master k_scale l_trib kt_used last_pen last_seg pen_off e_pen_last "
    "slip_seg "
    "seg_nodes seg_active seg_fresh seg_excl seg_side seg_class seg_cohesive node_class "
    "contact_on mu_matrix k_class node_group glue coh_alive "
    "capture ext_tol skin cell_size contact_damping pickup_depth masters "
    "node_mark cell_start cell_fill cell_items seg_list seg_geom node_normal slave_nodes "
    "busy_slaves pair_ptr pair_seg x_ref meta fmeta",
)


def _per_node(values, n: int, fill: float = 0.0) -> np.ndarray:
    """A float64 copy of ``values`` (n,), or ``fill`` everywhere when None."""
    if values is None:
        return np.full(n, fill)
    return np.array(values, dtype=np.float64).reshape(n)


def _wheel_fields(n: int, wheel_nodes, coef_node, mu_node, k_node, kt_node) -> dict:
    """The wheel-contact fields of :data:`ContactData` for ``n`` nodes."""
    return dict(
        wheel_nodes=np.array([] if wheel_nodes is None else wheel_nodes, dtype=np.int64),
        coef_node=_per_node(coef_node, n),
        k_node=_per_node(k_node, n),
        kt_node=_per_node(kt_node, n),
        mu_node=_per_node(mu_node, n),
        slip_wheel=np.zeros((n, 2)),
    )


#: Masters a node may press at once (rows of the pair-state arrays per node).
MAX_MASTERS = 2


def _segment_penalty_fields(n: int, coef_seg, k_seg, kt_seg, k_master) -> dict:
    """The node-to-segment penalty fields (per node) and the pair states (per node and
    master slot, :data:`MAX_MASTERS` rows per node), in their initial state."""
    rows = MAX_MASTERS * n
    return dict(
        coef_seg=_per_node(coef_seg, n),
        k_seg=_per_node(k_seg, n),
        kt_seg=_per_node(kt_seg, n),
        k_master=_per_node(k_master, n, np.inf),
        k_scale=np.ones(n),
        l_trib=np.zeros(n),
        kt_used=np.zeros(rows),
        last_pen=np.full(rows, -1.0),
        last_seg=np.full(rows, -1, np.int64),
        pen_off=np.zeros(rows),
        e_pen_last=np.zeros(rows),
        slip_seg=np.zeros((rows, 2)),
    )


def _surface_fields(segments: Segments, seg_active, node_class: np.ndarray,
                    free_sides: bool) -> dict:
    """The segment arrays and the node classes (``seg_side`` all -1 without ``free_sides``)."""
    if seg_active is None:
        seg_active = segments.active()
    return dict(
        seg_nodes=np.array(segments.nodes, dtype=np.int64),
        seg_active=np.array(seg_active, dtype=np.bool_),
        seg_fresh=np.zeros(segments.n, dtype=np.bool_),
        seg_excl=np.array(segments.excl, dtype=np.int64),
        seg_side=(owner_edge_segments(segments.nodes, segments.excl) if free_sides
                  else np.full((segments.n, 2), -1, np.int64)),
        seg_class=np.array(segments.cls, dtype=np.int64),
        seg_cohesive=np.array(segments.cohesive, dtype=np.int64),
        node_class=node_class,
    )


def _table_and_glue_fields(n: int, contact_on, mu_matrix, k_class, glue, n_cohesive) -> dict:
    """The class tables, glue groups and partners, and the intact cohesive elements."""
    contact_on = np.array(contact_on, dtype=np.bool_)
    return dict(
        contact_on=contact_on,
        mu_matrix=np.array(mu_matrix, dtype=np.float64),
        k_class=(np.ones(contact_on.shape) if k_class is None
                 else np.array(k_class, dtype=np.float64)),
        node_group=np.arange(n, dtype=np.int64),
        glue=(np.full((n, 2), -1, np.int64) if glue is None else np.array(glue, dtype=np.int64)),
        coh_alive=np.ones(n_cohesive, np.bool_),
    )


def _masters(masters) -> int:
    """``masters`` as an int in 1..:data:`MAX_MASTERS` (ValueError otherwise)."""
    m = int(masters)
    if m != masters or not 1 <= m <= MAX_MASTERS:
        raise ValueError(f"masters must be 1 or {MAX_MASTERS}, got {masters!r}")
    return m


def contact_data(
    *,
    node_class,
    segments: Segments,
    contact_on,
    mu_matrix,
    capture: float,
    ext_tol: float,
    skin: float,
    n_cohesive: int = 0,
    seg_active=None,
    glue=None,
    k_class=None,
    wheel_nodes=None,
    coef_node=None,
    mu_node=None,
    k_node=None,
    kt_node=None,
    coef_seg=None,
    k_seg=None,
    kt_seg=None,
    k_master=None,
    damping_ratio: float = 0.0,
    pickup_depth: float = np.inf,
    masters: int = MAX_MASTERS,
    free_sides: bool = False,
    cell_size: float = 0.0,
    pairs_per_node: int = 16,
    items_per_segment: int = 16,
    max_cells: int | None = None,
) -> ContactData:
    """The contact arrays of a model of ``len(node_class)`` nodes, in their initial state.

    Parameters
    ----------
    node_class : (n,) int
        Body class of each node (:data:`~sandrepro.contact.surfaces.CLASS_RAIL`, ...).
    segments : Segments
        The contact segments of all bodies (``Segments.empty()`` for the wheel alone).
    contact_on, mu_matrix : (n_class, n_class) bool, float
        Which classes contact and their friction coefficient, ``[node_class, seg_class]``.
    capture, ext_tol, skin : float
        mm: deepest penetration taken as contact, tolerance on a segment's extent, Verlet
        skin of the pair list.
    n_cohesive : int
        Cohesive elements of the model (all intact).
    seg_active : (n_seg,) bool, optional
        Active segments (default ``segments.active()``: the outer surfaces).
    glue : (n, 2) int, optional
        Direct glue partners (default none, -1).
    k_class : (n_class, n_class) float, optional
        Penalty factor per class pair (default 1).
    wheel_nodes : (m,) int, optional
        Nodes that may touch the wheel (default none).
    coef_node, mu_node, k_node, kt_node : (n,) float, optional
        Wheel contact: fixed penalty (N/mm), friction coefficient, penalty and stick
        stiffness in use (N/mm); default 0.
    coef_seg, k_seg, kt_seg : (n,) float, optional
        Node-to-segment: pressure penalty (N/mm^3), penalty and stick stiffness in use
        (N/mm); default 0.
    k_master : (n,) float, optional
        Largest penalty (N/mm) of a pair in which the node is a master node; default inf.
    damping_ratio : float
        Contact damping, a fraction of critical (wheel and segments).
    pickup_depth : float
        mm: a pair whose penetration grows by more than this in one call takes the jump as a
        force-free offset (:func:`~sandrepro.contact.node_to_segment.face_offset`); default
        inf (never).
    masters : int
        Masters a node may press at once: 2 (default), a node squeezed between two bodies
        is held by both; 1, the nearest only (the model before session 19).
    free_sides : bool
        Contact rule 6 (docs/contact.md): a node across a free face of a fragment face's
        triangle, beside that edge, does not press the face (``seg_side``); default False
        (``seg_side`` all -1: the rule never acts).
    cell_size : float
        Cell size of the pair search, mm; 0 picks it at each build.
    pairs_per_node, items_per_segment, max_cells : int
        Sizes of the pair-list arrays
        (:func:`~sandrepro.contact.broad_phase.pair_work_arrays`).

    The stick histories are zero, ``k_scale`` is 1, ``last_pen`` and ``last_seg`` are -1
    (out of contact),
    the glue groups are the nodes themselves.
    """
    node_class = np.array(node_class, dtype=np.int64)
    n = node_class.shape[0]
    return ContactData(
        **_wheel_fields(n, wheel_nodes, coef_node, mu_node, k_node, kt_node),
        **_segment_penalty_fields(n, coef_seg, k_seg, kt_seg, k_master),
        **_surface_fields(segments, seg_active, node_class, free_sides),
        **_table_and_glue_fields(n, contact_on, mu_matrix, k_class, glue, n_cohesive),
        capture=float(capture),
        ext_tol=float(ext_tol),
        skin=float(skin),
        cell_size=float(cell_size),
        contact_damping=float(damping_ratio),
        pickup_depth=float(pickup_depth),
        masters=_masters(masters),
        **pair_work_arrays(n, segments.n, pairs_per_node, items_per_segment, max_cells),
    )
