"""Summaries of a sweep: mean and std over seeds per cell, the energy/error Pareto front, its knee."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def _num(value) -> float:
    if value is None or value == "":
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def summarize(rows: Sequence[dict], cells: Sequence[dict], metrics: Sequence[str]) -> list[dict]:
    """One row per cell: the grid values (`cells[i]`), how many seeds ran fine, mean and std
    (ddof = 1; 0 for one seed) of each metric over the seeds whose status is ok, NaN where none is.
    Computed per metric over all rows at once (a sweep may hold tens of thousands)."""
    if not rows:
        return []
    cell_of = np.array([int(r["cell"]) for r in rows])
    ok = np.array([r["status"] == "ok" for r in rows])
    present, index = np.unique(cell_of, return_inverse=True)
    runs = np.bincount(index, minlength=len(present))
    runs_ok = np.bincount(index, weights=ok, minlength=len(present)).astype(int)
    out = [
        {"cell": int(c), **cells[int(c)], "runs": int(n), "runs_ok": int(k)} for c, n, k in zip(present, runs, runs_ok)
    ]
    for m in metrics:
        values = np.array([_num(r.get(m)) for r in rows], dtype=float)  # a failed run's row may lack them
        use = ok & np.isfinite(values)
        count = np.bincount(index, weights=use, minlength=len(present))
        total = np.bincount(index, weights=np.where(use, values, 0.0), minlength=len(present))
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = total / count
            dev = np.where(use, values - mean[index], 0.0)
            var = np.bincount(index, weights=dev * dev, minlength=len(present)) / (count - 1)
        std = np.where(count > 1, np.sqrt(var), np.where(count == 1, 0.0, math.nan))
        mean = np.where(count > 0, mean, math.nan)
        for summary, a, b in zip(out, mean.tolist(), std.tolist()):
            summary[f"{m}_mean"] = a
            summary[f"{m}_std"] = b
    return out


def non_dominated(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Mask of the points no other point beats in both x and y (both minimised); NaN points are
    never on the front. Ties: identical points are all kept."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    finite = np.isfinite(x) & np.isfinite(y)
    mask = np.zeros(x.shape, dtype=bool)
    idx = np.flatnonzero(finite)
    order = idx[np.lexsort((y[idx], x[idx]))]  # by x, then y
    best_y = math.inf
    last = None
    for i in order:
        if y[i] < best_y:
            mask[i] = True
            best_y = y[i]
            last = i
        elif last is not None and x[i] == x[last] and y[i] == y[last]:
            mask[i] = True
    return mask


def knee_index(x: np.ndarray, y: np.ndarray) -> int | None:
    """The front point farthest from the chord between its two ends, axes scaled to [0, 1]:
    where a little more energy stops buying much accuracy. None for an empty front.

    Ties go to the first point (the front's least energy, as pareto_rows sorts it). One or two points
    are all ends of the chord, a tie by definition: the knee is the point of least energy, then of least
    error (so of two points, one of which beats the other, the better one)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size == 0:
        return None
    if x.size <= 2:
        return int(np.lexsort((y, x))[0])
    xs = (x - x.min()) / (np.ptp(x) or 1.0)
    ys = (y - y.min()) / (np.ptp(y) or 1.0)
    a = np.array([xs[np.argmin(xs)], ys[np.argmin(xs)]])
    b = np.array([xs[np.argmax(xs)], ys[np.argmax(xs)]])
    d = b - a
    norm = np.hypot(*d) or 1.0
    dist = np.abs(d[0] * (ys - a[1]) - d[1] * (xs - a[0])) / norm
    return int(np.argmax(dist))


# the fields a designer chooses: the controller's settings (and a variant's) and the sample rate; a
# grid over anything else (plant.uncertainty, noise.*, plant.*, disturbance.*, reference.*) varies the
# world the controller meets, and a knee across it would recommend a plant or a noise level
DESIGN_PREFIXES = ("controller.", "compare.")
DESIGN_FIELDS = ("sample_time",)


def is_design_field(name: str) -> bool:
    """True for a field a designer chooses (controller.*, compare.*, sample_time)."""
    return name.startswith(DESIGN_PREFIXES) or name in DESIGN_FIELDS


def non_design_fields(axes: Sequence[str]) -> list[str]:
    """The swept fields that are not design choices (see is_design_field), in order."""
    return [a for a in axes if not is_design_field(a)]


def pareto_rows(
    summary: Sequence[dict], x_metric: str, y_metric: str, axes: Sequence[str] = ()
) -> tuple[list[dict], dict | None]:
    """The cells on the front of mean x against mean y (sorted by x), and the knee among them: none
    (every `knee` false) when a swept field of `axes` is not a design choice (`non_design_fields`),
    since the front then runs across plants or noise levels, which nobody picks."""
    x = np.array([_num(s[f"{x_metric}_mean"]) for s in summary])
    y = np.array([_num(s[f"{y_metric}_mean"]) for s in summary])
    on = np.flatnonzero(non_dominated(x, y))
    on = on[np.lexsort((y[on], x[on]))]  # by x, then y (a stable sort: ties keep the summary's order)
    k = knee_index(x[on], y[on]) if not non_design_fields(axes) else None
    rows = [{**summary[i], "knee": j == k} for j, i in enumerate(on.tolist())]
    return rows, (rows[k] if k is not None else None)
