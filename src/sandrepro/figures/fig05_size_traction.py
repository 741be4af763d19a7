"""Fig. 5: particle size under traction, (a) adhesion enhancement, (b) normalised."""

from __future__ import annotations

from sandrepro.analysis.claims import PAPER_PER_FRAGMENT_PEAK
from sandrepro.figures.histories import study_figure

#: ``draw(ds, outputs)``: Fig. 5 from the ``size`` study dataset (its traction cases).
draw = study_figure(5, "size", "traction", "Particle size, traction",
                    reference=PAPER_PER_FRAGMENT_PEAK["traction"])
