"""The reproduction report: every number and verdict in it comes from the data."""

import dataclasses
import json
import re
from pathlib import Path

import pytest
from synthetic_runs import case_info, paper_like_specs, write_runs

from sandrepro import claims, report
from sandrepro.datasets import study_dataset

ROOT = Path(__file__).resolve().parents[1]


def _build(specs, directory: Path, figures=None, mesh=()):
    paths = write_runs(specs, directory / "runs")
    info = case_info(specs)
    sets = {s: study_dataset(p, s, case_info=info) for s, p in paths.items()}
    md = report.build_report(
        sets, claims.evaluate_claims(sets), figures or {}, directory / "report" / "r.md",
        directory / "report" / "r.html", mesh_summaries=mesh, config_hash="cfg42",
    )
    return md, sets


def _change(specs, name, **curve):
    return [dataclasses.replace(s, curve=dataclasses.replace(s.curve, **curve))
            if s.name == name else s for s in specs]


def _claim_row(md: str, cid: int) -> str:
    return next(line for line in md.splitlines() if line.startswith(f"| {cid} |"))


def test_report_numbers_come_from_data(tmp_path):
    specs = paper_like_specs()
    md_a, sets_a = _build(specs, tmp_path / "a")
    peak_a = float(sets_a["size"].mu.sel(case="size_2.00mm_traction").max())
    # a different 2 mm traction peak: the claim 2 row must show the new number
    changed = _change(specs, "size_2.00mm_traction", peak=0.9)
    md_b, sets_b = _build(changed, tmp_path / "b")
    peak_b = float(sets_b["size"].mu.sel(case="size_2.00mm_traction").max())
    row_a, row_b = _claim_row(md_a, 2), _claim_row(md_b, 2)
    assert f"{peak_a:.3g}" in row_a and f"{peak_b:.3g}" in row_b
    assert f"{peak_a:.3g}" not in row_b
    # and a verdict that the data contradict changes in the report
    flipped = _change(specs, "size_2.00mm_traction", peak=0.05, n_fragments=40)
    md_c, _ = _build(flipped, tmp_path / "c")
    assert "**reproduced**" in row_a
    assert "**not reproduced**" in _claim_row(md_c, 2)
    assert md_c.count("**not reproduced**") >= 1
    assert "of 9 claims, 9 reproduced" in md_a
    assert "of 9 claims, 9 reproduced" not in md_c


def test_diagnostics_table_from_the_runs(tmp_path):
    specs = [dataclasses.replace(s, energy_error=0.0371, wall_time_s=987.0)
             if s.name == "size_1.00mm_braking" else s for s in paper_like_specs()]
    md, _ = _build(specs, tmp_path)
    row = next(line for line in md.splitlines() if "| size_1.00mm_braking |" in line)
    assert "| 0.0371 |" in row and "| 987 |" in row
    assert md.count("| size |") == 7 and md.count("| number |") == 6


def test_report_embeds_figures_by_relative_path(tmp_path):
    fig = tmp_path / "results" / "figures" / "fig05.png"
    fig.parent.mkdir(parents=True)
    fig.write_bytes(b"\x89PNG\r\n\x1a\n")
    md, _ = _build(paper_like_specs(), tmp_path, figures={"fig05": fig})
    link = re.search(r"!\[fig05\]\(([^)]+)\)", md).group(1)
    assert not Path(link).is_absolute()
    assert (tmp_path / "report" / link).resolve() == fig.resolve()
    html = (tmp_path / "report" / "r.html").read_text()
    assert f'src="{link}"' in html
    assert "<table>" in html and "<h1>" in html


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
    text = (ROOT / "report" / "template.md").read_text()
    body = text.split("\n", 3)[3]  # after the title and citation lines
    assert not re.search(r"\d", body), "numbers belong in the data, not in the template"
    fields = set(re.findall(r"\{\{\s*(\w+)\s*\}\}", text))
    assert fields == {"verdict_summary", "claims_table", "thresholds_table", "figures",
                      "diagnostics_table", "mesh_tables", "provenance"}


def test_simple_markdown_converter():
    html = report._simple_markdown("# T\n\npara *em* **b** `c`\n\n| a | b |\n| --- | --- |\n"
                                   "| 1 \\| 2 | 3 |\n\n- x\n- y\n\n![f](p.png)\n")
    assert "<h1>T</h1>" in html
    assert "<em>em</em>" in html and "<strong>b</strong>" in html and "<code>c</code>" in html
    assert "<td>1 | 2</td><td>3</td>" in html
    assert "<ul><li>x</li><li>y</li></ul>" in html
    assert '<img src="p.png" alt="f">' in html
