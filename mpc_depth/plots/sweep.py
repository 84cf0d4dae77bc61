"""Figures of a sweep: the energy/error Pareto plot and the heatmaps of a sweep folder.

pareto.png: every cell's mean error against its mean energy, one panel per swept field with the
cells coloured by that field (so a two-field sweep shows both), the Pareto front drawn over them as
hollow rings joined by a thin line (the colours stay visible), the knee and the paper's point.

heatmap.png (`mpc-depth plot SWEEP_DIR`): for a sweep over two fields (α × β), one heatmap per
metric (mean energy and mean error), cells laid out on the grid's own values (equal steps for a
log-spaced axis), knee and paper's point marked. lineplot.png instead for a sweep over one field:
the metrics against it, mean ± 1 std over seeds.

matplotlib is imported inside the functions, on a bare Figure (no pyplot), as in plots.py.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from mpc_depth.errors import IncompleteResultError, PlotUnavailableError, RunFolderError
from mpc_depth.output.results import (
    HEATMAP_PNG,
    LINEPLOT_PNG,
    PARETO_CSV,
    SWEEP_JSON,
    SWEEP_SUMMARY_CSV,
    read_csv_table,
)
from mpc_depth.plots.common import DPI, PAPER_POINT, figure_class

AXIS_LABELS = {
    "energy": "energy Σu² (N²)",
    "energy_j": "electrical energy (J)",
    "mean_abs_error": "mean |error|, measured depth (m)",
    "max_abs_error": "max |error|, measured depth (m)",
    "mean_abs_error_true": "mean |error|, true depth (m)",
    "max_abs_error_true": "max |error|, true depth (m)",
    "mean_abs_error_steady": "mean |error|, steady windows (m)",
    "settling_time": "settling time (s)",
    "saturated_fraction": "fraction of samples at ±u_max",
    "reduction_pct": "energy reduction (%)",
    "reduction_j_pct": "electrical energy reduction (%)",
    "mean_power_w": "mean electrical power (W)",
    "overshoot_pct": "overshoot (%)",
    "rise_time": "rise time 10–90 % (s)",
    "settling_time_2pct": "settling time, ±2 % (s)",
    "steady_state_bias": "steady-state bias r − z (m)",
    "iae": "IAE, measured depth (m·s)",
    "iae_true": "IAE, true depth (m·s)",
    "ise_true": "ISE, true depth (m²·s)",
    "itae_true": "ITAE, true depth (m·s²)",
    "u_rms": "RMS input u (N)",
    "du_rms": "RMS input increment Δu (N)",
}
FIELD_LABELS = {
    "controller.alpha": "α (ΔU weight, m/N)",
    "controller.beta": "β (energy weight, m²/N²)",
    "plant.uncertainty": "model uncertainty x",
    "controller.prediction_horizon": "prediction horizon p",
    "controller.control_horizon": "control horizon m",
    "controller.u_max": "u_max (N)",
}
SYMBOLS = {"controller.alpha": "α", "controller.beta": "β"}


def field_label(name: str) -> str:
    return FIELD_LABELS.get(name, name)


def _short(name: str, value) -> str:
    symbol = SYMBOLS.get(name, name.split(".")[-1])
    try:
        return f"{symbol} = {float(value):.3g}"
    except (TypeError, ValueError):
        return f"{symbol} = {value}"


def _numbers(values: Sequence) -> np.ndarray | None:
    try:
        out = np.array([float(v) for v in values], dtype=float)
    except (TypeError, ValueError):
        return None
    return out if np.all(np.isfinite(out)) else None


def spans_decades(values: np.ndarray, ratio: float = 100.0) -> bool:
    """Positive values whose largest is at least `ratio` times their smallest."""
    positive = values[values > 0]
    return positive.size >= 2 and positive.max() / positive.min() >= ratio


def colour_norm(values: np.ndarray, ratio: float = 10.0):
    """Log colours for positive values at least `ratio` apart (symlog when 0 is among them and the
    rest span two decades), else linear."""
    from matplotlib.colors import LogNorm, Normalize, SymLogNorm

    if values.min() > 0 and spans_decades(values, ratio):
        return LogNorm(vmin=float(values.min()), vmax=float(values.max()))
    if values.min() == 0 and spans_decades(values):
        positive = values[values > 0]
        return SymLogNorm(linthresh=float(positive.min()), linscale=0.3, vmin=0.0, vmax=float(values.max()))
    lo, hi = float(values.min()), float(values.max())
    return Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1.0)


def _is_paper_point(cell: Mapping, axes: Sequence[str]) -> bool:
    """The paper's α = 0.01, β = 1e-4 among the swept fields (and nothing else swept)."""
    if not axes or any(a not in PAPER_POINT for a in axes):
        return False
    try:
        return all(math.isclose(float(cell[a]), PAPER_POINT[a], rel_tol=1e-6) for a in axes)
    except (TypeError, ValueError):
        return False


def _save(fig, path) -> Path:
    from mpc_depth.plots.common import save_figure

    return save_figure(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------------------
# the Pareto plot


def plot_pareto(
    summary: Sequence[Mapping],
    front: Sequence[Mapping],
    knee: Mapping | None,
    *,
    x: str,
    y: str,
    axes: Sequence[str],
    title: str,
    path,
) -> Path:
    """pareto.png: mean `y` against mean `x` per cell, one panel per swept field (up to three)
    coloured by it, the front as rings joined by a line, the knee and the paper's point marked."""
    Figure = figure_class()
    fields: list[str | None] = [*list(axes)[:3]] or [None]
    fig = Figure(figsize=(6.4 * len(fields) + 0.6, 5.6), layout="constrained")
    panels = fig.subplots(1, len(fields), sharey=True, squeeze=False)[0]
    xs = np.array([float(s[f"{x}_mean"]) for s in summary], dtype=float)
    ys = np.array([float(s[f"{y}_mean"]) for s in summary], dtype=float)
    log_x, log_y = _log_scales(xs, ys)
    paper = next((s for s in summary if _is_paper_point(s, axes)), None)
    x_err, y_err = _stds(summary, x), _stds(summary, y)
    for ax, name in zip(panels, fields):
        bars = _error_bars(ax, xs, ys, x_err, y_err)
        _pareto_cells(fig, ax, summary, xs, ys, name)
        _pareto_marks(ax, front, knee, paper, x, y)
        _pareto_axes(ax, log_x, log_y, x, name)
    panels[0].set_ylabel(AXIS_LABELS.get(y, y) + (" (log)" if log_y else ""))
    _pareto_legend(panels[0], summary, front, knee, paper, axes, bars)
    runs = int(summary[0]["runs"]) if summary else 0
    spread = " ± 1 std (bars)" if bars else ""
    fig.suptitle(
        f"{title}: mean{spread} over {runs} seed{'s' if runs != 1 else ''} per cell (lower left is better)",
        fontsize="medium",
    )
    return _save(fig, path)


def _stds(summary: Sequence[Mapping], metric: str) -> np.ndarray | None:
    """Each cell's std over seeds of `metric` (NaN where missing), or None when no cell has one."""
    values = []
    for s in summary:
        try:
            values.append(float(s.get(f"{metric}_std", math.nan)))
        except (TypeError, ValueError):
            values.append(math.nan)
    out = np.array(values, dtype=float)
    return out if np.isfinite(out).any() and (out > 0).any() else None


def _error_bars(ax, xs: np.ndarray, ys: np.ndarray, x_err: np.ndarray | None, y_err: np.ndarray | None) -> bool:
    """± 1 std over seeds in both directions behind the cells (grey, thin); False when there is no
    spread to show (one seed, or no std in the summary)."""
    if x_err is None and y_err is None:
        return False
    ax.errorbar(
        xs,
        ys,
        xerr=None if x_err is None else np.nan_to_num(x_err),
        yerr=None if y_err is None else np.nan_to_num(y_err),
        fmt="none",
        ecolor="0.55",
        elinewidth=0.7,
        alpha=0.8,
        zorder=1,
    )
    return True


def _log_scales(xs: np.ndarray, ys: np.ndarray) -> tuple[bool, bool]:
    """(log x, log y): log axes for positive values spanning two decades of x, one of y."""
    finite_y = ys[np.isfinite(ys)]
    finite_x = xs[np.isfinite(xs)]
    log_y = finite_y.size and finite_y.min() > 0 and finite_y.max() / finite_y.min() >= 10
    log_x = finite_x.size and finite_x.min() > 0 and finite_x.max() / finite_x.min() >= 100
    return bool(log_x), bool(log_y)


def _pareto_cells(fig, ax, summary: Sequence[Mapping], xs: np.ndarray, ys: np.ndarray, name: str | None) -> None:
    """Every cell as a dot, coloured by the field `name` (a colour bar for numbers, a colour per
    category otherwise), grey without a field."""
    values = _numbers([s[name] for s in summary]) if name is not None else None
    if values is not None and name is not None:
        sc = ax.scatter(
            xs, ys, c=values, cmap="viridis", norm=colour_norm(values), s=22, alpha=0.9, linewidths=0, zorder=2
        )
        fig.colorbar(sc, ax=ax, label=field_label(name), pad=0.01)
    elif name is not None:  # categories: one colour each
        cats = list(dict.fromkeys(str(s[name]) for s in summary))
        for i, cat in enumerate(cats):
            mask = np.array([str(s[name]) == cat for s in summary])
            ax.scatter(xs[mask], ys[mask], s=22, color=f"C{i % 10}", label=f"{_short(name, cat)}", zorder=2)
    else:
        ax.scatter(xs, ys, s=22, color="0.5", zorder=2)


def _pareto_marks(ax, front: Sequence[Mapping], knee: Mapping | None, paper: Mapping | None, x: str, y: str) -> None:
    """Over the cells: the front as hollow rings joined by a thin line, the knee a red diamond, the
    paper's point a gold star."""
    fx = [float(s[f"{x}_mean"]) for s in front]
    fy = [float(s[f"{y}_mean"]) for s in front]
    ax.plot(fx, fy, "-", color="black", lw=0.8, alpha=0.7, zorder=3)
    ax.plot(fx, fy, "o", ms=7, mfc="none", mec="black", mew=0.9, ls="none", zorder=4)
    if knee is not None:
        ax.plot(
            [float(knee[f"{x}_mean"])],
            [float(knee[f"{y}_mean"])],
            marker="D",
            ms=11,
            mfc="none",
            mec="red",
            mew=2.0,
            ls="none",
            zorder=5,
        )
    if paper is not None:
        ax.plot(
            [float(paper[f"{x}_mean"])],
            [float(paper[f"{y}_mean"])],
            marker="*",
            ms=16,
            color="gold",
            mec="black",
            ls="none",
            zorder=6,
        )


def _pareto_axes(ax, log_x: bool, log_y: bool, x: str, name: str | None) -> None:
    """A panel's scales (log ones with plain tick labels), x label, grid and title."""
    if log_y:
        ax.set_yscale("log")
    if log_x:
        ax.set_xscale("log")
    for axis, is_log in ((ax.yaxis, log_y), (ax.xaxis, log_x)):
        if is_log:
            _plain_log_ticks(axis)
    ax.set_xlabel(AXIS_LABELS.get(x, x))
    ax.grid(True, which="both", alpha=0.25)
    if name is not None:
        ax.set_title(f"coloured by {field_label(name)}", fontsize="medium")


def _plain_log_ticks(axis) -> None:
    """Tick labels of a log axis as plain numbers (0.05, not 5×10⁻²), minor ones at 2 and 5 only."""
    from matplotlib.ticker import FuncFormatter

    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if f"{v:.0e}"[0] in "25" else ""))


def _pareto_legend(
    ax, summary, front, knee: Mapping | None, paper: Mapping | None, axes: Sequence[str], bars: bool = False
) -> None:
    """The legend of the first panel: the cells (and their error bars), the front, the knee (its
    weights) or why there is none, and the paper's point."""
    from matplotlib.lines import Line2D

    from mpc_depth.analysis.pareto import non_design_fields

    handles = [
        Line2D([], [], marker="o", color="0.45", ls="none", ms=5, label=f"grid cells ({len(summary)})"),
        Line2D(
            [],
            [],
            marker="o",
            mfc="none",
            mec="black",
            color="black",
            lw=0.8,
            ms=7,
            label=f"Pareto front ({len(front)} cells: none beats them in both)",
        ),
    ]
    if bars:
        handles.append(Line2D([], [], color="0.55", lw=0.7, label="± 1 std over seeds"))
    if knee is not None:
        knee_text = ", ".join(_short(a, knee[a]) for a in axes)
        handles.append(
            Line2D([], [], marker="D", mfc="none", mec="red", mew=2.0, ls="none", ms=10, label=f"knee: {knee_text}")
        )
    elif front and non_design_fields(axes):
        handles.append(
            Line2D(
                [],
                [],
                ls="none",
                label=f"no knee: {', '.join(non_design_fields(axes))} is not a design choice",
            )
        )
    if paper is not None:
        handles.append(
            Line2D(
                [],
                [],
                marker="*",
                color="gold",
                mec="black",
                ls="none",
                ms=14,
                label="the paper's weights (α = 0.01, β = 1e-4)",
            )
        )
    ax.legend(handles=handles, fontsize="small", loc="upper right", framealpha=0.9)


# ---------------------------------------------------------------------------------------------------
# heatmaps of a sweep folder


def _read_summary(path: Path) -> list[dict]:
    """sweep_summary.csv's rows (each with its line number under "_line"), read by the one reader
    of the tool's CSV files: RunFolderError naming the file and the line for a file cut short, a
    row of another length than the header, or no cells."""
    header, body = read_csv_table(path, "sweep summary", "cell,FIELD,...,runs,runs_ok,METRIC_mean,...")
    if not header or header[0] != "cell":
        raise RunFolderError(f"{path}: not a sweep summary (expected a header starting with cell)")
    if not body:
        raise RunFolderError(f"{path}, line 2: no cells: the file ends after its header")
    return [{**dict(zip(header, row)), "_line": lineno} for lineno, row in body]


def _check_numbers(rows: list[dict], metrics: Sequence[str], path: Path) -> None:
    """The summary's cells as numbers where the figure reads numbers: cell, runs and runs_ok whole
    numbers >= 0 (runs_ok <= runs), each metric's mean (and std, when there) a number or empty;
    RunFolderError naming the file, the line and the column otherwise."""
    for r in rows:
        where = f"{path}, line {r['_line']}, column"
        for col in ("cell", "runs", "runs_ok"):
            if col in r and not (r[col].isascii() and r[col].isdigit()):
                raise RunFolderError(f"{where} {col}: expected a whole number >= 0, found {r[col]!r:.40}")
        if "runs" in r and "runs_ok" in r and int(r["runs_ok"]) > int(r["runs"]):
            raise RunFolderError(f"{where} runs_ok: {r['runs_ok']} ok of {r['runs']} runs")
        for m in metrics:
            for col in (f"{m}_mean", f"{m}_std"):
                if r.get(col):
                    try:
                        float(r[col])
                    except ValueError:
                        raise RunFolderError(f"{where} {col}: expected a number, found {r[col]!r:.40}") from None
    for i, r in enumerate(rows):  # the writer gives each cell one row, in order
        if "cell" in r and int(r["cell"]) != i:
            raise RunFolderError(
                f"{path}, line {r['_line']}, column cell: cell {r['cell']} where cell {i} belongs; a summary holds "
                f"each of its cells 0 to {len(rows) - 1} once, in order (the file was edited or mixed with another)"
            )


def _finite(rows: list[dict], column: str) -> bool:
    return any(r.get(column) and math.isfinite(float(r[column])) for r in rows)


def _check_something_to_plot(rows: list[dict], metrics: Sequence[str], path: Path) -> None:
    """IncompleteResultError ("nothing to plot") when a metric has no finite mean in any cell: every
    row of the sweep diverged or failed (runs_ok 0 everywhere), or the metric has no value (a
    window the scenario does not give). An empty figure would say nothing, and exit 0."""
    empty = [m for m in metrics if not _finite(rows, f"{m}_mean")]
    if not empty:
        return
    ok = sum(int(r.get("runs_ok") or 0) for r in rows)
    why = (
        f"no run of its {len(rows)} cells is ok (every row diverged or failed: runs_ok is 0 in each)"
        if ok == 0
        else f"no cell has a finite {' or '.join(f'{m}_mean' for m in empty)}"
    )
    raise IncompleteResultError(f"nothing to plot: {path}: {why}; see sweep.csv's status column")


def _value(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


def _ticks(ax, which: str, values: Sequence, name: str) -> None:
    """Tick labels at the cells' values, thinned to about ten."""
    n = len(values)
    step = max(1, math.ceil(n / 10))
    idx = list(range(0, n, step))
    labels = [f"{v:.3g}" if isinstance(v, float) else str(v) for v in (values[i] for i in idx)]
    if which == "x":
        ax.set_xticks(
            idx,
            labels,
            rotation=45 if max(len(t) for t in labels) > 4 else 0,
            ha="right" if max(len(t) for t in labels) > 4 else "center",
        )
        ax.set_xlabel(field_label(name))
    else:
        ax.set_yticks(idx, labels)
        ax.set_ylabel(field_label(name))


def plot_sweep(sweep_dir, metrics: Sequence[str] | None = None) -> list[Path]:
    """Draw heatmap.png (two swept fields) or lineplot.png (one) into a sweep folder written by
    `mpc-depth sweep`; returns the paths written.

    Two swept fields: one heatmap per metric (default: the front's two, mean energy and mean
    error), the first field across, the second up, each cell the mean over its ok seeds; one field:
    the metrics against it, a line with a band of ± 1 std over seeds. A missing or malformed folder raises RunFolderError naming the file and
    the line (FileNotFoundError for a missing one); a sweep with nothing to draw (every row diverged
    or failed) IncompleteResultError, "nothing to plot"; no matplotlib PlotUnavailableError.
    """
    sweep_dir = Path(sweep_dir)
    meta_path, summary_path = _sweep_files(sweep_dir)
    Figure = figure_class()
    meta = _read_sweep_meta(meta_path)
    fields = _swept_fields(sweep_dir, meta)
    pareto = meta.get("pareto") or {}
    metrics = list(metrics or [pareto.get("x", "energy"), pareto.get("y", "mean_abs_error")])
    rows = _read_summary(summary_path)
    _check_columns(rows, metrics, fields, summary_path, meta_path)
    _check_numbers(rows, metrics, summary_path)
    knee = _read_knee(sweep_dir / PARETO_CSV)
    if knee is not None and any(f not in knee for f in fields):
        raise RunFolderError(f"{sweep_dir / PARETO_CSV}: no column {', '.join(f for f in fields if f not in knee)}")
    _check_something_to_plot(rows, metrics, summary_path)
    runs = max((int(r["runs"]) for r in rows), default=0)
    axes_values = [list(dict.fromkeys(_value(v) for v in (meta["axes"][f]))) for f in fields]
    fig = Figure(figsize=(6.2 * len(metrics), 5.4), layout="constrained")
    panels = fig.subplots(1, len(metrics), squeeze=False)[0]
    for ax, m in zip(panels, metrics):
        if len(fields) == 2:
            _heatmap(fig, ax, rows, fields, axes_values, m, knee)
        else:
            _line(ax, rows, fields[0], axes_values[0], m, knee)
        ax.set_title(AXIS_LABELS.get(m, m), fontsize="medium")
    fig.suptitle(_sweep_title(meta, sweep_dir, runs, _heatmap_key(fields, axes_values, knee)), fontsize="medium")
    return [_save(fig, sweep_dir / (HEATMAP_PNG if len(fields) == 2 else LINEPLOT_PNG))]


def _sweep_files(sweep_dir: Path) -> tuple[Path, Path]:
    """The folder's sweep.json and sweep_summary.csv, or FileNotFoundError / RunFolderError."""
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"{sweep_dir}: no such sweep folder")
    meta_path, summary_path = sweep_dir / SWEEP_JSON, sweep_dir / SWEEP_SUMMARY_CSV
    for p in (meta_path, summary_path):
        if not p.is_file():
            raise RunFolderError(f"{sweep_dir} holds no {p.name}; is it a folder written by `mpc-depth sweep`?")
    return meta_path, summary_path


def _read_sweep_meta(meta_path: Path) -> dict:
    """sweep.json as a mapping with a mapping of axes, or RunFolderError."""
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RunFolderError(f"{meta_path}: not valid JSON ({exc})") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("axes") or {}, dict):
        raise RunFolderError(f"{meta_path}: not a sweep.json this tool wrote (expected a mapping with axes)")
    for field, values in (meta.get("axes") or {}).items():
        if not (
            isinstance(values, list)
            and values
            and all(
                isinstance(v, str) or (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v))
                for v in values
            )
        ):
            raise RunFolderError(
                f"{meta_path}: axes.{field}: expected a list of the field's values (finite numbers or names), "
                f"found {values!r:.60}; not a sweep.json this tool wrote"
            )
    if not isinstance(meta.get("pareto") or {}, dict) or not all(
        isinstance(v, str) for v in (meta.get("pareto") or {}).values()
    ):
        raise RunFolderError(
            f"{meta_path}: pareto: expected {{x: METRIC, y: METRIC}}, found {meta.get('pareto')!r:.60}"
        )
    return meta


def _swept_fields(sweep_dir: Path, meta: dict) -> list[str]:
    """The one or two swept fields, or RunFolderError for none or more."""
    fields = list(meta.get("axes") or {})
    if not 1 <= len(fields) <= 2:
        raise RunFolderError(
            f"{sweep_dir}: heatmaps need a sweep over one or two fields; this one sweeps "
            f"{len(fields)} ({', '.join(fields) or 'none'})"
        )
    return fields


def _check_columns(rows: list[dict], metrics: Sequence[str], fields: Sequence[str], summary_path, meta_path) -> None:
    """RunFolderError unless the summary has each metric's mean and each swept field."""
    for m in metrics:
        if f"{m}_mean" not in rows[0]:
            raise RunFolderError(f"{summary_path}: no column {m}_mean")
    missing = [f for f in fields if f not in rows[0]]
    if missing:
        raise RunFolderError(
            f"{summary_path}: no column {', '.join(missing)}, which {meta_path.name} names as swept; "
            "the two files are not of one sweep"
        )


def _read_knee(pareto_path: Path) -> dict | None:
    """The knee's row of pareto.csv, or None without the file or a knee (an empty file, as a sweep
    with no front wrote it, has none); a malformed file is a RunFolderError naming it and the line."""
    if not pareto_path.is_file() or pareto_path.stat().st_size == 0:
        return None
    header, body = read_csv_table(pareto_path, "Pareto front file", "cell,FIELD,...,knee")
    if "knee" not in header:
        raise RunFolderError(f"{pareto_path}: not a pareto.csv this tool wrote (no column knee)")
    return next((dict(zip(header, row)) for _, row in body if row[header.index("knee")] == "true"), None)


def _sweep_title(meta: dict, sweep_dir: Path, runs: int, key: str = "") -> str:
    """The heatmap figure's title: the sweep's name, its variant, the seeds per cell (and the key of
    the marks drawn, `_heatmap_key`)."""
    name = meta.get("name") or sweep_dir.resolve().name
    variant = meta.get("variant")
    what = f"variant {variant!r}, " if variant else ""
    return f"{name}: {what}mean over {runs} seed{'s' if runs != 1 else ''} per cell" + (f"  ({key})" if key else "")


def _heatmap_key(fields: list[str], axes_values: list[list], knee: dict | None) -> str:
    """The key of the marks a heatmap draws (`_heatmap_marks`); '' for a line plot or none."""
    marks = _heatmap_marks(fields, axes_values, knee) if len(fields) == 2 else {}
    return ", ".join(MARK_KEYS[m] for m in marks)


MARK_KEYS = {"knee": "◇ knee of the Pareto front", "paper": "★ the paper's weights α = 0.01, β = 1e-4"}


def _heatmap_marks(fields: list[str], axes_values: list[list], knee: dict | None) -> dict[str, tuple[int, int]]:
    """The cells of a two-field heatmap's marks that lie on its grid: the knee's, and the paper's
    weights' where the fields are α and β."""
    points = {"knee": knee} if knee is not None else {}
    if set(fields) == {"controller.alpha", "controller.beta"}:
        points["paper"] = PAPER_POINT
    out = {}
    for mark, point in points.items():
        i, j = (_index(v, point[f]) for f, v in zip(fields, axes_values))
        if i is not None and j is not None:
            out[mark] = (i, j)
    return out


def _index(values: list, value) -> int | None:
    v = _value(value)
    for i, w in enumerate(values):
        if w == v or (isinstance(w, float) and isinstance(v, float) and math.isclose(w, v, rel_tol=1e-9, abs_tol=0.0)):
            return i
    return None


def _heatmap(fig, ax, rows, fields, axes_values, metric, knee) -> None:
    xs, ys = axes_values
    grid = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        i, j = _index(xs, r[fields[0]]), _index(ys, r[fields[1]])
        if i is not None and j is not None and r[f"{metric}_mean"] != "":
            grid[j, i] = float(r[f"{metric}_mean"])
    finite = grid[np.isfinite(grid)]
    if finite.size == 0:
        raise _off_grid(metric)
    from matplotlib.colors import LogNorm

    # errors spread over a decade or more get log colours, so the low-error cells (the useful ones)
    # are told apart; energies stay linear
    log = "error" in metric and finite.min() > 0 and spans_decades(finite, 10.0)
    norm = LogNorm(vmin=float(finite.min()), vmax=float(finite.max())) if log else None
    mesh = ax.pcolormesh(
        np.arange(len(xs) + 1) - 0.5,
        np.arange(len(ys) + 1) - 0.5,
        np.ma.masked_invalid(grid),
        cmap="viridis",
        norm=norm,
        shading="flat",
    )
    bar = fig.colorbar(mesh, ax=ax, pad=0.01)
    bar.set_label(AXIS_LABELS.get(metric, metric) + (" (log colours)" if log else ""))
    if log:
        _plain_log_ticks(bar.ax.yaxis)
    _ticks(ax, "x", xs, fields[0])
    _ticks(ax, "y", ys, fields[1])
    ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.set_ylim(-0.5, len(ys) - 0.5)
    for mark, (i, j) in _heatmap_marks(fields, axes_values, knee).items():
        if mark == "knee":
            ax.plot([i], [j], marker="D", ms=11, mfc="none", mec="red", mew=2.0, ls="none")
        else:
            ax.plot([i], [j], marker="*", ms=16, color="gold", mec="black", ls="none")


def _off_grid(metric: str) -> RunFolderError:
    return RunFolderError(
        f"no cell of {SWEEP_SUMMARY_CSV} with a finite {metric}_mean lies on the grid of {SWEEP_JSON} "
        "(its axes): the two files are not of one sweep"
    )


def _line(ax, rows, fieldname, values, metric, knee) -> None:
    on_grid = [(i, r) for i, r in ((_index(values, r[fieldname]), r) for r in rows) if i is not None]
    pts = sorted(on_grid, key=lambda p: p[0])  # by position only: two rows of one value are not compared
    xs = [values[i] for i, _ in pts]
    mean = np.array([float(r[f"{metric}_mean"] or "nan") for _, r in pts])
    std = np.array([float(r.get(f"{metric}_std") or "nan") for _, r in pts])
    if not np.isfinite(mean).any():
        raise _off_grid(metric)
    numeric = all(isinstance(v, float) for v in xs)
    pos = np.array(xs, dtype=float) if numeric else np.arange(len(xs), dtype=float)
    ax.fill_between(pos, mean - std, mean + std, color="tab:blue", alpha=0.2, lw=0, label="± 1 std over seeds")
    ax.plot(pos, mean, "o-", color="tab:blue", ms=4, label="mean over seeds")
    if numeric and spans_decades(pos):
        ax.set_xscale(
            "symlog" if pos.min() == 0 else "log",
            **({"linthresh": float(pos[pos > 0].min())} if pos.min() == 0 else {}),
        )
    if not numeric:
        ax.set_xticks(pos, [str(v) for v in xs])
    ax.set_xlabel(field_label(fieldname))
    ax.set_ylabel(AXIS_LABELS.get(metric, metric))
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize="small")


__all__ = ["plot_pareto", "plot_sweep", "PlotUnavailableError"]
