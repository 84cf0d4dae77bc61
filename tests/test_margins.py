"""The loop margins (analysis/margins.py) against python-control and against the loop's eigenvalues.

The loop is eq. 26's: the design model x(k+1) = A x(k) + B u(k) with the MPC's unconstrained first
move u(k) = (1 + g_u) u(k−1) + g_x (x(k) − x(k−1)) + g_y y(k), broken at the plant's input. Here it is
built a second way, in python-control: the controller as its own state-space system (state
[u(k−1), x(k−1)], input x(k), output u(k)) in series with the plant, L = −K P, and every margin is
checked on that realisation:

* the gain margin by the closed loop's eigenvalues: with the loop gain scaled by GM a pole lies on
  the unit circle (radius 1), just below GM the loop is stable and just above it is not;
* the phase margin and the gain crossover by python-control's frequency response there
  (|L| = 1 and 180° + ∠L = PM);
* the delay margin by the loop with d samples of extra input delay (z^{−d}, exact on the unit
  circle): stable for every d below it, unstable for the first d above it; and at the delay margin
  L·e^{−jω_c·DM} = −1;
* M_s by python-control's stability margin (min |1 + L| = 1/M_s);
* M_t and the noise-to-thrust peak by python-control's frequency response of T and of C_y S: the
  value at the reported frequency, and no larger value on a dense grid;
* the noise-to-thrust RMS gain by Parseval on python-control's frequency response of C_y S;
* the closed loop's radius by `analysis.stability.full_loop_radius`.

On the paper's loop (configs/paper/step.yaml, both variants) and on a 3-state model with a
thruster lag (configs/vehicles/bluerov2-heavy_lag_state_space.yaml).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

control = pytest.importorskip("control")

from mpc_depth.analysis.margins import loop_gains, loop_margins, margins_from_gains  # noqa: E402
from mpc_depth.analysis.stability import full_loop_radius  # noqa: E402
from mpc_depth.config import load_scenario  # noqa: E402
from mpc_depth.vehicle.build import design_from_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ("configs/paper/step.yaml", "configs/vehicles/bluerov2-heavy_lag_state_space.yaml")
TOL = 1e-6  # the agreement asked of every margin against the second computation


def _cases():
    for path in SCENARIOS:
        sc = load_scenario(ROOT / path)
        for name, s in sc.variants():
            yield pytest.param(sc, s, id=f"{Path(path).stem}-{name}")


CASES = list(_cases())


def _loop(sc, s):
    """(model, gains, margins, L as a python-control state-space system, the controller's C_y)."""
    model = design_from_scenario(sc)
    p, m = s.prediction_horizon, s.control_horizon
    gains = loop_gains(model, p, m, s.alpha, s.beta)
    margins = margins_from_gains(model, gains, sc.sample_time)
    n, dt = model.A.shape[0], sc.sample_time
    gx, C = gains.g_x.reshape(1, n), model.C.reshape(1, n)
    # the controller: state [u(k−1), x(k−1)], input x(k), output u(k)
    ak = np.block([[np.array([[1.0 + gains.g_u]]), -gx], [np.zeros((n, 1)), np.zeros((n, n))]])
    bk = np.vstack([gx + gains.g_y * C, np.eye(n)])
    ck = np.hstack([np.array([[1.0 + gains.g_u]]), -gx])
    K = control.ss(ak, bk, ck, gx + gains.g_y * C, dt)
    plant = control.ss(model.A, model.B, np.eye(n), np.zeros((n, 1)), dt)
    L = -control.series(plant, K)
    c_y = control.tf([gains.g_y, 0.0], [1.0, -1.0 - gains.g_u], dt)
    return model, gains, margins, L, c_y


def _radius(system) -> float:
    return float(np.abs(control.poles(system)).max())


@pytest.mark.parametrize("sc, s", CASES)
def test_closed_loop_radius_is_the_full_loops(sc, s):
    model, _, margins, L, _ = _loop(sc, s)
    cl = control.feedback(L, 1)
    assert _radius(cl) == pytest.approx(margins.closed_loop_radius, rel=0, abs=1e-9)
    full = full_loop_radius(model, s.prediction_horizon, s.control_horizon, s.alpha, s.beta)
    assert margins.closed_loop_radius == pytest.approx(full, rel=0, abs=1e-12)
    assert margins.closed_loop_radius < 1.0


@pytest.mark.parametrize("sc, s", CASES)
def test_gain_margin_puts_a_closed_loop_pole_on_the_unit_circle(sc, s):
    _, _, margins, L, _ = _loop(sc, s)
    gm = margins.gain_margin
    assert math.isfinite(gm) and gm > 1.0
    assert _radius(control.feedback(gm * L, 1)) == pytest.approx(1.0, rel=0, abs=TOL)
    assert _radius(control.feedback(gm * (1 - 1e-4) * L, 1)) < 1.0
    assert _radius(control.feedback(gm * (1 + 1e-4) * L, 1)) > 1.0
    for k in (0.25, 0.5, 0.9):  # no lower gain margin: stable for every gain below GM
        assert _radius(control.feedback(k * gm * L, 1)) < 1.0
    # the crossover: L real and negative there, 1/|L| = GM
    at = complex(L(np.exp(1j * margins.phase_crossover * sc.sample_time)))
    assert at.real < 0 and abs(at.imag) <= 1e-9 * abs(at)
    assert 1.0 / abs(at) == pytest.approx(gm, rel=TOL)
    assert margins.gain_margin_db == pytest.approx(20 * math.log10(gm), rel=1e-12)


@pytest.mark.parametrize("sc, s", CASES)
def test_phase_margin_at_the_gain_crossover(sc, s):
    _, _, margins, L, _ = _loop(sc, s)
    at = complex(L(np.exp(1j * margins.gain_crossover * sc.sample_time)))
    assert abs(at) == pytest.approx(1.0, rel=0, abs=TOL)
    assert math.degrees(np.angle(at)) + 180.0 == pytest.approx(margins.phase_margin_deg, rel=0, abs=TOL)
    # the only crossover: |L| − 1 changes sign once on a dense grid of python-control's response
    w = np.linspace(1e-4, math.pi / sc.sample_time, 20001)
    mag = np.abs(L(np.exp(1j * w * sc.sample_time)))
    assert np.count_nonzero(np.diff(np.sign(mag - 1.0))) == 1


@pytest.mark.parametrize("sc, s", CASES)
def test_delay_margin_is_the_delay_the_loop_stands(sc, s):
    _, _, margins, L, _ = _loop(sc, s)
    dm, dt = margins.delay_margin_s, sc.sample_time
    w = margins.gain_crossover
    assert complex(L(np.exp(1j * w * dt))) * np.exp(-1j * w * dm) == pytest.approx(-1.0, abs=TOL)
    assert margins.delay_margin_samples == pytest.approx(dm / dt, rel=1e-12)
    below, above = math.floor(margins.delay_margin_samples), math.ceil(margins.delay_margin_samples)
    for d in range(below + 1):
        delay = control.tf([1.0], [1.0] + [0.0] * d, dt)
        assert _radius(control.feedback(L * delay, 1)) < 1.0, d
    delay = control.tf([1.0], [1.0] + [0.0] * above, dt)
    assert _radius(control.feedback(L * delay, 1)) > 1.0


@pytest.mark.parametrize("sc, s", CASES)
def test_sensitivity_peaks_and_noise_to_thrust(sc, s):
    _, _, margins, L, c_y = _loop(sc, s)
    dt = sc.sample_time
    _, _, sm, *_ = control.stability_margins(L, method="poly")
    assert margins.sensitivity_peak == pytest.approx(1.0 / sm, rel=0, abs=TOL)
    S = control.feedback(1, L)
    T = control.feedback(L, 1)
    N = c_y * S
    w = np.concatenate([np.geomspace(1e-5, 1.0, 3000), np.linspace(1.0, math.pi, 6001)]) / dt
    for system, peak in (
        (S, margins.sensitivity_peak),
        (T, margins.complementary_peak),
        (N, margins.noise_to_thrust_peak),
    ):
        gain = np.abs(system(np.exp(1j * w * dt)))
        i = int(gain.argmax())  # then a grid 1000 times finer around the dense grid's best
        fine = np.linspace(w[max(i - 1, 0)], w[min(i + 1, w.size - 1)], 2001)
        dense = max(gain.max(), np.abs(system(np.exp(1j * fine * dt))).max())
        assert dense <= peak * (1 + 1e-12)
        assert peak - dense <= TOL * peak
    at = abs(complex(S(np.exp(1j * margins.sensitivity_peak_frequency * dt))))
    assert at == pytest.approx(margins.sensitivity_peak, rel=0, abs=TOL)
    # RMS gain by Parseval: ‖N‖₂² = (1/2π) ∮ |N(e^{jθ})|² dθ, the mean over M equally spaced points of
    # the circle (exact but for an aliasing term of order radius^M: nil for M = 4096)
    theta = 2 * np.pi * (np.arange(4096) + 0.5) / 4096  # off z = 1, where C_y S is 0/0 for β = 0
    h2 = float(np.mean(np.abs(N(np.exp(1j * theta))) ** 2))
    assert margins.noise_to_thrust_rms == pytest.approx(math.sqrt(h2), rel=TOL)


def test_the_energy_term_filters_the_sensor_noise_on_the_paper_loop():
    """β = 1e-4 against β = 0 at the paper's α and horizons: less thrust per metre of sensor noise
    (peak and RMS), more delay margin and a lower sensitivity peak, at a lower crossover."""
    sc = load_scenario(ROOT / SCENARIOS[0])
    model = design_from_scenario(sc)
    conv = loop_margins(model, 80, 8, 0.01, 0.0, sc.sample_time)
    energy = loop_margins(model, 80, 8, 0.01, 1e-4, sc.sample_time)
    assert energy.noise_to_thrust_rms < 0.6 * conv.noise_to_thrust_rms
    assert energy.noise_to_thrust_peak < 0.5 * conv.noise_to_thrust_peak
    assert energy.delay_margin_s > 2 * conv.delay_margin_s
    assert energy.gain_crossover < conv.gain_crossover
    assert energy.sensitivity_peak < conv.sensitivity_peak


def test_scenario_margins_map_each_variant_and_refuse_a_model_of_two_inputs():
    from types import SimpleNamespace

    from mpc_depth.analysis.margins import FIELDS, LoopGains, scenario_margins

    sc = load_scenario(ROOT / SCENARIOS[0])
    out = scenario_margins(sc)
    assert set(out) == {"conventional", "energy"}
    assert set(out["energy"]) == set(FIELDS)
    bad = SimpleNamespace(A=np.eye(2), B=np.ones((2, 2)), C=np.ones((1, 2)))  # two inputs
    with pytest.raises(ValueError, match="single-input single-output"):
        margins_from_gains(bad, LoopGains(np.zeros(2), 0.0, 0.0), 0.1)
