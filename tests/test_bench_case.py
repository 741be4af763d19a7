"""``sandrepro bench case``: a short stretch of a paper case, JSON keys and sane numbers.

The preload is shortened in a copy of the paper config (load on over 2.5e-5 s instead of
1.5e-4 s) and the wheel travels 0.3 mm, so the test takes seconds, not the minute the
default 10 mm stretch takes.
"""

import json
import math
import subprocess
import sys

import pytest
import yaml
from robustness_helpers import TINY

from sandrepro.solver.amplitude import smooth_step
from sandrepro.wheel_rail import MAX_PRELOAD_EXTENSIONS

KEYS = (
    "steps_per_s", "rolling_steps_per_s", "element_updates_per_s", "contact_share",
    "contact_share_preload", "contact_share_rolling", "peak_rss_mib", "projected_full_wall_s",
    "projected_full_steps", "preload_steps", "rolling_steps", "steps", "wall_s", "dt_s",
    "n_triangles", "n_cohesive", "element_evaluations_per_s", "element_update_fraction",
    "ceiling_element_updates_per_s", "share_of_ceiling",
)


@pytest.mark.slow
def test_bench_case_json_has_positive_finite_figures(root, tmp_path):
    cfg = yaml.safe_load((root / "config" / "config.yaml").read_text())
    cfg["simulation"].update({"preload_time": 5.0e-5, "load_ramp_time": 2.5e-5})
    # the tiny config's short coarse rail (the fine paper rail is 99 % of the element
    # updates: 90 s on CI for the same checks)
    cfg["rail"].update(TINY["rail"])
    cfg["simulation"]["preload_tolerance"] = TINY["simulation"]["preload_tolerance"]
    path = tmp_path / "short_preload.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = subprocess.run(
        [sys.executable, "-m", "sandrepro.cli", "--config", str(path), "bench", "case",
         "--travel", "0.3", "--json"],
        capture_output=True, text=True, cwd=root,
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    for key in KEYS:
        value = data[key]
        assert math.isfinite(value) and value > 0, (key, value)
    assert data["case"] == "size_0.71mm_traction" and data["travel_mm"] == 0.3
    assert 0 < data["contact_share"] < 1
    # the rolling steps are those the wheel's smooth ramp needs to cover 0.3 mm (counted
    # apart from the solver's step counter)
    sim = cfg["simulation"]
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        d = smooth_step(mid, sim["accel_time"])[2]
        lo, hi = (mid, hi) if sim["wheel_speed"] * d < 0.3 else (lo, mid)
    assert abs(data["rolling_steps"] - hi / data["dt_s"]) <= 2.0
    # the preload lasts its base time, extended by whole base times until it settles
    base_steps = sim["preload_time"] / data["dt_s"]
    k = round(data["preload_steps"] / base_steps)
    assert 1 <= k <= 1 + MAX_PRELOAD_EXTENSIONS
    assert abs(data["preload_steps"] - k * base_steps) <= 2.0 * k
    assert sum(c["steps"] for c in data["chunks"]) == data["rolling_steps"]
    # the element updates count triangles and cohesive elements
    n_el = data["n_triangles"] + data["n_cohesive"]
    assert math.isclose(data["element_updates_per_s"], n_el * data["steps_per_s"], rel_tol=1e-9)
    # ... and the evaluations those of the triangles due per step (the paper config subcycles)
    assert data["subcycling_levels"] == cfg["simulation"]["subcycling_levels"]
    assert 0 < data["element_update_fraction"] <= 1
    assert data["element_evaluations_per_s"] == pytest.approx(
        (data["element_update_fraction"] * data["n_triangles"] + data["n_cohesive"])
        * data["steps_per_s"], rel=1e-9)
    assert data["share_of_ceiling"] == pytest.approx(
        data["element_updates_per_s"] / data["ceiling_element_updates_per_s"], rel=1e-9)
    # the full 110 mm case needs far more steps than the stretch
    assert data["projected_full_steps"] > 20 * data["rolling_steps"]
    assert data["chunks"] and all(c["steps"] > 0 for c in data["chunks"])


def test_bench_help_lists_case():
    out = subprocess.run(
        [sys.executable, "-m", "sandrepro.cli", "bench", "--help"], capture_output=True, text=True
    )
    assert out.returncode == 0 and "case" in out.stdout and "--travel" in out.stdout
