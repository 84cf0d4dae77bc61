"""frontier.png: the energy–error fronts of `mpc-depth frontier` (frontier.py).

Each family's single-controller front is drawn as the step it reads (an error budget buys the least
joules of a controller within it: flat until the next controller, then down), with a marker on
every evaluated controller of the front and nowhere else; its hull, a mix of controllers across
missions, is a thin dotted line without markers. matplotlib is imported inside the function, on a
bare Figure (no pyplot), as in plots.py.
"""

from __future__ import annotations

import math
from pathlib import Path

from mpc_depth.errors import IncompleteResultError
from mpc_depth.plots.common import DPI, figure_class, save_figure
from mpc_depth.plots.sweep import AXIS_LABELS

FAMILY_STYLES = {
    "alpha": ("tab:blue", "o"),
    "beta": ("tab:orange", "s"),
    "alpha_beta": ("tab:green", "^"),
    "electrical": ("tab:red", "D"),
}
HULL_LABEL = "dotted, no markers: each family's hull (a mix of controllers across missions)"
# (line style, width, z-order) of each family's front: the electrical family holds the α × β points,
# so where its front is theirs it is drawn dashed and thin on top of a wide α × β line, and both show
FAMILY_LINES = {
    "alpha": ("-", 1.6, 3),
    "beta": ("-", 1.6, 3),
    "alpha_beta": ("-", 3.4, 2),
    "electrical": ("--", 1.4, 4),
}


# the two panels: (energy field of a point, y label)
ENERGY_PANELS = (
    ("energy_j", "electrical energy of the thrusters (J)"),
    ("energy", "Σu² (N²), the paper's energy"),
)


def plot_frontier(result, path) -> Path:
    """frontier.png: each family's evaluated points (faint), its single-controller front (steps, a marker
    on each of its controllers) and its hull (dotted, no markers), joules and Σu² against the error
    metric side by side, the scenario's point starred, the error levels of
    frontier_summary.csv dotted. The view is the error range where the fronts overlap and a
    little beyond; points far off it are left outside the axes (they are all in frontier.csv). A
    result with no front to draw is an IncompleteResultError ("nothing to plot")."""
    from mpc_depth.studies.frontier import FAMILIES, single_front

    Figure = figure_class()
    fams = [f for f in FAMILIES if result.family(f)]
    if not any(single_front(result.family(f), energy) for f in fams for energy, _ in ENERGY_PANELS):
        raise IncompleteResultError(
            f"nothing to plot: no family of the frontier has a front ({len(result.points)} points, none with every "
            f"run ok and a finite energy and {result.metric}); frontier.csv holds the points"
        )
    fig = Figure(figsize=(13.0, 5.8), layout="constrained")
    axes = fig.subplots(1, 2)
    view = _error_view(result, fams)
    for ax, (energy, label) in zip(axes, ENERGY_PANELS):
        y_in = _family_curves(ax, result, fams, energy, view)
        y_in += _scenario_star(ax, result, energy)
        _frontier_axes(ax, result, view, y_in, label)
    axes[0].set_title(
        "joules of single controllers (markers: evaluated); lower left is better; grey dotted: the error levels",
        fontsize=10,
    )
    axes[1].set_title("the same controllers by Σu²: the proxy the paper and the Σu² families minimise", fontsize=10)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(handles), 3), fontsize=10, frameon=False)
    fig.suptitle(
        f"{result.scenario}: energy against {result.metric}, mean{' ± 1 std (bars)' if result.seeds > 1 else ''} "
        f"over {result.seeds} seed{'s' if result.seeds != 1 else ''} per point "
        f"(Σu² families on {result.qp_solver}, electrical on {result.conic_solver}){_verdict(result)}",
        fontsize=11,
    )
    return save_figure(fig, path, dpi=DPI)


def _error_view(result, fams: list[str]) -> tuple[float, float]:
    """The error range shown: where the joule fronts overlap, 15 % wider below (not past the lowest
    front error by more than 5 %) and 35 % above; without an overlap all the fronts' errors."""
    from mpc_depth.studies.frontier import overlap, single_front

    fronts_j = {f: single_front(result.family(f), "energy_j") for f in fams}
    span = overlap(fronts_j)
    all_err = [p.error_mean for f in fams for p in fronts_j[f] if math.isfinite(p.error_mean)]
    if span is not None and all(math.isfinite(v) for v in span):
        lo, hi = span
        width = hi - lo
        x_lo, x_hi = lo - 0.15 * width, hi + 0.35 * width
        x_lo = max(x_lo, min(all_err) - 0.05 * width) if all_err else x_lo
    elif all_err and min(all_err) < max(all_err):
        x_lo, x_hi = min(all_err), max(all_err)
    elif all_err:  # one error: a little either side of it
        x_lo, x_hi = all_err[0] * 0.9 - 1e-12, all_err[0] * 1.1 + 1e-12
    else:
        x_lo, x_hi = 0.0, 1.0
    return x_lo, x_hi


def _family_curves(ax, result, fams: list[str], energy: str, view: tuple[float, float]) -> list[float]:
    """Each family's fully run points (faint), its single-controller front (steps-post, markers on its
    controllers, labelled) and its hull (dotted, no markers; one legend entry for all hulls); returns
    the front's energies inside the error view (they set the y range)."""
    from mpc_depth.studies.frontier import FAMILY_LABELS, front, single_front

    hull_labelled = False
    x_lo, x_hi = view
    y_in = []
    for f in fams:
        colour, marker = FAMILY_STYLES[f]
        pts = [p for p in result.family(f) if p.runs_ok == p.seeds]
        ax.scatter(
            [p.error_mean for p in pts],
            [getattr(p, f"{energy}_mean") for p in pts],
            s=10,
            color=colour,
            alpha=0.25,
            marker=marker,
            linewidths=0,
        )
        fr = single_front(result.family(f), energy)
        fx = [p.error_mean for p in fr]
        fy = [getattr(p, f"{energy}_mean") for p in fr]
        if result.seeds > 1 and fr:  # ± 1 std over seeds of both the error and the energy
            ax.errorbar(
                fx,
                fy,
                xerr=[_finite_or_zero(p.error_std) for p in fr],
                yerr=[_finite_or_zero(getattr(p, f"{energy}_std")) for p in fr],
                fmt="none",
                ecolor=colour,
                elinewidth=0.8,
                alpha=0.6,
                zorder=1,
            )
        ls, lw, z = FAMILY_LINES[f]
        ax.plot(
            fx,
            fy,
            ls=ls,
            marker=marker,
            color=colour,
            ms=4,
            lw=lw,
            zorder=z,
            label=FAMILY_LABELS[f],
            drawstyle="steps-post",
        )
        hull_labelled |= _hull_line(ax, front(result.family(f), energy), energy, colour, z, hull_labelled)
        y_in += [y for x, y in zip(fx, fy) if x_lo <= x <= x_hi]
    return y_in


def _hull_line(ax, hull, energy: str, colour, z: int, labelled: bool) -> bool:
    """A family's hull, dotted, thin, without markers (a mix of controllers, not one); labelled
    HULL_LABEL unless one is already (`labelled`). True when it drew one."""
    if len(hull) < 2:
        return False
    ax.plot(
        [p.error_mean for p in hull],
        [getattr(p, f"{energy}_mean") for p in hull],
        ls=":",
        lw=0.9,
        color=colour,
        marker="None",
        alpha=0.8,
        zorder=z,
        label="_hull" if labelled else HULL_LABEL,
    )
    return True


def _finite_or_zero(value: float) -> float:
    return float(value) if math.isfinite(value) else 0.0


def _scenario_star(ax, result, energy: str) -> list[float]:
    """The scenario's own point as a gold star (labelled with its weights); returns its energy, or []."""
    star = [
        p
        for p in result.points
        if p.scenario_point and math.isfinite(p.error_mean) and math.isfinite(getattr(p, f"{energy}_mean"))
    ]
    if not star:
        return []
    p = star[0]
    ax.plot(
        [p.error_mean],
        [getattr(p, f"{energy}_mean")],
        marker="*",
        ms=16,
        color="gold",
        mec="black",
        ls="none",
        zorder=5,
        label=f"the scenario's point (α = {p.alpha:g}, β = {p.beta:g})",
    )
    return [getattr(p, f"{energy}_mean")]


def _frontier_axes(ax, result, view: tuple[float, float], y_in: list[float], label: str) -> None:
    """A panel's dotted error levels, its view (the error range; the energies in it, padded 6 %),
    labels, grid and ticks."""
    for level in result.levels:
        ax.axvline(level, color="0.5", lw=0.8, ls=":", zorder=0)
    ax.set_xlim(*view)
    y_in = [y for y in y_in if math.isfinite(y)]
    if y_in:
        y_lo, y_hi = min(y_in), max(y_in)
        pad = 0.06 * (y_hi - y_lo or y_hi or 1.0)
        ax.set_ylim(y_lo - pad, y_hi + pad)
    ax.set_xlabel(AXIS_LABELS.get(result.metric, result.metric) + ", mean over seeds", fontsize=11)
    ax.set_ylabel(label, fontsize=11)
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelsize=10)


def _verdict(result) -> str:
    """The title's second line: how many fewer joules the best single electrical controller needs than
    the best single Σu² one within the same error, where both fronts are defined, naming the
    controller of the largest saving; or "" when the check compared none (`saving_text`: never
    "0.0–0.0 %")."""
    check = (result.check or {}).get("pairwise") or {}
    if not check.get("compared"):
        return ""
    lo, hi = check["error_range"]
    text = (
        f"\nwithin each error budget from {lo:.4g} to {hi:.4g} m the best electrical controller needs "
        + saving_text(check["min_saving_pct"], check["max_saving_pct"], "the best Σu² controller")
    )
    c = check.get("max_saving_controller")
    if c and check["max_saving_pct"] >= 0.05:
        text += (
            f"\nthe most at {check['max_saving_at']:.4g} m, by the controller α {c['alpha']:.3g}, β {c['beta']:.3g}, "
            f"γ {c['gamma']:.3g} ({c['error_mean']:.4f} ± {c['error_std']:.4f} m, "
            f"{c['energy_j_mean']:,.0f} ± {c['energy_j_std']:,.0f} J over the seeds)"
        )
    return text


def _pct(value: float) -> str:
    return f"{round(value, 1) + 0.0:.1f}"  # + 0.0: no "-0.0"


def saving_text(low: float, high: float, other: str) -> str:
    """The joules saved against `other`, from `low` to `high` % (negative: more joules), to 0.1 %:
    '12.3–45.6 % fewer joules than …', '3.0 % fewer …' when both ends round alike, 'from 1.2 % more
    to 3.4 % fewer …', and 'the same joules as … (within 0.05 %)' when both round to 0."""
    a, b = round(low, 1) + 0.0, round(high, 1) + 0.0
    if a == 0.0 and b == 0.0:
        return f"the same joules as {other} (within 0.05 %)"
    if a >= 0:
        return (f"{_pct(a)} %" if a == b else f"{_pct(a)}–{_pct(b)} %") + f" fewer joules than {other}"
    if b <= 0:
        return (f"{_pct(-b)} %" if a == b else f"{_pct(-b)}–{_pct(-a)} %") + f" more joules than {other}"
    return f"from {_pct(-a)} % more to {_pct(b)} % fewer joules than {other}"
