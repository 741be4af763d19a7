"""Fig. 1: the model drawn from the actual geometry.

Wheel circle (radius R about its centre above the initial contact point x = 0), the rail
rectangle (optionally its mesh), the particle(s) at their start, the load, the travel and
(traction) the rotation; an inset zooms onto the particle mesh and the rail top under the
wheel. Every dimension comes from the config and the meshes. Lengths in mm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.patches import Circle, Rectangle

from sandrepro.figures import paper_style, save

#: Half-width (mm) of the inset around the particle(s), beyond their own extent.
INSET_MARGIN_MM = 1.5


def _triangles_in(nodes: np.ndarray, tri: np.ndarray, box: tuple[float, float, float, float]):
    x0, x1, y0, y1 = box
    c = nodes[tri].mean(axis=1)
    keep = (c[:, 0] > x0 - 1) & (c[:, 0] < x1 + 1) & (c[:, 1] > y0 - 1) & (c[:, 1] < y1 + 1)
    return nodes[tri[keep]]


def draw_wheel(ax, wheel: dict) -> None:
    """The wheel at its start and its end of travel, the load, the radius and the rotation."""
    R = float(wheel["radius"])
    load_kn = float(wheel["load"]) / 1000.0
    travel = float(wheel["travel"])
    rot = float(wheel["slip_rotation"])
    ax.add_patch(Circle((0.0, R), R, fill=False, ec="k", lw=1.0))
    ax.add_patch(Circle((travel, R), R, fill=False, ec="0.5", lw=0.6, ls="--"))
    ax.plot([0, travel], [R, R], "k+", ms=6)
    ax.annotate("", xy=(travel, R), xytext=(0, R),
                arrowprops={"arrowstyle": "->", "lw": 0.9})
    ax.text(travel / 2, R - 0.04 * R, f"travel {travel:g} mm", ha="left", va="top",
            fontsize=8)
    ax.annotate("", xy=(0, R), xytext=(0, R + 0.35 * R),
                arrowprops={"arrowstyle": "->", "lw": 1.2, "color": "C1"})
    ax.text(0.02 * R, R + 0.3 * R, f"{load_kn:g} kN", color="C1", fontsize=8)
    ang = np.deg2rad(-140.0)
    ax.plot([0, R * np.cos(ang)], [R, R + R * np.sin(ang)], "k-", lw=0.6)
    ax.text(0.5 * R * np.cos(ang) + 0.04 * R, R + 0.5 * R * np.sin(ang), f"R = {R:g} mm",
            fontsize=8, va="top")
    if rot:
        ax.text(-1.04 * R, 0.02 * R, f"traction: rotation {rot:g} rad\n"
                "braking: no rotation", fontsize=7, va="bottom")


def draw_rail(ax, rail: dict, rail_mesh, R: float) -> None:
    """The rail rectangle, its mesh (when given) and its label; ``R`` the wheel radius (mm)."""
    x_min, x_max, depth = float(rail["x_min"]), float(rail["x_max"]), float(rail["depth"])
    ax.add_patch(Rectangle((x_min, -depth), x_max - x_min, depth, fc="#c9ccd1", ec="k",
                           lw=0.8, zorder=1))
    if rail_mesh is not None:
        rn = np.asarray(rail_mesh.nodes, dtype=float)
        rt = np.asarray(rail_mesh.triangles, dtype=np.int64)
        ax.add_collection(PolyCollection(rn[rt], facecolors="none", edgecolors="0.35",
                                         linewidths=0.05, zorder=2))
    ax.text(x_max + 0.04 * R, -depth / 2, f"rail {x_max - x_min:g} x {depth:g} mm,\n"
            "encastre bottom", ha="left", va="center", fontsize=7)


def draw_overview(ax, config: dict, particle_mesh, rail_mesh) -> None:
    """Panel (a): wheel, rail and the particle(s) marked at their start."""
    wheel, rail = config["wheel"], config["rail"]
    R = float(wheel["radius"])
    travel = float(wheel["travel"])
    x_max, depth = float(rail["x_max"]), float(rail["depth"])
    pn = np.asarray(particle_mesh.nodes, dtype=float)
    px0, px1 = float(pn[:, 0].min()), float(pn[:, 0].max())
    py1 = float(pn[:, 1].max())
    start = 0.5 * (px0 + px1)
    n_part = int(getattr(particle_mesh, "n_particles", 1))
    draw_wheel(ax, wheel)
    draw_rail(ax, rail, rail_mesh, R)
    ax.plot([start], [py1 / 2], "o", color="C3", ms=4, zorder=4)
    where = f"x = {px0:.3g} to {px1:.3g} mm"
    ax.annotate(f"particle{'s' * (n_part > 1)}\n{where}", xy=(start, py1 / 2),
                xytext=(start + 0.25 * R, 0.25 * R), fontsize=8, color="C3",
                arrowprops={"arrowstyle": "->", "lw": 0.6, "color": "C3"})
    ax.set_xlim(-R * 1.08, max(R + travel, x_max) * 1.04)
    ax.set_ylim(-depth - 0.12 * R, 2.08 * R)
    ax.set_aspect("equal")
    ax.grid(False)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("(a) rigid wheel, deformable rail, particle", loc="left")


def draw_zoom(ins, R: float, particle_mesh, rail_mesh) -> tuple[float, float, float, float]:
    """Panel (b): the particle mesh and the rail top under the wheel; returns the box (mm)."""
    pn = np.asarray(particle_mesh.nodes, dtype=float)
    pt = np.asarray(particle_mesh.triangles, dtype=np.int64)
    px0, px1 = float(pn[:, 0].min()), float(pn[:, 0].max())
    py1 = float(pn[:, 1].max())
    start = 0.5 * (px0 + px1)
    half = max(px1 - px0, py1) / 2 + INSET_MARGIN_MM
    gap = R - np.sqrt(max(R**2 - start**2, 0.0))
    box = (start - half, start + half, -0.5 * half, max(py1, gap) + 0.3 * half)
    if rail_mesh is not None:
        rn = np.asarray(rail_mesh.nodes, dtype=float)
        rt = np.asarray(rail_mesh.triangles, dtype=np.int64)
        ins.add_collection(PolyCollection(_triangles_in(rn, rt, box), facecolors="#c9ccd1",
                                          edgecolors="0.45", linewidths=0.2))
    else:
        ins.axhspan(box[2] - 1, 0.0, color="#c9ccd1", lw=0)
    ins.add_collection(PolyCollection(pn[pt], facecolors="#e8d9b0", edgecolors="k",
                                      linewidths=0.2))
    xs = np.linspace(box[0], box[1], 200)
    ins.plot(xs, R - np.sqrt(R**2 - xs**2), color="k", lw=0.9)
    ins.text(box[0] + 0.05 * (box[1] - box[0]), R - np.sqrt(R**2 - box[0] ** 2),
             "wheel", va="bottom", fontsize=7)
    ins.set_xlim(box[0], box[1])
    ins.set_ylim(box[2], box[3])
    ins.set_aspect("equal")
    ins.grid(False)
    ins.set_xlabel("x (mm)")
    ins.set_ylabel("y (mm)")
    ins.set_title(f"(b) zoom: {pt.shape[0]} CPE3 triangles; the wheel is {gap:.2f} mm\n"
                  f"above the rail at x = {start:.3g} mm", loc="left")
    return box


def draw(config: dict, particle_mesh, outputs: list[str | Path], rail_mesh=None) -> None:
    """Draw Fig. 1.

    Parameters
    ----------
    config : dict
        Validated config (``wheel``, ``rail``, ``particles`` blocks are used).
    particle_mesh : CohesiveMesh-like
        ``.nodes`` (n, 2) mm and ``.triangles`` (m, 3) of the particle(s) at their start
        (:func:`sandrepro.geometry.case_layout.case_particle_mesh`).
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    rail_mesh : RailMesh-like, optional
        ``.nodes``, ``.triangles`` of the rail (:func:`sandrepro.geometry.case_layout.rail_mesh`).
    """
    with paper_style() as plt:
        fig, (ax, ins) = plt.subplots(1, 2, figsize=(7.4, 3.7), layout="constrained",
                                      width_ratios=[1.0, 1.0])
        draw_overview(ax, config, particle_mesh, rail_mesh)
        box = draw_zoom(ins, float(config["wheel"]["radius"]), particle_mesh, rail_mesh)
        ax.indicate_inset([box[0], box[2], box[1] - box[0], box[3] - box[2]], inset_ax=ins,
                          edgecolor="0.3")
        fig.suptitle("Model (plane strain, 1 mm thick), drawn from the configured geometry")
        save(fig, outputs)
        plt.close(fig)
