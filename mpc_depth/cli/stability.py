"""`mpc-depth stability`: eq. 26's spectral radius and the full loop's over an α × β grid (Figure 1)."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
import typer
from rich.table import Table

from mpc_depth.config.sections import PAPER_ALPHA, PAPER_BETA
from mpc_depth.plots import INSTALL_HINT
from mpc_depth.cli import SetOption, app, default_out_dir, err_console, load_scenario_file, out_console, plural
from mpc_depth.output.results import STABILITY_CSV, STABILITY_PNG

DEFAULT_SCENARIO = Path("configs") / "paper" / "step.yaml"
PAPER_POINT = (PAPER_ALPHA, PAPER_BETA)  # (α, β) of the paper's energy-aware controller
DEFAULT_BETAS = "0,log:-5:-1.30103:38"  # 0 and 1e-5 … 0.05, ten per decade
MAX_LISTED = 5  # unstable cells listed on the terminal


def _default_scenario() -> Path:
    """The paper's step scenario as shipped with the package (configs/paper/step.yaml)."""
    from mpc_depth.output.shipped import paper_dir

    return paper_dir() / "step.yaml"


def _grid_values(text: str, option: str, symbol: str) -> np.ndarray:
    from mpc_depth.analysis.stability import parse_range

    try:
        values = parse_range(text)
    except ValueError as exc:
        raise typer.BadParameter(str(exc), param_hint=option) from None
    bad = values[values < 0]
    if bad.size:
        raise typer.BadParameter(f"{symbol} must be >= 0, found {bad[0]:g} in {text!r}", param_hint=option)
    return np.unique(values)  # sorted, no duplicates: the axes of the heatmap


def _matplotlib_available() -> bool:
    return importlib.util.find_spec("matplotlib") is not None


def _cell_text(alpha: float, beta: float) -> str:
    return f"α = {alpha:.4g}, β = {beta:.4g}"


@app.command()
def stability(
    scenario: Annotated[Optional[Path], typer.Argument(metavar="SCENARIO", help=f"Scenario YAML file (default: the shipped {DEFAULT_SCENARIO}); its design model, p and m are used.", show_default=False)] = None,
    alpha: Annotated[str, typer.Option("--alpha", help="α values: START:STOP:COUNT (linspace), log:START:STOP:COUNT (10^START … 10^STOP), a number, or a comma list.")] = "0.01:0.5:50",
    beta: Annotated[str, typer.Option("--beta", help="β values: START:STOP:COUNT (linspace), log:START:STOP:COUNT (10^START … 10^STOP), a number, or a comma list of these (default: 0 and 1e-5 … 0.05, 10 per decade); the map's β axis is logarithmic when β spans decades. The paper's Figure 1: 0:0.05:51.")] = DEFAULT_BETAS,
    set_: SetOption = None,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output folder (default: runs/<name>-stability-<timestamp>).")] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
    plot: Annotated[Optional[bool], typer.Option("--plot/--no-plot", help="Write stability.png (default: on when matplotlib is installed).", show_default=False)] = None,
) -> None:
    """Spectral radius of eq. 26 and of the full unconstrained loop over an α × β grid.

    Eq. 26 (the paper's Figure 1) leaves out the u(k−1) feedback that the energy term adds.

    The full loop keeps it: state x(k), x(k−1), u(k−1); the design model as plant; no input limit.

    Writes stability.csv (alpha, beta, eq26_radius, full_loop_radius, stable) and stability.png.

    A cell is stable when its full-loop radius is below 1.

    Prints the range of each radius, the values at each variant's α and β, and any unstable cell.
    """
    from mpc_depth.output.results import output_dir, write_rows_csv
    from mpc_depth.loop.simulate import design_from_scenario
    from mpc_depth.analysis.stability import eq26_radius, full_loop_radius, stability_grid, stability_rows

    alphas = _grid_values(alpha, "--alpha", "α")
    betas = _grid_values(beta, "--beta", "β")
    if plot and not _matplotlib_available():
        raise typer.BadParameter(f"--plot needs matplotlib, which is not installed; {INSTALL_HINT}", param_hint="--plot")
    do_plot = _matplotlib_available() if plot is None else plot
    path = scenario if scenario is not None else _default_scenario()
    sc = load_scenario_file(path, set_)
    model = design_from_scenario(sc)
    p, m = sc.controller.prediction_horizon, sc.controller.control_horizon
    out_dir = output_dir(out, default_out_dir(sc.name, "stability"), force, (STABILITY_CSV, STABILITY_PNG))

    t0 = time.perf_counter()
    grid = stability_grid(model, p, m, alphas, betas)
    elapsed = time.perf_counter() - t0
    eq26, full = grid["eq26_radius"], grid["full_loop_radius"]
    stable = full < 1.0
    rows = stability_rows(grid)
    write_rows_csv(out_dir / STABILITY_CSV, rows)

    def radii(a: float, b: float) -> tuple[float, float]:
        return eq26_radius(model, p, m, a, b), full_loop_radius(model, p, m, a, b)

    table = Table(title=f"{sc.name}: spectral radius, p = {p}, m = {m}", title_justify="left",
                  caption=f"{alphas.size} α in [{alphas[0]:g}, {alphas[-1]:g}] × {betas.size} β in "
                  f"[{betas[0]:g}, {betas[-1]:g}]; eq. 26: max |eig K_Δx|; full loop: max |eig Φ| of "
                  "\\[x(k), x(k−1), u(k−1)]", caption_justify="left")
    for col in ("", "eq. 26", "full loop"):
        table.add_column(col, justify="left" if not col else "right", no_wrap=True)
    for what, fn in (("min", np.argmin), ("max", np.argmax)):
        values, places = [], []
        for z in (eq26, full):
            i, j = np.unravel_index(fn(z), z.shape)
            values.append(f"{z[i, j]:.4f}")
            places.append(f"{alphas[i]:.4g}, {betas[j]:.4g}")
        table.add_row(f"{what} over the grid", *values)
        table.add_row("  at (α, β)", *places, style="dim")
    own = (sc.controller.alpha, sc.controller.beta)
    points = [(name, (s.alpha, s.beta)) for name, s in sc.variants()]
    if not any(np.allclose(pt, own) for _, pt in points):
        points.insert(0, ("controller", own))
    if not any(np.allclose(pt, PAPER_POINT) for _, pt in points):
        points.append(("paper", PAPER_POINT))
    for label, (a, b) in points:
        r26, rfull = radii(a, b)
        table.add_row(f"{label} ({_cell_text(a, b)})", f"{r26:.4f}", f"{rfull:.4f}")
    out_console.print(table)

    unstable = np.argwhere(~stable)
    eq26_over = int(np.count_nonzero(eq26 > 1.0))
    if unstable.size:
        listed = ", ".join(f"({_cell_text(alphas[i], betas[j])}: {full[i, j]:.4f})" for i, j in unstable[:MAX_LISTED])
        more = f" and {len(unstable) - MAX_LISTED} more" if len(unstable) > MAX_LISTED else ""
        out_console.print(f"[red]unstable:[/] {len(unstable)} of {plural(full.size, 'cell')} {'has' if len(unstable) == 1 else 'have'} a full-loop radius >= 1: "
                          f"{listed}{more}", highlight=False)
    else:
        out_console.print(f"stable: {'the cell has' if full.size == 1 else f'all {full.size} cells have'} a full-loop radius < 1 "
                          f"(largest {full.max():.6f}, margin {1 - full.max():.1e})", highlight=False)
    if eq26_over:
        out_console.print(f"eq. 26 radius > 1 in {plural(eq26_over, 'cell')}", highlight=False)
    written = [STABILITY_CSV]
    if do_plot:
        from mpc_depth.plots.stability import plot_stability

        r_paper = radii(*PAPER_POINT)
        plot_stability(out_dir / STABILITY_PNG, grid,
                       title=f"{sc.name}: spectral radius over α × β (p = {p}, m = {m}, Tc = {sc.sample_time:.4g} s)",
                       own=own, own_radii=radii(*own), paper_radii=r_paper)
        written.append(STABILITY_PNG)
    err_console.print(f"grid of {plural(full.size, 'cell')} in {elapsed * 1e3:.0f} ms; wrote {out_dir}/{', '.join(written)}",
                      highlight=False)
