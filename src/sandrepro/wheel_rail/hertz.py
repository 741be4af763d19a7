"""Hertz line contact of the wheel on the rail: the analytical solution, a fit of the computed one.

Units: mm, N, MPa.
"""

from __future__ import annotations

import math

import numpy as np

from sandrepro.solver.state import State
from sandrepro.solver.wheel_contact import W_X, W_Y
from sandrepro.wheel_rail.setup import WheelRailSetup


def hertz_line_contact(load: float, radius: float, E: float, nu: float) -> tuple[float, float]:
    """Half-width a (mm) and peak pressure p0 (MPa) of a rigid cylinder on a half-space.

    ``E* = E / (1 - nu^2)``, ``a = sqrt(4 P R / (pi E*))``, ``p0 = 2 P / (pi a)`` for a
    load ``P`` per unit length (N/mm).
    """
    e_star = E / (1.0 - nu * nu)
    a = math.sqrt(4.0 * load * radius / (math.pi * e_star))
    return a, 2.0 * load / (math.pi * a)


def contact_pressure(setup: WheelRailSetup, st: State, ws: np.ndarray):
    """Rail-top contact pressure (MPa) under the wheel: node x (mm), pressure (MPa)."""
    x = st.x[setup.rail_top_nodes]
    c = np.array([ws[W_X], ws[W_Y]])
    gap = np.hypot(x[:, 0] - c[0], x[:, 1] - c[1]) - setup.wp.radius
    k = setup.cd.k_node[setup.rail_top_nodes]
    force = np.where(gap < 0, -gap * k, 0.0)
    trib = setup.cd.l_trib[setup.rail_top_nodes]
    return x[:, 0], np.where(trib > 0, force / np.maximum(trib, 1e-300), 0.0)


def fit_hertz_profile(xs: np.ndarray, p: np.ndarray, centre: float) -> tuple[float, float]:
    """Least-squares fit of ``p0 sqrt(1 - ((x - c)/a)^2)`` to nodal pressures: (a, p0).

    The half-width is searched on a fine grid; for each trial ``a`` the best ``p0``
    is linear. Only nodes within 1.5x the outermost loaded node take part.
    """
    loaded = p > 0
    if loaded.sum() < 3:
        return float("nan"), float("nan")
    r = np.abs(xs - centre)
    reach = r[loaded].max()
    use = r <= 1.5 * reach + 1e-12
    best = (np.inf, np.nan, np.nan)
    for a in np.linspace(0.5 * reach, 1.5 * reach, 2001):
        shape = np.sqrt(np.clip(1.0 - (r[use] / a) ** 2, 0.0, None))
        denom = float(shape @ shape)
        if denom <= 0:
            continue
        p0 = float(shape @ p[use]) / denom
        res = float(np.sum((p[use] - p0 * shape) ** 2))
        if res < best[0]:
            best = (res, a, p0)
    return float(best[1]), float(best[2])
