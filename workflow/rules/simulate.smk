# Simulation: one explicit wheel-rail run per case (sandrepro run), netCDF per docs/run_output.md.

from sandrepro.io.provenance import ANALYSIS_ONLY_BLOCKS


# Analysis-only blocks stay out of the runs' config, so editing them reruns no simulation
# (the checkpoints ignore the same blocks: sandrepro.io.checkpoint.NEUTRAL_BLOCKS; a run's
# config hash leaves out sandrepro.io.provenance.ANALYSIS_ONLY_BLOCKS).
RUN_CONFIG_EXCLUDES = ("sensitivity", *ANALYSIS_ONLY_BLOCKS)


rule effective_config:
    output:
        "results/config.yaml",
    params:
        config=lambda wc: {k: v for k, v in config.items() if k not in RUN_CONFIG_EXCLUDES},
    log:
        "logs/simulate/effective_config.log",
    message:
        "Writing the validated config the runs use"
    script:
        "../scripts/write_config.py"


rule warm_numba:
    input:
        config="results/config.yaml",
    output:
        touch("results/.numba_warm"),
    log:
        "logs/simulate/warm_numba.log",
    message:
        "Compiling the numba kernels once, before parallel runs use the cache"
    threads: 1
    shell:
        "NUMBA_NUM_THREADS={threads} sandrepro --config {input.config} run {CASES[0]} "
        "--set travel=0.01 "
        "--set simulation.preload_time=1e-7 --set simulation.load_ramp_time=0 --no-progress "
        "--set robustness.checkpoint=false --set robustness.energy_error_limit=1e6 "
        "-o results/.numba_warm.nc > {log} 2>&1 && rm -f results/.numba_warm.nc"


# A run checkpoints to results/runs/{case}.nc.ckpt.npz (beside its output, not a declared
# output, so Snakemake leaves it when a job is killed): rerunning Snakemake after an
# interruption redoes only the jobs whose run file is missing, and each of those resumes
# from its checkpoint (docs/robustness.md). The run file itself appears only when
# complete (written under a temporary name, then renamed).
rule simulate:
    input:
        config="results/config.yaml",
        mesh="results/meshes/cases/{case}.vtu",
        rail="results/meshes/rail.vtu",
        warm="results/.numba_warm",
    output:
        run="results/runs/{case}.nc",
    # one numba thread per run: jobs in parallel use the cores better than threads do, and
    # more threads than cores made a run 20x slower (2 jobs x 2 threads on 2 cores)
    threads: 1
    resources:
        runtime=240,
    log:
        "logs/simulate/{case}.log",
    message:
        "Running case {wildcards.case} (wheel over particle, explicit dynamics)"
    params:
        failed=lambda wc: f"results/runs/{wc.case}.failed.nc",
    # A run the failure checks stop (exit status 3: NaN, energy balance, inverted triangle,
    # penetration) keeps its history up to the failure as the run file, with the reason in
    # its `failure` attribute: the datasets mark it incomplete and the report shows how far
    # it got and why, instead of the whole build stopping on one case.
    shell:
        "NUMBA_NUM_THREADS={threads} sandrepro --config {input.config} run {wildcards.case} "
        "--no-progress --json --mesh {input.mesh} --rail-mesh {input.rail} -o {output.run} > {log} 2>&1 "
        "|| {{ rc=$?; if [ $rc -eq 3 ] && [ -f {params.failed} ]; then "
        "mv {params.failed} {output.run}; echo 'kept the history up to the failure' >> {log}; "
        "else exit $rc; fi; }}"
