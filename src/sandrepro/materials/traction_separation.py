r"""Bilinear mixed-mode traction-separation law (quadratic stress onset, BK energy).

Scalar ``@numba.njit(cache=True)`` functions, one integration point at a time; the
element kernel (:mod:`sandrepro.elements.cohesive`) loops over them. Units: openings
in mm, tractions in MPa (N/mm^2), stiffnesses in N/mm^3, fracture energies and
energy densities in N/mm (= mJ/mm^2), strengths in MPa.

Symbols
-------
``d_n`` (mm)          normal opening, positive when the faces separate.
``d_s`` (mm)          tangential (shear) opening, either sign.
``<d_n>`` (mm)        Macaulay bracket, ``max(d_n, 0)``; only tension damages.
``k_n, k_s`` (N/mm^3) penalty stiffnesses (paper: 63 000 and 31 500, so k_n = 2 k_s).
``N, S`` (MPa)        normal and shear strengths (paper: 25 and 12).
``G_n, G_s`` (N/mm)   mode I and mode II fracture energies (paper: 0.1 and 0.2).
``eta`` (-)           Benzeggagh-Kenane exponent (paper: 2).

Generalisation of the Camanho-Davila law to k_n != k_s
-----------------------------------------------------
Effective opening (mm) and direction cosines of the opening path (-)::

    d_m = sqrt(<d_n>^2 + d_s^2),   c = <d_n> / d_m,   s = |d_s| / d_m

Along a radial path (fixed c, s; mode mix beta = |d_s| / <d_n> = s / c) the
undamaged tractions are ``t_n = k_n c d_m``, ``t_s = k_s s d_m`` (MPa). The work
conjugate effective traction ``t_m`` (MPa), defined by
``t_m d(d_m) = t_n d(d_n) + t_s d(d_s)``, is ``t_m = K_eff d_m`` with the effective
stiffness (N/mm^3)::

    K_eff = k_n c^2 + k_s s^2

Onset (mm), from the quadratic nominal stress criterion
``(<t_n>/N)^2 + (t_s/S)^2 = 1`` with the undamaged tractions::

    d_m0 = 1 / sqrt((k_n c / N)^2 + (k_s s / S)^2)

Energy-based mode ratio (-) for BK, the shear share of the work along the path::

    B = G_S / G_T = k_s s^2 / K_eff = k_s d_s^2 / (k_n <d_n>^2 + k_s d_s^2)

Mixed-mode fracture energy (N/mm) and final effective opening (mm)::

    G_c  = G_n + (G_s - G_n) B^eta
    d_mf = 2 G_c / (K_eff d_m0)

Damage (-), from the history maximum ``d_max`` (mm) of ``d_m``::

    D = d_mf (d_max - d_m0) / (d_max (d_mf - d_m0))   for d_m0 < d_max < d_mf
    D = 0 for d_max <= d_m0,   D = 1 for d_max >= d_mf

and in use ``D`` never decreases (the previous value is a lower bound; this only
matters when the mode mix changes along the path). Tractions (MPa)::

    t_n = (1 - D) k_n d_n   (d_n >= 0),     t_n = k_n d_n   (d_n < 0, never damaged)
    t_s = (1 - D) k_s d_s

Why this is exact: on a radial path ``t_m = (1 - D) K_eff d_m``, and with the ``D``
above ``(1 - D) d_m = d_m0 (d_mf - d_m) / (d_mf - d_m0)`` is linear in ``d_m``, so
``t_m`` rises linearly to ``K_eff d_m0`` at ``d_m0`` and falls linearly to zero at
``d_mf``. The work to separation is the triangle ``K_eff d_m0 d_mf / 2 = G_c``
exactly, and at the peak the tractions ``(k_n c d_m0, k_s s d_m0)`` meet the
quadratic criterion exactly. The shear part of that work is
``k_s s^2 / K_eff`` of the whole at every instant, which is the ratio ``B`` used in
BK, so the definition is consistent. With ``k_n = k_s = K`` the formulas reduce to
Camanho and Davila's (2002).

Energies per unit area (N/mm)::

    recoverable  psi = (1 - D) (k_n <d_n>^2 + k_s d_s^2) / 2 + k_n <-d_n>^2 / 2
    dissipated   phi = K_eff d_m0 d_max D / 2 = G_c D d_m0 / (d_mf - D (d_mf - d_m0))

``phi`` is the area between the loading path and the unloading secant of a radial
path; it equals ``G_c`` at ``D = 1``. It is written in terms of ``D`` and the current
mode mix so that it stays defined when ``D`` is held above the history formula.

The kernel books the dissipation of each update as ``Y dD``, with the damage energy
release rate ``Y = (k_n <d_n>^2 + k_s d_s^2) / 2`` (the recoverable energy a damage
rise removes at fixed opening), so work = recoverable + dissipated holds on any path.
``Y`` is taken by the trapezoidal rule over the update: where the effective opening
passed its old maximum, from ``Y (d_max_old / d_m)^2`` (the same opening direction at
the old maximum) to ``Y``; where the damage grew without a new maximum (the mix
changed), at the current ``Y``. On a radial path the sum then equals ``phi`` to second
order in the opening increment (2e-7 mm steps to separation in mode I: 5e-9 of
``G_c``). Booking ``phi(D) - phi(D_old)`` at the current mix alone, as before, is
exact on radial paths but not where the mix changes while the damage grows: loading
in shear to 0.004 mm, unloading, then opening in mode I to separation booked 17 % more
than the work done; ``Y dD`` books it to 1e-9 (``tests/test_cohesive_element.py``).
One cap: an update never books more than ``phi(D) - phi(D_old)``. Where one update
jumps across the softening branch (an opening past ``d_mf`` in one step) the end
point's ``Y`` is not the ``Y`` along the way and would book far more than ``G_c``
(a mode I jump to 0.05 mm: 394 ``G_c``); the cap books ``G_c``, what a resolved
radial path dissipates. On resolved paths the cap is inactive to second order.

Degenerate cases: pure mode I (``d_s = 0``, ``B = 0``), pure mode II (``<d_n> = 0``,
``B = 1``) and ``d_m = 0`` (no direction: the mode-I values are returned and the
damage is left unchanged) produce no NaN. If ``d_mf <= d_m0`` (an energy too small
for the strength, a snap-back) the law fails abruptly at onset: ``D`` jumps to 1.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Paper values (Table 2): k_n, k_s (N/mm^3), N_max, S_max (MPa), G_n, G_s (N/mm), eta (-).
PAPER_PARAMETERS = {
    "k_n": 63000.0,
    "k_s": 31500.0,
    "N_max": 25.0,
    "S_max": 12.0,
    "G_n": 0.1,
    "G_s": 0.2,
    "eta": 2.0,
}

#: Fast-math flags of every function of the law (contraction only). Set explicitly on each:
#: numba compiles a function without flags of its own with the flags of its first caller
#: and caches that, so a law function first called from a test (no flags) and one first
#: called from the element kernel (contraction) would round differently.
LAW_FASTMATH = {"contract"}

#: Order of the entries of the ``params`` array that the element kernel takes.
PARAMS_ORDER = ("k_n", "k_s", "N_max", "S_max", "G_n", "G_s", "eta", "thickness")


def params_array(
    thickness: float = 1.0, damage_delete: float | None = None, **overrides
) -> np.ndarray:
    """Kernel parameter array ``[k_n, k_s, N_max, S_max, G_n, G_s, eta, thickness]``.

    Parameters
    ----------
    thickness : float
        Out-of-plane thickness (mm); 1 mm is the Abaqus plane-strain default.
    damage_delete : float, optional
        Damage (-) at which an element is deleted; appended as a ninth entry when
        given (the kernel uses ``1 - 1e-9`` otherwise).
    **overrides
        Any of ``k_n, k_s`` (N/mm^3), ``N_max, S_max`` (MPa), ``G_n, G_s`` (N/mm),
        ``eta`` (-); the paper's values are the defaults.
    """
    unknown = set(overrides) - set(PAPER_PARAMETERS)
    if unknown:
        raise KeyError(f"unknown cohesive parameters: {sorted(unknown)}")
    p = {**PAPER_PARAMETERS, **overrides}
    values = [float(p[k]) for k in PARAMS_ORDER[:-1]] + [float(thickness)]
    if damage_delete is not None:
        values.append(float(damage_delete))
    return np.array(values, dtype=np.float64)


@numba.njit(cache=True, inline="always", fastmath=LAW_FASTMATH)
def _mix_state(dp, ds, k_n, k_s, n_max, s_max, g_n, g_s, eta):
    """Mode-mix quantities for ``dp = <d_n> >= 0``, ``ds = |d_s|`` (mm), not both zero.

    Written with two square roots and three divisions (it runs for every softening
    point in every step); same returns as :func:`mixed_mode_openings`, using
    ``P = k_n dp^2 + k_s ds^2`` (N/mm), ``f = (k_n dp/N)^2 + (k_s ds/S)^2`` (-)::

        K_eff = P / d_m^2,  d_m0 = d_m / sqrt(f),  B = k_s ds^2 / P,
        d_mf = 2 G_c / (K_eff d_m0) = 2 G_c d_m sqrt(f) / P
    """
    dm2 = dp * dp + ds * ds
    p_s = k_s * ds * ds
    p_tot = k_n * dp * dp + p_s
    a = (k_n / n_max) * dp
    b_ = (k_s / s_max) * ds
    root_f = math.sqrt(a * a + b_ * b_)
    dm = math.sqrt(dm2)
    inv_p = 1.0 / p_tot
    b = p_s * inv_p
    if b <= 0.0:
        g_c = g_n
    elif b >= 1.0:
        g_c = g_s
    elif eta == 2.0:
        g_c = g_n + (g_s - g_n) * b * b
    else:
        g_c = g_n + (g_s - g_n) * b**eta
    k_eff = p_tot / dm2
    d_m0 = dm / root_f
    d_mf = 2.0 * g_c * dm * root_f * inv_p
    return k_eff, d_m0, d_mf, g_c, b


@numba.njit(cache=True, fastmath=LAW_FASTMATH)
def mixed_mode_openings(d_n, d_s, k_n, k_s, n_max, s_max, g_n, g_s, eta):
    """Onset and final effective openings for the mode mix of the opening (d_n, d_s).

    Only the direction of ``(<d_n>, |d_s|)`` matters, not its size.

    Parameters
    ----------
    d_n, d_s : float
        Normal and shear opening (mm); ``d_n < 0`` counts as pure shear.
    k_n, k_s : float
        Penalty stiffnesses (N/mm^3).
    n_max, s_max : float
        Normal and shear strengths (MPa).
    g_n, g_s : float
        Mode I and mode II fracture energies (N/mm).
    eta : float
        Benzeggagh-Kenane exponent (-).

    Returns
    -------
    k_eff : float
        Effective stiffness ``k_n c^2 + k_s s^2`` along the path (N/mm^3).
    d_m0 : float
        Effective opening at damage onset (mm).
    d_mf : float
        Effective opening at complete separation (mm).
    g_c : float
        BK mixed-mode fracture energy (N/mm).
    b : float
        Energy mode ratio ``G_S / G_T`` (-), 0 in mode I, 1 in mode II.

    Notes
    -----
    For ``d_m = 0`` the mode-I values are returned (``d_m0 = N / k_n``).
    """
    dp = max(d_n, 0.0)
    ds = abs(d_s)
    if dp == 0.0 and ds == 0.0:
        dp = 1.0
    return _mix_state(dp, ds, k_n, k_s, n_max, s_max, g_n, g_s, eta)


@numba.njit(cache=True, fastmath=LAW_FASTMATH)
def damage_from_history(d_max, d_m0, d_mf):
    """Linear-softening damage (-) reached at history opening ``d_max`` (mm).

    ``D = d_mf (d_max - d_m0) / (d_max (d_mf - d_m0))``, clipped to [0, 1]; ``d_m0``
    and ``d_mf`` are the onset and final effective openings (mm). A snap-back law
    (``d_mf <= d_m0``) gives ``D = 1`` as soon as ``d_max > d_m0``.
    """
    if d_max <= d_m0:
        return 0.0
    if d_max >= d_mf:
        return 1.0
    d = d_mf * (d_max - d_m0) / (d_max * (d_mf - d_m0))
    if d > 1.0:
        return 1.0
    return d


@numba.njit(cache=True, fastmath=LAW_FASTMATH)
def dissipated_energy_density(damage, d_m0, d_mf, g_c):
    """Energy dissipated per unit area (N/mm) at damage (-) on a radial path.

    ``phi = G_c D d_m0 / (d_mf - D (d_mf - d_m0))`` with ``d_m0, d_mf`` (mm) and
    ``g_c`` (N/mm) from :func:`mixed_mode_openings`; equals
    ``K_eff d_m0 d_max D / 2`` and is ``G_c`` at ``D = 1``, 0 at ``D = 0``.
    """
    if damage <= 0.0:
        return 0.0
    if damage >= 1.0:
        return g_c
    den = d_mf - damage * (d_mf - d_m0)
    if den <= 0.0:
        return g_c
    return g_c * damage * d_m0 / den


@numba.njit(cache=True, inline="always", fastmath=LAW_FASTMATH)
def opening_state(d_n, d_s, d_max_old):
    """Macaulay parts of the normal opening and the updated history, for :func:`traction`.

    Returns ``(<d_n>, -<-d_n>, d_m^2, d_max)`` (mm, mm, mm^2, mm): ``d_max`` is the larger
    of ``d_max_old`` and the current effective opening ``d_m``.
    """
    # Branch-free Macaulay brackets: the sign of d_n is unpredictable across elements.
    dp = max(d_n, 0.0)
    dc = min(d_n, 0.0)
    dm2 = dp * dp + d_s * d_s
    d_max = d_max_old
    if dm2 > d_max * d_max:
        d_max = math.sqrt(dm2)
    return dp, dc, dm2, d_max


@numba.njit(cache=True, inline="always", fastmath=LAW_FASTMATH)
def past_onset(dp, d_s, dm2, d_max, k_n, k_s, n_max, s_max):
    """Whether the history opening ``d_max`` (mm) is past the onset of the current mix.

    Without square roots: with ``f = (k_n <d_n>/N)^2 + (k_s d_s/S)^2``,
    ``d_m0 = d_m / sqrt(f)``, so ``d_max > d_m0 <=> d_max^2 f > d_m^2`` (false at
    ``d_m = 0``); ``dp = <d_n>`` and ``dm2 = d_m^2`` as :func:`opening_state` returns them.
    """
    a = (k_n / n_max) * dp
    b = (k_s / s_max) * d_s
    f = a * a + b * b
    return d_max * d_max * f > dm2


@numba.njit(cache=True, inline="always", fastmath=LAW_FASTMATH)
def secant_tractions(dp, dc, d_s, damage, k_n, k_s):
    """Tractions ``(t_n, t_s)`` (MPa) at damage ``damage`` (-); compression is undamaged."""
    one_minus = 1.0 - damage
    return one_minus * k_n * dp + k_n * dc, one_minus * k_s * d_s


@numba.njit(cache=True, inline="always", fastmath=LAW_FASTMATH)
def traction(d_n, d_s, d_max_old, damage_old, k_n, k_s, n_max, s_max, g_n, g_s, eta):
    """Tractions and updated state at one integration point.

    Parameters
    ----------
    d_n, d_s : float
        Normal and shear opening (mm), in the element's local frame.
    d_max_old : float
        History maximum of the effective opening ``d_m`` before this call (mm).
    damage_old : float
        Damage before this call (-); the returned damage is never lower.
    k_n, k_s, n_max, s_max, g_n, g_s, eta : float
        Law parameters (N/mm^3, N/mm^3, MPa, MPa, N/mm, N/mm, -).

    Returns
    -------
    t_n, t_s : float
        Normal and shear traction (MPa), positive along positive ``d_n``, ``d_s``
        (they resist the opening).
    d_max : float
        Updated history maximum of ``d_m`` (mm).
    damage : float
        Updated damage (-).
    d_phi : float
        Energy dissipated per unit area in this update (N/mm), ``Y (damage -
        damage_old)`` with ``Y = (k_n <d_n>^2 + k_s d_s^2) / 2`` the damage energy
        release rate, by the trapezoidal rule over the update and at most
        ``phi(damage) - phi(damage_old)`` (module docstring); 0 when the damage did not
        grow.
    """
    dp, dc, dm2, d_max = opening_state(d_n, d_s, d_max_old)
    damage = damage_old
    d_phi = 0.0
    if damage < 1.0:
        if past_onset(dp, d_s, dm2, d_max, k_n, k_s, n_max, s_max):
            k_eff, d_m0, d_mf, g_c, ratio = _mix_state(
                dp, abs(d_s), k_n, k_s, n_max, s_max, g_n, g_s, eta
            )
            dd = damage_from_history(d_max, d_m0, d_mf)
            if dd > damage:
                # Y dD, Y = (k_n <d_n>^2 + k_s d_s^2) / 2, by the trapezoidal rule over the
                # step: where the opening passed its old maximum, Y runs (radially) from
                # Y (d_max_old / d_m)^2 to Y; else (a mix change) it is the current Y.
                # Capped by the radial-path closed form (a jump across the softening).
                y_now = 0.5 * (k_n * dp * dp + k_s * d_s * d_s)
                r2 = min(d_max_old * d_max_old, dm2) / dm2
                d_phi = min(
                    0.5 * (1.0 + r2) * y_now * (dd - damage),
                    dissipated_energy_density(dd, d_m0, d_mf, g_c)
                    - dissipated_energy_density(damage, d_m0, d_mf, g_c),
                )
                damage = dd
    t_n, t_s = secant_tractions(dp, dc, d_s, damage, k_n, k_s)
    return t_n, t_s, d_max, damage, d_phi


@numba.njit(cache=True, fastmath=LAW_FASTMATH)
def elastic_energy_density(d_n, d_s, damage, k_n, k_s):
    """Recoverable energy per unit area (N/mm) at opening (d_n, d_s) mm and damage (-).

    ``psi = (1 - D)(k_n <d_n>^2 + k_s d_s^2)/2 + k_n <-d_n>^2/2``: the energy given
    back when the point unloads along its secant to zero opening.
    """
    dp = max(d_n, 0.0)
    dc = min(d_n, 0.0)
    return 0.5 * (1.0 - damage) * (k_n * dp * dp + k_s * d_s * d_s) + 0.5 * k_n * dc * dc
