"""Fig. 8: particle shape (aspect ratio) under braking, (a) mu, (b) normalised."""

from __future__ import annotations

from pathlib import Path

from sandrepro.figures.histories import draw_study


def draw(shape_ds, outputs: list[str | Path]) -> None:
    """Draw Fig. 8 from the ``shape`` study dataset (its braking cases).

    Parameters
    ----------
    shape_ds : xarray.Dataset
        Study dataset of the ``shape`` study.
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    """
    draw_study(shape_ds, "braking", outputs, "Particle shape (aspect ratio), braking")
