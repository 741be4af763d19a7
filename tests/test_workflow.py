"""The Snakemake workflow: the full DAG resolves, and fig03 builds from a clean copy."""

import shutil
import subprocess
import sys

import pytest


def _copy_workflow(root, dest):
    for name in ("Snakefile", "workflow", "config", "report"):
        src = root / name
        if src.is_dir():
            shutil.copytree(src, dest / name)
        else:
            shutil.copy(src, dest / name)


def _snakemake(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "--cores", "2", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_full_workflow_dag_resolves(root, tmp_path):
    _copy_workflow(root, tmp_path)
    out = _snakemake("-n", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "mesh_case" in out.stdout and "figure_03" in out.stdout


def test_fig03_builds_from_clean_copy(root, tmp_path):
    _copy_workflow(root, tmp_path)
    out = _snakemake("fig03", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    png = tmp_path / "results" / "figures" / "fig03.png"
    assert png.stat().st_size > 10_000
    assert (tmp_path / "results" / "figures" / "fig03.pdf").is_file()
    assert (tmp_path / "logs" / "figures" / "fig03.log").is_file()
    import json

    for summary in (tmp_path / "results" / "meshes" / "particles").glob("*.json"):
        data = json.loads(summary.read_text())
        if data["paper_n_triangles"]:
            assert abs(data["n_triangles"] / data["paper_n_triangles"] - 1) <= 0.05


@pytest.mark.parametrize(
    "bad,expect",
    [
        ("particle: 0.5", "config error: friction.particle = 1.5: must be <= 1"),
    ],
)
def test_workflow_stops_with_one_line_on_bad_config(root, tmp_path, bad, expect):
    _copy_workflow(root, tmp_path)
    cfg = tmp_path / "config" / "config.yaml"
    cfg.write_text(cfg.read_text().replace(bad, "particle: 1.5"))
    out = _snakemake("-n", cwd=tmp_path)
    assert out.returncode != 0
    assert expect in out.stdout + out.stderr


def test_slurm_profile_dry_run_plans_every_job(root, tmp_path):
    pytest.importorskip("snakemake_executor_plugin_slurm")
    _copy_workflow(root, tmp_path)
    shutil.copytree(root / "profiles", tmp_path / "profiles")
    out = subprocess.run(
        [sys.executable, "-m", "snakemake", "--profile", "profiles/slurm", "-n"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "This was a dry-run" in out.stdout
    assert "mesh_case" in out.stdout


def test_report_dag_covers_every_stage_on_the_quick_config(root, tmp_path):
    _copy_workflow(root, tmp_path)
    out = _snakemake("-n", "report", "--configfile", "config/quick.yaml", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    for rule in ("simulate", "aggregate", "claims", "figure_study", "report", "warm_numba"):
        assert rule in out.stdout, rule
