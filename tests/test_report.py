"""The reproduction report: every number and verdict in it comes from the data."""

import base64
import dataclasses
import json
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from synthetic_runs import Curve, RunSpec, case_info, paper_like_specs, write_run, write_runs

from sandrepro.analysis import claims, report
from sandrepro.analysis.datasets import study_dataset
from sandrepro.figures.registry import FIGURES as REGISTRY


def _build(specs, directory: Path, figures=None, mesh=(), **kw):
    paths = write_runs(specs, directory / "runs")
    info = case_info(specs)
    sets = {s: study_dataset(p, s, case_info=info) for s, p in paths.items()}
    runs = [p for ps in paths.values() for p in ps]
    md = report.build_report(
        sets, claims.evaluate_claims(sets, runs=runs), figures or {},
        directory / "report" / "r.md", directory / "report" / "r.html", mesh_summaries=mesh,
        config_hash="cfg42", runs=runs, **kw,
    )
    return md, sets


def _change(specs, name, **curve):
    return [dataclasses.replace(s, curve=dataclasses.replace(s.curve, **curve))
            if s.name == name else s for s in specs]


def _claim_row(md: str, cid: int) -> str:
    return next(line for line in md.splitlines() if line.startswith(f"| {cid} |"))


@pytest.mark.slow
def test_report_numbers_come_from_data(tmp_path):
    specs = paper_like_specs()
    md_a, sets_a = _build(specs, tmp_path / "a")
    # the claims take the peak of mu averaged over 1 mm (claims.smoothed)
    peak_a = float(claims.smoothed(sets_a["size"]).sel(case="size_2.00mm_traction").max())
    # a different 2 mm traction peak: the claim 2 row must show the new number
    changed = _change(specs, "size_2.00mm_traction", peak=0.9)
    md_b, sets_b = _build(changed, tmp_path / "b")
    peak_b = float(claims.smoothed(sets_b["size"]).sel(case="size_2.00mm_traction").max())
    row_a, row_b = _claim_row(md_a, 2), _claim_row(md_b, 2)
    assert f"{peak_a:.3g}" in row_a and f"{peak_b:.3g}" in row_b
    assert f"{peak_a:.3g}" not in row_b
    # and a verdict that the data contradict changes in the report
    flipped = _change(specs, "size_1.00mm_braking", peak=0.5)
    md_c, _ = _build(flipped, tmp_path / "c")
    assert "**reproduced**" in row_a
    assert "**not reproduced**" in _claim_row(md_c, 4)
    assert "of 9 claims, 9 reproduced, 0 partly, 0 not reproduced, 0 not evaluated." in md_a
    assert "of 9 claims, 9 reproduced" not in md_c


def test_report_renders_partly_and_counts_it(tmp_path):
    # the 2 mm traction peak below the 1 mm one: claim 2 holds only in part
    specs = _change(paper_like_specs(), "size_2.00mm_traction", peak=0.05, n_fragments=40)
    md, _ = _build(specs, tmp_path)
    assert "| **partly** |" in _claim_row(md, 2)
    assert "of 9 claims, 8 reproduced, 1 partly, 0 not reproduced, 0 not evaluated." in md
    html = (tmp_path / "report" / "r.html").read_text()
    assert "<strong>partly</strong>" in html


def test_diagnostics_table_from_the_runs(tmp_path):
    specs = [dataclasses.replace(s, energy_error=0.0371, wall_time_s=987.0, kinetic_ratio=0.08,
                                 nodes_out=(3, 17))
             if s.name == "size_1.00mm_braking" else s for s in paper_like_specs()]
    md, _ = _build(specs, tmp_path)
    row = next(line for line in md.splitlines() if "| size_1.00mm_braking |" in line)
    assert "| 0.0371 |" in row and "| 987 |" in row
    # particle nodes through the rail and thrown off the model, apart, before the wall time
    assert "| particle nodes in the rail (end) | particle nodes off the model (end) |" in md
    assert "| 3 | 17 | 987 |" in row
    # KE/IE 0.08 all along: max, median, the whole travel above the 0.05 bound, and the
    # particle's share of the nodes' kinetic energy where KE/IE is largest (0.25 by design)
    assert "| 0.08 | 0.08 | 1 | 0.25 |" in row
    assert "| particle share of KE at max KE/IE |" in md
    other = next(line for line in md.splitlines() if "| size_1.00mm_traction |" in line)
    assert "| 0.02 | 0.02 | 0 | 0.25 |" in other
    assert md.count("| size |") == 7 and md.count("| number |") == 6
    # the overlap a pair takes as its zero (hand-over, pick-up) has columns of its own
    assert "| max hand-over zero rail (mm) | hand-over zero fragment (mm) |" in md
    # the pick-up device's work over the external work at the end: 1.21 / 132 mJ in the
    # synthetic run (0.011 x over 11 + 1.1 x at x = 110 mm)
    assert "offset work (pick-ups, hand-overs) / external work (end)" in md
    assert f"| {0.011 * 110 / (11 + 1.1 * 110):.3g} |" in row


def _png(path: Path, payload: bytes) -> Path:
    """A small file with a PNG signature (the report embeds bytes; it does not decode them)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + payload)
    return path


class _Page(HTMLParser):
    """The ``img`` sources, every ``src``/``href``, the ids of h2/h3 headings, the ToC links
    and the cells of every table row of an HTML page."""

    def __init__(self):
        super().__init__()
        self.imgs, self.refs, self.headings, self.toc, self.rows = [], [], [], [], []
        self._in_nav = self._cell = False
        self._row: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.refs += [v for k, v in attrs if k in ("src", "href")]
        if tag == "img":
            self.imgs.append(a["src"])
        elif tag in ("h2", "h3"):
            self.headings.append(a.get("id"))
        elif tag == "nav":
            self._in_nav = True
        elif tag == "a" and self._in_nav:
            self.toc.append(a["href"])
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._row.append("")
            self._cell = True

    def handle_endtag(self, tag):
        if tag == "nav":
            self._in_nav = False
        elif tag in ("td", "th"):
            self._cell = False
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None

    def handle_data(self, data):
        if self._cell:
            self._row[-1] += data


def _page(html: str) -> _Page:
    page = _Page()
    page.feed(html)
    return page


def test_report_links_figures_by_relative_path_and_embeds_them_in_the_html(tmp_path):
    fig = _png(tmp_path / "results" / "figures" / "fig05.png", b"fig05 bytes")
    md, _ = _build(paper_like_specs(), tmp_path, figures={"fig05": fig})
    link = re.search(r"!\[fig05\]\(([^)]+)\)", md).group(1)
    assert not Path(link).is_absolute()
    assert (tmp_path / "report" / link).resolve() == fig.resolve()
    html = (tmp_path / "report" / "r.html").read_text()
    (src,) = _page(html).imgs
    assert src == "data:image/png;base64," + base64.b64encode(fig.read_bytes()).decode()
    assert link not in html
    assert REGISTRY["fig05"].caption in html  # the caption of the registry's .rst file


def test_html_report_shows_everything_when_copied_alone(tmp_path):
    figures = {n: _png(tmp_path / "results" / "figures" / f"{n}.png", n.encode())
               for n in ("fig05", "fig11")}
    gif = tmp_path / "results" / "animations" / "size_1.00mm_traction.gif"
    gif.parent.mkdir(parents=True)
    gif.write_bytes(b"GIF89a animation")
    curve = _png(tmp_path / "results" / "figures" / "curves" / "size_1.00mm_traction.png",
                 b"curve")
    _build(paper_like_specs(), tmp_path, figures=figures,
           animations={"size_1.00mm_traction": (gif, curve)})
    alone = tmp_path / "elsewhere"
    alone.mkdir()
    shutil.copy(tmp_path / "report" / "r.html", alone / "r.html")
    page = _page((alone / "r.html").read_text())
    expected = sorted(base64.b64encode(p.read_bytes()).decode()
                      for p in (*figures.values(), gif, curve))
    assert sorted(src.split(",", 1)[1] for src in page.imgs) == expected
    assert all(src.startswith(("data:image/png;base64,", "data:image/gif;base64,"))
               for src in page.imgs)
    # nothing else on the page points to a file: only its own sections
    assert page.refs and all(ref.startswith("#") or ref.startswith("data:") for ref in page.refs)
    # the animation and the case's adhesion curve in one table row, side by side
    row = next(r for r in page.rows if r and r[0] == "size_1.00mm_traction")
    assert len(row) == 3


def test_html_report_has_a_table_of_contents_entry_per_section(tmp_path):
    _build(paper_like_specs(), tmp_path)
    md = (tmp_path / "report" / "r.md").read_text()
    page = _page((tmp_path / "report" / "r.html").read_text())
    sections = re.findall(r"^#{2,3} (.+)$", md, flags=re.MULTILINE)
    assert len(page.headings) == len(sections) >= 9
    assert None not in page.headings and len(set(page.headings)) == len(page.headings)
    assert page.toc == [f"#{h}" for h in page.headings]
    assert "claims" in page.headings[0] and "animations" in page.headings


def test_claims_table_rows_equal_the_claims(tmp_path):
    specs = _change(paper_like_specs(), "size_2.00mm_traction", peak=0.05, n_fragments=40)
    paths = write_runs(specs, tmp_path / "runs")
    sets = {s: study_dataset(p, s, case_info=case_info(specs)) for s, p in paths.items()}
    runs = [p for ps in paths.values() for p in ps]
    evaluated = claims.evaluate_claims(sets, runs=runs)
    report.build_report(sets, evaluated, {}, tmp_path / "r.md", tmp_path / "r.html", runs=runs)
    expected = [[str(c["id"]), c["claim"], c["paper"], c["ours"], c["verdict"]]
                for c in evaluated]
    assert {c["verdict"] for c in evaluated} >= {"reproduced", "partly"}
    rows = _page((tmp_path / "r.html").read_text()).rows
    start = rows.index(list(report.CLAIMS_HEADER))
    # the HTML drops the markdown code marks, the JSON keeps them
    plain = [[cell.replace("`", "") for cell in row] for row in expected]
    assert rows[start + 1:start + 1 + len(expected)] == plain
    # the table of Snakemake's report: the same rows
    report.write_claims_table(evaluated, tmp_path / "claims.tsv")
    lines = (tmp_path / "claims.tsv").read_text().splitlines()
    assert [line.split("\t") for line in lines] == [list(report.CLAIMS_HEADER), *expected]


def test_html_refuses_a_link_to_a_local_file(tmp_path):
    with pytest.raises(ValueError, match="local file 'notes.txt'"):
        report.markdown_to_html("# T\n\nsee [notes](notes.txt)\n", tmp_path)
    page = report.markdown_to_html("# T\n\n[paper](https://doi.org/x) [up](#t)\n", tmp_path)
    assert 'href="https://doi.org/x"' in page and 'href="#t"' in page
    with pytest.raises(FileNotFoundError):
        report.markdown_to_html("![f](missing.png)\n", tmp_path)


def test_mesh_tables_from_summaries(tmp_path):
    d = tmp_path / "meshes" / "particles"
    d.mkdir(parents=True)
    (d / "circle_1.00mm.json").write_text(json.dumps(
        {"particle": "circle_1.00mm", "n_triangles": 183, "n_cohesive": 255,
         "paper_n_triangles": 179}))
    md, _ = _build([s for s in paper_like_specs() if s.study == "size"], tmp_path,
                   mesh=[d / "circle_1.00mm.json"])
    row = next(line for line in md.splitlines() if "| circle_1.00mm |" in line)
    assert "| 183 |" in row and "| 179 |" in row and "+2.2 %" in row


def test_report_provenance_and_not_evaluated(tmp_path):
    md, _ = _build([s for s in paper_like_specs() if s.study == "size"], tmp_path)
    assert "cfg42" in md and "cafe0001" in md and "0123abc" in md
    assert "*not evaluated*" in _claim_row(md, 5)
    assert "no 'shape' study dataset" in _claim_row(md, 5)


def test_template_fields_must_all_be_filled():
    with pytest.raises(KeyError, match="claims_table"):
        report.render("x {{claims_table}} {{figures}}", {"figures": ""})
    assert report.render("a {{ b }} c", {"b": "B"}) == "a B c"


def test_template_holds_no_result_numbers():
    text = report.DEFAULT_TEMPLATE.read_text()
    body = text.split("\n", 3)[3]  # after the title and citation lines
    assert not re.search(r"\d", body), "numbers belong in the data, not in the template"
    fields = set(re.findall(r"\{\{\s*(\w+)\s*\}\}", text))
    assert fields == {"verdict_summary", "claims_table", "thresholds_table", "figures",
                      "animations", "diagnostics_table", "mesh_tables", "provenance",
                      "convergence", "braking_spread", "run_times", "model_bounds"}


def test_markdown_to_html_renders_tables_emphasis_and_heading_ids(tmp_path):
    _png(tmp_path / "p.png", b"p")
    page = report.markdown_to_html("# T\n\n## A b\n\npara *em* **b** `c`\n\n| a | b |\n"
                                   "| --- | --- |\n| 1 \\| 2 | 3 |\n\n- x\n- y\n\n"
                                   "## A b\n\n![f](p.png)\n", tmp_path)
    assert '<h1 id="t">T</h1>' in page
    assert '<h2 id="a-b">A b</h2>' in page and '<h2 id="a-b-2">A b</h2>' in page
    assert "<em>em</em>" in page and "<strong>b</strong>" in page and "<code>c</code>" in page
    assert "<td>1 | 2</td>" in page and "<td>3</td>" in page
    assert "<li>x</li>" in page and "<li>y</li>" in page
    assert '<img src="data:image/png;base64,' in page and 'alt="f"' in page
    assert _page(page).toc == ["#a-b", "#a-b-2"]


def _with_attrs(path: Path, **attrs) -> Path:
    """Rewrite a run file with more global attributes."""
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    ds.attrs.update(attrs)
    ds.to_netcdf(path, engine="netcdf4")
    return path


def test_run_times_section_lists_every_run_and_the_totals(tmp_path):
    specs = [dataclasses.replace(s, wall_time_s=100.0 + i) for i, s in
             enumerate(paper_like_specs())]
    paths = write_runs(specs, tmp_path / "runs")
    runs = [p for ps in paths.values() for p in ps]
    _with_attrs(runs[0], steps=432943, dt_s=1.42e-8, n_rail_triangles=11345)
    stamp = tmp_path / "build_start.json"
    stamp.write_text(json.dumps({"started": 1000.0}))
    assert report.build_elapsed_s(stamp, now=1125.0) == pytest.approx(125.0)
    assert np.isnan(report.build_elapsed_s(tmp_path / "missing.json"))
    text = report.run_times_section(runs, build_elapsed=125.0)
    first = next(line for line in text.splitlines() if line.startswith(f"| {specs[0].name} |"))
    assert "| 100 | 432943 | 1.42e-08 | 24 | 11345 | 36 | 4.33e+03 |" in first
    assert text.count("| n/a |") >= len(runs) - 1  # the others have no steps
    total = sum(100.0 + i for i in range(len(specs)))
    assert f"- {len(specs)} case runs: {total:.0f} s ({total / 60:.1f} min) in all." in text
    assert "Whole build, from its start stamp to this report: 125 s (2.1 min)." in text
    with_extra = report.run_times_section(runs, {"convergence: half_speed": runs[1]})
    assert "| convergence: half_speed | 101 |" in with_extra
    assert "- 1 convergence run: 101 s." in with_extra
    assert f"Sum of every run: {total + 101:.0f} s" in with_extra
    # a convergence run's time from its benchmark file where there is one
    bench = tmp_path / "half_speed.tsv"
    bench.write_text("s\th:m:s\tmax_rss\n73.5\t0:01:13\t400.0\n")
    variant = tmp_path / "convergence" / "half_speed.nc"
    variant.parent.mkdir()
    shutil.copy(runs[1], variant)
    timed = report.run_times_section(runs, {"convergence: half_speed": variant},
                                     run_benchmarks={str(variant): bench})
    assert "| convergence: half_speed | 73.5 |" in timed and "- 1 convergence run: 73.5 s." in timed
    assert "Wall times of 1 convergence run from their benchmark files" in timed
    assert "Wall times of 1 case run" not in timed
    assert f"- {len(specs)} case runs: {total:.0f} s" in timed


def test_convergence_section_from_the_run_files(tmp_path):
    """Changes of the 1-mm peak and the post-fracture mean against the base, the 5 % verdict."""
    base = RunSpec("size", "0.71mm", "traction", Curve(peak=0.10, peak_mm=70.0))
    half = dataclasses.replace(base, curve=Curve(peak=0.11, peak_mm=74.0), wall_time_s=246.0)
    fine = dataclasses.replace(base, curve=Curve(peak=0.1002, peak_mm=70.0, n_fragments=90),
                               energy_error=0.152)
    p0 = write_run(base, tmp_path / "base.nc")
    p1 = write_run(half, tmp_path / "half_speed.nc", seed=1)
    p2 = write_run(fine, tmp_path / "fine_rail.nc", seed=2)
    conv = {"tolerance": 0.05, "cases": {base.name: {"base": p0, "variants": {
        "half_speed": {"path": p1, "set": {"simulation.wheel_speed": 10000.0}},
        "fine_rail": {"path": p2, "set": {"rail.fine_size": 0.05}}}}}}
    text = report.convergence_section(conv)
    rows = {line.split("|")[1].strip(): line for line in text.splitlines()
            if line.startswith("| ") and not line.startswith("| run")}
    s0, s1, s2 = (report.run_summary(p) for p in (p0, p1, p2))
    assert s0["x_at_peak_mm"] == pytest.approx(70.0, abs=0.5)
    assert s1["peak_mu"] == pytest.approx(0.11, rel=0.02)  # averaged over 1 mm
    assert s1["peak_mu"] <= s1["raw_peak_mu"]
    change = 100 * (s1["peak_mu"] / s0["peak_mu"] - 1)
    assert change > 5.0
    assert f"| {change:+.1f} % |" in rows["half_speed"] and "| **no** |" in rows["half_speed"]
    post = 100 * (s2["post_fracture_mean_mu"] / s0["post_fracture_mean_mu"] - 1)
    assert abs(post) <= 5.0 and f"| {post:+.1f} % |" in rows["fine_rail"]
    assert "`simulation.wheel_speed` = 10000.0" in rows["half_speed"]
    assert "| 100 |" in rows["base"] and "| 90 |" in rows["fine_rail"]
    assert "| 0.152 |" in rows["fine_rail"]  # its largest balance error, next to its peak
    assert "1 of 2 variants within 5 %" in text and "`half_speed`" in text
    assert "No convergence runs" in report.convergence_section(None)
    # in the report
    md, _ = _build([s for s in paper_like_specs() if s.study == "size"], tmp_path / "r",
                   convergence=conv)
    section = md.split("## Convergence", 1)[1].split("\n## ", 1)[0]
    assert "half_speed" in section and f"{change:+.1f} %" in section
    times = md.split("## Run times", 1)[1].split("\n## ", 1)[0]
    assert f"| convergence: {base.name} fine_rail |" in times
    assert "- 2 convergence runs:" in times


def test_windowed_mean_averages_over_the_window():
    """A mean over +-0.5 mm of each row: a one-row spike of 1 on rows 0.25 mm apart is 1/5
    (rows exactly half a window away count, also on a grid that binary cannot hold exactly)."""
    x = np.arange(0.0, 10.01, 0.25)
    y = np.zeros_like(x)
    y[20] = 1.0
    m = claims.windowed_mean(x, y, 1.0)
    assert m[20] == pytest.approx(0.2)  # rows 4.5, 4.75, 5, 5.25, 5.5
    assert m[0] == pytest.approx(0.0) and m[-1] == pytest.approx(0.0)
    assert claims.windowed_mean(x, np.ones_like(x), 1.0) == pytest.approx(np.ones_like(x))
    x = np.round(np.arange(0.0, 2.001, 0.1), 12)  # 0.1 mm rows, window 0.2 mm: three rows
    y = np.zeros_like(x)
    y[7] = 1.0
    assert claims.windowed_mean(x, y, 0.2)[7] == pytest.approx(1.0 / 3.0, rel=1e-12)


def test_particle_kinetic_share_is_taken_at_the_row_of_largest_ke_ie():
    # two cases over four rows; KE/IE peaks at row 2 (case 0) and row 1 (case 1), where the
    # particle holds 1 of 4 and 9 of 10 mJ; elsewhere its share is 0.5; NaN rows (a run
    # that stopped) do not count
    ds = xr.Dataset({
        "kinetic_to_internal": (("case", "time"), [[0.01, 0.02, 0.09, 0.03],
                                                   [0.01, 0.07, 0.02, np.nan]]),
        "E_kinetic_particle": (("case", "time"), [[1.0, 1.0, 1.0, 1.0], [1.0, 9.0, 1.0, np.nan]]),
        "E_kinetic_rail": (("case", "time"), [[1.0, 1.0, 3.0, 1.0], [1.0, 1.0, 1.0, np.nan]]),
    })
    assert report._particle_kinetic_share(ds, 0) == pytest.approx(0.25, rel=1e-12)
    assert report._particle_kinetic_share(ds, 1) == pytest.approx(0.9, rel=1e-12)
    assert np.isnan(report._particle_kinetic_share(ds.drop_vars("E_kinetic_rail"), 0))
