"""Shared drawing of adhesion-enhancement histories (Figs. 5-8 and 11).

Paper layout: wheel displacement (mm) on x; panel (a) the adhesion enhancement mu, panel (b)
the normalised enhancement (mu over the case's final fragment count, the paper's
normalisation). The curves come from a study dataset (:mod:`sandrepro.analysis.datasets`).
"""

from __future__ import annotations

import numpy as np

from sandrepro.analysis.claims import aspect_of, count_of, size_of
from sandrepro.analysis.datasets import NORMALISED_VARIABLE, select_operation
from sandrepro.figures import paper_style, save

YLABEL = "Adhesion enhancement (-)"
YLABEL_NORM = "Normalised adhesion enhancement (-)"
XLABEL = "Wheel displacement (mm)"


def display_label(study: str, label: str) -> str:
    """Legend text: ``0.71 mm``, ``3:1``, ``Case 2``."""
    label = str(label)
    if study == "size" and label.endswith("mm"):
        return f"{label[:-2]} mm"
    if study == "shape" and "to" in label:
        return label.replace("to", ":")
    if study == "number" and label.startswith("case"):
        return f"Case {label[4:]}"
    return label


def legend_label(ds, i: int, study: str) -> str:
    """Legend text of case ``i``; a number case adds its make-up, e.g. ``Case 2 (4 x 1 mm)``."""
    text = display_label(study, ds["label"].values[i])
    if study == "number" and {"particle_count", "major_mm"} <= set(ds.coords):
        count, major = float(ds["particle_count"].values[i]), float(ds["major_mm"].values[i])
        if np.isfinite(count) and np.isfinite(major):
            text += f" ({count:.0f} x {major:g} mm)"
    return text


def order_cases(ds):
    """Cases sorted by size, aspect ratio or particle count (config order if unknown)."""
    study = ds.attrs.get("study", "")
    key = {"size": size_of, "shape": aspect_of, "number": count_of}.get(study)
    if key is None or ds.sizes["case"] == 0:
        return ds
    k = key(ds)
    if not np.isfinite(k).all():
        return ds
    return ds.isel(case=np.argsort(k, kind="stable"))


def plot_histories(ax, ds, variable: str, study: str) -> int:
    """Plot ``variable`` of every case of ``ds`` on ``ax``; returns the number of curves."""
    x = ds["wheel_displacement"].values
    ds = order_cases(ds)
    for i in range(ds.sizes["case"]):
        y = ds[variable].values[i]
        ax.plot(x, y, label=legend_label(ds, i, study))
    if ds.sizes["case"] == 0:
        ax.text(0.5, 0.5, "no cases run", transform=ax.transAxes, ha="center", va="center",
                color="0.4")
    ax.set_xlabel(XLABEL)
    ax.set_xlim(float(x[0]), float(x[-1]))
    return int(ds.sizes["case"])


def finish_panel(ax, tag: str, title: str, ylabel: str, n: int) -> None:
    ax.set_title(f"({tag}) {title}", loc="left")
    ax.set_ylabel(ylabel)
    if n:
        ax.legend(loc="upper left")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))


def draw_study(ds, operation: str, outputs, title: str, reference: float | None = None,
               reference_label: str = "paper peak") -> None:
    """Two panels, (a) mu and (b) normalised mu, for the cases of one operation.

    Parameters
    ----------
    ds : xarray.Dataset
        Study dataset (both operations; the ``operation`` cases are drawn).
    operation : str
        ``traction`` or ``braking``.
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    title : str
        Figure title.
    reference : float, optional
        A paper value (-) drawn as a dashed line on panel (b), e.g. its per-fragment peak.
    """
    study = ds.attrs.get("study", "")
    sub = select_operation(ds, operation)
    with paper_style() as plt:
        fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(7.2, 2.9), layout="constrained")
        n = plot_histories(ax_a, sub, "mu", study)
        finish_panel(ax_a, "a", "adhesion enhancement", YLABEL, n)
        plot_histories(ax_b, sub, NORMALISED_VARIABLE, study)
        if reference is not None:
            ax_b.axhline(reference, color="k", ls="--", lw=0.8, label=f"{reference_label} "
                                                                       f"{reference:g}")
        finish_panel(ax_b, "b", "normalised (per fragment)", YLABEL_NORM, n)
        fig.suptitle(title)
        save(fig, outputs)
        plt.close(fig)


def study_figure(number: int, study: str, operation: str, title: str,
                 reference: float | None = None):
    """The ``draw(ds, outputs)`` of paper figure ``number``: :func:`draw_study` of the
    ``operation`` cases of the ``study`` dataset, titled ``title``, with the paper value
    ``reference`` (-) dashed on panel (b) when given."""

    def draw(ds, outputs) -> None:
        draw_study(ds, operation, outputs, title, reference=reference)

    draw.__doc__ = (
        f"Draw Fig. {number} from the ``{study}`` study dataset (its {operation} cases).\n\n"
        "Parameters\n----------\nds : xarray.Dataset\n    Study dataset "
        f"(:func:`sandrepro.analysis.datasets.study_dataset`) of the ``{study}`` study.\n"
        "outputs : list of path\n    Files to write (``.png``, ``.pdf``).\n"
    )
    return draw
