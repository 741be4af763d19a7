"""Penalty contact: wheel-node and node-to-segment kernels, friction, broad phase.

Units: mm, N, MPa, t, s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sandrepro import contact as C
from sandrepro.geometry.cohesive_insertion import insert_cohesive
from sandrepro.solver.solver import spring_stable_dt

ON, MU = C.default_class_tables(0.5)


# ----------------------------------------------------------------------- helpers
def wheel_call(x, v, nodes, centre, radius, wv, omega, k, kt, mu, slip, dt, mass=None,
               damping=0.0, node_class=C.CLASS_PARTICLE):
    """The wheel's forces on particle nodes (``node_class``: the class of every node)."""
    n = x.shape[0]
    force = np.zeros((n, 2))
    wf = np.zeros(3)
    cd = C.contact_data(
        node_class=np.full(n, node_class, np.int64), segments=C.Segments.empty(), contact_on=ON,
        mu_matrix=MU, capture=0.0, ext_tol=0.0, skin=0.0, wheel_nodes=nodes, k_node=k,
        kt_node=kt, mu_node=mu, damping_ratio=damping,
    )._replace(slip_wheel=slip)  # the caller's history array, updated in place
    pen, n_act, *energies = C.wheel_contact_forces(
        x,
        v,
        float(dt),
        cd,
        np.asarray(centre, float),
        float(radius),
        np.asarray(wv, float),
        float(omega),
        force,
        wf,
        np.ones(n) if mass is None else mass,
    )
    wheel_call.energies = energies
    return force, wf, pen, n_act


class Scene:
    """A node-to-segment problem: positions, masses and its contact data, with build and
    force calls."""

    def __init__(self, x, seg: C.Segments, node_class, active=None, group=None, k=1.0e5,
                 kt=1.0e4, capture=0.02, ext_tol=0.005, skin=0.01, contact_on=ON, mu_matrix=MU,
                 **options):
        self.x = np.ascontiguousarray(x, dtype=np.float64)
        n = self.x.shape[0]
        self.seg = seg
        self.cd = C.contact_data(
            node_class=node_class, segments=seg, contact_on=contact_on, mu_matrix=mu_matrix,
            capture=capture, ext_tol=ext_tol, skin=skin,
            seg_active=np.ones(seg.n, np.bool_) if active is None else active,
            glue=group,  # direct glue partners (C.glue_partners), -1 where none
            k_seg=np.full(n, float(k)), kt_seg=np.full(n, float(kt)), **options,
        )
        self.mass = np.ones(n)

    def set(self, **fields):
        """Replace fields of the contact data (class tables, damping, capture)."""
        self.cd = self.cd._replace(**fields)

    @property
    def radius(self):
        return C.pair_radius(self.cd.capture, self.cd.ext_tol, self.cd.skin)

    def build(self, cell_size=0.0):
        self.set(cell_size=float(cell_size))
        n, self.cd = C.build_pairs_grow(self.x, self.cd)
        return n

    def forces(self, v=None, dt=1e-8):
        v = np.zeros_like(self.x) if v is None else v
        force = np.zeros_like(self.x)
        pen, n_act, *self.energies = C.segment_contact_forces(
            self.x, v, float(dt), self.cd, force, self.mass
        )
        return force, pen, n_act

    def pair_set(self):
        cd = self.cd
        out = set()
        for kk in range(cd.meta[C.META_N_SLAVES]):
            i = int(cd.slave_nodes[kk])
            for q in range(cd.pair_ptr[kk], cd.pair_ptr[kk + 1]):
                out.add((i, int(cd.pair_seg[q])))
        return out


def brute_force_pairs(x, seg: C.Segments, active, node_class, contact_on, group, radius):
    """Reference: every (slave node, active segment) pair within ``radius``, by a double loop.

    A numpy prefilter (generous margin) limits the exact test, done with the same
    distance function as the kernel, to the near pairs.
    """
    ids = np.flatnonzero(active)
    sn = seg.nodes[ids]
    slaves = np.unique(sn)
    a, b = x[sn[:, 0]], x[sn[:, 1]]
    t = b - a
    out = set()
    for i in slaves:
        d = x[i] - a
        u = np.clip(np.einsum("ij,ij->i", d, t) / np.einsum("ij,ij->i", t, t), 0, 1)
        near = np.flatnonzero(np.linalg.norm(d - u[:, None] * t, axis=1) <= radius + 1e-9)
        for m in near:
            s = ids[m]
            if not C.within_distance(
                x[i, 0], x[i, 1], a[m, 0], a[m, 1], b[m, 0], b[m, 1], radius * radius
            ):
                continue
            if not contact_on[node_class[i], seg.cls[s]]:
                continue
            if any(j >= 0 and (j == i or j in group[i]) for j in seg.excl[s]):
                continue
            out.add((int(i), int(s)))
    return out


def ring(center, radius, n, rng=None, noise=0.0):
    """Counter-clockwise polygon vertices (solid inside, on the left of every edge)."""
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    if rng is not None:
        th = th + rng.uniform(-0.3, 0.3, n) * (2 * np.pi / n)
    r = radius * (1.0 + (rng.uniform(-noise, noise, n) if rng is not None else 0.0))
    return np.stack([center[0] + r * np.cos(th), center[1] + r * np.sin(th)], 1)


def polygons_scene(centres, radius, spacing, rng, noise=0.0, rail=None):
    """Closed polygons (class 1) and an optional rail line (class 0) as one Segments set."""
    xs, parts, cls = [], [], []
    off = 0
    for c in centres:
        n = max(8, int(round(2 * np.pi * radius / spacing)))
        p = ring(c, radius, n, rng, noise)
        e = np.stack([np.arange(n), (np.arange(n) + 1) % n], 1) + off
        parts.append(
            C.Segments(
                e,
                np.concatenate([e, -np.ones((n, 1), np.int64)], 1),
                np.ones(n, np.int64),
                -np.ones(n, np.int64),
            )
        )
        xs.append(p)
        cls.append(np.ones(n, np.int64))
        off += n
    if rail is not None:
        x0, x1 = rail
        n = int(round((x1 - x0) / spacing)) + 1
        p = np.stack([np.linspace(x1, x0, n), np.zeros(n)], 1)  # right to left: rail below
        e = np.stack([np.arange(n - 1), np.arange(1, n)], 1)
        parts.append(C.rail_segments(e, off))
        xs.append(p)
        cls.append(np.zeros(n, np.int64))
    return np.vstack(xs), C.Segments.concatenate(parts), np.concatenate(cls)


def two_node_rail(half_length=1.0):
    """A fixed rail segment on y = 0 from x = +L to -L (rail below, normal +y)."""
    return np.array([[half_length, 0.0], [-half_length, 0.0]])


def block_on_rail(y_block, width=0.1, half_length=1.0):
    """Nodes 0, 1: rail segment; nodes 2, 3: bottom face of a block (solid above)."""
    x = np.vstack([two_node_rail(half_length), [[-0.5 * width, y_block], [0.5 * width, y_block]]])
    seg = C.Segments.concatenate(
        [
            C.rail_segments(np.array([[0, 1]])),
            C.Segments(np.array([[2, 3]]), np.array([[2, 3, -1]]), np.array([1]), np.array([-1])),
        ]
    )
    return x, seg, np.array([0, 0, 1, 1])


def moments(x, f):
    return np.sum(x[:, 0] * f[:, 1] - x[:, 1] * f[:, 0])


# ------------------------------------------------------------------------- wheel
def test_node_inside_wheel_gets_normal_penalty_force():
    radius, centre = 500.0, np.array([0.3, 500.0 - 0.004])
    phi = -0.5 * np.pi + 0.01
    gap = -0.002
    x = np.array([centre + (radius + gap) * np.array([np.cos(phi), np.sin(phi)]), [5.0, -1.0]])
    k = np.array([7.0e4, 7.0e4])
    f, wf, pen, n_act = wheel_call(
        x,
        np.zeros((2, 2)),
        [0, 1],
        centre,
        radius,
        [0, 0],
        0.0,
        k,
        np.zeros(2),
        np.zeros(2),
        np.zeros((2, 2)),
        1e-8,
    )
    n = (x[0] - centre) / np.linalg.norm(x[0] - centre)
    np.testing.assert_allclose(f[0], 7.0e4 * 0.002 * n, rtol=1e-9, atol=0)
    assert n_act == 1 and np.all(f[1] == 0.0)
    assert pen == pytest.approx(0.002, rel=1e-9)
    # Reaction on the wheel: equal and opposite, and radial so no moment about the centre.
    np.testing.assert_allclose(wf[:2], -f[0], rtol=1e-15)
    assert abs(wf[2]) <= 1e-12 * radius * np.linalg.norm(f[0])


def test_wheel_reaction_and_moment_balance_a_frictional_contact_exactly():
    rng = np.random.default_rng(1)
    radius, centre = 500.0, np.array([2.0, 499.99])
    phi = -0.5 * np.pi + rng.uniform(-0.02, 0.02, 30)
    d = radius - rng.uniform(0.0, 0.005, 30)
    x = centre + d[:, None] * np.stack([np.cos(phi), np.sin(phi)], 1)
    v = rng.normal(0, 1e3, (30, 2))
    f, wf, _, n_act = wheel_call(
        x,
        v,
        np.arange(30),
        centre,
        radius,
        [1e4, 0.0],
        -20.0,
        np.full(30, 1e5),
        np.full(30, 1e4),
        np.full(30, 0.5),
        rng.normal(0, 10, (30, 2)),
        1e-8,
    )
    assert n_act == 30
    scale = np.abs(f).sum()
    np.testing.assert_allclose(wf[:2], -f.sum(0), rtol=0, atol=1e-13 * scale)
    # Angular momentum about the origin: nodes' moments + wheel force at c + wheel moment = 0.
    total = moments(x, f) + (centre[0] * wf[1] - centre[1] * wf[0]) + wf[2]
    assert abs(total) <= 1e-12 * scale * (radius + np.abs(x).max())
    assert np.any(np.abs(wf[2]) > 1.0)  # friction does make a moment


def test_sticking_then_sliding_friction_caps_at_mu_times_normal():
    """Stick spring k_t until mu f_n, exactly mu f_n while sliding, elastic unloading."""
    pen = 2.0**-10  # mm, exact in binary
    radius, centre = 500.0, np.array([0.0, 500.0 - pen])
    x = np.array([[0.0, 0.0]])  # inside, at the bottom: n = (0, -1), t = (1, 0)
    k, kt, mu, dt = 1.0e5, 1.0e4, 0.5, 1e-8
    fn = k * pen
    slip = np.zeros((1, 2))
    step_slip = 1e-4  # mm of wheel-surface travel per step, along +x
    omega = step_slip / (radius * dt)
    args = (np.array([k]), np.array([kt]), np.array([mu]), slip, dt)
    hist, energies = [], []
    for n_step in range(80):
        om = omega if n_step < 60 else -omega
        f, wf, _, _ = wheel_call(x, np.zeros((1, 2)), [0], centre, radius, [0, 0], om, *args)
        hist.append(f[0, 0])
        energies.append(wheel_call.energies)
        assert f[0, 1] == pytest.approx(-fn, rel=1e-12)  # pushed out, down
    hist = np.array(hist)
    e_pen, e_stick, d_fric = np.array(energies).T
    np.testing.assert_allclose(e_pen, 0.5 * k * pen**2, rtol=1e-12)
    np.testing.assert_allclose(e_stick, hist**2 / (2 * kt), rtol=1e-12)
    # No dissipation while sticking or unloading; mu f_n per unit slip while sliding.
    assert np.abs(d_fric[:48]).max() < 1e-15 and np.abs(d_fric[60:]).max() < 1e-15
    np.testing.assert_allclose(d_fric[50:60], mu * fn * step_slip, rtol=1e-9)
    expect_stick = kt * step_slip * np.arange(1, 49)
    np.testing.assert_allclose(hist[:48], expect_stick, rtol=1e-9)  # f_t = k_t * slip
    np.testing.assert_allclose(hist[49:60], mu * fn, rtol=1e-12)  # capped at mu f_n
    # Reversal: unloads elastically from mu f_n by k_t per unit of reversed slip.
    np.testing.assert_allclose(hist[60:80], mu * fn - kt * step_slip * np.arange(1, 21), rtol=1e-9)


def test_node_leaving_the_wheel_forgets_its_friction_history():
    slip = np.array([[3.0, 1.0]])
    wheel_call(
        np.array([[0.0, -1.0]]),
        np.zeros((1, 2)),
        [0],
        [0.0, 500.0],
        500.0,
        [0, 0],
        0.0,
        np.ones(1),
        np.ones(1),
        np.ones(1),
        slip,
        1e-8,
    )
    assert np.all(slip == 0.0)


# ------------------------------------------------------------- node to segment
def test_node_to_segment_normal_force_uses_linear_shape_functions():
    x, seg, cls = block_on_rail(-0.003, width=0.1)
    x[2] = [0.5, -0.003]  # at xi = 0.25 of the rail segment from +1 to -1
    x[3] = [0.6, 0.05]
    s = Scene(x, seg, cls, k=2.0e5, capture=0.02)
    s.build()
    f, pen, n_act = s.forces()
    fn = 2.0e5 * 0.003
    assert n_act == 1 and pen == pytest.approx(0.003, rel=1e-12)
    np.testing.assert_allclose(f[2], [0.0, fn], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(f[0], [0.0, -0.75 * fn], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(f[1], [0.0, -0.25 * fn], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_node_to_segment_force_is_distributed_with_balance(seed):
    """Sum of forces and of moments vanish to 1e-12 relative, with friction and rotation."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0, 2 * np.pi)
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    x, seg, cls = block_on_rail(0.0, width=0.1, half_length=0.05)
    # Block nodes anywhere along the rail face, inside the extent or within ext_tol past it.
    x[2] = [rng.uniform(-0.054, 0.054), -rng.uniform(1e-4, 5e-3)]
    x[3] = [x[2, 0] + 0.08, rng.uniform(-5e-3, 5e-3)]
    x = x @ rot.T + rng.uniform(-3, 3, 2)
    s = Scene(x, seg, cls, capture=0.02, ext_tol=0.005)
    s.cd.slip_seg[:4] = rng.normal(0, 50.0, (4, 2))  # the first master slot of each node
    s.build()
    f, pen, n_act = s.forces(v=rng.normal(0, 1e4, (4, 2)), dt=1e-8)
    assert n_act >= 1 and pen > 0
    scale = np.abs(f).sum()
    assert np.all(np.abs(f.sum(0)) <= 1e-12 * scale)
    assert abs(moments(x, f)) <= 1e-12 * scale * np.abs(x).max()
    # The friction part is really there and capped by mu f_n on the slave.
    ft = np.linalg.norm(s.cd.slip_seg[2])
    assert 0 < ft <= 0.5 * 1e5 * pen * (1 + 1e-12)


def test_node_past_the_segment_extent_or_too_deep_is_ignored():
    for past, in_contact in [(0.0049, True), (0.0051, False)]:
        x, seg, cls = block_on_rail(-0.001)  # rail segment from x = +1 to x = -1
        x[2, 0] = -1.0 - past  # the block's left node beyond the rail's end
        x[3, 0] = x[2, 0] + 0.1
        one_pass = np.array([[False, False], [True, False]])  # block nodes on the rail only
        s = Scene(x, seg, cls, capture=0.02, ext_tol=0.005, contact_on=one_pass)
        s.build()
        f, _, n_act = s.forces()
        assert (f[2, 1] > 0) == in_contact and f[3, 1] > 0
        assert n_act == 1 + in_contact
    x, seg, cls = block_on_rail(-0.0201)  # deeper than capture
    s = Scene(x, seg, cls, capture=0.02)
    s.build()
    assert s.forces()[2] == 0
    s.x[2:, 1] = -0.0199
    s.build()
    assert s.forces()[2] == 2


def test_a_pair_lost_while_pressed_books_its_penalty_energy_as_released():
    """A node pressed 0.003 mm in and then found past the capture depth leaves with the
    penalty energy k pen^2 / 2 of its last call: booked as dissipation and counted in
    FMETA_RELEASED; a node that opens first (pen -> 0) releases nothing."""
    one_pass = np.array([[False, False], [True, False]])  # block nodes on the rail only
    x, seg, cls = block_on_rail(-0.003)
    s = Scene(x, seg, cls, k=2.0e5, capture=0.02, contact_on=one_pass,
              mu_matrix=np.zeros((2, 2)))
    s.build()
    s.forces()
    e_pen, _, d0 = s.energies
    assert e_pen == pytest.approx(2 * 0.5 * 2.0e5 * 0.003 ** 2, rel=1e-12)
    assert d0 == 0.0 and s.cd.fmeta[C.FMETA_RELEASED] == 0.0
    s.x[2:, 1] = -0.0201  # past the capture depth: both pairs are lost while pressed
    s.build()
    _, _, n_act = s.forces()
    e_now, _, d1 = s.energies
    assert n_act == 0 and e_now == 0.0
    assert d1 == pytest.approx(e_pen, rel=1e-12)
    assert s.cd.fmeta[C.FMETA_RELEASED] == pytest.approx(e_pen, rel=1e-12)
    s.x[2:, 1] = 0.0  # back on the face, then out by opening: nothing more is released
    s.build()
    s.forces()
    s.x[2:, 1] = 0.002
    s.build()
    s.forces()
    assert s.cd.fmeta[C.FMETA_RELEASED] == pytest.approx(e_pen, rel=1e-12)


def test_a_node_that_jumps_out_of_its_face_in_one_step_releases_nothing():
    """A node pressed 0.003 mm in and found 0.002 mm out of the face at the next call left
    its spring: the force unloaded it, so the penalty energy went back into the node's
    motion and none is booked as released (a rattling node at 4x the penalty booked
    0.05 mJ per bounce and made the balance err by 0.07-0.11). The same node found past
    the capture depth still leaves with its energy."""
    one_pass = np.array([[False, False], [True, False]])  # block nodes on the rail only
    for y_next, released in [(0.002, False), (-0.0201, True)]:
        x, seg, cls = block_on_rail(-0.003)
        s = Scene(x, seg, cls, k=2.0e5, capture=0.02, contact_on=one_pass,
                  mu_matrix=np.zeros((2, 2)))
        s.build()
        s.forces()
        e_pen = s.energies[0]
        assert e_pen == pytest.approx(2 * 0.5 * 2.0e5 * 0.003 ** 2, rel=1e-12)
        s.x[2:, 1] = y_next
        s.build()
        _, _, n_act = s.forces()
        assert n_act == 0 and s.energies[0] == 0.0
        expected = e_pen if released else 0.0
        assert s.energies[2] == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert s.cd.fmeta[C.FMETA_RELEASED] == pytest.approx(expected, rel=1e-12, abs=1e-15)
    # with a zero taken earlier (0.002 mm), nodes that slide off the face's end lose their
    # pairs: inside the zero (0.001 mm behind the line) their springs were unloaded and
    # release nothing; behind it (0.0025 mm) they leave with their energy
    for depth, released in [(0.001, False), (0.0025, True)]:
        x, seg, cls = block_on_rail(-0.003)
        s = Scene(x, seg, cls, k=2.0e5, capture=0.02, contact_on=one_pass,
                  mu_matrix=np.zeros((2, 2)))
        s.build()
        s.forces()
        s.cd.pen_off[2:] = 0.002
        e_last = float(s.cd.e_pen_last[2:].sum())
        s.x[2:, 1] = -depth
        s.x[2:, 0] -= 1.2  # nodes at x = -1.25 and -1.15, past the rail's end at x = -1
        s.build()
        _, _, n_act = s.forces()
        assert n_act == 0 and e_last > 0.0
        expected = e_last if released else 0.0
        assert s.cd.fmeta[C.FMETA_RELEASED] == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_surfaces_that_do_not_face_each_other_do_not_contact():
    """A block face turned upwards (same side as its master's normal) is no contact with a
    particle face; the rail (a half-space) pushes out any node below its top, whatever way
    the node's own faces turn."""
    x, seg, cls = block_on_rail(-0.001)
    x[[2, 3]] = x[[3, 2]]  # reverse the block face: its solid is now below it
    particle_master = C.Segments(seg.nodes, seg.excl, np.ones(seg.n, np.int64), seg.cohesive)
    s = Scene(x, particle_master, np.array([1, 1, 1, 1]), capture=0.02)
    s.build()
    f, pen, n_act = s.forces()
    assert n_act == 0 and np.all(f == 0)
    s = Scene(x, seg, cls, capture=0.02)
    s.build()
    f, pen, n_act = s.forces()
    assert n_act == 2 and pen == pytest.approx(0.001)
    assert np.all(f[2:, 1] > 0)  # pushed up, out of the rail


def test_nearest_segment_is_chosen_at_a_corner():
    # Square corner of a particle at the origin, solid in x < 0, y < 0: top face 1 -> 0
    # (normal +y), right face 2 -> 1 (normal +x). Slave face 3 -> 4 (solid on its right).
    x = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, -1.0], [-0.003, -0.01], [-0.003, -0.5]])
    e = np.array([[2, 1], [1, 0], [3, 4]])
    seg = C.Segments(
        e,
        np.concatenate([e, -np.ones((3, 1), np.int64)], 1),
        np.ones(3, np.int64),
        -np.ones(3, np.int64),
    )
    s = Scene(x, seg, np.ones(5, np.int64), capture=0.02, k=1e5)
    s.build()
    f, pen, n_act = s.forces()
    # Node 3 is 0.003 behind the right face and 0.01 below the top one: the right face wins.
    assert n_act == 2 and pen == pytest.approx(0.003, rel=1e-9)
    np.testing.assert_allclose(f[3], [1e5 * 0.003, 0.0], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(f[4], [1e5 * 0.003, 0.0], rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------ broad phase
@pytest.mark.parametrize("seed", range(3))
def test_broad_phase_finds_same_pairs_as_brute_force(seed):
    rng = np.random.default_rng(seed)
    centres = rng.uniform([0.0, 0.3], [6.0, 1.2], (12, 2))
    x, seg, cls = polygons_scene(centres, 0.45, 0.1, rng, noise=0.15, rail=(-0.5, 6.5))
    n = x.shape[0]
    assert seg.n > 300
    active = rng.random(seg.n) < 0.85
    # Random glue partners and third exclusion nodes exercise the exclusion rule.
    group = np.where(rng.random((n, 2)) < 0.2, rng.integers(0, n, (n, 2)), -1)
    seg.excl[:, 2] = np.where(rng.random(seg.n) < 0.5, rng.integers(0, n, seg.n), -1)
    on = np.array([[False, True], [True, True]])
    for cell_size, capture, max_cells in [(0.0, 0.05, None), (0.03, 0.2, None), (0.0, 0.05, 7)]:
        sizes = {} if max_cells is None else {"pairs_per_node": 1, "max_cells": max_cells}
        s = Scene(x, seg, cls, active=active, group=group, capture=capture, contact_on=on, **sizes)
        s.build(cell_size)
        ref = brute_force_pairs(x, seg, active, cls, on, group, s.radius)
        assert len(ref) > 200
        assert s.pair_set() == ref


@pytest.mark.parametrize("seg_class", [C.CLASS_RAIL, C.CLASS_PARTICLE])
def test_the_narrow_phase_accepts_only_segments_within_the_pair_radius_less_the_skin(seg_class):
    """The pair lists keep segments within ``hypot(capture, ext_tol) + skin`` only; that is
    safe because the narrow phase accepts a (non-kept) segment only within
    ``hypot(capture, ext_tol)`` of it, and the bound is reached (points accepted to 0.99 of it
    past an end), so a tighter radius would drop pairs."""
    from sandrepro.contact.node_to_segment import nearest_master

    capture, ext_tol, skin = 0.05, 0.025, 0.02
    bound = math.hypot(capture, ext_tol)
    assert C.pair_radius(capture, ext_tol, skin) == pytest.approx(bound + skin, rel=1e-8)
    assert C.pair_radius(capture, ext_tol, skin) < C.search_radius(capture, ext_tol, skin)
    ax, ay, bx, by = 0.0, 0.0, 0.1, 0.0  # the solid is on the left (y > 0)
    # opposite vertex of a fragment face: far inside, so only the face's own tests act
    geom = np.array([[ax, ay, bx - ax, by - ay, (bx - ax) ** 2, 0.05, 5.0]])
    seg_cls = np.array([seg_class], np.int64)
    ptr = np.array([0, 1], np.int64)
    pairs = np.array([0], np.int64)
    rng = np.random.default_rng(11)
    pts = rng.uniform([-0.1, -0.02], [0.2, 0.1], (20000, 2))
    corners = [(ax - 0.995 * ext_tol, 0.995 * capture), (bx + 0.995 * ext_tol, 0.995 * capture)]
    pts = np.vstack([corners, pts])
    accepted = []
    for px, py in pts:
        s, _ = nearest_master(ptr, pairs, seg_cls, geom, 0, px, py, 0.0, 1.0,
                              capture * capture, ext_tol * ext_tol, True, -1, 0.0,
                              np.array([[0, 1]], np.int64), np.arange(2), -1, -1,
                              np.full((1, 2), -1, np.int64), np.ones(1, np.bool_))
        if s == 0:
            accepted.append(math.sqrt(C.point_segment_distance2(px, py, ax, ay, bx, by)))
    assert len(accepted) > 1000
    assert max(accepted) <= bound * (1 + 1e-12)
    if seg_class == C.CLASS_RAIL:  # a fragment face's corner test cuts the ends shorter
        assert accepted[0] == pytest.approx(0.995 * bound, rel=1e-9)  # both corners taken
        assert accepted[1] == pytest.approx(0.995 * bound, rel=1e-9)


@pytest.mark.parametrize("free_side", [False, True])
def test_a_node_across_a_free_side_of_the_face_triangle_does_not_press_the_face(free_side):
    """Triangle a(0, 0), b(0.1, 0), c(0.05, 0.07), 54.5 deg at a. A node 0.002 mm outside
    the middle of its edge c -> a is 0.036 mm behind the line of face a -> b and within
    its extent. Across a glued (inactive) edge it is inside the body next door and presses
    a -> b; across a free face (a crack) it is outside the body and must not (it read as
    deep and took the whole penalty force at once). The copy of vertex a pressed
    0.003 mm straight into the face (a crack's faces pressed together) is across c -> a
    too, at the corner, and presses a -> b either way; so does a node inside the triangle."""
    from sandrepro.contact.node_to_segment import nearest_master

    a, b, c = (0.0, 0.0), (0.1, 0.0), (0.05, 0.07)
    geom = np.array([[a[0], a[1], b[0] - a[0], b[1] - a[1], 0.01, c[0], c[1]]])
    seg_nodes = np.array([[0, 1], [1, 2], [2, 0]], np.int64)
    side = C.owner_edge_segments(seg_nodes, np.array([[0, 1, 2], [1, 2, 0], [2, 0, 1]]))
    assert side[0].tolist() == [1, 2]
    active = np.array([True, False, free_side])

    def master(px, py):
        s, _ = nearest_master(np.array([0, 1], np.int64), np.array([0], np.int64),
                              np.array([C.CLASS_PARTICLE], np.int64), geom, 0, px, py, 0.0, 1.0,
                              0.05 ** 2, 0.025 ** 2, True, -1, 0.0, seg_nodes, np.arange(3),
                              -1, -1, side, active)
        return s

    def across_ca(px, py):  # < 0: outside the triangle across c -> a
        return (a[0] - c[0]) * (py - c[1]) - (a[1] - c[1]) * (px - c[0])

    out = np.hypot(0.07, 0.05)
    beside = (0.025 - 0.002 * 0.07 / out, 0.035 + 0.002 * 0.05 / out)
    assert across_ca(*beside) < 0.0 and across_ca(0.0, 0.003) < 0.0
    assert master(*beside) == (-1 if free_side else 0)
    assert master(0.0, 0.003) == 0
    assert master(0.05, 0.02) == 0


def test_owner_edge_segments_of_a_particle_are_the_triangle_edges():
    """Every fragment face's two other edges are segments of the same triangle, counter-
    clockwise after it (b -> c, c -> a); the rail's have none."""
    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * 0.1
    mesh = insert_cohesive(pts, np.array([[0, 1, 2], [0, 2, 3]]))
    seg = C.particle_segments(mesh)
    side = C.owner_edge_segments(seg.nodes, seg.excl)
    assert (side >= 0).all()
    for s in range(seg.n):
        a, b, c = seg.excl[s]
        assert seg.nodes[side[s, 0]].tolist() == [b, c]
        assert seg.nodes[side[s, 1]].tolist() == [c, a]
    rail = C.rail_segments(np.array([[0, 1], [1, 2]]))
    assert (C.owner_edge_segments(rail.nodes, rail.excl) == -1).all()
    on, mu = C.default_class_tables()
    for free_sides in (False, True):  # the rule is off unless asked for: no sides then
        cd = C.contact_data(node_class=np.ones(mesh.n_nodes, np.int64), segments=seg,
                            contact_on=on, mu_matrix=mu, capture=0.05, ext_tol=0.025,
                            skin=0.02, free_sides=free_sides)
        np.testing.assert_array_equal(cd.seg_side, side if free_sides else -1)


def test_broad_phase_reports_overflow_with_the_needed_size():
    rng = np.random.default_rng(5)
    x, seg, cls = polygons_scene(rng.uniform(0, 2, (5, 2)), 0.4, 0.1, rng, rail=(0, 2))
    short = Scene(x, seg, cls).cd._replace(pair_seg=np.zeros(3, np.int64))
    n = C.build_pairs(x, short)
    assert n < -3
    s = Scene(x, seg, cls)
    s.build()
    assert s.cd.meta[C.META_N_PAIRS] == -n


def test_broad_phase_cost_grows_linearly():
    """Candidates and distance tests per slave node stay bounded as the nodes grow 10x."""
    rng = np.random.default_rng(2)
    stats = []
    for n_part in (6, 60):
        length = 1.2 * n_part
        centres = np.stack(
            [np.linspace(0.5, length - 0.5, n_part), 0.5 + rng.uniform(-0.1, 0.1, n_part)], 1
        )
        x, seg, cls = polygons_scene(centres, 0.5, 0.1, rng, noise=0.05, rail=(0, length))
        s = Scene(x, seg, cls, capture=0.025, ext_tol=0.005, skin=0.02)
        s.build()
        n_slaves = s.cd.meta[C.META_N_SLAVES]
        per_node = np.diff(s.cd.pair_ptr[: n_slaves + 1])
        stats.append((n_slaves, per_node.max(), s.cd.meta[C.META_N_TESTS] / n_slaves))
    (n1, max1, tests1), (n2, max2, tests2) = stats
    assert n2 >= 9 * n1
    assert max1 < 20 and max2 < 20
    assert tests2 < 1.3 * tests1 and tests2 < 40


def test_pairs_from_an_old_build_stay_valid_within_half_the_skin():
    rng = np.random.default_rng(3)
    x, seg, cls = polygons_scene(
        rng.uniform([0, 0.3], [3, 0.6], (8, 2)), 0.4, 0.1, rng, noise=0.1, rail=(-0.5, 3.5)
    )
    s = Scene(x, seg, cls, capture=0.03, ext_tol=0.005, skin=0.02)
    s.build()
    move = rng.normal(size=x.shape)
    move *= (0.499 * s.cd.skin * rng.random(x.shape[0]) / np.linalg.norm(move, axis=1))[:, None]
    s.x += move
    assert not C.needs_rebuild(s.x, s.cd)
    f_old, pen_old, n_old = s.forces()
    s.cd.slip_seg[:] = 0
    s.build()
    f_new, pen_new, n_new = s.forces()
    assert n_old == n_new > 5 and pen_old == pen_new
    np.testing.assert_allclose(f_old, f_new, rtol=0, atol=1e-12 * np.abs(f_new).max())
    s.x[7] += [0.0, 0.501 * s.cd.skin]
    assert C.needs_rebuild(s.x, s.cd)


# ------------------------------------------------------- cohesive exclusions
def diamond(delta):
    """Two triangles sharing the edge (0,0)-(0.1,0); triangle B (above) pushed down by delta."""
    nodes = np.array([[0.0, 0.0], [0.1, 0.0], [0.05, -0.0866], [0.05, 0.0866]])
    mesh = insert_cohesive(nodes, np.array([[0, 2, 1], [0, 1, 3]]))
    x = mesh.nodes.copy()
    top = mesh.cohesive_triangles[0, 1]
    x[mesh.triangles[top]] -= [0.0, delta]
    return mesh, x, top


def particle_scene(mesh, x, alive, force_all_active=False, k=1e5, **options):
    alive = np.asarray(alive, np.bool_)
    seg = C.particle_segments(mesh)
    active = np.ones(seg.n, np.bool_) if force_all_active else seg.active(alive)
    group = np.zeros((mesh.n_nodes, 2), np.int64)
    C.glue_partners(mesh.cohesive, alive, group)
    return Scene(x, seg, np.ones(mesh.n_nodes, np.int64), active=active, group=group, k=k,
                 **options)


@pytest.mark.parametrize("force_all_active", [False, True])
def test_intact_cohesive_faces_do_not_contact(force_all_active):
    """Compressed glued faces give no contact force (flags off, and glue groups as backstop)."""
    mesh, x, _ = diamond(0.002)
    s = particle_scene(mesh, x, [True], force_all_active)
    s.build()
    f, pen, n_act = s.forces()
    assert n_act == 0 and pen == 0.0 and np.all(f == 0.0)


@pytest.mark.parametrize("free_sides", [False, True])
def test_faces_of_deleted_cohesive_element_contact(free_sides):
    """Also with contact rule 6 (``free_sides``): the end nodes of the pressed faces are
    across the free outer edges of the other triangle, at its corners, and still press."""
    delta, k = 0.002, 1e5
    mesh, x, top = diamond(delta)
    s = particle_scene(mesh, x, [False], k=k, free_sides=free_sides)
    assert (s.cd.seg_side >= 0).all() == free_sides
    assert s.cd.seg_active.all()
    s.build()
    f, pen, n_act = s.forces()
    # Two-pass: each of the 4 face nodes is a slave at depth delta and also carries the
    # reaction of the node facing it: 2 k delta on every face node, along the face normal.
    coh = mesh.cohesive[0]
    assert n_act == 4 and pen == pytest.approx(delta, rel=1e-9)
    for i in coh[2:]:  # top face (triangle B) pushed up
        np.testing.assert_allclose(f[i], [0.0, 2 * k * delta], rtol=1e-9, atol=1e-9)
    for i in coh[:2]:
        np.testing.assert_allclose(f[i], [0.0, -2 * k * delta], rtol=1e-9, atol=1e-9)
    tips = sorted(set(range(mesh.n_nodes)) - {int(i) for i in coh})
    assert len(tips) == 2 and np.all(f[tips] == 0.0)


def fan():
    """Square of 4 triangles round the centre vertex 4; cohesive on the 4 spokes."""
    nodes = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1], [0.05, 0.05]])
    tri = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    return insert_cohesive(nodes, tri)


def test_crack_faces_contact_up_to_the_tip_but_not_the_glued_fan():
    """Only the node's own triangle and its direct glue partners' triangles are excluded.

    (The rule changed from whole glue groups: with groups, the tip copies, still glued
    round the fan, did not contact the crack faces, so a face deleted inside an intact
    particle lost its compression at once.)
    """
    mesh = fan()
    # Spoke from corner (0.1, 0) to the centre, between triangles 0 and 1: the crack.
    ct = mesh.cohesive_triangles
    crack = int(
        np.flatnonzero(((ct[:, 0] == 0) & (ct[:, 1] == 1)) | ((ct[:, 0] == 1) & (ct[:, 1] == 0)))[0]
    )
    alive = np.ones(mesh.n_cohesive, np.bool_)
    alive[crack] = False
    group = np.zeros(mesh.n_nodes, np.int64)
    C.glue_groups(mesh.cohesive, alive, group)
    centre_copies = [3 * t + 2 for t in range(4)]
    assert len(set(group[centre_copies])) == 1  # the tip is still glued round the fan
    corner_0, corner_1 = 3 * 0 + 1, 3 * 1 + 0  # copies of (0.1, 0) in triangles 0 and 1
    assert group[corner_0] != group[corner_1]
    # Close the crack: shift triangle 1 across the crack line (normal of the spoke).
    x = mesh.nodes.copy()
    spoke = np.array([-0.05, 0.05]) / np.hypot(0.05, 0.05)
    normal_into_0 = np.array([-spoke[1], spoke[0]])  # from triangle 1 towards triangle 0
    x[mesh.triangles[1]] += 0.001 * normal_into_0
    s = particle_scene(mesh, x, alive)
    s.build()
    f, pen, n_act = s.forces()
    # The crack mouth (corner copies) and the tip copies of the two crack faces are in
    # contact, one pass each; the tip copies of the glued triangles 2 and 3 are not.
    assert n_act == 4 and pen == pytest.approx(0.001, rel=1e-6)
    assert np.linalg.norm(f[corner_1]) > 0 and np.linalg.norm(f[corner_0]) > 0
    assert np.linalg.norm(f[centre_copies[0]]) > 0 and np.linalg.norm(f[centre_copies[1]]) > 0
    loaded = {int(i) for i in np.flatnonzero(np.abs(f).sum(1) > 0)}
    assert not loaded & set(centre_copies[2:])  # copies in triangles 2 and 3 untouched
    assert abs(f.sum(0)).max() <= 1e-12 * np.abs(f).sum()


@pytest.mark.parametrize("jitter", [0.0, 1e-4, -1e-4])
def test_separated_neighbour_at_the_apex_of_a_thin_triangle_is_not_deep_inside_it(jitter):
    """The copy of a shared vertex sits at the apex of a sliver, h = 0.01 mm above its base.

    It is behind the base, within capture and within the extent, yet not inside:
    the opposite-vertex test keeps it from reading as 0.01 mm deep.
    """
    nodes = np.array([[0.0, 0.0], [0.1, 0.0], [0.05, 0.01], [0.05, 0.1]])
    mesh = insert_cohesive(nodes, np.array([[0, 1, 2], [1, 3, 2]]))  # sliver, its neighbour
    s = particle_scene(mesh, mesh.nodes.copy(), [False], k=1e5)
    s.set(capture=0.02)
    apex_copy = 3 * 1 + 2  # the neighbour's copy of (0.05, 0.01)
    s.x[apex_copy] += [0.0, jitter]
    s.build()
    f, pen, n_act = s.forces()
    assert pen <= abs(jitter) + 1e-15
    assert np.abs(f).max() <= 2 * 1e5 * abs(jitter) * (1 + 1e-9) + 1e-12  # two-pass


def test_glue_groups_join_copies_through_intact_elements_only():
    mesh = fan()
    group = np.zeros(mesh.n_nodes, np.int64)
    C.glue_groups(mesh.cohesive, np.ones(mesh.n_cohesive, np.bool_), group)
    assert len(np.unique(group)) == 5  # the 5 original vertices
    C.glue_groups(mesh.cohesive, np.zeros(mesh.n_cohesive, np.bool_), group)
    assert len(np.unique(group)) == mesh.n_nodes
    seg = C.particle_segments(mesh)
    act = seg.active(np.array([True, False, True, True]))
    assert act.sum() == 4 + 2 and np.all(act[seg.cohesive < 0])


def test_particle_segments_have_the_solid_on_their_left():
    from sandrepro.geometry.particles import mesh_ellipse

    nodes, tri = mesh_ellipse(0.71, 0.71, 0.1)
    mesh = insert_cohesive(nodes, tri)
    seg = C.particle_segments(mesh)
    assert seg.n == mesh.boundary_edges.shape[0] + 2 * mesh.n_cohesive
    x = mesh.nodes
    a, b, c = x[seg.excl[:, 0]], x[seg.excl[:, 1]], x[seg.excl[:, 2]]
    t = b - a
    g_c = ((c - a)[:, 0] * t[:, 1] - (c - a)[:, 1] * t[:, 0]) / np.linalg.norm(t, axis=1)
    assert np.all(g_c < -0.01)  # the opposite vertex lies inside: behind the outward normal
    assert np.array_equal(seg.excl[:, :2], seg.nodes)


def test_jittered_fragmented_particle_on_the_rail_shows_only_jitter_sized_penetration():
    """All cohesive elements deleted, nodes jittered by 5e-4 mm, particle pressed 1e-3 mm
    into the rail: no spurious deep contacts at fragment corners or thin triangles."""
    from sandrepro.geometry.particles import mesh_ellipse

    rng = np.random.default_rng(4)
    nodes, tri = mesh_ellipse(1.0, 1.0, 0.1, center=(0.0, 0.5))
    mesh = insert_cohesive(nodes, tri)
    n_p = mesh.n_nodes
    xr = np.linspace(0.8, -0.8, 33)
    x = np.vstack(
        [
            mesh.nodes + rng.uniform(-5e-4, 5e-4, (n_p, 2)) - [0.0, 1e-3],
            np.stack([xr, np.zeros_like(xr)], 1),
        ]
    )
    rail = C.rail_segments(np.stack([np.arange(32), np.arange(1, 33)], 1), n_p)
    seg = C.Segments.concatenate([C.particle_segments(mesh), rail])
    alive = np.zeros(mesh.n_cohesive, np.bool_)
    group = np.zeros((x.shape[0], 2), np.int64)
    C.glue_partners(mesh.cohesive, alive, group)
    cls = np.concatenate([np.ones(n_p, np.int64), np.zeros(33, np.int64)])
    s = Scene(x, seg, cls, active=seg.active(alive), group=group, capture=0.025)
    s.build()
    f, pen, n_act = s.forces()
    assert n_act > n_p // 2  # the fragments do touch
    assert pen < 2.5e-3  # 1e-3 press + 2 x 5e-4 jitter (+ the rail's own jitter-free line)
    assert np.abs(f.sum(0)).max() <= 1e-12 * np.abs(f).sum()


# --------------------------------------------------------------- dynamic tests
def step_block(x, v, m, dt, n_steps, s: Scene, f_ext, damp_y=0.0, record=None):
    """Central differences for the two block nodes (2, 3); the rail nodes stay fixed."""
    out = []
    for _ in range(n_steps):
        if C.needs_rebuild(x, s.cd):
            s.build()
        f, pen, n_act = s.forces(v, dt)
        fc = f[2:].copy()
        a = (fc + f_ext - damp_y * np.array([0.0, 1.0]) * v[2:]) / m
        v[2:] += dt * a
        x[2:] += dt * v[2:]
        out.append((fc.sum(0), pen))
    return out


def test_block_bounces_off_a_segment_with_the_penalty_oscillator_response():
    k, m, v0 = 1.0e5, 1.0e-9, 1.0e3  # N/mm per node, t per node, mm/s
    omega = math.sqrt(k / m)
    dt = 0.02 * 2 / omega
    x, seg, cls = block_on_rail(2e-4)
    s = Scene(x, seg, cls, k=k, kt=1e4, capture=0.02, skin=0.01)
    s.x = x
    v = np.zeros_like(x)
    v[2:] = [0.0, -v0]
    s.set(mu_matrix=np.zeros((2, 2)))
    hist = step_block(x, v, m, dt, 400, s, np.zeros(2))
    max_pen = max(h[1] for h in hist)
    assert max_pen == pytest.approx(v0 / omega, rel=0.02)  # v0 sqrt(m / k)
    np.testing.assert_allclose(v[2:, 1], v0, rtol=0.01)  # elastic rebound
    assert x[2, 1] > 0.0 and np.all(v[2:, 0] == 0.0)


def test_sliding_block_friction_force_equals_mu_times_normal_load():
    k, kt, m = 1.0e5, 2.0e4, 1.0e-9
    load = 50.0  # N on each block node
    omega = math.sqrt(k / m)
    dt = 0.05 * 2 / omega
    x, seg, cls = block_on_rail(0.0, half_length=5.0)
    s = Scene(x, seg, cls, k=k, kt=kt, capture=0.02, skin=0.005)
    s.x = x
    v = np.zeros_like(x)
    f_ext = np.array([[0.75 * load, -load], [0.75 * load, -load]])  # drive 0.75 N > mu N
    hist = step_block(x, v, m, dt, 300, s, f_ext, damp_y=2 * 0.5 * math.sqrt(k * m))
    x_start = x[2, 0]
    d_fric = 0.0
    for _ in range(300):
        hist += step_block(x, v, m, dt, 1, s, f_ext, damp_y=2 * 0.5 * math.sqrt(k * m))
        d_fric += s.energies[2]
    fc = np.array([h[0] for h in hist[300:]])
    assert np.all(v[2:, 0] > 0)  # sliding
    # Dissipation = friction force times the distance slid (both block nodes).
    slid = x[2, 0] - x_start
    assert d_fric == pytest.approx(-fc[:, 0].mean() * slid, rel=0.01)
    ratio = -fc[:, 0].mean() / fc[:, 1].mean()
    assert ratio == pytest.approx(0.5, rel=0.01)
    assert fc[:, 1].mean() == pytest.approx(2 * load, rel=0.01)
    # A drive below mu N sticks: the block creeps only by the elastic slip F / k_t.
    x, seg, cls = block_on_rail(-2 * load / (2 * k))
    s = Scene(x, seg, cls, k=k, kt=kt, capture=0.02, skin=0.005)
    s.x = x
    v = np.zeros_like(x)
    f_ext[:, 0] = 0.2 * load  # peak dynamic spring force 2 F < mu N: no slip
    creep = []
    for _ in range(10):
        step_block(x, v, m, dt, 60, s, f_ext, damp_y=2 * 0.5 * math.sqrt(k * m))
        creep.append(x[2, 0] + 0.05)
    assert -1e-12 < min(creep) and max(creep) <= 2 * 0.2 * load / kt * (1 + 1e-9)


# ------------------------------------------------ penalty
def test_pressure_penalty_gives_the_design_penetration_in_equilibrium():
    """A pressure penalty ``factor E / h`` times the tributary length (the wheel-rail
    model's choice) holds a contact pressure ``p`` at the penetration ``p h / (factor E)``."""
    e_quartz, h, factor = 63000.0, 0.1, 2.0  # MPa, mm, -
    k = factor * e_quartz  # N/mm: factor E / h times the tributary length h
    for p in (1000.0, 3000.0, 6000.0):  # MPa, up to twice the paper's Hertz peak
        x, seg, cls = block_on_rail(0.0)
        s = Scene(x, seg, cls, k=k, capture=0.02)
        design = p * h / (factor * e_quartz)  # mm
        assert design < 0.05 * h  # under 5 % of the element up to 6 GPa
        s.x[2:, 1] = -design
        s.build()
        f, pen, _ = s.forces()
        np.testing.assert_allclose(f[2:, 1], p * h, rtol=1e-12)  # p times tributary area
        assert pen == pytest.approx(design, rel=1e-12)


@pytest.mark.parametrize("m_master", [np.inf, 3e-12])
def test_spring_stable_dt_is_the_central_difference_limit(m_master):
    """The contact increment rule: a node pair on a penalty spring is stable just below
    ``spring_stable_dt`` of the pair's mass and grows without bound just above it."""
    k, m = 1.26e5, 3.6e-12  # N/mm, t (a 0.1 mm quartz node)
    m_pair = m if np.isinf(m_master) else m * m_master / (m + m_master)
    dt_crit = float(spring_stable_dt(m_pair, k))

    def amplitude(dt):
        u, w = 1e-3, 0.0  # relative displacement (mm) and velocity (mm/s)
        peak = 0.0
        for _ in range(400):
            w -= dt * k / m_pair * u
            u += dt * w
            peak = max(peak, abs(u))
        return peak

    assert amplitude(0.99 * dt_crit) < 0.2
    assert amplitude(1.01 * dt_crit) > 1.0


def test_segment_contact_step_rebuilds_only_when_needed():
    x, seg, cls = block_on_rail(-0.001)
    s = Scene(x, seg, cls, skin=0.01)
    force = np.zeros_like(x)

    def step(force_rebuild):
        return C.segment_contact_step(s.x, np.zeros_like(x), 1e-8, s.cd, force_rebuild, force,
                                      s.mass)

    pen, n, rebuilt, *_ = step(False)
    assert rebuilt and n == 2 and pen == pytest.approx(0.001)
    assert not step(False)[2]
    s.x[2, 0] += 0.006
    assert step(False)[2]
    assert step(True)[2]
    assert s.cd.meta[C.META_N_BUILDS] == 3


def test_class_pair_factor_stiffens_the_rail_and_reports_penetration_per_kind():
    """k_class[particle, rail] multiplies the penalty of a particle node on the rail (the
    hand-over softening k_scale does not apply across classes); fmeta keeps the deepest
    penetration of the rail pairs and of the fragment pairs apart."""
    delta, k = 0.001, 1.0e5
    x, seg, cls = block_on_rail(-delta)
    s = Scene(x, seg, cls, k=k, capture=0.02)
    s.set(k_class=np.array([[1.0, 1.0], [20.0, 1.0]]))
    s.cd.k_scale[:] = 0.25  # would soften a particle-particle pair only
    s.build()
    f, pen, n_act = s.forces()
    assert n_act == 2
    np.testing.assert_allclose(f[2:, 1], 20.0 * k * delta, rtol=1e-12)
    assert s.cd.fmeta[C.FMETA_PEN_RAIL] == pytest.approx(delta)
    assert s.cd.fmeta[C.FMETA_PEN_PARTICLE] == 0.0
    assert s.cd.fmeta[C.FMETA_OVERLAP_RAIL] == pytest.approx(delta)  # the half-space
    # the same block on a particle face: k_scale applies, no class factor
    particle_master = C.Segments(seg.nodes, seg.excl, np.ones(seg.n, np.int64), seg.cohesive)
    s = Scene(x, particle_master, np.array([1, 1, 1, 1]), k=k, capture=0.02)
    s.set(k_class=np.array([[1.0, 1.0], [20.0, 1.0]]))
    s.cd.k_scale[:] = 0.25
    s.build()
    f, pen, n_act = s.forces()
    np.testing.assert_allclose(f[2:, 1], 0.25 * k * delta, rtol=1e-12)
    assert s.cd.fmeta[C.FMETA_PEN_PARTICLE] == pytest.approx(delta)


@pytest.mark.parametrize(
    "node, away, overlap",
    [
        ((0.05, 0.002), (-1, -1), 0.002),  # inside, nearest to the face: the penetration
        ((0.104, 0.003), (-1, -1), None),  # in the notch past b: behind the line, outside
        # inside, nearer the edge b -> c than the face: the inward distance to b -> c
        ((0.085, 0.02), (-1, -1), (-0.05 * 0.02 + 0.08 * 0.015) / math.hypot(0.05, 0.08)),
        ((-0.004, 0.003), (-1, 1), None),  # in the notch before a
        # inside, nearer the edge c -> a: the inward distance to c -> a
        ((0.015, 0.02), (-1, 1), (0.08 * 0.015 - 0.05 * 0.02) / math.hypot(0.05, 0.08)),
    ],
)
def test_overlap_is_the_depth_inside_the_master_triangle(node, away, overlap):
    """Triangle a = (0, 0), b = (0.1, 0), c = (0.05, 0.08) with its face a -> b (solid
    above). A fragment corner (its own face pointing away) behind the face's line gets
    the penalty on that distance, and fmeta's overlap is how far it is inside the
    triangle: the least inward distance to the three edges. The corner's face runs from it
    in the direction ``away``, turned so that it touches nothing else. In the notch past an
    end of the face (within the extent tolerance, behind the face's line, outside the
    triangle: ``overlap`` None) it is no contact (rule 5, docs/contact.md); it used to get
    the penalty on its distance behind the extended line."""
    x = np.array([[0.0, 0.0], [0.1, 0.0], [0.05, 0.08], node, np.add(node, away)])
    seg = C.Segments(np.array([[0, 1], [3, 4]]), np.array([[0, 1, 2], [3, 4, -1]]),
                     np.array([1, 1]), np.array([-1, -1]))
    s = Scene(x, seg, np.ones(5, np.int64), k=1.0e5, capture=0.021, ext_tol=0.005)
    s.build()
    f, pen, n_act = s.forces()
    if overlap is None:
        assert n_act == 0 and pen == 0.0 and np.all(f == 0.0)
        return
    assert n_act == 1
    assert pen == pytest.approx(node[1], abs=1e-15)
    np.testing.assert_allclose(f[3], [0.0, -1.0e5 * node[1]], rtol=1e-12)  # out of the body
    assert s.cd.fmeta[C.FMETA_PEN_PARTICLE] == pytest.approx(node[1], abs=1e-15)
    assert s.cd.fmeta[C.FMETA_OVERLAP_PARTICLE] == pytest.approx(overlap, abs=1e-15)
    assert s.cd.fmeta[C.FMETA_OVERLAP_RAIL] == 0.0


@pytest.mark.parametrize("factor", [0.01, 0.5, 4.0])
def test_stick_history_gains_no_energy_when_the_stick_stiffness_changes(factor):
    """A block stuck on a particle face with a stick force; then its stick stiffness changes
    (another class-pair factor, or another master class) with nothing moving: the
    stick energy never grows, and stored plus booked energy is what the spring held (a
    softer spring keeps the energy with a scaled force, a stiffer one keeps the force and
    its lost energy is booked as dissipated)."""
    delta, k, kt, dt = 0.001, 1.0e5, 1.0e5, 1e-8
    x, seg, cls = block_on_rail(-delta)
    particle_master = C.Segments(seg.nodes, seg.excl, np.ones(seg.n, np.int64), seg.cohesive)
    s = Scene(x, particle_master, np.array([1, 1, 1, 1]), k=k, kt=kt, capture=0.02)
    s.build()
    v = np.zeros_like(s.x)
    v[2:, 0] = 0.1 / dt * 1e-3  # 1e-4 mm of slip per step: sticks (mu f_n = 50 N)
    for _ in range(3):
        f, pen, n_act = s.forces(v=v, dt=dt)
    assert n_act == 2
    held = s.energies[1]
    f_before = f[2:, 0].copy()
    np.testing.assert_allclose(np.abs(f_before), 3 * kt * 1e-4, rtol=1e-9)  # sticking
    assert held == pytest.approx(2 * (3 * kt * 1e-4) ** 2 / (2 * kt), rel=1e-9)
    s.cd.k_class[1, 1] = factor  # same-class pair: the stick stiffness becomes factor * kt
    f, pen, n_act = s.forces(v=np.zeros_like(s.x), dt=dt)
    e_stick, d_fric = s.energies[1], s.energies[2]
    assert d_fric >= -1e-15
    assert e_stick <= held * (1 + 1e-12)
    assert e_stick + d_fric == pytest.approx(held, rel=1e-9)
    if factor < 1.0:  # softer: force scaled by sqrt(factor) (same energy) up to mu f_n
        cap = 0.5 * factor * k * delta
        f_soft = np.sign(f_before) * np.minimum(np.abs(f_before) * np.sqrt(factor), cap)
        np.testing.assert_allclose(f[2:, 0], f_soft, rtol=1e-9)
        assert e_stick == pytest.approx(np.sum(f_soft**2) / (2 * factor * kt), rel=1e-9)
        if factor == 0.5:  # below the cap: the stick energy is kept
            assert e_stick == pytest.approx(held, rel=1e-9)
    else:  # stiffer: same force, energy held / factor
        assert e_stick == pytest.approx(held / factor, rel=1e-9)
        np.testing.assert_allclose(f[2:, 0], f_before, rtol=1e-9)


@pytest.mark.parametrize("zeta", [0.05, 0.2])
def test_contact_damping_gives_the_damped_oscillator_restitution_and_books_its_energy(zeta):
    """A block dropped on a segment with contact damping zeta rebounds with the restitution
    of a spring-dashpot whose force may not pull, and the energy lost is in d_friction."""
    k, m, v0 = 1.0e5, 1.0e-9, 1.0e3  # N/mm per node, t per node, mm/s
    omega = math.sqrt(k / m)
    dt = 0.005 * 2 / omega
    x, seg, cls = block_on_rail(2e-4)
    s = Scene(x, seg, cls, k=k, kt=1e4, capture=0.02, skin=0.01)
    s.mass = np.full(x.shape[0], m)
    s.mass[:2] = np.inf  # step_block holds the rail nodes fixed
    s.set(contact_damping=zeta, mu_matrix=np.zeros((2, 2)))
    v = np.zeros_like(x)
    v[2:] = [0.0, -v0]
    dissipated = 0.0
    for _ in range(3000):
        step_block(x, v, m, dt, 1, s, np.zeros(2))
        dissipated += s.energies[2]
    v1 = v[2, 1]
    # no-tension spring-dashpot: integrate the same oscillator finely (reference)
    y, vy, t_step = 0.0, -v0, dt / 50
    while True:
        f = -k * y - 2 * zeta * math.sqrt(k * m) * vy if y < 0 else 0.0
        f = max(f, 0.0) if y < 0 else 0.0
        vy += t_step * f / m
        y += t_step * vy
        if y >= 0 and vy > 0:
            break
    assert v1 == pytest.approx(vy, rel=0.01)
    assert v1 < v0 * math.exp(-0.5 * math.pi * zeta)  # it does damp
    e_lost = 0.5 * m * 2 * (v0 ** 2 - v1 ** 2)  # two block nodes
    assert dissipated == pytest.approx(e_lost, rel=0.02)


def no_tension_rebound(k, m, v0, zeta, dt):
    """Rebound speed of a mass hitting a spring-dashpot that may not pull (fine integration)."""
    y, vy, h = 0.0, -v0, dt / 50
    while True:
        f = max(-k * y - 2 * zeta * math.sqrt(k * m) * vy, 0.0) if y < 0 else 0.0
        vy += h * f / m
        y += h * vy
        if y >= 0 and vy > 0:
            return vy


@pytest.mark.parametrize("heavy", [1.0, 1.0e5])
def test_contact_damping_of_a_heavy_node_on_a_light_segment_uses_the_pair_mass(heavy):
    """A free slave node of mass ``heavy * 2 m`` falls on a free segment whose two nodes
    (mass m each) meet it at mid-length (contact-point mass 2 m, pair mass m_pair). The
    relative normal velocity rebounds like the no-tension spring-dashpot of the pair
    mass, the energy lost is the booked dissipation, and none is gained. A dashpot sized
    on the slave's mass alone (c = 2 zeta sqrt(k M)) outruns the increment for the heavy
    node (c dt / m_pair = 6 here) and throws the segment off (a rail node on a fragment
    corner, the 2.80 mm braking run)."""
    k, m, v0, zeta = 1.0e5, 1.0e-9, 1.0e3, 0.2
    big = heavy * 2.0 * m  # slave mass, in units of the contact point's mass 2 m
    m_pair = 1.0 / (1.0 / big + 0.25 / m + 0.25 / m)
    omega = math.sqrt(k / m_pair)
    dt = 0.025 * 2 / omega
    # nodes 0, 1: the light segment; 2: the slave; 3: the far end of the slave's own
    # face (a node on a face is what makes a slave), out of reach of everything
    x = np.array([[0.05, 0.0], [-0.05, 0.0], [0.0, 2e-4], [0.0, 5.0]])
    seg = C.Segments.concatenate(
        [
            C.rail_segments(np.array([[0, 1]])),
            C.Segments(np.array([[2, 3]]), np.array([[2, 3, -1]]), np.array([1]), np.array([-1])),
        ]
    )
    s = Scene(x, seg, np.array([0, 0, 1, 1]), k=k, kt=1e4, capture=0.02, skin=0.01)
    s.mass = np.array([m, m, big, m])
    s.set(contact_damping=zeta, mu_matrix=np.zeros((2, 2)))
    v = np.zeros_like(x)
    v[2, 1] = -v0
    mass = s.mass[:, None]
    ke0 = 0.5 * float(np.sum(mass * v ** 2))
    dissipated = 0.0
    for _ in range(4000):
        if C.needs_rebuild(x, s.cd):
            s.build()
        f, _, _ = s.forces(v, dt)
        dissipated += s.energies[2]
        v += dt * f / mass
        x += dt * v
    rel = v[2, 1] - 0.5 * (v[0, 1] + v[1, 1])
    assert np.isfinite(v).all()
    assert rel == pytest.approx(no_tension_rebound(k, m_pair, v0, zeta, dt), rel=0.02)
    ke1 = 0.5 * float(np.sum(mass * v ** 2))
    assert ke1 < ke0
    assert dissipated == pytest.approx(ke0 - ke1, rel=0.02)


def test_wheel_contact_damping_gives_the_same_restitution_and_books_its_energy():
    """A node thrown up against the wheel (at rest) rebounds like the no-tension
    spring-dashpot; the energy it loses is the booked dissipation."""
    k, m, v0, zeta = 1.0e5, 1.0e-9, 1.0e3, 0.2
    omega = math.sqrt(k / m)
    dt = 0.005 * 2 / omega
    radius, centre = 500.0, np.array([0.0, 500.0 + 2e-4])
    x = np.array([[0.0, 0.0]])
    v = np.array([[0.0, v0]])
    slip = np.zeros((1, 2))
    dissipated = 0.0
    for _ in range(3000):
        f, wf, pen, n_act = wheel_call(x, v, [0], centre, radius, [0.0, 0.0], 0.0,
                                       np.array([k]), np.array([k]), np.array([0.0]), slip, dt,
                                       mass=np.array([m]), damping=zeta)
        dissipated += wheel_call.energies[2]
        v += dt * f / m
        x += dt * v
    v1 = -v[0, 1]
    assert v1 == pytest.approx(no_tension_rebound(k, m, v0, zeta, dt), rel=0.01)
    assert dissipated == pytest.approx(0.5 * m * (v0 ** 2 - v1 ** 2), rel=0.02)


def test_wheel_rail_pair_is_undamped_whatever_the_contact_damping():
    """A rail node (class rail) thrown against the wheel with ``contact_damping`` 0.2
    rebounds at its impact speed to 1e-3 and no dissipation is booked: the wheel-rail pair
    gets no damping (the same throw of a particle node loses 43 %, test above)."""
    k, m, v0 = 1.0e5, 1.0e-9, 1.0e3
    dt = 0.005 * 2 / math.sqrt(k / m)
    centre = np.array([0.0, 500.0 + 2e-4])
    x = np.array([[0.0, 0.0]])
    v = np.array([[0.0, v0]])
    slip = np.zeros((1, 2))
    dissipated = 0.0
    for _ in range(3000):
        f, wf, pen, n_act = wheel_call(x, v, [0], centre, 500.0, [0.0, 0.0], 0.0,
                                       np.array([k]), np.array([k]), np.array([0.0]), slip, dt,
                                       mass=np.array([m]), damping=0.2, node_class=C.CLASS_RAIL)
        dissipated += wheel_call.energies[2]
        v += dt * f / m
        x += dt * v
    assert -v[0, 1] == pytest.approx(v0, rel=1e-3)
    assert dissipated == 0.0


def test_overlap_taken_as_a_force_free_zero_is_reported_apart_from_the_overlap_beyond_it():
    """A fragment corner found 0.003 mm inside a face it did not touch the step before
    (deeper than the pick-up depth, 0.001 mm) takes that depth as its force-free zero: no
    force, overlap beyond the zero 0, the zero 0.003 mm in fmeta. Pressed 0.0005 mm further,
    it gets k 0.0005 and an overlap beyond the zero of 0.0005 mm; the zero stays 0.003."""
    x = np.array([[0.0, 0.0], [0.1, 0.0], [0.05, 0.08], [0.05, 0.003], [0.04, -0.01]])
    seg = C.Segments(np.array([[0, 1], [3, 4]]), np.array([[0, 1, 2], [3, 4, -1]]),
                     np.array([1, 1]), np.array([-1, -1]))
    k = 1.0e5
    s = Scene(x, seg, np.ones(5, np.int64), k=k, capture=0.021, ext_tol=0.005,
              pickup_depth=0.001)
    s.build()
    f, pen, n_act = s.forces()
    assert n_act == 1 and pen == pytest.approx(0.003, abs=1e-15)
    np.testing.assert_allclose(f[3], 0.0, atol=1e-9)
    assert s.cd.fmeta[C.FMETA_OFFSET_PARTICLE] == pytest.approx(0.003, abs=1e-15)
    assert s.cd.fmeta[C.FMETA_OVERLAP_PARTICLE] == pytest.approx(0.0, abs=1e-15)
    s.x[3, 1] += 0.0005
    f, pen, n_act = s.forces()
    np.testing.assert_allclose(f[3], [0.0, -k * 0.0005], rtol=1e-9)
    assert s.cd.fmeta[C.FMETA_OFFSET_PARTICLE] == pytest.approx(0.003, abs=1e-15)
    assert s.cd.fmeta[C.FMETA_OVERLAP_PARTICLE] == pytest.approx(0.0005, abs=1e-12)
    assert s.cd.fmeta[C.FMETA_OFFSET_RAIL] == 0.0 and s.cd.fmeta[C.FMETA_OVERLAP_RAIL] == 0.0
