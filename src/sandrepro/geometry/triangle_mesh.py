"""What every triangle mesh of the package shares: orientation and node/triangle counts.

Used by the particle meshes with cohesive elements
(:class:`sandrepro.geometry.cohesive_insertion.CohesiveMesh`) and the rail mesh
(:class:`sandrepro.geometry.rail.RailMesh`). Lengths are in mm.
"""

from __future__ import annotations

import numpy as np


class TriangleMeshCounts:
    """``n_nodes`` and ``n_triangles`` of a mesh with ``nodes`` (n, 2) and ``triangles`` (m, 3)."""

    nodes: np.ndarray
    triangles: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])


def orient_counterclockwise(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Return ``triangles`` with every row reordered to positive (counter-clockwise) area."""
    tri = np.array(triangles, dtype=np.int64, copy=True)
    p = nodes[tri]
    cross = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 2, 0] - p[:, 0, 0]) * (
        p[:, 1, 1] - p[:, 0, 1]
    )
    flip = cross < 0
    tri[flip, 1], tri[flip, 2] = tri[flip, 2].copy(), tri[flip, 1].copy()
    return tri
