"""Figures of a run: depth, tracking error, input and electrical power against time (the layout of the
paper's Figures 2-5, with a panel of input per variant and the power and cumulative watt-hours below).

matplotlib is optional (`pip install 'mpc-depth[plot]'`). This is the only module that uses it, and it
imports it inside the functions, so `import mpc_depth.plots.common` costs nothing and works without it.
Figures are drawn on a bare `matplotlib.figure.Figure` (no pyplot): nothing global is touched, no GUI
backend is needed (the PNG is rendered by Agg), and a caller's own pyplot state is left alone.
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mpc_depth.config.sections import PAPER_ALPHA, PAPER_BETA
from mpc_depth.errors import IncompleteResultError, PlotUnavailableError, RunFolderError
from mpc_depth.output.results import RUN_JSON, TRAJECTORY_CSV, TRAJECTORY_PNG, read_run_json, read_trajectory_csv

INSTALL_HINT = "pip install 'mpc-depth[plot]'"

# per-variant columns of trajectory.csv (see results.write_trajectory_csv); solve_time_us is optional
PER_VARIANT = ("z", "v", "y", "u", "active", "ok", "iterations", "status")
OPTIONAL_PER_VARIANT = ("solve_time_us", "power_w")
_FLOAT = ("z", "v", "y", "u", "solve_time_us", "power_w")
_BOOL = ("active", "ok")

COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive")
LINESTYLES = ("-", "--", "-.", ":")  # with COLOURS: each variant its own colour and line style
POWER_MEAN_S = 5.0  # s: the power panel draws P over a running mean of this long (the raw P is as noisy as u)
DPI = 150
FIGSIZE = (9.0, 8.5)  # inches
SHADED = {"error window": ("0.5", 0.10), "steady window": ("tab:green", 0.08)}  # colour, alpha of the windows


def save_figure(fig, path, **options) -> Path:
    """A figure written whole, as every output file is (output.results.atomic_write): to a new
    temporary file beside `path`, never opened through a link, then renamed; a full disk, a
    read-only file system or a kill never leaves a truncated PNG under the final name, nor a
    temporary file behind, and an error names `path` (not the temporary file)."""
    from mpc_depth.output.results import atomic_write

    path = Path(path)
    atomic_write(path, lambda _fd, tmp: fig.savefig(tmp, format="png", metadata={"Software": None}, **options))
    return path


def figure_class():
    """matplotlib's Figure, or a PlotUnavailableError with the install hint."""
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise PlotUnavailableError(f"plotting needs matplotlib, which is not installed; {INSTALL_HINT}") from exc
    return Figure


# ---------------------------------------------------------------------------------------------------
# drawing


def _windows(error_window, steady_windows) -> list[tuple[float, float, str]]:
    spans = []
    if error_window is not None:
        spans.append((float(error_window[0]), float(error_window[1]), "error window"))
    for a, b in steady_windows or []:
        spans.append((float(a), float(b), "steady window"))
    return spans


def _u_max_lines(u_max, names: Sequence[str]) -> list[tuple[float, str | None]]:
    """[(u_max, variant name or None when shared)]"""
    if u_max is None:
        return []
    if isinstance(u_max, Mapping):
        values = {name: float(u_max[name]) for name in names if name in u_max and u_max[name] is not None}
        if len(set(values.values())) == 1:
            return [(next(iter(values.values())), None)]
        return [(value, name) for name, value in values.items()]
    return [(float(u_max), None)]


def _error_zoom(t, r, variants, spans) -> tuple[float, float] | None:
    with warnings.catch_warnings():  # all-NaN columns (e.g. a blank trajectory) give no zoom, not a warning
        warnings.simplefilter("ignore", RuntimeWarning)
        return _error_zoom_levels(t, r, variants, spans)


def _error_zoom_levels(t, r, variants, spans) -> tuple[float, float] | None:
    """(half-range, peak |error|) when the transients would flatten the steady-state error, else None.

    The range comes from the shaded windows (steady windows first: that is where the errors are
    measured), or without windows from 2.5 times the 90th percentile of |r − y| and |r − z| (the
    transients are a few per cent of the samples); the axis is clipped only when the peak error is more
    than three times that range.
    """
    errors = [np.abs(r - np.asarray(v[key], dtype=float)) for v in variants.values() for key in ("y", "z")]
    if not errors or t.size < 2:
        return None
    peak = float(np.nanmax([np.nanmax(e) for e in errors]))
    focus = [(a, b) for a, b, kind in spans if kind == "steady window"] or [(a, b) for a, b, _ in spans]
    if focus:
        mask = np.zeros(t.shape, dtype=bool)
        for a, b in focus:
            mask |= (t >= a) & (t < b)
        if not mask.any():
            return None
        level = max(float(np.nanmax(e[mask])) for e in errors)
    else:
        level = 2.5 * max(float(np.nanpercentile(e, 90.0)) for e in errors)
    if not (math.isfinite(peak) and math.isfinite(level)) or level <= 0 or peak <= 3.0 * level:
        return None
    return _nice_ceiling(1.15 * level), peak


def _nice_ceiling(x: float) -> float:
    """The next of 1, 1.5, 2, 2.5, 3, 4, 5, 6, 8 times a power of ten at or above x."""
    base = 10.0 ** math.floor(math.log10(x))
    for m in (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0):
        if m * base >= x * (1 - 1e-12):
            return m * base
    return 10.0 * base


def variant_styles(names: Sequence[str]) -> dict[str, tuple[str, str]]:
    """{variant: (colour, line style)}: distinct for up to 8 variants (colours), 4 styles repeating."""
    return {name: (COLOURS[i % len(COLOURS)], LINESTYLES[i % len(LINESTYLES)]) for i, name in enumerate(names)}


def plot_trajectories(
    t,
    r,
    variants: Mapping[str, Mapping[str, np.ndarray]],
    *,
    title: str,
    u_max: float | Mapping[str, float] | None = None,
    error_window: Sequence[float] | None = None,
    steady_windows: Sequence[Sequence[float]] | None = None,
    path,
    subtitle: str | None = None,
    labels: Mapping[str, str] | None = None,
    input_kind: str = "thrust",
    u_min: float | None = None,
) -> Path:
    """Stacked panels on one time axis, written as a PNG at `path` (150 dpi); returns the path.

    (a) depth: the reference r dashed black and each variant's true depth z; (b) tracking error:
    r − y on the measured depth (the paper's convention, thin and light: the sensor noise) and r − z on
    the true depth (darker), with the error window and steady windows shaded; (c) input u with dashed
    lines at ±u_max (one value, or one per variant; the lower line at `u_min` for an asymmetric box),
    one panel per variant so that no variant's noisy input hides another's; (d) when the variants
    carry "power_w" (trajectory.csv's power_w_<variant>): the electrical power as a running mean over
    POWER_MEAN_S seconds, and on the right axis the cumulative energy in Wh (its last value is
    energy_wh). Each variant has its own colour and line style. `variants` maps a name to arrays "z",
    "y", "u" (and "power_w"), e.g. the third value of read_trajectory_csv; `labels` optionally renames
    them in the legend; `input_kind` (plant.input: thrust or fin) says what u is.
    """
    Figure = figure_class()
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)
    names = list(variants)
    styles = variant_styles(names)
    power = {n: np.asarray(variants[n]["power_w"], dtype=float) for n in names if "power_w" in variants[n]}
    n_u = len(names) if len(names) > 1 else 1
    ratios = [1.15, 1.0] + [1.0 if n_u == 1 else max(0.45, 1.2 / n_u)] * n_u + ([0.95] if power else [])
    height = FIGSIZE[1] + 0.9 * (n_u - 1) + (2.2 if power else 0.0)
    fig = Figure(figsize=(FIGSIZE[0], height), dpi=DPI, layout="constrained")
    axes = fig.subplots(len(ratios), 1, sharex=True, height_ratios=ratios)
    ax_z, ax_e, ax_us = axes[0], axes[1], list(axes[2 : 2 + n_u])
    _depth_panel(ax_z, t, r, variants, styles)
    spans = _error_panel(ax_e, t, r, variants, styles, _windows(error_window, steady_windows))
    limits = _u_max_lines(u_max, names)
    groups = [names] if n_u == 1 else [[n] for n in names]
    for i, (ax_u, group) in enumerate(zip(ax_us, groups)):
        owned = [(v, o) for v, o in limits if o is None or o in group]
        _input_panel(
            ax_u, t, variants, styles, group, owned, input_kind, u_min, first=i == 0, last=i == n_u - 1 and not power
        )
    if n_u > 1:  # one range for every input panel: their sizes compare at a glance
        top = max(abs(lim) for ax in ax_us for lim in ax.get_ylim())
        for ax in ax_us:
            ax.set_ylim(-top, top)
    if power:
        _power_panel(axes[-1], t, power, styles)
    for ax in axes:
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.margins(x=0)
    _trajectory_legend(fig, styles, dict(labels or {}), spans, limits, input_kind, bool(power))
    fig.suptitle(title if not subtitle else f"{title}\n{subtitle}", fontsize="medium")
    return save_figure(fig, path, dpi=DPI)


def running_mean(x: np.ndarray, window: int) -> np.ndarray:
    """The mean of the last `window` samples (fewer at the start): a causal running mean."""
    x = np.asarray(x, dtype=float)
    c = np.cumsum(x)
    out = np.empty_like(c)
    w = max(1, int(window))
    out[:w] = c[:w] / np.arange(1, min(w, x.size) + 1)
    out[w:] = (c[w:] - c[:-w]) / w
    return out


def cumulative_wh(power_w: np.ndarray, sample_time: float) -> np.ndarray:
    """Energy drawn up to the end of each sample (P held over its period Tc), in Wh."""
    return np.cumsum(np.asarray(power_w, dtype=float)) * float(sample_time) / 3600.0


def _power_panel(ax, t, power: Mapping[str, np.ndarray], styles) -> None:
    """Panel (d): each variant's power (a running mean, thin) and on a right axis its cumulative Wh
    (thick), the last value written at the right end."""
    from mpc_depth.analysis.metrics import sample_period

    tc = sample_period(t)
    window = max(1, int(round(POWER_MEAN_S / tc))) if math.isfinite(tc) and tc > 0 else 1
    twin = ax.twinx()
    for name, p in power.items():
        c, ls = styles[name]
        ax.plot(t, running_mean(p, window), color=c, ls=ls, lw=0.9, alpha=0.8)
        wh = cumulative_wh(p, tc)
        twin.plot(t, wh, color=c, ls=ls, lw=2.2)
        if wh.size and math.isfinite(wh[-1]):
            twin.annotate(
                f"{wh[-1]:.3g} Wh",
                xy=(t[-1], wh[-1]),
                xytext=(-4, 3),
                textcoords="offset points",
                ha="right",
                va="bottom",
                fontsize="x-small",
                color=c,
            )
    ax.set_ylabel(f"power (W), {POWER_MEAN_S:g} s mean")
    twin.set_ylabel("cumulative energy (Wh)")
    top = max((float(np.nanmax(cumulative_wh(p, tc))) for p in power.values() if np.isfinite(p).any()), default=0.0)
    twin.set_ylim(0.0, 1.12 * top if top > 0 else 1.0)  # room for the last values' labels
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time (s)")
    ax.set_title(
        "(d) electrical power (thin, left axis) and the energy drawn so far (thick, right axis)",
        loc="left",
        fontsize="medium",
    )
    if t.size > 1:
        ax.set_xlim(t[0], t[-1])


def _depth_panel(ax, t, r, variants, styles: Mapping[str, tuple[str, str]]) -> None:
    """Panel (a): each variant's true depth z under the dashed reference, depth growing downward."""
    for name, (c, ls) in styles.items():
        ax.plot(t, variants[name]["z"], color=c, ls=ls, lw=1.2)
    ax.plot(t, r, color="black", ls="--", lw=1.0, dashes=(5, 3))
    ax.invert_yaxis()  # depth grows downward, as the vehicle dives
    ax.set_ylabel("depth (m, down)")
    ax.set_title("(a) depth: reference and true depth z (surface at the top)", loc="left", fontsize="medium")


def _error_panel(ax, t, r, variants, styles: Mapping[str, tuple[str, str]], windows) -> list[tuple[float, float, str]]:
    """Panel (b): r − y (light grey, thin) under each variant's r − z, the axis zoomed on the steady error when the
    transients would flatten it, the windows shaded; returns the windows shown (not the whole run)."""
    for (
        name
    ) in styles:  # grey: on common noise the variants' r − y differ little, and a colour on top would hide the rest
        ax.plot(t, r - variants[name]["y"], color="0.55", lw=0.5, alpha=0.35)
    for name, (c, ls) in styles.items():
        ax.plot(t, r - variants[name]["z"], color=c, ls=ls, lw=1.1)
    ax.axhline(0.0, color="black", lw=0.6)
    spans = [s for s in windows if not (s[0] <= t[0] and s[1] >= t[-1])]
    clipped = _error_zoom(t, r, variants, spans)
    if clipped is not None:
        _clip_error_axis(ax, *clipped)
    _shade_windows(ax, spans)
    ax.set_ylabel("error (m)")
    ax.set_title(
        "(b) tracking error: r − y on the measured depth (light grey), r − z on the true depth",
        loc="left",
        fontsize="medium",
    )
    return spans


def _clip_error_axis(ax, lim: float, peak: float) -> None:
    """The error axis clipped to ±lim, with a note in the lower right corner of the peak left out."""
    ax.set_ylim(-lim, lim)
    ax.annotate(
        f"axis clipped to ±{lim:.2g} m: the transients reach {peak:.2f} m (see (a))",
        xy=(1.0, 0.0),
        xycoords="axes fraction",
        xytext=(-3, 3),
        textcoords="offset points",
        ha="right",
        va="bottom",
        fontsize="x-small",
        color="0.3",
        bbox=dict(boxstyle="square,pad=0.2", fc="white", ec="none", alpha=0.8),
    )


def _shade_windows(ax, spans: Sequence[tuple[float, float, str]]) -> None:
    """Each error or steady window shaded across the axis, its kind written in its top left corner."""
    for a, b, kind in spans:
        fc, alpha = SHADED[kind]
        ax.axvspan(a, b, color=fc, alpha=alpha, lw=0, zorder=0)
        ax.annotate(
            kind,
            xy=(a, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(3, -3),
            textcoords="offset points",
            ha="left",
            va="top",
            fontsize="x-small",
            color="0.3",
        )


# what the input u is (plant.input): its unit, and what it is, for the input panel and the legend
INPUTS = {"thrust": ("N", "heave thrust, positive down"), "fin": ("rad", "fin (stern-plane) angle")}


def _input_panel(
    ax,
    t,
    variants,
    styles: Mapping[str, tuple[str, str]],
    names: Sequence[str],
    limits: Sequence[tuple[float, str | None]],
    input_kind: str = "thrust",
    u_min: float | None = None,
    *,
    first: bool = True,
    last: bool = True,
) -> None:
    """Panel (c): the input u of `names` (one variant, or all when there is one), dashed lines at
    ±u_max (in the owner's colour when not shared); the time axis's label on the `last` panel."""
    for name in names:
        c, ls = styles[name]
        ax.plot(t, variants[name]["u"], color=c, lw=0.6, alpha=0.85)
    for value, owner in limits:
        c = "0.35" if owner is None else styles[owner][0]
        for level in (value, -value if u_min is None else u_min):
            ax.axhline(level, color=c, ls="--", lw=0.8)
    if limits:
        top = max(v for v, _ in limits)
        ax.set_ylim(-1.15 * (top if u_min is None else max(-u_min, 0.1 * top)), 1.15 * top)
    unit, what = INPUTS[input_kind]
    ax.set_ylabel(f"input u ({unit})" if len(names) == len(styles) else f"u ({unit})")
    if last:
        ax.set_xlabel("time (s)")
    if first:
        ax.set_title(f"(c) input u: {what}", loc="left", fontsize="medium")
    if len(names) < len(styles):  # one variant's panel: its name in the corner
        ax.annotate(
            names[0],
            xy=(0.0, 1.0),
            xycoords="axes fraction",
            xytext=(4, -4),
            textcoords="offset points",
            ha="left",
            va="top",
            fontsize="small",
            color=styles[names[0]][0],
            bbox=dict(boxstyle="square,pad=0.15", fc="white", ec="none", alpha=0.8),
        )
    if t.size > 1:
        ax.set_xlim(t[0], t[-1])


def _trajectory_legend(
    fig,
    styles: Mapping[str, tuple[str, str]],
    labels: Mapping[str, str],
    spans,
    limits,
    input_kind: str = "thrust",
    power: bool = False,
) -> None:
    """One legend below the panels, so none of it covers data: the reference, the variants, the two
    errors, the windows shown, ±u_max and the power panel's two kinds of line."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles: list = [Line2D([], [], color="black", ls="--", dashes=(5, 3), lw=1.0, label="reference r")]
    handles += [Line2D([], [], color=c, ls=ls, lw=1.6, label=labels.get(n, n)) for n, (c, ls) in styles.items()]
    handles += [
        Line2D([], [], color="0.55", lw=0.6, alpha=0.5, label="error r − y (measured)"),
        Line2D([], [], color="0.3", lw=1.1, label="error r − z (true)"),
    ]
    for kind in dict.fromkeys(kind for _, _, kind in spans):
        fc, alpha = SHADED[kind]
        handles.append(Patch(facecolor=fc, alpha=alpha * 2, label=kind))
    if limits:
        shared = f" = {limits[0][0]:g} {INPUTS[input_kind][0]}" if len(limits) == 1 else ""
        handles.append(Line2D([], [], color="0.35", ls="--", lw=0.8, label=f"±u_max{shared}"))
    if power:
        handles += [
            Line2D([], [], color="0.3", lw=0.9, label=f"power, {POWER_MEAN_S:g} s mean (W)"),
            Line2D([], [], color="0.3", lw=2.2, label="energy drawn (Wh, right)"),
        ]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 4), fontsize="small", frameon=False)


def _variant_u_max(meta: dict, names: Sequence[str]) -> float | dict[str, float] | None:
    """u_max per variant from run.json's metrics rows, else the scenario's shared controller.u_max."""
    rows = {row.get("controller"): row for row in meta.get("metrics") or [] if isinstance(row, dict)}
    per = {name: rows[name]["u_max"] for name in names if name in rows and rows[name].get("u_max") is not None}
    if per and len(per) == len(names):
        return per
    return ((meta.get("scenario") or {}).get("controller") or {}).get("u_max")


def _box_lower(scenario: dict) -> float | None:
    """The scenario's controller.u_min when it is a finite number ≤ 0 (an asymmetric box), else None."""
    value: Any = (scenario.get("controller") or {}).get("u_min")
    return float(value) if _is_number(value) and math.isfinite(value) and value <= 0 else None


def _legend_labels(meta: dict, names: Sequence[str], input_kind: str = "thrust") -> dict[str, str]:
    """'energy  (Σu² 45,771 N², −34.8 %)' from run.json's metrics rows, when they are there."""
    rows = {row.get("controller"): row for row in meta.get("metrics") or [] if isinstance(row, dict)}
    baseline = (meta.get("scenario") or {}).get("baseline")
    out = {}
    for name in names:
        row = rows.get(name)
        if not row or not _is_number(row.get("energy")):
            continue
        e = row["energy"]
        text = f"{name} (Σu² {e:,.0f} N²" if input_kind == "thrust" else f"{name} (Σu² {e:.4g} rad²"
        red = row.get("reduction_pct")
        if name != baseline and isinstance(red, numbers.Real) and not isinstance(red, bool) and math.isfinite(red):
            text += f", {-float(red):+.1f} %".replace("-", "−")
        out[name] = text + ")"
    return out


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_run_json(meta: dict, path: Path) -> dict:
    """run.json as `plot_run` reads it, or RunFolderError naming the file and the field that is not
    what the tool writes: the scenario, its plant, controller and metrics mappings, the windows (pairs
    of finite times, the first before the second), the duration and every u_max (finite numbers,
    u_max above 0), the metrics rows (a list of mappings)."""

    def bad(field: str, expected: str, value) -> RunFolderError:
        return RunFolderError(
            f"{path}: {field}: expected {expected}, found {value!r:.80}; not a run.json this tool wrote"
        )

    def mapping(value, field: str) -> dict:
        if value is None:
            return {}
        if not isinstance(value, dict):
            raise bad(field, "a mapping", value)
        return value

    def window(value, field: str) -> None:
        if not (
            isinstance(value, (list, tuple))
            and len(value) == 2
            and all(_is_number(v) and math.isfinite(v) for v in value)
            and value[0] <= value[1]
        ):
            raise bad(field, "[start, end]: two finite times, start <= end", value)

    def limit(value, field: str) -> None:
        if value is not None and not (_is_number(value) and math.isfinite(value) and value > 0):
            raise bad(field, "a finite number above 0", value)

    scenario = mapping(meta.get("scenario"), "scenario")
    for key in ("plant", "controller", "metrics"):
        mapping(scenario.get(key), f"scenario.{key}")
    windows = scenario.get("metrics") or {}
    if windows.get("error_window") is not None:
        window(windows["error_window"], "scenario.metrics.error_window")
    steady = windows.get("steady_windows")
    if steady is not None:
        if not isinstance(steady, list):
            raise bad("scenario.metrics.steady_windows", "a list of [start, end] windows", steady)
        for i, w in enumerate(steady):
            window(w, f"scenario.metrics.steady_windows[{i}]")
    duration = scenario.get("duration")
    if duration is not None and not (_is_number(duration) and math.isfinite(duration) and duration > 0):
        raise bad("scenario.duration", "a finite number of seconds above 0", duration)
    for key in ("name", "description"):
        if scenario.get(key) is not None and not isinstance(scenario[key], str):
            raise bad(f"scenario.{key}", "text", scenario[key])
    limit((scenario.get("controller") or {}).get("u_max"), "scenario.controller.u_max")
    rows = meta.get("metrics")
    if rows is not None and not isinstance(rows, list):
        raise bad("metrics", "a list of rows (mappings)", rows)
    for i, row in enumerate(rows or []):
        if isinstance(row, dict):
            limit(row.get("u_max"), f"metrics[{i}].u_max")
            if row.get("controller") is not None and not isinstance(row["controller"], str):
                raise bad(f"metrics[{i}].controller", "a variant's name", row["controller"])
    return meta


def _nothing_finite(variants: Mapping[str, Mapping[str, np.ndarray]]) -> bool:
    return not any(np.isfinite(np.asarray(v["z"], dtype=float)).any() for v in variants.values())


def plot_run(run_dir) -> list[Path]:
    """Draw the figures of a run folder written by `mpc-depth run`; returns the paths written.

    Reads trajectory.csv and, when present, run.json (scenario name and description for the title,
    metrics.error_window / steady_windows for the shading, u_max for the limit lines, each variant's
    energy for the legend); without run.json the figure has no windows or limits. Writes trajectory.png
    into the folder. A missing folder or trajectory.csv raises FileNotFoundError; a malformed one
    RunFolderError, naming the file and the line (or run.json's field); a run with no finite depth to
    draw (every variant diverged at once) IncompleteResultError ("nothing to plot"); no matplotlib
    PlotUnavailableError.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"{run_dir}: no such run folder")
    traj_path = run_dir / TRAJECTORY_CSV
    if not traj_path.is_file():
        raise FileNotFoundError(f"{run_dir} holds no {TRAJECTORY_CSV} (is it a folder written by `mpc-depth run`?)")
    figure_class()  # fail on a missing matplotlib before reading anything
    t, r, variants = read_trajectory_csv(traj_path)
    meta_path = run_dir / RUN_JSON
    meta = check_run_json(read_run_json(meta_path), meta_path) if meta_path.is_file() else {}
    if _nothing_finite(variants):
        raise IncompleteResultError(
            f"nothing to plot: {traj_path} holds no finite depth for any variant ({', '.join(variants)}): "
            "every loop diverged at its first sample (see the status columns)"
        )
    scenario = meta.get("scenario") or {}
    windows = scenario.get("metrics") or {}
    error_window = windows.get("error_window")
    if error_window is None and scenario:
        error_window = (0.0, scenario.get("duration") or float(t[-1]))  # the library's default: the whole run
    title = scenario.get("name") or run_dir.resolve().name
    seed = meta.get("seed")
    subtitle = scenario.get("description")
    if seed is not None:
        subtitle = f"{subtitle}  (seed {seed})" if subtitle else f"seed {seed}"
    input_kind = (scenario.get("plant") or {}).get("input", "thrust")
    input_kind = input_kind if input_kind in INPUTS else "thrust"
    out = plot_trajectories(
        t,
        r,
        variants,
        title=title,
        subtitle=subtitle,
        u_max=_variant_u_max(meta, list(variants)),
        u_min=_box_lower(scenario),
        error_window=error_window,
        steady_windows=windows.get("steady_windows"),
        labels=_legend_labels(meta, list(variants), input_kind),
        path=run_dir / TRAJECTORY_PNG,
        input_kind=input_kind,
    )
    return [out]


# ---------------------------------------------------------------------------------------------------
# sweeps

PAPER_POINT = {"controller.alpha": PAPER_ALPHA, "controller.beta": PAPER_BETA}
