"""Electrical energy (energy.py): momentum theory by hand, the metrics columns, the Σu²-vs-joules warning."""

import math

import numpy as np
import pytest
from conftest import PAPER

from mpc_depth.analysis.metrics import COLUMNS, EXTRA_COLUMNS
from mpc_depth.config import load_scenario
from mpc_depth.loop.simulate import Trajectory
from mpc_depth.studies.experiment import metric_rows, run_scenario
from mpc_depth.vehicle.energy import energy_warnings, power_metrics, thruster_power


def test_power_metrics_against_a_hand_computed_value():
    # u = 3, -4, 0 N held 0.5 s each; ρ = 1025, A = 0.01 m², η = 0.5, hotel 10 W, battery 2 Wh
    # sqrt(2ρA) = sqrt(20.5) = 4.5276926; |3|^1.5 + |4|^1.5 = 5.1961524 + 8 = 13.1961524
    # thrusters: 13.1961524 / (0.5 · 4.5276926) = 5.8290850 W summed over the samples, · 0.5 s = 2.9145425 J;
    # hotel: 10 W · 1.5 s = 15 J
    m = power_metrics(
        np.array([3.0, -4.0, 0.0]),
        0.5,
        density=1025.0,
        disc_area=0.01,
        efficiency=0.5,
        hotel_load_w=10.0,
        battery_wh=2.0,
    )
    assert m["thruster_energy_j"] == pytest.approx(2.9145425, rel=1e-7)
    assert m["energy_j"] == pytest.approx(17.9145425, rel=1e-7)
    assert m["energy_wh"] == pytest.approx(17.9145425 / 3600, rel=1e-7)
    assert m["mean_power_w"] == pytest.approx(17.9145425 / 1.5, rel=1e-7)  # 11.943028 W
    assert m["endurance_h"] == pytest.approx(2.0 / (17.9145425 / 1.5), rel=1e-7)  # 0.167462 h
    assert math.isnan(power_metrics(np.ones(3), 0.5, density=1025.0, disc_area=0.01, efficiency=0.5)["endurance_h"])


def test_sharing_the_thrust_between_n_thrusters_divides_the_power_by_sqrt_n():
    u = np.linspace(-16, 16, 33)
    one = thruster_power(u, 1025.0, 0.007854, 0.5, count=1)
    four = thruster_power(u, 1025.0, 0.007854, 0.5, count=4)
    np.testing.assert_allclose(four * 2.0, one, rtol=1e-14)  # 4 (T/4)^1.5 = T^1.5 / 2
    # and it equals one thruster of four times the disc area (the same momentum-theory disc)
    np.testing.assert_allclose(four, thruster_power(u, 1025.0, 4 * 0.007854, 0.5), rtol=1e-14)


def test_rows_have_the_design_columns_first_and_the_energy_columns_after():
    res = run_scenario(load_scenario(PAPER / "step.yaml"))
    assert list(res.rows[0]) == COLUMNS + EXTRA_COLUMNS
    assert COLUMNS[:9] == [
        "scenario",
        "controller",
        "alpha",
        "beta",
        "prediction_horizon",
        "control_horizon",
        "solver",
        "seed",
        "energy",
    ]
    for row, tr in zip(res.rows, res.trajectories.values()):
        # default power model: one 100 mm propeller, η = 0.5, no hotel load
        k = 1.0 / (0.5 * math.sqrt(2 * 1025.0 * math.pi * 0.05**2))
        assert row["energy_j"] == pytest.approx(k * np.sum(np.abs(tr.u) ** 1.5) / 6.0, rel=1e-12)
        assert row["mean_power_w"] == pytest.approx(row["energy_j"] / 400.0, rel=1e-12)
    by = {r["controller"]: r for r in res.rows}
    # the paper's energy-aware MPC saves electrical energy too, more than its Σu² saving on the step
    assert 30.0 < by["energy"]["reduction_j_pct"] < 45.0
    assert by["energy"]["baseline_energy_j"] == by["conventional"]["energy_j"]
    assert energy_warnings(res.rows) == []


def _traj(u):
    n = len(u)
    t = np.arange(n) / 6.0
    zeros = np.zeros(n)
    return Trajectory(
        "x",
        t,
        zeros,
        zeros,
        zeros,
        zeros,
        np.asarray(u, dtype=float),
        zeros,
        np.ones(n, dtype=bool),
        np.zeros(n, dtype=int),
        np.zeros(n, dtype=bool),
        [""] * n,
    )


def test_warning_when_sigma_u2_falls_but_the_joules_rise():
    """Spreading thrust thinly: [4, 0, 0, 0] against [1.9] * 4 — Σu² 16 → 14.44, Σ|u|^1.5 8 → 10.476."""
    sc = load_scenario(
        PAPER / "step.yaml",
        ["duration=0.6666666666666666", "metrics={error_window: [0.0, 0.6]}", "reference.levels=[[0.0, 1.0]]"],
    )
    rows = metric_rows(sc, {"conventional": _traj([4.0, 0.0, 0.0, 0.0]), "energy": _traj([1.9] * 4)}, 0)
    by = {r["controller"]: r for r in rows}
    assert by["energy"]["energy"] == pytest.approx(14.44) and by["conventional"]["energy"] == pytest.approx(16.0)
    assert by["energy"]["reduction_j_pct"] == pytest.approx(100 * (8 - 4 * 1.9**1.5) / 8, rel=1e-12)  # −30.9 %
    (message,) = energy_warnings(rows)
    assert "'energy' lowers Σu² by 9.8 %" in message and "raises the electrical energy by 30.9 %" in message
    # the same spreading with both below: no warning
    rows = metric_rows(sc, {"conventional": _traj([4.0, 0.0, 0.0, 0.0]), "energy": _traj([1.0] * 4)}, 0)
    assert energy_warnings(rows) == []


def test_power_section_is_validated_like_the_rest(tmp_path):
    from mpc_depth.errors import ScenarioError

    with pytest.raises(
        ScenarioError,
        match=r"power\.thruster\.efficency: unknown field 'efficency'; allowed: preset, model, density, "
        r"disc_area, efficiency, count, c_forward, .*time_constant, orientation; did you mean 'efficiency'",
    ):
        load_scenario(PAPER / "step.yaml", ["power.thruster.efficency=0.4"])
    with pytest.raises(ScenarioError, match=r"power\.thruster\.efficiency: must be <= 1 \(got 1.5\)"):
        load_scenario(PAPER / "step.yaml", ["power.thruster.efficiency=1.5"])
    with pytest.raises(ScenarioError, match=r"power\.hotel_load_w: must be >= 0"):
        load_scenario(PAPER / "step.yaml", ["power.hotel_load_w=-1"])


def test_one_thruster_by_default_and_endurance_at_low_power():
    from mpc_depth.vehicle.energy import thrust_power_coefficient

    # one 0.01 m² disc, η = 0.5: k = 1 / (0.5 · sqrt(2 · 1025 · 0.01)) = 1 / (0.5 · 4.5276926) = 0.4417261
    assert thrust_power_coefficient(1025.0, 0.01, 0.5) == pytest.approx(0.4417261, rel=1e-6)
    kw = dict(density=1025.0, disc_area=0.01, efficiency=0.5, battery_wh=2.0)
    idle = power_metrics(np.zeros(4), 0.5, **kw)  # no thrust, no hotel load: a battery lasts for ever
    assert idle["mean_power_w"] == 0.0 and idle["endurance_h"] == math.inf
    low = power_metrics(np.zeros(4), 0.5, hotel_load_w=0.5, **kw)  # 0.5 W: 2 Wh last 4 h
    assert low["endurance_h"] == pytest.approx(4.0, rel=1e-12)


def test_no_warning_when_the_joules_stay_the_same():
    row = {
        "controller": "energy",
        "baseline": "conventional",
        "energy": 10.0,
        "baseline_energy": 16.0,
        "energy_j": 5.0,
        "baseline_energy_j": 5.0,
    }
    assert energy_warnings([row]) == []
    assert len(energy_warnings([{**row, "energy_j": 5.5}])) == 1
    assert energy_warnings([{**row, "energy": 16.0, "energy_j": 5.5}]) == []  # Σu² not lower


def test_power_of_short_and_empty_runs():
    """One sample of 3 N held 0.5 s: 5.1961524 · 0.4417261 W = 2.2952761 W for 0.5 s; no samples: no power."""
    kw = dict(density=1025.0, disc_area=0.01, efficiency=0.5)
    one = power_metrics(np.array([3.0]), 0.5, **kw)
    assert one["mean_power_w"] == pytest.approx(2.2952761, rel=1e-6)
    assert one["energy_j"] == pytest.approx(0.5 * 2.2952761, rel=1e-6)
    empty = power_metrics(np.array([]), 0.5, battery_wh=2.0, **kw)
    assert empty["energy_j"] == 0.0 and math.isnan(empty["mean_power_w"]) and math.isnan(empty["endurance_h"])


@pytest.mark.parametrize("ratio", [2.0, 0.7])
def test_reverse_thrust_draws_the_power_over_the_ratio_and_forward_thrust_never(ratio):
    """P(T) = k|T|^1.5 forward and k|T|^1.5 / ρ in reverse (T < 0), with k = 0.4417261 W/N^1.5 (above):
    at ±0.5 N, k · 0.5^1.5 = 0.4417261 · 0.3535534 = 0.1561738 W; at ±4 N, k · 8 = 3.5338088 W; zero thrust draws nothing."""
    u = np.array([-4.0, -0.5, 0.0, 0.5, 4.0])
    p = thruster_power(u, 1025.0, 0.01, 0.5, reverse_efficiency_ratio=ratio)
    forward = np.array([3.5338088, 0.1561738, 0.0, 0.1561738, 3.5338088])
    np.testing.assert_allclose(p, forward / np.array([ratio, ratio, 1.0, 1.0, 1.0]), rtol=1e-6)
