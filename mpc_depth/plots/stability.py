"""The stability map as a figure: eq. 26's and the full loop's spectral radii over α × β (Figure 1),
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
        "eq. 26: max |eig $K_{\\Delta x}$|\n(the paper's Figure 1; leaves out the u(k−1) feedback)",
        "max |eig $K_{\\Delta x}$|",
        0,
    ),
    (
        "full_loop_radius",
        "full linear loop, state [x(k), x(k−1), u(k−1)]: max |eig Φ|\n"
        "(unconstrained, design model as plant; < 1 is stable)",
        "max |eig Φ|",
        1,
    ),
)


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
        _radius_contours(ax, alphas, betas, grid[key])
        _map_axes(ax, edges, (x_scale, x_kw), (y_scale, y_kw), panel_title)
        _mark_paper(ax, None if paper_radii is None else paper_radii[which])
        _mark_scenario(ax, own, None if own_radii is None else own_radii[which])
    fig.suptitle(title, fontsize=12)
    save_figure(fig, path)


def _radius_map(fig, ax, edges: tuple[np.ndarray, np.ndarray], z: np.ndarray, label: str) -> None:
    """The radii as coloured cells between `edges` (α across, β up), with their colour bar."""
    mesh = ax.pcolormesh(edges[0], edges[1], z.T, cmap="viridis", shading="flat")
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label(label + " (–)", fontsize=11)


def _radius_contours(ax, alphas: np.ndarray, betas: np.ndarray, z: np.ndarray) -> None:
    """White contours at the radii near 1 that the map crosses, labelled, and the radius 1 in red
    (only on a grid of at least 2 × 2)."""
    if alphas.size >= 2 and betas.size >= 2:
        lo, hi = float(z.min()), float(z.max())
        levels = [v for v in (0.8, 0.9, 0.95, 0.98, 0.99, 0.999) if lo < v < hi]
        if levels:
            cs = ax.contour(alphas, betas, z.T, levels=levels, colors="white", linewidths=0.8, alpha=0.8)
            ax.clabel(cs, fmt="%.3g", fontsize=8)
        if hi >= 1.0 > lo:
            ax.contour(alphas, betas, z.T, levels=[1.0], colors="red", linewidths=1.6)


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
        text += f"\nradius {radius:.3f}"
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
        text += f"\nradius {radius:.3f}"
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
