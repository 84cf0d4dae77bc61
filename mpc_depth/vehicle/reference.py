"""Reference depth r(t) for the reference kinds of a scenario: step, sine, triangle, waypoints."""

from __future__ import annotations

import numpy as np


def step_signal(t: np.ndarray, levels: list[tuple[float, float]], before: float) -> np.ndarray:
    """Piecewise constant: each (time, depth) holds from that time on; `before` until the first."""
    times = np.array([lv[0] for lv in levels], dtype=float)
    depths = np.array([lv[1] for lv in levels], dtype=float)
    idx = np.searchsorted(times, t, side="right") - 1
    return np.where(idx >= 0, depths[np.clip(idx, 0, None)], before)


def sine_signal(t: np.ndarray, amplitude: float, period: float, offset: float) -> np.ndarray:
    return offset + amplitude * np.sin(2.0 * np.pi * t / period)


def triangle_signal(t: np.ndarray, low: float, high: float, period: float) -> np.ndarray:
    """From `low` at t = 0 up to `high` at period/2 and back (eq. 32 with low 0, high 2, period 200)."""
    phase = np.mod(t / period, 1.0)
    return low + (high - low) * (1.0 - np.abs(2.0 * phase - 1.0))


def waypoints_signal(t: np.ndarray, points: list[tuple[float, float]]) -> np.ndarray:
    """Linear interpolation between (time, depth) points, held constant outside them."""
    times = np.array([p[0] for p in points], dtype=float)
    depths = np.array([p[1] for p in points], dtype=float)
    return np.interp(t, times, depths)


def reference_signal(spec, t: np.ndarray, initial_depth: float = 0.0) -> np.ndarray:
    """r(t) for a scenario's reference spec (anything with `kind` and that kind's fields)."""
    t = np.asarray(t, dtype=float)
    if spec.kind == "step":
        return step_signal(t, spec.levels, before=initial_depth)
    if spec.kind == "sine":
        return sine_signal(t, spec.amplitude, spec.period, spec.offset)
    if spec.kind == "triangle":
        return triangle_signal(t, spec.low, spec.high, spec.period)
    if spec.kind == "waypoints":
        return waypoints_signal(t, spec.points)
    raise ValueError(f"unknown reference kind {spec.kind!r}; allowed: step, sine, triangle, waypoints")


def first_step(spec, initial_depth: float) -> tuple[float, float, float] | None:
    """(time, depth before, depth after) of the reference's first step, or None if it has none."""
    if spec.kind != "step":
        return None
    previous = initial_depth
    for time, depth in spec.levels:
        if depth != previous:
            return float(time), float(previous), float(depth)
        previous = depth
    return None
