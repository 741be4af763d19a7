"""Each distinct model runs once: the model key of a case (sandrepro.config.model_key) and the
per-case run file written from its model's run (sandrepro.io.run_files.write_case_run);
the report's run times count a shared model once and read the workflow's benchmarks."""

import copy
import subprocess
import sys

import netCDF4
import numpy as np
import pytest
import xarray as xr
from synthetic_runs import RunSpec, write_run

from sandrepro import config as cfg
from sandrepro.analysis import report
from sandrepro.io.atomic import stale_temporaries
from sandrepro.io.run_files import PER_CASE_ATTRIBUTES, write_case_run

#: The paper cases that are the same model as an earlier case (issue 12).
PAPER_DUPLICATES = {
    "shape_1to1_traction": "size_1.00mm_traction",
    "shape_1to1_braking": "size_1.00mm_braking",
    "number_case1_traction": "size_2.00mm_traction",
    "number_case1_braking": "size_2.00mm_braking",
}


def _changed(config, block, key, value):
    out = copy.deepcopy(config)
    out[block][key] = value
    return out


def test_the_paper_config_has_17_distinct_models_of_21_cases(paper_config):
    models = cfg.model_cases(paper_config)
    assert len(cfg.cases(paper_config)) == 21 and len(models) == 17
    pairs = {names[1]: names[0] for names in models.values() if len(names) > 1}
    assert pairs == PAPER_DUPLICATES
    assert all(len(names) <= 2 for names in models.values())


def test_model_key_ignores_the_case_names_and_the_analysis_blocks(paper_config):
    key = cfg.model_key(paper_config, "size_1.00mm_traction")
    assert cfg.model_key(paper_config, "shape_1to1_traction") == key
    assert cfg.model_key(paper_config, cfg.get_case(paper_config, "shape_1to1_traction")) == key
    neutral = copy.deepcopy(paper_config)
    neutral["convergence"]["cases"] = []
    neutral["analysis"] = {**neutral["analysis"], "grid_step_mm": 1.0}
    neutral["cases"] = neutral["cases"][:2]
    assert cfg.model_key(neutral, "size_1.00mm_traction") == key


@pytest.mark.parametrize("block, name, value", [
    ("mesh", "element_size", 0.05),                  # the particle mesh
    ("particles", "start", 50.0),                    # its placement
    ("rail", "fine_size", 0.05),                     # the rail mesh
    ("simulation", "wheel_speed", 10000.0),          # the run config
    ("robustness", "energy_error_limit", 0.5),
    ("friction", "particle", 0.3),
])
def test_model_key_changes_with_what_defines_the_run(paper_config, block, name, value):
    key = cfg.model_key(paper_config, "size_1.00mm_traction")
    assert cfg.model_key(_changed(paper_config, block, name, value),
                         "size_1.00mm_traction") != key


def test_model_key_changes_with_the_operation_and_the_particles(paper_config):
    keys = {cfg.model_key(paper_config, name) for name in (
        "size_1.00mm_traction", "size_1.00mm_braking", "size_0.71mm_traction",
        "shape_2to1_traction", "number_case2_traction")}
    assert len(keys) == 5


def test_model_key_needs_no_mesher(root):
    code = ("import sys; from sandrepro import config as c; "
            "k = c.model_cases(c.load('config/config.yaml')); "
            "assert 'gmsh' not in sys.modules, 'gmsh imported'; print(len(k))")
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "17"


def test_the_largest_particle_has_the_largest_area(paper_config):
    cases = cfg.cases(paper_config)
    largest = max(cases.values(), key=lambda c: c.particle_area)
    assert largest.name == "size_2.80mm_braking"
    assert largest.particle_area == pytest.approx(3.141592653589793 / 4 * 2.8 ** 2)


def test_two_cases_of_one_model_differ_only_in_their_case_attributes(tmp_path):
    model = write_run(RunSpec("size", "1.00mm", "traction"), tmp_path / "models" / "k.nc")
    with netCDF4.Dataset(model, "a") as nc:
        nc.setncattr("failure", "energy balance error 0.3 > 0.25")
    a = write_case_run(model, tmp_path / "runs" / "size_1.00mm_traction.nc",
                       {"case": "size_1.00mm_traction", "study": "size", "label": "1.00mm"},
                       "k")
    b = write_case_run(model, tmp_path / "runs" / "shape_1to1_traction.nc",
                       {"case": "shape_1to1_traction", "study": "shape", "label": "1to1"}, "k")
    with xr.open_dataset(model) as m, xr.open_dataset(a) as da, xr.open_dataset(b) as db:
        xr.testing.assert_identical(da.drop_attrs(), db.drop_attrs())
        xr.testing.assert_identical(da.drop_attrs(), m.drop_attrs())
        differ = {k for k in set(da.attrs) | set(db.attrs) if da.attrs.get(k) != db.attrs.get(k)}
        assert differ == set(PER_CASE_ATTRIBUTES)
        assert db.attrs["study"] == "shape" and db.attrs["label"] == "1to1"
        for ds in (da, db):
            assert ds.attrs["model_key"] == "k"
            assert ds.attrs["model_case"] == m.attrs["case"] == "size_1.00mm_traction"
            assert ds.attrs["failure"] == m.attrs["failure"]
        assert set(da.attrs) - set(m.attrs) == {"model_key", "model_case"}
    assert not stale_temporaries(a) and not stale_temporaries(b)


def test_case_run_needs_exactly_the_case_attributes(tmp_path):
    model = write_run(RunSpec("size", "1.00mm", "traction"), tmp_path / "k.nc")
    out = tmp_path / "runs" / "x.nc"
    with pytest.raises(ValueError, match="expected exactly"):
        write_case_run(model, out, {"case": "x", "study": "size"}, "k")
    assert not out.exists() and not stale_temporaries(out)


def test_run_times_read_the_benchmarks_and_count_a_shared_model_once(tmp_path):
    model = write_run(RunSpec("size", "1.00mm", "traction", wall_time_s=50.0),
                      tmp_path / "models" / "k.nc")
    runs = [write_case_run(model, tmp_path / "runs" / f"{case}.nc",
                           {"case": case, "study": study, "label": label}, "k")
            for case, study, label in (("size_1.00mm_traction", "size", "1.00mm"),
                                       ("shape_1to1_traction", "shape", "1to1"))]
    other = write_run(RunSpec("size", "0.71mm", "traction", wall_time_s=30.0),
                      tmp_path / "runs" / "size_0.71mm_traction.nc")
    runs.append(other)
    bench = tmp_path / "benchmarks" / "k.tsv"
    bench.parent.mkdir()
    bench.write_text("s\th:m:s\tmax_rss\n61.5\t0:01:01\t420.0\n")
    benchmarks = {str(p): bench for p in runs[:2]}
    benchmarks[str(other)] = tmp_path / "benchmarks" / "missing.tsv"
    assert report.benchmark_wall_s(bench) == pytest.approx(61.5)
    assert np.isnan(report.benchmark_wall_s(tmp_path / "benchmarks" / "missing.tsv"))
    text = report.run_times_section(runs, run_benchmarks=benchmarks)
    rows = {line.split("|")[1].strip(): line for line in text.splitlines()
            if line.startswith("| ") and not line.startswith("| run")}
    assert "| 61.5 |" in rows["size_1.00mm_traction"] and "| 61.5 |" in rows["shape_1to1_traction"]
    assert rows["shape_1to1_traction"].rstrip().endswith("| size_1.00mm_traction |")
    assert "| 30 |" in rows["size_0.71mm_traction"]  # no benchmark: the run file's time
    assert "- 3 case runs (2 distinct models, each run once): 91.5 s in all." in text
    assert "Wall times of 2 case runs from the workflow's benchmark files" in text
    # without benchmarks: the run files' times, the shared model still counted once
    plain = report.run_times_section(runs)
    assert "- 3 case runs (2 distinct models, each run once): 80 s in all." in plain
    assert "benchmark files" not in plain
