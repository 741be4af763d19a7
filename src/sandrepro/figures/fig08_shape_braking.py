"""Fig. 8: particle shape (aspect ratio) under braking, (a) mu, (b) normalised."""

from __future__ import annotations

from sandrepro.figures.histories import study_figure

#: ``draw(ds, outputs)``: Fig. 8 from the ``shape`` study dataset (its braking cases).
draw = study_figure(8, "shape", "braking", "Particle shape (aspect ratio), braking")
