"""Zero-thickness cohesive elements on every interior edge of a triangle mesh.

Convention (COH2D4 node order, as Abaqus numbers it)
----------------------------------------------------
After insertion every triangle owns its three nodes (``3 * n_triangles`` nodes in
all, node ``3 t + k`` is corner ``k`` of triangle ``t``). An interior edge shared by
triangles A and B, which A traverses counter-clockwise as ``a -> b``, gets one
cohesive element with nodes

    ``[A's b, A's a, B's a, B's b]``

so nodes 1-2 are the *bottom* face (on triangle A), nodes 3-4 the *top* face (on
triangle B), node 3 sits on node 2 and node 4 on node 1, and the four nodes run
counter-clockwise around the (degenerate) quadrilateral. The face tangent is
``t = x2 - x1`` and the normal ``n = (-t_y, t_x) / |t|`` points from the bottom face
(triangle A) into the top face (triangle B). The opening is top minus bottom.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sandrepro.geometry.triangle_mesh import TriangleMeshCounts, orient_counterclockwise


@dataclass(frozen=True)
class CohesiveMesh(TriangleMeshCounts):
    """A particle mesh with cohesive elements on its interior edges.

    Attributes
    ----------
    nodes : (n_nodes, 2) float64, mm. Each triangle owns its three nodes.
    triangles : (n_triangles, 3) int64, counter-clockwise node indices (CPE3).
    cohesive : (n_cohesive, 4) int64, COH2D4 node order (module docstring).
    cohesive_triangles : (n_cohesive, 2) int64, triangle on the bottom and top face.
    triangle_particle : (n_triangles,) int64, particle index of each triangle.
    boundary_edges : (n_boundary, 2) int64, outer edges of each particle, ordered so
        that the particle lies on their left (counter-clockwise).
    """

    nodes: np.ndarray
    triangles: np.ndarray
    cohesive: np.ndarray
    cohesive_triangles: np.ndarray
    triangle_particle: np.ndarray
    boundary_edges: np.ndarray

    @property
    def n_cohesive(self) -> int:
        return int(self.cohesive.shape[0])

    @property
    def n_particles(self) -> int:
        return int(self.triangle_particle.max()) + 1 if self.n_triangles else 0


def insert_cohesive(
    nodes: np.ndarray,
    triangles: np.ndarray,
    triangle_particle: np.ndarray | None = None,
) -> CohesiveMesh:
    """Duplicate nodes and insert a cohesive element on every interior edge.

    One pass over the ``3 n`` triangle edges with a hash map keyed by the sorted
    node pair finds each edge's two triangles, so the cost is O(n). Edges whose
    two triangles belong to different particles get no cohesive element.

    Parameters
    ----------
    nodes : (n, 2) float, mm, a conforming triangle mesh (shared nodes).
    triangles : (m, 3) int, node indices; reordered to counter-clockwise here.
    triangle_particle : (m,) int, particle index per triangle; all zero if omitted.
    """
    nodes = np.asarray(nodes, dtype=np.float64)[:, :2]
    tri = orient_counterclockwise(nodes, triangles)
    n_tri = tri.shape[0]
    if triangle_particle is None:
        triangle_particle = np.zeros(n_tri, dtype=np.int64)
    triangle_particle = np.asarray(triangle_particle, dtype=np.int64)

    # Edge k of a triangle runs from corner k to corner (k + 1) % 3.
    a = tri.ravel()
    b = tri[:, [1, 2, 0]].ravel()
    n_nodes = np.int64(nodes.shape[0])
    keys = (np.minimum(a, b) * n_nodes + np.maximum(a, b)).tolist()
    first_owner: dict[int, int] = {}
    pairs_first: list[int] = []
    pairs_second: list[int] = []
    for half_edge, key in enumerate(keys):
        other = first_owner.pop(key, -1)
        if other < 0:
            first_owner[key] = half_edge
        else:
            pairs_first.append(other)
            pairs_second.append(half_edge)
    first = np.asarray(pairs_first, dtype=np.int64)
    second = np.asarray(pairs_second, dtype=np.int64)
    lonely = np.fromiter(first_owner.values(), dtype=np.int64, count=len(first_owner))

    tri_a, corner_a = first // 3, first % 3
    tri_b, corner_b = second // 3, second % 3
    same_particle = triangle_particle[tri_a] == triangle_particle[tri_b]
    # Edges between particles count as boundary edges of both.
    lonely = np.concatenate([lonely, first[~same_particle], second[~same_particle]])
    tri_a, corner_a = tri_a[same_particle], corner_a[same_particle]
    tri_b, corner_b = tri_b[same_particle], corner_b[same_particle]

    # Owned node of corner k of triangle t is 3 t + k.
    a_of_a = 3 * tri_a + corner_a  # A's copy of a
    b_of_a = 3 * tri_a + (corner_a + 1) % 3  # A's copy of b
    # B traverses the edge as b -> a: its corner_b is b, corner_b + 1 is a.
    b_of_b = 3 * tri_b + corner_b
    a_of_b = 3 * tri_b + (corner_b + 1) % 3
    cohesive = np.stack([b_of_a, a_of_a, a_of_b, b_of_b], axis=1)

    owned_nodes = nodes[tri.ravel()]
    owned_tri = np.arange(3 * n_tri, dtype=np.int64).reshape(n_tri, 3)
    lt, lc = lonely // 3, lonely % 3
    boundary = np.stack([3 * lt + lc, 3 * lt + (lc + 1) % 3], axis=1)
    return CohesiveMesh(
        nodes=owned_nodes,
        triangles=owned_tri,
        cohesive=cohesive.astype(np.int64),
        cohesive_triangles=np.stack([tri_a, tri_b], axis=1).astype(np.int64),
        triangle_particle=triangle_particle.copy(),
        boundary_edges=boundary.astype(np.int64),
    )


def cohesive_normals(nodes: np.ndarray, cohesive: np.ndarray) -> np.ndarray:
    """Unit normals (n_cohesive, 2) of the bottom faces, pointing to the top face."""
    t = nodes[cohesive[:, 1]] - nodes[cohesive[:, 0]]
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    return n / np.linalg.norm(n, axis=1, keepdims=True)
