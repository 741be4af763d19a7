"""No stale results: the code hashes the workflow's rules carry (sandrepro.io.provenance), and the
report's refusal to combine run files of another solver or config (analysis.consistency).

The end-to-end check (an edited solver module reruns the quick profile's simulations, an
edited figure module only the figures) is in test_workflow_quick.py.
"""

import shutil
import subprocess
import sys

import netCDF4
import pytest
from synthetic_runs import paper_like_specs, write_runs

from sandrepro.analysis import report
from sandrepro.analysis.consistency import MixedRuns, check_runs
from sandrepro.io import provenance


def _package_copy(root, tmp_path):
    dest = tmp_path / "pkg" / "sandrepro"
    shutil.copytree(root / "src" / "sandrepro", dest,
                    ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _hashes(pkg):
    """Solver hash and the code hashes of fig05, the report and the datasets, computed by the
    package copy at ``pkg`` in a fresh process."""
    code = ("from sandrepro.io import provenance as p; import sys; "
            "print(p.solver_hash(), p.code_hash('sandrepro.figures.fig05_size_traction'), "
            "p.code_hash('sandrepro.analysis.report'), p.code_hash('sandrepro.analysis.datasets'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PYTHONPATH": str(pkg.parent), "PATH": "/usr/bin:/bin"},
                         check=True)
    return dict(zip(("solver", "fig05", "report", "datasets"), out.stdout.split()))


#: An edit of each file, the hash it must change and those it must leave as they were.
EDITS = (
    ("solver/integrator.py", "solver", ("fig05", "report", "datasets")),
    ("figures/fig05_size_traction.py", "fig05", ("solver", "report", "datasets")),
    ("analysis/report.py", "report", ("solver",)),
)


def test_an_edit_changes_the_hashes_of_what_uses_the_edited_module(root, tmp_path):
    pkg = _package_copy(root, tmp_path)
    before = _hashes(pkg)
    assert before["solver"] == provenance.solver_hash()  # relative paths: the copy hashes alike
    for path, changed, kept in EDITS:
        with open(pkg / path, "a") as f:
            f.write(f"\n# an edit of {path}\n")
        after = _hashes(pkg)
        assert after[changed] != before[changed], path
        assert {k: after[k] for k in kept} == {k: before[k] for k in kept}, path
        before = after


def test_a_run_imports_no_module_the_solver_hash_leaves_out():
    code = ("import sys; from sandrepro import cli, wheel_rail; "
            "from sandrepro.io import checkpoint, lock, mesh_files; "
            "from sandrepro.solver import history; "
            "print(' '.join(m for m in sys.modules if m.startswith('sandrepro.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    loaded = out.stdout.split()
    assert "sandrepro.wheel_rail.run_loop" in loaded
    left_out = [m for m in loaded if m.split(".")[1].removesuffix(".py")
                in {p.removesuffix(".py") for p in provenance.NOT_SOLVER}]
    assert left_out == []


def _set_attrs(path, **attrs):
    with netCDF4.Dataset(path, "a") as nc:
        nc.setncatts(attrs)


@pytest.fixture
def runs(tmp_path):
    paths = [p for ps in write_runs(paper_like_specs(), tmp_path / "runs").values() for p in ps]
    for p in paths:
        _set_attrs(p, solver_hash="5017e4a5e0000001", config_hash="cafe000000000001")
    return paths


def _report(tmp_path, runs, **kw):
    claim = {"id": 1, "claim": "c", "paper": "p", "ours": "o", "verdict": "reproduced"}
    return report.build_report({}, [claim], {}, tmp_path / "report" / "r.md", None,
                               runs=runs, **kw)


def test_the_report_refuses_runs_of_another_solver_or_config_in_one_line(tmp_path, runs):
    assert check_runs(runs) == {}
    _report(tmp_path, runs)  # one solver, one config: fine
    (tmp_path / "report" / "r.md").unlink()
    by_case = {p.stem: p for p in runs}
    _set_attrs(by_case["size_1.00mm_braking"], solver_hash="0ld5017e40000002")
    _set_attrs(by_case["shape_2to1_traction"], config_hash="0ldc0f1900000003")
    with pytest.raises(MixedRuns) as info:
        _report(tmp_path, runs)
    text = str(info.value)
    assert "\n" not in text
    assert "size_1.00mm_braking (solver 0ld5017e)" in text
    assert "shape_2to1_traction (config 0ldc0f19)" in text
    assert not (tmp_path / "report" / "r.md").exists()


def test_allowed_mixed_runs_are_marked_in_the_claims_table(tmp_path, runs):
    by_case = {p.stem: p for p in runs}
    _set_attrs(by_case["size_1.00mm_braking"], solver_hash="0ld5017e40000002")
    md = _report(tmp_path, runs, allow_mixed=True)
    assert ("**Mixed runs** (allowed by `analysis.allow_mixed`): size_1.00mm_braking "
            "(solver 0ld5017e)") in md
    row = next(line for line in md.splitlines() if line.startswith("| 1 |"))
    assert row.endswith("| mixed: size_1.00mm_braking |")
