"""Faults tried: a full disk while a run file or a study dataset is written, a kill in the preload,
a damaged run file before the aggregate rule, random malformed config values. Each keeps what
was there and says so in one line (docs/robustness.md, "Faults tried")."""

import json
import runpy
import subprocess
import sys
import types

import numba
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hs
from robustness_helpers import CASE, command, differences, env, open_run, run_cli

from sandrepro import cli
from sandrepro import config as cfg
from sandrepro import wheel_rail as wr
from sandrepro.io import checkpoint as ckpt
from sandrepro.io.atomic import stale_temporaries


@pytest.fixture(scope="module")
def reference(tiny):
    out = tiny / "reference.nc"
    done = run_cli(command(tiny / "tiny.yaml", out), cwd=tiny)
    assert done.returncode == 0, done.stderr
    return out


#: Runs ``sandrepro.cli.main(argv[2:])`` with the file size limit ``argv[1]`` (bytes) set
#: just before the run file is written: the disk fills at the end of the run. SIGXFSZ is
#: ignored, so a write past the limit fails with EFBIG as on a full disk.
FULL_AT_THE_END = """
import resource, signal, sys
from sandrepro import cli
from sandrepro.solver import history
real = history.write_netcdf
def write_netcdf(ds, path):
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[1]), resource.RLIM_INFINITY))
    return real(ds, path)
history.write_netcdf = write_netcdf
sys.exit(cli.main(sys.argv[2:]))
"""


def test_a_full_disk_while_the_run_file_is_written_keeps_the_old_file_and_resumes(
        tiny, reference):
    out = tiny / "full.nc"
    out.write_bytes(b"the previous run file")
    argv = command(tiny / "tiny.yaml", out)[3:]  # after "python -m sandrepro.cli"
    full = run_cli([sys.executable, "-c", FULL_AT_THE_END, "20000", *argv], cwd=tiny)
    assert full.returncode == 2, full.stderr
    lines = full.stderr.strip().splitlines()
    assert "Traceback" not in full.stderr and "HDF5" not in full.stderr, full.stderr
    ck = ckpt.default_path(out)
    assert lines[-1].startswith(f"sandrepro: cannot write {out}: ")
    assert "disk full" in lines[-1] and "the previous file stays as it was" in lines[-1]
    assert lines[-1].endswith(f"the checkpoint {ck} stays: make room and rerun the same "
                              "command to resume")
    assert out.read_bytes() == b"the previous run file" and stale_temporaries(out) == []
    again = run_cli(command(tiny / "tiny.yaml", out), cwd=tiny)
    assert again.returncode == 0, again.stderr
    assert "resuming from checkpoint" in again.stderr
    assert differences(open_run(reference), open_run(out)) == []


def test_a_full_disk_while_a_study_dataset_is_written_keeps_the_old_one(tmp_path):
    path = tmp_path / "size.nc"
    path.write_bytes(b"the previous dataset")
    code = """
import resource, signal, sys
import numpy as np, xarray as xr
from sandrepro.analysis.datasets import write_dataset
from sandrepro.io.atomic import rule_log
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (20000, resource.RLIM_INFINITY))
ds = xr.Dataset({"mu": ("x", np.random.default_rng(1).random(50000))})
with rule_log(sys.argv[2]):
    write_dataset(ds, sys.argv[1])
"""
    log = tmp_path / "aggregate.log"
    done = subprocess.run([sys.executable, "-c", code, str(path), str(log)],
                          capture_output=True, text=True, env=env())
    assert done.returncode == 1
    assert done.stderr.strip() == log.read_text().strip()  # one line, in the log and shown
    assert done.stderr.startswith(f"error: cannot write {path}: ") and "\n" not in \
        done.stderr.strip()
    assert "the previous file stays as it was" in done.stderr
    assert path.read_bytes() == b"the previous dataset" and stale_temporaries(path) == []


def test_a_run_stopped_in_the_preload_resumes_there_to_the_same_history(tiny, reference):
    config = cfg.load(tiny / "tiny.yaml")
    ck = tiny / "preload.nc.ckpt.npz"
    calls = {"n": 0}

    def stop():  # the third chunk of the preload (about 900 of its 10,000 steps)
        calls["n"] += 1
        return calls["n"] == 3

    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        with pytest.raises(wr.RunInterrupted):
            wr.run(wr.build(config, CASE), progress=False, checkpoint=ck, stop_requested=stop)
        header = ckpt.load(ck)[0]
        res = wr.run(wr.build(config, CASE), progress=False, checkpoint=ck)
    finally:
        numba.set_num_threads(saved)
    assert header["phase"] == "preload"
    assert 0 < header["step"] < res.preload["steps"]
    assert res.resumed_from_step == header["step"]  # the preload was not redone
    wr.finish_checkpoint(res)
    from sandrepro.solver.history import write_netcdf

    write_netcdf(res.dataset, tiny / "preload.nc")
    assert differences(open_run(reference), open_run(tiny / "preload.nc")) == []


def test_a_damaged_run_file_makes_the_aggregate_rule_name_the_case_to_rerun(root, tmp_path):
    from synthetic_runs import paper_like_specs, write_runs

    paths = write_runs([s for s in paper_like_specs() if s.study == "number"], tmp_path / "runs")
    damaged = paths["number"][1]
    damaged.write_bytes(damaged.read_bytes()[:3000])  # a copy cut short
    log = tmp_path / "logs" / "number.log"
    fake = types.SimpleNamespace(
        input=types.SimpleNamespace(runs=[str(p) for p in paths["number"]]),
        output=types.SimpleNamespace(dataset=str(tmp_path / "number.nc")),
        params=types.SimpleNamespace(study="number", grid_step_mm=0.5, travel_mm=110.0,
                                     config_hash="c", case_info=None),
        log=[str(log)])
    with pytest.raises(SystemExit) as info:
        runpy.run_path(str(root / "workflow" / "scripts" / "aggregate.py"),
                       init_globals={"snakemake": fake})
    text = str(info.value.code)
    assert "\n" not in text and text.startswith(f"error: run file {damaged} is damaged")
    assert f"rerun case {damaged.stem} " in text
    assert "Traceback" not in log.read_text() and text in log.read_text()
    assert not (tmp_path / "number.nc").exists()


# --- random malformed config values: exit 2 and one line, never a traceback ----------------------


def _leaves(tree, prefix=()):
    """``(path, value)`` of every scalar leaf of a config mapping (lists by index)."""
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _leaves(v, (*prefix, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from _leaves(v, (*prefix, i))
    else:
        yield prefix, tree


def _wrong_for(value):
    """Values of another type than ``value`` (and non-finite ones for a number)."""
    junk = hs.one_of(hs.text(max_size=8), hs.lists(hs.integers(), max_size=2),
                     hs.dictionaries(hs.text(max_size=3), hs.integers(), max_size=1))
    if isinstance(value, bool):
        return junk | hs.floats(allow_nan=False)
    if isinstance(value, (int, float)):
        return (hs.text(max_size=8).filter(lambda t: not _is_number(t))
                | hs.sampled_from([float("nan"), float("inf"), float("-inf")])
                | hs.lists(hs.floats(), max_size=2) | hs.booleans())
    if isinstance(value, str):
        return hs.one_of(hs.floats(), hs.lists(hs.integers(), max_size=2), hs.booleans())
    return junk


def _is_number(text):
    try:
        float(yaml.safe_load(text))
        return True
    except Exception:
        return False


@pytest.fixture(scope="module")
def paper_tree(root):
    return yaml.safe_load((root / "config" / "config.yaml").read_text())


@pytest.fixture(scope="module")
def leaves(paper_tree):
    # the convergence variants map free keys to free values: any value is a value there
    return [(p, v) for p, v in _leaves(paper_tree) if p[0] != "convergence" and v is not None]


def _one_line_exit_2(argv, capsys):
    rc = cli.main(argv)
    err = capsys.readouterr().err
    assert rc == 2, (argv, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("sandrepro: ")


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=hs.data())
def test_a_malformed_config_value_exits_2_in_one_line(data, leaves, paper_tree, tmp_path,
                                                       capsys):
    path, value = data.draw(hs.sampled_from(leaves))
    bad = data.draw(_wrong_for(value))
    tree = json.loads(json.dumps(paper_tree))
    node = tree
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = bad
    where = tmp_path / "bad.yaml"
    where.write_text(yaml.safe_dump(tree))
    _one_line_exit_2(["--config", str(where), "cases"], capsys)


@settings(max_examples=50, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=hs.data())
def test_a_malformed_mesh_file_exits_2_in_one_line(data, root, tmp_path, capsys):
    """Any cut of a good VTU, or bytes of another kind, before the run builds anything."""
    good = _good_mesh(root, tmp_path)
    raw = good.read_bytes()
    kind = data.draw(hs.sampled_from(["cut", "bytes", "text"]))
    if kind == "cut":
        body = raw[:data.draw(hs.integers(0, len(raw) - 100))]
    elif kind == "bytes":
        body = data.draw(hs.binary(max_size=200))
    else:
        body = data.draw(hs.text(max_size=200)).encode()
    bad = tmp_path / "bad.vtu"
    bad.write_bytes(body)
    which = data.draw(hs.sampled_from(["--mesh", "--rail-mesh"]))
    _one_line_exit_2(["run", CASE, which, str(bad), "-o", str(tmp_path / "x.nc")], capsys)


_GOOD = {}


def _good_mesh(root, tmp_path):
    if "vtu" not in _GOOD:
        from sandrepro.geometry.case_layout import case_particle_mesh
        from sandrepro.io.mesh_files import write_mesh

        paper = cfg.load(root / "config" / "config.yaml")
        path = tmp_path.parent / "good.vtu"
        write_mesh(case_particle_mesh(paper, cfg.get_case(paper, CASE)), path)
        _GOOD["vtu"] = path
    return _GOOD["vtu"]

