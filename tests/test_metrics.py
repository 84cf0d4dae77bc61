import math

import numpy as np
import pytest

from mpc_depth.analysis.metrics import (
    abs_error_stats,
    energy,
    reduction_pct,
    saturated_fraction,
    settling_time,
    window_mask,
)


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

    from mpc_depth.vehicle.reference import first_step

    step = lambda levels: SimpleNamespace(kind="step", levels=levels)  # noqa: E731  # a one-line helper reads best as a lambda here
    assert first_step(step([(0.0, 3.0)]), 2.0) == (0.0, 2.0, 3.0)
    assert first_step(step([(0.0, 2.0), (50.0, 3.0)]), 2.0) == (50.0, 2.0, 3.0)  # no step at t = 0
    assert first_step(step([(0.0, 2.0)]), 2.0) is None
    assert first_step(SimpleNamespace(kind="sine"), 0.0) is None


def test_a_step_from_another_depth_settles_as_the_paper_step():
    """Eq. 27 does not depend on z and the controller acts on increments and errors, so the paper's step
    moved 2 m down (start at 2 m, 3 m from t = 0, 2 m from 200 s) is the same run shifted, on the same
    noise: the same settling time, 76 samples (12.67 s) for conventional MPC, 77 for energy-aware."""
    from conftest import PAPER

    from mpc_depth.config import load_scenario
    from mpc_depth.studies.experiment import run_scenario

    paper = {r["controller"]: r for r in run_scenario(load_scenario(PAPER / "step.yaml")).rows}
    moved = load_scenario(PAPER / "step.yaml", ["initial.depth=2.0", "reference.levels=[[0.0, 3.0], [200.0, 2.0]]"])
    rows = {r["controller"]: r for r in run_scenario(moved).rows}
    for name, samples in (("conventional", 76), ("energy", 77)):
        assert rows[name]["settling_time"] == pytest.approx(samples / 6, rel=1e-12)
        assert paper[name]["settling_time"] == pytest.approx(samples / 6, rel=1e-12)
        assert rows[name]["energy"] == pytest.approx(paper[name]["energy"], rel=1e-9)
        assert rows[name]["mean_abs_error"] == pytest.approx(paper[name]["mean_abs_error"], rel=1e-9)


def hand_trajectory(solve_time_us):
    from mpc_depth.loop.simulate import Trajectory

    t = np.arange(6.0)  # Tc = 1 s
    z = np.array([0.0, 0.5, 0.8, 0.95, 1.0, 1.02])
    y = z + np.array([0.1, -0.1, 0.05, 0.0, -0.02, 0.03])
    u = np.array([16.0, 16.0, 4.0, -2.0, 0.0, -16.0])
    ok = np.array([True, True, False, True, True, True])
    active = np.array([True, False, False, False, False, True])
    return Trajectory(
        "x",
        t,
        np.ones(6),
        z,
        np.zeros(6),
        y,
        u,
        np.asarray(solve_time_us, dtype=float) * 1e-6,
        ok,
        np.zeros(6, dtype=int),
        active,
        [""] * 6,
    )


def test_trajectory_metrics_worked_by_hand():
    """Six samples, r = 1: r − y = 0.9, 0.6, 0.15, 0.05, 0.02, −0.05 and r − z = 1, 0.5, 0.2, 0.05, 0, −0.02.
    Error window [1, 5) holds samples 1-4, the steady window [3, 6) samples 3-5."""
    from mpc_depth.analysis.metrics import trajectory_metrics

    m = trajectory_metrics(
        hand_trajectory([1, 2, 3, 4, 100, 5]),
        error_window=(1.0, 5.0),
        steady_windows=[(3.0, 6.0)],
        step=(0.0, 0.0, 1.0),
        band=0.1,
        u_max=16.0,
    )
    expected = {
        "energy": 788.0,  # 3 · 256 + 16 + 4
        "mean_abs_error": 0.82 / 4,
        "max_abs_error": 0.6,  # 0.6 + 0.15 + 0.05 + 0.02
        "mean_abs_error_true": 0.75 / 4,
        "max_abs_error_true": 0.5,  # 0.5 + 0.2 + 0.05 + 0
        "mean_abs_error_steady": 0.12 / 3,
        "mean_abs_error_steady_true": 0.07 / 3,
        "settling_time": 3.0,  # z = 0.95 is the first within 0.1 of 1
        "saturated_fraction": 0.5,
        "active_fraction": 2 / 6,
        "solver_failures": 1,
        # solve times sorted 1, 2, 3, 4, 5, 100 µs: median (3 + 4)/2, p95 at rank 0.95 · 5 = 4.75: 5 + 0.75 · 95
        "solve_time_median_us": 3.5,
        "solve_time_p95_us": 76.25,
        "solve_time_max_us": 100.0,
        # the classical metrics; Tc = 1 s. The error window's r − y: 0.6, 0.15, 0.05, 0.02 at t − 1 = 0…3
        "iae": 0.82,
        "ise": 0.36 + 0.0225 + 0.0025 + 0.0004,
        "itae": 1 * 0.15 + 2 * 0.05 + 3 * 0.02,
        "iae_true": 0.75,  # r − z: 0.5, 0.2, 0.05, 0
        "ise_true": 0.25 + 0.04 + 0.0025,
        "itae_true": 1 * 0.2 + 2 * 0.05,
        # the step 0 → 1: z reaches 0.1 at 0.2 s (0 → 0.5), 0.9 at 2 + 0.1/0.15 s (0.8 → 0.95), peaks at
        # 1.02; it last leaves ±2 % between 3 s (0.95) and 4 s (1.0), meeting 0.98 at 3.6 s
        "overshoot_pct": 2.0,
        "rise_time": 2 + 0.1 / 0.15 - 0.2,
        "settling_time_2pct": 3.6,
        "steady_state_bias": (0.05 + 0.0 - 0.02) / 3,  # r − z over the steady window [3, 6)
        "u_rms": math.sqrt(788.0 / 6),
        "u_peak": 16.0,
        "du_rms": math.sqrt((0 + 144 + 36 + 4 + 256) / 5),  # Δu: 0, −12, −6, 2, −16
        "du_peak": 16.0,
    }
    assert set(m) == set(expected)
    for key, value in expected.items():
        assert m[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    # untimed runs (the batch path records NaN): no percentiles of NaN
    m = trajectory_metrics(
        hand_trajectory([math.nan] * 6), error_window=(1.0, 5.0), steady_windows=[], step=None, band=0.1, u_max=16.0
    )
    for key in (
        "solve_time_median_us",
        "solve_time_p95_us",
        "solve_time_max_us",
        "mean_abs_error_steady",
        "mean_abs_error_steady_true",
        "settling_time",
    ):
        assert math.isnan(m[key]), key
    assert m["mean_abs_error"] == pytest.approx(0.205, rel=1e-12)


def test_windows_include_their_start_and_exclude_their_end():
    t = np.arange(10.0)
    np.testing.assert_array_equal(np.flatnonzero(window_mask(t, [(2.0, 4.0), (7.0, 8.0)])), [2, 3, 7])
    np.testing.assert_array_equal(np.flatnonzero(window_mask(t, [(2.0, 4.0), (3.0, 6.0)])), [2, 3, 4, 5])


def test_a_depth_already_in_the_band_at_the_step_settles_at_once():
    """The step's own sample counts: at the target from t = 10 s on (sample 60 of 1/6 s), settling 0 s."""
    t = np.arange(200) / 6.0
    assert settling_time(t, np.ones(200), (10.0, 0.0, 1.0)) == 0.0
    assert settling_time(t, np.where(t < 10.0 - 1e-9, 0.0, 1.0), (10.0, 0.0, 1.0)) == 0.0


def test_the_saturation_threshold_itself_counts():
    threshold = 16.0 * (1.0 - 1e-6)
    assert saturated_fraction(np.array([threshold, -threshold, np.nextafter(threshold, 0.0), 0.0]), 16.0) == 0.5


def test_metrics_of_a_one_sample_run():
    from mpc_depth.analysis.metrics import trajectory_metrics
    from mpc_depth.loop.simulate import Trajectory

    one = lambda v: np.array([v])  # noqa: E731  # a one-line helper reads best as a lambda here
    for solve_time, median in ((2e-6, 2.0), (math.nan, math.nan)):
        tr = Trajectory(
            "x",
            one(0.0),
            one(1.0),
            one(0.5),
            one(0.0),
            one(0.6),
            one(3.0),
            one(solve_time),
            one(True),
            one(0),
            one(False),
            [""],
        )
        m = trajectory_metrics(tr, error_window=(0.0, 1.0), steady_windows=[], step=None, band=0.1, u_max=16.0)
        assert m["energy"] == 9.0 and m["mean_abs_error"] == pytest.approx(0.4) and m["max_abs_error_true"] == 0.5
        assert m["solve_time_median_us"] == pytest.approx(median, nan_ok=True)


def test_the_edge_of_the_settling_band_is_inside():
    """A step 0 → 1 with a band of 0.25 (both exact in binary): z = 0.75 at t = 2 s is on the edge of the
    band, |0.75 − 1| = 0.25, which counts as settled; so does −0.25 from above, at t = 3 s of the mirror."""
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert settling_time(t, np.array([0.0, 0.5, 0.75, 1.0, 1.0]), (0.0, 0.0, 1.0), 0.25) == 2.0
    assert settling_time(t, np.array([0.0, 1.5, 1.4, 1.25, 1.0]), (0.0, 0.0, 1.0), 0.25) == 3.0


def test_saturated_fraction_of_no_samples_is_nan():
    """An empty run has no fraction: NaN as a float, and one NaN per run of an empty stack."""
    empty = saturated_fraction(np.array([]), 16.0)
    assert isinstance(empty, float) and math.isnan(empty)
    stack = saturated_fraction(np.zeros((3, 0)), np.full(3, 16.0))
    assert stack.shape == (3,) and np.isnan(stack).all()


@pytest.mark.parametrize("steady", [[(0.5, 1.0)], [], [(5.0, 6.0)]])
def test_a_stack_of_runs_has_each_runs_own_metrics(rng, steady):
    """stack_metrics on two runs at once (the batch path: untimed, NaN solve times) gives, entry by entry,
    what each run gives alone; every column is one value per run, NaN columns included (no steady
    window, or one after the run's end)."""
    from mpc_depth.analysis.metrics import stack_metrics

    t = np.arange(7) / 6.0
    r = np.ones((2, 7))
    z = rng.normal(1.0, 0.1, (2, 7))
    y = z + rng.normal(0.0, 0.02, (2, 7))
    u = rng.normal(0.0, 8.0, (2, 7))
    active, ok, st = u > 0, np.array([[True] * 7, [True] * 6 + [False]]), np.full((2, 7), math.nan)
    kw = dict(error_window=(0.0, 1.0), steady_windows=steady, step=(0.0, 0.0, 1.0), band=0.1)
    both = stack_metrics(t, r, z, y, u, active, ok, st, u_max=np.array([16.0, 4.0]), **kw)
    for i, u_max in enumerate((16.0, 4.0)):
        alone = stack_metrics(t, r[i], z[i], y[i], u[i], active[i], ok[i], st[i], u_max=u_max, **kw)
        for key, value in alone.items():
            assert np.shape(both[key]) == (2,), key
            assert both[key][i] == pytest.approx(value, rel=1e-12, nan_ok=True), key


@pytest.mark.parametrize("steady", [[], [(20.0, 200.0)], [(20.0, 200.0), (220.0, 390.0)]])
@pytest.mark.parametrize("n", [2400, 9001])
def test_a_long_stack_gives_each_run_the_bits_it_gets_alone(rng, steady, n):
    """As above on the batch path's shapes: 2400 samples and more than 8,192 (numpy sums in blocks,
    and einsum's order changed with the stack's size past 8,192), an error window that is a slice of
    the run, one steady window (a slice) or two (a mask), the block's one reference as a read-only
    broadcast and untimed NaN solve times. Each run's metrics are bit for bit those it gets in a
    block of its own and as one 1-D run (the one-run path), so a sweep row does not depend on its
    block, a resume, or the path that ran it."""
    from mpc_depth.analysis.metrics import stack_metrics

    N = 5
    t = np.arange(n) / 6.0
    ref = 1.0 + np.sin(np.pi * t / 100.0)
    z = ref + rng.normal(0.0, 0.05, (N, n))
    y = z + rng.normal(0.0, 0.02, (N, n))
    u = rng.normal(0.0, 8.0, (N, n))
    active, ok = u > 10.0, rng.uniform(size=(N, n)) > 0.01
    kw = dict(error_window=(100.0, 400.0), steady_windows=steady, step=(0.0, 0.0, 1.0), band=0.1)
    both = stack_metrics(
        t,
        np.broadcast_to(ref, (N, n)),
        z,
        y,
        u,
        active,
        ok,
        np.broadcast_to(np.nan, (N, n)),
        u_max=np.full(N, 16.0),
        **kw,
    )
    for i in range(N):
        one = slice(i, i + 1)
        alone = stack_metrics(
            t,
            ref[None],
            z[one],
            y[one],
            u[one],
            active[one],
            ok[one],
            np.full((1, n), np.nan),
            u_max=np.array([16.0]),
            **kw,
        )
        single = stack_metrics(t, ref, z[i], y[i], u[i], active[i], ok[i], np.full(n, np.nan), u_max=16.0, **kw)
        for key, value in alone.items():
            for other in (value[0], single[key]):
                assert both[key][i] == other or (np.isnan(other) and np.isnan(both[key][i])), key


def test_metrics_of_a_run_without_samples_are_nan():
    """No samples: no errors, no fraction, no solve times (NaN), no energy and no failures (0)."""
    from mpc_depth.analysis.metrics import stack_metrics

    e = np.array([])
    m = stack_metrics(
        e,
        e,
        e,
        e,
        e,
        e.astype(bool),
        e.astype(bool),
        e,
        error_window=(0.0, 1.0),
        steady_windows=[(0.0, 1.0)],
        step=None,
        band=0.1,
        u_max=16.0,
    )
    assert m["energy"] == 0.0 and m["solver_failures"] == 0
    for key in (
        "mean_abs_error",
        "max_abs_error_true",
        "mean_abs_error_steady",
        "saturated_fraction",
        "active_fraction",
        "solve_time_median_us",
        "solve_time_p95_us",
        "solve_time_max_us",
    ):
        assert isinstance(m[key], float) and math.isnan(m[key]), key


def test_saturated_fraction_of_one_sample():
    assert saturated_fraction(np.array([16.0]), 16.0) == 1.0 and saturated_fraction(np.array([3.0]), 16.0) == 0.0


# ---------------------------------------------------------------------------------------------------
# classical metrics against closed-form responses
#
# The step metrics read crossing times on the straight line between samples, so on a response
# sampled every dt they are exact to about dt²/8 · |x''/x'| at the crossing: dt = 1e-5 s puts that
# under 1e-9 s for the responses below. The integrals are sums over samples (each error held over
# its period Tc), so they are compared with the closed-form sums of a sampled first-order lag,
# e_k = a^k with a = exp(−Tc/τ), and of a sampled critically damped second-order response,
# e_k = (1 + k h) a^k with h = Tc/τ (the exact samples of 1 − z(t) of each).

from mpc_depth.analysis.metrics import (  # noqa: E402  # the classical metrics' own block of tests
    input_stats,
    integral_errors,
    stack_metrics,
    step_metrics,
)

DT = 1e-5  # s, the fine sampling of the continuous closed-form responses


def _first_order(t, tau=1.0):
    return 1.0 - np.exp(-t / tau)


def _second_order(t, zeta, wn):
    """Unit step response of wn² / (s² + 2ζ wn s + wn²), 0 < ζ < 1."""
    wd = wn * math.sqrt(1.0 - zeta**2)
    return 1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta**2) * np.sin(wd * t))


def _bisect(f, lo, hi, level):
    """t in [lo, hi] with f(t) = level, f − level changing sign once there, to 1e-15 s."""
    flo = f(np.array(lo)) - level
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        fm = f(np.array(mid)) - level
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
        if hi - lo < 1e-15:
            break
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("before, after", [(0.0, 1.0), (3.0, 1.0), (-1.0, -1.5)])
def test_first_order_step_rise_settling_overshoot_and_bias(before, after):
    """z = before + (after − before)(1 − e^{−t/τ}), τ = 2 s: rise time (10–90 %) τ ln 9, settling
    into ±2 % τ ln 50, no overshoot, and a bias r − z = (after − before) e^{−t/τ} whose mean over the
    last quarter of the samples is a geometric sum."""
    tau = 2.0
    t = np.arange(int(round(12 * tau / DT)) + 1) * DT
    z = before + (after - before) * _first_order(t, tau)
    r = np.full_like(t, after)
    m = step_metrics(t, r, z, (0.0, before, after))
    assert m["rise_time"] == pytest.approx(tau * math.log(9.0), rel=0, abs=1e-9)
    assert m["settling_time_2pct"] == pytest.approx(tau * math.log(50.0), rel=0, abs=1e-9)
    assert m["overshoot_pct"] == 0.0
    n = t.size
    first = (3 * n) // 4
    a = math.exp(-DT / tau)
    count = n - first
    bias = (after - before) * a**first * (1 - a**count) / (1 - a) / count
    assert m["steady_state_bias"] == pytest.approx(bias, rel=1e-9, abs=0)


def test_second_order_step_against_the_closed_form():
    """ζ = 0.3 with ω_d = π rad/s: the peak is at t = 1 s (a sample), the overshoot
    100·exp(−ζπ/√(1 − ζ²)) %; rise and 2 % settling times against the same response solved by
    bisection on its exact formula (the last exit from the band found on a 1 ms scan first)."""
    zeta = 0.3
    wn = math.pi / math.sqrt(1 - zeta**2)
    t = np.arange(1_200_001) / 1e5  # 0 … 12 s, t = 1 s exactly at sample 100 000
    z = _second_order(t, zeta, wn)
    m = step_metrics(t, np.ones_like(t), z, (0.0, 0.0, 1.0))
    assert m["overshoot_pct"] == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-12)
    f = lambda s: _second_order(s, zeta, wn)  # noqa: E731
    rise = _bisect(f, 0.0, 1.0, 0.9) - _bisect(f, 0.0, 1.0, 0.1)
    assert m["rise_time"] == pytest.approx(rise, rel=0, abs=1e-9)
    scan = np.arange(0.0, 12.0, 1e-3)
    last = int(np.flatnonzero(np.abs(f(scan) - 1) > 0.02)[-1])
    bound = 1.02 if f(scan[last]) > 1 else 0.98
    settle = _bisect(f, scan[last], scan[last + 1], bound)
    assert m["settling_time_2pct"] == pytest.approx(settle, rel=0, abs=1e-9)
    assert 3.0 < settle < 5.0  # 4/(ζ ω_n) = 4.05 s, the textbook estimate


def test_step_metrics_on_a_piecewise_linear_response_are_exact():
    """A ramp from 0 to 1.1 over 11 s, then back to 1 by 12 s, sampled every 1/6 s: the crossings
    lie between samples, where the metrics' straight line is the response itself."""
    t = np.arange(0, 40 * 6 + 1) / 6.0
    z = np.interp(t, [0.0, 11.0, 12.0], [0.0, 1.1, 1.0])
    m = step_metrics(t, np.ones_like(t), z, (0.0, 0.0, 1.0))
    assert m["rise_time"] == pytest.approx(9.0 - 1.0, abs=1e-12)  # 0.1 at 1 s, 0.9 at 9 s
    assert m["overshoot_pct"] == pytest.approx(10.0, abs=1e-10)
    assert m["settling_time_2pct"] == pytest.approx(11.8, abs=1e-12)  # 1.02 on the way down
    assert m["steady_state_bias"] == 0.0


def test_step_metrics_stop_at_the_next_reference_change_and_are_nan_without_a_step():
    """The paper's step goes back to 0 m at 200 s: what follows (here a large swing) is not the first
    step's overshoot. No step, a response that never reaches 90 %, one that is not settled at the end
    and a diverged (non-finite) run give NaN."""
    t = np.arange(2400) / 6.0
    r = np.where(t < 200.0, 1.0, 0.0)
    z = np.where(t < 200.0, _first_order(t, 2.0), -0.5)
    m = step_metrics(t, r, z, (0.0, 0.0, 1.0))
    assert m["overshoot_pct"] == 0.0 and m["settling_time_2pct"] < 10.0
    assert all(math.isnan(v) for v in step_metrics(t, r, z, None).values())
    slow = step_metrics(t, np.ones_like(t), 0.5 * _first_order(t, 2.0), (0.0, 0.0, 1.0))
    assert math.isnan(slow["rise_time"]) and math.isnan(slow["settling_time_2pct"])
    wobbly = np.ones_like(t)
    wobbly[-1] = 1.5
    assert math.isnan(step_metrics(t, np.ones_like(t), wobbly, (0.0, 0.0, 1.0))["settling_time_2pct"])
    diverged = _first_order(t, 2.0)
    diverged[100:] = np.nan
    assert all(math.isnan(v) for v in step_metrics(t, np.ones_like(t), diverged, (0.0, 0.0, 1.0)).values())


def test_steady_state_bias_over_the_steady_windows_inside_the_step_is_signed():
    """r − z with the vehicle 3 mm short of the target from 50 s on: +0.003 m (shallower than a
    downward step's target), over the steady window that lies in the step's segment only."""
    t = np.arange(2400) / 6.0
    r = np.where(t < 200.0, 1.0, 0.0)
    z = np.where(t < 50.0, _first_order(t, 2.0), np.where(t < 200.0, 0.997, 0.01))
    m = step_metrics(t, r, z, (0.0, 0.0, 1.0), [(100.0, 200.0), (220.0, 400.0)])
    assert m["steady_state_bias"] == pytest.approx(0.003, abs=1e-15)


def _geometric(a, n):
    """Σ_{k<n} a^k, Σ k a^k, Σ k² a^k, closed form."""
    s0 = (1 - a**n) / (1 - a)
    s1 = a * (1 - n * a ** (n - 1) + (n - 1) * a**n) / (1 - a) ** 2
    s2 = (
        a
        * (1 + a - (n**2) * a ** (n - 1) + (2 * n**2 - 2 * n - 1) * a**n - ((n - 1) ** 2) * a ** (n + 1))
        / (1 - a) ** 3
    )
    return s0, s1, s2


def test_integral_errors_of_a_sampled_first_order_lag():
    """e_k = a^k (a = e^{−Tc/τ}, Tc = 1/6 s, τ = 5 s) over 2400 samples from t = 0:
    IAE = Tc Σ a^k, ISE = Tc Σ a^{2k}, ITAE = Tc² Σ k a^k (geometric sums)."""
    tc, tau, n = 1 / 6, 5.0, 2400
    t = np.arange(n) * tc
    a = math.exp(-tc / tau)
    e = a ** np.arange(n)
    got = integral_errors(t, e, (0.0, n * tc), tc)
    s0, s1, _ = _geometric(a, n)
    assert got["iae"] == pytest.approx(tc * s0, rel=1e-9, abs=0)
    assert got["ise"] == pytest.approx(tc * _geometric(a * a, n)[0], rel=1e-9, abs=0)
    assert got["itae"] == pytest.approx(tc * tc * s1, rel=1e-9, abs=0)
    # the sign of the error does not matter, and a window in the middle counts time from its start
    assert integral_errors(t, -e, (0.0, n * tc), tc) == got
    late = integral_errors(t, e, (100 * tc, n * tc), tc)
    assert late["iae"] == pytest.approx(tc * a**100 * _geometric(a, n - 100)[0], rel=1e-9, abs=0)
    assert late["itae"] == pytest.approx(tc * tc * a**100 * _geometric(a, n - 100)[1], rel=1e-9, abs=0)


def test_integral_errors_of_a_sampled_critically_damped_response():
    """1 − z(t) = (1 + t/τ) e^{−t/τ} (two poles at −1/τ), sampled: e_k = (1 + k h) a^k, h = Tc/τ:
    IAE = Tc (S0 + h S1), ISE = Tc (S0 + 2h S1 + h² S2) at a², ITAE = Tc² (S1 + h S2)."""
    tc, tau, n = 1 / 6, 3.0, 2400
    h, a = tc / tau, math.exp(-tc / tau)
    k = np.arange(n)
    t = k * tc
    e = (1 + k * h) * a**k
    got = integral_errors(t, e, (0.0, n * tc), tc)
    s0, s1, s2 = _geometric(a, n)
    q0, q1, q2 = _geometric(a * a, n)
    assert got["iae"] == pytest.approx(tc * (s0 + h * s1), rel=1e-9, abs=0)
    assert got["ise"] == pytest.approx(tc * (q0 + 2 * h * q1 + h * h * q2), rel=1e-9, abs=0)
    assert got["itae"] == pytest.approx(tc * tc * (s1 + h * s2), rel=1e-9, abs=0)
    # the closed-form sums themselves, against a plain loop (a check of the test's algebra)
    assert s2 == pytest.approx(sum(j * j * a**j for j in range(n)), rel=1e-12)


def test_input_stats_of_a_sampled_sine():
    """u_k = A sin(2πk/P), P = 25 samples per period, N + 1 = 4P + 1 samples: over whole periods
    Σ u² = N A²/2 (the last sample is sin 8π = 0 and adds nothing) and Σ Δu² = N · 2A² sin²(π/P);
    the increment 2A sin(π/P) cos(2π(k − ½)/P) reaches its peak at k = 13 (cos π = −1)."""
    amp, period, n = 7.5, 25, 100
    k = np.arange(n + 1)
    u = amp * np.sin(2 * np.pi * k / period)
    got = input_stats(u)
    assert got["u_rms"] == pytest.approx(math.sqrt(n * amp**2 / 2 / (n + 1)), rel=1e-12)
    assert got["du_rms"] == pytest.approx(math.sqrt(2) * amp * math.sin(math.pi / period), rel=1e-12)
    assert got["du_peak"] == pytest.approx(2 * amp * math.sin(math.pi / period), rel=1e-12)
    assert input_stats(np.array([3.0, -5.0, 2.0]))["u_peak"] == 5.0
    one = input_stats(np.array([4.0]))
    assert one["u_rms"] == 4.0 and math.isnan(one["du_rms"]) and math.isnan(one["du_peak"])


def test_stack_metrics_carries_the_classical_columns_row_by_row():
    """Each run of a stack gets the same classical metrics as alone; the measured-depth integrals
    read r − y and the true-depth ones r − z."""
    rng = np.random.default_rng(3)
    t = np.arange(600) / 6.0
    r = np.ones_like(t)
    z = np.stack([_first_order(t, 2.0), _first_order(t, 3.0)])
    y = z + 0.02 * rng.standard_normal(z.shape)
    u = rng.standard_normal(z.shape)
    common = dict(error_window=(0.0, 100.0), steady_windows=[(20.0, 100.0)], step=(0.0, 0.0, 1.0), band=0.1)
    flags = np.zeros(z.shape, dtype=bool)
    times = np.full(z.shape, np.nan)
    stacked = stack_metrics(t, np.stack([r, r]), z, y, u, flags, ~flags, times, u_max=np.array([16.0, 16.0]), **common)
    for i in range(2):
        alone = stack_metrics(t, r, z[i], y[i], u[i], flags[i], ~flags[i], times[i], u_max=16.0, **common)
        for key in (
            "overshoot_pct",
            "rise_time",
            "settling_time_2pct",
            "steady_state_bias",
            "iae",
            "itae_true",
            "du_rms",
        ):
            assert stacked[key][i] == alone[key], key
        assert alone["iae"] == pytest.approx(np.abs(r - y[i]).sum() / 6.0, rel=1e-12)
        assert alone["ise_true"] == pytest.approx(((r - z[i]) ** 2).sum() / 6.0, rel=1e-12)
        assert alone["rise_time"] == pytest.approx((2.0, 3.0)[i] * math.log(9.0), abs=1e-3)


def test_a_sweep_summarises_the_classical_metrics_and_fronts_on_one(tmp_path):
    """sweep_summary.csv carries mean and std of the classical metrics over seeds, and a sweep file's
    pareto axis can be one of them (here ITAE on the true depth against Σu²)."""
    import csv

    from conftest import PAPER

    import mpc_depth

    sweep_file = tmp_path / "itae.yaml"
    sweep_file.write_text(
        f"name: itae\nbase: {PAPER / 'step.yaml'}\ngrid:\n  controller.beta: [0.0, 1.0e-4, 1.0e-3]\n"
        "seeds: 2\npareto: {x: energy, y: itae_true}\n"
    )
    res = mpc_depth.sweep(sweep_file, out=tmp_path / "out")
    rows = list(csv.DictReader(open(tmp_path / "out" / "sweep.csv")))
    summary = list(csv.DictReader(open(tmp_path / "out" / "sweep_summary.csv")))
    for cell in summary:
        values = [float(r["itae_true"]) for r in rows if r["cell"] == cell["cell"]]
        assert float(cell["itae_true_mean"]) == pytest.approx(np.mean(values), rel=1e-12)
        assert float(cell["rise_time_std"]) >= 0.0
    assert res.knee is not None and "itae_true_mean" in res.knee
