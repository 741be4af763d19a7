"""The contact surfaces of the bodies: segments, their body classes and the class tables.

A segment ``a -> b`` has the solid on its left: unit tangent ``e = (x_b - x_a) / L``,
outward normal ``n = (e_y, -e_x)``. Every node and segment has a body class
(:data:`CLASS_RAIL`, :data:`CLASS_PARTICLE`); the class tables say which classes touch
(``contact_on[node_class, seg_class]``) and with which friction coefficient
(``mu_matrix``). Lengths in mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sandrepro.contact.glue import update_segment_active
from sandrepro.geometry.cohesive_insertion import CohesiveMesh

CLASS_RAIL = 0
CLASS_PARTICLE = 1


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
    def empty() -> Segments:
        """No segments (a model with the wheel contact only)."""
        return Segments(np.zeros((0, 2), np.int64), np.zeros((0, 3), np.int64),
                        np.zeros(0, np.int64), np.zeros(0, np.int64))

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


def owner_edge_segments(nodes: np.ndarray, excl: np.ndarray) -> np.ndarray:
    """The segments on the owner triangle's other two edges of each segment, (n_seg, 2) int64.

    For ``s = a -> b`` with opposite vertex ``c`` (``excl[s, 2]``): the segment ``b -> c``
    (the edge at ``b``) and ``c -> a`` (the edge at ``a``), the triangle's own edges being
    counter-clockwise in it like ``s``; -1 where there is none (the rail, or an edge that is
    not a segment).
    """
    nodes = np.asarray(nodes, np.int64)
    excl = np.asarray(excl, np.int64)
    index = {(int(a), int(b)): k for k, (a, b) in enumerate(nodes)}
    side = np.full((nodes.shape[0], 2), -1, np.int64)
    for k, (a, b, c) in enumerate(excl):
        if c >= 0:
            side[k, 0] = index.get((int(b), int(c)), -1)
            side[k, 1] = index.get((int(c), int(a)), -1)
    return side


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
