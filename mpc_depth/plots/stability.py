"""The stability map as a figure: eq. 26's and the full loop's spectral radii over α × β (Figure 1),
coloured by the margin 1 − ρ on a log scale (the radii crowd near 1, where a linear colour saturates),
on a log β axis when β spans decades."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mpc_depth.plots.common import PAPER_POINT, save_figure

# ---------------------------------------------------------------------------------------------------
# stability maps


def _edges(values: np.ndarray, transform=None) -> np.ndarray:
    """Cell edges around sorted centres: half-way between neighbours, half a step beyond the ends
    (not below 0 on a linear axis), the half-ways taken on the axis's scale (`transform`, e.g. log)."""
    if transform is not None:
        inverse = transform.inverted()
        t = transform.transform(np.asarray(values, dtype=float))
        return inverse.transform(_edges(t, None) if t.size > 1 else np.array([t[0] - 0.5, t[0] + 0.5]))
    if values.size == 1:
        half = 0.05 * abs(values[0]) or 5e-3
        edges = np.array([values[0] - half, values[0] + half])
    else:
        mid = 0.5 * (values[1:] + values[:-1])
        edges = np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])
    if values[0] >= 0 and transform is None:  # weights are never negative: the axis starts at 0 at the lowest
        edges[0] = max(edges[0], 0.0)
    return edges


def _scale_note(scale: str) -> str:
    return {"log": ", log scale", "symlog": ", log scale (0 at the bottom)"}.get(scale, "")


def _axis_scale(values: np.ndarray):
    """("linear", None, {}), or a log / symlog scale with its transform when the values span decades
    (positive ones at least 100 times apart); symlog keeps a 0 among them on the axis."""
    from matplotlib.scale import LogTransform, SymmetricalLogTransform

    positive = values[values > 0]
    if values.min() < 0 or positive.size < 2 or positive.max() / positive.min() < 100:
        return "linear", None, {}
    if values.min() == 0:
        lt = float(positive.min())
        return "symlog", SymmetricalLogTransform(10, lt, 0.5), {"linthresh": lt, "linscale": 0.5}
    return "log", LogTransform(10), {}


# (key of the grid, panel title, colour-bar label, index into the radii pairs)
PANELS = (
    (
        "eq26_radius",
        "eq. 26: margin 1 − max |eig $K_{\\Delta x}$|\n(the paper's Figure 1; leaves out the u(k−1) feedback)",
        "1 − max |eig $K_{\\Delta x}$|",
        0,
    ),
    (
        "full_loop_radius",
        "full linear loop, state [x(k), x(k−1), u(k−1)]: margin 1 − max |eig Φ|\n"
        "(unconstrained, design model as plant; > 0 is stable)",
        "1 − max |eig Φ|",
        1,
    ),
)
MARGIN_LEVELS = (0.3, 0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001, 1e-4)  # contours of 1 − ρ
UNSTABLE = "crimson"  # cells with ρ ≥ 1 (no margin): off the log scale, drawn in this colour


def margin(radius: np.ndarray) -> np.ndarray:
    """1 − ρ: how far the loop is from instability per sample (below 0: unstable)."""
    return 1.0 - np.asarray(radius, dtype=float)


def plot_stability(
    path: Path,
    grid: dict,
    *,
    title: str,
    own: tuple[float, float] | None = None,
    own_radii: tuple[float, float] | None = None,
    paper_radii: tuple[float, float] | None = None,
) -> None:
    """stability.png: the eq. 26 radius (the paper's Figure 1) beside the full loop's, over α × β.

    matplotlib is imported here, on a bare Figure rendered by Agg: nothing global is touched.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    alphas, betas = grid["alpha"], grid["beta"]
    x_scale, x_transform, x_kw = _axis_scale(alphas)
    y_scale, y_transform, y_kw = _axis_scale(betas)
    edges = _edges(alphas, x_transform), _edges(betas, y_transform)
    fig = Figure(figsize=(13.0, 5.4), dpi=150, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    for ax, (key, panel_title, label, which) in zip(axes, PANELS):
        _radius_map(fig, ax, edges, grid[key], label)
        _map_axes(
            ax, edges, (x_scale, x_kw), (y_scale, y_kw), panel_title
        )  # the scales first: labels are placed on them
        _radius_contours(ax, alphas, betas, grid[key])
        _mark_paper(ax, None if paper_radii is None else paper_radii[which])
        _mark_scenario(ax, own, None if own_radii is None else own_radii[which])
    fig.suptitle(title, fontsize=12)
    save_figure(fig, path)


def _radius_map(fig, ax, edges: tuple[np.ndarray, np.ndarray], z: np.ndarray, label: str) -> None:
    """The margins 1 − ρ of the radii `z` as coloured cells between `edges` (α across, β up), on a log
    colour scale with its colour bar; cells with no margin (ρ ≥ 1) in UNSTABLE."""
    import matplotlib as mpl
    from matplotlib.colors import LogNorm

    m = margin(z)
    positive = m[m > 0]
    lo, hi = (float(positive.min()), float(positive.max())) if positive.size else (1e-3, 1.0)
    if hi <= lo:
        lo, hi = lo / 2.0, hi * 2.0
    cmap = mpl.colormaps["viridis"].with_extremes(bad=UNSTABLE)
    mesh = ax.pcolormesh(
        edges[0], edges[1], np.ma.masked_less_equal(m, 0.0).T, cmap=cmap, norm=LogNorm(lo, hi), shading="flat"
    )
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label(label + " (log)", fontsize=11)
    if not positive.size or positive.size < m.size:
        bar.ax.set_title("red: ρ ≥ 1", fontsize=8, color=UNSTABLE)


def _radius_contours(ax, alphas: np.ndarray, betas: np.ndarray, z: np.ndarray) -> None:
    """White contours of the margin 1 − ρ at the levels the map crosses, labelled, and the radius 1 in
    red (only on a grid of at least 2 × 2)."""
    if alphas.size >= 2 and betas.size >= 2:
        m = margin(z)
        lo, hi = float(m.min()), float(m.max())
        levels = sorted(v for v in MARGIN_LEVELS if lo < v < hi)
        if levels:
            cs = ax.contour(alphas, betas, m.T, levels=levels, colors="white", linewidths=0.8, alpha=0.8)
            places = label_places(ax, cs)
            if places:
                ax.clabel(
                    cs,
                    [level for level, _ in places],
                    fmt="%g",
                    fontsize=8,
                    inline_spacing=2,
                    manual=[xy for _, xy in places],
                )
        if hi >= 0.0 > lo or lo <= 0.0 < hi:
            ax.contour(alphas, betas, z.T, levels=[1.0], colors="red", linewidths=1.6)


LABEL_INSET = 0.03  # a contour label sits at least this far (share of the axes) inside every edge
LABEL_MIN_RUN = 0.08  # and only on a run of its line at least this long inside that inset (share of the axes)


def label_places(ax, cs) -> list[tuple[float, tuple[float, float]]]:
    """Where to label each level of the contour set `cs`: (level, (α, β)) at the middle of the longest
    run of its line that stays LABEL_INSET inside the axes, if that run is at least LABEL_MIN_RUN
    long. Automatic placement puts a label anywhere on a line, also on a fragment at the very edge,
    where it is cut by the frame or floats away from a line too short to hold it; a level with no
    such run is left unlabelled. In the axes' own coordinates, so on any scale (set the scales first)."""
    to_axes = ax.transData + ax.transAxes.inverted()
    places = []
    for level, path in zip(cs.levels, cs.get_paths()):
        best: tuple[float, tuple[float, float]] | None = None
        for line in path.to_polygons(closed_only=False):
            if len(line) < 2:
                continue
            xy = to_axes.transform(line)
            inside = np.all((xy > LABEL_INSET) & (xy < 1.0 - LABEL_INSET), axis=1)
            # the runs of consecutive inside vertices, and each run's length in axes units
            edges = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(int), [0]])))
            for start, stop in zip(edges[::2], edges[1::2]):
                run = xy[start:stop]
                steps = np.hypot(*np.diff(run, axis=0).T)
                length = float(steps.sum())
                if length >= LABEL_MIN_RUN and (best is None or length > best[0]):
                    middle = start + int(np.searchsorted(np.cumsum(steps), length / 2.0))
                    best = (length, (float(line[middle, 0]), float(line[middle, 1])))
        if best is not None:
            places.append((float(level), best[1]))
    return places


def _map_axes(ax, edges, x_axis: tuple[str, dict], y_axis: tuple[str, dict], panel_title: str) -> None:
    """A panel's scales (each a name and its options), limits at the outer cell edges, labels and title."""
    (x_scale, x_kw), (y_scale, y_kw) = x_axis, y_axis
    ax.set_xscale(x_scale, **x_kw)
    ax.set_yscale(y_scale, **y_kw)
    ax.set_xlim(edges[0][0], edges[0][-1])
    ax.set_ylim(edges[1][0], edges[1][-1])
    ax.set_xlabel("α, weight of ΔU: Γ$_u$ = αI (m/N)" + _scale_note(x_scale), fontsize=11)
    ax.set_ylabel("β, energy weight: Θ = βI (m²/N²)" + _scale_note(y_scale), fontsize=11)
    ax.set_title(panel_title, fontsize=11)
    ax.tick_params(labelsize=10)


def _mark_paper(ax, radius: float | None) -> None:
    """The paper's α = 0.01, β = 1e-4 as a red star, with a boxed note (and its radius) at the lower left."""
    a0, b0 = PAPER_POINT["controller.alpha"], PAPER_POINT["controller.beta"]
    text = "paper: α = 0.01, β = 10⁻⁴"
    if radius is not None:
        text += f"\nradius {radius:.3f}, margin 1 − ρ = {1 - radius:.3g}"
    ax.plot([a0], [b0], marker="*", markersize=15, color="red", markeredgecolor="white", zorder=5, clip_on=False)
    ax.annotate(
        text,
        (a0, b0),
        xytext=(0.22, 0.16),
        textcoords="axes fraction",
        fontsize=10,
        color="black",
        bbox=dict(boxstyle="round", fc="white", ec="0.4", alpha=0.9),
        arrowprops=dict(arrowstyle="->", color="0.15", lw=1.2),
        zorder=6,
    )


def _mark_scenario(ax, own: tuple[float, float] | None, radius: float | None) -> None:
    """The scenario's own (α, β), when given and not the paper's, as an orange diamond with a boxed
    note (and its radius) at the upper right."""
    a0, b0 = PAPER_POINT["controller.alpha"], PAPER_POINT["controller.beta"]
    if own is None or np.allclose(own, (a0, b0), rtol=1e-12, atol=0.0):
        return
    text = f"scenario: α = {own[0]:g}, β = {own[1]:g}"
    if radius is not None:
        text += f"\nradius {radius:.3f}, margin 1 − ρ = {1 - radius:.3g}"
    ax.plot(
        [own[0]],
        [own[1]],
        marker="D",
        markersize=8,
        color="orange",
        markeredgecolor="black",
        zorder=5,
        clip_on=False,
    )
    ax.annotate(
        text,
        own,
        xytext=(0.55, 0.80),
        textcoords="axes fraction",
        fontsize=10,
        bbox=dict(boxstyle="round", fc="white", ec="0.4", alpha=0.9),
        arrowprops=dict(arrowstyle="->", color="0.15", lw=1.2),
        zorder=6,
    )
