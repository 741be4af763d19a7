"""The model bounds of a faithful run: each case judged from its own data, misses listed."""

import dataclasses

import pytest
from synthetic_runs import RunSpec, case_info, write_runs

from sandrepro.analysis import bounds
from sandrepro.analysis.datasets import study_dataset
from sandrepro.analysis.report import bounds_section

SOUND = dict(energy_error=0.004, overlap=(0.003, 0.002), kinetic_ratio=0.02, nodes_out=(0, 4))


def _datasets(specs, tmp_path):
    paths = write_runs(specs, tmp_path / "runs")
    info = case_info(specs)
    return {s: study_dataset(p, s, case_info=info) for s, p in paths.items()}


def _specs():
    base = [RunSpec("size", label, op, **SOUND)
            for label in ("0.71mm", "1.00mm", "2.00mm") for op in ("traction", "braking")]
    misses = {
        "size_0.71mm_braking": dict(energy_error=0.0371),
        "size_1.00mm_traction": dict(overlap=(0.003, 0.0125)),
        "size_1.00mm_braking": dict(reach_mm=80.0, overlap=(0.024, 0.002)),
        "size_2.00mm_braking": dict(kinetic_ratio=0.08, nodes_out=(3, 0)),
    }
    return [dataclasses.replace(s, **misses.get(s.name, {})) for s in base]


def test_each_bound_lists_the_runs_that_miss_it_with_their_values(tmp_path):
    checks = bounds.bound_checks(_datasets(_specs(), tmp_path))
    b = checks["bounds"]
    assert len(checks["cases"]) == 6
    assert b["energy"]["missed"] == [("size_0.71mm_braking", "0.0371")]
    assert b["overlap_fragment"]["missed"] == [("size_1.00mm_traction", "0.0125 mm")]
    # the synthetic overlap grows with travel: 0.024 x 80 / 110 where the run stopped
    assert b["overlap_rail"]["missed"] == [("size_1.00mm_braking", "0.0175 mm")]
    reach = dict(b["travel"]["missed"])
    assert list(reach) == ["size_1.00mm_braking"]
    assert float(reach["size_1.00mm_braking"].split()[0]) == pytest.approx(80.0, abs=0.2)
    # KE/IE 0.08 all along: the whole travel above 0.05, far past the impact share
    assert b["quasi_static"]["missed"] == [("size_2.00mm_braking", "1")]
    # nodes thrown off the model are not in the rail: only the 3 in the rail count
    assert b["in_rail"]["missed"] == [("size_2.00mm_braking", "3")]
    assert checks["all_met"] == ["size_0.71mm_traction", "size_2.00mm_traction"]
    for name in b:
        assert len(b[name]["met"]) + len(b[name]["missed"]) == 6


def test_bound_edges_and_missing_histories():
    m = {"reached_mm": 109.2, "travel_mm": 110.0, "energy_error": bounds.ENERGY_BALANCE_BOUND,
         "overlap_rail_mm": 0.0051, "overlap_fragment_mm": float("nan"),
         "ke_ie_share": bounds.IMPACT_TRAVEL_SHARE, "nodes_in_rail": 0.0}
    assert bounds.bound_met("travel", m)          # within the 1 mm completion tolerance
    assert not bounds.bound_met("travel", m | {"reached_mm": 108.9})
    assert bounds.bound_met("energy", m)          # the bound itself is met
    assert not bounds.bound_met("energy", m | {"energy_error": 0.0101})
    assert not bounds.bound_met("overlap_rail", m)
    assert not bounds.bound_met("overlap_fragment", m)   # no data is never met
    assert bounds.bound_met("quasi_static", m)
    assert not bounds.bound_met("in_rail", m | {"nodes_in_rail": 1.0})


def test_report_section_counts_the_runs_that_meet_every_bound(tmp_path):
    md = bounds_section(_datasets(_specs(), tmp_path))
    assert md.startswith("2 of 6 cases meet every bound: size_0.71mm_traction, "
                         "size_2.00mm_traction.")
    row = next(line for line in md.splitlines() if line.startswith("| largest energy"))
    assert row.endswith("| 5 of 6 | size_0.71mm_braking (0.0371) |")
    row = next(line for line in md.splitlines() if line.startswith("| no particle node"))
    assert "| 5 of 6 | size_2.00mm_braking (3) |" in row
    assert bounds_section({}) == "No run datasets."
