"""A pressed pair keeps its master: the rules that stop particle nodes going through the rail.

What a full 0.71 mm run showed (docs/contact.md, "Particle nodes through the rail"): a corner
pressed at 218 N lost its pair when its node normal turned past the perpendicular of its
master (facing test), was thrown, and every step of its fall into the rail became a
force-free pick-up offset; two fragment corners pressed together switched faces at every
step; a node past a convex corner read as behind the extended face; a pair carrying an offset
was dropped at the capture depth while still loaded. Each test below fails with its rule
taken out. Units: mm, N, s.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_contact import Scene, block_on_rail

from sandrepro import contact as C

K = 1.0e5  # N/mm, penalty of every slave


def face_and_corner(slave_tip):
    """A particle face 0 -> 1 on y = 0 (its triangle 0, 1, 2 above: outward normal -y) and a
    slave face 3 -> 4 whose node 3 is 0.003 mm inside it; ``slave_tip`` places node 4, so the
    slave normal (that of 3 -> 4) faces the master or turns past its perpendicular."""
    x = np.array([[0.0, 0.0], [0.1, 0.0], [0.05, 0.08], [0.05, 0.003], slave_tip])
    seg = C.Segments(np.array([[0, 1], [3, 4]]), np.array([[0, 1, 2], [3, 4, -1]]),
                     np.array([1, 1]), np.array([-1, -1]))
    return x, seg


FACING = [0.04, -0.01]  # slave normal (-0.79, 0.61): faces the master (normal -y)
TURNED = [0.06, -0.007]  # slave normal (-0.71, -0.71): turned past the perpendicular


def test_a_pressed_pair_survives_its_slave_normal_turning_past_the_perpendicular():
    x, seg = face_and_corner(TURNED)
    fresh = Scene(x, seg, np.ones(5, np.int64), k=K, capture=0.02)
    fresh.build()
    assert fresh.forces()[2] == 0  # a new pair needs the surfaces to face each other
    x, seg = face_and_corner(FACING)
    s = Scene(x, seg, np.ones(5, np.int64), k=K, capture=0.02)
    s.build()
    f, pen, n_act = s.forces()
    assert n_act == 1 and pen == pytest.approx(0.003, abs=1e-15)
    s.x[4] = TURNED  # the corner turns while pressed: the pair holds its force
    f, pen, n_act = s.forces()
    assert n_act == 1 and s.cd.last_seg[3] == 0
    np.testing.assert_allclose(f[3], [0.0, -K * 0.003], rtol=1e-12)


def corner_scene():
    """Square corner of a particle at the origin (solid in x < 0, y < 0): right face 2 -> 1
    (normal +x) and top face 1 -> 0 (normal +y); slave face 3 -> 4."""
    x = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, -1.0], [-0.003, -0.01], [-0.003, -0.5]])
    e = np.array([[2, 1], [1, 0], [3, 4]])
    seg = C.Segments(e, np.concatenate([e, -np.ones((3, 1), np.int64)], 1),
                     np.ones(3, np.int64), -np.ones(3, np.int64))
    return Scene(x, seg, np.ones(5, np.int64), capture=0.02, k=K)


def test_a_node_at_a_corner_keeps_the_face_it_pressed_until_that_face_lets_it_go():
    s = corner_scene()
    s.build()
    f, pen, _ = s.forces()
    np.testing.assert_allclose(f[3], [K * 0.003, 0.0], rtol=1e-9)  # right face, nearest
    s.x[3:5] = [[-0.01, -0.006], [-0.01, -0.5]]  # nearer the top face (0.006) than the right
    f, pen, _ = s.forces()
    assert s.cd.last_seg[3] == 0  # kept: the right face
    np.testing.assert_allclose(f[3], [K * 0.01, 0.0], rtol=1e-9)
    fresh = corner_scene()
    fresh.x[3:5] = [[-0.01, -0.006], [-0.01, -0.5]]
    fresh.build()
    f, _, _ = fresh.forces()
    np.testing.assert_allclose(f[3], [0.0, K * 0.006], rtol=1e-9)  # a new pair: the nearest
    s.x[3:5] = [[-0.03, -0.006], [-0.03, -0.5]]  # past the right face's capture depth
    f, _, _ = s.forces()
    assert s.cd.last_seg[3] == 1
    np.testing.assert_allclose(f[3], [0.0, K * 0.006], rtol=1e-9)


@pytest.mark.parametrize("vertex, tip, in_contact", [
    ([0.05, 0.08], [0.104, 0.002], False),  # acute corner: the node is outside the triangle
    ([0.2, 0.08], [0.102, 0.004], True),  # obtuse corner: inside the triangle's edge at b
    ([0.2, 0.08], [0.101, 0.003], True),
    ([0.2, 0.08], [0.102, 0.001], False),  # ... and just outside it
])
def test_a_node_past_a_face_end_counts_only_inside_the_face_triangle(vertex, tip, in_contact):
    """Past the end b of face a -> b (within the extent tolerance) and behind its line, a
    node is in contact only on the inner side of the triangle's edge b -> c. One pass:
    the slave body (class 0) against the particle face (class 1)."""
    x = np.array([[0.0, 0.0], [0.1, 0.0], vertex, tip, [tip[0] - 0.01, tip[1] - 0.013]])
    seg = C.Segments(np.array([[0, 1], [3, 4]]), np.array([[0, 1, 2], [3, 4, -1]]),
                     np.array([1, 0]), np.array([-1, -1]))
    one_pass = np.array([[False, True], [False, False]])
    s = Scene(x, seg, np.array([1, 1, 1, 0, 0]), k=K, capture=0.02, ext_tol=0.005,
              contact_on=one_pass)
    s.build()
    f, pen, n_act = s.forces()
    assert n_act == int(in_contact)
    if in_contact:
        np.testing.assert_allclose(f[3], [0.0, -K * tip[1]], rtol=1e-9)


@pytest.mark.parametrize("speed, force", [(0.0, 0.0), (3.0e5, K * 0.003)])
def test_a_node_moving_into_the_rail_meets_its_full_penalty_however_fast(speed, force):
    """A block node found 0.003 mm in the rail, deeper than the pick-up depth (0.001 mm),
    that did not touch it the step before: at rest (a jump of geometry) the depth is a
    force-free zero; moving in at 0.003 mm per step (300 m/s at 1e-8 s) it is the step's
    motion and meets the penalty k 0.003 (an offset let a node at 1 km/s pass through)."""
    one_pass = np.array([[False, False], [True, False]])  # block nodes on the rail only
    x, seg, cls = block_on_rail(-0.003)
    s = Scene(x, seg, cls, k=K, capture=0.02, contact_on=one_pass, pickup_depth=0.001,
              mu_matrix=np.zeros((2, 2)))
    s.build()
    v = np.zeros_like(s.x)
    v[2:, 1] = -speed  # mm/s, into the rail
    f, pen, n_act = s.forces(v=v, dt=1e-8)
    assert n_act == 2 and pen == pytest.approx(0.003, abs=1e-15)
    np.testing.assert_allclose(f[2:, 1], force, rtol=1e-9, atol=1e-9)


def test_a_pair_with_a_force_free_zero_is_held_to_the_capture_depth_past_its_zero():
    """A corner picked up 0.019 mm inside a face (the zero of its pair) and pressed to
    0.038 mm, past the capture depth (0.02 mm) but 0.019 mm past its zero, keeps its pair
    and the force k 0.019, also after a rebuild of the pair list, whose search radius
    (capture + extent tolerance + skin = 0.035 mm) no longer reaches it; a node found at
    0.038 mm is no contact."""
    x, seg = face_and_corner(FACING)
    x[3, 1] = 0.019
    s = Scene(x, seg, np.ones(5, np.int64), k=K, capture=0.02, ext_tol=0.005, skin=0.01,
              pickup_depth=0.001)
    s.build()
    f, pen, _ = s.forces()
    np.testing.assert_allclose(f[3], 0.0, atol=1e-9)
    assert s.cd.pen_off[3] == pytest.approx(0.019, abs=1e-15)
    for y in np.linspace(0.019, 0.038, 39)[1:]:  # 0.0005 mm per call: no new offset
        s.x[3, 1] = y
        f, pen, n_act = s.forces()
    assert n_act == 1 and pen == pytest.approx(0.038, abs=1e-12)
    np.testing.assert_allclose(f[3], [0.0, -K * 0.019], rtol=1e-9)
    s.build()
    assert not {p for p in s.pair_set() if p[0] == 3}  # the rebuilt list: no pair of node 3
    f, pen, n_act = s.forces()
    assert n_act == 1
    np.testing.assert_allclose(f[3], [0.0, -K * 0.019], rtol=1e-9)
    fresh = Scene(s.x, seg, np.ones(5, np.int64), k=K, capture=0.02, pickup_depth=0.001)
    fresh.build()
    assert fresh.forces()[2] == 0


@pytest.mark.parametrize("masters", [1, 2])
def test_a_kept_fragment_face_gives_way_to_the_rail(masters):
    """A fragment node pressed into a fragment face keeps it against other fragment faces,
    but once the rail holds it too the rail (a half-space) ranks first; with two masters the
    fragment face holds it as well (its second), with one it lets go."""
    x = np.array([[1.0, 0.0], [-1.0, 0.0],  # rail segment 0 -> 1 on y = 0, rail below
                  [-0.05, 0.003], [0.05, 0.003], [0.0, -0.08],  # a fragment below it
                  [0.0, 0.001], [0.0, 0.1]])  # node 5 on a face 5 -> 6
    seg = C.Segments.concatenate([
        C.rail_segments(np.array([[0, 1]])),
        C.Segments(np.array([[3, 2], [5, 6]]), np.array([[3, 2, 4], [5, 6, -1]]),
                   np.array([1, 1]), np.array([-1, -1])),
    ])
    s = Scene(x, seg, np.array([0, 0, 1, 1, 1, 1, 1]), k=K, capture=0.02,
              mu_matrix=np.zeros((2, 2)), masters=masters)
    s.build()
    s.forces()
    assert s.cd.last_seg[5] == 1  # the fragment face 3 -> 2 (the rail is 0.001 mm away)
    s.x[5, 1] = -0.001  # now 0.001 mm into the rail, 0.004 mm into the fragment face
    s.build()
    f, pen, n_act = s.forces()
    assert s.cd.last_seg[5] == 0
    if masters == 1:
        np.testing.assert_allclose(f[5], [0.0, K * 0.001], rtol=1e-9)
    else:  # the face it pressed goes on as its second master, with its state
        assert s.cd.last_seg[5 + 7] == 1 and n_act == 2
        np.testing.assert_allclose(f[5], [0.0, K * (0.001 + 0.004)], rtol=1e-9)



@pytest.mark.parametrize("speed", [0.0, 3.0e5])
def test_a_node_jumping_into_a_fragment_face_gets_a_force_free_zero_however_it_moves(speed):
    """On a fragment face the whole jump past the pick-up depth is the pair's zero, moving or
    not (the approach rule is for the rail only: on every pair it stopped the full braking
    run, docs/contact.md)."""
    x, seg = face_and_corner(FACING)
    s = Scene(x, seg, np.ones(5, np.int64), k=K, capture=0.02, pickup_depth=0.001,
              mu_matrix=np.zeros((2, 2)))
    s.build()
    v = np.zeros_like(s.x)
    v[3, 1] = speed  # mm/s, up into the face (its solid is above it)
    f, pen, n_act = s.forces(v=v, dt=1e-8)
    assert n_act == 1 and pen == pytest.approx(0.003, abs=1e-15)
    np.testing.assert_allclose(f[3], 0.0, atol=1e-9)
    assert s.cd.pen_off[3] == pytest.approx(0.003, abs=1e-15)


def test_a_loaded_pair_books_the_work_over_the_offset_it_takes():
    """A pressed pair whose penetration jumps past the pick-up depth takes the jump as offset
    (its force stays): its normal force did the work k pen (jump) over it, which no penalty
    energy holds. It is booked as dissipation and counted in FMETA_OFFSET_WORK (on the full
    0.71 mm braking run this was 243 of the 282 mJ the balance lost between 80 and 82.2 mm;
    docs/contact.md). Trapezoidal on the force before and after: here both k 0.001."""
    x, seg = face_and_corner(FACING)
    x[3, 1] = 0.001 - 1e-4  # 0.0009 mm inside: picked up below the pick-up depth, loaded
    s = Scene(x, seg, np.ones(5, np.int64), k=K, capture=0.02, pickup_depth=0.001,
              mu_matrix=np.zeros((2, 2)))
    s.build()
    f, pen, n_act = s.forces()
    assert n_act == 1 and s.cd.pen_off[3] == 0.0
    np.testing.assert_allclose(f[3], [0.0, -K * 0.0009], rtol=1e-12)
    assert s.energies[2] == 0.0 and s.cd.fmeta[C.FMETA_OFFSET_WORK] == 0.0
    s.x[3, 1] = 0.0009 + 0.004  # a jump of 0.004 mm: offset, the force stays
    f, pen, n_act = s.forces()
    assert s.cd.pen_off[3] == pytest.approx(0.004, rel=1e-12)
    np.testing.assert_allclose(f[3], [0.0, -K * 0.0009], rtol=1e-9)
    w = K * 0.0009 * 0.004  # mJ
    assert s.cd.fmeta[C.FMETA_OFFSET_WORK] == pytest.approx(w, rel=1e-9)
    assert s.energies[2] == pytest.approx(w, rel=1e-9)
    s.x[3, 1] = 0.0009 + 0.004 + 0.0005  # a gain below the pick-up depth: penalty, no booking
    s.forces()
    assert s.cd.fmeta[C.FMETA_OFFSET_WORK] == pytest.approx(w, rel=1e-9)
