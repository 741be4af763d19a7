"""From run files to the paper's conclusions: the study datasets (every run of a study on one
wheel-displacement grid, :mod:`~sandrepro.analysis.datasets`), the nine claims and the paper's
values they are checked against (:mod:`~sandrepro.analysis.claims`), and the reproduction report
(:mod:`~sandrepro.analysis.report`). It reads run files and writes datasets, claims and the
report; it never reaches back into the solver."""
