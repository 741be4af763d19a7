"""Config validation: the paper config passes; each kind of bad value gives one clear line."""

import copy

import pytest

from sandrepro import config as cfg


def test_paper_config_holds_every_case_of_the_studies(paper_config):
    names = set(cfg.cases(paper_config))
    assert len(names) == 21
    for name in [
        "size_0.71mm_traction",
        "size_2.00mm_traction",
        "size_2.80mm_braking",
        "shape_1to1_traction",
        "shape_4to1_braking",
        "number_case1_traction",
        "number_case2_braking",
        "number_case3_braking",
    ]:
        assert name in names
    assert "size_2.80mm_traction" not in names  # Fig. 5 has no 2.8 mm traction run


def test_paper_values_are_table2(paper_config):
    c = paper_config["cohesive"]
    assert (c["k_n"], c["k_s"], c["N_max"], c["S_max"], c["G_n"], c["G_s"], c["eta"]) == (
        63000.0,
        31500.0,
        25.0,
        12.0,
        0.1,
        0.2,
        2.0,
    )
    assert paper_config["materials"]["rail"] == {"E": 210000.0, "nu": 0.30, "density": 7.8e-9}
    assert paper_config["materials"]["particle"] == {"E": 63000.0, "nu": 0.22, "density": 2.5e-9}
    w = paper_config["wheel"]
    assert (w["load"], w["travel"], w["slip_rotation"]) == (60000.0, 110.0, 0.242)
    assert paper_config["friction"] == {"particle": 0.5, "wheel_rail": 0.0}
    assert paper_config["rail"]["depth"] == 50.0 and paper_config["particles"]["start"] == 55.0


def _bad(paper_config, mutate):
    raw = cfg.validate  # noqa: F841 - keep the public entry point in view
    c = copy.deepcopy(paper_config)
    mutate(c)
    with pytest.raises(cfg.ConfigError) as err:
        cfg.validate(c)
    msg = str(err.value)
    assert "\n" not in msg
    return msg


def test_negative_size_names_key_value_and_bound(paper_config):
    msg = _bad(paper_config, lambda c: c["cases"][3]["particle"].update(diameter=-0.71))
    assert "cases[3].particle.diameter" in msg and "-0.71" in msg and "> 0" in msg


def test_aspect_ratio_below_one_is_refused(paper_config):
    msg = _bad(paper_config, lambda c: c["cases"][9]["particle"].update(axes=[0.6, 1.8]))
    assert "cases[9].particle.axes" in msg and "aspect ratio" in msg and ">= 1" in msg


def test_friction_outside_unit_interval_is_refused(paper_config):
    msg = _bad(paper_config, lambda c: c["friction"].update(particle=1.5))
    assert "friction.particle" in msg and "1.5" in msg and "<= 1" in msg
    msg = _bad(paper_config, lambda c: c["friction"].update(wheel_rail=-0.1))
    assert "friction.wheel_rail" in msg and ">= 0" in msg


def test_unknown_key_is_refused_with_allowed_keys(paper_config):
    msg = _bad(paper_config, lambda c: c["wheel"].update(raduis=500.0))
    assert "wheel" in msg and "raduis" in msg and "radius" in msg


def test_wrong_type_is_refused(paper_config):
    msg = _bad(paper_config, lambda c: c["wheel"].update(load="sixty kN"))
    assert "wheel.load" in msg and "sixty kN" in msg and "number" in msg


def test_missing_field_is_refused(paper_config):
    msg = _bad(paper_config, lambda c: c["cohesive"].pop("G_n"))
    assert "cohesive" in msg and "G_n" in msg and "required" in msg


def test_unknown_operation_is_refused(paper_config):
    msg = _bad(paper_config, lambda c: c["cases"][0].update(operation="coasting"))
    assert "cases[0].operation" in msg and "coasting" in msg and "traction" in msg


def test_defaults_are_filled_from_the_schema(paper_config):
    c = copy.deepcopy(paper_config)
    del c["mesh"]
    del c["rail"]["fine_size"]
    filled = cfg.validate(c)
    assert filled["mesh"]["boundary_seed_factor"] == 1.15
    assert filled["rail"]["fine_size"] == 0.1


def test_quick_config_is_valid(root):
    quick = cfg.load(root / "config" / "quick.yaml")
    assert 1 <= len(quick["cases"]) < 21


def test_unknown_case_lists_known_ones(paper_config):
    expected = "unknown case 'size_9mm_traction'.*size_0.71mm_traction"
    with pytest.raises(cfg.ConfigError, match=expected):
        cfg.get_case(paper_config, "size_9mm_traction")


def test_unreadable_yaml_gives_one_line(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("wheel: [unclosed\n")
    with pytest.raises(cfg.ConfigError, match="not valid YAML"):
        cfg.load(p)
