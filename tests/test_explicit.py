"""Explicit driver: energy conservation and balance, boundary conditions, platens, mass
scaling, determinism. Units: mm, N, MPa, t, s; energies mJ.
"""

import numba
import numpy as np
import pytest

from sandrepro.geometry.cohesive_insertion import insert_cohesive
from sandrepro.geometry.particles import mesh_ellipse
from sandrepro.solver.model import Model, RigidPlane
from sandrepro.solver.solver import DEFAULT_SAFETY, Solver
from sandrepro.solver.state import ACC_N_DELETED
from sandrepro.verify import bulk as vb

QUARTZ = np.array([[63000.0, 0.22, 2.5e-9]])


@pytest.fixture(scope="module")
def disc():
    return mesh_ellipse(1.0, 1.0, 0.1)


@pytest.fixture(scope="module")
def cohesive_disc(disc):
    return insert_cohesive(*disc)


def test_free_vibration_conserves_energy():
    """10,000 steps, no viscosity, strain energy up to 40 % of the total: drift < 0.5 %."""
    res = vb.energy()
    assert res["passed"], res
    assert res["max_strain_energy_fraction"] > 0.3  # a real exchange, not just spin
    assert res["checks"][0]["measured"] < 5e-3


def test_energy_error_is_second_order_in_the_increment(disc):
    """Halving dt divides the energy oscillation by about 4 (bounded, no drift)."""
    nodes, tri = disc
    errs = []
    for safety in (0.8, 0.4):
        model = Model(nodes, tri, QUARTZ, bulk_viscosity=(0.0, 0.0),
                      initial_velocity=vb.vibration_velocity(nodes, 1e4, 2e4))
        s = Solver(model, safety=safety)
        st = s.initial_state()
        h = s.run(st, int(2000 * 0.8 / safety), int(20 * 0.8 / safety))
        errs.append(h["balance_error"].max())
    assert 3.0 < errs[0] / errs[1] < 5.0


def test_bulk_viscosity_dissipates_and_balance_closes(disc):
    """b1 = 0.06, b2 = 1.2: E_visc > 10 % of the initial energy, balance error < 0.5 %."""
    nodes, tri = disc
    model = Model(nodes, tri, QUARTZ, bulk_viscosity=(0.06, 1.2),
                  initial_velocity=vb.vibration_velocity(nodes, 1e4, 2e4))
    s = Solver(model)
    st = s.initial_state()
    h = s.run(st, 10000, 500)
    e0 = h["total"][0]
    assert h["viscous"][-1] > 0.1 * e0
    assert np.all(np.diff(h["viscous"]) >= 0)
    assert (h["kinetic"] + h["strain"])[-1] < 0.9 * e0
    assert h["balance_error"].max() < 5e-3


def test_cohesive_disc_vibration_conserves_energy(cohesive_disc):
    """Intact cohesive layer (no damage): bulk + cohesive + kinetic energy kept within 0.5 %."""
    m = cohesive_disc
    model = Model.from_mesh(m, bulk_viscosity=(0.0, 0.0),
                            initial_velocity=vb.vibration_velocity(m.nodes, 1000.0, 2e3))
    s = Solver(model)
    st = s.initial_state()
    h = s.run(st, 5000, 100)
    assert st.damage.max() == 0.0
    assert h["cohesive"].max() > 0.2 * h["total"][0]  # the cohesive layer stores energy
    assert h["balance_error"].max() < 5e-3


def test_impulsive_start_balances_to_round_off(disc):
    """Velocity jump across x = 0 (every mode excited), with viscosity: the central-difference
    kinetic energy and the trapezoidal viscous work close the balance to 1e-4."""
    nodes, tri = disc
    v0 = np.zeros_like(nodes)
    v0[:, 0] = np.where(nodes[:, 0] > 0, 1.0, -1.0) * 5000.0
    for b in ((0.0, 0.0), (0.06, 1.2)):
        s = Solver(Model(nodes, tri, QUARTZ, bulk_viscosity=b, initial_velocity=v0))
        st = s.initial_state()
        h = s.run(st, 1500, 50)
        assert h["balance_error"].max() < 1e-4
        if b[0]:
            assert h["viscous"][-1] > 0.5 * h["total"][0]


def test_fracture_energy_enters_the_balance(cohesive_disc):
    """A disc torn apart by an initial velocity: elements deleted, balance error < 3 %.

    The residual (about 2 %, independent of dt) is the cohesive kernel's own
    bookkeeping: replaying its forces alone, its elastic + dissipated energy exceeds
    the trapezoidal work of its forces by about 3 % of the fracture energy (mode mix
    changing along the opening path)."""
    m = cohesive_disc
    v0 = np.zeros_like(m.nodes)
    v0[:, 0] = np.where(m.nodes[:, 0] > 0, 1.0, -1.0) * 20000.0
    model = Model.from_mesh(m, bulk_viscosity=(0.06, 1.2), initial_velocity=v0)
    s = Solver(model)
    st = s.initial_state()
    h = s.run(st, 1500, 50)
    assert st.acc[ACC_N_DELETED] > 10
    assert h["fracture"][-1] > 0.0
    assert h["balance_error"].max() < 3e-2


def test_prescribed_velocity_work_balances(cohesive_disc):
    """Caps |y| > 0.9 R squeezed at 1 m/s (smooth ramp): W_ext > 0, balance < 1 %, reactions
    equal and opposite."""
    m = cohesive_disc
    x = m.nodes
    r = 0.5
    pres = np.zeros((m.n_nodes, 2), bool)
    vel = np.zeros((m.n_nodes, 2))
    top, bot = x[:, 1] > 0.9 * r, x[:, 1] < -0.9 * r
    pres[top | bot, 1] = True
    vel[top, 1], vel[bot, 1] = -1000.0, 1000.0
    model = Model.from_mesh(m, prescribed=pres, prescribed_velocity=vel, ramp_time=2e-6)
    s = Solver(model)
    st = s.initial_state()
    h = s.run(st, 1000, 50)
    # displacement of a prescribed node = v D(t)
    t = st.time
    assert x[top, 1][0] - st.x[top, 1][0] == pytest.approx(1000.0 * (t - 1e-6), rel=1e-9)
    assert h["external_work"][-1] > 0
    assert h["balance_error"].max() < 1e-2
    react = st.reaction
    top_dofs = np.isin(s.bc.pres_dofs // 2, np.flatnonzero(top))
    # dynamic: top and bottom reactions differ by the momentum rate of the disc
    assert react[top_dofs].sum() == pytest.approx(-react[~top_dofs].sum(), rel=0.15)


def test_fixed_dofs_do_not_move(disc):
    nodes, tri = disc
    fixed = np.zeros((nodes.shape[0], 2), bool)
    fixed[nodes[:, 0] < -0.4, :] = True
    load = np.zeros_like(nodes)
    load[nodes[:, 0] > 0.45, 0] = 1.0
    model = Model(nodes, tri, QUARTZ, fixed=fixed, external_force=load, load_ramp_time=1e-6)
    s = Solver(model)
    st = s.initial_state()
    h = s.run(st, 500, 50)
    assert np.array_equal(st.x[fixed], nodes[fixed])
    assert h["external_work"][-1] > 0
    assert h["balance_error"].max() < 1e-2


def test_platen_contact_squeezes_and_balances(cohesive_disc):
    """Two rigid platens approach at 2 m/s: equal and opposite loads, balance < 1 %."""
    m = cohesive_disc
    r = 0.5
    be = np.unique(m.boundary_edges)
    planes = [
        RigidPlane(point=np.array([0.0, r]), normal=np.array([0.0, -1.0]), nodes=be,
                   stiffness=5e4, velocity=np.array([0.0, -2000.0])),
        RigidPlane(point=np.array([0.0, -r]), normal=np.array([0.0, 1.0]), nodes=be,
                   stiffness=5e4, velocity=np.array([0.0, 2000.0])),
    ]
    model = Model.from_mesh(m, planes=planes, ramp_time=1e-6)
    s = Solver(model)
    assert s.dt_contact < np.inf
    st = s.initial_state()
    h = s.run(st, 1500, 50)
    pf = h["platen_force"]
    assert pf[-1, 0, 1] < 0 < pf[-1, 1, 1]  # the top platen pushes down, the bottom up
    assert pf[-1, 0, 1] == pytest.approx(-pf[-1, 1, 1], rel=0.1)
    assert h["contact"].max() > 0
    assert h["balance_error"].max() < 1e-2


def test_mass_scaling_reaches_target_and_reports_added_mass(cohesive_disc):
    m = cohesive_disc
    base = Solver(Model.from_mesh(m))
    target = 3.0 * base.dt
    s = Solver(Model.from_mesh(m), mass_scaling_dt=target)
    assert s.dt == pytest.approx(target, rel=1e-6)
    ms = s.mass_scaling
    assert ms.n_scaled == m.n_triangles
    assert ms.added_mass == pytest.approx(s.mass.sum() - base.mass.sum(), rel=1e-12)
    # dt grows like sqrt(mass): the smallest triangle gets about 3^2 = 9 times its mass
    # (a little more because the cohesive springs also limit the increment)
    assert np.all((ms.factor >= 1.0) & (ms.factor <= 9.0 * 1.2))
    assert 100 < ms.added_percent < 800
    assert DEFAULT_SAFETY * s.dt_stable >= target * (1 - 1e-6)


def test_chunked_runs_equal_one_call(cohesive_disc):
    """Output chunking is invisible: 10 x 10 steps == 100 steps, bitwise."""
    m = cohesive_disc
    v0 = vb.vibration_velocity(m.nodes, 3000.0, 1e4)
    s = Solver(Model.from_mesh(m, initial_velocity=v0))
    a = s.initial_state()
    s.advance(a, 100)
    b = s.initial_state()
    for _ in range(10):
        s.advance(b, 10)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)


def test_thread_count_does_not_change_the_trajectory(cohesive_disc):
    """Race-free scatter: 1 and 2 threads give the same fracture to round-off (1e-12).

    (Bitwise equality is not promised: with FMA contraction, LLVM's vector body and
    scalar remainder of a loop may round differently, and the chunk boundaries move
    with the thread count.)"""
    m = cohesive_disc
    v0 = np.zeros_like(m.nodes)
    v0[:, 0] = np.where(m.nodes[:, 0] > 0, 1.0, -1.0) * 20000.0
    out = []
    for nt in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        s = Solver(Model.from_mesh(m, initial_velocity=v0), threads=nt)
        st = s.initial_state()
        s.advance(st, 300)
        out.append((st.x.copy(), st.deleted.copy()))
    np.testing.assert_allclose(out[0][0], out[1][0], rtol=0, atol=1e-12)
    assert np.array_equal(out[0][1], out[1][1])
    assert out[0][1].sum() > 0


def test_small_models_run_on_one_thread_by_default(disc):
    s = Solver(Model(*disc, QUARTZ))
    assert s.threads is None
    saved = numba.get_num_threads()
    st = s.initial_state()
    s.advance(st, 10)
    assert numba.get_num_threads() == saved  # restored


def test_unstable_increment_is_refused(disc):
    s = Solver(Model(*disc, QUARTZ))
    with pytest.raises(ValueError, match="exceeds the stable"):
        Solver(Model(*disc, QUARTZ), dt=2 * s.dt_stable)


def test_stable_increment_is_below_the_exact_critical_one():
    """Power iteration on M^-1 K: used dt below 2/omega_max with and without cohesive layer."""
    res = vb.stable_increment()
    assert res["passed"], res
    for name in ("bulk", "cohesive"):
        assert res[name]["dt_used"] < res[name]["dt_critical"]


def test_flat_kick_drift_equals_the_per_node_update_bit_for_bit():
    """``kick_drift_nodes`` (one flat loop over the dofs) gives the per-node update it
    replaced bit for bit, on one thread and in parallel, fixed dofs (1/m = 0) included."""
    from sandrepro.elements.triangle import FASTMATH
    from sandrepro.solver.integrator import kick_drift_nodes

    @numba.njit(fastmath=FASTMATH)
    def per_node(x, v, f, inv_mass, dt):
        for i in range(x.shape[0]):
            vx = v[i, 0] + dt * f[i, 0] * inv_mass[i, 0]
            vy = v[i, 1] + dt * f[i, 1] * inv_mass[i, 1]
            v[i, 0] = vx
            v[i, 1] = vy
            x[i, 0] += dt * vx
            x[i, 1] += dt * vy
            f[i, 0] = 0.0
            f[i, 1] = 0.0

    rng = np.random.default_rng(3)
    n = 1001
    x, v = rng.standard_normal((n, 2)), 1e4 * rng.standard_normal((n, 2))
    f, inv_mass = rng.standard_normal((n, 2)), 1e12 * rng.random((n, 2))
    inv_mass[::7] = 0.0
    ref = [x.copy(), v.copy(), f.copy()]
    per_node(*ref, inv_mass, 1e-8)
    for serial in (True, False):
        out = [x.copy(), v.copy(), f.copy()]
        kick_drift_nodes(*out, inv_mass, 1e-8, serial)
        assert all(np.array_equal(a.view(np.uint64), b.view(np.uint64))
                   for a, b in zip(out, ref))
    assert not np.array_equal(ref[0], x) and np.all(ref[2] == 0.0)
