"""The ``sliding-friction`` verification case: a quartz block dragged over a steel block.

Units: mm, N, MPa, s.
"""

import json
import subprocess
import sys

import pytest

from sandrepro import verify


def test_sliding_friction_is_registered():
    assert "sliding-friction" in verify.names()


@pytest.mark.parametrize("mu", [0.5, 0.3])
def test_sliding_block_force_ratio_is_mu(mu):
    res = verify.run("sliding-friction", mu=mu)
    assert res["passed"], res
    assert res["friction_ratio"] == pytest.approx(mu, rel=0.02)
    assert res["normal_force_N"] == pytest.approx(200.0 * 0.4, rel=0.02)  # p w t
    assert res["slip_ratio"] > 10.0  # it really slides


def test_the_case_fails_when_the_contact_friction_differs_from_the_reference():
    """mu = 0.5 in the contact, checked against 0.45: the ratio check must fail."""
    res = verify.run("sliding-friction", mu=0.5, reference_mu=0.45)
    assert res["passed"] is False
    ratio_check = res["checks"][0]
    assert ratio_check["quantity"].startswith("F_t / F_n") and not ratio_check["passed"]
    assert ratio_check["measured"] == pytest.approx(0.5, rel=0.02)
    assert all(c["passed"] for c in res["checks"][1:])  # only the ratio is wrong


def test_cli_sets_mu(root):
    out = subprocess.run(
        [sys.executable, "-m", "sandrepro.cli", "verify", "sliding-friction", "--set", "mu=0.3",
         "--json"],
        capture_output=True, text=True, cwd=root,
    )
    assert out.returncode == 0, out.stderr
    (res,) = json.loads(out.stdout)
    assert res["name"] == "sliding-friction" and res["passed"]
    assert res["mu"] == 0.3 and res["checks"][0]["reference"] == 0.3
