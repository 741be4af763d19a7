# Shared helpers: config validation (one-line errors), case and particle lists, targets.

import sys
from pathlib import Path

from snakemake.utils import validate

from sandrepro import config as sandrepro_config
from sandrepro.figures.registry import CAPTION_DIR, FIGURES, STUDY_FIGURES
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


#: File formats of every figure.
FIGURE_FORMATS = ("png", "pdf")


def figure_files(name):
    """The files of figure ``name``: ``results/figures/<name>.<format>``."""
    return expand("results/figures/{fig}.{ext}", fig=name, ext=FIGURE_FORMATS)


def figure_report(name):
    """The PNG of figure ``name`` (or ``{fig}``, the study figures) with its caption, for the
    Snakemake report (captions and categories from sandrepro.figures.registry)."""
    if name in FIGURES:
        category = FIGURES[name].category
    else:
        (category,) = {f.category for f in STUDY_FIGURES.values()}
    return report(f"results/figures/{name}.png", caption=str(CAPTION_DIR / f"{name}.rst"),
                  category=category)


def drawing(name):
    """The message of the rule drawing figure ``name``."""
    figure = FIGURES[name]
    return f"Drawing Fig. {figure.number} ({figure.title})"


def all_targets():
    """Targets that need no run: every mesh and Figs. 1-3.

    Rule ``all`` adds the runs, datasets, the run-based figures, the convergence runs
    and the report (``analysis_targets``, ``convergence_targets``).
    """
    return [
        figure_files([n for n, f in FIGURES.items() if f.reads in ("config", "meshes")]),
        expand("results/meshes/cases/{case}.vtu", case=CASES),
        "results/meshes/rail.vtu",
    ]
