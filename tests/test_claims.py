"""The paper's claims: verdicts follow the data (each flips when the data contradict it)."""

import dataclasses
import json

import pytest
from synthetic_runs import case_info, paper_like_specs, write_runs

from sandrepro import claims
from sandrepro.datasets import study_dataset


def build(specs, directory):
    """Study datasets of ``specs`` written under ``directory``."""
    paths = write_runs(specs, directory)
    info = case_info(specs)
    return {study: study_dataset(p, study, case_info=info) for study, p in paths.items()}


def modified(specs, name, **changes):
    """Copy of ``specs`` where the case ``name`` has its curve (or spec) fields changed."""
    out = []
    for s in specs:
        if s.name == name:
            curve_fields = {k: v for k, v in changes.items() if hasattr(s.curve, k)}
            spec_fields = {k: v for k, v in changes.items() if k not in curve_fields}
            s = dataclasses.replace(s, curve=dataclasses.replace(s.curve, **curve_fields),
                                    **spec_fields)
        out.append(s)
    return out


def only(specs, study):
    return [s for s in specs if s.study == study]


@pytest.fixture(scope="module")
def paper_like(tmp_path_factory):
    return build(paper_like_specs(), tmp_path_factory.mktemp("paper_like"))


def test_every_claim_reproduced_on_paper_like_data(paper_like):
    results = claims.evaluate_claims(paper_like)
    assert [r["id"] for r in results] == list(range(1, 10))
    for r in results:
        assert r["verdict"] == claims.REPRODUCED, (r["id"], r["ours"])
        assert set(r) == {"id", "claim", "paper", "ours", "verdict", "numbers"}


def test_claims_are_json_serialisable(paper_like):
    text = json.dumps(claims.evaluate_claims(paper_like), allow_nan=False)
    assert json.loads(text)[1]["numbers"]["monotonic"] is True


def test_claim_2_reproduced_when_peaks_grow_with_size(paper_like):
    r = claims.claim_2(paper_like)
    assert r["verdict"] == claims.REPRODUCED
    peaks = list(r["numbers"]["peaks"].values())
    assert peaks == sorted(peaks)
    assert r["numbers"]["cv_normalised"] < 0.5 * r["numbers"]["cv_raw"]


def test_claim_2_not_reproduced_when_peaks_do_not_grow(tmp_path):
    specs = only(paper_like_specs(), "size")
    # the 2 mm particle now peaks below the 1 mm one (same per-fragment level)
    specs = modified(specs, "size_2.00mm_traction", peak=0.1, n_fragments=80)
    r = claims.claim_2(build(specs, tmp_path))
    assert r["verdict"] == claims.NOT_REPRODUCED
    assert r["numbers"]["monotonic"] is False
    assert "monotonic: no" in r["ours"]


def test_claim_2_not_reproduced_when_normalisation_does_not_converge(tmp_path):
    specs = only(paper_like_specs(), "size")
    for label in ("0.71mm", "1.00mm", "2.00mm"):  # same fragment count: no convergence
        specs = modified(specs, f"size_{label}_traction", n_fragments=100)
    r = claims.claim_2(build(specs, tmp_path))
    assert r["verdict"] == claims.NOT_REPRODUCED
    assert r["numbers"]["monotonic"] is True and r["numbers"]["converge"] is False


# For each claim, one change of the synthetic data that contradicts it.
FLIPS = {
    1: ("size", [("size_1.00mm_traction", {"contact_level": 0.6})]),
    3: ("size", [(f"size_{lb}_braking", {"rise_mm": 44.0, "peak_mm": 58.0})
                 for lb in ("0.71mm", "1.00mm", "2.00mm", "2.80mm")]),
    4: ("size", [(f"size_{lb}_braking", {"peak": 0.004 * n})
                 for lb, n in (("0.71mm", 60), ("1.00mm", 120), ("2.00mm", 480),
                               ("2.80mm", 900))]),
    5: ("shape", [("shape_4to1_traction", {"peak": 0.3})]),
    6: ("shape", [("shape_3to1_braking", {"peak": 0.02}), ("shape_4to1_braking",
                                                            {"peak": 0.021})]),
    7: ("number", [("number_case3_traction", {"peak": 1.2})]),
    8: ("number", [("number_case1_braking", {"end_level": 0.5})]),
    9: ("size", [(f"size_{lb}_traction", {"ahead_fraction": 0.9})
                 for lb in ("0.71mm", "1.00mm", "2.00mm")]),
}


@pytest.mark.parametrize("cid", sorted(FLIPS))
def test_claim_not_reproduced_when_data_contradict_it(cid, tmp_path, paper_like):
    study, changes = FLIPS[cid]
    specs = only(paper_like_specs(), study)
    for name, kw in changes:
        specs = modified(specs, name, **kw)
    data = {**paper_like, study: build(specs, tmp_path)[study]}
    before = claims.CLAIM_FUNCTIONS[cid](paper_like)
    after = claims.CLAIM_FUNCTIONS[cid](data)
    assert before["verdict"] == claims.REPRODUCED
    assert after["verdict"] == claims.NOT_REPRODUCED, after["ours"]
    assert after["ours"] != before["ours"]


def test_claim_3_reports_which_part_fails(tmp_path):
    specs = only(paper_like_specs(), "size")
    # big braking particles plateau as early as small ones: part (b) fails, (a), (c) hold
    for lb in ("2.00mm", "2.80mm"):
        specs = modified(specs, f"size_{lb}_braking", peak_mm=80.0, end_level=0.95)
    r = claims.claim_3(build(specs, tmp_path))
    assert r["verdict"] == claims.NOT_REPRODUCED
    assert r["numbers"]["parts"] == {"a_rise_later": True, "b_small_plateau_early": False,
                                     "c_normalised_overlap": True}


def test_missing_case_gives_not_evaluated(paper_like):
    no_shape = {k: v for k, v in paper_like.items() if k != "shape"}
    for cid in (5, 6):
        r = claims.CLAIM_FUNCTIONS[cid](no_shape)
        assert r["verdict"] == claims.NOT_EVALUATED
        assert "shape" in r["numbers"]["reason"]
        assert r["ours"].startswith("not evaluated")
    size = paper_like["size"]
    keep = [i for i, c in enumerate(size.case.values) if c != "size_2.00mm_traction"]
    fewer = {**paper_like, "size": size.isel(case=keep)}
    r = claims.claim_2(fewer)
    assert r["verdict"] == claims.NOT_EVALUATED
    assert "at least 3" in r["numbers"]["reason"]
    # nothing at all: every claim is "not evaluated", none fails
    assert {r["verdict"] for r in claims.evaluate_claims({})} == {claims.NOT_EVALUATED}


def test_unfinished_run_gives_not_evaluated(tmp_path, paper_like):
    specs = modified(only(paper_like_specs(), "number"), "number_case2_braking",
                     reach_mm=70.0)
    r = claims.claim_8({**paper_like, "number": build(specs, tmp_path)["number"]})
    # case1 and case3 remain: still evaluated, but on the complete cases only
    assert "case2" not in r["numbers"]["end_level"]
    specs = modified(specs, "number_case3_braking", reach_mm=70.0)
    r = claims.claim_8({**paper_like, "number": build(specs, tmp_path / "b")["number"]})
    assert r["verdict"] == claims.NOT_EVALUATED
    assert "unfinished" in r["numbers"]["reason"]


def test_thresholds_are_arguments(paper_like):
    spread = claims.claim_5(paper_like)["numbers"]["spread"]
    assert claims.claim_5(paper_like, tolerance=spread * 1.01)["verdict"] == claims.REPRODUCED
    assert claims.claim_5(paper_like, tolerance=spread * 0.99)["verdict"] == (
        claims.NOT_REPRODUCED)
    r = claims.evaluate_claims(paper_like, options={4: {"min_ratio": 10.0}})
    assert r[3]["verdict"] == claims.NOT_REPRODUCED
    assert set(claims.thresholds()) >= {"NEGLIGIBLE_RATIO", "SPREAD_TOLERANCE"}
