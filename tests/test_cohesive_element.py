"""The zero-thickness cohesive element kernel (COH2D4 equivalent) and its verification case.

One element of length 0.1 mm, thickness 1 mm (area 0.1 mm^2) unless stated. Paper law:
G_c = 0.1 N/mm in mode I and 0.2 N/mm in mode II, so a fully separated element has
dissipated 0.01 mJ and 0.02 mJ.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from sandrepro import verify
from sandrepro.elements.cohesive import (
    cohesive_forces,
    cohesive_stiffness_dt,
    element_update,
    kernel_parameters,
)
from sandrepro.geometry.cohesive_insertion import cohesive_normals, insert_cohesive
from sandrepro.materials.traction_separation import mixed_mode_openings, params_array
from sandrepro.verify.cohesive import drive_opening_path, drive_opening_sequence

P = params_array()
K_N, K_S, N_MAX, S_MAX = P[:4]
L = 0.1
CONN = np.array([[0, 1, 2, 3]], dtype=np.int64)


def closed_element(length=L):
    """Nodes of one closed element on the x axis: bottom 0 -> 1, top 3 on 0, 2 on 1."""
    return np.array([[0.0, 0.0], [length, 0.0], [length, 0.0], [0.0, 0.0]])


def call(x, conn=CONN, params=P, state=None, deleted_dtype=np.bool_):
    """Run the kernel once; return (energy, newly_deleted, force, state)."""
    n = conn.shape[0]
    if state is None:
        state = {
            "deleted": np.zeros(n, dtype=deleted_dtype),
            "history": np.zeros((n, 2)),
            "damage": np.zeros((n, 2)),
            "dissipated": np.zeros(n),
        }
    force = np.zeros_like(x)
    energy, newly = cohesive_forces(
        x, conn, state["deleted"], state["history"], state["damage"], params, force,
        state["dissipated"],
    )
    return energy, newly, force, state


def opened(u, length=L):
    """Closed element with the top face translated by u = (u_x, u_y) mm."""
    x = closed_element(length)
    x[2:] += u
    return x


def rotation(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def moment(x, f):
    return float(np.sum(x[:, 0] * f[:, 1] - x[:, 1] * f[:, 0]))


def _separate(direction, g_ref, d_mf):
    """Drive to separation with 2e-7 mm steps; check work, booked Y dD and final opening."""
    step = 2e-7  # mm
    amps = step * np.arange(1, 200_001, dtype=np.float64)
    t_n, t_s, damage, elastic, diss, gone = drive_opening_path(
        amps, np.array(direction), P, L, True
    )
    assert gone[-1], "element never separated"
    t_along = t_n * direction[0] + t_s * direction[1]
    a = np.concatenate([[0.0], amps[: t_n.size]])
    t = np.concatenate([[0.0], t_along])
    work = float(np.sum(0.5 * (t[1:] + t[:-1]) * np.diff(a)))
    assert work == pytest.approx(g_ref, rel=1e-3)  # N/mm, trapezoidal rule
    # Y dD by the trapezoidal rule: second order in the step (measured 1.5e-9 in mode I).
    assert diss[-1] / (L * 1.0) == pytest.approx(g_ref, rel=1e-8)
    assert amps[t_n.size - 1] == pytest.approx(d_mf, abs=2 * step)


def test_single_element_dissipates_mode_I_energy():
    _separate((1.0, 0.0), 0.1, 0.0080)  # G_n = 0.1 N/mm, d_mf = 2 G_n / N = 0.0080 mm


def test_single_element_dissipates_mode_II_energy():
    _separate((0.0, 1.0), 0.2, 0.2 / 6.0)  # G_s = 0.2 N/mm, d_mf = 2 G_s / S = 0.0333 mm


def test_jump_past_final_opening_dissipates_full_mode_I_energy():
    x = opened((0.0, 0.05))  # far beyond d_mf = 0.008 mm in one step
    energy, newly, force, st = call(x)
    assert newly == 1 and st["deleted"][0]
    assert st["dissipated"][0] == pytest.approx(0.1 * L, rel=1e-12)  # mJ
    assert energy == 0.0 and np.all(force == 0.0)


def test_peak_traction_meets_quadratic_criterion_at_mixed_mode():
    mix = math.radians(45.0)
    direction = np.array([math.cos(mix), math.sin(mix)])
    _, d_m0, d_mf, g_c, _ = mixed_mode_openings(direction[0], direction[1], *P[:7])
    amps = np.linspace(d_mf / 40000, 1.01 * d_mf, 40000)
    t_n, t_s, *_ = drive_opening_path(amps, direction, P, L, True)
    crit = (np.maximum(t_n, 0) / N_MAX) ** 2 + (t_s / S_MAX) ** 2
    k = int(np.argmax(crit))
    assert crit[k] == pytest.approx(1.0, rel=2e-3)
    assert amps[k] == pytest.approx(d_m0, rel=2e-3)


def test_work_equals_elastic_plus_dissipated_along_the_path():
    mix = math.radians(60.0)
    direction = np.array([math.cos(mix), math.sin(mix)])
    step = 1e-7
    # Load into softening, unload half-way, reload to separation.
    up = step * np.arange(1, 60_001)
    down = up[-1] - step * np.arange(1, 30_001)
    again = down[-1] + step * np.arange(1, 200_001)
    amps = np.concatenate([up, down, again])
    t_n, t_s, damage, elastic, diss, gone = drive_opening_path(amps, direction, P, L, True)
    assert gone[-1]
    a = np.concatenate([[0.0], amps[: t_n.size]])
    t = np.concatenate([[0.0], t_n * direction[0] + t_s * direction[1]])
    work = np.cumsum(0.5 * (t[1:] + t[:-1]) * np.diff(a)) * L  # mJ
    np.testing.assert_allclose(work, elastic + diss, rtol=0, atol=1e-5 * work.max())
    assert diss[-1] == pytest.approx(0.136 * L, rel=1e-9)  # BK G_c at 60 deg


def _segments(*corners, n=40_000):
    """Openings (normal, tangential) in mm along straight legs between the corners."""
    legs = []
    for a, b in zip(corners[:-1], corners[1:]):
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        legs.append(np.asarray(a) + (np.asarray(b) - np.asarray(a)) * t)
    return np.concatenate(legs)


def _path_work(openings, t_n, t_s):
    """Cumulative work of the tractions along the openings, trapezoidal rule (mJ)."""
    m = t_n.size
    o = np.concatenate([[[0.0, 0.0]], openings[:m]])
    t = np.concatenate([[[0.0, 0.0]], np.stack([t_n, t_s], axis=1)])
    return np.cumsum(np.sum(0.5 * (t[1:] + t[:-1]) * np.diff(o, axis=0), axis=1)) * L


@pytest.mark.parametrize("path", ["shear_unload_open", "spiral"])
def test_work_equals_elastic_plus_dissipated_when_the_mix_changes_under_damage(path):
    # Shear to 0.004 mm (D = 0.91 in mode II), unload, open in mode I: the mode I law
    # raises D to 0.947 at once at a small opening. Booking phi(D) - phi(D_old) at the
    # current mix gave 17 % more dissipation than the work done on this path; Y dD
    # books what the damage takes from the recoverable energy (measured 1.4e-10).
    # Spiral: the mix turns from mode I to mode II while the opening grows (3e-7).
    if path == "shear_unload_open":
        openings = _segments((0.0, 0.0), (0.0, 0.004), (0.0, 0.0), (0.01, 0.0))
    else:
        theta = np.linspace(0.0, 0.5 * math.pi, 400_000)[1:]
        radius = np.linspace(0.0, 0.04, 400_000)[1:]
        openings = np.stack([radius * np.cos(theta), radius * np.sin(theta)], axis=1)
    t_n, t_s, damage, elastic, diss, gone = drive_opening_sequence(openings, P, L, True)
    assert gone[-1]
    work = _path_work(openings, t_n, t_s)
    np.testing.assert_allclose(elastic + diss, work, rtol=0, atol=2e-6 * work.max())


def test_compression_never_damages():
    d0 = N_MAX / K_N
    for dn in np.linspace(-d0 / 10, -10 * d0, 50):
        energy, newly, force, st = call(opened((0.0, dn)))
        assert newly == 0
        assert np.all(st["damage"] == 0.0) and np.all(st["history"] == 0.0)
        t_n = -(force[2, 1] + force[3, 1]) / L
        assert t_n == pytest.approx(K_N * dn, rel=1e-12)
        assert energy == pytest.approx(0.5 * K_N * dn**2 * L, rel=1e-12)


def test_damaged_element_carries_full_stiffness_in_compression():
    energy, _, _, st = call(opened((0.0, 5e-3)))
    assert np.all(st["damage"] > 0.9)
    dn = -2e-4
    energy, _, force, st = call(opened((0.0, dn)), state=st)
    t_n = -(force[2, 1] + force[3, 1]) / L
    assert t_n == pytest.approx(K_N * dn, rel=1e-12)
    assert energy == pytest.approx(0.5 * K_N * dn**2 * L, rel=1e-12)


def test_opening_pulls_the_faces_together():
    d = 1e-4  # mm, elastic
    energy, _, force, _ = call(opened((0.0, d)))
    # Each node pair carries k_n d L / 2 = 0.315 N along the normal.
    np.testing.assert_allclose(force[:, 1], [0.315, 0.315, -0.315, -0.315], rtol=1e-12)
    assert energy == pytest.approx(0.5 * K_N * d**2 * L, rel=1e-12)


def test_forces_are_equal_and_opposite_on_faces():
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = closed_element() + rng.normal(0.0, 3e-3, (4, 2))  # softening mixed-mode state
        x = x @ rotation(rng.uniform(0, 2 * np.pi)).T + rng.normal(0, 1.0, 2)
        energy, newly, force, st = call(x)
        if newly:
            continue
        scale = np.abs(force).max()
        assert scale > 0
        np.testing.assert_allclose(force.sum(axis=0), 0.0, atol=1e-13 * scale)
        assert abs(moment(x, force)) < 1e-13 * scale * 1.0  # lever arms of order 1 mm


def test_forces_are_the_gradient_of_elastic_energy():
    rng = np.random.default_rng(3)
    h = 1e-9  # mm
    # Elastic state, and a damaged state unloaded below its history maximum whose damage
    # (0.99, above the history formula for any mode mix) stays frozen under perturbation.
    for history, d_in in ((0.0, 0.0), (4e-3, 0.99)):
        x = closed_element() + rng.normal(0.0, 5e-5, (4, 2))  # openings below onset
        x = x @ rotation(0.4).T

        def energy_of(xx, history=history, d_in=d_in):
            st = {"deleted": np.zeros(1, np.bool_), "history": np.full((1, 2), history),
                  "damage": np.full((1, 2), d_in), "dissipated": np.zeros(1)}
            e, _, f, st = call(xx, state=st)
            return e, f, st

        e0, f0, st0 = energy_of(x)
        np.testing.assert_array_equal(st0["damage"], d_in)  # frozen (secant) state
        fd = np.zeros_like(x)
        for i in range(4):
            for j in range(2):
                xp, xm = x.copy(), x.copy()
                xp[i, j] += h
                xm[i, j] -= h
                fd[i, j] = -(energy_of(xp)[0] - energy_of(xm)[0]) / (2 * h)
        np.testing.assert_allclose(f0, fd, rtol=0, atol=1e-6 * np.abs(f0).max())


def test_rigid_rotation_of_intact_element_gives_no_force():
    x = closed_element() @ rotation(math.pi / 2).T + np.array([3.0, -2.0])
    energy, newly, force, st = call(x)
    assert energy == 0.0 and newly == 0
    np.testing.assert_allclose(force, 0.0, atol=1e-15)
    assert np.all(st["history"] == 0.0)


def test_rotated_open_element_gives_rotated_forces():
    x = opened((2e-4, 1.5e-4))
    e0, _, f0, st0 = call(x)
    r = rotation(math.radians(137.0))
    e1, _, f1, st1 = call(x @ r.T + np.array([0.3, 0.7]))
    assert e1 == pytest.approx(e0, rel=1e-10)
    np.testing.assert_allclose(f1, f0 @ r.T, rtol=0, atol=1e-10 * np.abs(f0).max())
    np.testing.assert_allclose(st1["damage"], st0["damage"], atol=1e-10)


def test_deleted_element_carries_no_force():
    x = opened((1e-4, 2e-4))
    st = {"deleted": np.ones(1, np.bool_), "history": np.zeros((1, 2)),
          "damage": np.zeros((1, 2)), "dissipated": np.zeros(1)}
    energy, newly, force, st = call(x, state=st)
    assert energy == 0.0 and newly == 0
    assert np.all(force == 0.0) and np.all(st["history"] == 0.0)


def test_fully_damaged_element_is_deleted_once_and_stays_deleted():
    x = opened((0.0, 0.02))
    energy, newly, force, st = call(x, deleted_dtype=np.uint8)
    assert newly == 1 and st["deleted"][0] == 1
    assert np.all(st["damage"] == 1.0)
    # Closing the faces again gives nothing: no compression, no force.
    energy, newly, force, st = call(opened((0.0, -1e-3)), state=st)
    assert newly == 0 and energy == 0.0 and np.all(force == 0.0)
    assert st["dissipated"][0] == pytest.approx(0.1 * L, rel=1e-12)


def test_configurable_deletion_threshold_books_the_remaining_energy_as_dissipated():
    p = params_array(damage_delete=0.9)
    _, d_m0, d_mf, _, _ = mixed_mode_openings(1.0, 0.0, *P[:7])
    d_u = 0.99 * d_mf  # D > 0.9 at both points
    st = None
    for a in np.linspace(d_mf / 2000, d_u, 2000):
        energy, newly, _, st = call(opened((0.0, a)), params=p, state=st)
        if newly:
            break
    assert newly == 1
    assert st["damage"].min() >= 0.9
    # Work to the deletion point = dissipated (the elastic remainder is booked there too).
    a_del = st["history"][0, 0]
    t0 = K_N * d_m0
    t_del = t0 * (d_mf - a_del) / (d_mf - d_m0)
    work = 0.5 * t0 * d_m0 + 0.5 * (t0 + t_del) * (a_del - d_m0)  # N/mm, bilinear area
    # 2000 steps to 0.99 d_mf: Y dD within 1e-5 (measured 1.5e-6) of the bilinear area.
    assert st["dissipated"][0] == pytest.approx(work * L, rel=1e-5)
    assert st["dissipated"][0] < 0.1 * L


def test_damage_grows_monotonically_when_mode_mix_changes():
    _, d_m0, d_mf, _, _ = mixed_mode_openings(1.0, 0.0, *P[:7])
    st = None
    energy, _, _, st = call(opened((0.0, 0.5 * d_mf)), state=st)
    d1 = st["damage"].copy()
    assert np.all(d1 > 0.5)
    # Pure shear at the same effective opening: the mode II law alone would give less.
    energy, _, _, st = call(opened((0.5 * d_mf, 0.0)), state=st)
    assert np.all(st["damage"] >= d1)
    energy, _, _, st = call(opened((0.0, 0.0)), state=st)
    assert np.all(st["damage"] >= d1)


def test_kernel_frame_matches_insertion_convention():
    # Two triangles sharing the edge (0,0)-(1,0)... scaled to 0.1 mm.
    nodes = 0.1 * np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8], [0.5, -0.8]])
    mesh = insert_cohesive(nodes, np.array([[0, 1, 2], [1, 0, 3]]))
    assert mesh.n_cohesive == 1
    normal = cohesive_normals(mesh.nodes, mesh.cohesive)[0]
    top_tri = mesh.cohesive_triangles[0, 1]
    x = mesh.nodes.copy()
    x[mesh.triangles[top_tri]] += 1e-4 * normal  # move triangle B away from A
    energy, _, force, _ = call(x, conn=mesh.cohesive)
    top = mesh.cohesive[0, 2:]
    bottom = mesh.cohesive[0, :2]
    # The faces separated (tension): top nodes pulled back along -n, bottom along +n.
    assert np.all(force[top] @ normal < 0) and np.all(force[bottom] @ normal > 0)
    np.testing.assert_allclose(force[top] @ normal, -0.5 * K_N * 1e-4 * 0.1, rtol=1e-12)
    assert energy == pytest.approx(0.5 * K_N * 1e-8 * 0.1, rel=1e-12)


def test_zero_length_element_is_skipped_without_nan():
    x = np.zeros((4, 2))
    energy, newly, force, st = call(x)
    assert energy == 0.0 and newly == 0 and np.all(force == 0.0)
    assert np.all(np.isfinite(st["damage"]))


def test_stable_dt_of_pair_springs():
    x = closed_element()
    mass = np.array([1e-12, 2e-12, 3e-12, 4e-12])
    k = K_N * L / 2 * 1.0  # 3150 N/mm
    dt_ref = min(2 / math.sqrt(k * (1 / 1e-12 + 1 / 4e-12)),
                 2 / math.sqrt(k * (1 / 2e-12 + 1 / 3e-12)))
    assert cohesive_stiffness_dt(x, CONN, mass, P) == pytest.approx(dt_ref, rel=1e-12)
    assert cohesive_stiffness_dt(x, CONN[:0], mass, P) == math.inf


def test_verify_cohesive_single_passes_default_angles():
    r = verify.run("cohesive-single")
    failed = [c["quantity"] for c in r["checks"] if not c["passed"]]
    assert r["passed"], failed
    names = [c["quantity"] for c in r["checks"]]
    for mix in (0, 30, 60, 90):
        assert any(n.startswith(f"mix={mix}deg dissipated energy") for n in names)
    g = {c["quantity"]: c["measured"] for c in r["checks"]}
    assert g["mix=0deg dissipated energy, work of traction (N/mm)"] == pytest.approx(0.1, rel=0.01)
    assert g["mix=90deg dissipated energy, work of traction (N/mm)"] == pytest.approx(0.2, rel=0.01)


def test_verify_cohesive_single_takes_overrides_and_one_angle():
    r = verify.run("cohesive-single", mix=45, k_s=63000.0, G_s=0.3)
    assert r["passed"]
    e = next(c for c in r["checks"] if c["quantity"].startswith("mix=45deg dissipated energy, w"))
    # k_n = k_s: B = 1/2, G_c = 0.1 + 0.2 / 4 = 0.15 N/mm.
    assert e["reference"] == pytest.approx(0.15, rel=1e-12)
    with pytest.raises(ValueError):
        verify.run("cohesive-single", mix=120)


def _bits(a):
    """The bit patterns of a float array (tells -0.0 from 0.0 and NaNs apart)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("damage_delete", [None, 0.0])
def test_blocked_kernel_equals_the_one_by_one_loop_bit_for_bit(damage_delete):
    """``cohesive_forces`` (blocks: a vectorised elastic trial, the full law where flagged)
    gives the forces, states and sums of a one-by-one loop over ``element_update``, bit for
    bit, on a mix of elastic, softening, damaged, deleted, failing and degenerate elements,
    undamaged points whose history alone is past onset, damage exactly 1 at one point and
    -0.0 damage, over eight full blocks and a partial one; and with a deletion threshold
    of 0 (every element deleted at once, unflagged ones included)."""
    from sandrepro.elements.cohesive import BLOCK
    from sandrepro.geometry.particles import mesh_ellipse

    nodes, tri = mesh_ellipse(2.0, 2.0, 0.1)
    mesh = insert_cohesive(nodes, tri)
    m = 8 * BLOCK + 39
    assert mesh.cohesive.shape[0] >= m
    conn = mesh.cohesive[:m]
    params = params_array(damage_delete=damage_delete)
    rng = np.random.default_rng(5)
    x = mesh.nodes + 2e-4 * rng.standard_normal(mesh.nodes.shape)  # onset: 3.8-4.0e-4 mm
    x[conn[7]] = x[conn[7, 0]]  # a degenerate element (zero mid-line)
    damage = np.where(rng.random((m, 2)) < 0.1, rng.random((m, 2)), 0.0)
    damage[11] = 1.0 - 1e-10  # past the default threshold: deleted whatever its opening
    x[conn[11, 2:]] += 0.01
    damage[13] = (1.0, 0.0)  # one point fully damaged
    damage[17] = (-0.0, -0.0)
    history = np.where(damage > 0.0, 1e-3, 0.0) + np.where(rng.random((m, 2)) < 0.2, 3e-4, 0.0)
    history[200:260] = 4.5e-4  # undamaged, past onset by its history only
    damage[200:260] = 0.0
    x[conn[200:260, 2:]] = x[conn[200:260, 1::-1]]  # closed: small openings
    deleted = rng.random(m) < 0.05
    deleted[[7, 11, 13, 17]] = False
    dissipated = rng.random(m)
    a = [deleted.astype(np.uint8), history.copy(), damage.copy(), dissipated.copy()]
    b = [deleted.astype(np.uint8), history.copy(), damage.copy(), dissipated.copy()]
    f_a, f_b = np.zeros_like(x), np.zeros_like(x)
    sums_a = cohesive_forces(x, conn, a[0], a[1], a[2], params, f_a, a[3])
    sums_b = _one_by_one(x, conn, b[0], b[1], b[2], params, f_b, b[3])
    assert _bits(sums_a[0]) == _bits(sums_b[0]) and sums_a[1] == sums_b[1]
    assert np.array_equal(_bits(f_a), _bits(f_b))
    assert np.array_equal(a[0], b[0])
    for u, w in zip(a[1:], b[1:]):
        assert np.array_equal(_bits(u), _bits(w))
    if damage_delete is not None:
        assert b[0].sum() == m - 1 and not b[0][7]  # all but the degenerate one
        return
    grew = (b[2] > damage).any(axis=1)
    elastic = (b[2] == 0.0).all(axis=1) & ~deleted
    assert sums_b[1] >= 1 and grew.sum() > 200 and elastic.sum() > 400
    assert (b[2][200:260] > 0.0).any()  # the history-only points softened


@numba.njit(fastmath={"contract"})
def _one_by_one(x, conn, deleted, history, damage, params, force, dissipated):
    """The loop the blocked kernel replaced: ``element_update`` for each element in order."""
    k_n, k_s, n_max, s_max, g_n, g_s, eta, thick, d_delete = kernel_parameters(params)
    energy = 0.0
    newly = 0
    for e in range(conn.shape[0]):
        ee, nd = element_update(x, conn, deleted, history, damage, force, dissipated, e,
                                k_n, k_s, n_max, s_max, g_n, g_s, eta, thick, d_delete)
        energy += ee
        newly += nd
    return energy, newly
