"""Fig. 7: particle shape (aspect ratio) under traction, (a) mu, (b) normalised."""

from __future__ import annotations

from pathlib import Path

from sandrepro.figures.histories import draw_study


def draw(shape_ds, outputs: list[str | Path]) -> None:
    """Draw Fig. 7 from the ``shape`` study dataset (its traction cases).

    Parameters
    ----------
    shape_ds : xarray.Dataset
        Study dataset of the ``shape`` study.
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    """
    draw_study(shape_ds, "traction", outputs, "Particle shape (aspect ratio), traction")
