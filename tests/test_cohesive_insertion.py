"""Invariants of cohesive insertion: one element per interior edge, owned nodes, orientation."""

import time

import numpy as np
import pytest

from sandrepro.config import ParticleAxes
from sandrepro.geometry.cohesive_insertion import cohesive_normals, insert_cohesive
from sandrepro.geometry.particles import (
    mesh_ellipse,
    mesh_particles,
    particle_centres,
)


@pytest.fixture(scope="module")
def disc():
    nodes, tri = mesh_ellipse(2.0, 2.0, 0.1)
    return nodes, tri, insert_cohesive(nodes, tri)


def _interior_edge_count(tri):
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int((counts == 2).sum()), int((counts == 1).sum())


def test_one_cohesive_element_per_interior_edge(disc):
    nodes, tri, m = disc
    interior, boundary = _interior_edge_count(tri)
    assert m.n_cohesive == interior
    assert m.boundary_edges.shape[0] == boundary
    keys = np.sort(m.cohesive_triangles, axis=1)
    assert np.unique(keys, axis=0).shape[0] == m.n_cohesive


def test_each_triangle_owns_three_nodes(disc):
    _, tri, m = disc
    assert m.n_nodes == 3 * tri.shape[0]
    np.testing.assert_array_equal(np.bincount(m.triangles.ravel()), np.ones(m.n_nodes))


def test_cohesive_elements_start_with_zero_opening(disc):
    _, _, m = disc
    x = m.nodes
    c = m.cohesive
    np.testing.assert_array_equal(x[c[:, 0]], x[c[:, 3]])  # node 4 on node 1
    np.testing.assert_array_equal(x[c[:, 1]], x[c[:, 2]])  # node 3 on node 2


def test_cohesive_normal_points_from_bottom_into_top_triangle(disc):
    _, _, m = disc
    n = cohesive_normals(m.nodes, m.cohesive)
    mid = 0.5 * (m.nodes[m.cohesive[:, 0]] + m.nodes[m.cohesive[:, 1]])
    cen = m.nodes[m.triangles].mean(axis=1)
    to_top = np.einsum("ij,ij->i", cen[m.cohesive_triangles[:, 1]] - mid, n)
    to_bottom = np.einsum("ij,ij->i", cen[m.cohesive_triangles[:, 0]] - mid, n)
    assert to_top.min() > 0 and to_bottom.max() < 0
    # Bottom nodes belong to the bottom triangle, top nodes to the top triangle.
    owner = m.cohesive // 3
    np.testing.assert_array_equal(owner[:, :2], np.repeat(m.cohesive_triangles[:, :1], 2, 1))
    np.testing.assert_array_equal(owner[:, 2:], np.repeat(m.cohesive_triangles[:, 1:], 2, 1))


def test_triangles_are_counterclockwise(disc):
    _, _, m = disc
    p = m.nodes[m.triangles]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert area.min() > 0
    assert area.sum() == pytest.approx(np.pi, rel=0.01)  # 2 mm disc


def test_no_cohesive_element_between_particles():
    specs = [ParticleAxes(1.0, 1.0)] * 3
    m = mesh_particles(specs, particle_centres(specs, 55.0, 1.0))
    owner = m.triangle_particle[m.cohesive_triangles]
    assert np.all(owner[:, 0] == owner[:, 1])
    # Even if two particles shared nodes, insertion keeps them apart.
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    tri = np.array([[0, 1, 2], [1, 3, 2]])
    assert insert_cohesive(nodes, tri, np.array([0, 1])).n_cohesive == 0
    assert insert_cohesive(nodes, tri, np.array([0, 0])).n_cohesive == 1


def test_insertion_into_20000_triangles_takes_under_2_s():
    nodes, tri = mesh_ellipse(10.6, 10.6, 0.1, boundary_seed_factor=1.0)
    assert tri.shape[0] > 20000
    insert_cohesive(nodes[:100], tri[:10] % 100)  # warm-up
    t0 = time.perf_counter()
    m = insert_cohesive(nodes, tri)
    elapsed = time.perf_counter() - t0
    assert elapsed < 2.0, elapsed
    assert m.n_cohesive == _interior_edge_count(tri)[0]
