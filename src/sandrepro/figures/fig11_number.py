"""Fig. 11: particle number (Cases 1-3), (a) traction and (b) braking; (c), (d) normalised.

The paper's Fig. 11 has the two raw panels (a) traction and (b) braking; the normalised
row (c), (d) is added here for the per-fragment comparison of the other studies.
"""

from __future__ import annotations

from pathlib import Path

from sandrepro.analysis.datasets import NORMALISED_VARIABLE, select_operation
from sandrepro.figures import paper_style, save
from sandrepro.figures.histories import YLABEL, YLABEL_NORM, finish_panel, plot_histories


def draw(number_ds, outputs: list[str | Path]) -> None:
    """Draw Fig. 11 from the ``number`` study dataset.

    Parameters
    ----------
    number_ds : xarray.Dataset
        Study dataset of the ``number`` study (both operations).
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    """
    study = number_ds.attrs.get("study", "number")
    with paper_style() as plt:
        fig, axes = plt.subplots(2, 2, figsize=(7.2, 5.4), layout="constrained", sharex=True)
        for col, (op, tags) in enumerate((("traction", "ac"), ("braking", "bd"))):
            sub = select_operation(number_ds, op)
            n = plot_histories(axes[0, col], sub, "mu", study)
            finish_panel(axes[0, col], tags[0], op, YLABEL, n)
            plot_histories(axes[1, col], sub, NORMALISED_VARIABLE, study)
            finish_panel(axes[1, col], tags[1], f"{op}, normalised", YLABEL_NORM, n)
        for ax in axes[0]:
            ax.set_xlabel("")
        fig.suptitle("Particle number, traction and braking")
        save(fig, outputs)
        plt.close(fig)
