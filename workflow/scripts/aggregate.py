"""Rule aggregate: the run files of one study on a common displacement grid (netCDF)."""

from sandrepro.analysis.datasets import study_dataset, write_dataset
from sandrepro.io.atomic import rule_log

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    p = snakemake.params
    ds = study_dataset(
        list(snakemake.input.runs),
        p.study,
        grid_step_mm=p.grid_step_mm,
        travel_mm=p.travel_mm,
        config_hash=p.config_hash,
        case_info=p.case_info,
    )
    write_dataset(ds, snakemake.output.dataset)
    print(ds)
