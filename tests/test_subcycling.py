"""Multi-time-step integration (subcycling): levels, wave speed, energy, the rail's preload.

A triangle of level ``l`` steps every ``2^l`` increments
(:func:`sandrepro.elements.triangle.subcycled_forces`). The checks against exact answers:
the P-wave speed through a subcycled strip, energy conservation of a free vibration with
half the body subcycled, the same trajectory as single-rate stepping to the integration
error, bit-identity when every level is 0, and the wheel-rail preload (Hertz) unchanged.
"""

import numpy as np
import pytest
from robustness_helpers import COARSE

from sandrepro import wheel_rail as wr
from sandrepro.elements import triangle as bk
from sandrepro.geometry.particles import mesh_ellipse
from sandrepro.solver.model import Model
from sandrepro.solver.solver import Solver
from sandrepro.verify import bulk as vb
from sandrepro.verify.wheel_rail_cases import paper_config_with

QUARTZ = np.array([[63000.0, 0.22, 2.5e-9]])


def test_node_levels_follow_the_triangles_around_them_and_triangles_their_fastest_node():
    # a strip of 4 triangles: 0-1-2 | 1-2-3 | 2-3-4 | 3-4-5
    tri = np.array([[0, 1, 2], [1, 2, 3], [2, 3, 4], [3, 4, 5]])
    dt_e = np.array([1.5, 4.0, 8.0, 100.0])
    node, t = bk.subcycling_levels(tri, dt_e, 1.0, 3, 7)
    # own levels of the triangles 0, 2, 3, 3 (the last one clipped at 3)
    assert node.tolist() == [0, 0, 0, 2, 3, 3, 0]  # node 6 is in no triangle
    assert t.tolist() == [0, 0, 0, 2]
    keep = np.zeros(7, bool)
    keep[4] = True
    node, t = bk.subcycling_levels(tri, dt_e, 1.0, 3, 7, keep)
    assert node.tolist() == [0, 0, 0, 2, 0, 3, 0] and t.tolist() == [0, 0, 0, 0]
    node, t = bk.subcycling_levels(tri, dt_e, 1.0, 0, 7)
    assert not node.any() and not t.any()


def test_solver_refuses_bad_levels():
    nodes, tri = mesh_ellipse(1.0, 1.0, 0.2)
    model = Model(nodes, tri, QUARTZ)
    n = nodes.shape[0]
    with pytest.raises(ValueError, match="one level"):
        Solver(model, node_level=np.ones(3, np.int64))
    with pytest.raises(ValueError, match="one level"):
        Solver(model, node_level=np.full(n, 9))


def _vibration(level_of, steps=4000, ratio=4):
    """Free vibration of the unit disc, no viscosity; triangles right of x = 0 at
    ``level_of`` (0: all every step), at a quarter of the safe increment."""
    nodes, tri = mesh_ellipse(1.0, 1.0, 0.1)
    model = Model(nodes, tri, QUARTZ, bulk_viscosity=(0.0, 0.0),
                  initial_velocity=vb.vibration_velocity(nodes, 1e4, 2e4))
    level = np.where(nodes[:, 0] > 0.0, level_of, 0).astype(np.int64)
    probe = Solver(model)
    s = Solver(model, dt=probe.dt / ratio, node_level=level)
    st = s.initial_state()
    h = s.run(st, steps, 20)
    return s, st, h


def test_subcycled_free_vibration_conserves_energy_and_follows_single_rate():
    """Half the disc at 4x the increment of the other half (its own safe one): the energy
    balance stays within 1 % of the strain energy exchanged, and the positions stay
    within 1 % of the motion of a single-rate run."""
    s0, st0, h0 = _vibration(0)
    s2, st2, h2 = _vibration(2)
    assert s2.element_update_fraction == pytest.approx(
        np.mean(np.where(s2.triangle_level == 2, 0.25, 1.0)))
    assert 0.55 < s2.element_update_fraction < 0.75
    assert h2["balance_error"].max() < 2e-3  # 5e-4 measured; single-rate 1.5e-7
    assert h2["strain"].max() > 0.3 * h2["kinetic"].max()  # a real exchange
    # the same model order in both: compare node by node
    u0 = st0.x - s0.model.nodes
    u2 = st2.x - s2.model.nodes
    assert np.abs(u2 - u0).max() < 3e-3 * np.abs(u0).max()  # 7e-4 measured


def test_all_levels_zero_is_bit_identical_to_no_levels():
    nodes, tri = mesh_ellipse(1.0, 1.0, 0.1)
    model = Model(nodes, tri, QUARTZ, initial_velocity=vb.vibration_velocity(nodes, 1e4, 2e4))
    a = Solver(model)
    b = Solver(model, node_level=np.zeros(nodes.shape[0], np.int64))
    sa, sb = a.initial_state(), b.initial_state()
    a.run(sa, 500, 50)
    b.run(sb, 500, 50)
    assert np.array_equal(sa.x, sb.x) and np.array_equal(sa.acc, sb.acc)


def test_p_wave_crosses_a_subcycled_strip_at_the_constrained_wave_speed():
    """1D strain strip; the nodes beyond 8 mm step at 4x the increment (level 2): the wave
    arrives at the two stations at sqrt((lam + 2 mu) / rho) within 2 %."""
    res = vb.wave_speed(stations=(10.0, 16.0), subcycled_beyond=8.0, level=2)
    assert res["passed"], res
    assert res["checks"][0]["rel_error"] < 0.02


@pytest.mark.parametrize("levels", [4])
def test_subcycled_rail_preload_is_the_single_rate_one(levels):
    """The wheel pressed into the rail: load, Hertz half-width and peak pressure within
    1e-3 of single-rate stepping (3e-6 measured); the balance closes as single-rate."""
    out = []
    for lv in (0, levels):
        cfg = paper_config_with({**COARSE, "simulation.subcycling_levels": lv})
        setup = wr.build(cfg, None, "braking")
        st = setup.solver.initial_state()
        ws = wr.initial_wheel_state(setup)
        pre = wr.settle_preload(setup, st, ws)
        e = wr.energies(setup, st, ws)
        out.append((setup, pre, e))
    (s0, p0, e0), (s1, p1, e1) = out
    assert s0.solver.element_update_fraction == 1.0
    assert s1.solver.element_update_fraction < 0.7  # 0.58 on this rail
    assert p1["settled"]
    for key in ("F_y", "half_width_mm", "peak_pressure_MPa", "wheel_sink_mm"):
        assert p1[key] == pytest.approx(p0[key], rel=1e-3), key
    assert e1["energy_balance_error"] < 1e-4  # 2e-6 measured, as single-rate


def test_a_level_past_the_own_stable_increment_blows_up():
    """The level rule matters: half the disc at 8x a quarter of the safe increment (twice
    its own) does not stay bounded."""
    _, st, h = _vibration(3, steps=2000)
    assert not np.isfinite(h["balance_error"][-1]) or h["balance_error"].max() > 1.0
