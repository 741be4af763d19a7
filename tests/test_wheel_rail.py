"""Wheel-rail model: Hertz preload, energy balance, the run without a particle, run files."""

import math

import numpy as np
import pytest
from robustness_helpers import CASE, COARSE, write_tiny_config

from sandrepro import config as cfg
from sandrepro import wheel_rail as wr
from sandrepro.solver import integrator
from sandrepro.solver.wheel_contact import W_MAXPEN
from sandrepro.verify.wheel_rail_cases import paper_config_with


def test_hertz_formula_matches_model_md():
    a, p0 = wr.hertz_line_contact(60000.0, 500.0, 210000.0, 0.30)
    assert a == pytest.approx(12.87, abs=0.01)  # docs/model.md: 12.87 mm
    assert p0 == pytest.approx(2970.0, rel=0.002)  # docs/model.md: 2.97 GPa
    assert 2 * 60000.0 / (math.pi * a) == pytest.approx(p0)


def test_hertz_profile_fit_recovers_an_exact_profile():
    xs = np.linspace(-20, 20, 81)
    p = 3000.0 * np.sqrt(np.clip(1 - (xs / 12.0) ** 2, 0, None))
    a, p0 = wr.fit_hertz_profile(xs, p, 0.0)
    assert a == pytest.approx(12.0, rel=2e-3) and p0 == pytest.approx(3000.0, rel=2e-3)


@pytest.fixture(scope="module")
def settled():
    cfg = paper_config_with(COARSE)
    setup = wr.build(cfg, None, "braking")
    st = setup.solver.initial_state()
    ws = wr.initial_wheel_state(setup)
    pre = wr.settle_preload(setup, st, ws)
    return setup, st, ws, pre


def test_preload_settles_to_the_wheel_load(settled):
    setup, st, ws, pre = settled
    assert pre["settled"] and pre["load_residual"] < 2e-3
    assert abs(pre["wheel_vy_mm_s"]) < 50.0  # wheel nearly at rest (1 mm/s ~ 1e-5 mm/step)


def test_preload_contact_is_hertz_like_on_the_short_rail(settled):
    # The 50 mm rail on a fixed base is stiffer than a half-space: narrower, higher
    # (the half-space comparison within 5 % is `sandrepro verify hertz`).
    _, _, _, pre = settled
    a, p0 = wr.hertz_line_contact(60000.0, 500.0, 210000.0, 0.30)
    assert 0.85 * a < pre["half_width_mm"] < a
    assert p0 < pre["peak_pressure_MPa"] < 1.15 * p0


def test_preload_energy_balance_closes(settled):
    setup, st, ws, _ = settled
    e = wr.energies(setup, st, ws)
    assert e["energy_balance_error"] < 1e-4
    assert e["E_damping"] > 0 and e["W_external"] > 0


def test_wheel_contact_penetration_is_a_small_fraction_of_the_element(settled):
    _, _, ws, _ = settled
    assert ws[W_MAXPEN] < 0.05 * 0.1  # 5 % of the 0.1 mm particle element


@pytest.mark.parametrize("operation", ["traction", "braking"])
def test_short_run_without_particle_has_no_adhesion(operation, tmp_path):
    from sandrepro.solver.history import write_netcdf

    cfg = paper_config_with({**COARSE, "wheel.travel": 1.0, "simulation.output_interval": 0.25,
                   "simulation.wheel_speed": 40000.0})
    setup = wr.build(cfg, None, operation)
    res = wr.run(setup, travel=1.0, progress=False)
    ds = res.dataset
    rolling = ds["wheel_displacement"].values > 0
    assert ds["wheel_displacement"].values[-1] >= 1.0
    assert np.abs(ds["mu"].values[rolling]).max() < 0.002  # frictionless wheel-rail
    assert ds["energy_balance_error"].max() < 1e-3
    if operation == "traction":
        s_end = ds["wheel_displacement"].values[-1]
        assert ds["wheel_rotation"].values[-1] == pytest.approx(-0.242 * s_end / 110.0, rel=1e-9)
    else:
        assert ds["wheel_rotation"].values[-1] == 0.0
    for name in ("mu", "F_x", "E_kinetic", "max_penetration"):
        assert "units" in ds[name].attrs
    path = tmp_path / "run.nc"
    write_netcdf(ds, path)
    import xarray as xr

    back = xr.open_dataset(path)
    xr.testing.assert_allclose(back["mu"], ds["mu"])
    back.close()


@pytest.mark.slow
def test_crushed_particle_breaks_and_no_fragment_passes_through():
    from sandrepro.verify import run

    # 13 mm: the faithful model crushes more slowly than the former mass-scaled one (half the
    # cohesive elements go by about 12 mm of this run). With the pick-up depth at 0.005 mm
    # an 8 mm run had a balance error of 0.013 (docs/contact.md, "Energy audit")
    r = run("crush", travel=13.0)
    failed = [c for c in r["checks"] if not c["passed"]]
    assert not failed, failed
    assert r["final_fragments"] > 10


def test_fragment_count_is_one_per_particle_until_elements_go_then_one_per_triangle():
    """Fragments are groups of triangles joined by intact cohesive elements."""
    coarse = dict(COARSE, **{"rail.x_max": 80.0, "particles.start": 50.0})
    cfg = paper_config_with(coarse)
    for case, particles in (("size_0.71mm_traction", 1), ("number_case2_braking", 4)):
        setup = wr.build(cfg, case)
        n_tri = setup.particle_triangles.shape[0]
        assert wr.fragments(setup)[0] == particles
        alive = setup.cd.coh_alive  # every cohesive element deleted: one per triangle
        alive[:] = False
        n, labels = wr.fragments(setup)
        assert n == n_tri and np.array_equal(np.sort(labels), np.arange(n_tri))
    # a single particle cut along a line splits into exactly two fragments
    setup = wr.build(cfg, "size_0.71mm_traction")
    sv = setup.solver
    tri = setup.particle_triangles
    cx = sv.model.nodes[tri].mean(axis=1)[:, 0]
    pairs = np.asarray(sv.model.cohesive_triangles) - setup.n_rail_triangles
    side = cx > np.median(cx)
    cut_model = side[pairs[:, 0]] != side[pairs[:, 1]]
    setup.cd.coh_alive[:] = ~cut_model[sv.coh_order]
    n, labels = wr.fragments(setup)
    assert n == 2 and len(set(labels[side])) == 1 and len(set(labels[~side])) == 1


def test_adhesion_enhancement_is_the_signed_wheel_force_over_the_load():
    """mu = s_op F_x / N: 1200 N driving a 60 kN wheel in traction is 0.02; 1800 N holding
    it back in braking (F_x = -1800 N) is 0.03; a force against the operation is negative."""
    assert wr.adhesion_enhancement(1200.0, 60000.0, traction=True) == pytest.approx(0.02)
    assert wr.adhesion_enhancement(-1800.0, 60000.0, traction=False) == pytest.approx(0.03)
    assert wr.adhesion_enhancement(1200.0, 60000.0, traction=False) == pytest.approx(-0.02)


def test_every_body_keeps_its_physical_mass_and_the_run_says_so(tmp_path, root):
    """The model's particle and rail masses are density x area within 0.1 % (no mass is
    added for the contact springs); added_mass_particle / _rail: model mass over density x
    area of that body, less one; a uniform factor of 4 on both bodies adds 3 and doubles the
    increment."""
    tiny = cfg.load(write_tiny_config(root, tmp_path / "tiny.yaml"))  # mass-scaled for speed
    config = cfg.apply_overrides(tiny, ["simulation.mass_scaling_dt=null"])  # the paper's default
    setup = wr.build(config, CASE)
    nodes, tri = setup.solver.model.nodes, setup.solver.model.triangles
    p = nodes[tri]
    area = 0.5 * np.abs((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                        - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    nr, mr = setup.n_rail_nodes, setup.n_rail_triangles
    rho_rail = config["materials"]["rail"]["density"]
    rho_particle = config["materials"]["particle"]["density"]
    physical_particle = rho_particle * area[mr:].sum()  # t, thickness 1 mm
    physical_rail = rho_rail * area[:mr].sum()
    mass = setup.solver.mass
    assert setup.added_mass_particle == pytest.approx(
        mass[nr:].sum() / physical_particle - 1.0, rel=1e-9)
    assert setup.added_mass_rail == pytest.approx(mass[:nr].sum() / physical_rail - 1.0,
                                                  rel=1e-9)
    assert mass[nr:].sum() == pytest.approx(physical_particle, rel=1e-3)
    assert mass[:nr].sum() == pytest.approx(physical_rail, rel=1e-3)
    assert abs(setup.added_mass_particle) < 1e-3 and abs(setup.added_mass_rail) < 1e-3
    # a uniform factor per body multiplies that body's mass, every node alike, and the
    # increment by its square root (both bodies alike here)
    uniform = wr.build(cfg.apply_overrides(config, ["simulation.mass_factor.particle=4",
                                                    "simulation.mass_factor.rail=4"]), CASE)
    assert uniform.added_mass_particle == pytest.approx(3.0, rel=1e-12)
    assert uniform.added_mass_rail == pytest.approx(3.0, rel=1e-12)
    np.testing.assert_allclose(uniform.solver.mass, 4.0 * mass, rtol=1e-12)
    assert uniform.solver.dt == pytest.approx(2.0 * setup.solver.dt, rel=1e-9)
    # a fixed mass scaling, when asked for, shows in the body it scales
    scaled = wr.build(tiny, CASE)
    assert scaled.added_mass_particle > 1.0
    assert scaled.added_mass_particle == pytest.approx(
        scaled.solver.mass[nr:].sum() / physical_particle - 1.0, rel=1e-9)


def test_one_penalty_rule_for_every_contact_pair(tmp_path, root):
    """k_i = scale m_i (2 / dt_i)^2 for wheel, rail and fragment pairs alike: of the order of
    E t per node (N/mm, 1 mm thickness) for the 0.1 mm particle, whatever the mass; x2 with
    the scale; the increment accounts for `contact_springs_per_node` such springs per node."""
    config = cfg.apply_overrides(cfg.load(write_tiny_config(root, tmp_path / "tiny.yaml")),
                                 ["simulation.mass_scaling_dt=null"])
    setup = wr.build(config, CASE)
    nr = setup.n_rail_nodes
    k = setup.contact_penalty
    e_t = config["materials"]["particle"]["E"] * 1.0
    assert 0.5 * e_t < np.median(k[nr:]) < 3.0 * e_t
    assert np.array_equal(setup.cd.coef_node, k) and np.array_equal(setup.cd.k_master, k)
    assert np.all(setup.cd.k_class == 1.0)
    springs = config["simulation"]["contact_springs_per_node"]
    assert setup.dt_contact == pytest.approx(
        np.min(2.0 * np.sqrt(setup.solver.mass / (springs * k))), rel=1e-9)
    assert setup.solver.dt <= config["simulation"]["safety"] * setup.dt_contact
    double = wr.build(cfg.apply_overrides(config, ["simulation.contact_penalty_scale=2.0"]), CASE)
    assert double.contact_penalty == pytest.approx(2.0 * k, rel=1e-12)


@pytest.mark.slow
def test_a_pair_list_that_overflows_mid_step_gives_the_same_run(tmp_path, root, monkeypatch):
    """A one-entry contact pair list overflows inside the step; grown and finished, it must
    give the run of a long enough list, bit for bit (integrator.finish_pending_step)."""
    config = cfg.load(write_tiny_config(root, tmp_path / "tiny.yaml"))
    config["wheel"]["travel"] = 1.0
    reference = wr.run(wr.build(config, CASE), progress=False).dataset
    finished = []
    real = integrator.finish_pending_step

    def counting(*args):
        finished.append(1)
        return real(*args)

    monkeypatch.setattr(integrator, "finish_pending_step", counting)
    setup = wr.build(config, CASE)
    setup.cd = setup.cd._replace(pair_seg=np.zeros(1, np.int64))
    overflowed = wr.run(setup, progress=False).dataset
    assert finished, "the one-entry pair list never overflowed"
    for name, var in reference.data_vars.items():
        assert np.array_equal(var.values, overflowed[name].values, equal_nan=True), name


def test_particle_nodes_through_the_rail_are_counted_as_escaped():
    """A node deep in the rail or beyond the model counts, apart (in the rail, off the
    model); the particle on the rail does not."""
    from sandrepro.wheel_rail.observables import particle_nodes_out

    setup = wr.build(paper_config_with({}), "size_0.71mm_traction")
    st = setup.solver.initial_state()
    assert sum(particle_nodes_out(setup, st)) == 0
    nr = setup.n_rail_nodes
    x0 = float(st.x[nr, 0])
    st.x[nr] = (x0, -5.0)           # inside the rail, below its top row
    st.x[nr + 1] = (x0, -60.0)      # below the encastre bottom (rail depth 50 mm)
    st.x[nr + 2] = (1.0e4, 0.3)     # beyond the rail's end
    assert sum(particle_nodes_out(setup, st)) == 3
    assert particle_nodes_out(setup, st) == (1, 2)
    st.x[nr + 1] = (x0, -0.5 * float(setup.config["rail"]["depth"]))  # back in the rail
    assert particle_nodes_out(setup, st) == (2, 1)
