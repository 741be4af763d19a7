"""Fig. 5: particle size under traction, (a) adhesion enhancement, (b) normalised."""

from __future__ import annotations

from pathlib import Path

from sandrepro.analysis.claims import PAPER_PER_FRAGMENT_PEAK
from sandrepro.figures.histories import draw_study


def draw(size_ds, outputs: list[str | Path]) -> None:
    """Draw Fig. 5 from the ``size`` study dataset (its traction cases).

    Parameters
    ----------
    size_ds : xarray.Dataset
        Study dataset of the ``size`` study (:func:`sandrepro.analysis.datasets.study_dataset`).
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    """
    draw_study(size_ds, "traction", outputs, "Particle size, traction",
               reference=PAPER_PER_FRAGMENT_PEAK["traction"])
