"""The bilinear mixed-mode traction-separation law at one integration point.

Analytical answers for the paper's parameters (k_n = 63 000, k_s = 31 500 N/mm^3,
N = 25, S = 12 MPa, G_n = 0.1, G_s = 0.2 N/mm, eta = 2): onset openings
N/k_n = 3.968e-4 mm and S/k_s = 3.810e-4 mm, final openings 2 G_n/N = 0.0080 mm and
2 G_s/S = 0.0333 mm.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sandrepro.materials.traction_separation import (
    PAPER_PARAMETERS,
    damage_from_history,
    dissipated_energy_density,
    elastic_energy_density,
    mixed_mode_openings,
    params_array,
    traction,
)

P = params_array()
LAW = tuple(float(v) for v in P[:7])  # k_n, k_s, N, S, G_n, G_s, eta
K_N, K_S, N_MAX, S_MAX, G_N, G_S, ETA = LAW


def _walk(path_dn, path_ds, law=LAW):
    """Drive one point through the openings; return tractions, damage and dissipation."""
    d_max, dmg, phi = 0.0, 0.0, 0.0
    t_n = np.empty(len(path_dn))
    t_s = np.empty(len(path_dn))
    dam = np.empty(len(path_dn))
    for i, (dn, ds) in enumerate(zip(path_dn, path_ds, strict=True)):
        t_n[i], t_s[i], d_max, dmg, dphi = traction(dn, ds, d_max, dmg, *law)
        phi += dphi
        dam[i] = dmg
    return t_n, t_s, dam, phi


def _radial_grid(d_m0, d_mf, n=4000):
    """Effective openings 0..1.1 d_mf containing the kinks d_m0 and d_mf exactly."""
    grid = np.unique(np.concatenate([np.linspace(0.0, 1.1 * d_mf, n), [d_m0, d_mf]]))
    return grid


def test_mode_I_onset_and_final_openings_match_paper():
    k_eff, d_m0, d_mf, g_c, b = mixed_mode_openings(1e-3, 0.0, *LAW)
    assert d_m0 == pytest.approx(3.968e-4, rel=2e-4)  # 4 significant figures
    assert d_m0 == pytest.approx(25.0 / 63000.0, rel=1e-14)
    assert d_mf == pytest.approx(0.0080, rel=1e-12)
    assert g_c == pytest.approx(0.1, rel=1e-14)
    assert b == 0.0
    assert k_eff == pytest.approx(63000.0, rel=1e-14)


def test_mode_II_onset_and_final_openings_match_paper():
    k_eff, d_m0, d_mf, g_c, b = mixed_mode_openings(0.0, -2e-3, *LAW)
    assert d_m0 == pytest.approx(3.810e-4, rel=2e-4)  # 4 significant figures
    assert d_m0 == pytest.approx(12.0 / 31500.0, rel=1e-14)
    assert d_mf == pytest.approx(0.0333, rel=2e-3)  # 3 significant figures
    assert d_mf == pytest.approx(2 * 0.2 / 12.0, rel=1e-12)
    assert g_c == pytest.approx(0.2, rel=1e-14)
    assert b == 1.0
    assert k_eff == pytest.approx(31500.0, rel=1e-14)


def test_compressive_normal_opening_counts_as_pure_shear_for_the_mode_mix():
    assert mixed_mode_openings(-5e-3, 1e-3, *LAW) == pytest.approx(
        mixed_mode_openings(0.0, 1e-3, *LAW), rel=1e-14
    )


def test_bk_energy_uses_the_energy_mode_ratio_with_unequal_stiffnesses():
    # Equal openings d_n = d_s: B = k_s / (k_n + k_s) = 1/3 because k_n = 2 k_s,
    # G_c = 0.1 + 0.1 (1/3)^2 = 0.11111 N/mm (not the 0.125 of the opening ratio 1/2).
    k_eff, d_m0, d_mf, g_c, b = mixed_mode_openings(1e-3, 1e-3, *LAW)
    assert b == pytest.approx(1.0 / 3.0, rel=1e-14)
    assert g_c == pytest.approx(0.1 + 0.1 / 9.0, rel=1e-14)
    assert k_eff == pytest.approx(0.5 * (63000.0 + 31500.0), rel=1e-14)
    c = s = math.sqrt(0.5)
    d0_ref = 1.0 / math.hypot(63000.0 * c / 25.0, 31500.0 * s / 12.0)
    assert d_m0 == pytest.approx(d0_ref, rel=1e-14)
    assert d_mf == pytest.approx(2.0 * g_c / (k_eff * d0_ref), rel=1e-14)
    # The sign of the shear opening does not matter.
    assert mixed_mode_openings(1e-3, -1e-3, *LAW) == pytest.approx((k_eff, d_m0, d_mf, g_c, b))


def test_bk_exponent_other_than_two_is_honoured():
    law = LAW[:6] + (3.0,)
    _, _, _, g_c, b = mixed_mode_openings(1e-3, 1e-3, *law)
    assert g_c == pytest.approx(0.1 + 0.1 * (1.0 / 3.0) ** 3, rel=1e-13)


@pytest.mark.parametrize("mix_deg", [0.0, 20.0, 45.0, 70.0, 90.0])
def test_peak_traction_meets_quadratic_criterion_at_mixed_mode(mix_deg):
    c, s = math.cos(math.radians(mix_deg)), math.sin(math.radians(mix_deg))
    c = 0.0 if abs(c) < 1e-15 else c
    _, d_m0, _, _, _ = mixed_mode_openings(c, s, *LAW)
    t_n, t_s, d_max, dmg, dphi = traction(d_m0 * c, d_m0 * s, 0.0, 0.0, *LAW)
    assert (t_n / N_MAX) ** 2 + (t_s / S_MAX) ** 2 == pytest.approx(1.0, rel=1e-12)
    assert dmg == pytest.approx(0.0, abs=1e-12)
    assert dphi == pytest.approx(0.0, abs=1e-15)
    # Just past the peak the point softens and the tractions fall inside the envelope.
    t_n, t_s, _, dmg, _ = traction(1.001 * d_m0 * c, 1.001 * d_m0 * s, 0.0, 0.0, *LAW)
    assert dmg > 0.0
    assert (t_n / N_MAX) ** 2 + (t_s / S_MAX) ** 2 < 1.0


@pytest.mark.parametrize("mix_deg", [0.0, 30.0, 60.0, 90.0])
def test_radial_path_work_and_dissipation_equal_bk_energy(mix_deg):
    c, s = math.cos(math.radians(mix_deg)), math.sin(math.radians(mix_deg))
    c = 0.0 if abs(c) < 1e-15 else c
    k_eff, d_m0, d_mf, g_c, b = mixed_mode_openings(c, s, *LAW)
    b_ref = K_S * s**2 / (K_N * c**2 + K_S * s**2)
    assert g_c == pytest.approx(G_N + (G_S - G_N) * b_ref**ETA, rel=1e-13)
    grid = _radial_grid(d_m0, d_mf)
    t_n, t_s, dam, phi = _walk(grid * c, grid * s)
    t_along = t_n * c + t_s * s
    # Piecewise-linear traction, kinks on the grid: the trapezoidal rule is exact.
    work = float(np.sum(0.5 * (t_along[1:] + t_along[:-1]) * np.diff(grid)))
    assert work == pytest.approx(g_c, rel=1e-9)
    assert phi == pytest.approx(g_c, rel=1e-12)
    assert dam[-1] == 1.0
    assert t_along.max() == pytest.approx(k_eff * d_m0, rel=1e-12)


def test_compression_never_damages():
    d_n = -np.linspace(0.0, 10.0 * N_MAX / K_N, 501)
    d_max, dmg = 0.0, 0.0
    for dn in np.concatenate([d_n, [-1.0]]):
        t_n, t_s, d_max, dmg, dphi = traction(dn, 0.0, d_max, dmg, *LAW)
        assert t_n == K_N * dn
        assert t_s == 0.0
        assert dmg == 0.0 and d_max == 0.0 and dphi == 0.0
    # Under compression the shear still damages, at the pure mode II onset.
    d0_s = S_MAX / K_S
    assert traction(-1e-3, 0.999 * d0_s, 0.0, 0.0, *LAW)[3] == 0.0
    t_n, _, _, dmg, _ = traction(-1e-3, 1.5 * d0_s, 0.0, 0.0, *LAW)
    assert dmg > 0.0
    assert t_n == K_N * -1e-3


def test_damage_is_irreversible():
    _, d_m0, d_mf, _, _ = mixed_mode_openings(1.0, 0.0, *LAW)
    d_u = 0.5 * (d_m0 + d_mf)
    load = np.linspace(0.0, d_u, 400)
    unload = np.linspace(d_u, 0.0, 100)
    reload = np.linspace(0.0, 0.8 * d_u, 100)
    path = np.concatenate([load, unload, reload])
    t_n, _, dam, _ = _walk(path, np.zeros_like(path))
    d_ref = d_mf * (d_u - d_m0) / (d_u * (d_mf - d_m0))
    assert dam[399] == pytest.approx(d_ref, rel=1e-12)
    assert np.all(dam[399:] == dam[399])
    # Unloading and reloading on the damaged secant.
    nz = path[399:] > 0
    np.testing.assert_allclose(t_n[399:][nz] / path[399:][nz], (1 - d_ref) * K_N, rtol=1e-12)
    # A change of mode mix to shear at a smaller effective opening never heals the point.
    _, _, _, dmg, _ = traction(0.0, 0.5 * d_u, d_u, dam[-1], *LAW)
    assert dmg >= dam[-1]


def test_zero_opening_gives_no_nan():
    assert traction(0.0, 0.0, 0.0, 0.0, *LAW) == (0.0, 0.0, 0.0, 0.0, 0.0)
    t_n, t_s, d_max, dmg, dphi = traction(0.0, 0.0, 2e-3, 0.5, *LAW)
    assert (t_n, t_s, d_max, dmg, dphi) == (0.0, 0.0, 2e-3, 0.5, 0.0)
    out = mixed_mode_openings(0.0, 0.0, *LAW)
    assert np.all(np.isfinite(out))
    assert out[1] == pytest.approx(N_MAX / K_N, rel=1e-14)
    assert elastic_energy_density(0.0, 0.0, 0.0, K_N, K_S) == 0.0
    assert dissipated_energy_density(0.0, out[1], out[2], out[3]) == 0.0


def test_damage_formula_limits():
    assert damage_from_history(3e-4, 4e-4, 8e-3) == 0.0
    assert damage_from_history(8e-3, 4e-4, 8e-3) == 1.0
    assert damage_from_history(1.0, 4e-4, 8e-3) == 1.0
    # (1 - D) d_max is linear: halfway in d_max between onset and final, (1 - D) d_max
    # is half the onset opening.
    d = damage_from_history(4.2e-3, 4e-4, 8e-3)
    assert (1 - d) * 4.2e-3 == pytest.approx(0.5 * 4e-4, rel=1e-12)


def test_elastic_energy_density_is_half_traction_times_opening():
    rng = np.random.default_rng(1)
    for _ in range(50):
        dn, ds = rng.normal(0.0, 2e-3, 2)
        d_hist = rng.uniform(0.0, 0.02)
        t_n, t_s, _, dmg, _ = traction(dn, ds, d_hist, 0.0, *LAW)
        psi = elastic_energy_density(dn, ds, dmg, K_N, K_S)
        assert psi == pytest.approx(0.5 * (t_n * dn + t_s * ds), rel=1e-12, abs=1e-300)
    # Pure compression energy is undamaged.
    assert elastic_energy_density(-1e-3, 0.0, 0.9, K_N, K_S) == pytest.approx(0.5 * K_N * 1e-6)


def test_dissipated_energy_density_is_the_triangle_under_the_secant():
    k_eff, d_m0, d_mf, g_c, _ = mixed_mode_openings(1e-3, 2e-3, *LAW)
    for d_max in (1.2 * d_m0, 0.3 * d_mf, 0.9 * d_mf):
        dmg = damage_from_history(d_max, d_m0, d_mf)
        phi = dissipated_energy_density(dmg, d_m0, d_mf, g_c)
        assert phi == pytest.approx(0.5 * k_eff * d_m0 * d_max * dmg, rel=1e-12)
    assert dissipated_energy_density(1.0, d_m0, d_mf, g_c) == g_c


def test_snap_back_law_fails_abruptly_at_onset():
    law = (K_N, K_S, N_MAX, S_MAX, 1e-6, 1e-6, ETA)  # 2 G / N << N / k_n
    d0 = N_MAX / K_N
    assert traction(0.99 * d0, 0.0, 0.0, 0.0, *law)[3] == 0.0
    t_n, _, _, dmg, dphi = traction(1.01 * d0, 0.0, 0.0, 0.0, *law)
    assert dmg == 1.0 and t_n == 0.0
    assert dphi == pytest.approx(1e-6)


def test_params_array_order_and_overrides():
    np.testing.assert_array_equal(
        params_array(), [63000.0, 31500.0, 25.0, 12.0, 0.1, 0.2, 2.0, 1.0]
    )
    p = params_array(thickness=2.0, damage_delete=0.99, G_n=0.05)
    np.testing.assert_array_equal(p, [63000.0, 31500.0, 25.0, 12.0, 0.05, 0.2, 2.0, 2.0, 0.99])
    assert PAPER_PARAMETERS["k_n"] == 2 * PAPER_PARAMETERS["k_s"]
    with pytest.raises(KeyError):
        params_array(E=1.0)
