"""Rule case_run: results/runs/{case}.nc from the run of the case's model, with its own
case, study and label (sandrepro.io.run_files.write_case_run)."""

from sandrepro.io.atomic import rule_log
from sandrepro.io.run_files import write_case_run

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    write_case_run(snakemake.input.model, snakemake.output.run, snakemake.params.attrs,
                   snakemake.params.model_key)
    print(f"{snakemake.output.run}: model {snakemake.params.model_key} "
          f"({snakemake.input.model}) as case {snakemake.params.attrs['case']}")
