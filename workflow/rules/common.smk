# Shared helpers: config validation (one-line errors), case and particle lists, targets.

import sys
from pathlib import Path

from snakemake.utils import validate

from sandrepro import config as sandrepro_config
from sandrepro.geometry.case_layout import configured_particles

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
    """Targets that need no run: every mesh and Figs. 1-3.

    Rule ``all`` adds the runs, datasets, the run-based figures, the sensitivity runs
    and the report (``analysis_targets``, ``sensitivity_targets``).
    """
    return [
        expand("results/figures/{fig}.{ext}", fig=("fig01", "fig02", "fig03"),
               ext=("png", "pdf")),
        expand("results/meshes/cases/{case}.vtu", case=CASES),
        "results/meshes/rail.vtu",
    ]
