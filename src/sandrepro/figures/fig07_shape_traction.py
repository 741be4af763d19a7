"""Fig. 7: particle shape (aspect ratio) under traction, (a) mu, (b) normalised."""

from __future__ import annotations

from sandrepro.figures.histories import study_figure

#: ``draw(ds, outputs)``: Fig. 7 from the ``shape`` study dataset (its traction cases).
draw = study_figure(7, "shape", "traction", "Particle shape (aspect ratio), traction")
