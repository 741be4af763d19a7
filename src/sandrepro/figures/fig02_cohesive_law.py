"""Fig. 2: the cohesive law as our code computes it.

The law is :mod:`sandrepro.materials.traction_separation`.

(a) bilinear traction-separation curves along radial opening paths: pure mode I, pure
mode II and a mixed mode, each labelled with the area under it (the fracture energy the
law dissipates); (b) the quadratic nominal-stress initiation envelope in (t_n, t_s), traced
by the onset tractions the law returns for every mode mix; (c) the Benzeggagh-Kenane
mixed-mode fracture energy G_c against the energy mode ratio B = G_S / G_T.
Nothing of the law is re-implemented here: every point is a call of the law's functions.
Units: openings mm, tractions MPa, energies N/mm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sandrepro.figures import paper_style, save
from sandrepro.materials.traction_separation import mixed_mode_openings, traction

#: Mode mix beta = |d_s| / d_n of the mixed-mode path drawn in panel (a).
MIXED_BETA = 1.0


def _law_args(cohesive: dict) -> tuple[float, ...]:
    c = cohesive
    return (float(c["k_n"]), float(c["k_s"]), float(c["N_max"]), float(c["S_max"]),
            float(c["G_n"]), float(c["G_s"]), float(c["eta"]))


def radial_path(cohesive: dict, cos_: float, sin_: float, n: int = 600,
                overshoot: float = 1.1) -> dict[str, np.ndarray]:
    """Drive the law along a radial opening path (d_n, d_s) = d_m (cos_, sin_).

    Returns ``d_m`` (mm), ``t_m`` (MPa, the work-conjugate effective traction
    ``t_n cos_ + t_s sin_``), ``t_n``, ``t_s`` (MPa), ``damage`` (-), ``area`` (N/mm,
    trapezoidal area under ``t_m(d_m)``) and the law's ``d_m0``, ``d_mf`` (mm), ``g_c``
    (N/mm).
    """
    args = _law_args(cohesive)
    _, d_m0, d_mf, g_c, _ = mixed_mode_openings(cos_, sin_, *args)
    d_m = np.linspace(0.0, overshoot * d_mf, n)
    # refine around the onset so that the peak is drawn sharp
    d_m = np.unique(np.concatenate([d_m, [d_m0]]))
    t_m = np.empty_like(d_m)
    t_nn = np.empty_like(d_m)
    t_ss = np.empty_like(d_m)
    dmg = np.empty_like(d_m)
    d_max, damage = 0.0, 0.0
    for i, d in enumerate(d_m):
        # the law returns (t_n, t_s, d_max, damage, ...): later entries are not needed here
        t_n, t_s, d_max, damage = traction(d * cos_, d * sin_, d_max, damage, *args)[:4]
        t_m[i] = t_n * cos_ + t_s * sin_
        t_nn[i], t_ss[i] = t_n, t_s
        dmg[i] = damage
    area = float(np.sum(0.5 * (t_m[1:] + t_m[:-1]) * np.diff(d_m)))
    return {"d_m": d_m, "t_m": t_m, "t_n": t_nn, "t_s": t_ss, "damage": dmg, "area": area,
            "d_m0": d_m0, "d_mf": d_mf, "g_c": g_c}


def envelope(cohesive: dict, n: int = 181) -> dict[str, np.ndarray]:
    """Onset tractions (MPa) and BK energy over mode mixes from pure mode I to pure mode II.

    Returns ``t_n``, ``t_s`` (onset tractions, MPa), ``b`` (energy mode ratio, -),
    ``g_c`` (N/mm), ``theta`` (opening-path angle, rad).
    """
    args = _law_args(cohesive)
    k_n, k_s = args[0], args[1]
    theta = np.linspace(0.0, np.pi / 2, n)
    out = {k: np.empty(n) for k in ("t_n", "t_s", "b", "g_c")}
    for i, th in enumerate(theta):
        c, s = np.cos(th), np.sin(th)
        _, d_m0, _, g_c, b = mixed_mode_openings(c, s, *args)
        out["t_n"][i] = k_n * c * d_m0
        out["t_s"][i] = k_s * s * d_m0
        out["b"][i] = b
        out["g_c"][i] = g_c
    out["theta"] = theta
    return out


def draw(cohesive: dict, outputs: list[str | Path], mixed_beta: float = MIXED_BETA) -> None:
    """Draw Fig. 2 for the cohesive parameters ``cohesive`` (the config's ``cohesive`` block).

    Parameters
    ----------
    cohesive : dict
        ``k_n, k_s`` (N/mm^3), ``N_max, S_max`` (MPa), ``G_n, G_s`` (N/mm), ``eta`` (-).
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    mixed_beta : float
        Mode mix |d_s| / d_n (-) of the mixed-mode curve.
    """
    norm = float(np.hypot(1.0, mixed_beta))
    paths = {
        "mode I": radial_path(cohesive, 1.0, 0.0),
        "mode II": radial_path(cohesive, 0.0, 1.0),
        f"mixed, d_s/d_n = {mixed_beta:g}": radial_path(cohesive, 1.0 / norm, mixed_beta / norm),
    }
    env = envelope(cohesive)
    with paper_style() as plt:
        fig, axes = plt.subplots(1, 3, figsize=(7.6, 2.7), layout="constrained")
        ax = axes[0]
        for name, p in paths.items():
            ax.plot(1e3 * p["d_m"], p["t_m"], label=f"{name}: area {p['area']:.3f} N/mm")
        ax.set_xlabel(r"Effective opening $\delta_m$ ($\mu$m)")
        ax.set_ylabel(r"Effective traction $t_m$ (MPa)")
        ax.set_title("(a) traction-separation", loc="left")
        ax.legend(loc="upper right", fontsize=6.5)
        ax.set_xlim(left=0)
        ax.set_ylim(0, 1.45 * max(float(p["t_m"].max()) for p in paths.values()))

        ax = axes[1]
        ax.plot(env["t_n"], env["t_s"], "k-", label="onset tractions of the law")
        ax.plot(env["t_n"], -env["t_s"], "k-")
        for name, p in paths.items():
            # the path's traction trajectory: out to the envelope at onset, back to zero
            i = int(np.argmax(p["t_m"]))
            (line,) = ax.plot(p["t_n"], p["t_s"], "-", lw=0.8)
            ax.plot(p["t_n"][i], p["t_s"][i], "o", ms=4, color=line.get_color(), label=name)
        ax.set_xlabel(r"Normal traction $t_n$ (MPa)")
        ax.set_ylabel(r"Shear traction $t_s$ (MPa)")
        ax.set_title("(b) quadratic initiation", loc="left")
        ax.set_xlim(left=0)
        ax.legend(loc="lower left", fontsize=6.5)

        ax = axes[2]
        ax.plot(env["b"], env["g_c"], "k-")
        ax.set_xlabel(r"Mode ratio $B = G_S / G_T$ (-)")
        ax.set_ylabel(r"$G_c$ (N/mm)")
        ax.set_title(rf"(c) BK energy, $\eta$ = {float(cohesive['eta']):g}", loc="left")
        ax.set_xlim(0, 1)
        fig.suptitle("Cohesive law (bilinear, quadratic onset, Benzeggagh-Kenane)")
        save(fig, outputs)
        plt.close(fig)
