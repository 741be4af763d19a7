"""The paper figures we draw: one entry each, the one figure map of the project.

Read by the workflow rules (targets, inputs, report captions and categories), the figure
script (``workflow/scripts/figure.py``: which module draws a figure), the report (captions)
and the tests. A figure's caption is ``captions/<name>.rst`` beside this module, shown under
the figure in Snakemake's report and in ``report/reproduction.md``.

To add a figure: write ``figNN_<what>.py`` with a ``draw(..., outputs)`` function, its
caption ``captions/figNN.rst``, an entry here, and (unless it reads a study dataset, which
``figure_study`` covers) a rule in ``workflow/rules/analysis.smk``.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from types import ModuleType

#: Folder of the caption files (reStructuredText, one paragraph each).
CAPTION_DIR = Path(__file__).resolve().with_name("captions")

#: What a figure's ``draw`` reads, by :attr:`Figure.reads`.
READS = {
    "config": "config blocks (and, for Fig. 1, a case's particle mesh)",
    "meshes": "the particle meshes",
    "run_pair": "the traction and braking run files of one particle",
    "run": "one run file",
    "runs": "every run file",
    "study": "one study dataset",
}


@dataclass(frozen=True)
class Figure:
    """One paper figure.

    ``name`` is the file stem and the Snakemake target (``fig05``); ``module`` the module
    of :mod:`sandrepro.figures` that draws it; ``category`` its section in Snakemake's
    report; ``reads`` what its ``draw`` takes (a key of :data:`READS`); ``study`` and
    ``operation`` the study dataset a ``study`` figure draws and its operation (None: both).
    """

    name: str
    number: int
    module: str
    title: str
    category: str
    reads: str
    study: str | None = None
    operation: str | None = None

    @property
    def caption_file(self) -> Path:
        """The caption (``captions/<name>.rst``)."""
        return CAPTION_DIR / f"{self.name}.rst"

    @property
    def caption(self) -> str:
        """The caption as one line of text."""
        return " ".join(self.caption_file.read_text(encoding="utf-8").split())

    def load(self) -> ModuleType:
        """The module that draws the figure."""
        return import_module(f"sandrepro.figures.{self.module}")


#: Every figure, by name, in paper order (there is no Fig. 9: a photograph).
FIGURES: dict[str, Figure] = {f.name: f for f in (
    Figure("fig01", 1, "fig01_model", "the model", "Model", "config"),
    Figure("fig02", 2, "fig02_cohesive_law", "the cohesive law", "Model", "config"),
    Figure("fig03", 3, "fig03_meshes", "particle meshes", "Meshes", "meshes"),
    Figure("fig04", 4, "fig04_fracture", "fracture snapshots, traction and braking",
           "Fracture", "run_pair"),
    Figure("fig05", 5, "fig05_size_traction", "size, traction", "Adhesion enhancement",
           "study", "size", "traction"),
    Figure("fig06", 6, "fig06_size_braking", "size, braking", "Adhesion enhancement",
           "study", "size", "braking"),
    Figure("fig07", 7, "fig07_shape_traction", "shape, traction", "Adhesion enhancement",
           "study", "shape", "traction"),
    Figure("fig08", 8, "fig08_shape_braking", "shape, braking", "Adhesion enhancement",
           "study", "shape", "braking"),
    Figure("fig10", 10, "fig10_case2_braking", "Case 2 under braking", "Fracture", "run"),
    Figure("fig11", 11, "fig11_number", "number, traction and braking",
           "Adhesion enhancement", "study", "number"),
    Figure("fig12", 12, "fig12_fragments", "fragments left behind or pushed ahead",
           "Fracture", "runs"),
)}

#: The figures drawn from a study dataset (rule ``figure_study``).
STUDY_FIGURES: dict[str, Figure] = {n: f for n, f in FIGURES.items() if f.reads == "study"}
