"""Fragments of the particles: connected triangles through intact cohesive elements.
"""

from __future__ import annotations

import numba
import numpy as np

from sandrepro import contact as ct
from sandrepro.wheel_rail.setup import WheelRailSetup


@numba.njit(cache=True)
def triangle_fragments(n_triangles, cohesive_triangles, alive):
    """Fragment label of each triangle: groups joined by intact cohesive elements.

    ``cohesive_triangles`` (k, 2) holds the two triangles (0-based among the
    ``n_triangles``) each cohesive element joins, ``alive`` (k,) whether it is
    intact. Returns labels 0..n_fragments-1 in order of first appearance.
    """
    parent = np.arange(n_triangles)
    for e in range(cohesive_triangles.shape[0]):
        if alive[e]:
            ct.join_sets(parent, cohesive_triangles[e, 0], cohesive_triangles[e, 1])
    labels = np.full(n_triangles, -1, np.int64)
    root_label = np.full(n_triangles, -1, np.int64)
    n = 0
    for t in range(n_triangles):
        r = ct.find_root(parent, t)
        if root_label[r] < 0:
            root_label[r] = n
            n += 1
        labels[t] = root_label[r]
    return labels


def fragments(setup: WheelRailSetup) -> tuple[int, np.ndarray]:
    """Number of fragments and the fragment label of each particle triangle.

    A fragment is a group of triangles still joined by intact cohesive elements (so a
    multi-particle case starts with one fragment per particle).
    """
    n_tri = setup.particle_triangles.shape[0]
    if n_tri == 0:
        return 0, np.zeros(0, np.int64)
    sv = setup.solver
    pairs = np.asarray(sv.model.cohesive_triangles, np.int64) - setup.n_rail_triangles
    alive = sv.cohesive_in_model_order(setup.cd.coh_alive.copy())
    labels = triangle_fragments(n_tri, pairs, alive)
    return int(labels.max()) + 1, labels
