# Shared helpers: config validation (one-line errors), case and particle lists, targets.

import sys
from pathlib import Path

from snakemake.utils import validate

from sandrepro import config as sandrepro_config
from sandrepro.figures.registry import CAPTION_DIR, FIGURES, STUDY_FIGURES
from sandrepro.geometry.case_layout import configured_particles
from sandrepro.io.provenance import PACKAGE_DIR, code_hash, solver_hash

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


#: Hash of the source of every module a run may use (sandrepro.io.provenance.solver_hash):
#: a param of every rule that runs the solver, so that an edit of the solver's sources reruns
#: the runs on the next `snakemake` (the params rerun trigger), and only those rules'.
SOLVER_HASH = solver_hash()
#: The workflow's scripts.
SCRIPTS = Path(workflow.current_basedir).parent / "scripts"
#: The figures' shared matplotlib style.
FIGURE_STYLE = Path(PACKAGE_DIR) / "figures" / "sandrepro.mplstyle"


def script_code(script, *modules, data=()):
    """Hash of the package code the workflow script ``script`` runs (its imports and
    ``modules``, followed through the package; sandrepro.io.provenance.code_hash): a param
    of the rule, so that an edit of that code reruns the rule and what depends on it."""
    return code_hash(*modules, script=SCRIPTS / script, data=data)


def figure_code(name):
    """Hash of the code that draws figure ``name``: the figure script, the figure's module and
    what they import, and the style (an edit of one figure module reruns that figure)."""
    return script_code("figure.py", f"sandrepro.figures.{FIGURES[name].module}",
                       data=[FIGURE_STYLE])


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
