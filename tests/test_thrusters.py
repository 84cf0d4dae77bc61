"""Thrusters as measured (config/thruster.py, vehicle/thruster.py): the power maps (momentum,
power_law, table), the T200 presets from Blue Robotics' bollard data, the input box from the
thruster section, the joule metrics from the map, the convex envelope, and the bad maps refused.

Figures checked against the source: Blue Robotics, "T200 Public Performance Data 10-20V (September
2019)", 16 V sheet: full forward 5.25 kgf at 381.3 W, full reverse 4.07 kgf at 388.8 W (1900 and
1100 µs), the smallest thrust 0.04 kgf; g = 9.80665 m/s²."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
from conftest import PAPER

from mpc_depth.config import load_scenario, load_scenario_dict, scenario_from_dict
from mpc_depth.config.thruster import ThrusterSpec, parse_table_csv
from mpc_depth.errors import ScenarioError
from mpc_depth.vehicle.energy import scenario_power_metrics, thruster_power
from mpc_depth.vehicle.thruster import ThrusterMap, thruster_map

G0 = 9.80665
TC = 1.0 / 6.0


def step(*overrides):
    return load_scenario(PAPER / "step.yaml", list(overrides))


def free_step(*overrides):
    """The paper's step without its controller.u_max: the thruster section's limits give the box."""
    data = load_scenario_dict(PAPER / "step.yaml")
    del data["controller"]["u_max"]
    return scenario_from_dict(data, str(PAPER / "step.yaml"), list(overrides))


# ---------------------------------------------------------------------------------------------
# the T200 presets


@pytest.mark.parametrize(
    "name, forward, forward_w, reverse, reverse_w",
    [
        ("t200-12v", 3.71, 201.9, 2.92, 205.0),
        ("t200-16v", 5.25, 381.3, 4.07, 388.8),
        ("t200-20v", 6.72, 624.2, 5.04, 643.5),
    ],
)
def test_t200_presets_hold_the_published_full_throttle_figures(name, forward, forward_w, reverse, reverse_w):
    """The table's last points are the sheet's full-throttle thrust (kgf → N) and power."""
    spec = ThrusterSpec(preset=name)
    assert spec.model == "table" and "Blue Robotics" in spec.source
    assert spec.forward[-1] == pytest.approx((forward * G0, forward_w), rel=1e-12)
    assert spec.reverse[-1] == pytest.approx((reverse * G0, reverse_w), rel=1e-12)
    assert spec.deadband == pytest.approx(0.04 * G0, rel=1e-12)
    assert spec.limits() == pytest.approx((forward * G0, reverse * G0), rel=1e-12)


def test_four_t200_at_16v_give_the_vehicle_box_and_its_power():
    """4 × T200 at 16 V: the box is [−4·39.91, 4·51.48] N; 40 N down is 10 N per thruster, 28 W each
    at 16 V (the sheet between 1.00 and 1.04 kgf), reverse about 38 W each."""
    sc = free_step("power.thruster={preset: t200-16v, count: 4}")
    assert sc.controller.u_max == pytest.approx(4 * 5.25 * G0, rel=1e-12)
    assert sc.controller.u_min == pytest.approx(-4 * 4.07 * G0, rel=1e-12)
    tmap = thruster_map(sc.power.thruster)
    assert tmap.power(40.0) / 4 == pytest.approx(28.0, abs=0.5)
    assert tmap.power(-40.0) / 4 == pytest.approx(38.0, abs=0.6)
    assert tmap.power(-40.0) / tmap.power(40.0) == pytest.approx(1.4, abs=0.05)  # reverse costs more


def test_an_explicit_limit_overrides_the_thrusters_and_orientation_swaps_the_sides():
    sc = free_step("power.thruster={preset: t200-16v, count: 4}", "controller.u_max=100")
    assert sc.controller.u_max == 100.0 and sc.controller.u_min == pytest.approx(-4 * 4.07 * G0)
    assert step("power.thruster={preset: t200-16v, count: 4}").controller.u_max == 16.0  # the file's own
    up = free_step("power.thruster={preset: t200-16v, count: 2, orientation: up}")
    assert (up.controller.u_min, up.controller.u_max) == pytest.approx((-2 * 5.25 * G0, 2 * 4.07 * G0))
    tmap = thruster_map(up.power.thruster)
    assert tmap.power(-20.0) == pytest.approx(thruster_map(ThrusterSpec(preset="t200-16v", count=2)).power(20.0))
    law = free_step(
        "power.thruster={model: power_law, c_forward: 1.0, c_reverse: 1.45, max_forward: 30, max_reverse: 20}"
    )
    assert (law.controller.u_min, law.controller.u_max) == (-20.0, 30.0)
    assert free_step().controller.u_min is None  # no thruster limits: the symmetric ±u_max as before


def test_the_dump_of_a_scenario_without_maps_is_unchanged():
    """A power section without the new fields dumps the 0.1 fields only."""
    assert ThrusterSpec().model_dump() == {
        "density": 1025.0,
        "disc_area": math.pi * 0.05**2,
        "efficiency": 0.5,
        "count": 1,
    }
    sc = step("power.thruster={preset: t200-12v, count: 2}")
    again = load_scenario(PAPER / "step.yaml", [f"power.thruster={sc.to_dict()['power']['thruster']}"])
    assert thruster_map(again.power.thruster).power(7.5) == thruster_map(sc.power.thruster).power(7.5)


# ---------------------------------------------------------------------------------------------
# the metrics from the map


def table_scenario(tmp_path, csv_text=None, thruster=None):
    body = textwrap.dedent(
        """\
        name: t
        duration: 1.0
        sample_time: 0.2
        reference: {kind: step, levels: [[0.0, 1.0]]}
        controller: {prediction_horizon: 4, control_horizon: 2}
        """
    )
    if csv_text is not None:
        (tmp_path / "map.csv").write_text(csv_text)
        thruster = thruster or "{csv: map.csv, count: 2}"
    (tmp_path / "s.yaml").write_text(body + f"power:\n  thruster: {thruster}\n  hotel_load_w: 3.0\n")
    return load_scenario(tmp_path / "s.yaml")


TABLE_CSV = "# a constructed map\nthrust_n,power_w\n-4,20\n-2,6\n0,0\n1,2\n3,10\n"


def test_table_metrics_equal_the_hand_integral(tmp_path):
    """A constructed table (forward (1 N, 2 W), (3 N, 10 W); reverse (2 N, 6 W), (4 N, 20 W)), two
    thrusters, and a constructed input held for 0.2 s a sample: by hand, per thruster at u/2,
    u = 2 → 1 N: 2 W; u = 4 → 2 N: 6 W; u = −2 → 1 N reverse: 3 W; u = −6 → 3 N reverse: 13 W;
    u = 0: 0 W; twice each, so 2·(2 + 6 + 3 + 13 + 0)·0.2 = 9.6 J, and the hotel load 3 W·1 s."""
    sc = table_scenario(tmp_path, TABLE_CSV)
    assert sc.power.thruster.source == "map.csv"
    u = np.array([2.0, 4.0, -2.0, -6.0, 0.0])
    m = scenario_power_metrics(u, sc)
    assert abs(m["thruster_energy_j"] - 9.6) <= 1e-12 * 9.6
    assert abs(m["energy_j"] - 12.6) <= 1e-12 * 12.6
    assert abs(m["mean_power_w"] - 12.6) <= 1e-12 * 12.6
    assert abs(m["energy_wh"] - 12.6 / 3600) <= 1e-12


def test_table_interpolation_is_monotone_between_points():
    """Linear interpolation stays inside each interval's powers: no overshoot on a steep table."""
    tmap = ThrusterMap(
        model="table", forward=np.array([[0, 0], [1, 0.1], [2, 50], [3, 51.0]]), reverse=np.array([[0, 0], [1, 1.0]])
    )
    t = np.linspace(0, 3, 3001)
    p = tmap.per_thruster(t)
    assert np.all(np.diff(p) >= 0) and p.min() >= 0 and p.max() <= 51.0


def test_power_law_metrics_equal_the_closed_form():
    """P = c|T|^1.5 per thruster, four sharing T: 4·c·(T/4)^1.5 = 0.5·c·T^1.5 (c 1.00 forward, 1.45
    reverse, the fit to the 16 V data); an exponent of 2 gives 4·c·(T/4)² = c·T²/4."""
    u = np.array([10.0, -20.0, 0.0, 35.5, -0.3])
    for exponent, total in ((1.5, lambda c, x: 0.5 * c * x**1.5), (2.0, lambda c, x: c * x**2 / 4)):
        sc = step(
            f"power.thruster={{model: power_law, c_forward: 1.0, c_reverse: 1.45, exponent: {exponent}, count: 4}}"
        )
        m = scenario_power_metrics(u, sc)
        hand = sum(total(1.0 if x >= 0 else 1.45, abs(x)) for x in u) * TC
        assert abs(m["thruster_energy_j"] - hand) <= 1e-12 * hand


def test_a_power_law_of_momentum_theory_is_the_momentum_model():
    k1 = 1.0 / (0.5 * math.sqrt(2.0 * 1025.0 * math.pi * 0.05**2))
    tmap = ThrusterMap(model="power_law", count=3, c_forward=k1, c_reverse=k1 / 0.7)
    u = np.linspace(-16, 16, 33)
    np.testing.assert_allclose(
        tmap.power(u), thruster_power(u, 1025.0, math.pi * 0.05**2, 0.5, 3, 0.7), rtol=1e-13, atol=1e-13
    )


# ---------------------------------------------------------------------------------------------
# the convex envelope


NON_CONVEX = ThrusterMap(
    model="table",
    forward=np.array([[0, 0], [1, 3.0], [2, 4.0], [3, 9.5], [4, 10.0]]),  # bumps above the chords
    reverse=np.array([[0, 0], [1, 1.0], [2, 6.0], [3, 7.0]]),
)


def test_the_envelope_lies_under_every_point_and_touches_the_hull_vertices():
    """By hand, the points (−3, 7), (−2, 6), (−1, 1), (0, 0), (1, 3), (2, 4), (3, 9.5), (4, 10) have the
    lower hull (−3, 7), (−1, 1), (0, 0), (2, 4), (4, 10); the largest gap is at 3 N, 9.5 W over the
    chord's 7 W: 2.5 W, a quarter of the largest power."""
    env = NON_CONVEX.envelope()
    np.testing.assert_array_equal(env.vertices, [[-3, 7], [-1, 1], [0, 0], [2, 4], [4, 10]])
    pts = NON_CONVEX.points()
    assert np.all(env(pts[:, 0]) <= pts[:, 1] + 1e-12)
    np.testing.assert_allclose(env(env.vertices[:, 0]), env.vertices[:, 1], rtol=0, atol=1e-12)
    assert np.all(np.diff(env.slope) > 0)  # convex
    gap = NON_CONVEX.envelope_gap()
    assert gap["envelope_gap_w"] == pytest.approx(2.5, abs=1e-12) and gap["envelope_gap_at_n"] == 3.0
    assert gap["envelope_gap_share"] == pytest.approx(0.25, abs=1e-12)


def test_the_t200_envelopes_are_close_to_the_data():
    """The T200 tables are nearly convex: the envelope's largest gap is under 5 % of the largest power."""
    for name in ("t200-12v", "t200-16v", "t200-20v"):
        gap = thruster_map(ThrusterSpec(preset=name, count=4)).envelope_gap()
        assert 0 < gap["envelope_gap_share"] < 0.05, (name, gap)


# ---------------------------------------------------------------------------------------------
# bad maps: (id, thruster section or CSV text, substrings of the message)

BAD_YAML = [
    (
        "thrust-not-increasing",
        "{model: table, forward: [[1, 2], [0.5, 3]], reverse: [[1, 1], [2, 4]]}",
        ["forward[1][0]", "increase strictly"],
    ),
    (
        "negative-power",
        "{model: table, forward: [[1, 2], [2, -3]], reverse: [[1, 1], [2, 4]]}",
        ["forward[1][1]", ">= 0 W"],
    ),
    (
        "power-at-zero",
        "{model: table, forward: [[0, 1], [1, 2], [2, 5]], reverse: [[1, 1], [2, 4]]}",
        ["forward[0][1]", "zero thrust must be 0 W"],
    ),
    (
        "one-point",
        "{model: table, forward: [[1, 2]], reverse: [[1, 1], [2, 4]]}",
        ["power.thruster.forward", "at least 2 points"],
    ),
    (
        "no-reverse",
        "{model: table, forward: [[1, 2], [2, 5]]}",
        ["power.thruster.reverse", "needs forward and reverse"],
    ),
    (
        "signed-reverse",
        "{model: table, forward: [[1, 2], [2, 5]], reverse: [[-1, 1], [2, 4]]}",
        ["reverse[0][0]", "magnitude"],
    ),
    (
        "power-law-coefficients",
        "{model: power_law, c_forward: 1.0}",
        ["power.thruster.c_reverse", "needs c_forward and c_reverse"],
    ),
    (
        "exponent-one",
        "{model: power_law, c_forward: 1.0, c_reverse: 1.4, exponent: 1.0}",
        ["power.thruster.exponent", "> 1"],
    ),
    (
        "foreign-field",
        "{model: power_law, c_forward: 1.0, c_reverse: 1.4, efficiency: 0.4}",
        ["power.thruster.efficiency", "model momentum"],
    ),
    ("unknown-preset", "{preset: t200-15v}", ["power.thruster.preset", "t200-16v"]),
    ("max-past-table", "{preset: t200-16v, max_forward: 60}", ["power.thruster.max_forward", "largest forward thrust"]),
]


@pytest.mark.parametrize("thruster, expected", [c[1:] for c in BAD_YAML], ids=[c[0] for c in BAD_YAML])
def test_bad_maps_in_the_scenario_are_named(thruster, expected):
    with pytest.raises(ScenarioError) as err:
        step(f"power.thruster={thruster}")
    for part in expected:
        assert part in str(err.value), str(err.value)
    assert "step.yaml" in str(err.value)


BAD_CSV = [
    ("no-units", "thrust,power\n1,2\n2,5\n-1,1\n-2,4\n", ["map.csv", "units cannot be told apart"]),
    ("two-thrust-columns", "thrust_n,thrust_kgf,power_w\n1,0.1,2\n", ["units cannot be told apart"]),
    ("watts-unsaid", "thrust_n,power\n1,2\n", ["units cannot be told apart"]),
    (
        "not-increasing",
        "thrust_n,power_w\n-2,4\n-1,1\n2,5\n1,2\n",
        ["map.csv: row 5", "increase strictly down the file"],
    ),
    ("negative-power", "thrust_n,power_w\n-2,4\n-1,1\n1,-2\n2,5\n", ["map.csv: row 4", "power must be >= 0 W"]),
    ("power-at-zero", "thrust_n,power_w\n-2,4\n-1,1\n0,0.5\n1,2\n2,5\n", ["row 4", "zero thrust must be 0 W"]),
    ("one-reverse-point", "thrust_n,power_w\n-1,1\n1,2\n2,5\n", ["reverse", "at least 2 points"]),
    ("text-in-a-row", "thrust_n,power_w\n-2,4\n-1,x\n", ["row 3", "expected numbers"]),
]


@pytest.mark.parametrize("text, expected", [c[1:] for c in BAD_CSV], ids=[c[0] for c in BAD_CSV])
def test_bad_csv_tables_are_named_by_file_and_row(tmp_path, text, expected):
    with pytest.raises(ScenarioError) as err:
        table_scenario(tmp_path, text)
    message = str(err.value)
    assert "power.thruster.csv" in message and "s.yaml" in message
    for part in expected:
        assert part in message, message


def test_a_missing_csv_is_named_with_where_it_was_looked_for(tmp_path):
    with pytest.raises(ScenarioError, match=r"power\.thruster\.csv: no such file: gone\.csv \(looked in "):
        table_scenario(tmp_path, thruster="{csv: gone.csv}")


def test_blue_robotics_headers_read_in_kgf():
    """The sheet's own header, `Force (Kg f)` and `Power (W)`, reads: kgf converted to N."""
    text = " PWM (µs), RPM, Current (A), Voltage (V), Power (W), Force (Kg f), Efficiency (g/W)\n"
    text += "1100,3465,24.30,16,388.8,-4.07,10.5\n1200,1,1,16,200.0,-2.5,1\n1800,1,1,16,250.0,4.0,1\n1900,1,1,16,381.3,5.25,1\n"
    forward, reverse, problems = parse_table_csv(text, "sheet.csv")
    assert problems == []
    assert forward == [[4.0 * G0, 250.0], [5.25 * G0, 381.3]]
    assert reverse == [[2.5 * G0, 200.0], [4.07 * G0, 388.8]]


def test_the_reverse_ratio_belongs_to_momentum_theory():
    with pytest.raises(ScenarioError, match="reverse_efficiency_ratio.*its own reverse side"):
        step("power.thruster={preset: t200-16v}", "power.reverse_efficiency_ratio=0.7")


def test_an_explicit_limit_past_the_table_is_refused():
    with pytest.raises(ScenarioError, match=r"controller\.u_max: beyond the thruster table's range"):
        step("power.thruster={preset: t200-16v, count: 4}", "controller.u_max=300")


# ---------------------------------------------------------------------------------------------
# the dead band and the lag, in the plant only


def _exact_lagged_heave(mass, d1, tau, c, ts, n):
    """z, v, f of M v' = f − d1 v, z' = v, τ f' = c − f from rest, c held: the augmented linear
    system's exact zero-order hold (expm of the 4 × 4 block [[A, B], [0, 0]])."""
    from scipy.linalg import expm

    A = np.array([[0, 1, 0], [0, -d1 / mass, 1 / mass], [0, 0, -1 / tau]])
    B = np.array([0, 0, 1 / tau])
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3] = A * ts, B * ts
    E = expm(M)
    x, out = np.zeros(3), []
    for _ in range(n):
        out.append(x.copy())
        x = E[:3, :3] @ x + E[:3, 3] * c
    return np.array(out)


def test_the_lag_in_a_heave_plant_is_the_exact_first_order_thrust():
    """A linear-damping heave plant behind a 0.5 s lag, a held 10 N command: the depth equals the
    exact solution of the augmented linear system (z, v, f) to 1e-9 m (RK4 with 40 sub-steps), and
    each sample's recorded thrust is the lag's exact mean, c(1 − (τ/Tc)(1 − e^(−Tc/τ)) e^(−kTc/τ))."""
    from mpc_depth.vehicle.plant import HeavePlant, ThrusterPlant

    mass, d1, tau, ts, c = 30.0, 20.0, 0.5, 0.1, 10.0
    plant = ThrusterPlant(
        HeavePlant(mass, d1, 0.0, ts, substeps=40), ThrusterMap(model="momentum", time_constant=tau), ts
    )
    x = plant.initial(0.0, 0.0)
    zs = []
    for _ in range(60):
        zs.append(x[0])
        x = plant.advance(x, c)
    exact = _exact_lagged_heave(mass, d1, tau, c, ts, 60)
    np.testing.assert_allclose(zs, exact[:, 0], rtol=0, atol=1e-9)
    k = np.arange(60)
    mean = c * (1 - (tau / ts) * (1 - math.exp(-ts / tau)) * np.exp(-k * ts / tau))
    np.testing.assert_allclose(plant.produced, mean, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("tau", [1e6, 1e14, 1e300])
def test_a_lag_far_longer_than_the_sample_records_the_thrust_it_makes(tau):
    """A lag of τ ≫ Tc: the thrust over sample k is c·(1 − (τ/Tc)(1 − e^(−x))·e^(−kx)), x = Tc/τ,
    which to second order in x is c·(x(k + ½) − x²(k² + k + ⅓)/2) (k ≪ 1/x), far under the command; recorded to the
    rounding of the command's size. 1 − e^(−x) had lost every digit near the rounding: τ = 1e14 s
    recorded 0.0128 N for 5e-15 N, τ = 1e300 s the whole command, which is never produced."""
    from mpc_depth.vehicle.plant import HeavePlant, ThrusterPlant

    ts, c = 0.1, 10.0
    plant = ThrusterPlant(HeavePlant(30.0, 20.0, 0.0, ts), ThrusterMap(model="momentum", time_constant=tau), ts)
    x = plant.initial(0.0, 0.0)
    for _ in range(10):
        x = plant.advance(x, c)
    k, x = np.arange(10), ts / tau
    exact = c * (x * (k + 0.5) - x * x * (k * k + k + 1 / 3) / 2)
    np.testing.assert_allclose(plant.produced, exact, rtol=0, atol=1e-14 * c)
    assert all(-1e-14 * c <= p < 1e-6 * c for p in plant.produced)  # a thrust begun (to rounding), never the command
    if tau == 1e6:  # where the thrust is above the rounding, to its own precision
        np.testing.assert_allclose(plant.produced, exact, rtol=1e-6)


def test_a_command_inside_the_dead_band_moves_nothing():
    """Two thrusters with a 0.4 N dead band each: 0.7 N in total (0.35 N each) is not produced, 0.9 N is."""
    from mpc_depth.vehicle.plant import HeavePlant, ThrusterPlant

    plant = ThrusterPlant(HeavePlant(30.0, 20.0, 0.0, 0.1), ThrusterMap(model="momentum", count=2, deadband=0.4), 0.1)
    x = plant.initial(0.0, 0.0)
    assert plant.advance(x, 0.7) == (0.0, 0.0) and plant.advance(x, -0.7) == (0.0, 0.0)
    assert plant.advance(x, 0.9)[1] > 0 and plant.produced == [0.0, 0.0, 0.9]


def test_the_controller_meets_the_thrusters_as_mismatch():
    """The paper step with a 0.3 s thruster lag and a dead band: the controller's QP is the same, the
    run takes the one-run path (saying why), the trajectory records the produced thrust beside the
    commanded one, and the produced thrust lags the command."""
    from mpc_depth.loop.batch import unsupported_reason
    from mpc_depth.studies.experiment import run_scenario

    plain = step(
        "noise.std=0",
        "duration=40",
        "reference.levels=[[0, 1]]",
        "metrics.error_window=[0, 40]",
        "metrics.steady_windows=[]",
    )
    lagged = plain.model_copy(
        update={"power": plain.power.model_copy(update={"thruster": ThrusterSpec(time_constant=0.3, deadband=0.05)})}
    )
    assert "dead band and lag" in unsupported_reason(lagged, lagged.variant("energy"))
    a, b = run_scenario(plain), run_scenario(lagged)
    tr = b.trajectories["energy"]
    assert "produced" in tr.extras and "produced" not in a.trajectories["energy"].extras
    assert 0.0 < tr.extras["produced"][0] < tr.u[0] == 16.0  # the first sample's mean thrust lags the command
    assert not np.array_equal(tr.z, a.trajectories["energy"].z)


# ---------------------------------------------------------------------------------------------
# the electrical cost from the map

# first moves of two back-ends on the table map's electrical cost (N): the QP back-ends' tolerance
TABLE_FIRST_MOVE_ATOL = 1e-6
TABLE_COST = [  # the paper's step and box (±16 N) on one T200 at 16 V (its table spans −39.9 … 51.5 N)
    "power.thruster={preset: t200-16v}",
    "controller.u_min=-16",
    "controller.cost=electrical",
    "controller.gamma=0.002",
    "controller.beta=0",
    "controller.solver=daqp",
]
SHORT = ["duration=40", "reference.levels=[[0, 1], [20, 0]]", "metrics.error_window=[0, 40]"]
SHORT += ["metrics.steady_windows=[[5, 20], [25, 40]]"]


def _table_controllers(sc, names=("daqp", "osqp", "clarabel")):
    from mpc_depth.control.controller import EnergyMPC
    from mpc_depth.loop.simulate import design_from_scenario

    s, model = sc.variant("energy"), design_from_scenario(sc)
    return {n: EnergyMPC.from_settings(model, s.model_copy(update={"solver": n}), power=sc.power) for n in names}


def _states(n, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.normal(0, 0.01, 2), rng.normal(0.5, 0.5), float(rng.choice([0.0, 1.0])), float(rng.uniform(-12, 12))


@pytest.mark.parametrize("table", ["t200-16v", "non-convex"])
def test_the_table_cost_is_one_qp_for_daqp_osqp_and_clarabel(table):
    """DAQP and OSQP (polished) by segments and Clarabel on the lifted epigraph QP: the same first move
    to 1e-6 N and the same J, on states over the range the paper's loops visit, for the T200 table
    and for a non-convex one (whose envelope the cost uses). Clarabel's interior point leaves at most
    one state in 25 AlmostSolved (a failed step, measured: the epigraph's LP part), never a wrong one."""
    extra = (
        []
        if table == "t200-16v"
        else [
            "power.thruster={forward: [[4, 12], [8, 16], [12, 36], [16, 40], [20, 70]], "
            "reverse: [[5, 5], [10, 40], [20, 60]]}"
        ]
    )
    sc = step(*TABLE_COST, *extra)
    ctrls = _table_controllers(sc)
    qp, prob = ctrls["daqp"].qp, ctrls["daqp"].electrical
    assert type(prob).__name__ == "EnvelopeProblem" and prob.slope.size >= 3
    unsolved = 0
    for dx, y, r, up in _states(25):
        q = qp.linear_term_held(dx, y, r, up)
        lo, hi = qp.bounds(up)
        sols = {n: c.backend.solve(q, lo, hi, up) for n, c in ctrls.items()}
        assert sols["daqp"].ok and sols["osqp"].ok, {n: s.status for n, s in sols.items()}
        if not sols["clarabel"].ok:
            unsolved += 1
            assert sols["clarabel"].status == "AlmostSolved" and sols["clarabel"].x is None
            del sols["clarabel"]
        j = {n: prob.objective(s.x, q, up) for n, s in sols.items()}
        for n in set(sols) - {"daqp"}:
            assert abs(sols[n].x[0] - sols["daqp"].x[0]) <= TABLE_FIRST_MOVE_ATOL, (n, sols[n].x[0], sols["daqp"].x[0])
            assert j["daqp"] <= j[n] + 1e-9 * (1 + abs(j[n]))
        u = up + np.cumsum(sols["daqp"].x)
        assert qp.lower - 1e-9 <= u.min() and u.max() <= qp.u_max + 1e-9
    assert unsolved <= 1


NON_CONVEX_TABLE = (
    "power.thruster={forward: [[4, 12], [8, 16], [12, 36], [16, 40], [20, 70]], reverse: [[5, 5], [10, 40], [20, 60]]}"
)


@pytest.mark.parametrize("table", ["t200-16v", "non-convex"])
@pytest.mark.parametrize("start", ["perturbed", "rest"])
def test_the_envelope_polish_lands_on_the_segments_optimum(table, start):
    """EnvelopeProblem.polish (a primal active-set method on the envelope's pieces) from a point near
    the optimum (DAQP's by segments, moved 1e-4 N per input: what an interior point leaves, and
    more) and from ΔU = 0: the same first move as DAQP's to 1e-9 N, a J no higher, polished."""
    sc = step(*TABLE_COST, *([] if table == "t200-16v" else [NON_CONVEX_TABLE]))
    ctrl = _table_controllers(sc, ("daqp",))["daqp"]
    qp, prob = ctrl.qp, ctrl.electrical
    rng = np.random.default_rng(7)
    worst, rounds = 0.0, []
    for dx, y, r, up in _states(25):
        q = qp.linear_term_held(dx, y, r, up)
        exact = ctrl.backend.solve(q, *qp.bounds(up), up)
        assert exact.ok
        seed = exact.x + rng.normal(0, 1e-4, qp.n_vars) if start == "perturbed" else np.zeros(qp.n_vars)
        dU, info = prob.polish(seed, q, up)
        assert info["polished"], info
        rounds.append(info["rounds"])
        worst = max(worst, abs(dU[0] - exact.x[0]))
        assert prob.objective(dU, q, up) <= prob.objective(exact.x, q, up) + 1e-12 * (
            1 + abs(prob.objective(exact.x, q, up))
        )
    assert worst <= 1e-9, worst


def test_the_lifted_back_end_polishes_unless_told_not_to():
    from mpc_depth.control.solvers.envelope import LiftedBackend

    assert LiftedBackend("clarabel")._polish and not LiftedBackend("clarabel", {"polish": False})._polish
    sc = step(*TABLE_COST)
    ctrls = _table_controllers(sc, ("daqp", "clarabel"))
    raw = LiftedBackend("clarabel", {"polish": False})
    raw.setup(ctrls["clarabel"].electrical)
    qp = ctrls["daqp"].qp
    for dx, y, r, up in _states(10, seed=11):
        q = qp.linear_term_held(dx, y, r, up)
        a, b = ctrls["clarabel"].backend.solve(q, *qp.bounds(up), up), raw.solve(q, *qp.bounds(up), up)
        if a.ok and b.ok:  # the polish moves the raw answer by no more than the interior point's own error
            assert abs(a.x[0] - b.x[0]) <= 1e-5


def test_the_table_cost_saves_thruster_energy_on_the_paper_step():
    """The electrical cost of the T200 table on the paper's step (40 s): DAQP's loop solves every step
    and draws fewer joules (by the table) than the quadratic cost at the same α, β."""
    from mpc_depth.studies.experiment import run_scenario

    sc = step(*TABLE_COST, *SHORT, "controller.solver=daqp", "compare.conventional={cost: quadratic, gamma: 0}")
    res = run_scenario(sc)
    rows = {r["controller"]: r for r in res.rows}
    assert res.trajectories["energy"].ok.all()
    assert rows["energy"]["thruster_energy_j"] < 0.98 * rows["conventional"]["thruster_energy_j"]


def test_gamma_zero_on_a_table_map_is_the_quadratic_cost():
    sc = step(*TABLE_COST, "controller.gamma=0", *SHORT)
    ctrl = _table_controllers(sc, ("daqp",))["daqp"]
    assert ctrl.electrical is None  # the box QP itself


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["controller.solver=closed"], "controller.solver: the electrical cost of a table map is a QP"),
        (
            ["power.thruster={model: power_law, c_forward: 1.0, c_reverse: 1.45}", "controller.solver=daqp"],
            "controller.solver: the electrical cost with gamma > 0 is a power-cone program",
        ),
    ],
)
def test_the_back_end_must_take_the_maps_cost(overrides, message):
    with pytest.raises(ScenarioError, match=message):
        step(*TABLE_COST, *overrides)


def test_the_envelope_gap_is_in_run_json_and_warned_past_five_percent(tmp_path):
    """run.json's `thruster` holds the envelope's largest gap; a table whose envelope misses a point by
    more than 5 % of its largest power warns, naming the variants whose cost uses it."""
    import json

    import mpc_depth
    from mpc_depth.api.runs import run_warnings

    res = mpc_depth.run(
        PAPER / "step.yaml", overrides=[*TABLE_COST, *SHORT, "controller.solver=daqp"], out=tmp_path / "r"
    )
    meta = json.loads((tmp_path / "r" / "run.json").read_text())["thruster"]
    assert meta["model"] == "table" and 0 < meta["envelope_gap_share"] < 0.05
    assert not any("envelope" in w for w in run_warnings(res))
    bumpy = "power.thruster={forward: [[4, 12], [8, 16], [16, 40], [20, 70]], reverse: [[10, 40], [20, 60]]}"
    res = mpc_depth.run(PAPER / "step.yaml", overrides=[*TABLE_COST, bumpy, *SHORT, "controller.solver=daqp"])
    assert any("convex envelope" in w and "'energy'" in w for w in run_warnings(res))


def test_a_power_law_of_any_exponent_takes_the_cones():
    """Exponent 2 and 1.3 with two coefficients: Clarabel and SCS agree to the conic tolerance (1e-5 N),
    and at exponent 1.5 the problem is momentum theory's with the same coefficient and ratio."""
    pytest.importorskip("scs")
    from mpc_depth.control.controller import EnergyMPC
    from mpc_depth.loop.simulate import design_from_scenario

    for exponent in (2.0, 1.3):
        sc = step(
            f"power.thruster={{model: power_law, c_forward: 0.1, c_reverse: 0.15, exponent: {exponent}}}",
            "controller.cost=electrical",
            "controller.gamma=0.01",
            "controller.solver=clarabel",
        )
        model, s = design_from_scenario(sc), sc.variant("energy")
        a = EnergyMPC.from_settings(model, s, power=sc.power)
        b = EnergyMPC.from_settings(model, s.model_copy(update={"solver": "scs"}), power=sc.power)
        assert a.electrical.exponent == exponent and a.electrical.reverse_ratio == pytest.approx(0.1 / 0.15)
        for dx, y, r, up in _states(6, seed=5):
            q = a.qp.linear_term_held(dx, y, r, up)
            lo, hi = a.qp.bounds(up)
            x, z = a.backend.solve(q, lo, hi, up), b.backend.solve(q, lo, hi, up)
            assert x.ok and z.ok and abs(x.x[0] - z.x[0]) <= 1e-5


@pytest.mark.slow  # compare-solvers on the table cost (14 s on 2 busy cores); .ci/run gates the same command
def test_compare_solvers_gates_the_table_cost(tmp_path):
    """compare-solvers on the table map's electrical cost: DAQP, OSQP and Clarabel, the J check at every
    step, first moves within 1e-6 N (exit 0); the closed form is left out, said so."""
    import csv

    from test_cli import cli

    args = ["compare-solvers", PAPER / "step.yaml", "--variant", "energy", "--solvers", "daqp,osqp,clarabel,closed"]
    for o in TABLE_COST + SHORT:
        args += ["--set", o]
    res = cli(*args, "--tol", "1e-6", "--out", tmp_path / "ok")
    assert res.returncode == 0, res.stderr + res.stdout
    rows = {r["solver"]: r for r in csv.DictReader(open(tmp_path / "ok" / "solvers.csv"))}
    assert set(rows) == {"daqp", "osqp", "clarabel"} and rows["daqp"]["role"] == "reference"
    assert all(r["cost"] == "electrical" and r["j_check_failed_steps"] == "0" for r in rows.values())
    for name in ("osqp", "clarabel"):
        assert float(rows[name]["max_diff_inactive"]) <= TABLE_FIRST_MOVE_ATOL
        assert float(rows[name]["max_diff_active"]) <= TABLE_FIRST_MOVE_ATOL
    assert "closed skipped" in res.stderr


# ---------------------------------------------------------------------------------------------
# the presets as data (mpc-depth vehicles, api.thrusters): the power law through a table


def test_the_power_law_fit_recovers_a_table_made_from_a_power_law():
    """Points of P = 2·T^1.5 forward and 3·|T|^1.5 reverse: the least-squares fit is c = 2 and 3
    exactly (c = Σ P·T^e / Σ T^2e), with a residual of 0."""
    t = np.array([0.0, 1.0, 2.5, 4.0, 9.0])
    tmap = ThrusterMap(
        model="table", forward=np.column_stack([t, 2.0 * t**1.5]), reverse=np.column_stack([t, 3.0 * t**1.5])
    )
    fit = tmap.power_law_fit()
    assert fit["c_forward"] == pytest.approx(2.0, rel=1e-14) and fit["c_reverse"] == pytest.approx(3.0, rel=1e-14)
    assert fit["rms_share_forward"] < 1e-14 and fit["rms_share_reverse"] < 1e-14
    cubic = tmap.power_law_fit(exponent=3.0)  # another exponent fits worse: the residual says so
    assert cubic["rms_share_forward"] > 0.05
    with pytest.raises(ValueError, match="no table points"):
        ThrusterMap(model="power_law", c_forward=1.0, c_reverse=1.0).power_law_fit()


def test_the_t200_rows_carry_the_sheets_figures_and_the_fit():
    """api.thrusters(): the 16 V row's limits are the sheet's full throttle (5.25 kgf at 381.3 W,
    4.07 kgf at 388.8 W), its power at 10 N is the table interpolated, and the least-squares
    P = c|T|^1.5 gives about 1.00 W/N^1.5 forward and 1.45 reverse at 16 V, growing with the bus
    voltage (Blue Robotics' data)."""
    import mpc_depth

    rows = {r["name"]: r for r in mpc_depth.thrusters()}
    assert sorted(rows) == ["t200-12v", "t200-16v", "t200-20v"]
    r16 = rows["t200-16v"]
    assert r16["max_forward"] == pytest.approx(5.25 * G0, abs=1e-9) and r16["power_max_forward_w"] == 381.3
    assert r16["max_reverse"] == pytest.approx(4.07 * G0, abs=1e-9) and r16["power_max_reverse_w"] == 388.8
    full = mpc_depth.thruster("t200-16v")
    fwd, rev = np.array(full["forward"]), np.array(full["reverse"])
    assert r16["power_10n_forward_w"] == pytest.approx(np.interp(10.0, fwd[:, 0], fwd[:, 1]), rel=1e-15)
    assert r16["power_10n_reverse_w"] == pytest.approx(np.interp(10.0, rev[:, 0], rev[:, 1]), rel=1e-15)
    fit = r16["power_law_fit"]
    assert 0.95 < fit["c_forward"] < 1.05 and 1.40 < fit["c_reverse"] < 1.50
    assert fit["rms_share_forward"] < 0.06 and fit["rms_share_reverse"] < 0.06
    for side in ("c_forward", "c_reverse"):  # the coefficient grows with the bus voltage
        assert rows["t200-12v"]["power_law_fit"][side] < fit[side] < rows["t200-20v"]["power_law_fit"][side]
    assert r16["envelope_gap_share"] == pytest.approx(
        thruster_map(step("power.thruster={preset: t200-16v}").power.thruster).envelope_gap()["envelope_gap_share"]
    )
    with pytest.raises(KeyError, match="did you mean 't200-20v'"):
        mpc_depth.thruster("t200-20")


def test_mpc_depth_vehicles_lists_and_shows_the_thruster_presets():
    import json
    import subprocess
    import sys

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "mpc_depth", "vehicles", *args], capture_output=True, text=True)

    listing = cli()
    assert listing.returncode == 0 and "bluerov2-heavy" in listing.stdout
    assert all(f"t200-{v}v" in listing.stdout for v in (12, 16, 20))
    shown = cli("t200-16v")
    assert shown.returncode == 0 and "51.48 N at 381.3 W" in shown.stdout and "c_reverse 1.4496" in shown.stdout
    rows = json.loads(cli("--thrusters", "--json").stdout)
    assert [r["name"] for r in rows] == ["t200-12v", "t200-16v", "t200-20v"]
    one = json.loads(cli("t200-12v", "--json").stdout)
    assert one["forward"][0] == [0.392266, 0.6] and len(one["forward"]) + len(one["reverse"]) == one["points"]
    # the points are the shipped table's rows of non-zero thrust, read here from the file itself
    from importlib import resources

    text = resources.files("mpc_depth").joinpath("config", "thrusters", "t200-12v.csv").read_text(encoding="utf-8")
    rows = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")][1:]
    assert one["points"] == sum(float(ln.split(",")[0]) != 0 for ln in rows) > 150
    unknown = cli("t200-15v")
    assert unknown.returncode == 2 and "thruster presets are: t200-12v, t200-16v, t200-20v" in unknown.stderr
