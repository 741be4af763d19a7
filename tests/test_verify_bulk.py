"""Bulk verification cases through the registry (``sandrepro verify``)."""

import math

import pytest

from sandrepro import verify


def test_bulk_cases_are_registered():
    names = verify.names()
    for case in ("patch", "rigid-rotation", "wave-speed", "energy", "stable-increment"):
        assert case in names


def test_p_wave_speed_matches_constrained_modulus():
    """Arrival of v/2 between x = 5 and 15 mm: c = sqrt((lam + 2 mu) / rho) within 2 %."""
    res = verify.run("wave-speed")
    assert res["passed"], res
    c = res["checks"][0]
    E, nu, rho = 63000.0, 0.22, 2.5e-9
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    assert c["reference"] == pytest.approx(math.sqrt((lam + 2 * mu) / rho), rel=1e-12)
    assert c["rel_error"] < 0.02


def test_wave_speed_follows_the_material():
    """Doubling E raises the speed by sqrt(2): the case reads its parameters."""
    res = verify.run("wave-speed", E=126000.0, length=10.0, stations=(2.5, 7.5), size=0.2)
    assert res["passed"], res
    assert res["checks"][0]["reference"] == pytest.approx(5.3638e6 * math.sqrt(2), rel=1e-3)


@pytest.mark.parametrize("case", ["patch", "rigid-rotation", "energy"])
def test_case_passes_with_paper_values(case):
    res = verify.run(case)
    assert res["passed"], res
    assert all(c["rel_error"] <= c["tolerance"] for c in res["checks"])


def test_patch_holds_for_a_softer_material():
    res = verify.run("patch", E=1000.0, nu=0.45)
    assert res["passed"], res


def test_verify_main_prints_and_returns_zero(capsys):
    assert verify.main(["rigid-rotation"], [], as_json=False) == 0
    out = capsys.readouterr().out
    assert "PASS  rigid-rotation" in out


@pytest.mark.slow
def test_brazilian_disc_splits_near_the_splitting_load():
    """2 mm cohesive disc between flat platens (S_max = 3 N_max, strong caps): the peak
    load is within 30 % of N_max pi D t / 2 and the load then drops below half."""
    res = verify.run("brazilian-disc")
    assert res["passed"], {k: v for k, v in res.items() if "history" not in k}
    assert res["reference_load"] == pytest.approx(25.0 * math.pi * 2.0 / 2.0, rel=1e-12)
    assert res["transit_times_to_peak"] > 300  # quasi-static loading
