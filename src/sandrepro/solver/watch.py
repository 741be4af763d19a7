"""The failure watch: what the compiled step loop notes at every step between history rows.

The failure checks of a wheel-rail run (:func:`sandrepro.wheel_rail.failure.check_state`)
run in Python at the history rows. Between two rows (735 steps on a paper case) the
compiled loop keeps, in one small array, what those checks would see at every step:

* the largest relative energy balance error of the step's accumulators, with the formula
  of :func:`sandrepro.wheel_rail.observables.energies` (kinetic energy of the nodes with
  their mid-step velocities and of the wheel, strain, cohesive, contact, fracture, viscous,
  friction and damping energies against the external work) and the step where it was;
* the first step whose energy sums are not finite (a NaN or Inf velocity, force work or
  energy anywhere in the model makes them so);
* the first step with a triangle whose signed area (mm^2, from the bulk kernel's last force
  evaluation, ``visc_state[:, 1]``) times its initial orientation is not > 0 (inverted,
  degenerate or not finite), and that triangle (solver order).

The watch only reads the state: the results stay bit for bit those of a run without it.
The run loop resets it before a chunk and, when it shows a failure the row did not,
replays the chunk step by step to the first failing step (``sandrepro.wheel_rail.run_loop``).

Layout of ``Watch.values`` (float64): :data:`MAX_ERROR` (1), :data:`MAX_ERROR_STEP`,
:data:`NONFINITE_STEP`, :data:`BAD_AREA_STEP`, :data:`BAD_TRIANGLE` (-1 when none) and
:data:`ERROR_LIMIT` (1, ``robustness.energy_error_limit``; a step above it is noted in
:data:`OVER_LIMIT_STEP`, the first one).
"""

from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np

from sandrepro.solver.state import ACC_E_COH, ACC_E_STRAIN, ACC_E_VISC, ACC_STEP
from sandrepro.solver.wheel_contact import (
    W_DAMP,
    W_E_PEN,
    W_E_STICK,
    W_FRICTION,
    W_VY,
    W_WORK,
)

MAX_ERROR, MAX_ERROR_STEP, NONFINITE_STEP, BAD_AREA_STEP, BAD_TRIANGLE, ERROR_LIMIT, \
    OVER_LIMIT_STEP = range(7)
SIZE = 7

#: Energies below this (mJ) count as nothing loaded yet (no balance error); the same floor
#: as :data:`sandrepro.wheel_rail.observables.ENERGY_FLOOR`.
ENERGY_FLOOR = 1e-9

#: ``values`` (the layout above) and ``orientation`` (+1 or -1 per triangle in the
#: solver's order, the sign of its initial signed area).
Watch = namedtuple("Watch", "values orientation")

#: Reassociation for the sums only: no ``nnan``/``ninf``, so the finiteness tests hold.
_SUM_FLAGS = {"reassoc", "contract"}


def new(orientation: np.ndarray, energy_error_limit: float = np.inf) -> Watch:
    """A cleared watch for triangles of ``orientation`` (+1/-1, solver order)."""
    values = np.empty(SIZE, dtype=np.float64)
    values[ERROR_LIMIT] = float(energy_error_limit)
    reset(values)
    return Watch(values, np.ascontiguousarray(orientation, dtype=np.float64))


def orientation(x: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """+1 or -1 per triangle: the sign of its signed area at positions ``x`` (mm)."""
    p = x[triangles]
    area = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
            - (p[:, 2, 0] - p[:, 0, 0]) * (p[:, 1, 1] - p[:, 0, 1]))
    return np.where(area >= 0.0, 1.0, -1.0)


def reset(values: np.ndarray) -> None:
    """Clear what a watch noted (its limit stays)."""
    values[MAX_ERROR] = 0.0
    values[MAX_ERROR_STEP] = -1.0
    values[NONFINITE_STEP] = -1.0
    values[BAD_AREA_STEP] = -1.0
    values[BAD_TRIANGLE] = -1.0
    values[OVER_LIMIT_STEP] = -1.0


def noticed(values: np.ndarray) -> bool:
    """Whether the watch saw a failure: a non-finite sum, a bad triangle or an error past
    the limit."""
    return bool(values[NONFINITE_STEP] >= 0 or values[BAD_AREA_STEP] >= 0
                or values[OVER_LIMIT_STEP] >= 0)


@numba.njit(cache=True, fastmath=_SUM_FLAGS)
def _sums(v, mass, dissipated):
    """``(sum m |v|^2 / 2, sum dissipated)`` (mJ): numpy ``0.5 * (mass[:, None] * v * v).sum()``
    and ``dissipated.sum()``."""
    ke = 0.0
    for i in range(v.shape[0]):
        ke += mass[i] * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
    frac = 0.0
    for e in range(dissipated.shape[0]):
        frac += dissipated[e]
    return 0.5 * ke, frac


@numba.njit(cache=True)
def _first_bad_triangle(visc_state, orientation):
    """First triangle whose signed area times its orientation is not > 0, or -1."""
    for e in range(orientation.shape[0]):
        if not (visc_state[e, 1] * orientation[e] > 0.0):
            return e
    return -1


@numba.njit(cache=True)
def observe(watch, st, acc, ws, wheel_mass, mass):
    """Note the state at the end of a step (after
    :func:`~sandrepro.solver.integrator.complete_step`).

    numpy equivalent of the balance: ``energies(setup, st, ws)["energy_balance_error"]``
    (:mod:`sandrepro.wheel_rail.observables`); summed in another order, so equal to it to
    round-off.
    """
    values = watch.values
    step = acc[ACC_STEP]
    ke_nodes, frac = _sums(st.v, mass, st.dissipated)
    ke = ke_nodes + 0.5 * wheel_mass * ws[W_VY] * ws[W_VY]
    strain = acc[ACC_E_STRAIN]
    work = ws[W_WORK]
    total = (ke + strain + acc[ACC_E_COH] + ws[W_E_PEN] + ws[W_E_STICK] + frac
             + acc[ACC_E_VISC] + ws[W_FRICTION] + ws[W_DAMP] - work)
    if not np.isfinite(total):
        if values[NONFINITE_STEP] < 0.0:
            values[NONFINITE_STEP] = step
    else:
        scale = max(abs(work), strain, ke)
        err = abs(total) / scale if scale > ENERGY_FLOOR else 0.0
        if err > values[MAX_ERROR]:
            values[MAX_ERROR] = err
            values[MAX_ERROR_STEP] = step
        if err > values[ERROR_LIMIT] and values[OVER_LIMIT_STEP] < 0.0:
            values[OVER_LIMIT_STEP] = step
    if values[BAD_AREA_STEP] < 0.0:
        e = _first_bad_triangle(st.visc_state, watch.orientation)
        if e >= 0:
            values[BAD_AREA_STEP] = step
            values[BAD_TRIANGLE] = e
