"""Fig. 3: the particle meshes (CPE3 triangles) with their element counts."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sandrepro.figures import paper_style, save


def draw(meshes: list[tuple[str, object, int | None]], outputs: list[str | Path]) -> None:
    """Draw each particle mesh in its own panel, titled with its CPE3 count.

    Parameters
    ----------
    meshes : (label, CohesiveMesh, paper count or None) per panel.
    outputs : paths to write (``.png``, ``.pdf``).
    """
    from matplotlib.collections import PolyCollection

    with paper_style() as plt:
        n = len(meshes)
        ncol = min(4, n)
        nrow = int(np.ceil(n / ncol))
        fig, axes = plt.subplots(
            nrow, ncol, figsize=(2.0 * ncol, 2.4 * nrow), squeeze=False, layout="constrained"
        )
        extent = max(float(np.ptp(m.nodes[:, 0])) for _, m, _ in meshes) / 2 * 1.08
        for ax, (label, mesh, paper) in zip(axes.flat, meshes):
            centre = mesh.nodes.mean(axis=0)
            polys = mesh.nodes[mesh.triangles] - centre
            ax.add_collection(
                PolyCollection(polys, facecolors="#e8d9b0", edgecolors="k", linewidths=0.25)
            )
            ax.set_xlim(-extent, extent)
            ax.set_ylim(-extent, extent)
            ax.set_aspect("equal")
            ax.grid(False)
            ax.set_xticks([])
            ax.set_yticks([])
            ref = f" (paper {paper})" if paper else ""
            ax.set_title(f"{label}\n{mesh.n_triangles} CPE3{ref}")
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        fig.suptitle(f"Particle meshes, {_size_label(meshes)}; scale bar 0.5 mm")
        ax0 = axes.flat[0]
        ax0.plot([-extent * 0.9, -extent * 0.9 + 0.5], [-extent * 0.9] * 2, "k-", lw=2)
        save(fig, outputs)
        plt.close(fig)


def _size_label(meshes) -> str:
    _, m, _ = meshes[0]
    p = m.nodes[m.triangles]
    h = np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2).mean()
    return f"mean edge {h:.3f} mm"
