"""Metrics of a closed-loop run: energy (eq. 28), reduction (eq. 29), errors over windows,
settling time, saturation, solver failures and solve time, and the classical ones of a control
engineer: overshoot, rise and 2 % settling time and the signed steady-state bias of a step; IAE, ISE
and ITAE; RMS and peak of u and Δu. Pure functions of arrays."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

# the columns of metrics.csv, in order (DESIGN.md); more follow them
COLUMNS = [
    "scenario",
    "controller",
    "alpha",
    "beta",
    "prediction_horizon",
    "control_horizon",
    "solver",
    "seed",
    "energy",
    "reduction_pct",
    "mean_abs_error",
    "max_abs_error",
    "mean_abs_error_steady",
    "mean_abs_error_true",
    "max_abs_error_true",
    "settling_time",
    "saturated_fraction",
    "solver_failures",
    "solve_time_median_us",
]
EXTRA_COLUMNS = [
    "u_max",
    "state",
    "reference_preview",
    "uncertainty",
    "noise_std",
    "baseline",
    "baseline_energy",
    "active_fraction",
    "solve_time_p95_us",
    "solve_time_max_us",
    # issue 7: electrical energy (energy.py), the true-depth steady error, trim and disturbances
    "mean_abs_error_steady_true",
    "thruster_energy_j",
    "energy_j",
    "energy_wh",
    "mean_power_w",
    "endurance_h",
    "baseline_energy_j",
    "reduction_j_pct",
    "u_trim",
    "disturbed",
    # the time the loop stopped on a runaway or non-finite state (kernel.state_ok), else empty
    "diverged_at",
]

# the classical loop metrics (step_metrics, integral_errors, input_stats), after every column above
CLASSICAL_COLUMNS = [
    "overshoot_pct",
    "rise_time",
    "settling_time_2pct",
    "steady_state_bias",
    "iae",
    "ise",
    "itae",
    "iae_true",
    "ise_true",
    "itae_true",
    "u_rms",
    "u_peak",
    "du_rms",
    "du_peak",
]
EXTRA_COLUMNS = EXTRA_COLUMNS + CLASSICAL_COLUMNS


def energy(u: np.ndarray):
    """Σ u_k² over the samples (the last axis), in N² (eq. 28): a float for one run, an array for a
    stack of runs."""
    u = np.asarray(u, dtype=float)
    # numpy's pairwise sum of each row: the same bits for a run alone, as a 1-D array, or in a stack
    # of any size (u @ u and einsum sum in other orders, and einsum's depends on the stack's size
    # past 8,192 samples: a resumed sweep's rows would differ in the last bits)
    total = (u * u).sum(axis=-1)
    return float(total) if u.ndim == 1 else total


def reduction_pct(baseline_energy: float, energy_value: float) -> float:
    """Energy saved against the baseline, in % of the baseline's (eq. 29)."""
    if baseline_energy == 0.0:
        return math.nan
    return 100.0 * (baseline_energy - energy_value) / baseline_energy


def window_mask(t: np.ndarray, windows: Sequence[tuple[float, float]]) -> np.ndarray:
    """Samples with a <= t < b in any of the half-open windows [a, b)."""
    t = np.asarray(t, dtype=float)
    mask = np.zeros(t.shape, dtype=bool)
    eps = 1e-9 * max(1.0, float(np.abs(t).max()) if t.size else 1.0)
    for a, b in windows:
        mask |= (t >= a - eps) & (t < b - eps)
    return mask


def _scalar(x):
    return float(x) if np.ndim(x) == 0 else x


def abs_error_stats(error: np.ndarray, mask: np.ndarray):
    """(mean, max) of |error| over the masked samples (the last axis); NaN when the mask is empty."""
    return _abs_stats(np.abs(np.asarray(error, dtype=float)), mask)


def _abs_stats(a: np.ndarray, mask: np.ndarray):
    # a row's metrics must not depend on its stack: numpy sums each row of a C-ordered stack, or of
    # a slice of its last axis, as it sums one run (tested); a mask that is not one slice (several
    # windows) is copied out in C order
    on = np.flatnonzero(mask)
    if on.size and on[-1] - on[0] + 1 == on.size and a.flags.c_contiguous:
        e = a[..., on[0] : on[-1] + 1]  # one window: a view, no copy
    else:
        e = np.ascontiguousarray(a[..., mask])
    if e.shape[-1] == 0:
        nan = np.full(e.shape[:-1], math.nan)
        return _scalar(nan), _scalar(nan.copy())
    return _scalar(e.mean(axis=-1)), _scalar(e.max(axis=-1))


def settling_time(t: np.ndarray, z: np.ndarray, step: tuple[float, float, float] | None, band: float = 0.1):
    """Time from the step until the first sample whose true depth is within ±band·|step size| of
    the target (the paper's reading: 12.67 s is 76 samples of 1/6 s); NaN without a step or entry.
    `z` is one run or a stack of runs (samples on the last axis)."""
    z = np.asarray(z, dtype=float)
    if step is None:
        return _scalar(np.full(z.shape[:-1], math.nan))
    t_step, before, after = step
    t = np.asarray(t, dtype=float)
    tol = band * abs(after - before)
    inside = (t >= t_step - 1e-9) & (np.abs(z - after) <= tol)
    first = np.argmax(inside, axis=-1)
    out = np.where(inside.any(axis=-1), t[first] - t_step, math.nan)
    return _scalar(out)


def saturated_fraction(u: np.ndarray, u_max, rtol: float = 1e-6, u_min=None):
    """Fraction of samples with the input at its limit, within rtol·u_max (an interior-point
    back-end stops a hair inside the bound). `u_max` is a number, or one per run of a stack;
    `u_min` likewise, the lower limit of an asymmetric box (None: −u_max)."""
    u = np.asarray(u, dtype=float)
    if u.shape[-1] == 0:
        return _scalar(np.full(u.shape[:-1], math.nan))
    limit = np.asarray(u_max, dtype=float)[..., None] * (1.0 - rtol)
    if u_min is None:
        at = np.abs(u) >= limit
    else:
        at = (u >= limit) | (u <= np.asarray(u_min, dtype=float)[..., None] * (1.0 - rtol))
    return _scalar(np.count_nonzero(at, axis=-1) / u.shape[-1])  # the mean, exactly


# ---------------------------------------------------------------------------------------------------
# classical metrics: a step's overshoot, rise, 2 % settling and bias; integral errors; input sizes

STEP_KEYS = ("overshoot_pct", "rise_time", "settling_time_2pct", "steady_state_bias")
RISE_LEVELS = (0.1, 0.9)  # rise time: from 10 % to 90 % of the step
SETTLING_BAND_2PCT = 0.02  # settling_time_2pct: the classical ±2 % band


def step_segment(t: np.ndarray, r: np.ndarray, step: tuple[float, float, float]) -> tuple[int, int]:
    """[start, end) of the samples that answer the step: from the first sample at or after the step
    time until the reference first leaves the step's target (the next level), or the run's end."""
    t_step, before, after = step
    start = int(np.searchsorted(t, t_step - 1e-9 * max(1.0, abs(t_step))))
    tol = 1e-12 * max(1.0, abs(after), abs(before))
    off = np.flatnonzero(np.abs(r[start:] - after) > tol)
    return start, start + int(off[0]) if off.size else t.size


def _crossing(t: np.ndarray, x: np.ndarray, k: int, level: float) -> float:
    """The time between samples k − 1 and k where the straight line through them meets `level`."""
    x0, x1 = x[k - 1], x[k]
    return float(t[k - 1] + (level - x0) / (x1 - x0) * (t[k] - t[k - 1]))


def _first_reach(t: np.ndarray, x: np.ndarray, level: float) -> float:
    """The first time x reaches `level` (from below), linear between samples; NaN if it never does."""
    k = np.flatnonzero(x >= level)
    if not k.size:
        return math.nan
    k0 = int(k[0])
    return float(t[k0]) if k0 == 0 else _crossing(t, x, k0, level)


def _settled_from(t: np.ndarray, x: np.ndarray, band: float) -> float:
    """The time from which x stays within 1 ± band: the last exit from the band, linear between the
    last sample outside and the next; NaN when the last sample is outside. The band's edge is inside
    (to 1e-12 of the band: 1.02 − 1 is 0.020000000000000018 in floating point)."""
    outside = np.flatnonzero(np.abs(x - 1.0) > band * (1.0 + 1e-12))
    if not outside.size:
        return float(t[0])
    j = int(outside[-1])
    if j == x.size - 1:
        return math.nan
    bound = 1.0 + band if x[j] > 1.0 else 1.0 - band
    return _crossing(t, x, j + 1, bound)


def step_metrics_1d(
    t: np.ndarray,
    r: np.ndarray,
    z: np.ndarray,
    step: tuple[float, float, float] | None,
    steady_windows: Sequence[tuple[float, float]] = (),
) -> dict[str, float]:
    """The step response of one run, on the true depth z over the step's segment (`step_segment`),
    with x = (z − before)/(after − before) the response scaled to go from 0 to 1:

    overshoot_pct       100 · max(0, max x − 1)                                 (%)
    rise_time           t(x first reaches 0.9) − t(x first reaches 0.1)         (s)
    settling_time_2pct  t(x last enters 1 ± 0.02 for good) − t_step             (s)
    steady_state_bias   mean(r − z) over the steady windows in the segment, or
                        over the segment's last quarter without them            (m, signed)

    Times are read between samples on the straight line through the two neighbours (exact for a
    piecewise-linear response). NaN without a step, without a sample past it, or for a run with a
    non-finite depth (a diverged loop); rise and settling NaN when never reached / never settled."""
    nan = dict.fromkeys(STEP_KEYS, math.nan)
    if step is None or not np.isfinite(z).all():
        return nan
    t_step, before, after = step
    start, end = step_segment(t, r, step)
    if end - start < 1 or after == before:
        return nan
    ts, zs, rs = t[start:end], z[start:end], r[start:end]
    x = (zs - before) / (after - before)
    t_lo, t_hi = (_first_reach(ts, x, level) for level in RISE_LEVELS)
    steady = window_mask(ts, steady_windows) if steady_windows else np.zeros(ts.shape, dtype=bool)
    if not steady.any():
        steady = np.zeros(ts.shape, dtype=bool)
        steady[(3 * ts.size) // 4 :] = True
    return {
        "overshoot_pct": 100.0 * max(0.0, float(x.max()) - 1.0),
        "rise_time": t_hi - t_lo,
        "settling_time_2pct": _settled_from(ts, x, SETTLING_BAND_2PCT) - t_step,
        "steady_state_bias": float(np.ascontiguousarray((rs - zs)[steady]).mean()),
    }


def step_metrics(t, r, z, step, steady_windows: Sequence[tuple[float, float]] = ()) -> dict:
    """`step_metrics_1d` of one run (floats) or of each run of a stack (runs × samples: arrays)."""
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)
    z = np.asarray(z, dtype=float)
    if z.ndim == 1:
        return step_metrics_1d(t, np.broadcast_to(r, z.shape), z, step, steady_windows)
    r = np.broadcast_to(r, z.shape)
    rows = [step_metrics_1d(t, r[i], z[i], step, steady_windows) for i in range(z.shape[0])]
    return {k: np.array([row[k] for row in rows], dtype=float) for k in STEP_KEYS}


def sample_period(t: np.ndarray) -> float:
    """Tc of evenly spaced sample times: (t_last − t_first)/(n − 1); NaN for fewer than 2 samples."""
    t = np.asarray(t, dtype=float)
    return float((t[-1] - t[0]) / (t.size - 1)) if t.size >= 2 else math.nan


def integral_errors(t, error, window: tuple[float, float], sample_time: float | None = None) -> dict:
    """IAE, ISE and ITAE of `error` (one run, or runs × samples) over the half-open window [a, b),
    as sums over its samples (each sample's error held over its period Tc):

    iae  = Tc Σ |e_k|             (m·s)
    ise  = Tc Σ e_k²              (m²·s)
    itae = Tc Σ (t_k − a) |e_k|   (m·s²; time from the window's start)

    NaN for an empty window or a non-finite error (a diverged loop). Tc is `sample_time`, or
    `sample_period(t)` when not given."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(error, dtype=float)
    tc = sample_period(t) if sample_time is None else float(sample_time)
    mask = window_mask(t, [window])
    on = np.flatnonzero(mask)
    if not on.size:
        nan = _scalar(np.full(e.shape[:-1], math.nan))
        return {"iae": nan, "ise": nan, "itae": nan}
    a = np.ascontiguousarray(np.abs(e[..., mask]))
    age = t[mask] - float(window[0])
    return {
        "iae": _scalar(tc * a.sum(axis=-1)),
        "ise": _scalar(tc * (a * a).sum(axis=-1)),
        "itae": _scalar(tc * (a * age).sum(axis=-1)),
    }


def input_stats(u) -> dict:
    """RMS and peak of the input u and of its increments Δu_k = u_k − u_{k−1} between consecutive
    samples (k = 1 … N − 1), over the whole run (one run, or runs × samples):

    u_rms = √(Σ u_k² / N),  u_peak = max |u_k|,  du_rms = √(Σ Δu_k² / (N − 1)),  du_peak = max |Δu_k|

    in the unit of u (N for thrust). NaN where there are no samples (no increments) or a non-finite u."""
    u = np.asarray(u, dtype=float)
    n = u.shape[-1]
    nan = _scalar(np.full(u.shape[:-1], math.nan))
    out = {"u_rms": nan, "u_peak": nan, "du_rms": nan, "du_peak": nan}
    if n >= 1:
        out["u_rms"] = _scalar(np.sqrt((u * u).sum(axis=-1) / n))
        out["u_peak"] = _scalar(np.abs(u).max(axis=-1))
    if n >= 2:
        du = np.diff(u, axis=-1)
        out["du_rms"] = _scalar(np.sqrt((du * du).sum(axis=-1) / (n - 1)))
        out["du_peak"] = _scalar(np.abs(du).max(axis=-1))
    return out


def _solve_time_stats(solve_time: np.ndarray) -> tuple:
    solve_time = np.asarray(solve_time, dtype=float)
    if solve_time.shape[-1] == 0 or np.isnan(solve_time[..., 0]).all():  # not timed (the batch path)
        nan = _scalar(np.full(solve_time.shape[:-1], math.nan))
        return nan, nan, nan
    st_us = solve_time * 1e6
    import warnings

    with warnings.catch_warnings():  # a diverged run has NaN times after it stopped
        warnings.simplefilter("ignore", RuntimeWarning)
        return (
            _scalar(np.nanmedian(st_us, axis=-1)),
            _scalar(np.nanpercentile(st_us, 95, axis=-1)),
            _scalar(np.nanmax(st_us, axis=-1)),
        )


def _abs_difference(a, b) -> np.ndarray:
    out = np.subtract(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return np.abs(out, out=out)


def stack_metrics(
    t,
    r,
    z,
    y,
    u,
    active,
    ok,
    solve_time,
    *,
    error_window: tuple[float, float],
    steady_windows: Sequence[tuple[float, float]],
    step: tuple[float, float, float] | None,
    band: float,
    u_max,
    u_min=None,
) -> dict:
    """The metric columns (no reduction: that needs the baseline) of one run, or of a stack of runs
    of one length (arrays runs × samples, one u_max per run): floats, or one array entry per run."""
    abs_meas = _abs_difference(r, y)  # each |error| once, for every window
    abs_true = _abs_difference(r, z)
    win = window_mask(t, [error_window])
    mean_m, max_m = _abs_stats(abs_meas, win)
    mean_t, max_t = _abs_stats(abs_true, win)
    shape = np.shape(u)[:-1]
    if steady_windows:
        steady = window_mask(t, steady_windows)
        mean_s = _abs_stats(abs_meas, steady)[0]
        mean_s_true = _abs_stats(abs_true, steady)[0]
    else:
        mean_s = mean_s_true = _scalar(np.full(shape, math.nan))
    median, p95, worst = _solve_time_stats(solve_time)
    n = np.shape(u)[-1]
    tc = sample_period(t)
    meas = integral_errors(t, abs_meas, error_window, tc)
    true = integral_errors(t, abs_true, error_window, tc)
    classical = {
        **step_metrics(t, r, z, step, steady_windows),
        **meas,
        **{f"{k}_true": v for k, v in true.items()},
        **input_stats(u),
    }
    return {
        "energy": energy(u),
        "mean_abs_error": mean_m,
        "max_abs_error": max_m,
        "mean_abs_error_steady": mean_s,
        "mean_abs_error_steady_true": mean_s_true,
        "mean_abs_error_true": mean_t,
        "max_abs_error_true": max_t,
        "settling_time": settling_time(t, z, step, band),
        "saturated_fraction": saturated_fraction(u, u_max, u_min=u_min),
        "solver_failures": _scalar(np.count_nonzero(~np.asarray(ok, dtype=bool), axis=-1)) if n else 0,
        "active_fraction": _scalar(np.count_nonzero(active, axis=-1) / n) if n else math.nan,  # the mean, exactly
        "solve_time_median_us": median,
        "solve_time_p95_us": p95,
        "solve_time_max_us": worst,
        **classical,
    }


def trajectory_metrics(
    traj,
    *,
    error_window: tuple[float, float],
    steady_windows: Sequence[tuple[float, float]],
    step: tuple[float, float, float] | None,
    band: float,
    u_max: float,
) -> dict[str, float]:
    """The metric columns of one run (no reduction: that needs the baseline)."""
    m = stack_metrics(
        traj.t,
        traj.r,
        traj.z,
        traj.y,
        traj.u,
        traj.active,
        traj.ok,
        traj.solve_time,
        error_window=error_window,
        steady_windows=steady_windows,
        step=step,
        band=band,
        u_max=u_max,
    )
    m["solver_failures"] = int(m["solver_failures"])
    return m
