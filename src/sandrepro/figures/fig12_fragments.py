"""Fig. 12: where the fragments end up, (a) traction (left behind), (b) braking (pushed ahead).

The paper's Fig. 12 shows track photographs; here, for every run with snapshots, the
fragment centroids at the last snapshot are placed relative to the wheel contact point
(x - wheel-centre x, mm; positive = ahead of the wheel), one row per case, marker area
proportional to fragment area, with the share of fragments ahead.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sandrepro.analysis.datasets import fraction_ahead, has_snapshots, snapshot_fragments
from sandrepro.figures import paper_style, save


def draw(cases: list[tuple[str, object]], outputs: list[str | Path]) -> None:
    """Draw Fig. 12.

    Parameters
    ----------
    cases : list of (name, xarray.Dataset)
        Run files (any study); their ``operation`` attribute picks the panel. Files without
        snapshots are skipped.
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    """
    groups = {"traction": [], "braking": []}
    for name, case in cases:
        op = str(case.attrs.get("operation", ""))
        if op in groups and has_snapshots(case):
            groups[op].append((name, case))
    with paper_style() as plt:
        rows = max(1, max(len(v) for v in groups.values()))
        fig, axes = plt.subplots(1, 2, figsize=(7.2, 1.2 + 0.35 * rows), layout="constrained",
                                 sharex=True)
        for ax, (tag, op) in zip(axes, (("a", "traction"), ("b", "braking"))):
            items = groups[op]
            for row, (_name, case) in enumerate(items):
                f = snapshot_fragments(case, -1)
                rel = f["centroid"][:, 0] - f["wheel_centre"][0]
                size = 4 + 60 * np.sqrt(f["area"] / max(f["area"].max(), 1e-30))
                ax.scatter(rel, np.full(rel.size, row), s=size, alpha=0.6, lw=0)
                share = fraction_ahead(case, -1)["count"]
                ax.text(1.0, row, f" {100 * share:.0f} % ahead", transform=ax.get_yaxis_transform(),
                        va="center", ha="left", fontsize=7)
            ax.axvline(0.0, color="k", lw=0.8)
            ax.text(0.0, 1.0, " wheel", transform=ax.get_xaxis_transform(), ha="left",
                    va="top", fontsize=7)
            ax.set_yticks(range(len(items)))
            ax.set_yticklabels([n for n, _ in items], fontsize=6)
            ax.set_ylim(-0.7, max(len(items), 1) - 0.3)
            ax.set_xlabel("Fragment x - wheel contact x (mm), travel to +x")
            ax.set_title(f"({tag}) {op}: fragments at the end", loc="left")
            if not items:
                ax.text(0.5, 0.5, "no snapshots", transform=ax.transAxes, ha="center",
                        va="center", color="0.4")
        fig.suptitle("Fragments left behind (traction) or pushed ahead (braking)")
        save(fig, outputs)
        plt.close(fig)
