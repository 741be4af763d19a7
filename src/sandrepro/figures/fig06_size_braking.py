"""Fig. 6: particle size under braking, (a) adhesion enhancement, (b) normalised."""

from __future__ import annotations

from pathlib import Path

from sandrepro.analysis.claims import PAPER_PER_FRAGMENT_PEAK
from sandrepro.figures.histories import draw_study


def draw(size_ds, outputs: list[str | Path]) -> None:
    """Draw Fig. 6 from the ``size`` study dataset (its braking cases).

    Parameters
    ----------
    size_ds : xarray.Dataset
        Study dataset of the ``size`` study.
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    """
    draw_study(size_ds, "braking", outputs, "Particle size, braking",
               reference=PAPER_PER_FRAGMENT_PEAK["braking"])
