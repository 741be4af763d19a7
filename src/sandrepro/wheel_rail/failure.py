"""Failure checks of a wheel-rail run and their exceptions.

Checked: non-finite state, inverted triangles, runaway penetration, energy balance.
"""

from __future__ import annotations

import math

import numpy as np

from sandrepro.solver.state import State
from sandrepro.solver.wheel_contact import W_MAXPEN, W_S, W_X, W_Y, WS_NAMES
from sandrepro.wheel_rail.setup import WheelRailSetup


#: Defaults of the config's ``robustness`` block (the schema fills them; docs/robustness.md).
def robustness_options(config: dict) -> dict:
    """The validated config's ``robustness`` block (the schema fills its defaults)."""
    return dict(config["robustness"])


class RunFailure(RuntimeError):
    """A run stopped by a failure check; the message is one line.

    Attributes: ``step``, ``time`` (s), ``travel`` (mm), ``quantity``, ``value``,
    ``where`` (node or element), ``limit`` and ``limit_key`` (the config key), and
    ``files``, the diagnostic files written (a VTU snapshot and the history so far).
    """

    what = "run failed"

    def __init__(self, step: int, time: float, travel: float, quantity: str, value: float,
                 where: str, limit: float | None = None, limit_key: str | None = None):
        super().__init__()
        self.step, self.time, self.travel = int(step), float(time), float(travel)
        self.quantity, self.value, self.where = quantity, float(value), where
        self.limit, self.limit_key = limit, limit_key
        self.files: list[str] = []
        self.note = ""

    def __str__(self) -> str:
        text = (f"{self.what} at step {self.step} (t = {self.time:.6g} s, travel "
                f"{self.travel:.4f} mm): {self.quantity} = {self.value:.6g}")
        if self.limit is not None:
            text += f" > {self.limit:g} (robustness.{self.limit_key})"
        text += f" at {self.where}"
        if self.files:
            text += "; last state in " + ", ".join(self.files)
        return text + self.note


class NonFiniteState(RunFailure, FloatingPointError):
    """NaN or Inf in the positions, velocities, forces, wheel state or energies."""

    what = "non-finite state"


class InvertedElement(RunFailure):
    """A triangle whose signed area has reached zero or changed sign."""

    what = "inverted triangle"


class RunawayPenetration(RunFailure):
    """A contact penetration past ``robustness.penetration_limit`` (mm)."""

    what = "runaway contact penetration"


class EnergyBalanceFailure(RunFailure):
    """A relative energy balance error past ``robustness.energy_error_limit``."""

    what = "energy balance error past its limit"


class RunInterrupted(Exception):
    """The run stopped on request (SIGTERM, Ctrl-C) at a history row.

    ``step`` is the last step done; ``checkpoint`` the checkpoint written there (or None).
    """

    def __init__(self, step: int, checkpoint: str | None):
        self.step, self.checkpoint = step, checkpoint
        where = f"checkpoint {checkpoint}; rerun the same command to resume" if checkpoint \
            else "no checkpoint (checkpointing is off)"
        super().__init__(f"interrupted at step {step}: {where}")


def node_label(setup: WheelRailSetup, i: int) -> str:
    """``node i (particle node k)`` or ``node i (rail node)``: i is the VTU point index."""
    nr = setup.n_rail_nodes
    return f"node {i} (particle node {i - nr})" if i >= nr else f"node {i} (rail node)"


def triangle_label(setup: WheelRailSetup, t: int) -> str:
    """``triangle t (particle triangle k)`` or ``(rail)``: t is the VTU cell index."""
    mr = setup.n_rail_triangles
    return f"triangle {t} (particle triangle {t - mr})" if t >= mr else f"triangle {t} (rail)"


def signed_areas(x: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Signed area (mm^2) of each triangle at positions ``x`` (mm); > 0 counter-clockwise."""
    p = x[triangles]
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def deepest_contact(setup: WheelRailSetup, st: State, ws: np.ndarray) -> tuple[int, float, str]:
    """The node in contact deepest now: ``(node, penetration mm, kind)``; node -1 if none.

    Wheel contact: ``R - |x - c|`` of the wheel's candidate nodes; node-to-segment
    contact: the last penetration the contact kernel kept per node (``cd.last_pen``).
    """
    cd = setup.cd
    best = (-1, 0.0, "none")
    wn = cd.wheel_nodes
    if wn.size:
        x = st.x[wn]
        pen = setup.wp.radius - np.hypot(x[:, 0] - ws[W_X], x[:, 1] - ws[W_Y])
        pen = np.where(np.isfinite(pen), pen, -np.inf)
        k = int(np.argmax(pen))
        if pen[k] > best[1]:
            best = (int(wn[k]), float(pen[k]), "wheel")
    seg = cd.last_pen.reshape(-1, cd.k_scale.shape[0]).max(axis=0)  # over the master slots
    seg = np.where(np.isfinite(seg), seg, -np.inf)
    k = int(np.argmax(seg))
    if seg[k] > best[1]:
        best = (k, float(seg[k]), "node-to-segment")
    return best


def check_state(setup: WheelRailSetup, st: State, ws: np.ndarray, e: dict, limits: dict,
                orientation: np.ndarray) -> RunFailure | None:
    """The first failure the state shows, or None.

    Checked in this order: non-finite positions, velocities, forces (per node), wheel
    state and energies; a triangle whose signed area, times its initial orientation
    (``orientation``, +1 or -1 per model triangle), is <= 0; the largest penetration
    so far against ``limits["penetration_limit"]`` (mm); the energy balance error of
    ``e`` (:func:`energies`) against ``limits["energy_error_limit"]``.
    """
    step, t, s = st.step, st.time, float(ws[W_S])
    for name, arr in (("position", st.x), ("velocity", st.v), ("force", st.f)):
        bad = ~np.isfinite(arr)
        if bad.any():
            i, c = (int(a[0]) for a in np.nonzero(bad))
            return NonFiniteState(step, t, s, f"{name} {'xy'[c]}", float(arr[i, c]),
                                  node_label(setup, i))
    bad = ~np.isfinite(ws)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        name = WS_NAMES[k] if k < len(WS_NAMES) else f"state[{k}]"
        return NonFiniteState(step, t, s, f"wheel {name}", float(ws[k]), "the wheel")
    for key, val in e.items():
        energy = key.startswith(("E_", "W_")) or key == "energy_balance_error"
        if energy and not math.isfinite(val):
            return NonFiniteState(step, t, s, key, val, "the energy sums")
    area = signed_areas(st.x, setup.solver.model.triangles) * orientation
    if (area <= 0.0).any():
        k = int(np.argmin(area))
        n_bad = int((area <= 0.0).sum())
        where = triangle_label(setup, k) + (f", {n_bad} inverted in all" if n_bad > 1 else "")
        return InvertedElement(step, t, s, "signed area (mm^2)", float(area[k]), where)
    pen_limit = float(limits["penetration_limit"])
    if ws[W_MAXPEN] > pen_limit:
        i, depth, kind = deepest_contact(setup, st, ws)
        where = (f"the deepest contact now: {node_label(setup, i)}, {depth:.4g} mm ({kind})"
                 if i >= 0 else "no contact now")
        return RunawayPenetration(step, t, s, "max_penetration (mm)", float(ws[W_MAXPEN]),
                                  where, pen_limit, "penetration_limit")
    e_limit = float(limits["energy_error_limit"])
    if e.get("energy_balance_error", 0.0) > e_limit:
        speed = np.hypot(st.v[:, 0], st.v[:, 1])
        i = int(np.argmax(speed))
        where = f"the fastest {node_label(setup, i)}, |v| = {speed[i]:.3g} mm/s"
        return EnergyBalanceFailure(step, t, s, "energy_balance_error",
                                    float(e["energy_balance_error"]), where, e_limit,
                                    "energy_error_limit")
    return None
