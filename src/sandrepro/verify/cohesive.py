r"""Verification case ``cohesive-single``: one COH2D4 element driven kinematically.

The bottom face (nodes 1-2, length 0.1 mm, thickness 1 mm) is fixed; the top face
(nodes 3-4) is translated rigidly by ``u = a (cos(mix) n + sin(mix) t)`` (mm) with
``n`` the normal and ``t`` the tangent, ``mix`` in degrees (0: pure mode I, 90:
pure mode II). No dynamics: :func:`sandrepro.elements.cohesive.cohesive_forces` is
called at each prescribed opening and the traction (MPa) is read back from the
top-face nodal forces, ``T = -(f_3 + f_4) / (L h)``.

References, computed here from the closed-form law (independently of the kernel)
for an opening direction with cosines ``c = cos(mix)``, ``s = sin(mix)``::

    K_eff = k_n c^2 + k_s s^2                                   (N/mm^3)
    d_m0  = 1 / sqrt((k_n c / N)^2 + (k_s s / S)^2)             (mm)
    B     = k_s s^2 / K_eff                                      (-)
    G_c   = G_n + (G_s - G_n) B^eta                              (N/mm)
    d_mf  = 2 G_c / (K_eff d_m0)                                 (mm)

Checks per angle: the peak traction meets the quadratic criterion; the work of the
traction to separation (trapezoidal rule on the kernel's forces, step
``min(N/k_n, S/k_s) / 2000``) and the kernel's booked dissipation (``Y dD``) both equal
``G_c``; unloading from the middle of the softening branch follows the damaged
secant ``(1 - D) K_eff`` and returns to zero traction at zero opening with the
damage unchanged (to round-off, 1e-12). Once: compression to ``-10 N / k_n``
gives ``t_n = k_n d_n`` and no damage.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sandrepro.elements.cohesive import cohesive_forces
from sandrepro.materials.traction_separation import PAPER_PARAMETERS, params_array
from sandrepro.verify import check, register, result

LENGTH = 0.1  # mm
THICKNESS = 1.0  # mm
DEFAULT_MIX = (0.0, 30.0, 60.0, 90.0)


@numba.njit(cache=True)
def drive_opening_sequence(openings, params, length, stop_when_deleted):
    """Drive one element through prescribed top-face translations, one per row.

    Parameters
    ----------
    openings : (n, 2) float64
        Opening ``(normal, tangential)`` of each step (mm), in the element frame, in
        order of application. The element lies on the x axis, so the frame is
        ``n = e_y``, ``t = e_x``.
    params : float64 array
        Kernel parameters (``cohesive_forces``).
    length : float
        Element length (mm).
    stop_when_deleted : bool
        Stop at the first step at which the element is deleted.

    Returns
    -------
    t_n, t_s : (m,) float64
        Normal and tangential traction read from the top-face forces (MPa).
    damage : (m, 2) float64
        Damage at the two integration points (-).
    elastic : (m,) float64
        Recoverable energy returned by the kernel (mJ).
    dissipated : (m,) float64
        Kernel's booked dissipated energy (mJ).
    deleted : (m,) bool
        Deleted flag after each step. ``m <= n`` is the number of steps taken.
    """
    n = openings.shape[0]
    thick = params[7]
    x = np.zeros((4, 2))
    x[1, 0] = length
    cohesive = np.array([[0, 1, 2, 3]], dtype=np.int64)
    deleted = np.zeros(1, dtype=np.bool_)
    history = np.zeros((1, 2))
    dam = np.zeros((1, 2))
    diss = np.zeros(1)
    force = np.zeros((4, 2))
    t_n = np.zeros(n)
    t_s = np.zeros(n)
    damage = np.zeros((n, 2))
    elastic = np.zeros(n)
    dissipated = np.zeros(n)
    gone = np.zeros(n, dtype=np.bool_)
    m = n
    area = length * thick
    for k in range(n):
        ux = openings[k, 1]
        uy = openings[k, 0]
        x[2, 0] = length + ux
        x[2, 1] = uy
        x[3, 0] = ux
        x[3, 1] = uy
        force[:, :] = 0.0
        energy, _ = cohesive_forces(x, cohesive, deleted, history, dam, params, force, diss)
        t_s[k] = -(force[2, 0] + force[3, 0]) / area
        t_n[k] = -(force[2, 1] + force[3, 1]) / area
        damage[k, 0] = dam[0, 0]
        damage[k, 1] = dam[0, 1]
        elastic[k] = energy
        dissipated[k] = diss[0]
        gone[k] = deleted[0]
        if stop_when_deleted and deleted[0]:
            m = k + 1
            break
    return t_n[:m], t_s[:m], damage[:m], elastic[:m], dissipated[:m], gone[:m]


def drive_opening_path(amplitudes, direction, params, length, stop_when_deleted):
    """Drive one element through openings ``a_k * direction`` (a radial path).

    ``amplitudes`` (n,) mm, ``direction`` (2,) the unit ``(normal, tangential)``
    opening direction; the rest and the returns as :func:`drive_opening_sequence`.
    """
    openings = np.outer(np.asarray(amplitudes, dtype=np.float64),
                        np.asarray(direction, dtype=np.float64))
    return drive_opening_sequence(openings, params, length, stop_when_deleted)


def reference_law(mix_deg: float, k_n, k_s, N_max, S_max, G_n, G_s, eta) -> dict:
    """Closed-form law quantities for an opening at ``mix_deg`` degrees from the normal.

    Returns ``c, s`` (-), ``K_eff`` (N/mm^3), ``d_m0, d_mf`` (mm), ``B`` (-) and
    ``G_c`` (N/mm); see the module docstring.
    """
    c, s = _direction(mix_deg)
    c_pos = max(c, 0.0)
    s_abs = abs(s)
    norm = math.hypot(c_pos, s_abs)
    c_pos, s_abs = c_pos / norm, s_abs / norm
    k_eff = k_n * c_pos**2 + k_s * s_abs**2
    d_m0 = 1.0 / math.sqrt((k_n * c_pos / N_max) ** 2 + (k_s * s_abs / S_max) ** 2)
    b = k_s * s_abs**2 / k_eff
    g_c = G_n + (G_s - G_n) * b**eta
    d_mf = 2.0 * g_c / (k_eff * d_m0)
    return {"c": c, "s": s, "K_eff": k_eff, "d_m0": d_m0, "d_mf": d_mf, "B": b, "G_c": g_c}


def _direction(mix_deg: float) -> tuple[float, float]:
    """Opening direction cosines (normal, tangential), exact at multiples of 90 deg."""
    r = math.radians(mix_deg)
    c, s = math.cos(r), math.sin(r)
    c = 0.0 if abs(c) < 1e-15 else c
    s = 0.0 if abs(s) < 1e-15 else s
    return c, s


def _trapezoid_work(amplitudes, t_n, t_s, direction) -> float:
    """Work per unit area (N/mm) of the traction along the path, trapezoidal rule."""
    a = np.concatenate([[0.0], amplitudes])
    tn = np.concatenate([[0.0], t_n])
    ts = np.concatenate([[0.0], t_s])
    t_along = tn * direction[0] + ts * direction[1]
    return float(np.sum(0.5 * (t_along[1:] + t_along[:-1]) * np.diff(a)))


def _angle_checks(mix: float, law: dict, params: np.ndarray, step: float) -> list[dict]:
    tag = f"mix={mix:g}deg"
    direction = np.array([law["c"], law["s"]])
    k_n, k_s, n_max, s_max = params[:4]
    area = LENGTH * THICKNESS
    out = []

    # Monotonic loading to separation.
    bound = 3.0 * law["d_mf"] + 10.0 * step
    amplitudes = step * np.arange(1, int(math.ceil(bound / step)) + 1, dtype=np.float64)
    t_n, t_s, damage, _, diss, gone = drive_opening_path(
        amplitudes, direction, params, LENGTH, True
    )
    crit = (np.maximum(t_n, 0.0) / n_max) ** 2 + (t_s / s_max) ** 2
    out.append(check(f"{tag} peak traction criterion (<t_n>/N)^2+(t_s/S)^2 (-)",
                     crit.max(), 1.0, 0.01))
    separated = bool(gone[-1])
    work = _trapezoid_work(amplitudes[: t_n.size], t_n, t_s, direction) if separated else 0.0
    out.append(check(f"{tag} dissipated energy, work of traction (N/mm)", work, law["G_c"], 0.01))
    out.append(check(f"{tag} dissipated energy, kernel Y dD (N/mm)",
                     diss[-1] / area, law["G_c"], 0.01))
    a_sep = amplitudes[t_n.size - 1] if separated else np.inf
    out.append(check(f"{tag} final effective opening (mm)", a_sep, law["d_mf"],
                     max(0.01, 2.0 * step / law["d_mf"])))

    # Unloading from the middle of the softening branch.
    a_u = 0.5 * (law["d_m0"] + law["d_mf"])
    n_up = int(math.ceil(a_u / step))
    up = np.linspace(a_u / n_up, a_u, n_up)
    down = np.linspace(a_u, 0.0, 201)[1:]
    path = np.concatenate([up, down])
    t_n, t_s, damage, _, _, _ = drive_opening_path(path, direction, params, LENGTH, False)
    d_unload = damage[n_up - 1].min()
    d_ref = law["d_mf"] * (a_u - law["d_m0"]) / (a_u * (law["d_mf"] - law["d_m0"]))
    out.append(check(f"{tag} damage at unloading point (-)", d_unload, d_ref, 1e-6))
    # Secant t . d / |d|^2 at the unloading point and on the way down.
    sl = slice(n_up - 1, path.size - 1)
    secant = (t_n[sl] * direction[0] + t_s[sl] * direction[1]) / path[sl]
    k_sec = (1.0 - d_unload) * (k_n * law["c"] ** 2 + k_s * law["s"] ** 2)
    worst = secant[np.argmax(np.abs(secant - k_sec))]
    out.append(check(f"{tag} unloading secant stiffness (N/mm^3)", worst, k_sec, 1e-6))
    out.append(check(f"{tag} traction at zero opening after unloading (MPa)",
                     math.hypot(t_n[-1], t_s[-1]), 0.0, 1e-12, absolute=True))
    out.append(check(f"{tag} damage change while unloading (-)",
                     np.abs(damage[n_up - 1:] - damage[n_up - 1]).max(), 0.0, 1e-12,
                     absolute=True))
    return out


def _compression_checks(params: np.ndarray, step: float) -> list[dict]:
    k_n, n_max = params[0], params[2]
    d_end = 10.0 * n_max / k_n
    amplitudes = np.linspace(d_end / 2000, d_end, 2000)
    direction = np.array([-1.0, 0.0])
    t_n, t_s, damage, _, _, _ = drive_opening_path(amplitudes, direction, params, LENGTH, False)
    ratio = t_n / (k_n * -amplitudes)
    worst = ratio[np.argmax(np.abs(ratio - 1.0))]
    return [
        check("compression to -10 N/k_n: t_n / (k_n d_n) (-)", worst, 1.0, 1e-9),
        check("compression to -10 N/k_n: max damage (-)", damage.max(), 0.0, 0.0, absolute=True),
        check("compression to -10 N/k_n: max |t_s| (MPa)", np.abs(t_s).max(), 0.0, 1e-9,
              absolute=True),
    ]


@register("cohesive-single")
def cohesive_single(
    mix=DEFAULT_MIX,
    k_n: float = PAPER_PARAMETERS["k_n"],
    k_s: float = PAPER_PARAMETERS["k_s"],
    N_max: float = PAPER_PARAMETERS["N_max"],
    S_max: float = PAPER_PARAMETERS["S_max"],
    G_n: float = PAPER_PARAMETERS["G_n"],
    G_s: float = PAPER_PARAMETERS["G_s"],
    eta: float = PAPER_PARAMETERS["eta"],
) -> dict:
    """Single cohesive element: peak, energy, unloading and compression checks.

    Parameters
    ----------
    mix : float or sequence of float
        Opening angle(s) from the normal (degrees); default 0, 30, 60, 90.
    k_n, k_s, N_max, S_max, G_n, G_s, eta : float
        The law's parameters (N/mm^3, N/mm^3, MPa, MPa, N/mm, N/mm, -), paper Table 2
        by default; see :mod:`sandrepro.materials.traction_separation`.
    """
    mixes = [float(mix)] if np.isscalar(mix) else [float(m) for m in mix]
    if any(abs(m) > 90.0 for m in mixes):
        raise ValueError(f"mix angles must lie in [-90, 90] degrees, got {mixes}")
    law_p = {"k_n": k_n, "k_s": k_s, "N_max": N_max, "S_max": S_max,
             "G_n": G_n, "G_s": G_s, "eta": eta}
    params = params_array(thickness=THICKNESS, **law_p)
    step = min(N_max / k_n, S_max / k_s) / 2000.0
    checks = []
    laws = {}
    for m in mixes:
        law = reference_law(m, **law_p)
        laws[f"{m:g}"] = law
        checks.extend(_angle_checks(m, law, params, step))
    checks.extend(_compression_checks(params, step))
    return result("cohesive-single", checks, reference_law=laws, step_mm=step)
