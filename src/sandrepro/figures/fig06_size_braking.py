"""Fig. 6: particle size under braking, (a) adhesion enhancement, (b) normalised."""

from __future__ import annotations

from sandrepro.analysis.claims import PAPER_PER_FRAGMENT_PEAK
from sandrepro.figures.histories import study_figure

#: ``draw(ds, outputs)``: Fig. 6 from the ``size`` study dataset (its braking cases).
draw = study_figure(6, "size", "braking", "Particle size, braking",
                    reference=PAPER_PER_FRAGMENT_PEAK["braking"])
