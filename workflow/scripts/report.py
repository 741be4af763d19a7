"""Rule report: report/reproduction.md and .html with the claims table and diagnostics."""

import json

from sandrepro.analysis.datasets import read_dataset
from sandrepro.analysis.report import build_report
from sandrepro.io.atomic import rule_log

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    datasets = {}
    for path in snakemake.input.datasets:
        ds = read_dataset(path)
        datasets[ds.attrs["study"]] = ds
    with open(snakemake.input.claims) as f:
        claims = json.load(f)
    figures = dict(zip(snakemake.params.figure_names, snakemake.input.figures))
    sens = snakemake.params.sensitivity
    sensitivity = None
    if sens["variants"]:
        sensitivity = {
            "case": sens["case"],
            "base": snakemake.input.sensitivity_base[0],
            "variants": {
                name: {"path": path, "set": sens["variants"][name]}
                for name, path in zip(sens["variants"], snakemake.input.sensitivity_runs)
            },
        }
    build_report(
        datasets,
        claims,
        figures,
        snakemake.output.md,
        snakemake.output.html,
        mesh_summaries=list(snakemake.input.mesh_summaries),
        template=snakemake.input.template,
        config_hash=snakemake.params.config_hash,
        runs=list(snakemake.input.runs),
        sensitivity=sensitivity,
        build_stamp=snakemake.input.build_stamp,
        run_benchmarks=snakemake.params.run_benchmarks,
    )
    print(f"wrote {snakemake.output.md} and {snakemake.output.html}")
