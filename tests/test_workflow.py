"""The Snakemake workflow: the default target plans every stage, fig03 builds from a clean copy,
bad config blocks stop with one line (the quick profile runs end to end in
test_workflow_quick.py)."""

import re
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


def _job_counts(stdout):
    """``{rule: count}`` from the job-stats table of a dry run."""
    table = stdout.split("Job stats:", 1)[1].split("total", 1)[0]
    return {m.group(1): int(m.group(2))
            for m in re.finditer(r"^(\w+)\s+(\d+)\s*$", table, flags=re.MULTILINE)}


def test_default_target_builds_everything(root, tmp_path):
    _copy_workflow(root, tmp_path)
    out = _snakemake("-n", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    jobs = _job_counts(out.stdout)
    # the root Snakefile's default target: workflow/Snakefile's rule all
    assert jobs["default"] == 1
    # every mesh, the 17 distinct models of the 21 cases run once each (a run file per case
    # from its model's run), the three datasets, every figure, the claims, the two
    # convergence variants of config.yaml (4 cases x 9), the braking spread (9 cases x 3
    # shifted copies and their summary) and the report
    assert jobs["mesh_case"] == 21 and jobs["mesh_rail"] == 1 and jobs["figure_03"] == 1
    assert jobs["simulate"] == 17 and jobs["case_run"] == 21
    assert jobs["aggregate"] == 3 and jobs["claims"] == 1
    assert jobs["figure_study"] == 5
    for rule in ("figure_01", "figure_02", "figure_04", "figure_10", "figure_12", "report",
                 "build_start", "claims_table"):
        assert jobs[rule] == 1, rule
    assert jobs["convergence_run"] == 40  # 4 cases x 10 variants
    # the report's animations: the 2.00 mm cases, beside their adhesion curves
    assert jobs["animation"] == 2 and jobs["case_curve"] == 2
    assert "results/animations/size_2.00mm_braking.gif" in out.stdout
    assert jobs["spread_run"] == 27 and jobs["spread_summary"] == 1
    assert "results/spread/number_case3_braking/shift_2.nc" in out.stdout
    assert "results/convergence/size_0.71mm_traction/half_speed.nc" in out.stdout
    assert "results/convergence/size_2.00mm_braking/fine_rail.nc" in out.stdout
    assert "report/reproduction.html" in out.stdout


@pytest.mark.slow
def test_convergence_reruns_each_case_with_its_overrides(root, tmp_path):
    _copy_workflow(root, tmp_path)
    out = _snakemake("-n", "-p", "convergence", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert _job_counts(out.stdout)["convergence_run"] == 40
    # the variant's override; no ParaView series for a convergence run
    assert ("run size_0.71mm_traction --set simulation.wheel_speed=10000.0 --set "
            "outputs.paraview=false --no-progress --json "
            "-o results/convergence/size_0.71mm_traction/half_speed.nc") in out.stdout
    assert ("run size_2.00mm_braking --set simulation.contact_penalty_scale=2.0 --set "
            "outputs.paraview=false --no-progress "
            "--json -o results/convergence/size_2.00mm_braking/penalty_double.nc") in out.stdout
    assert "--set rail.fine_size=0.05" in out.stdout and "--set simulation.safety=0.4" in out.stdout
    # no cases: nothing to rerun, the report still builds
    cfg = tmp_path / "config" / "config.yaml"
    text = cfg.read_text()
    start = text.index("convergence:")
    cfg.write_text(text[:start] + "convergence: {cases: []}\n\n" + text[text.index("cases:\n"):])
    out = _snakemake("-n", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "convergence_run" not in _job_counts(out.stdout)


@pytest.mark.parametrize(
    "block,expect",
    [
        ("convergence: {cases: [size_9mm_traction], variants: {a: {wheel.travel: 5}}}",
         "config error: convergence.cases: 'size_9mm_traction' is not a configured case"),
        ("convergence: {cases: [size_0.71mm_traction], variants: {a: {wheel.nope: 5}}}",
         "config error: convergence.variants.a:"),
        ("convergence: {cases: [size_0.71mm_traction], "
         "variants: {a: {simulation.wheel_speed: -1}}}",
         "config error: convergence.variants.a:"),
    ],
)
def test_bad_convergence_block_stops_with_one_line(root, tmp_path, block, expect):
    _copy_workflow(root, tmp_path)
    cfg = tmp_path / "config" / "config.yaml"
    text = cfg.read_text()
    cfg.write_text(text[:text.index("convergence:")] + block + "\n\n"
                   + text[text.index("cases:\n"):])
    out = _snakemake("-n", cwd=tmp_path)
    assert out.returncode != 0
    assert expect in out.stdout + out.stderr, out.stdout + out.stderr


def test_spread_reruns_each_case_with_the_particles_moved(root, tmp_path):
    _copy_workflow(root, tmp_path)
    out = _snakemake("-n", "-p", "spread", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    jobs = _job_counts(out.stdout)
    assert jobs["spread_run"] == 27 and jobs["spread_summary"] == 1
    # particles.start 55 mm + 0.01, -0.01, 0.02 (config.yaml's shifts), computed, not typed
    for i, start in enumerate(("55.01", "54.99", "55.02")):
        assert (f"run size_2.80mm_braking --set particles.start={start} --set "
                f"outputs.paraview=false --no-progress --json "
                f"-o results/spread/size_2.80mm_braking/shift_{i}.nc") in out.stdout
    # one per model: shape_1to1_braking is size_1.00mm_braking's model, shares its spread
    assert "results/spread/shape_1to1_braking/" not in out.stdout
    assert "traction/shift_" not in out.stdout


@pytest.mark.parametrize(
    "block,expect",
    [
        ("spread: {cases: [size_9mm_braking]}",
         "config error: spread.cases: 'size_9mm_braking' is not a configured case"),
        ("spread: {cases: [size_0.71mm_braking], shifts_mm: [-60]}",
         "config error: spread.shifts_mm[0] = -60:"),
    ],
)
def test_bad_spread_block_stops_with_one_line(root, tmp_path, block, expect):
    _copy_workflow(root, tmp_path)
    cfg = tmp_path / "config" / "config.yaml"
    text = cfg.read_text()
    cfg.write_text(text[:text.index("spread:")] + block + "\n\n"
                   + text[text.index("convergence:"):])
    out = _snakemake("-n", cwd=tmp_path)
    assert out.returncode != 0
    assert expect in out.stdout + out.stderr, out.stdout + out.stderr
    assert len([ln for ln in (out.stdout + out.stderr).splitlines() if "error" in ln]) == 1


@pytest.mark.slow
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
    for rule in ("simulate", "aggregate", "claims", "figure_study", "report", "warm_numba",
                 "convergence_run", "build_start"):
        assert rule in out.stdout, rule
    assert "results/convergence/size_0.71mm_traction/damping_5pct.nc" in out.stdout
    assert "half_speed" not in out.stdout and "fine_rail" not in out.stdout
    # the animations config analysis.animations names (quick: the two 0.71 mm cases), beside
    # their curves, and no other
    assert "results/animations/size_0.71mm_braking.gif" in out.stdout
    assert "results/figures/curves/size_0.71mm_traction.png" in out.stdout
    assert "results/animations/number_case2_braking.gif" not in out.stdout
    # no spread runs on the quick profile; the summary (empty) still feeds claims and report
    assert "spread_run" not in _job_counts(out.stdout)
    assert _job_counts(out.stdout)["spread_summary"] == 1


def test_a_model_shared_by_two_cases_is_simulated_once(root, tmp_path):
    from sandrepro import config as cfg

    _copy_workflow(root, tmp_path)
    key = cfg.model_key(cfg.load(root / "config" / "config.yaml"), "shape_1to1_traction")
    out = _snakemake("-n", "-p", "results/runs/shape_1to1_traction.nc",
                     "results/runs/size_1.00mm_traction.nc", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    jobs = _job_counts(out.stdout)
    assert jobs["simulate"] == 1 and jobs["case_run"] == 2
    # run as the first configured case of the model, into results/models/{key}.nc
    assert ("run size_1.00mm_traction --no-progress --json --mesh "
            "results/meshes/cases/size_1.00mm_traction.vtu") in out.stdout
    assert f"-o results/models/{key}.nc" in out.stdout


def test_every_job_but_the_small_ones_writes_a_benchmark(root):
    """Wall time of every mesh, simulate, convergence, dataset, figure and report job (the run
    times)."""
    rules = "".join((root / "workflow" / "rules" / f).read_text()
                    for f in ("common.smk", "mesh.smk", "simulate.smk", "analysis.smk",
                              "figures.smk", "convergence.smk"))
    for rule in ("mesh_particle", "mesh_case", "mesh_rail", "simulate", "convergence_run",
                 "aggregate", "claims", "figure_01", "figure_02", "figure_03", "figure_04",
                 "figure_study", "figure_10", "figure_12", "case_curve", "report"):
        body = rules.split(f"rule {rule}:\n", 1)[1].split("\nrule ", 1)[0]
        bench = body.split("    benchmark:\n        ", 1)[1].split("\n", 1)[0]
        assert bench.startswith(('"results/benchmarks/', "SIMULATE_BENCHMARK",
                                 "CONVERGENCE_BENCHMARK")), rule
    assert 'SIMULATE_BENCHMARK = "results/benchmarks/simulate/{key}.tsv"' in rules
    assert ('CONVERGENCE_BENCHMARK = "results/benchmarks/convergence/{case}/{variant}.tsv"'
            in rules)


def test_snakemake_lint_finds_nothing(root, tmp_path):
    """The catalog's lints (a conda environment on every rule, rules and functions in separate
    files, no globals in shell commands, no long run blocks) all pass."""
    _copy_workflow(root, tmp_path)
    out = subprocess.run([sys.executable, "-m", "snakemake", "--lint"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Lints for" not in out.stdout + out.stderr


def test_workflow_snakefile_runs_alone_like_the_root_entry_point(root, tmp_path):
    """The catalog layout: a copy without the root Snakefile (Snakemake then finds
    workflow/Snakefile) plans every job that test_default_target_builds_everything plans from
    the root entry point, as rule all."""
    _copy_workflow(root, tmp_path)
    (tmp_path / "Snakefile").unlink()
    out = _snakemake("-n", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Snakefile: " + str(tmp_path / "workflow" / "Snakefile") in out.stdout + out.stderr
    jobs = _job_counts(out.stdout)
    assert jobs["all"] == 1 and "default" not in jobs
    assert jobs["mesh_case"] == 21 and jobs["simulate"] == 17 and jobs["case_run"] == 21
    assert jobs["convergence_run"] == 40 and jobs["report"] == 1 and jobs["claims_table"] == 1


def test_report_embeds_the_configured_animations(root, tmp_path):
    """Config `analysis.animations` adds each case's animation and its adhesion curve to the
    report's inputs (none by default)."""
    _copy_workflow(root, tmp_path)
    quick = ("-n", "-p", "report", "--configfile", "config/quick.yaml")
    # (none by default: test_report_dag_covers_every_stage_on_the_quick_config)
    # the animation rule is another stage's: stand in for its output
    gif = tmp_path / "results" / "animations" / "size_0.71mm_traction.gif"
    gif.parent.mkdir(parents=True)
    gif.write_bytes(b"GIF89a")
    cfg = tmp_path / "config" / "quick.yaml"
    cfg.write_text(cfg.read_text() + "\nanalysis: {animations: [size_0.71mm_traction]}\n")
    out = _snakemake(*quick, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert _job_counts(out.stdout)["case_curve"] == 1
    assert "results/figures/curves/size_0.71mm_traction.png" in out.stdout
    # without the file the report cannot be planned unless a rule makes it (the animation
    # rule, once included, plans it: its output is then named as missing)
    gif.unlink()
    out = _snakemake(*quick, cwd=tmp_path)
    assert "results/animations/size_0.71mm_traction.gif" in out.stdout + out.stderr


def test_an_unknown_animated_case_stops_with_one_line(root, tmp_path):
    _copy_workflow(root, tmp_path)
    cfg = tmp_path / "config" / "quick.yaml"
    cfg.write_text(cfg.read_text() + "\nanalysis: {animations: [size_9mm_traction]}\n")
    out = _snakemake("-n", "report", "--configfile", "config/quick.yaml", cwd=tmp_path)
    assert out.returncode != 0
    assert "config error: analysis.animations: 'size_9mm_traction' not a configured case" in (
        out.stdout + out.stderr)
