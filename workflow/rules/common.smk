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
    return [
        "results/figures/fig03.png",
        "results/figures/fig03.pdf",
        expand("results/meshes/cases/{case}.vtu", case=CASES),
        "results/meshes/rail.vtu",
    ]
