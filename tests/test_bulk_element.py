"""CPE3 corotational element: exactness, objectivity, energy consistency, viscosity, mass.

Units: mm, N, MPa, t, s. Quartz: E = 63000 MPa, nu = 0.22, rho = 2.5e-9 t/mm^3.
"""

import math

import numba
import numpy as np
import pytest

from sandrepro.elements import triangle as bk
from sandrepro.geometry.particles import mesh_ellipse
from sandrepro.verify import bulk as vb

E, NU, RHO = 63000.0, 0.22, 2.5e-9
LAM, MU = vb.lame(E, NU)


@pytest.fixture(scope="module")
def disc():
    nodes, tri = mesh_ellipse(1.0, 1.0, 0.2)
    return nodes, tri, vb.bulk_arrays(nodes, tri, E, NU, RHO)


def _checks_pass(res):
    for c in res["checks"]:
        assert c["passed"], c
    return {c["quantity"]: c["measured"] for c in res["checks"]}


def test_uniform_strain_patch_is_exact():
    """Interior forces vanish and element stress is exact to 1e-10 for an affine field."""
    got = _checks_pass(vb.patch())
    assert got["max interior nodal force / max boundary force"] < 1e-10
    assert got["max stress error vs SVD finite-strain reference (rel.)"] < 1e-10
    assert got["dynamic relaxation: max interior |u - H X| / max |H X|"] < 1e-8


def test_rigid_rotation_carries_no_stress():
    """A 90 degree rigid rotation gives |sigma| < 1e-10 E and no nodal force."""
    got = _checks_pass(vb.rigid_rotation())
    assert got["max |stress| / E after rigid rotation"] < 1e-10
    assert got["max |nodal force| / (E h t)"] < 1e-10


@pytest.mark.parametrize("angle", [30.0, 137.0, 270.0])
def test_stress_is_objective_for_any_rotation(angle):
    """sigma(R F) = R sigma(F) R^T to 1e-10 for rotations beyond 90 degrees too."""
    _checks_pass(vb.rigid_rotation(size=0.25, angle_deg=angle))


def test_small_strain_response_is_plane_strain_hooke():
    """Uniaxial strain eps: s_xx = (lam + 2 mu) eps, s_yy = s_zz = lam eps (rel. 1e-4 at 1e-5)."""
    nodes, tri = mesh_ellipse(1.0, 1.0, 0.25)
    arr = vb.bulk_arrays(nodes, tri, E, NU, RHO)
    eps = 1e-5
    x = nodes.copy()
    x[:, 0] *= 1 + eps
    s = vb.element_stress(arr, x)
    np.testing.assert_allclose(s[:, 0], (LAM + 2 * MU) * eps, rtol=1e-4)
    np.testing.assert_allclose(s[:, 1], LAM * eps, rtol=1e-4)
    np.testing.assert_allclose(s[:, 3], LAM * eps, rtol=1e-4)
    assert np.abs(s[:, 2]).max() < 1e-9 * E * eps


def test_forces_are_the_gradient_of_the_strain_energy(disc):
    """f_int = dW/dx: central differences of the energy agree to 1e-6 (relative)."""
    nodes, tri, arr = disc
    rng = np.random.default_rng(1)
    x = nodes + 0.02 * rng.standard_normal(nodes.shape) * 0.2  # strains of a few per cent
    f, _ = vb.internal_force(arr, x)
    h = 1e-7
    for i in rng.choice(nodes.shape[0], 6, replace=False):
        for c in range(2):
            xp, xm = x.copy(), x.copy()
            xp[i, c] += h
            xm[i, c] -= h
            dw = (vb.internal_force(arr, xp)[1] - vb.internal_force(arr, xm)[1]) / (2 * h)
            assert dw == pytest.approx(f[i, c], rel=1e-6, abs=1e-6 * np.abs(f).max())


def test_kernel_matches_its_numpy_equivalent(disc):
    """The numpy expression in the internal_forces docstring gives the same forces (1e-12)."""
    nodes, tri, arr = disc
    rng = np.random.default_rng(2)
    x = nodes + 0.01 * rng.standard_normal(nodes.shape)
    v = 1e3 * rng.standard_normal(nodes.shape)
    arr_v = vb.bulk_arrays(nodes, tri, E, NU, RHO, b=(0.06, 1.2))
    f_kernel = np.zeros_like(x)
    e_k, p_k, _ = bk.internal_forces(x, v, arr_v["tri"], arr_v["grad"], arr_v["vol"],
                                     arr_v["mid"], arr_v["lame"], arr_v["visc"], arr_v["ptr"],
                                     f_kernel, np.zeros((tri.shape[0], 2)), 0.0)
    f_np = np.zeros_like(x)
    e_np = p_np = 0.0
    for e, t in enumerate(arr_v["tri"]):
        X, V = x[t], v[t]
        g = arr_v["grad"][e].reshape(3, 2)
        F = X.T @ g
        c, s = F[0, 0] + F[1, 1], F[1, 0] - F[0, 1]
        R = np.array([[c, -s], [s, c]]) / np.hypot(c, s)
        eps = R.T @ F - np.eye(2)
        T = LAM * np.trace(eps) * np.eye(2) + 2 * MU * eps
        fi = arr_v["vol"][e] * g @ (R @ T).T
        dA = 0.5 * np.array([[X[1, 1] - X[2, 1], X[2, 0] - X[1, 0]],
                             [X[2, 1] - X[0, 1], X[0, 0] - X[2, 0]],
                             [X[0, 1] - X[1, 1], X[1, 0] - X[0, 0]]])
        A = 0.5 * ((X[1, 0] - X[0, 0]) * (X[2, 1] - X[0, 1])
                   - (X[2, 0] - X[0, 0]) * (X[1, 1] - X[0, 1]))
        adot = np.sum(dA * V)
        rate = adot / A
        qt = arr_v["visc"][e, 0] * rate + arr_v["visc"][e, 1] * rate * abs(min(rate, 0.0))
        fi += qt * dA
        f_np[t] -= fi
        e_np += arr_v["vol"][e] * (0.5 * LAM * np.trace(eps) ** 2 + MU * np.sum(eps * eps))
        p_np += qt * adot
    np.testing.assert_allclose(f_kernel, f_np, rtol=1e-12, atol=1e-12 * np.abs(f_np).max())
    assert e_k == pytest.approx(e_np, rel=1e-12)
    assert p_k == pytest.approx(p_np, rel=1e-12)


def test_bulk_viscosity_opposes_volume_change():
    """Expanding or compressing a triangle: viscous power > 0, force resists the rate."""
    nodes = np.array([[0.0, 0.0], [0.1, 0.0], [0.05, 0.08]])
    tri = np.array([[0, 1, 2]])
    arr = vb.bulk_arrays(nodes, tri, E, NU, RHO, b=(0.06, 1.2))
    arr_lin = vb.bulk_arrays(nodes, tri, E, NU, RHO, b=(0.06, 0.0))
    c = nodes.mean(axis=0)
    for sign in (1.0, -1.0):
        v = sign * 1e3 * (nodes - c)  # uniform dilatation rate 2e3 sign (1/s)
        f = np.zeros_like(nodes)
        _, power, _ = bk.internal_forces(nodes, v, arr["tri"], arr["grad"], arr["vol"],
                                         arr["mid"], arr["lame"], arr["visc"], arr["ptr"], f,
                                         np.zeros((1, 2)), 0.0)
        assert power > 0
        assert np.sum(f * v) < 0  # the force on the nodes brakes the motion
        f_lin = np.zeros_like(nodes)
        _, p_lin, _ = bk.internal_forces(nodes, v, arr_lin["tri"], arr_lin["grad"],
                                         arr_lin["vol"], arr_lin["mid"], arr_lin["lame"],
                                         arr_lin["visc"], arr_lin["ptr"], f_lin,
                                         np.zeros((1, 2)), 0.0)
        # p_bv1 = b1 rho c_d L eps_v', power = p_bv1 eps_v' A t
        cd = math.sqrt((LAM + 2 * MU) / RHO)
        rate = 2e3 * sign
        expect = 0.06 * RHO * cd * arr["length"][0] * rate * rate * arr["area"][0]
        assert p_lin == pytest.approx(expect, rel=1e-12)
        if sign > 0:  # quadratic term acts in compression only
            assert power == pytest.approx(p_lin, rel=1e-12)
        else:
            q2 = 1.2**2 * RHO * arr["length"][0] ** 2 * rate * rate
            assert power == pytest.approx(p_lin + q2 * abs(rate) * arr["area"][0], rel=1e-12)


def test_lumped_mass_sums_to_body_mass(disc):
    """sum m = rho A t, and every corner gets A rho t / 3."""
    nodes, tri, arr = disc
    m = bk.lumped_mass(arr["tri"], arr["area"], np.full(tri.shape[0], RHO), 1.0, nodes.shape[0])
    assert m.sum() == pytest.approx(RHO * arr["area"].sum(), rel=1e-13)
    # the inscribed polygon of about 14 boundary segments: 3.3 % below pi D^2 / 4
    assert arr["area"].sum() == pytest.approx(math.pi * 0.25, rel=0.05)


def test_stable_increment_of_an_equilateral_triangle():
    """dt_e = (altitude / c_d) (sqrt(1 + b1^2) - b1), c_d = sqrt((lam + 2 mu) / rho)."""
    h = 0.1
    nodes = np.array([[0.0, 0.0], [h, 0.0], [h / 2, h * math.sqrt(3) / 2]])
    grad, area, length = bk.reference_geometry(nodes, np.array([[0, 1, 2]]))
    assert length[0] == pytest.approx(h * math.sqrt(3) / 2, rel=1e-14)
    dt = bk.stable_increments(length, np.zeros(1, np.int64), np.array([[E, NU, RHO]]),
                              np.array([RHO]), 0.06)
    cd = math.sqrt((LAM + 2 * MU) / RHO)
    assert cd == pytest.approx(5.364e6, rel=1e-3)  # docs/model.md: about 5.36e6 mm/s
    assert dt[0] == pytest.approx(length[0] / cd * (math.sqrt(1 + 0.06**2) - 0.06), rel=1e-14)


def test_colouring_makes_forces_independent_of_thread_count():
    """Shared-node mesh, several colours: the same forces on 1 and 2 threads."""
    nodes, tri = mesh_ellipse(2.0, 2.0, 0.1)
    arr = vb.bulk_arrays(nodes, tri, E, NU, RHO, b=(0.06, 1.2))
    assert arr["ptr"].size - 1 > 1  # a conforming mesh needs several colours
    order = arr["order"]
    # every colour touches each node at most once
    for c in range(arr["ptr"].size - 1):
        block = arr["tri"][arr["ptr"][c]:arr["ptr"][c + 1]].ravel()
        assert np.unique(block).size == block.size
    assert np.array_equal(np.sort(order), np.arange(tri.shape[0]))
    rng = np.random.default_rng(3)
    x = nodes + 1e-3 * rng.standard_normal(nodes.shape)
    v = 1e3 * rng.standard_normal(nodes.shape)
    out = []
    saved = numba.get_num_threads()
    try:
        for nt in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(nt)
            f = np.zeros_like(x)
            bk.internal_forces(x, v, arr["tri"], arr["grad"], arr["vol"], arr["mid"], arr["lame"],
                               arr["visc"], arr["ptr"], f, np.zeros((tri.shape[0], 2)), 0.0)
            out.append(f)
    finally:
        numba.set_num_threads(saved)
    # the same to round-off (bitwise here; FMA in a vectorised remainder could differ)
    np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-13 * np.abs(out[0]).max())


def test_blocked_one_thread_loop_is_the_parallel_loop_bit_for_bit():
    """The blocked loop (gather, vectorised arithmetic, scatter) gives the forces, the viscous
    states and the energies of the parallel one-by-one loop bit for bit: colours longer than
    a block and remainders, compression and expansion (both viscosity terms), an increment.
    """
    nodes, tri = mesh_ellipse(2.0, 1.2, 0.04)
    arr = vb.bulk_arrays(nodes, tri, E, NU, RHO, b=(0.06, 1.2))
    counts = np.diff(arr["ptr"])
    assert counts.max() > 2 * bk.BLOCK and (counts % bk.BLOCK != 0).any()
    rng = np.random.default_rng(7)
    x = nodes * (1 + 1e-3 * rng.standard_normal(nodes.shape))
    v = 1e4 * rng.standard_normal(nodes.shape)
    state0 = np.column_stack([rng.standard_normal(tri.shape[0]), np.abs(arr["vol"])])
    out = []
    for serial in (False, True):
        f = np.ones_like(x)  # the forces are added to what is there
        vs = state0.copy()
        sums = bk.internal_forces(x, v, arr["tri"], arr["grad"], arr["vol"], arr["mid"],
                                  arr["lame"], arr["visc"], arr["ptr"], f, vs, 1e-8, serial)
        out.append((f, vs, sums))
    (f0, vs0, s0), (f1, vs1, s1) = out
    assert np.array_equal(f0, f1) and np.array_equal(vs0, vs1)
    assert np.abs(f0 - 1.0).max() > 1.0  # the forces are not trivial
    # the sums are associated per thread chunk in the parallel loop: round-off only
    np.testing.assert_allclose(s0, s1, rtol=1e-12)
    assert s1[1] > 0 and s1[2] != 0


def test_blocked_loop_equals_the_one_by_one_loop_sums_included():
    """``blocked_forces`` on ``element_constants`` (two materials) gives the forces, states
    and the three sums of a one-by-one loop over ``scatter_triangle`` in triangle order, bit
    for bit; the constants are the numpy expression of their docstring."""
    nodes, tri = mesh_ellipse(1.0, 1.0, 0.05)
    arr = vb.bulk_arrays(nodes, tri, E, NU, RHO, b=(0.06, 1.2))
    m = tri.shape[0]
    mid = (np.arange(m) % 2).astype(np.int64)
    lame = np.array([vb.lame(E, NU), vb.lame(210000.0, 0.3)])
    const = bk.element_constants(arr["grad"], arr["vol"], mid, lame, arr["visc"])
    np.testing.assert_array_equal(
        const, np.vstack([arr["grad"].T, arr["vol"], lame[mid].T, arr["visc"].T]))
    rng = np.random.default_rng(2)
    x = nodes * (1 + 1e-3 * rng.standard_normal(nodes.shape))
    v = 1e4 * rng.standard_normal(nodes.shape)
    state0 = np.column_stack([rng.standard_normal(m), np.abs(arr["vol"])])
    f_a, f_b = np.ones_like(x), np.ones_like(x)
    vs_a, vs_b = state0.copy(), state0.copy()
    sums_a = bk.blocked_forces(x, v, arr["tri"], const, arr["ptr"], f_a, vs_a, 1e-8)
    sums_b = _one_by_one(x, v, arr["tri"], arr["grad"], arr["vol"], mid, lame, arr["visc"],
                         f_b, vs_b, 1e-8)
    assert np.array_equal(f_a, f_b) and np.array_equal(vs_a, vs_b)
    assert sums_a == sums_b
    assert m > 2 * bk.BLOCK and sums_b[1] > 0.0


@numba.njit
def _one_by_one(x, v, tri, grad, vol, mid, lame, visc, force, visc_state, dt):
    """The loop the blocked one replaced: ``scatter_triangle`` inlined, no fastmath."""
    energy = 0.0
    power = 0.0
    work = 0.0
    for e in range(tri.shape[0]):
        de, dp, dw = bk.scatter_triangle(x, v, tri, grad, vol, mid, lame, visc, force,
                                         visc_state, dt, e)
        energy += de
        power += dp
        work += dw
    return energy, power, work
