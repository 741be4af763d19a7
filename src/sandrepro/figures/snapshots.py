"""Shared drawing of fracture snapshots (Figs. 4, 10, 12) from per-case run files.

A snapshot is drawn as the particle triangles at their current positions, coloured by
fragment, the wheel arc (radius R around the snapshot's wheel centre) and the rail top
(y = 0, undeformed). Lengths in mm.
"""

from __future__ import annotations

import re

import numpy as np

from sandrepro.analysis.datasets import has_snapshots, snapshot_fragments
from sandrepro.figures import paper_style, save

RAIL_COLOUR = "#b9bec6"
WHEEL_COLOUR = "0.25"
WHEEL_FILL = "#eef1f5"
INTACT_COLOUR = "#e8d9b0"
#: The contact point is included in the view when it is this close (mm) to the fragments.
CONTACT_VIEW_MARGIN_MM = 3.0


def deleted_share(case, index: int) -> float:
    """Share (-) of cohesive elements deleted at snapshot ``index``."""
    if "cohesive_deleted" not in case.variables:
        return float("nan")
    d = np.asarray(case["cohesive_deleted"].isel(snapshot=index).values, dtype=float)
    return float(d.mean()) if d.size else float("nan")


def choose_snapshots(case, n: int = 3) -> list[int]:
    """Indices of ``n`` = 3 telling snapshots: first contact, fracture stage, the end.

    First contact is the first snapshot with a deleted cohesive element; the fracture stage
    the first at which half of the final deleted share is reached after it; the end the last
    snapshot. Falls back to evenly spaced snapshots when nothing breaks.
    """
    m = case.sizes.get("snapshot", 0)
    if m == 0:
        return []
    shares = np.array([deleted_share(case, k) for k in range(m)])
    broken = np.flatnonzero(np.nan_to_num(shares) > 0)
    if n != 3 or broken.size == 0:
        return sorted({int(round(v)) for v in np.linspace(0, m - 1, min(n, m))})
    first = int(broken[0])
    half = np.flatnonzero(np.nan_to_num(shares) >= 0.5 * shares[-1])
    mid = int(half[half > first][0]) if (half > first).any() else min(first + 1, m - 1)
    picks = [first, mid, m - 1]
    out = []
    for p in picks:
        if p not in out:
            out.append(p)
    return out


def _view(nodes: np.ndarray, wheel_x: float, aspect: float) -> tuple[float, float, float, float]:
    """View box (x0, x1, y0, y1) mm around the fragments, of height/width ``aspect``."""
    xmin, xmax = float(nodes[:, 0].min()), float(nodes[:, 0].max())
    ymax = float(nodes[:, 1].max())
    if xmin - CONTACT_VIEW_MARGIN_MM < wheel_x < xmax + CONTACT_VIEW_MARGIN_MM:
        xmin, xmax = min(xmin, wheel_x), max(xmax, wheel_x)
    pad = 0.06 * max(xmax - xmin, ymax, 0.5) + 0.1
    x0, x1 = xmin - pad, xmax + pad
    y0, y1 = -0.3 * max(ymax, 0.3), ymax + pad
    # grow the short side so that the box has the panel's shape (equal scales, no blank)
    if (y1 - y0) < aspect * (x1 - x0):
        extra = aspect * (x1 - x0) - (y1 - y0)
        y0, y1 = y0 - 0.35 * extra, y1 + 0.65 * extra
    else:
        extra = (y1 - y0) / aspect - (x1 - x0)
        x0, x1 = x0 - 0.5 * extra, x1 + 0.5 * extra
    return x0, x1, y0, y1


def draw_snapshot(ax, case, index: int, wheel_radius: float, title: str = "",
                  aspect: float = 0.4) -> dict:
    """Draw snapshot ``index`` of the run file ``case`` on ``ax``.

    Parameters
    ----------
    ax : matplotlib Axes
    case : xarray.Dataset
        A per-case run file with the snapshot variables.
    index : int
        Snapshot index.
    wheel_radius : float
        Wheel radius R (mm), to draw the wheel arc.
    title : str
        Panel title; the wheel displacement and fragment count are appended.
    aspect : float
        Height over width of the view (-), to match the panel's shape.

    Returns
    -------
    dict
        ``n_fragments`` and ``wheel_displacement`` (mm) of the snapshot.
    """
    from matplotlib.collections import PolyCollection

    tri = np.asarray(case["triangles"].values, dtype=np.int64)
    nodes = np.asarray(case["particle_x"].isel(snapshot=index).values, dtype=float)
    frag = np.asarray(case["fragment_id"].isel(snapshot=index).values)
    info = snapshot_fragments(case, index)
    centre = info["wheel_centre"]
    ids, inverse = np.unique(frag, return_inverse=True)
    cmap = _fragment_colours()
    if ids.size == 1:
        colours = [INTACT_COLOUR] * tri.shape[0]
    else:
        colours = [cmap[k % len(cmap)] for k in inverse]
    x0, x1, y0, y1 = _view(nodes, float(centre[0]), aspect)
    ax.axhspan(y0 - 1.0, 0.0, color=RAIL_COLOUR, zorder=0, lw=0)
    ax.axhline(0.0, color="0.35", lw=0.6, zorder=1)
    ax.add_collection(PolyCollection(nodes[tri], facecolors=colours, edgecolors="0.2",
                                     linewidths=0.15, zorder=3))
    # wheel arc: the lower part of the circle of radius R about the centre, inside the view
    span = np.clip(np.array([x0, x1]) - centre[0], -wheel_radius, wheel_radius)
    phi = np.linspace(*np.arcsin(span / wheel_radius), 400)
    wx = centre[0] + wheel_radius * np.sin(phi)
    wy = centre[1] - wheel_radius * np.cos(phi)
    ax.fill_between(wx, wy, y1 + 1.0, color=WHEEL_FILL, zorder=2, lw=0)
    ax.plot(wx, wy, color=WHEEL_COLOUR, lw=0.9, zorder=4)
    if x0 <= centre[0] <= x1:
        ax.plot([centre[0]], [0.0], marker="v", color="k", ms=4, zorder=5)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.grid(False)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    n_frag = int(ids.size)
    text = f"x = {info['wheel_displacement']:.1f} mm, {n_frag} fragment{'s' * (n_frag != 1)}"
    sep = " " if re.fullmatch(r"\(\w\)", title) else ": "
    ax.set_title(f"{title}{sep}{text}" if title else text, loc="left")
    return {"n_fragments": n_frag, "wheel_displacement": info["wheel_displacement"]}


def _fragment_colours() -> list:
    import matplotlib

    tab = matplotlib.colormaps["tab20"]
    return [tab(i) for i in range(20)]


def no_snapshot_panel(ax, title: str) -> None:
    """An empty panel saying the snapshots are missing."""
    ax.text(0.5, 0.5, "no snapshots in the run file", transform=ax.transAxes, ha="center",
            va="center", color="0.4")
    ax.set_title(title, loc="left")
    ax.set_xticks([])
    ax.set_yticks([])


def snapshot_panels(axes, case, titles: list[str], wheel_radius: float,
                    aspect: float = 0.4) -> None:
    """Fill ``axes`` with the telling snapshots of ``case`` (:func:`choose_snapshots`)."""
    if case is None or not has_snapshots(case):
        for ax, t in zip(axes, titles):
            no_snapshot_panel(ax, t)
        return
    picks = choose_snapshots(case, len(axes))
    for k, (ax, t) in enumerate(zip(axes, titles)):
        if k < len(picks):
            draw_snapshot(ax, case, picks[k], wheel_radius, t, aspect)
        else:
            no_snapshot_panel(ax, t)


def draw_snapshot_columns(columns: list[tuple[object, list[str]]], outputs, wheel_radius: float,
                          figsize: tuple[float, float], aspect: float, title: str) -> None:
    """A figure of three snapshot rows, one column per ``(case, three panel titles)``.

    ``case`` is a run file (or None: empty panels); ``wheel_radius`` R (mm); ``figsize``
    (inch); ``aspect`` the height over width of each view (-).
    """
    with paper_style() as plt:
        fig, axes = plt.subplots(3, len(columns), figsize=figsize, layout="constrained")
        axes = np.asarray(axes).reshape(3, len(columns))
        for j, (case, titles) in enumerate(columns):
            snapshot_panels(list(axes[:, j]), case, titles, wheel_radius, aspect)
        fig.suptitle(title)
        save(fig, outputs)
        plt.close(fig)
