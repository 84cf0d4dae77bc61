import numpy as np
import pytest

from mpc_depth.vehicle.model import Vehicle, zoh
from mpc_depth.vehicle.plant import HeavePlant, noise_sigma_from_dbw


def test_design_model_matches_table_1(paper_model):
    # Table 1 prints A = [[1, 0.1464], [0, 0.7670]], B = [0.0001, 0.0011]; the exact ZOH of eq. 27 at v_z = 0 with
    # Tc = 1/6 s gives them to more digits: a = d1/M, e = exp(-a Tc), A[0,1] = (1 - e)/a, A[1,1] = e
    np.testing.assert_allclose(paper_model.A, [[1.0, 0.14640], [0.0, 0.76703]], atol=5e-6)
    np.testing.assert_allclose(paper_model.B.ravel(), [9.43e-5, 1.0838e-3], rtol=1e-3)
    np.testing.assert_array_equal(paper_model.C, [[1.0, 0.0]])
    M, d1, T = 135.0727, 214.9528, 1.0 / 6.0
    a = d1 / M
    e = np.exp(-a * T)
    np.testing.assert_allclose(paper_model.A, [[1.0, (1 - e) / a], [0.0, e]], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(paper_model.B.ravel(), [(T - (1 - e) / a) / (M * a), (1 - e) / (M * a)], rtol=1e-10)
    assert paper_model.sample_time == T and paper_model.n_states == 2


def test_design_model_linearised_at_speed(paper_model):
    """At z' = 0.2 the damping is d1 + 2 d2 |z'| = 214.9528 − 16.7594 = 198.1934 N s/m: the same closed
    form with a = 198.1934 / M."""
    from mpc_depth.vehicle.model import design_model as dm

    M, T = 135.0727, 1.0 / 6.0
    a = (214.9528 + 2 * -41.8985 * 0.2) / M
    e = np.exp(-a * T)
    model = dm(Vehicle(M, 214.9528, -41.8985), T, velocity=-0.2)
    np.testing.assert_allclose(model.A, [[1.0, (1 - e) / a], [0.0, e]], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(model.B.ravel(), [(T - (1 - e) / a) / (M * a), (1 - e) / (M * a)], rtol=1e-10)


def test_zoh_against_closed_form_first_order_lag():
    # x' = -a x + b u  ->  A = exp(-aT), B = b (1 - exp(-aT)) / a
    a, b, T = 1.7, 0.3, 0.25
    A, B = zoh(np.array([[-a]]), np.array([[b]]), T)
    assert A[0, 0] == pytest.approx(np.exp(-a * T), rel=1e-14)
    assert B[0, 0] == pytest.approx(b * (1 - np.exp(-a * T)) / a, rel=1e-12)


def test_linearisation_at_speed_adds_quadratic_damping():
    veh = Vehicle(100.0, 200.0, -40.0)
    a_c, _ = veh.continuous(velocity=0.5)
    # d/dv [(d1 + d2|v|) v] = d1 + 2 d2 |v| = 200 - 40
    assert a_c[1, 1] == pytest.approx(-(200.0 - 40.0) / 100.0)
    a_0, b_0 = veh.continuous()  # by default at rest: the linear damping alone
    np.testing.assert_array_equal(a_0, [[0.0, 1.0], [0.0, -2.0]])
    np.testing.assert_array_equal(b_0, [[0.0], [0.01]])


def test_model_objects_are_frozen(paper_model):
    """The vehicle and its design model are values: set once, never changed in place."""
    import dataclasses

    for obj, name in [(Vehicle(1.0, 2.0, 3.0), "mass"), (paper_model, "A")]:
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, None)


def test_plant_without_quadratic_damping_equals_the_zoh_model(paper_model):
    plant = HeavePlant(135.0727, 214.9528, 0.0, 1.0 / 6.0, substeps=40)
    x = np.array([0.3, -0.05])
    z, v = x
    for u in (16.0, -3.0, 7.5, 0.0):
        z, v = plant.step(z, v, u)
        x = paper_model.A @ x + paper_model.B.ravel() * u
        np.testing.assert_allclose([z, v], x, rtol=0, atol=1e-10)


def test_uncertainty_keeps_the_dc_gain_and_slows_the_plant():
    nominal = HeavePlant(135.0727, 214.9528, 0.0, 1.0 / 6.0)
    uncertain = HeavePlant(135.0727, 214.9528, 0.0, 1.0 / 6.0, uncertainty=0.5)
    assert uncertain.mass == pytest.approx(2 * 135.0727)
    zn = vn = zu = vu = 0.0
    for _ in range(6):  # one second of 10 N
        zn, vn = nominal.step(zn, vn, 10.0)
        zu, vu = uncertain.step(zu, vu, 10.0)
    assert vu < vn
    for _ in range(600):  # 100 s: both at the terminal velocity u / d1
        zn, vn = nominal.step(zn, vn, 10.0)
        zu, vu = uncertain.step(zu, vu, 10.0)
    assert vn == pytest.approx(10.0 / 214.9528, rel=1e-9)
    assert vu == pytest.approx(10.0 / 214.9528, rel=1e-9)


def test_noise_28_dbw_in_mm():
    assert noise_sigma_from_dbw(28.0) == pytest.approx(0.025119, rel=1e-4)


def test_default_substeps_are_converged():
    """The default RK4 sub-steps against 40 on the paper's step: the depth within 1e-8 m."""
    from conftest import PAPER

    from mpc_depth.config import load_scenario
    from mpc_depth.studies.experiment import run_scenario

    default = run_scenario(load_scenario(PAPER / "step.yaml")).trajectories["energy"]
    fine = run_scenario(load_scenario(PAPER / "step.yaml", ["plant.substeps=40"])).trajectories["energy"]
    assert load_scenario(PAPER / "step.yaml").plant.substeps == 4
    np.testing.assert_allclose(default.z, fine.z, rtol=0, atol=1e-8)
    assert energy_of(default) == pytest.approx(energy_of(fine), rel=1e-8)  # measured: 2e-9


def energy_of(traj):
    return float(traj.u @ traj.u)


@pytest.mark.parametrize("x", [1.0, 1.5])
def test_uncertainty_of_one_or_more_is_refused(x):
    """x scales A_c by (1 − x): at x >= 1 the plant would have no (or a negative) mass M / (1 − x)."""
    with pytest.raises(ValueError, match=f"expected uncertainty x < 1, found {x}"):
        HeavePlant(135.0727, 214.9528, -41.8985, 1.0 / 6.0, uncertainty=x)


def independent_rk4(z, v, u, mass, d1, d2, h, n):
    """Classic RK4 on (z, v)' = (v, (u − (d1 + d2 |v|) v) / mass), n steps of h."""

    def f(x):
        return np.array([x[1], (u - (d1 + d2 * abs(x[1])) * x[1]) / mass])

    x = np.array([z, v], dtype=float)
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.mark.parametrize("substeps", [1, 3, 10])
@pytest.mark.parametrize("uncertainty", [0.0, 0.3])
def test_plant_step_is_rk4_with_its_substeps(rng, substeps, uncertainty):
    """One sample of eq. 27 (mass M/(1 − x)) against RK4 written out, with the plant's own number of
    sub-steps of Tc/n, from states with either sign of velocity."""
    M, d1, d2, ts = 135.0727, 214.9528, -41.8985, 1.0 / 6.0
    plant = HeavePlant(M, d1, d2, ts, uncertainty=uncertainty, substeps=substeps)
    for _ in range(10):
        z, v, u = rng.normal(), rng.normal() * 0.3, rng.normal() * 10
        expected = independent_rk4(z, v, u, M / (1 - uncertainty), d1, d2, ts / substeps, substeps)
        np.testing.assert_allclose(plant.step(z, v, u), expected, rtol=1e-13, atol=1e-15)
