"""Metrics of a closed-loop run: energy (eq. 28), reduction (eq. 29), errors over windows,
settling time, saturation, solver failures and solve time. Pure functions of arrays."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

# the columns of metrics.csv, in order (DESIGN.md); more follow them
COLUMNS = [
    "scenario", "controller", "alpha", "beta", "prediction_horizon", "control_horizon", "solver", "seed",
    "energy", "reduction_pct", "mean_abs_error", "max_abs_error", "mean_abs_error_steady",
    "mean_abs_error_true", "max_abs_error_true", "settling_time", "saturated_fraction",
    "solver_failures", "solve_time_median_us",
]
EXTRA_COLUMNS = ["u_max", "state", "reference_preview", "uncertainty", "noise_std", "baseline",
                 "baseline_energy", "active_fraction", "solve_time_p95_us", "solve_time_max_us",
                 # issue 7: electrical energy (energy.py), the true-depth steady error, trim and disturbances
                 "mean_abs_error_steady_true", "thruster_energy_j", "energy_j", "energy_wh", "mean_power_w",
                 "endurance_h", "baseline_energy_j", "reduction_j_pct", "u_trim", "disturbed"]


def energy(u: np.ndarray) -> float:
    """Σ u_k² over all samples, in N² (eq. 28)."""
    u = np.asarray(u, dtype=float)
    return float(u @ u)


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


def abs_error_stats(error: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """(mean, max) of |error| over the masked samples; NaN when the mask is empty."""
    e = np.abs(np.asarray(error, dtype=float)[mask])
    if e.size == 0:
        return math.nan, math.nan
    return float(e.mean()), float(e.max())


def settling_time(t: np.ndarray, z: np.ndarray, step: tuple[float, float, float] | None, band: float = 0.1) -> float:
    """Time from the step until the first sample whose true depth is within ±band·|step size| of
    the target (the paper's reading: 12.67 s is 76 samples of 1/6 s); NaN without a step or entry."""
    if step is None:
        return math.nan
    t_step, before, after = step
    t = np.asarray(t, dtype=float)
    tol = band * abs(after - before)
    after_step = t >= t_step - 1e-9
    inside = np.flatnonzero(after_step & (np.abs(np.asarray(z) - after) <= tol))
    if inside.size == 0:
        return math.nan
    return float(t[inside[0]] - t_step)


def saturated_fraction(u: np.ndarray, u_max: float, rtol: float = 1e-6) -> float:
    """Fraction of samples with the input at its limit, within rtol·u_max (an interior-point
    back-end stops a hair inside the bound)."""
    u = np.asarray(u, dtype=float)
    return float(np.mean(np.abs(u) >= u_max * (1.0 - rtol))) if u.size else math.nan


def trajectory_metrics(traj, *, error_window: tuple[float, float], steady_windows: Sequence[tuple[float, float]],
                       step: tuple[float, float, float] | None, band: float, u_max: float) -> dict[str, float]:
    """The metric columns of one run (no reduction: that needs the baseline)."""
    err_meas = traj.r - traj.y
    err_true = traj.r - traj.z
    win = window_mask(traj.t, [error_window])
    mean_m, max_m = abs_error_stats(err_meas, win)
    mean_t, max_t = abs_error_stats(err_true, win)
    steady = window_mask(traj.t, steady_windows) if steady_windows else None
    mean_s = abs_error_stats(err_meas, steady)[0] if steady_windows else math.nan
    mean_s_true = abs_error_stats(err_true, steady)[0] if steady_windows else math.nan
    st_us = np.asarray(traj.solve_time, dtype=float) * 1e6
    if st_us.size and np.isnan(st_us[0]):  # not timed (the batch path): no percentiles of NaN
        st_us = st_us[:0]
    return {
        "energy": energy(traj.u),
        "mean_abs_error": mean_m,
        "max_abs_error": max_m,
        "mean_abs_error_steady": mean_s,
        "mean_abs_error_steady_true": mean_s_true,
        "mean_abs_error_true": mean_t,
        "max_abs_error_true": max_t,
        "settling_time": settling_time(traj.t, traj.z, step, band),
        "saturated_fraction": saturated_fraction(traj.u, u_max),
        "solver_failures": traj.solver_failures,
        "active_fraction": float(np.mean(traj.active)) if len(traj.active) else math.nan,
        "solve_time_median_us": float(np.median(st_us)) if st_us.size else math.nan,
        "solve_time_p95_us": float(np.percentile(st_us, 95)) if st_us.size else math.nan,
        "solve_time_max_us": float(st_us.max()) if st_us.size else math.nan,
    }
