"""The reproduction report: ``report/reproduction.md`` and a self-contained HTML page.

The text frame is the Jinja2 template :data:`DEFAULT_TEMPLATE` (markdown with ``{{ field }}``
placeholders); every field is filled from data: the claims (:mod:`sandrepro.analysis.claims`),
the study datasets (run diagnostics), the run files and the workflow's benchmark files (run
times; the convergence runs), the mesh summaries (``results/meshes/**/*.json``), the figure
files (captioned from :mod:`sandrepro.figures.registry`) and the animations. No number of ours
is typed anywhere. The markdown links its images by relative path; the HTML
(:func:`markdown_to_html`: markdown-it-py, then the Jinja2 page :data:`HTML_TEMPLATE` with a
table of contents) embeds them, so that it can be sent alone.
"""

from __future__ import annotations

import base64
import json
import os
import re
import time
from collections.abc import Iterable, Mapping
from pathlib import Path

import jinja2
import jinja2.meta
import numpy as np
import xarray as xr
from markdown_it import MarkdownIt

from sandrepro import __version__
from sandrepro.analysis.bounds import (
    QUASI_STATIC_KE_IE,
    bound_checks,
    case_number,
    finite_history,
    history_max,
    travel_share_above,
)
from sandrepro.analysis.claims import (
    BROKEN_FRACTION,
    PEAK_WINDOW_MM,
    post_fracture_mean,
    verdict_counts,
    windowed_mean,
)
from sandrepro.analysis.claims import thresholds as default_thresholds
from sandrepro.analysis.consistency import check_runs
from sandrepro.figures.registry import FIGURES
from sandrepro.io.atomic import write_text
from sandrepro.io.provenance import git_commit

#: The report templates, shipped with the package.
TEMPLATE_DIR = Path(__file__).resolve().with_name("templates")
#: The markdown report's template (Jinja2).
DEFAULT_TEMPLATE = TEMPLATE_DIR / "reproduction.md"
#: The HTML page around the rendered markdown (Jinja2, autoescaped: ``title``, ``toc`` and
#: ``body``, the rendered markdown, marked safe there).
HTML_TEMPLATE = TEMPLATE_DIR / "reproduction.html"

VERDICT_MARK = {"reproduced": "**reproduced**", "partly": "**partly**",
                "not reproduced": "**not reproduced**", "not evaluated": "*not evaluated*"}


# --- small formatting helpers --------------------------------------------------------------------


def _g(v, digits: int = 3) -> str:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return "n/a"
    return f"{v:.{digits}g}" if np.isfinite(v) else "n/a"


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def md_table(header: list[str], rows: Iterable[Iterable]) -> str:
    """A markdown pipe table."""
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |",
             "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


# --- sections ------------------------------------------------------------------------------------


def verdict_summary(claims: list[dict]) -> str:
    """One line counting the claims per verdict (reproduced, partly, not reproduced, not
    evaluated); an unknown verdict is counted under its own name."""
    counts = verdict_counts(claims)
    for c in claims:
        if c["verdict"] not in counts:
            counts[c["verdict"]] = sum(d["verdict"] == c["verdict"] for d in claims)
    parts = ", ".join(f"{n} {v}" for v, n in counts.items())
    return f"**Summary:** of {len(claims)} claims, {parts}."


#: Columns of the claims table.
CLAIMS_HEADER = ("#", "claim", "paper", "ours", "verdict")


def claims_rows(claims: list[dict], marked: bool = True) -> list[tuple]:
    """One row per claim, in order: id, claim, what the paper reports, what we get (with
    numbers), verdict (in markdown emphasis where ``marked``, else plain)."""
    return [(c["id"], c["claim"], c["paper"], c["ours"],
             VERDICT_MARK.get(c["verdict"], c["verdict"]) if marked else c["verdict"])
            for c in claims]


def claims_table(claims: list[dict], mixed: Mapping[str, str] | None = None) -> str:
    """Claim, what the paper reports, what we get (with numbers), verdict.

    ``mixed`` (:func:`sandrepro.analysis.consistency.check_runs`): run files of another
    solver or config, allowed into the report; a line above the table and a column name
    them on every claim (each claim may combine any of the runs).
    """
    rows = claims_rows(claims)
    if not mixed:
        return md_table(list(CLAIMS_HEADER), rows)
    odd = ", ".join(f"{case} ({what})" for case, what in sorted(mixed.items()))
    note = (f"**Mixed runs** (allowed by `analysis.allow_mixed`): {odd} were computed with "
            "another solver or config than the other runs.")
    mark = "mixed: " + ", ".join(sorted(mixed))
    return note + "\n\n" + md_table([*CLAIMS_HEADER, "runs"], [(*r, mark) for r in rows])


def thresholds_table(thresholds: Mapping[str, float]) -> str:
    """The claim thresholds in force (:func:`sandrepro.analysis.claims.thresholds`)."""
    return md_table(["threshold", "value"], [(f"`{k}`", _g(v, 4)) for k, v in thresholds.items()])


def _median(ds, var: str, i: int) -> float:
    v = finite_history(ds, var, i)
    return float(np.median(v)) if v.size else float("nan")


def _particle_kinetic_share(ds, i: int) -> float:
    """Case ``i``: the particle's share of the nodes' kinetic energy (particle and rail) at
    the row where KE/IE is largest (nan without those histories): in braking the rail's
    elastic waves, not the particle, carry the kinetic energy there (docs/contact.md)."""
    if not all(v in ds for v in ("kinetic_to_internal", "E_kinetic_particle", "E_kinetic_rail")):
        return float("nan")
    ratio = np.asarray(ds["kinetic_to_internal"].values[i], dtype=float)
    if not np.isfinite(ratio).any():
        return float("nan")
    row = int(np.nanargmax(ratio))
    ke_p = float(ds["E_kinetic_particle"].values[i][row])
    ke_total = ke_p + float(ds["E_kinetic_rail"].values[i][row])
    return ke_p / ke_total if ke_total > 0 else float("nan")


def _last(ds, var: str, i: int) -> float:
    v = finite_history(ds, var, i)
    return float(v[-1]) if v.size else float("nan")


def diagnostics_rows(datasets: Mapping) -> list[tuple]:
    """Per case: study, case, max |energy error|, max and median KE/IE, the share of
    the travel with KE/IE above :data:`QUASI_STATIC_KE_IE`, the particle's share of the
    kinetic energy where KE/IE is largest, max penetration
    into the wheel, particle-rail and fragment-fragment, max overlap particle-rail and
    fragment-fragment beyond the pairs' force-free zeros and the largest of those zeros
    (the overlap taken at hand-overs and pick-ups, mm), the work those zeros took
    (``E_contact_offset``: pick-ups and hand-overs) over the external work at the end,
    travel reached (mm), final fragments, final deleted share, the particle nodes that
    passed through the rail and those that left the model, wall time (s)."""
    rows = []
    for study in sorted(datasets):
        ds = datasets[study]
        if ds is None:
            continue
        for i, name in enumerate(map(str, ds["case"].values)):
            rows.append((
                study, name,
                _g(history_max(ds, "energy_balance_error", i, absolute=True)),
                _g(history_max(ds, "kinetic_to_internal", i)),
                _g(_median(ds, "kinetic_to_internal", i)),
                _g(travel_share_above(ds, "kinetic_to_internal", i, QUASI_STATIC_KE_IE)),
                _g(_particle_kinetic_share(ds, i)),
                _g(history_max(ds, "max_penetration_wheel", i)),
                _g(history_max(ds, "max_penetration_rail", i)),
                _g(history_max(ds, "max_penetration_fragment", i)),
                _g(history_max(ds, "max_overlap_rail", i)),
                _g(history_max(ds, "max_overlap_fragment", i)),
                _g(history_max(ds, "max_contact_offset_rail", i)),
                _g(history_max(ds, "max_contact_offset_fragment", i)),
                _g(_last(ds, "E_contact_offset", i) / _last(ds, "W_external", i)
                   if "E_contact_offset" in ds else float("nan")),
                _g(case_number(ds, "reached_mm", i), 4),
                _g(case_number(ds, "n_fragments_total", i), 4),
                _g(_last(ds, "fraction_deleted", i)),
                _g(case_number(ds, "particle_nodes_in_rail", i), 4),
                _g(case_number(ds, "particle_nodes_off_model", i), 4),
                _g(case_number(ds, "wall_time_s", i)),
            ))
    return rows


def diagnostics_table(datasets: Mapping) -> str:
    rows = diagnostics_rows(datasets)
    if not rows:
        return "No run datasets."
    return md_table(["study", "case", "max energy error (-)", "max KE/IE (-)",
                     "median KE/IE (-)", f"travel share KE/IE > {QUASI_STATIC_KE_IE:g}",
                     "particle share of KE at max KE/IE",
                     "max penetration wheel (mm)", "rail (mm)",
                     "fragment (mm)", "max overlap rail (mm)", "overlap fragment (mm)",
                     "max hand-over zero rail (mm)", "hand-over zero fragment (mm)",
                     "offset work (pick-ups, hand-overs) / external work (end)",
                     "travel reached (mm)", "fragments (end)",
                     "deleted share (end)", "particle nodes in the rail (end)",
                     "particle nodes off the model (end)",
                     "wall time (s)"], rows)


def bounds_section(datasets: Mapping) -> str:
    """Markdown: how many cases meet every model bound, and per bound the cases that meet it
    and those that miss it with their values (cases of one model read one run and count
    under each name) (:func:`sandrepro.analysis.bounds.bound_checks`)."""
    checks = bound_checks(datasets)
    n = len(checks["cases"])
    if n == 0:
        return "No run datasets."
    rows = [(b["text"], f"{len(b['met'])} of {n}",
             "; ".join(f"{c} ({v})" for c, v in b["missed"]) or "none")
            for b in checks["bounds"].values()]
    met = checks["all_met"]
    head = f"{len(met)} of {n} cases meet every bound" + (f": {', '.join(met)}." if met else ".")
    return head + "\n\n" + md_table(["bound", "cases that meet it", "cases that miss it (value)"],
                                     rows)


def mesh_tables(summary_paths: Iterable[str | Path]) -> str:
    """One table per folder of mesh summaries (particles, cases, rail), keys as columns."""
    groups: dict[str, list[dict]] = {}
    for p in sorted(map(Path, summary_paths)):
        data = json.loads(p.read_text())
        if isinstance(data, dict):
            groups.setdefault(p.parent.name, []).append({"name": p.stem, **data})
    if not groups:
        return "No mesh summaries given."
    out = []
    for group, items in groups.items():
        keys: list[str] = []
        for it in items:
            keys += [k for k in it if k not in keys and not isinstance(it[k], (dict, list))]
        has_paper = "paper_n_triangles" in keys and "n_triangles" in keys
        header = keys + (["deviation from paper"] if has_paper else [])
        rows = []
        for it in items:
            row = [_fmt_value(it.get(k, "")) for k in keys]
            if has_paper:
                ours, paper = it.get("n_triangles"), it.get("paper_n_triangles")
                row.append(f"{100 * (ours / paper - 1):+.1f} %" if ours and paper else "")
            rows.append(row)
        out.append(f"**{group}**\n\n" + md_table(header, rows))
    return "\n\n".join(out)


def _fmt_value(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return _g(v, 4)
    return str(v)


# --- run times and convergence (from the run files) ---------------------------------------------

#: Run-file attributes of the run-time table (docs/run_output.md): name -> column header.
RUN_TIME_ATTRIBUTES = {
    "wall_time_s": "wall time (s)",
    "steps": "steps",
    "dt_s": "time step (s)",
    "n_triangles": "particle triangles",
    "n_rail_triangles": "rail triangles",
    "n_cohesive": "cohesive elements",
}


def _attr(attrs: Mapping, name: str) -> float:
    try:
        return float(attrs[name])
    except (KeyError, TypeError, ValueError):
        return float("nan")


def run_attributes(path: str | Path) -> dict:
    """Case name, model (``model_key``, ``model_case``: :func:`sandrepro.io.run_files.
    write_case_run`) and the :data:`RUN_TIME_ATTRIBUTES` of one run file (NaN where absent).

    A run file without a model key (one not written by the workflow) is its own model.
    """
    with xr.open_dataset(path) as ds:
        a = dict(ds.attrs)
    case = str(a.get("case", Path(path).stem))
    return {"case": case, "model_key": str(a.get("model_key", f"file {path}")),
            "model_case": str(a.get("model_case", case)),
            **{k: _attr(a, k) for k in RUN_TIME_ATTRIBUTES}}


#: Column of a Snakemake benchmark file (tab-separated) holding the job's wall time in s.
BENCHMARK_WALL_COLUMN = "s"


def benchmark_wall_s(path: str | Path | None) -> float:
    """Wall time (s) of the job of a Snakemake ``benchmark:`` file (mean over its repeats);
    NaN when there is no such file or it cannot be read."""
    if path is None or not Path(path).is_file():
        return float("nan")
    try:
        header, *rows = Path(path).read_text().splitlines()
        column = header.split("\t").index(BENCHMARK_WALL_COLUMN)
        values = [float(row.split("\t")[column]) for row in rows if row.strip()]
    except (ValueError, IndexError):
        return float("nan")
    return float(np.mean(values)) if values else float("nan")


def _duration(seconds: float) -> str:
    if not np.isfinite(seconds):
        return "n/a"
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds:.0f} s ({seconds / 60:.1f} min)"
    return f"{seconds:.0f} s ({seconds / 3600:.2f} h)"


def build_elapsed_s(stamp: str | Path | None, now: float | None = None) -> float:
    """Seconds from the build stamp (JSON ``{"started": epoch s}``) to ``now``; NaN without."""
    if stamp is None or not Path(stamp).is_file():
        return float("nan")
    try:
        started = float(json.loads(Path(stamp).read_text())["started"])
    except (ValueError, KeyError, TypeError):
        return float("nan")
    return (time.time() if now is None else now) - started


def _run_time_rows(items, run_benchmarks: Mapping) -> tuple[list[tuple], dict, int]:
    """Table rows, totals by group (each model counted once), the number of distinct models
    and the number of runs timed by their benchmark file, by group."""
    rows, total, seen = [], {"cases": 0.0, "extra": 0.0}, set()
    benchmarked = {"cases": 0, "extra": 0}
    for label, path, group in items:
        a = run_attributes(path)
        wall = benchmark_wall_s(run_benchmarks.get(str(path)))
        if np.isfinite(wall):
            benchmarked[group] += 1
        else:
            wall = a["wall_time_s"]
        if np.isfinite(wall) and (group, a["model_key"]) not in seen:
            total[group] += wall
        seen.add((group, a["model_key"]))
        rate = a["steps"] / wall if wall > 0 else float("nan")
        same = a["model_case"] if a["model_case"] != a["case"] else ""
        rows.append((label or a["case"], _g(wall, 4), _g(a["steps"], 6), _g(a["dt_s"]),
                     _g(a["n_triangles"], 6), _g(a["n_rail_triangles"], 6),
                     _g(a["n_cohesive"], 6), _g(rate), same))
    n_models = len({key for group, key in seen if group == "cases"})
    return rows, total, n_models, benchmarked


def run_times_section(
    runs: Iterable[str | Path],
    extra_runs: Mapping[str, str | Path] | None = None,
    build_elapsed: float = float("nan"),
    run_benchmarks: Mapping[str, str | Path] | None = None,
    allow_mixed: bool = False,
) -> str:
    """Wall time, steps, time step and element counts of every run, the totals, the build.

    ``runs`` are the case run files; ``extra_runs`` ``{label: path}`` further runs of the
    build (the convergence variants), listed after them; ``build_elapsed`` the elapsed time
    of the whole build in s (:func:`build_elapsed_s`); ``run_benchmarks`` ``{run file:
    Snakemake benchmark file}`` of the job that ran each run (a case's model run, a
    convergence run): a run's wall time is its benchmark's where that file exists, else the
    run file's ``wall_time_s``. Cases of
    one model (same ``model_key``) show the same run and count once in the totals.
    """
    items = [(None, p, "cases") for p in runs]
    items += [(label, p, "extra") for label, p in (extra_runs or {}).items()]
    rows, total, n_models, benchmarked = _run_time_rows(items, run_benchmarks or {})
    if not rows:
        return "No run files."
    table = md_table(["run"] + list(RUN_TIME_ATTRIBUTES.values()) + ["steps per s",
                                                                     "same run as"], rows)
    n_cases = sum(1 for _, _, g in items if g == "cases")
    n_extra = len(items) - n_cases
    models = f" ({n_models} distinct models, each run once)" if n_models < n_cases else ""
    lines = [f"- {n_cases} case run{'s' * (n_cases != 1)}{models}: "
             f"{_duration(total['cases'])} in all."]
    if benchmarked["cases"]:
        n = benchmarked["cases"]
        lines.append(f"- Wall times of {n} case run{'s' * (n != 1)} from "
                     "the workflow's benchmark files (`results/benchmarks/simulate/`: the "
                     "whole job, set-up included), the others from the run file.")
    if benchmarked["extra"]:
        n = benchmarked["extra"]
        lines.append(f"- Wall times of {n} convergence run{'s' * (n != 1)} from their "
                     "benchmark files (`results/benchmarks/convergence/`), the others from "
                     "the run file.")
    if n_extra:
        lines.append(f"- {n_extra} convergence run{'s' * (n_extra != 1)}: "
                     f"{_duration(total['extra'])}.")
    lines.append(f"- Sum of every run: {_duration(total['cases'] + total['extra'])} "
                 "(one after the other; the workflow runs them in parallel on its cores).")
    lines.append(f"- Whole build, from its start stamp to this report: {_duration(build_elapsed)}.")
    return table + "\n\n" + "\n".join(lines)



def run_summary(path: str | Path, broken_fraction: float = BROKEN_FRACTION) -> dict:
    """Measures of one run file (the raw history, not the study grid).

    Peak mu and its wheel displacement (mu averaged over ``PEAK_WINDOW_MM`` of travel,
    :func:`windowed_mean`), the raw peak, the mean mu over the post-fracture stage (the rows
    from the first with ``fraction_deleted >= broken_fraction`` on; NaN if never reached),
    final fragment count, travel reached, largest |energy balance error| and wall time.
    """
    with xr.open_dataset(path) as ds:
        x = np.asarray(ds["wheel_displacement"].values, dtype=float)
        mu = np.asarray(ds["mu"].values, dtype=float)
        nf = np.asarray(ds["n_fragments"].values, dtype=float) if "n_fragments" in ds else None
        deleted = (np.asarray(ds["fraction_deleted"].values, dtype=float)
                   if "fraction_deleted" in ds else np.zeros_like(mu))
        err = (np.abs(np.asarray(ds["energy_balance_error"].values, dtype=float))
               if "energy_balance_error" in ds else np.array([np.nan]))
        attrs = dict(ds.attrs)
    smooth = windowed_mean(x, mu)
    ok = np.isfinite(smooth)
    i = int(np.argmax(np.where(ok, smooth, -np.inf))) if ok.any() else None
    frags = float(nf[np.isfinite(nf)][-1]) if nf is not None and np.isfinite(nf).any() else (
        _attr(attrs, "final_fragments"))
    return {
        "case": str(attrs.get("case", Path(path).stem)),
        "peak_mu": float(smooth[i]) if i is not None else float("nan"),
        "x_at_peak_mm": float(x[i]) if i is not None else float("nan"),
        "raw_peak_mu": float(np.nanmax(mu)) if np.isfinite(mu).any() else float("nan"),
        "post_fracture_mean_mu": post_fracture_mean(mu, deleted, broken_fraction),
        "final_fragments": frags,
        "reached_mm": float(np.nanmax(x)) if np.isfinite(x).any() else float("nan"),
        "max_energy_error": float(np.nanmax(err)) if np.isfinite(err).any() else float("nan"),
        "wall_time_s": _attr(attrs, "wall_time_s"),
    }


def _settings(overrides: Mapping | None) -> str:
    if not overrides:
        return "as configured"
    return ", ".join(f"`{k}` = {v}" for k, v in overrides.items())


def _change(value: float, base: float) -> float:
    """``value / base - 1``; NaN where the base is zero or either is not finite."""
    if not (np.isfinite(value) and np.isfinite(base)) or base == 0:
        return float("nan")
    return value / base - 1.0


def _pct(v: float) -> str:
    return f"{100 * v:+.1f} %" if np.isfinite(v) else "n/a"


#: Run-summary keys the convergence table compares with the base run.
CONVERGENCE_MEASURES = ("peak_mu", "post_fracture_mean_mu", "final_fragments")


def convergence_case(base_path, variants: Mapping, tolerance: float) -> dict:
    """One case of the convergence study: its table rows and the variants outside the
    tolerance on the peak or the post-fracture mean (``{"rows", "outside", "n"}``)."""
    base = run_summary(base_path)
    rows = [("base", _settings(None), _g(base["peak_mu"]), _g(base["post_fracture_mean_mu"]),
             _g(base["final_fragments"], 4), "", "", "", _g(base["reached_mm"], 4),
             _g(base["max_energy_error"]), "")]
    outside = {}
    for name, v in variants.items():
        r = run_summary(v["path"])
        ch = {k: _change(r[k], base[k]) for k in CONVERGENCE_MEASURES}
        judged = [ch["peak_mu"], ch["post_fracture_mean_mu"]]
        ok = all(np.isfinite(c) and abs(c) <= tolerance for c in judged)
        if not ok:
            outside[name] = ch
        rows.append((name, _settings(v.get("set")), _g(r["peak_mu"]),
                     _g(r["post_fracture_mean_mu"]), _g(r["final_fragments"], 4),
                     _pct(ch["peak_mu"]), _pct(ch["post_fracture_mean_mu"]),
                     _pct(ch["final_fragments"]), _g(r["reached_mm"], 4),
                     _g(r["max_energy_error"]), "yes" if ok else "**no**"))
    return {"rows": rows, "outside": outside, "n": len(variants)}


def convergence_section(convergence: Mapping | None) -> str:
    """Per case, the base run against each variant of the convergence study.

    ``convergence`` is ``{"tolerance": 0.05, "cases": {case: {"base": run file, "variants":
    {name: {"path": run file, "set": {dotted key: value}}}}}}``. A variant is within the
    tolerance when its peak mu (1 mm average) and its post-fracture mean mu both differ from
    the base run's by at most ``tolerance`` (relative); the fragment count is reported.
    """
    if not convergence or not convergence.get("cases"):
        return ("No convergence runs in this build (config `convergence`: cases and at least "
                "one variant).")
    tol = float(convergence.get("tolerance", 0.05))
    header = ["run", "settings", "peak mu (-)", "post-fracture mean mu (-)", "fragments (end)",
              "change of peak", "change of post-fracture mean", "change of fragments",
              "travel reached (mm)", "max energy error (-)", f"within {100 * tol:g} %"]
    parts = []
    n_all = n_out = 0
    for case, c in convergence["cases"].items():
        res = convergence_case(c["base"], c["variants"], tol)
        n_all += res["n"]
        n_out += len(res["outside"])
        line = (f"**`{case}`**: {res['n'] - len(res['outside'])} of {res['n']} variants within "
                f"{100 * tol:g} % of the base run on both the peak and the post-fracture mean")
        if res["outside"]:
            line += " (outside: " + ", ".join(
                f"`{k}` {_pct(v['peak_mu'])} / {_pct(v['post_fracture_mean_mu'])}"
                for k, v in res["outside"].items()) + ")"
        parts.append(line + ".\n\n" + md_table(header, res["rows"]))
    head = (f"Peak: mu averaged over {PEAK_WINDOW_MM:g} mm of travel; post-fracture stage: from "
            f"the row where {100 * BROKEN_FRACTION:g} % of the cohesive elements are deleted to "
            f"the end. {n_all - n_out} of {n_all} variant runs are within {100 * tol:g} % of "
            "their base run on both measures." + ("" if n_out == 0 else
                                        " Where one is not, the numerics move the result by "
                                        "more than the tolerance: a claim resting on a "
                                        "difference smaller than that spread is within "
                                        "numerical spread, not a verdict."))
    return head + "\n\n" + "\n\n".join(parts)


def _relative(path: str | Path, report_dir: str | Path) -> str:
    """``path`` relative to the report's folder, with ``/`` separators (a markdown link)."""
    return os.path.relpath(Path(path), Path(report_dir)).replace(os.sep, "/")


def spread_section(spread: Mapping | None) -> str:
    """The braking spread (:mod:`sandrepro.analysis.spread`): shifts, the largest relative
    ranges and the table; a line saying there are no spread runs without cases."""
    from sandrepro.analysis.spread import spread_table

    cases = (spread or {}).get("cases") or {}
    if not cases:
        return ("No braking spread runs in this build (config `spread.cases`): claims 3, 6 and "
                "8 say \"spread not measured\" and keep their verdicts.")
    shifts = ", ".join(f"{s:+g}" for s in spread.get("shifts_mm", []))

    def largest(measure):
        rel = [c["measures"][measure]["relative_range"] for c in cases.values()]
        rel = [r for r in rel if r is not None]
        return f"{100 * max(rel):.1f} %" if rel else "n/a"

    head = (f"{len(cases)} case{'s' * (len(cases) != 1)}, each run again with `particles.start` "
            f"moved by {shifts} mm. Largest range over mean: peak mu {largest('peak_mu')}, "
            f"post-fracture mean mu {largest('post_fracture_mean_mu')}, final fragment count "
            f"{largest('final_fragments')}.")
    return head + "\n\n" + spread_table(spread)


def figures_section(figures: Mapping[str, str | Path], report_dir: str | Path) -> str:
    """Each figure as a markdown image (path relative to the report) with its caption
    (:mod:`sandrepro.figures.registry`)."""
    parts = []
    for name in sorted(figures):
        path = Path(figures[name])
        caption = FIGURES[name].caption if name in FIGURES else name
        parts.append(f"![{name}]({_relative(path, report_dir)})\n\n{caption}")
    return "\n\n".join(parts) if parts else "No figures given."


def animations_section(animations: Mapping[str, tuple[str | Path, str | Path]],
                       report_dir: str | Path) -> str:
    """Each case's animation beside its adhesion curve: a table of one row per case, the
    images by path relative to the report (embedded in the HTML).

    ``animations`` is ``{case: (animation file, adhesion curve image)}``, in the order shown.
    """
    if not animations:
        return ("No animations in this build (config `analysis.animations` names the cases "
                "to animate).")
    rows = []
    for case, (animation, curve) in animations.items():
        rows.append((f"`{case}`", f"![{case} animation]({_relative(animation, report_dir)})",
                     f"![{case} adhesion curve]({_relative(curve, report_dir)})"))
    return md_table(["case", "animation", "adhesion curve"], rows)


def provenance_section(datasets: Mapping, extra: Mapping | None = None) -> str:
    """Versions, commits and config hashes of the report and of each study dataset."""
    rows = [("report", __version__, git_commit(), (extra or {}).get("config_hash", "unknown"))]
    for study in sorted(datasets):
        ds = datasets[study]
        if ds is None:
            continue
        a = ds.attrs
        rows.append((f"dataset {study}", a.get("sandrepro_version", "?"),
                     a.get("git_commit", "?"), a.get("config_hash", "?")))
        runs = sorted({(str(v), str(c), str(h)) for v, c, h in zip(
            ds["run_sandrepro_version"].values, ds["run_git_commit"].values,
            ds["run_config_hash"].values)}) if "run_git_commit" in ds else []
        for v, c, h in runs:
            rows.append((f"runs of {study}", v, c, h))
    return md_table(["what", "sandrepro", "git commit", "config hash"], rows)


# --- template and HTML ---------------------------------------------------------------------------


def _environment(loader=None) -> jinja2.Environment:
    """Jinja2 environment of the report templates: an undefined field is an error."""
    return jinja2.Environment(loader=loader, undefined=jinja2.StrictUndefined,
                              keep_trailing_newline=True, autoescape=False)


def render(template: str, values: Mapping[str, str]) -> str:
    """Fill the ``{{ name }}`` fields of a Jinja2 template; KeyError naming every field
    without a value (before anything is rendered)."""
    env = _environment()
    missing = sorted(jinja2.meta.find_undeclared_variables(env.parse(template)) - set(values))
    if missing:
        raise KeyError(f"report template fields without a value: {', '.join(missing)}")
    return env.from_string(template).render(**values)


#: Media types of the files the HTML report embeds, by suffix.
MEDIA_TYPES = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml",
               ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
#: Link targets that are not local files (kept as they are in the HTML).
_NOT_LOCAL = re.compile(r"^(#|[a-z][a-z0-9+.-]*:)", flags=re.IGNORECASE)


def data_uri(path: str | Path) -> str:
    """``data:`` URI of an image file (base64), its media type from the suffix
    (:data:`MEDIA_TYPES`); ValueError for another suffix."""
    path = Path(path)
    media = MEDIA_TYPES.get(path.suffix.lower())
    if media is None:
        raise ValueError(f"cannot embed {path}: not one of {', '.join(MEDIA_TYPES)}")
    return f"data:{media};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def slug(text: str, taken: set[str]) -> str:
    """HTML id of a heading: lower case words joined by ``-``, unique among ``taken``
    (which it joins)."""
    base = "-".join(re.findall(r"[a-z0-9]+", text.lower())) or "section"
    name, n = base, 1
    while name in taken:
        n += 1
        name = f"{base}-{n}"
    taken.add(name)
    return name


def _plain(inline) -> str:
    """Text of an inline token (markup dropped)."""
    return "".join(c.content for c in inline.children or () if c.type in ("text", "code_inline"))


def markdown_to_html(text: str, base_dir: str | Path = ".",
                     title: str = "sandrepro reproduction report",
                     template: str | Path | None = None) -> str:
    """A self-contained HTML page of the report's markdown (markdown-it-py, CommonMark with
    tables), laid out by the Jinja2 template ``template`` (default :data:`HTML_TEMPLATE`).

    Every image is embedded as a ``data:`` URI, its file found relative to ``base_dir`` (the
    markdown file's folder); a heading gets an ``id`` and the level 2 and 3 headings make the
    table of contents. A link to a local file is refused (ValueError), so that the page shows
    all it holds when copied alone: the report links nothing but its own sections and the web.
    """
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(text)
    taken: set[str] = set()
    toc = []
    for i, tok in enumerate(tokens):
        if tok.type == "heading_open":
            heading = _plain(tokens[i + 1])
            tok.attrSet("id", slug(heading, taken))
            if tok.tag in ("h2", "h3"):
                toc.append({"level": int(tok.tag[1]), "id": tok.attrGet("id"),
                            "title": heading})
        for child in tok.children or ():
            if child.type == "image":
                src = str(child.attrGet("src"))
                if not _NOT_LOCAL.match(src):
                    # normpath: the report's folder need not exist yet (written after this)
                    child.attrSet("src", data_uri(os.path.normpath(Path(base_dir) / src)))
            elif child.type == "link_open" and not _NOT_LOCAL.match(str(child.attrGet("href"))):
                raise ValueError(f"report links the local file {child.attrGet('href')!r}; "
                                 "embed it or leave it out")
    body = md.renderer.render(tokens, md.options, {})
    template = Path(template or HTML_TEMPLATE)
    env = _environment(jinja2.FileSystemLoader(template.parent))
    env.autoescape = True
    return env.get_template(template.name).render(title=title, toc=toc, body=body)


def write_claims_table(claims: list[dict], path: str | Path) -> None:
    """The claims table as tab-separated text (the Snakemake report's table): the rows of
    :func:`claims_rows`, plain verdicts."""
    rows = [CLAIMS_HEADER, *claims_rows(claims, marked=False)]
    text = "".join("\t".join(str(c).replace("\t", " ").replace("\n", " ") for c in row) + "\n"
                   for row in rows)
    write_text(text, Path(path))


def build_report(
    datasets: Mapping,
    claims: list[dict],
    figures: Mapping[str, str | Path],
    out_md: str | Path,
    out_html: str | Path | None = None,
    mesh_summaries: Iterable[str | Path] = (),
    template: str | Path | None = None,
    thresholds: Mapping[str, float] | None = None,
    config_hash: str = "unknown",
    runs: Iterable[str | Path] = (),
    convergence: Mapping | None = None,
    build_stamp: str | Path | None = None,
    run_benchmarks: Mapping[str, str | Path] | None = None,
    allow_mixed: bool = False,
    animations: Mapping[str, tuple[str | Path, str | Path]] | None = None,
    html_template: str | Path | None = None,
    spread: Mapping | None = None,
) -> str:
    """Write the markdown report (and its HTML) and return the markdown text.

    Parameters
    ----------
    datasets : mapping
        ``{study: xarray.Dataset}`` (:func:`sandrepro.analysis.datasets.study_dataset`).
    claims : list of dict
        :func:`sandrepro.analysis.claims.evaluate_claims` results (or the same read from JSON).
    figures : mapping
        ``{"fig05": path, ...}``; each is linked by its path relative to ``out_md`` in the
        markdown and embedded in the HTML.
    out_md, out_html : path
        Report files; the HTML is self-contained (:func:`markdown_to_html`).
    mesh_summaries : list of path
        Mesh summary JSON files (``results/meshes/**/*.json``).
    template : path, optional
        Jinja2 template of the markdown with ``{{ field }}`` placeholders (default
        :data:`DEFAULT_TEMPLATE`).
    thresholds : mapping, optional
        Claim thresholds in force (default :func:`sandrepro.analysis.claims.thresholds`).
    config_hash : str
        Hash of the config the report was built under.
    runs : list of path
        The case run files (run-time table: attributes ``wall_time_s``, ``steps``, ``dt_s``,
        element counts).
    convergence : mapping, optional
        ``{"tolerance": t, "cases": {case: {"base": run file, "variants": {name: {"path":
        run file, "set": {key: value}}}}}}`` (:func:`convergence_section`).
    build_stamp : path, optional
        JSON ``{"started": epoch s}`` written when the build began (elapsed build time).
    run_benchmarks : mapping, optional
        ``{run file: Snakemake benchmark file of the job that ran it}`` (a case's model run, a
        convergence run); the run-time table takes a run's wall time from it where the file
        exists (:func:`run_times_section`).
    allow_mixed : bool
        Combine ``runs`` of different solver or config hashes, marked in the claims table;
        by default they are refused (:func:`sandrepro.analysis.consistency.check_runs`:
        :class:`~sandrepro.analysis.consistency.MixedRuns`, before anything is written).
    animations : mapping, optional
        ``{case: (animation file, adhesion curve image)}``: shown side by side
        (:func:`animations_section`).
    html_template : path, optional
        Jinja2 template of the HTML page (default :data:`HTML_TEMPLATE`).
    spread : mapping, optional
        The braking spread (:func:`sandrepro.analysis.spread.spread_summary`;
        :func:`spread_section`).
    """
    mixed = check_runs(runs, allow_mixed)
    out_md = Path(out_md)
    text = Path(template or DEFAULT_TEMPLATE).read_text(encoding="utf-8")
    values = {
        "verdict_summary": verdict_summary(claims),
        "claims_table": claims_table(claims, mixed),
        "thresholds_table": thresholds_table(thresholds or default_thresholds()),
        "figures": figures_section(figures, out_md.parent),
        "animations": animations_section(animations or {}, out_md.parent),
        "diagnostics_table": diagnostics_table(datasets),
        "model_bounds": bounds_section(datasets),
        "mesh_tables": mesh_tables(mesh_summaries),
        "provenance": provenance_section(datasets, {"config_hash": config_hash}),
        "convergence": convergence_section(convergence),
        "braking_spread": spread_section(spread),
        "run_times": run_times_section(
            runs,
            {f"convergence: {case} {k}": v["path"]
             for case, c in (convergence or {}).get("cases", {}).items()
             for k, v in c["variants"].items()},
            build_elapsed_s(build_stamp), run_benchmarks),
    }
    md = render(text, values)
    html_page = (markdown_to_html(md, out_md.parent, template=html_template)
                 if out_html is not None else None)
    write_text(md, out_md)
    if html_page is not None:
        write_text(html_page, Path(out_html))
    return md
