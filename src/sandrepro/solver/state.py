"""The solution state of an explicit run: nodal arrays, cohesive history, accumulators.

Units: mm, N, s; energy mJ.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

# Layout of the float64 accumulator ``acc`` carried through the integrator.
ACC_TIME = 0  # s
ACC_STEP = 1  # steps taken
ACC_W_EXT = 2  # mJ, work of external forces, reactions and platens
ACC_E_VISC = 3  # mJ, bulk-viscosity dissipation
ACC_E_STRAIN = 4  # mJ, bulk strain energy (last evaluation)
ACC_E_COH = 5  # mJ, cohesive recoverable energy (last evaluation)
ACC_E_CONTACT = 6  # mJ, penalty energy of the platens (last evaluation)
ACC_N_DELETED = 7  # cohesive elements deleted so far
ACC_STEP_START = 8  # s, start time of the step in progress (kept while it waits for contact)
ACC_PLATEN_WORK = 9  # mJ, the platens' first half of the step's trapezoidal work (the same)
#: Most subcycling levels (level ``l`` steps every ``2^l`` increments; 0 = every step).
MAX_LEVELS = 8
#: mJ, strain energy of each subcycling level at its last evaluation
#: (``acc[ACC_E_LEVEL + l]``, ``l < MAX_LEVELS``; slot 0 unused).
ACC_E_LEVEL = 10
ACC_SIZE = ACC_E_LEVEL + MAX_LEVELS

#: The state arrays as the compiled integrator takes them (numba supports namedtuples).
Arrays = namedtuple(
    "Arrays",
    "x v f history damage deleted dissipated reaction plane_force plane_disp visc_state",
)


@dataclass
class State:
    """Solution state (internal element order of the :class:`~sandrepro.solver.solver.Solver`).

    Attributes
    ----------
    x : (n, 2) positions at the current step, mm.
    v : (n, 2) mid-step velocity ``v^{n-1/2}`` (leapfrog), mm/s; the whole-step
        velocity is :meth:`Solver.velocity`.
    f : (n, 2) total nodal force at ``x`` (internal, contact and loads), N.
    dt : the increment ``v`` was staggered with, s.
    history, damage : (k, 2) cohesive history opening (mm) and damage (-).
    deleted : (k,) bool, deleted cohesive elements.
    dissipated : (k,) fracture energy per cohesive element, mJ.
    reaction : (p,) reactions of the prescribed dofs, N.
    plane_force, plane_disp : (n_planes, 2) force on the body (N) and platen
        displacement (mm).
    visc_state : (m, 2) ``[q t, A]`` of each triangle at the last force evaluation
        (for the trapezoidal viscous work).
    acc : (ACC_SIZE,) time, step count and energy accumulators.
    e_total0 : total energy at the start, mJ.
    """

    x: np.ndarray
    v: np.ndarray
    f: np.ndarray
    history: np.ndarray
    damage: np.ndarray
    deleted: np.ndarray
    dissipated: np.ndarray
    reaction: np.ndarray
    plane_force: np.ndarray
    plane_disp: np.ndarray
    visc_state: np.ndarray
    acc: np.ndarray
    dt: float = 0.0
    e_total0: float = 0.0

    @property
    def time(self) -> float:
        return float(self.acc[ACC_TIME])

    @property
    def step(self) -> int:
        return int(self.acc[ACC_STEP])

    def arrays(self) -> Arrays:
        return Arrays(self.x, self.v, self.f, self.history, self.damage, self.deleted,
                      self.dissipated, self.reaction, self.plane_force, self.plane_disp,
                      self.visc_state)
