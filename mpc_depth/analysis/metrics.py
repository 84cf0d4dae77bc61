"""Metrics of a closed-loop run: energy (eq. 28), reduction (eq. 29), errors over windows,
settling time, saturation, solver failures and solve time. Pure functions of arrays."""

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
