"""The smooth-step amplitude that ramps prescribed velocities, platens, loads and the wheel.

Units: s.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True)
def smooth_step(t, t_ramp):
    """Smooth-step amplitude ``A(t)``, its rate ``A'(t)`` (1/s) and integral ``D(t)`` (s).

    ``A = xi^3 (10 - 15 xi + 6 xi^2)`` with ``xi = t / t_ramp`` for ``t < t_ramp``,
    then 1 (Abaqus' SMOOTH STEP); ``t_ramp <= 0`` is a step (``A = 1``).
    ``D(t) = t_ramp (2.5 xi^4 - 3 xi^5 + xi^6)``, then ``t_ramp / 2 + (t - t_ramp)``.
    """
    if t_ramp <= 0.0 or t >= t_ramp:
        return 1.0, 0.0, t - 0.5 * t_ramp if t_ramp > 0.0 else t
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    xi = t / t_ramp
    xi2 = xi * xi
    amp = xi2 * xi * (10.0 - 15.0 * xi + 6.0 * xi2)
    rate = 30.0 * xi2 * (1.0 - xi) * (1.0 - xi) / t_ramp
    integral = t_ramp * xi2 * xi2 * (2.5 - 3.0 * xi + xi2)
    return amp, rate, integral
