"""Sweep summaries (pareto.py): mean and sample std over seeds, the non-dominated front, its knee."""

import math

import numpy as np
import pytest

from mpc_depth.analysis.pareto import knee_index, non_dominated, pareto_rows, summarize


def row(cell, energy, status="ok", error=0.1):
    return {"cell": str(cell), "status": status, "energy": str(energy), "mean_abs_error": str(error)}


def test_summary_is_the_mean_and_the_sample_std_over_the_ok_seeds():
    """Cell 0: energies 1, 2, 4 → mean 7/3, deviations −4/3, −1/3, 5/3, squares summing to 42/9, so the
    sample std (n − 1 = 2) is sqrt(7/3) = 1.5275 (the population std would be sqrt(14/9) = 1.2472).
    Cell 1: one ok seed (std 0), a failed one and a NaN left out. Cell 2: no ok seed (NaN)."""
    rows = [
        row(0, 1.0),
        row(0, 2.0),
        row(0, 4.0),
        row(1, 10.0),
        row(1, 99.0, status="error"),
        row(1, "nan"),
        row(2, 5.0, status="unstable"),
    ]
    cells = [{"controller.beta": 0.0}, {"controller.beta": 1e-4}, {"controller.beta": 1e-3}]
    s = summarize(rows, cells, ["energy"])
    assert [x["cell"] for x in s] == [0, 1, 2]
    assert s[0]["energy_mean"] == pytest.approx(7 / 3, rel=1e-15)
    assert s[0]["energy_std"] == pytest.approx(math.sqrt(7 / 3), rel=1e-15)
    assert (s[0]["runs"], s[0]["runs_ok"], s[0]["controller.beta"]) == (3, 3, 0.0)
    assert s[1]["energy_mean"] == 10.0 and s[1]["energy_std"] == 0.0
    assert (s[1]["runs"], s[1]["runs_ok"]) == (3, 2)
    assert math.isnan(s[2]["energy_mean"]) and math.isnan(s[2]["energy_std"]) and s[2]["runs_ok"] == 0


def test_pareto_rows_keep_the_front_sorted_and_mark_the_knee():
    # cells (energy, error): 0 (10, 1.0), 1 (4, 0.3) dominates 2 (5, 0.4), 3 (1, 2.0), 4 (0.5, 5.0)
    points = [(10, 1.0), (4, 0.3), (5, 0.4), (1, 2.0), (0.5, 5.0)]
    summary = [{"cell": i, "energy_mean": e, "mean_abs_error_mean": r} for i, (e, r) in enumerate(points)]
    front, knee = pareto_rows(summary, "energy", "mean_abs_error")
    assert [r["cell"] for r in front] == [4, 3, 1]  # by energy; 0 and 2 are beaten by cell 1
    # scaled to [0, 1] (energy span 3.5, error span 4.7): cells 4, 3, 1 at (0, 1), (0.1429, 0.3617), (1, 0);
    # cell 3 lies (1 − 0.1429 − 0.3617)/√2 = 0.350 from the chord x + y = 1, the ends on it: the knee
    assert knee["cell"] == 3 and [r["knee"] for r in front] == [False, True, False]


def test_non_dominated_against_brute_force(rng):
    for _ in range(20):
        x = rng.integers(0, 6, 30).astype(float)  # many ties
        y = rng.integers(0, 6, 30).astype(float)
        x[rng.integers(0, 30)] = np.nan
        mask = non_dominated(x, y)
        for i in range(30):
            if not np.isfinite(x[i]):
                assert not mask[i]
                continue
            dominated = any(
                np.isfinite(x[j]) and x[j] <= x[i] and y[j] <= y[i] and (x[j] < x[i] or y[j] < y[i]) for j in range(30)
            )
            assert mask[i] == (not dominated)


def test_knee_of_an_l_shaped_front():
    x = np.array([0.0, 0.1, 0.2, 1.0])
    y = np.array([1.0, 0.2, 0.1, 0.0])
    assert knee_index(x, y) == 1


def test_knee_of_short_fronts():
    assert knee_index(np.array([]), np.array([])) is None
    assert knee_index(np.array([3.0]), np.array([1.0])) == 0
    # two points off a front, one beating the other in both: the better one, whichever comes first
    assert knee_index(np.array([3.0, 1.0]), np.array([1.0, 0.2])) == 1
    assert knee_index(np.array([1.0, 3.0]), np.array([0.2, 1.0])) == 0


def test_knee_of_a_two_point_front_is_its_end_of_least_energy():
    """Both points of a two-point front are ends of its chord (distance 0): a tie, which goes to the point
    of least energy, in either order. (Their coordinates over the spans always sum alike, x₁/Δx + y₁/Δy =
    x₂/Δx + y₂/Δy, so a rule on those sums is decided by rounding: 10 % of random fronts went the other way.)"""
    rng = np.random.default_rng(0)
    for _ in range(200):
        x = np.sort(rng.uniform(1e4, 1e5, 2))
        y = np.sort(rng.uniform(0.01, 0.1, 2))[::-1]
        assert knee_index(x, y) == 0 and knee_index(x[::-1], y[::-1]) == 1
    summary = [
        {"cell": 0, "energy_mean": 80.0, "mean_abs_error_mean": 0.03},
        {"cell": 1, "energy_mean": 70.0, "mean_abs_error_mean": 0.05},
    ]
    front, knee = pareto_rows(summary, "energy", "mean_abs_error")
    assert [r["cell"] for r in front] == [1, 0] and knee["cell"] == 1 and [r["knee"] for r in front] == [True, False]


def test_knee_of_two_points_of_equal_energy_is_the_more_accurate():
    assert knee_index(np.array([2.0, 2.0]), np.array([0.5, 0.2])) == 1
    assert knee_index(np.array([2.0, 2.0]), np.array([0.2, 0.5])) == 0


def test_a_summary_without_finite_values_has_no_front():
    summary = [
        {"cell": 0, "energy_mean": math.nan, "mean_abs_error_mean": 0.1},
        {"cell": 1, "energy_mean": "", "mean_abs_error_mean": None},
    ]
    assert pareto_rows(summary, "energy", "mean_abs_error") == ([], None)


def test_knee_of_three_points_is_the_middle_one_however_the_front_bends():
    """Three points: the ends lie on their own chord, so the middle one is farthest from it, below the
    chord (a convex front) or above it (a concave one)."""
    assert knee_index(np.array([0.0, 0.1, 1.0]), np.array([1.0, 0.1, 0.0])) == 1
    assert knee_index(np.array([0.0, 0.9, 1.0]), np.array([1.0, 0.9, 0.0])) == 1


def test_the_sample_std_of_two_seeds():
    """Two ok seeds, energies 1 and 3: mean 2, deviations ±1, so the sample std (n − 1 = 1) is sqrt(2); a
    failed seed and a NaN beside them change neither."""
    for extra in ([], [row(0, 50.0, status="error"), row(0, "nan")]):
        s = summarize([row(0, 1.0), *extra, row(0, 3.0)], [{"controller.beta": 0.0}], ["energy"])
        assert s[0]["energy_mean"] == 2.0 and s[0]["energy_std"] == pytest.approx(math.sqrt(2.0), rel=1e-15)
