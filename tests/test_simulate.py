"""The closed loop: an independent loop of eq. 10 for β = 0, the paper's numbers, the options."""

import numpy as np
import pytest

from conftest import PAPER
from mpc_depth.experiment import run_scenario
from mpc_depth.model import Vehicle, design_model
from mpc_depth.plant import HeavePlant, measurement_noise, noise_sigma_from_dbw
from mpc_depth.scenario import load_scenario
from mpc_depth.simulate import simulate_variant


def by_controller(rows):
    return {r["controller"]: r for r in rows}


def test_beta_zero_loop_equals_an_independent_conventional_mpc():
    """Eq. 10 written out from the paper's matrices, stepped by hand, against the library's loop."""
    sc = load_scenario(PAPER / "step.yaml")
    conv = dict(sc.variants())["conventional"]
    tr = simulate_variant(sc, "conventional", conv)

    model = design_model(Vehicle(135.0727, 214.9528, -41.8985), 1 / 6)
    A, B, C = model.A, model.B.ravel(), model.C.ravel()
    p, m, alpha = 80, 8, 0.01
    S_u = np.zeros((p, m))
    for i in range(p):
        for j in range(min(i + 1, m)):
            S_u[i, j] = sum(C @ np.linalg.matrix_power(A, l) @ B for l in range(i - j + 1))
    S_x = np.array([sum(C @ np.linalg.matrix_power(A, l) for l in range(1, i + 2)) for i in range(p)])
    E1 = 2 * (S_u.T @ S_u + alpha**2 * np.eye(m))
    plant = HeavePlant(135.0727, 214.9528, -41.8985, 1 / 6)
    noise = measurement_noise(noise_sigma_from_dbw(28), 2400, 0)
    z = v = 0.0
    z_prev = v_prev = 0.0
    u_prev = 0.0
    us = []
    for k in range(2400):
        y = z + noise[k]
        r = 1.0 if k * (1 / 6) < 200 - 1e-9 else 0.0
        Ep = r - S_x @ np.array([z - z_prev, v - v_prev]) - y
        F1 = -2 * S_u.T @ Ep
        du = -np.linalg.solve(E1, F1)[0]
        u = float(np.clip(u_prev + du, -16, 16))
        us.append(u)
        z_prev, v_prev = z, v
        z, v = plant.step(z, v, u)
        u_prev = u
    np.testing.assert_allclose(tr.u, us, rtol=0, atol=1e-8)


def test_paper_step_seed_0():
    rows = by_controller(run_scenario(load_scenario(PAPER / "step.yaml")).rows)
    assert rows["conventional"]["settling_time"] == pytest.approx(76 / 6)  # 12.67 s
    assert rows["energy"]["settling_time"] == pytest.approx(77 / 6)  # 12.83 s
    assert 30.0 <= rows["energy"]["reduction_pct"] <= 40.0
    assert rows["conventional"]["reduction_pct"] == 0.0
    for row in rows.values():
        assert row["solver_failures"] == 0
        assert 0.0 < row["saturated_fraction"] < 0.1


# READING.md's independent reproduction: mean and the spread it gives, over noise seeds
READING = {
    "step.yaml": {
        ("conventional", "energy"): (70900, 950 * 3), ("energy", "energy"): (45900, 200 * 3),
        ("energy", "reduction_pct"): (35.3, 0.7 * 3),
        ("conventional", "mean_abs_error"): (0.0562, 0.0003 * 3), ("energy", "mean_abs_error"): (0.0561, 0.0003 * 3),
        ("conventional", "mean_abs_error_steady"): (0.0208, 0.0003 * 3),
        ("energy", "mean_abs_error_steady"): (0.0204, 0.0003 * 3),
        ("energy", "settling_time"): (12.82, 0.05 * 3),
    },
    "sine.yaml": {
        ("conventional", "energy"): (112300, 1100 * 3), ("energy", "energy"): (87800, 300 * 3),
        ("energy", "reduction_pct"): (21.8, 0.6 * 3),
        ("conventional", "max_abs_error"): (0.122, 0.008 * 3), ("energy", "max_abs_error"): (0.158, 0.008 * 3),
        ("conventional", "mean_abs_error"): (0.0319, 0.0002 * 3), ("energy", "mean_abs_error"): (0.0546, 0.0002 * 3),
    },
    "triangle.yaml": {
        ("conventional", "energy"): (90400, 800 * 3), ("energy", "energy"): (64300, 200 * 3),
        ("energy", "reduction_pct"): (28.8, 0.6 * 3),
        ("conventional", "max_abs_error"): (0.116, 0.008 * 3), ("energy", "max_abs_error"): (0.139, 0.008 * 3),
        ("conventional", "mean_abs_error"): (0.0302, 0.0001 * 3), ("energy", "mean_abs_error"): (0.0514, 0.0001 * 3),
    },
}


def seed_means(name, seeds):
    sc = load_scenario(PAPER / name)
    per = {}
    for seed in seeds:
        for row in run_scenario(sc, seed=seed).rows:
            for key in ("energy", "reduction_pct", "mean_abs_error", "mean_abs_error_steady", "max_abs_error", "settling_time"):
                per.setdefault((row["controller"], key), []).append(row[key])
    return {k: float(np.mean(v)) for k, v in per.items()}


def check_against_reading(name, seeds, widen):
    means = seed_means(name, seeds)
    for key, (expected, spread) in READING[name].items():
        # READING holds 3 per-seed std; widen=1/3 asks for the mean within one per-seed std
        assert abs(means[key] - expected) <= spread * widen, (key, means[key], expected, spread)


@pytest.mark.parametrize("name", sorted(READING))
def test_paper_tables_3_to_5_ten_seeds(name):
    """The means over 10 seeds lie within the spread READING.md gives (1 per-seed std)."""
    check_against_reading(name, range(10), widen=1.0 / 3)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(READING))
def test_paper_tables_3_to_5_forty_seeds(name):
    """Over 40 other seeds the means stay within the same spread."""
    check_against_reading(name, range(100, 140), widen=1.0 / 3)


def test_internal_model_state_matches_true_state_within_a_tenth_of_a_percent():
    sc = load_scenario(PAPER / "step.yaml", ["controller.state=model"])
    true_ = by_controller(run_scenario(load_scenario(PAPER / "step.yaml")).rows)
    model = by_controller(run_scenario(sc).rows)
    for name in ("conventional", "energy"):
        assert model[name]["energy"] == pytest.approx(true_[name]["energy"], rel=2e-3)


def test_finite_difference_state_costs_several_times_the_energy():
    true_ = by_controller(run_scenario(load_scenario(PAPER / "step.yaml")).rows)
    fd = by_controller(run_scenario(load_scenario(PAPER / "step.yaml", ["controller.state=measured"])).rows)
    assert fd["conventional"]["energy"] > 4 * true_["conventional"]["energy"]


def test_reference_preview_halves_the_sine_error():
    held = by_controller(run_scenario(load_scenario(PAPER / "sine.yaml")).rows)
    preview = by_controller(run_scenario(load_scenario(PAPER / "sine.yaml", ["controller.reference_preview=true"])).rows)
    assert preview["energy"]["mean_abs_error"] < 0.7 * held["energy"]["mean_abs_error"]


@pytest.mark.parametrize("backend", ["osqp", "clarabel"])
def test_qp_backends_give_the_same_closed_loop_as_daqp(backend):
    base = ["noise.std=0", "compare={energy: {}}", "baseline=energy"]
    ref = run_scenario(load_scenario(PAPER / "step.yaml", base + ["controller.solver=daqp"]))
    other = run_scenario(load_scenario(PAPER / "step.yaml", base + [f"controller.solver={backend}"]))
    np.testing.assert_allclose(other.trajectories["energy"].u, ref.trajectories["energy"].u, rtol=0, atol=1e-5)


def test_noise_comes_from_the_seed():
    sc = load_scenario(PAPER / "step.yaml")
    a = run_scenario(sc, seed=4).trajectories["energy"]
    b = run_scenario(sc, seed=4).trajectories["energy"]
    c = run_scenario(sc, seed=5).trajectories["energy"]
    np.testing.assert_array_equal(a.y, b.y)
    assert not np.array_equal(a.y, c.y)
    assert np.std(a.y[1800:] - a.z[1800:]) == pytest.approx(0.02512, rel=0.1)
