"""Figures of a run: depth, tracking error and input against time (the layout of the paper's Figures 2-5).

matplotlib is optional (`pip install 'mpc-depth[plot]'`). This is the only module that uses it, and it
imports it inside the functions, so `import mpc_depth.plots` costs nothing and works without it.
Figures are drawn on a bare `matplotlib.figure.Figure` (no pyplot): nothing global is touched, no GUI
backend is needed (the PNG is rendered by Agg), and a caller's own pyplot state is left alone.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .errors import MpcDepthError

INSTALL_HINT = "pip install 'mpc-depth[plot]'"
TRAJECTORY_FILE = "trajectory.csv"
RUN_FILE = "run.json"
FIGURE_FILE = "trajectory.png"

# per-variant columns of trajectory.csv (see results.write_trajectory_csv); solve_time_us is optional
PER_VARIANT = ("z", "v", "y", "u", "active", "ok", "iterations", "status")
OPTIONAL_PER_VARIANT = ("solve_time_us",)
_FLOAT = ("z", "v", "y", "u", "solve_time_us")
_BOOL = ("active", "ok")

COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive")
DPI = 150
FIGSIZE = (9.0, 8.5)  # inches


class PlotUnavailableError(MpcDepthError, ImportError):
    """Plotting was asked for but matplotlib is not installed; the message gives the install hint."""


class RunFolderError(MpcDepthError, ValueError):
    """A file of a run folder (trajectory.csv, run.json) is not what mpc-depth writes; the message names it."""


def _figure_class():
    """matplotlib's Figure, or a PlotUnavailableError with the install hint."""
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise PlotUnavailableError(f"plotting needs matplotlib, which is not installed; {INSTALL_HINT}") from exc
    return Figure


# ---------------------------------------------------------------------------------------------------
# reading


def _parse_float(text: str) -> float:
    return math.nan if text == "" else float(text)


def _parse_bool(text: str) -> bool:
    if text == "true":
        return True
    if text == "false":
        return False
    raise ValueError(f"not true/false: {text!r}")


def read_trajectory_csv(path) -> tuple[np.ndarray, np.ndarray, dict[str, dict[str, np.ndarray]]]:
    """Read a trajectory.csv written by `mpc-depth run`.

    Returns (t, r, variants) with variants {name: {"z", "v", "y", "u": float arrays, "active", "ok": bool
    arrays, "iterations": int array, "status": str array, and "solve_time_us" when the file has it}},
    in the file's column order. A header that is not a trajectory file, or a cell that does not parse,
    raises RunFolderError (a ValueError) naming the file.
    """
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise RunFolderError(f"{path}: empty file, not a trajectory file (expected a header t,r,z_NAME,...)")
    header, body = rows[0], rows[1:]
    index = {name: i for i, name in enumerate(header)}
    names = [col[2:] for col in header if col.startswith("z_") and len(col) > 2]
    if header[:2] != ["t", "r"] or not names:
        raise RunFolderError(f"{path}: not a trajectory file: the header must start t,r and hold z_NAME, y_NAME, "
                             f"u_NAME, ... per variant; it starts {','.join(header[:4])!r}")
    missing = [f"{col}_{name}" for name in names for col in PER_VARIANT if f"{col}_{name}" not in index]
    if missing:
        raise RunFolderError(f"{path}: not a trajectory file: missing column(s) {', '.join(missing)}")
    for lineno, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise RunFolderError(f"{path}, line {lineno}: {len(row)} cells, the header has {len(header)}")

    def column(name: str, parse) -> list:
        i = index[name]
        out = []
        for lineno, row in enumerate(body, start=2):
            try:
                out.append(parse(row[i]))
            except ValueError as exc:
                raise RunFolderError(f"{path}, line {lineno}, column {name}: {exc}") from None
        return out

    t = np.array(column("t", float), dtype=float)
    r = np.array(column("r", _parse_float), dtype=float)
    variants: dict[str, dict[str, np.ndarray]] = {}
    for name in names:
        data: dict[str, np.ndarray] = {}
        for col in PER_VARIANT + OPTIONAL_PER_VARIANT:
            key = f"{col}_{name}"
            if key not in index:
                continue
            if col in _FLOAT:
                data[col] = np.array(column(key, _parse_float), dtype=float)
            elif col in _BOOL:
                data[col] = np.array(column(key, _parse_bool), dtype=bool)
            elif col == "iterations":
                data[col] = np.array(column(key, int), dtype=int)
            else:
                data[col] = np.array(column(key, str), dtype=str)
        variants[name] = data
    return t, r, variants


def _read_run_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise RunFolderError(f"{path}: not valid JSON ({exc})") from None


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


def plot_trajectories(t, r, variants: Mapping[str, Mapping[str, np.ndarray]], *, title: str,
                      u_max: float | Mapping[str, float] | None = None,
                      error_window: Sequence[float] | None = None,
                      steady_windows: Sequence[Sequence[float]] | None = None,
                      path, subtitle: str | None = None, labels: Mapping[str, str] | None = None) -> Path:
    """Three stacked panels on one time axis, written as a PNG at `path` (150 dpi); returns the path.

    (a) depth: the reference r dashed black and each variant's true depth z; (b) tracking error:
    r − y on the measured depth (the paper's convention, thin and light: the sensor noise) and r − z on
    the true depth (darker), with the error window and steady windows shaded; (c) input u with dashed
    lines at ±u_max (one value, or one per variant). `variants` maps a name to arrays "z", "y", "u"
    (e.g. the third value of read_trajectory_csv); `labels` optionally renames them in the legend.
    """
    Figure = _figure_class()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)
    names = list(variants)
    labels = dict(labels or {})
    colour = {name: COLOURS[i % len(COLOURS)] for i, name in enumerate(names)}

    fig = Figure(figsize=FIGSIZE, dpi=DPI, layout="constrained")
    ax_z, ax_e, ax_u = fig.subplots(3, 1, sharex=True, height_ratios=[1.15, 1.0, 1.0])

    # (a) depth
    for name in names:
        ax_z.plot(t, variants[name]["z"], color=colour[name], lw=1.2)
    ax_z.plot(t, r, color="black", ls="--", lw=1.0, dashes=(5, 3))
    ax_z.set_ylabel("depth (m)")
    ax_z.set_title("(a) depth: reference and true depth z", loc="left", fontsize="medium")

    # (b) tracking error: measured (light, thin) under true (dark, thin)
    for name in names:
        ax_e.plot(t, r - variants[name]["y"], color=colour[name], lw=0.5, alpha=0.35)
    for name in names:
        ax_e.plot(t, r - variants[name]["z"], color=colour[name], lw=1.1)
    ax_e.axhline(0.0, color="black", lw=0.6)
    spans = [s for s in _windows(error_window, steady_windows) if not (s[0] <= t[0] and s[1] >= t[-1])]
    clipped = _error_zoom(t, r, variants, spans)
    if clipped is not None:
        lim, peak = clipped
        ax_e.set_ylim(-lim, lim)
        ax_e.annotate(f"axis clipped to ±{lim:.2g} m: the transients reach {peak:.2f} m (see (a))",
                      xy=(1.0, 0.0), xycoords="axes fraction", xytext=(-3, 3), textcoords="offset points",
                      ha="right", va="bottom", fontsize="x-small", color="0.3",
                      bbox=dict(boxstyle="square,pad=0.2", fc="white", ec="none", alpha=0.8))
    shaded = {"error window": ("0.5", 0.10), "steady window": ("tab:green", 0.08)}
    for a, b, kind in spans:
        fc, alpha = shaded[kind]
        ax_e.axvspan(a, b, color=fc, alpha=alpha, lw=0, zorder=0)
        ax_e.annotate(kind, xy=(a, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                      textcoords="offset points", ha="left", va="top", fontsize="x-small", color="0.3")
    ax_e.set_ylabel("error (m)")
    ax_e.set_title("(b) tracking error: r − y on the measured depth (light), r − z on the true depth (dark)",
                   loc="left", fontsize="medium")

    # (c) input
    for name in names:
        ax_u.plot(t, variants[name]["u"], color=colour[name], lw=0.6, alpha=0.85)
    limits = _u_max_lines(u_max, names)
    for value, owner in limits:
        c = "0.35" if owner is None else colour[owner]
        for sign in (1.0, -1.0):
            ax_u.axhline(sign * value, color=c, ls="--", lw=0.8)
    if limits:
        top = max(v for v, _ in limits)
        ax_u.set_ylim(-1.15 * top, 1.15 * top)
    ax_u.set_ylabel("input u (N)")
    ax_u.set_xlabel("time (s)")
    ax_u.set_title("(c) input u (thrust)", loc="left", fontsize="medium")
    if t.size > 1:
        ax_u.set_xlim(t[0], t[-1])

    for ax in (ax_z, ax_e, ax_u):
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.margins(x=0)

    # one legend below the panels, so none of it covers data
    handles = [Line2D([], [], color="black", ls="--", dashes=(5, 3), lw=1.0, label="reference r")]
    handles += [Line2D([], [], color=colour[n], lw=1.6, label=labels.get(n, n)) for n in names]
    handles += [Line2D([], [], color="0.3", lw=0.6, alpha=0.5, label="error r − y (measured)"),
                Line2D([], [], color="0.3", lw=1.1, label="error r − z (true)")]
    for kind in dict.fromkeys(kind for _, _, kind in spans):
        fc, alpha = shaded[kind]
        handles.append(Patch(facecolor=fc, alpha=alpha * 2, label=kind))
    if limits:
        shared = f" = {limits[0][0]:g} N" if len(limits) == 1 else ""
        handles.append(Line2D([], [], color="0.35", ls="--", lw=0.8, label=f"±u_max{shared}"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 4), fontsize="small",
               frameon=False)
    fig.suptitle(title if not subtitle else f"{title}\n{subtitle}", fontsize="medium")

    path = Path(path)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    return path


def _variant_u_max(meta: dict, names: Sequence[str]) -> float | dict[str, float] | None:
    """u_max per variant from run.json's metrics rows, else the scenario's shared controller.u_max."""
    rows = {row.get("controller"): row for row in meta.get("metrics") or [] if isinstance(row, dict)}
    per = {name: rows[name]["u_max"] for name in names if name in rows and rows[name].get("u_max") is not None}
    if per and len(per) == len(names):
        return per
    return (meta.get("scenario") or {}).get("controller", {}).get("u_max")


def _legend_labels(meta: dict, names: Sequence[str]) -> dict[str, str]:
    """'energy  (Σu² 45,771 N², −34.8 %)' from run.json's metrics rows, when they are there."""
    rows = {row.get("controller"): row for row in meta.get("metrics") or [] if isinstance(row, dict)}
    baseline = (meta.get("scenario") or {}).get("baseline")
    out = {}
    for name in names:
        row = rows.get(name)
        if not row or not isinstance(row.get("energy"), (int, float)):
            continue
        text = f"{name} (Σu² {row['energy']:,.0f} N²"
        red = row.get("reduction_pct")
        if name != baseline and isinstance(red, (int, float)) and math.isfinite(red):
            text += f", {-red:+.1f} %".replace("-", "−")
        out[name] = text + ")"
    return out


def plot_run(run_dir) -> list[Path]:
    """Draw the figures of a run folder written by `mpc-depth run`; returns the paths written.

    Reads trajectory.csv and, when present, run.json (scenario name and description for the title,
    metrics.error_window / steady_windows for the shading, u_max for the limit lines, each variant's
    energy for the legend); without run.json the figure has no windows or limits. Writes trajectory.png
    into the folder. A missing folder or trajectory.csv raises FileNotFoundError; a malformed one
    RunFolderError; no matplotlib PlotUnavailableError.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"{run_dir}: no such run folder")
    traj_path = run_dir / TRAJECTORY_FILE
    if not traj_path.is_file():
        raise FileNotFoundError(f"{run_dir} holds no {TRAJECTORY_FILE} (is it a folder written by `mpc-depth run`?)")
    _figure_class()  # fail on a missing matplotlib before reading anything
    t, r, variants = read_trajectory_csv(traj_path)
    meta_path = run_dir / RUN_FILE
    meta = _read_run_json(meta_path) if meta_path.is_file() else {}
    scenario = meta.get("scenario") or {}
    windows = scenario.get("metrics") or {}
    error_window = windows.get("error_window")
    if error_window is None and scenario:
        error_window = (0.0, scenario.get("duration", t[-1]))  # the library's default: the whole run
    title = scenario.get("name") or run_dir.resolve().name
    seed = meta.get("seed")
    subtitle = scenario.get("description")
    if seed is not None:
        subtitle = f"{subtitle}  (seed {seed})" if subtitle else f"seed {seed}"
    out = plot_trajectories(t, r, variants, title=title, subtitle=subtitle, u_max=_variant_u_max(meta, list(variants)),
                            error_window=error_window, steady_windows=windows.get("steady_windows"),
                            labels=_legend_labels(meta, list(variants)), path=run_dir / FIGURE_FILE)
    return [out]


# ---------------------------------------------------------------------------------------------------
# sweeps

PAPER_POINT = {"controller.alpha": 0.01, "controller.beta": 1e-4}
PARETO_FILE = "pareto.png"
AXIS_LABELS = {"energy": "energy Σu² (N²)", "mean_abs_error": "mean |error|, measured depth (m)",
               "max_abs_error": "max |error|, measured depth (m)", "mean_abs_error_true": "mean |error|, true depth (m)",
               "max_abs_error_true": "max |error|, true depth (m)", "mean_abs_error_steady": "mean |error|, steady windows (m)",
               "settling_time": "settling time (s)", "saturated_fraction": "fraction of samples at ±u_max",
               "reduction_pct": "energy reduction (%)"}


def _is_paper_point(cell: Mapping, axes: Sequence[str]) -> bool:
    """The paper's α = 0.01, β = 1e-4 among the swept fields (and nothing else swept)."""
    if not axes or any(a not in PAPER_POINT for a in axes):
        return False
    try:
        return all(math.isclose(float(cell[a]), PAPER_POINT[a], rel_tol=1e-6) for a in axes)
    except (TypeError, ValueError):
        return False


def plot_pareto(summary: Sequence[Mapping], front: Sequence[Mapping], knee: Mapping | None, *, x: str, y: str,
                axes: Sequence[str], title: str, path) -> Path:
    """Every cell's mean `y` against mean `x`, the non-dominated cells joined and highlighted, the
    knee named, and the paper's point marked when it is a cell of the grid."""
    Figure = _figure_class()
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    ax = fig.add_subplot()
    xs = np.array([float(s[f"{x}_mean"]) for s in summary], dtype=float)
    ys = np.array([float(s[f"{y}_mean"]) for s in summary], dtype=float)
    colour_axis = next((a for a in axes if a.endswith("beta")), axes[-1] if axes else None)
    colour = None
    if colour_axis is not None:
        try:
            colour = np.array([float(s[colour_axis]) for s in summary])
        except (TypeError, ValueError):
            colour = None
    if colour is not None:
        norm = None
        positive = colour[colour > 0]
        if positive.size and colour.min() >= 0 and colour.max() / positive.min() > 100:  # spans decades
            from matplotlib.colors import SymLogNorm

            norm = SymLogNorm(linthresh=float(positive.min()), vmin=0.0, vmax=float(colour.max()))
        sc = ax.scatter(xs, ys, c=colour, cmap="viridis", norm=norm, s=14, alpha=0.8, label="grid cells")
        fig.colorbar(sc, ax=ax, label=colour_axis)
    else:
        ax.scatter(xs, ys, s=14, color="0.5", alpha=0.8, label="grid cells")
    fx = [float(s[f"{x}_mean"]) for s in front]
    fy = [float(s[f"{y}_mean"]) for s in front]
    ax.plot(fx, fy, "-o", color="tab:red", ms=4, lw=1.2, label=f"Pareto front ({len(front)} cells)")

    def describe(cell: Mapping) -> str:
        parts = []
        for a in axes:
            try:
                parts.append(f"{a.split('.')[-1]}={float(cell[a]):.3g}")
            except (TypeError, ValueError):
                parts.append(f"{a.split('.')[-1]}={cell[a]}")
        return ", ".join(parts)

    if knee is not None:
        kx, ky = float(knee[f"{x}_mean"]), float(knee[f"{y}_mean"])
        ax.plot([kx], [ky], marker="D", ms=9, mfc="none", mec="black", mew=1.5, ls="none", label=f"knee: {describe(knee)}")
    paper = [s for s in summary if _is_paper_point(s, axes)]
    if paper:
        px, py = float(paper[0][f"{x}_mean"]), float(paper[0][f"{y}_mean"])
        ax.plot([px], [py], marker="*", ms=14, color="gold", mec="black", ls="none",
                label="the paper's point (α = 0.01, β = 1e-4)")
    ax.set_xlabel(AXIS_LABELS.get(x, x))
    ax.set_ylabel(AXIS_LABELS.get(y, y))
    runs = int(summary[0]["runs"]) if summary else 0
    ax.set_title(f"{title}: mean over {runs} seeds per cell (lower left is better)", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="upper right")
    path = Path(path)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    return path


# ---------------------------------------------------------------------------------------------------
# stability maps


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres: half-way between neighbours, half a step beyond the ends (not below 0)."""
    if values.size == 1:
        half = 0.05 * abs(values[0]) or 5e-3
        edges = np.array([values[0] - half, values[0] + half])
    else:
        mid = 0.5 * (values[1:] + values[:-1])
        edges = np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])
    if values[0] >= 0:  # weights are never negative: the axis starts at 0 at the lowest
        edges[0] = max(edges[0], 0.0)
    return edges


def plot_stability(path: Path, grid: dict, *, title: str, own: tuple[float, float] | None = None,
                   own_radii: tuple[float, float] | None = None, paper_radii: tuple[float, float] | None = None) -> None:
    """stability.png: the eq. 26 radius (the paper's Figure 1) beside the full loop's, over α × β.

    matplotlib is imported here, on a bare Figure rendered by Agg: nothing global is touched.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    alphas, betas = grid["alpha"], grid["beta"]
    ax_edges, be_edges = _edges(alphas), _edges(betas)
    fig = Figure(figsize=(13.0, 5.4), dpi=150, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    panels = [
        ("eq26_radius", "eq. 26: max |eig $K_{\\Delta x}$|\n(the paper's Figure 1; leaves out the u(k−1) feedback)",
         "max |eig $K_{\\Delta x}$|", 0),
        ("full_loop_radius", "full linear loop, state [x(k), x(k−1), u(k−1)]: max |eig Φ|\n"
         "(unconstrained, design model as plant; < 1 is stable)", "max |eig Φ|", 1),
    ]
    for ax, (key, panel_title, label, which) in zip(axes, panels):
        z = grid[key]
        mesh = ax.pcolormesh(ax_edges, be_edges, z.T, cmap="viridis", shading="flat")
        bar = fig.colorbar(mesh, ax=ax)
        bar.set_label(label + " (–)", fontsize=11)
        if alphas.size >= 2 and betas.size >= 2:
            lo, hi = float(z.min()), float(z.max())
            levels = [v for v in (0.8, 0.9, 0.95, 0.98, 0.99, 0.999) if lo < v < hi]
            if levels:
                cs = ax.contour(alphas, betas, z.T, levels=levels, colors="white", linewidths=0.8, alpha=0.8)
                ax.clabel(cs, fmt="%.3g", fontsize=8)
            if hi >= 1.0 > lo:
                ax.contour(alphas, betas, z.T, levels=[1.0], colors="red", linewidths=1.6)
        ax.set_xlim(ax_edges[0], ax_edges[-1])
        ax.set_ylim(be_edges[0], be_edges[-1])
        ax.set_xlabel("α, weight of ΔU: Γ$_u$ = αI (m/N)", fontsize=11)
        ax.set_ylabel("β, energy weight: Θ = βI (m²/N²)", fontsize=11)
        ax.set_title(panel_title, fontsize=11)
        ax.tick_params(labelsize=10)
        a0, b0 = PAPER_POINT["controller.alpha"], PAPER_POINT["controller.beta"]
        text = "paper: α = 0.01, β = 10⁻⁴"
        if paper_radii is not None:
            text += f"\nradius {paper_radii[which]:.3f}"
        ax.plot([a0], [b0], marker="*", markersize=15, color="red", markeredgecolor="white", zorder=5, clip_on=False)
        ax.annotate(text, (a0, b0), xytext=(0.22, 0.16), textcoords="axes fraction", fontsize=10, color="black",
                    bbox=dict(boxstyle="round", fc="white", ec="0.4", alpha=0.9),
                    arrowprops=dict(arrowstyle="->", color="0.15", lw=1.2), zorder=6)
        if own is not None and not np.allclose(own, (a0, b0), rtol=1e-12, atol=0.0):
            text = f"scenario: α = {own[0]:g}, β = {own[1]:g}"
            if own_radii is not None:
                text += f"\nradius {own_radii[which]:.3f}"
            ax.plot([own[0]], [own[1]], marker="D", markersize=8, color="orange", markeredgecolor="black", zorder=5, clip_on=False)
            ax.annotate(text, own, xytext=(0.55, 0.80), textcoords="axes fraction", fontsize=10,
                        bbox=dict(boxstyle="round", fc="white", ec="0.4", alpha=0.9),
                        arrowprops=dict(arrowstyle="->", color="0.15", lw=1.2), zorder=6)
    fig.suptitle(title, fontsize=12)
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, format="png")
    tmp.replace(path)


# ---------------------------------------------------------------------------------------------------
# energy–error frontiers (frontier.py)

FAMILY_STYLES = {"alpha": ("tab:blue", "o"), "beta": ("tab:orange", "s"), "alpha_beta": ("tab:green", "^"),
                 "electrical": ("tab:red", "D")}


def plot_frontier(result, path) -> Path:
    """frontier.png: each family's evaluated points (faint) and front (joined), joules and Σu²
    against the error metric side by side, the scenario's point starred, the error levels of
    frontier_summary.csv dotted. The view is the error range where the fronts overlap and a
    little beyond; points far off it are left outside the axes (they are all in frontier.csv)."""
    from .frontier import FAMILIES, FAMILY_LABELS, front, overlap

    Figure = _figure_class()
    fig = Figure(figsize=(13.0, 5.8), layout="constrained")
    axes = fig.subplots(1, 2)
    fams = [f for f in FAMILIES if result.family(f)]
    fronts_j = {f: front(result.family(f), "energy_j") for f in fams}
    span = overlap(fronts_j)
    all_err = [p.error_mean for f in fams for p in fronts_j[f] if math.isfinite(p.error_mean)]
    if span is not None:
        lo, hi = span
        width = hi - lo
        x_lo, x_hi = lo - 0.15 * width, hi + 0.35 * width
        x_lo = max(x_lo, min(all_err) - 0.05 * width) if all_err else x_lo
    elif all_err:
        x_lo, x_hi = min(all_err), max(all_err)
    else:
        x_lo, x_hi = 0.0, 1.0
    for ax, energy, label in ((axes[0], "energy_j", "electrical energy of the thrusters (J)"),
                              (axes[1], "energy", "Σu² (N²), the paper's energy")):
        y_in = []
        for f in fams:
            colour, marker = FAMILY_STYLES[f]
            pts = [p for p in result.family(f) if p.runs_ok == p.seeds]
            ax.scatter([p.error_mean for p in pts], [getattr(p, f"{energy}_mean") for p in pts], s=10, color=colour,
                       alpha=0.25, marker=marker, linewidths=0)
            fr = front(result.family(f), energy)
            fx = [p.error_mean for p in fr]
            fy = [getattr(p, f"{energy}_mean") for p in fr]
            ax.plot(fx, fy, "-", marker=marker, color=colour, ms=4, lw=1.6, label=FAMILY_LABELS[f])
            y_in += [y for x, y in zip(fx, fy) if x_lo <= x <= x_hi]
        star = [p for p in result.points if p.scenario_point]
        if star:
            p = star[0]
            ax.plot([p.error_mean], [getattr(p, f"{energy}_mean")], marker="*", ms=16, color="gold", mec="black",
                    ls="none", zorder=5, label=f"the scenario's point (α = {p.alpha:g}, β = {p.beta:g})")
            y_in.append(getattr(p, f"{energy}_mean"))
        for level in result.levels:
            ax.axvline(level, color="0.5", lw=0.8, ls=":", zorder=0)
        ax.set_xlim(x_lo, x_hi)
        if y_in:
            y_lo, y_hi = min(y_in), max(y_in)
            pad = 0.06 * (y_hi - y_lo or y_hi or 1.0)
            ax.set_ylim(y_lo - pad, y_hi + pad)
        ax.set_xlabel(AXIS_LABELS.get(result.metric, result.metric) + ", mean over seeds", fontsize=11)
        ax.set_ylabel(label, fontsize=11)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=10)
    axes[0].set_title("joules: lower left is better; dotted: the error levels of frontier_summary.csv", fontsize=10)
    axes[1].set_title("the same controllers by Σu²: the proxy the paper and the Σu² families minimise", fontsize=10)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(handles), 5), fontsize=10, frameon=False)
    check = (result.check or {}).get("common") or {}
    verdict = ""
    if check.get("compared"):
        lo, hi = check["error_range"]
        a, b = round(check["min_saving_pct"], 1) + 0.0, round(check["max_saving_pct"], 1) + 0.0  # no "-0.0"
        verdict = (f"\nwhere all fronts overlap ({lo:.4g}–{hi:.4g} m) the electrical front needs "
                   + (f"{a:.1f}–{b:.1f} % fewer joules than the best Σu² front" if a >= 0 else
                      f"from {-a:.1f} % more to {b:.1f} % fewer joules than the best Σu² front"))
    fig.suptitle(f"{result.scenario}: energy against {result.metric}, mean over {result.seeds} seeds per point "
                 f"(Σu² families on {result.qp_solver}, electrical on {result.conic_solver}){verdict}", fontsize=11)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, format="png", dpi=DPI, metadata={"Software": None})
    tmp.replace(path)
    return path
