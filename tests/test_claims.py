"""The paper's claims: verdicts follow the data (each flips when the data contradict it)."""

import dataclasses
import json

import numpy as np
import pytest
import xarray as xr
from synthetic_runs import case_info, paper_like_specs, write_runs

from sandrepro.analysis import claims as claims
from sandrepro.analysis.datasets import read_case, study_dataset


def build(specs, directory):
    """Study datasets of ``specs`` written under ``directory``, and the run files by case."""
    paths = write_runs(specs, directory)
    info = case_info(specs)
    sets = {study: study_dataset(p, study, case_info=info) for study, p in paths.items()}
    runs = {p.stem: p for ps in paths.values() for p in ps}
    return sets, runs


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
def paper_like_all(tmp_path_factory):
    return build(paper_like_specs(), tmp_path_factory.mktemp("paper_like"))


@pytest.fixture(scope="module")
def paper_like(paper_like_all):
    return paper_like_all[0]


@pytest.fixture(scope="module")
def paper_runs(paper_like_all):
    return paper_like_all[1]


def with_study(paper_like, specs, tmp_path, study):
    """The paper-like datasets with ``study`` rebuilt from ``specs``."""
    return {**paper_like, study: build(specs, tmp_path)[0][study]}


def test_every_claim_reproduced_on_paper_like_data(paper_like, paper_runs):
    results = claims.evaluate_claims(paper_like, runs=paper_runs)
    assert [r["id"] for r in results] == list(range(1, 10))
    for r in results:
        assert r["verdict"] == claims.REPRODUCED, (r["id"], r["ours"])
        assert set(r) == {"id", "claim", "paper", "ours", "verdict", "numbers"}
    assert claims.verdict_counts(results) == {
        claims.REPRODUCED: 9, claims.PARTLY: 0, claims.NOT_REPRODUCED: 0,
        claims.NOT_EVALUATED: 0}


def test_claims_are_json_serialisable(paper_like, paper_runs):
    text = json.dumps(claims.evaluate_claims(paper_like, runs=list(paper_runs.values())),
                      allow_nan=False)
    data = json.loads(text)
    assert data[1]["numbers"]["monotonic"] is True
    assert data[8]["verdict"] == claims.REPRODUCED  # run files given as a list


def test_claim_2_reproduced_when_peaks_grow_with_size(paper_like):
    r = claims.claim_2(paper_like)
    assert r["verdict"] == claims.REPRODUCED
    peaks = list(r["numbers"]["peaks"].values())
    assert peaks == sorted(peaks)
    assert r["numbers"]["cv_normalised"] < 0.5 * r["numbers"]["cv_raw"]


def test_claim_2_partly_when_peaks_do_not_grow(tmp_path):
    specs = only(paper_like_specs(), "size")
    # the 2 mm particle now peaks below the 1 mm one (the normalised peaks still converge)
    specs = modified(specs, "size_2.00mm_traction", peak=0.1, n_fragments=100)
    r = claims.claim_2(build(specs, tmp_path)[0])
    assert r["numbers"]["parts"] == {"a_peaks_rise_with_size": False,
                                     "b_normalised_converge": True}
    assert r["verdict"] == claims.PARTLY
    assert "monotonic: no" in r["ours"]


def test_claim_2_partly_when_normalisation_does_not_converge(tmp_path):
    specs = only(paper_like_specs(), "size")
    for label in ("0.71mm", "1.00mm", "2.00mm"):  # same fragment count: no convergence
        specs = modified(specs, f"size_{label}_traction", n_fragments=100)
    r = claims.claim_2(build(specs, tmp_path)[0])
    assert r["verdict"] == claims.PARTLY
    assert r["numbers"]["monotonic"] is True and r["numbers"]["converge"] is False


def test_claim_2_not_reproduced_when_neither_part_holds(tmp_path):
    specs = only(paper_like_specs(), "size")
    # peaks fall with size and the fragment counts do not level them
    for label, peak in (("0.71mm", 0.3), ("1.00mm", 0.2), ("2.00mm", 0.1)):
        specs = modified(specs, f"size_{label}_traction", peak=peak, n_fragments=100)
    r = claims.claim_2(build(specs, tmp_path)[0])
    assert r["verdict"] == claims.NOT_REPRODUCED
    assert not any(r["numbers"]["parts"].values())


# For each claim, one change of the synthetic data that contradicts it (every part of it).
FLIPS = {
    1: ("size", [("size_1.00mm_traction", {"contact_level": 0.6})]),
    3: ("size", [(f"size_{lb}_braking", {"rise_mm": 44.0, "peak_mm": p, "n_fragments": 100})
                 for lb, p in (("0.71mm", 90.0), ("1.00mm", 80.0), ("2.00mm", 58.0),
                               ("2.80mm", 56.0))]),
    4: ("size", [(f"size_{lb}_braking", {"peak": 0.004 * n})
                 for lb, n in (("0.71mm", 60), ("1.00mm", 120), ("2.00mm", 480),
                               ("2.80mm", 900))]),
    5: ("shape", [("shape_4to1_traction", {"peak": 0.3})]),
    6: ("shape", [("shape_3to1_braking", {"peak": 0.02, "peak_mm": 70.0}),
                  ("shape_4to1_braking", {"peak": 0.021, "peak_mm": 72.0})]),
    7: ("number", [("number_case3_traction", {"peak": 1.2})]),
    8: ("number", [("number_case1_braking", {"end_level": 0.5})]),
    9: ("size", [(f"size_{lb}_traction", {"ahead_fraction": 0.9})
                 for lb in ("0.71mm", "1.00mm", "2.00mm")]
        + [(f"size_{lb}_braking", {"ahead_fraction": 0.1})
           for lb in ("0.71mm", "1.00mm", "2.00mm", "2.80mm")]),
}


@pytest.mark.parametrize("cid", sorted(FLIPS))
def test_claim_not_reproduced_when_data_contradict_it(cid, tmp_path, paper_like, paper_runs):
    study, changes = FLIPS[cid]
    specs = only(paper_like_specs(), study)
    for name, kw in changes:
        specs = modified(specs, name, **kw)
    sets, runs = build(specs, tmp_path)
    data = {**paper_like, study: sets[study]}
    kw_before = {"runs": paper_runs} if cid == 9 else {}
    kw_after = {"runs": {**paper_runs, **runs}} if cid == 9 else {}
    before = claims.CLAIM_FUNCTIONS[cid](paper_like, **kw_before)
    after = claims.CLAIM_FUNCTIONS[cid](data, **kw_after)
    assert before["verdict"] == claims.REPRODUCED
    assert after["verdict"] == claims.NOT_REPRODUCED, after["ours"]
    assert after["ours"] != before["ours"]


def test_claim_1_threshold_is_ten_percent_of_the_later_peak(tmp_path, paper_like):
    assert claims.NEGLIGIBLE_RATIO == 0.10
    # a fracture-stage level of 15 % of the peak: not negligible at 10 %
    specs = modified(only(paper_like_specs(), "size"), "size_1.00mm_traction",
                     contact_level=0.15)
    data = with_study(paper_like, specs, tmp_path, "size")
    r = claims.claim_1(data)
    assert r["verdict"] == claims.NOT_REPRODUCED
    assert 0.10 < r["numbers"]["max_ratio"] < 0.2
    assert claims.claim_1(data, negligible_ratio=0.2)["verdict"] == claims.REPRODUCED


def test_claim_3_reports_which_part_fails(tmp_path):
    specs = only(paper_like_specs(), "size")
    # big braking particles plateau as early as small ones: part (b) fails, (a), (c) hold
    for lb in ("2.00mm", "2.80mm"):
        specs = modified(specs, f"size_{lb}_braking", peak_mm=80.0, end_level=0.95)
    r = claims.claim_3(build(specs, tmp_path)[0])
    assert r["verdict"] == claims.PARTLY
    assert r["numbers"]["parts"] == {"a_rise_later": True, "b_small_plateau_early": False,
                                     "c_normalised_overlap": True}


def test_claim_4_verdict_follows_the_ratio_against_the_papers_four(tmp_path, paper_like):
    r = claims.claim_4(paper_like)
    assert r["verdict"] == claims.REPRODUCED
    assert 2.0 <= r["numbers"]["ratio"] <= 8.0
    assert r["numbers"]["paper_ratio"] == pytest.approx(4.0)
    frags = {"0.71mm": 60, "1.00mm": 120, "2.00mm": 480, "2.80mm": 900}
    expected = {}
    for scale, verdict in ((3.0, claims.PARTLY),  # ratio about 1.4: higher, far below 4
                           (1 / 3, claims.PARTLY),  # ratio about 13: higher, far above 4
                           (16.0, claims.NOT_REPRODUCED)):  # ratio about 0.26
        specs = only(paper_like_specs(), "size")
        for lb, n in frags.items():
            specs = modified(specs, f"size_{lb}_braking", peak=0.00025 * n * scale)
        got = claims.claim_4(with_study(paper_like, specs, tmp_path / f"s{scale:g}", "size"))
        expected[scale] = got["numbers"]["ratio"]
        assert got["verdict"] == verdict, got["ours"]
    assert expected[3.0] < 2.0 < 8.0 < expected[1 / 3] and expected[16.0] < 1.0
    # the band is an argument
    wide = claims.claim_4(paper_like, ratio_factor=1.01)
    assert wide["verdict"] in (claims.PARTLY, claims.REPRODUCED)
    assert claims.claim_4(paper_like, paper_ratio=40.0)["verdict"] == claims.PARTLY


def test_claim_5_uses_max_over_min_below_one_and_a_quarter(tmp_path, paper_like):
    r = claims.claim_5(paper_like)
    ratio = r["numbers"]["max_min_ratio"]
    assert r["verdict"] == claims.REPRODUCED and 1.0 < ratio < claims.SHAPE_MAX_MIN_RATIO
    # 4:1 peaks 30 % above 1:1: max/min 1.3 > 1.25
    specs = modified(only(paper_like_specs(), "shape"), "shape_4to1_traction", peak=0.12 * 1.3)
    r = claims.claim_5(with_study(paper_like, specs, tmp_path, "shape"))
    assert r["verdict"] == claims.NOT_REPRODUCED
    assert r["numbers"]["max_min_ratio"] == pytest.approx(1.3 * 0.12 / 0.118, rel=1e-3)


def test_claim_6_partly_when_elongated_peak_higher_but_not_later(tmp_path, paper_like):
    specs = only(paper_like_specs(), "shape")
    for lb in ("3to1", "4to1"):  # still higher, but reached as early as the round ones
        specs = modified(specs, f"shape_{lb}_braking", peak_mm=76.0)
    r = claims.claim_6(with_study(paper_like, specs, tmp_path / "a", "shape"))
    assert r["verdict"] == claims.PARTLY
    assert r["numbers"]["parts"] == {"a_elongated_higher": True, "b_elongated_later": False}
    specs = only(paper_like_specs(), "shape")
    for lb in ("3to1", "4to1"):  # later, but lower
        specs = modified(specs, f"shape_{lb}_braking", peak=0.02)
    r = claims.claim_6(with_study(paper_like, specs, tmp_path / "b", "shape"))
    assert r["verdict"] == claims.PARTLY
    assert r["numbers"]["parts"] == {"a_elongated_higher": False, "b_elongated_later": True}


def test_claim_6_compares_mean_peaks(tmp_path, paper_like):
    # 3:1 below 2:1, but the elongated mean (0.026 + 0.045) / 2 stays above (0.025 + 0.027) / 2
    specs = modified(only(paper_like_specs(), "shape"), "shape_3to1_braking", peak=0.026)
    r = claims.claim_6(with_study(paper_like, specs, tmp_path, "shape"))
    assert r["verdict"] == claims.REPRODUCED
    assert r["numbers"]["mean_peak_elongated"] > r["numbers"]["mean_peak_round"]


def test_claim_7_within_twenty_percent(tmp_path, paper_like):
    r = claims.claim_7(paper_like)
    assert r["verdict"] == claims.REPRODUCED
    ratio = r["numbers"]["max_min_ratio"]
    assert claims.claim_7(paper_like, max_ratio=ratio)["verdict"] == claims.REPRODUCED
    assert claims.claim_7(paper_like, max_ratio=ratio * 0.99)["verdict"] == (
        claims.NOT_REPRODUCED)
    # case 3 peaks 25 % above case 1: outside 20 %
    specs = modified(only(paper_like_specs(), "number"), "number_case3_traction",
                     peak=0.51 * 1.25)
    r = claims.claim_7(with_study(paper_like, specs, tmp_path, "number"))
    assert r["verdict"] == claims.NOT_REPRODUCED
    assert r["numbers"]["max_min_ratio"] > 1.2


def _shifted(path, dx_initial=0.0, dx_final=0.0):
    """A run file's data with every node moved by dx at the first / last snapshot (mm)."""
    ds = read_case(path)
    px = ds["particle_x"].values.copy()
    px[0, :, 0] += dx_initial
    px[-1, :, 0] += dx_final
    ds["particle_x"] = (ds["particle_x"].dims, px, ds["particle_x"].attrs)
    return ds


def test_fragment_displacement_from_the_snapshots(paper_runs):
    path = paper_runs["size_1.00mm_braking"]
    base = claims.fragment_displacement(read_case(path))
    moved = claims.fragment_displacement(_shifted(path, dx_initial=1.0, dx_final=3.0))
    assert moved["mean_dx"] == pytest.approx(base["mean_dx"] + 2.0)
    assert moved["area_mean_dx"] == pytest.approx(base["area_mean_dx"] + 2.0)
    assert base["n_fragments"] == 24 and base["fraction_ahead"] == pytest.approx(20 / 24)
    assert base["wheel_displacement"] == pytest.approx(110.0)
    # a hand-made run: two fragments, one moved 4 mm, one 1 mm (area 1:3)
    tri = np.array([[0, 1, 2], [3, 4, 5]])
    x0 = np.array([[0, 0], [1, 0], [0, 2], [5, 0], [8, 0], [5, 2]], dtype=float)
    x1 = x0 + np.array([[4, 0]] * 3 + [[1, 0]] * 3)
    case = xr.Dataset({
        "triangles": (("triangle", "corner"), tri),
        "particle_x": (("snapshot", "node", "xy"), np.stack([x0, x1])),
        "fragment_id": (("snapshot", "triangle"), np.array([[0, 0], [0, 1]])),
        "snapshot_wheel_centre": (("snapshot", "xy"), np.array([[0.0, 500.0], [4.5, 500.0]])),
        "snapshot_wheel_displacement": ("snapshot", np.array([0.0, 4.5])),
    })
    d = claims.fragment_displacement(case)
    assert d["mean_dx"] == pytest.approx(2.5)
    assert d["area_mean_dx"] == pytest.approx((4 * 1 + 1 * 3) / 4)
    assert d["fraction_ahead"] == pytest.approx(0.5)
    assert np.isnan(claims.fragment_displacement(case.isel(snapshot=[0]))["mean_dx"])


def test_claim_9_follows_the_share_ahead_not_the_displacement(paper_like, paper_runs):
    r = claims.claim_9(paper_like, runs=paper_runs)
    assert r["verdict"] == claims.REPRODUCED
    assert r["numbers"]["braking_share_ahead_mean"] > 0.5 > r["numbers"][
        "traction_share_ahead_mean"]
    assert r["numbers"]["difference_mm"] > claims.CLAIM9_MIN_DIFFERENCE_MM
    # braking particles that started just ahead of the end position: still ahead of the
    # wheel at the end (the paper's picture), though they moved less along the rail than
    # the traction fragments
    runs = dict(paper_runs)
    for name, path in paper_runs.items():
        if name.endswith("_braking") and "particle_x" in read_case(path):
            runs[name] = _shifted(path, dx_initial=45.0)
    r = claims.claim_9(paper_like, runs=runs)
    assert r["verdict"] == claims.REPRODUCED, r["ours"]
    assert r["numbers"]["braking_share_ahead_mean"] > 0.5
    assert r["numbers"]["braking_mean"] < r["numbers"]["traction_mean"]
    assert "not more than 0.1" in r["ours"]
    # the bound is an argument: above the braking share, the braking part fails; below the
    # traction share, the traction part fails
    n = claims.claim_9(paper_like, runs=paper_runs)["numbers"]
    hi = 0.5 * (n["braking_share_ahead_mean"] + 1.0)
    assert claims.claim_9(paper_like, runs=paper_runs, share_ahead=hi)["verdict"] == claims.PARTLY
    lo = 0.5 * n["traction_share_ahead_mean"]
    if n["traction_share_ahead_mean"] > 0:
        assert claims.claim_9(paper_like, runs=paper_runs, share_ahead=lo)[
            "verdict"] == claims.PARTLY


def test_claim_9_not_evaluated_without_run_files(paper_like, paper_runs):
    r = claims.claim_9(paper_like)
    assert r["verdict"] == claims.NOT_EVALUATED
    assert "run file" in r["numbers"]["reason"]
    braking_only = {k: v for k, v in paper_runs.items() if k.endswith("_braking")}
    r = claims.claim_9(paper_like, runs=braking_only)
    assert r["verdict"] == claims.NOT_EVALUATED and "traction" in r["numbers"]["reason"]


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
    r = claims.claim_8({**paper_like, "number": build(specs, tmp_path)[0]["number"]})
    # case1 and case3 remain: still evaluated, but on the complete cases only
    assert "case2" not in r["numbers"]["end_level"]
    specs = modified(specs, "number_case3_braking", reach_mm=70.0)
    r = claims.claim_8({**paper_like, "number": build(specs, tmp_path / "b")[0]["number"]})
    assert r["verdict"] == claims.NOT_EVALUATED
    assert "unfinished" in r["numbers"]["reason"]


def test_comparison_with_an_unfinished_case_is_at_most_partly(tmp_path, paper_like):
    """Claims 5 and 7 compare every case of a study: with one unfinished, the rest can
    agree ("partly", naming it) or not ("not reproduced"), never "reproduced"."""
    specs = modified(only(paper_like_specs(), "number"), "number_case1_traction",
                     reach_mm=40.0)
    data = with_study(paper_like, specs, tmp_path, "number")
    r = claims.claim_7(data)
    assert r["verdict"] == claims.PARTLY
    assert r["numbers"]["unfinished"] == ["case1"]
    assert "case1" not in r["numbers"]["peaks"] and "unfinished" in r["ours"]
    ratio = r["numbers"]["max_min_ratio"]
    assert claims.claim_7(data, max_ratio=ratio * 0.99)["verdict"] == claims.NOT_REPRODUCED
    assert claims.claim_7(paper_like)["numbers"]["unfinished"] == []


def test_thresholds_are_arguments(paper_like, paper_runs):
    ratio = claims.claim_5(paper_like)["numbers"]["max_min_ratio"]
    assert claims.claim_5(paper_like, max_ratio=ratio * 1.001)["verdict"] == claims.REPRODUCED
    assert claims.claim_5(paper_like, max_ratio=ratio)["verdict"] == claims.NOT_REPRODUCED
    r = claims.evaluate_claims(paper_like, options={4: {"min_ratio": 10.0, "paper_ratio": 40}},
                               runs=paper_runs)
    assert r[3]["verdict"] == claims.NOT_REPRODUCED
    r = claims.evaluate_claims(paper_like, options={9: {"share_ahead": 1.01}},
                               runs=paper_runs)
    assert r[8]["verdict"] == claims.PARTLY  # no braking share reaches 1.01
    names = set(claims.thresholds())
    assert names >= {"NEGLIGIBLE_RATIO", "SHAPE_MAX_MIN_RATIO", "NUMBER_MAX_MIN_RATIO",
                     "CLAIM4_PAPER_RATIO", "CLAIM4_RATIO_FACTOR", "CLAIM9_MIN_DIFFERENCE_MM",
                     "CLAIM9_SHARE_AHEAD"}
    assert all(isinstance(getattr(claims, n), (int, float)) for n in names)


def test_peaks_are_taken_from_mu_averaged_over_one_mm_of_travel():
    """On the 0.5 mm grid a one-row spike of 0.3 over a plateau of 0.1 counts as the mean of
    the three rows within +-0.5 mm (0.1667), not as 0.3; a broad peak keeps its height."""
    from sandrepro.analysis.claims import PEAK_WINDOW_MM, _peaks
    assert PEAK_WINDOW_MM == 1.0
    x = np.arange(0.0, 20.01, 0.5)
    spike = np.full_like(x, 0.1)
    spike[20] = 0.3
    broad = 0.1 + 0.2 * np.exp(-0.5 * ((x - 10.0) / 3.0) ** 2)
    ds = xr.Dataset({"mu": (("case", "wheel_displacement"), np.vstack([spike, broad]))},
                    coords={"wheel_displacement": x})
    peaks = _peaks(ds)
    assert peaks[0] == pytest.approx((0.1 + 0.3 + 0.1) / 3.0, rel=1e-12)
    assert peaks[1] == pytest.approx(0.3, rel=0.01)
