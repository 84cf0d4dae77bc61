import math

import numpy as np
import pytest

from mpc_depth.metrics import abs_error_stats, energy, reduction_pct, saturated_fraction, settling_time, window_mask


def test_energy_and_reduction_eq_28_29():
    assert energy(np.array([3.0, -4.0])) == 25.0
    assert reduction_pct(69813.0, 46141.0) == pytest.approx(33.907, abs=1e-3)  # the paper's Table 3
    assert math.isnan(reduction_pct(0.0, 1.0))


def test_windows_are_half_open():
    t = np.arange(2400) / 6.0
    mask = window_mask(t, [(20.0, 200.0), (220.0, 400.0)])
    assert mask.sum() == (1200 - 120) + (2400 - 1320)
    assert mask[120] and not mask[119] and not mask[1200] and mask[1320]


def test_abs_error_stats_and_empty_window():
    e = np.array([0.1, -0.3, 0.2])
    assert abs_error_stats(e, np.array([True, True, False])) == pytest.approx((0.2, 0.3))
    assert all(math.isnan(x) for x in abs_error_stats(e, np.zeros(3, dtype=bool)))


def test_settling_time_is_the_first_entry_into_the_band():
    t = np.arange(200) / 6.0
    z = 1.0 - np.exp(-t / 5.0)  # enters |z - 1| <= 0.1 at t = 5 ln 10 = 11.51 s
    ts = settling_time(t, z, (0.0, 0.0, 1.0), 0.1)
    assert ts == pytest.approx(np.ceil(5 * np.log(10) * 6) / 6)
    assert math.isnan(settling_time(t, z, None))
    assert math.isnan(settling_time(t, np.zeros_like(t), (0.0, 0.0, 1.0)))
    # a step later in the run is timed from the step
    assert settling_time(t + 10.0, z, (10.0, 0.0, 1.0)) == pytest.approx(ts)


def test_saturated_fraction_tolerates_an_interior_point_hair():
    assert saturated_fraction(np.array([16.0, -16.0, 15.99999999, 3.0]), 16.0) == 0.75


@pytest.mark.parametrize("before, after", [(2.0, 3.0), (3.0, 1.0), (-1.0, -1.5)])
def test_settling_band_is_a_tenth_of_the_step_size_not_of_the_depth(before, after):
    """z = after + (before − after) e^{−t/5} is within 0.1 |after − before| of `after` from
    t = 5 ln 10 = 11.51 s on (sample 70 of 1/6 s); a band of 0.1 |after| or 0.1 |before| would be
    entered elsewhere (2 → 3: 0.3 m at 6.0 s)."""
    t = np.arange(200) / 6.0
    z = after + (before - after) * np.exp(-t / 5.0)
    assert settling_time(t, z, (0.0, before, after), 0.1) == pytest.approx(70 / 6, rel=1e-12)
    # a band of 0.2: 5 ln 5 = 8.05 s, sample 49
    assert settling_time(t, z, (0.0, before, after), 0.2) == pytest.approx(49 / 6, rel=1e-12)


def test_first_step_starts_from_the_initial_depth():
    from types import SimpleNamespace

    from mpc_depth.reference import first_step

    step = lambda levels: SimpleNamespace(kind="step", levels=levels)  # noqa: E731
    assert first_step(step([(0.0, 3.0)]), 2.0) == (0.0, 2.0, 3.0)
    assert first_step(step([(0.0, 2.0), (50.0, 3.0)]), 2.0) == (50.0, 2.0, 3.0)  # no step at t = 0
    assert first_step(step([(0.0, 2.0)]), 2.0) is None
    assert first_step(SimpleNamespace(kind="sine"), 0.0) is None


def test_a_step_from_another_depth_settles_as_the_paper_step():
    """Eq. 27 does not depend on z and the controller acts on increments and errors, so the paper's step
    moved 2 m down (start at 2 m, 3 m from t = 0, 2 m from 200 s) is the same run shifted, on the same
    noise: the same settling time, 76 samples (12.67 s) for conventional MPC, 77 for energy-aware."""
    from conftest import PAPER
    from mpc_depth.experiment import run_scenario
    from mpc_depth.scenario import load_scenario

    paper = {r["controller"]: r for r in run_scenario(load_scenario(PAPER / "step.yaml")).rows}
    moved = load_scenario(PAPER / "step.yaml", ["initial.depth=2.0", "reference.levels=[[0.0, 3.0], [200.0, 2.0]]"])
    rows = {r["controller"]: r for r in run_scenario(moved).rows}
    for name, samples in (("conventional", 76), ("energy", 77)):
        assert rows[name]["settling_time"] == pytest.approx(samples / 6, rel=1e-12)
        assert paper[name]["settling_time"] == pytest.approx(samples / 6, rel=1e-12)
        assert rows[name]["energy"] == pytest.approx(paper[name]["energy"], rel=1e-9)
        assert rows[name]["mean_abs_error"] == pytest.approx(paper[name]["mean_abs_error"], rel=1e-9)
