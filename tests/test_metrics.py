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
