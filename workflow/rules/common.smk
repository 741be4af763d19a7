# Shared helpers: config validation (one-line errors), case and particle lists, targets.

import sys
from pathlib import Path

from snakemake.utils import validate

from sandrepro import config as sandrepro_config
from sandrepro.case_meshes import configured_particles

try:
    sandrepro_config.validate(config)
except sandrepro_config.ConfigError as exc:
    sys.exit(str(exc))
validate(config, "../schemas/config.schema.yaml")

CASES = list(sandrepro_config.cases(config))
PARTICLES = list(configured_particles(config))


wildcard_constraints:
    case="|".join(map(lambda s: s.replace(".", r"\."), CASES)) or "NONE",
    particle="|".join(map(lambda s: s.replace(".", r"\."), PARTICLES)) or "NONE",


def mesh_params():
    """Config blocks that change every particle mesh."""
    return {"mesh": config["mesh"], "particles": config["particles"]}


def all_targets():
    """Default targets: every mesh and the figures that need no run.

    The runs, datasets, the run-based figures and the report are built by
    ``snakemake --cores 2 report`` (or a figure name) until crushing is stable
    (README, Status).
    """
    return [
        expand("results/figures/{fig}.{ext}", fig=("fig01", "fig02", "fig03"),
               ext=("png", "pdf")),
        expand("results/meshes/cases/{case}.vtu", case=CASES),
        "results/meshes/rail.vtu",
    ]
