"""Figures: matplotlib, imported when a figure is first drawn (`import mpc_depth.plots` loads none).

- `common`: the run figure (trajectory.png), `save_figure` (written whole, or not at all), DPI;
- `sweep`: pareto.png and the heatmaps of a sweep folder;
- `frontier`: frontier.png of `mpc-depth frontier`;
- `stability`: the α × β spectral-radius map.

May import: everything below the API (studies, output, analysis, config, errors); never `api` or `cli`.
"""

from mpc_depth.plots.common import DPI, INSTALL_HINT, PAPER_POINT, plot_run, plot_trajectories, save_figure
from mpc_depth.plots.frontier import plot_frontier
from mpc_depth.plots.stability import plot_stability
from mpc_depth.plots.sweep import plot_pareto, plot_sweep

__all__ = [
    "DPI",
    "INSTALL_HINT",
    "PAPER_POINT",
    "plot_frontier",
    "plot_pareto",
    "plot_run",
    "plot_stability",
    "plot_sweep",
    "plot_trajectories",
    "save_figure",
]
