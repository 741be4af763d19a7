"""Between the rows: the failure checks see every step, not only the history rows
(sandrepro.solver.watch, kept by the compiled step loop; the run replays the chunk to the step).
"""

import numba
import numpy as np
import pytest
from robustness_helpers import CASE, write_tiny_config

from sandrepro import config as cfg
from sandrepro import wheel_rail as wr
from sandrepro.solver import watch
from sandrepro.solver.state import ACC_SIZE, ACC_STEP, Arrays
from sandrepro.solver.wheel_contact import W_SIZE
from sandrepro.wheel_rail.observables import energies
from sandrepro.wheel_rail.run_loop import settle_preload
from sandrepro.wheel_rail.setup import initial_wheel_state

#: Rows only every 0.5 mm: five rolling rows in the tiny case's 2.5 mm, 2,900 steps apart.
COARSE_ROWS = "simulation.output_interval=0.5"


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory, root):
    path = write_tiny_config(root, tmp_path_factory.mktemp("watch") / "tiny.yaml")
    return cfg.apply_overrides(cfg.load(path), [COARSE_ROWS])


@pytest.fixture(autouse=True)
def one_thread():
    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(saved)


def _every_step_error(config):
    """The energy balance error (observables.energies) after every rolling step, stepped
    one by one in Python: ``{step: error}``."""
    setup = wr.build(config, CASE)
    st, ws = setup.solver.initial_state(), initial_wheel_state(setup)
    settle_preload(setup, st, ws)
    out = {}
    reached = False
    while not reached:
        _, reached = wr.advance(setup, st, ws, 1, travel_end=config["wheel"]["travel"])
        out[st.step] = energies(setup, st, ws)["energy_balance_error"]
    return out


def test_an_energy_excursion_between_two_rows_stops_the_run_at_its_step(tiny_config):
    rows = wr.run(wr.build(tiny_config, CASE), progress=False).dataset
    row_max = float(rows["energy_balance_error"].max())
    steps = _every_step_error(tiny_config)
    step_max = max(steps.values())
    # the rows miss the largest error (by 0.2 %: the stepping is deterministic, so a limit
    # between the two is crossed between two rows and at no row)
    assert step_max > row_max, (step_max, row_max)
    limit = float(0.5 * (row_max + step_max))
    first = min(s for s, e in steps.items() if e > limit)
    config = cfg.apply_overrides(tiny_config, [f"robustness.energy_error_limit={limit!r}"])
    with pytest.raises(wr.EnergyBalanceFailure) as info:
        wr.run(wr.build(config, CASE), progress=False)
    failure = info.value
    assert failure.step == first
    assert failure.value == pytest.approx(steps[first], rel=1e-12) and failure.value > limit
    assert f"at step {first} " in str(failure)


def _state(n_nodes=3, n_triangles=2):
    z = np.zeros
    return Arrays(z((n_nodes, 2)), z((n_nodes, 2)), z((n_nodes, 2)), z((1, 2)), z((1, 2)),
                  z(1, bool), z(1), z(0), z((0, 2)), z((0, 2)), np.ones((n_triangles, 2)))


def test_the_watch_notes_the_first_nonfinite_step_and_the_first_bad_triangle():
    w = watch.new(np.array([1.0, -1.0]))
    st, acc, ws, mass = _state(), np.zeros(ACC_SIZE), np.zeros(W_SIZE), np.ones(3)
    acc[ACC_STEP] = 7
    watch.observe(w, st, acc, ws, 1.0, mass)  # triangle 1 is clockwise: area 1 x -1 <= 0
    assert w.values[watch.BAD_AREA_STEP] == 7 and w.values[watch.BAD_TRIANGLE] == 1
    assert w.values[watch.NONFINITE_STEP] == -1 and watch.noticed(w.values)
    st.v[2, 1] = np.nan
    acc[ACC_STEP] = 8
    watch.observe(w, st, acc, ws, 1.0, mass)
    acc[ACC_STEP] = 9
    watch.observe(w, st, acc, ws, 1.0, mass)
    assert w.values[watch.NONFINITE_STEP] == 8  # the first one
    assert w.values[watch.BAD_AREA_STEP] == 7
    watch.reset(w.values)
    assert not watch.noticed(w.values)


def test_the_watch_balance_is_the_rows_balance(tiny_config):
    """At a row the watch's last balance error is the row's, to round-off."""
    setup = wr.build(tiny_config, CASE)
    st, ws = setup.solver.initial_state(), initial_wheel_state(setup)
    settle_preload(setup, st, ws)
    wr.advance(setup, st, ws, 1, travel_end=np.inf)
    e = energies(setup, st, ws)["energy_balance_error"]
    assert setup.watch.values[watch.MAX_ERROR_STEP] == st.step
    assert setup.watch.values[watch.MAX_ERROR] == pytest.approx(e, rel=1e-9, abs=1e-15)
