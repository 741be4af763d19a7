"""Two masters per node: a node squeezed between two bodies is held by both.

What the stiff-penalty runs showed (docs/contact.md, "Energy made at master switches"): with
one master per node, a fragment node pressing one face drifts unresisted into a face of
another body; when it changes master, its penalty energy jumps from 1/2 k p_1^2 to
1/2 k p_2^2 with no work done, and at 8 times the base penalty those jumps made 37 of the
40 mJ the energy balance gained over 30,000 steps of the 0.71 mm traction run. With a
second master the other face holds the node from the first contact on, and the penalty
energy follows the work of the contact forces. Units: mm, N, mJ.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_contact import Scene

from sandrepro import contact as C

K = 1.0e5  # N/mm, penalty of every slave
X_B = 0.03  # mm, the vertical face of body B


def corner_between_two_bodies():
    """Body A below y = 0 (face 0 -> 1, outward normal +y), body B right of x = X_B (face
    3 -> 4, outward normal -x), and a slave triangle 6, 7, 8 with its right-angle corner 6
    pointing into the notch between them (faces 7 -> 6, outward -y, and 6 -> 8, outward +x).
    Every body is a fragment (class 1); A and B do not move."""
    x = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, -1.0],        # A: face 0 -> 1, apex 2
                  [X_B, 1.0], [X_B, -1.0], [X_B + 1.0, 0.0],   # B: face 3 -> 4, apex 5
                  [0.0, 0.0], [-0.05, 0.0], [0.0, 0.05]])      # slave corner 6, then 7, 8
    seg = C.Segments(np.array([[0, 1], [3, 4], [7, 6], [6, 8], [8, 7]]),
                     np.array([[0, 1, 2], [3, 4, 5], [7, 6, 8], [6, 8, 7], [8, 7, 6]]),
                     np.ones(5, np.int64), np.full(5, -1))
    return x, seg


def corner_path():
    """Offsets (mm) of the slave triangle: 0.001 mm into A, then along x from 0.002 mm short
    of B to 0.003 mm into it, then up and out of A. Every contact begins and ends at a
    point of the path (the trapezoidal work is then exact for the linear springs)."""
    into_b = [(X_B - 0.002 + 0.0005 * j, -0.001) for j in range(11)]
    out_of_a = [(X_B + 0.003, -0.001 + 0.00025 * j) for j in range(1, 9)]
    return np.array(into_b + out_of_a)


def walk(masters):
    """Move the slave triangle along :func:`corner_path` quasi-statically (no velocity, no
    friction); returns the penalty energies (mJ), the work of the contact forces on the
    moving nodes (mJ, trapezoidal) and the pairs in contact, per point."""
    x, seg = corner_between_two_bodies()
    s = Scene(x, seg, np.ones(9, np.int64), k=K, capture=0.02,
              mu_matrix=np.zeros((2, 2)), masters=masters)
    slave0 = x[6:].copy()
    energy, work, active = [], [0.0], []
    f_old = None
    for p in corner_path():
        x_old = s.x[6:].copy()
        s.x[6:] = slave0 + p
        s.build()
        f, _, n_act = s.forces()
        energy.append(s.energies[0])
        active.append(n_act)
        if f_old is not None:
            work.append(work[-1] + float(np.sum(0.5 * (f_old + f[6:]) * (s.x[6:] - x_old))))
        f_old = f[6:].copy()
    return np.array(energy), np.array(work), np.array(active)


def test_a_node_squeezed_between_two_bodies_is_held_by_both():
    """0.001 mm into A and 0.003 mm into B: the corner node carries both springs, each at
    its depth, and both bodies' faces take the reaction."""
    x, seg = corner_between_two_bodies()
    s = Scene(x, seg, np.ones(9, np.int64), k=K, capture=0.02, mu_matrix=np.zeros((2, 2)))
    s.x[6:] += [X_B + 0.003, -0.001]
    s.build()
    f, pen, n_act = s.forces()
    n = s.x.shape[0]
    assert {int(s.cd.last_seg[6]), int(s.cd.last_seg[6 + n])} == {0, 1}
    np.testing.assert_allclose(f[6], [-K * 0.003, K * 0.001], rtol=1e-9)
    np.testing.assert_allclose(f[0] + f[1], [0.0, -K * (0.001 + 0.001)], rtol=1e-9)  # 6 and 7
    np.testing.assert_allclose(f[3] + f[4], [K * (0.003 + 0.003), 0.0], rtol=1e-9)  # 6 and 8
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-9)
    assert pen == pytest.approx(0.003, rel=1e-9)


def test_a_node_on_two_faces_of_one_surface_has_one_master():
    """The second master must not share a node with the first: a node pressed into a flat
    face made of two segments (0 -> 1 -> 2) at their common node gets one spring, not two."""
    x = np.array([[0.1, 0.0], [0.0, 0.0], [-0.1, 0.0], [0.0, -0.1],  # face 0 -> 1 -> 2, apex 3
                  [0.0, -0.002], [0.0, 0.05]])  # slave face 4 -> 5, node 4 0.002 mm in
    seg = C.Segments(np.array([[0, 1], [1, 2], [5, 4]]),
                     np.array([[0, 1, 3], [1, 2, 3], [5, 4, -1]]),
                     np.ones(3, np.int64), np.full(3, -1))
    s = Scene(x, seg, np.ones(6, np.int64), k=K, capture=0.02, mu_matrix=np.zeros((2, 2)))
    s.build()
    f, _, n_act = s.forces()
    assert n_act == 1
    np.testing.assert_allclose(f[4], [0.0, K * 0.002], rtol=1e-9)


@pytest.mark.parametrize("glued", [True, False])
def test_faces_meeting_at_glued_copies_of_a_vertex_are_one_surface(glued):
    """On an intact particle every triangle has its own copy of a vertex: faces 0 -> 1 and
    2 -> 3 meet at the copies 1 and 2. While a cohesive element glues them (one glue group)
    they are one surface and a node pressed in at the vertex gets one spring; once the
    element is gone (a crack) they are two, and the node wedged in the crack's mouth is held
    by both."""
    x = np.array([[0.1, 0.0], [0.0, 0.0], [0.0, 0.0], [-0.1, 0.0],  # 0 -> 1 and 2 -> 3 on y = 0
                  [0.05, -0.1], [-0.05, -0.1],                     # their apexes
                  [0.0, -0.002], [0.0, 0.05]])  # slave face 7 -> 6, node 6 0.002 mm in
    seg = C.Segments(np.array([[0, 1], [2, 3], [7, 6]]),
                     np.array([[0, 1, 4], [2, 3, 5], [7, 6, -1]]),
                     np.ones(3, np.int64), np.full(3, -1))
    s = Scene(x, seg, np.ones(8, np.int64), k=K, capture=0.02, mu_matrix=np.zeros((2, 2)))
    if glued:
        s.cd.node_group[2] = 1
    s.build()
    f, _, n_act = s.forces()
    assert n_act == (1 if glued else 2)
    np.testing.assert_allclose(f[6], [0.0, K * 0.002 * n_act], rtol=1e-9)


def test_the_penalty_energy_follows_the_work_with_two_masters_and_jumps_with_one():
    """Along the corner path the penalty energy equals minus the contact forces' work to
    round-off with two masters; with one, the node keeps A, sinks 0.003 mm into B unresisted
    and takes B's spring at that depth when it leaves A: 1/2 K 0.003^2 = 0.45 mJ from no
    work (the end energies: the corner and node 8 in B, 0.003 mm each)."""
    e2, w2, act2 = walk(2)
    assert act2.max() == 4  # the corner in both, node 7 in A, node 8 in B
    np.testing.assert_allclose(e2 - e2[0], -w2, atol=1e-12 * e2.max())
    e1, w1, _ = walk(1)
    gained = (e1[-1] - e1[0]) + w1[-1]
    assert gained == pytest.approx(0.5 * K * 0.003 ** 2, rel=1e-6)
    assert e1[-1] == pytest.approx(e2[-1], rel=1e-9) == 2 * 0.5 * K * 0.003 ** 2
