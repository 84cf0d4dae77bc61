"""`mpc-depth stability`: eq. 26's spectral radius and the full loop's over an α × β grid (Figure 1)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.api.support import INSTALL_HINT, NewFolder, matplotlib_available, parse_range
from mpc_depth.cli import SetOption, app, err_console, out_console, plural
from mpc_depth.cli.examples import epilog

DEFAULT_SCENARIO = Path("configs") / "paper" / "step.yaml"
DEFAULT_BETAS = "0,log:-5:-1.30103:38"  # 0 and 1e-5 … 0.05, ten per decade
MAX_LISTED = 5  # unstable cells listed on the terminal


def _grid_values(text: str, option: str, symbol: str) -> np.ndarray:
    try:
        values = parse_range(text)
    except ValueError as exc:
        raise typer.BadParameter(str(exc), param_hint=option) from None
    bad = values[values < 0]
    if bad.size:
        raise typer.BadParameter(f"{symbol} must be >= 0, found {bad[0]:g} in {text!r}", param_hint=option)
    return np.unique(values)  # sorted, no duplicates: the axes of the heatmap


def _cell_text(alpha: float, beta: float) -> str:
    return f"α = {alpha:.4g}, β = {beta:.4g}"


@app.command(epilog=epilog("stability"))
def stability(
    scenario: Annotated[
        Path | None,
        typer.Argument(
            metavar="SCENARIO",
            help=f"Scenario YAML file (default: the shipped {DEFAULT_SCENARIO}); its design model, p and m are used.",
            show_default=False,
        ),
    ] = None,
    alpha: Annotated[
        str,
        typer.Option(
            "--alpha",
            help="α values: START:STOP:COUNT (linspace), log:START:STOP:COUNT (10^START … 10^STOP), a number, or a comma list.",
        ),
    ] = "0.01:0.5:50",
    beta: Annotated[
        str,
        typer.Option(
            "--beta",
            help="β values: START:STOP:COUNT (linspace), log:START:STOP:COUNT (10^START … 10^STOP), a number, or a comma list of these (default: 0 and 1e-5 … 0.05, 10 per decade); the map's β axis is logarithmic when β spans decades. The paper's Figure 1: 0:0.05:51.",
        ),
    ] = DEFAULT_BETAS,
    set_: SetOption = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder (default: runs/<name>-stability-<timestamp>).")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
    plot: Annotated[
        bool | None,
        typer.Option(
            "--plot/--no-plot",
            help="Write stability.png (default: on when matplotlib is installed).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Spectral radius of eq. 26 and of the full unconstrained loop over an α × β grid.

    Eq. 26 (the paper's Figure 1) leaves out the u(k−1) feedback that the energy term adds.

    The full loop keeps it: state x(k), x(k−1), u(k−1); the design model as plant; no input limit.

    Writes stability.csv (alpha, beta, eq26_radius, full_loop_radius, stable), margins.csv and stability.png.

    margins.csv: at each variant's α and β (and the paper's), the unconstrained loop's gain, phase and delay margins, sensitivity peaks and thrust per metre of sensor noise, broken at the plant's input.

    A cell is stable when its full-loop radius is below 1.

    Prints the range of each radius, the values at each variant's α and β, and any unstable cell.
    """
    alphas = _grid_values(alpha, "--alpha", "α")
    betas = _grid_values(beta, "--beta", "β")
    if plot and not matplotlib_available():
        raise typer.BadParameter(
            f"--plot needs matplotlib, which is not installed; {INSTALL_HINT}", param_hint="--plot"
        )
    grid = api.stability(
        scenario,
        alphas=alphas,
        betas=betas,
        overrides=set_ or [],
        out=out or NewFolder("stability"),
        force=force,
        plot=matplotlib_available() if plot is None else plot,
    )
    out_console.print(_table(grid))
    out_console.print(_margins_table(grid))
    _print_verdict(grid)
    err_console.print(
        f"grid of {plural(grid.full_loop_radius.size, 'cell')} in {grid.elapsed * 1e3:.0f} ms; "
        f"wrote {grid.out_dir}/{', '.join(grid.written)}",
        highlight=False,
    )


def _table(grid) -> Table:
    """Each radius's range over the grid, and its values at the variants' (and the paper's) α and β."""
    alphas, betas = grid.alphas, grid.betas
    table = Table(
        title=f"{grid.scenario}: spectral radius, p = {grid.prediction_horizon}, m = {grid.control_horizon}",
        title_justify="left",
        caption=f"{alphas.size} α in [{alphas[0]:g}, {alphas[-1]:g}] × {betas.size} β in "
        f"[{betas[0]:g}, {betas[-1]:g}]; eq. 26: max |eig K_Δx|; full loop: max |eig Φ| of "
        "\\[x(k), x(k−1), u(k−1)]",
        caption_justify="left",
    )
    for col in ("", "eq. 26", "full loop"):
        table.add_column(col, justify="left" if not col else "right", no_wrap=True)
    for what, fn in (("min", np.argmin), ("max", np.argmax)):
        values, places = [], []
        for z in (grid.eq26_radius, grid.full_loop_radius):
            i, j = np.unravel_index(fn(z), z.shape)
            values.append(f"{z[i, j]:.4f}")
            places.append(f"{alphas[i]:.4g}, {betas[j]:.4g}")
        table.add_row(f"{what} over the grid", *values)
        table.add_row("  at (α, β)", *places, style="dim")
    for label, a, b, r26, rfull in grid.points:
        table.add_row(f"{label} ({_cell_text(a, b)})", f"{r26:.4f}", f"{rfull:.4f}")
    return table


def _number(value: float, fmt: str) -> str:
    return "∞" if value == float("inf") else ("—" if value != value else fmt.format(value))


def _margins_table(grid) -> Table:
    """The classical margins of the unconstrained loop at each point (margins.csv)."""
    table = Table(
        title=f"{grid.scenario}: margins of the unconstrained loop, broken at the plant's input",
        title_justify="left",
        caption="GM gain, PM phase, DM delay margin; Ms = max |S|, Mt = max |T|; u/n: "
        f"{'fin angle' if grid.input_unit == 'rad' else 'thrust'} per metre of depth-sensor noise, RMS under "
        f"white noise and peak over frequency ({grid.input_unit}/m)",
        caption_justify="left",
    )
    for col in ("point", "GM dB", "PM °", "DM s", "Ms", "Mt", "u/n RMS", "u/n max"):
        if col == "point":
            table.add_column(col, justify="left", min_width=max(len(str(r["point"])) for r in grid.margins))
        else:
            table.add_column(col, justify="right", no_wrap=True)
    for row in grid.margins:
        table.add_row(
            row["point"],
            _number(row["gain_margin_db"], "{:.2f}"),
            _number(row["phase_margin_deg"], "{:.1f}"),
            _number(row["delay_margin_s"], "{:.3f}"),
            _number(row["sensitivity_peak"], "{:.3f}"),
            _number(row["complementary_peak"], "{:.3f}"),
            _number(row["noise_to_thrust_rms"], "{:.4g}"),
            _number(row["noise_to_thrust_peak"], "{:.4g}"),
        )
    return table


def _print_verdict(grid) -> None:
    """The unstable cells (the first MAX_LISTED), or the margin when there is none."""
    eq26, full, alphas, betas = grid.eq26_radius, grid.full_loop_radius, grid.alphas, grid.betas
    unstable = np.argwhere(~(full < 1.0))
    eq26_over = int(np.count_nonzero(eq26 > 1.0))
    if unstable.size:
        listed = ", ".join(f"({_cell_text(alphas[i], betas[j])}: {full[i, j]:.4f})" for i, j in unstable[:MAX_LISTED])
        more = f" and {len(unstable) - MAX_LISTED} more" if len(unstable) > MAX_LISTED else ""
        out_console.print(
            f"[red]unstable:[/] {len(unstable)} of {plural(full.size, 'cell')} {'has' if len(unstable) == 1 else 'have'} a full-loop radius >= 1: "
            f"{listed}{more}",
            highlight=False,
        )
    else:
        out_console.print(
            f"stable: {'the cell has' if full.size == 1 else f'all {full.size} cells have'} a full-loop radius < 1 "
            f"(largest {full.max():.6f}, margin {1 - full.max():.1e})",
            highlight=False,
        )
    if eq26_over:
        out_console.print(f"eq. 26 radius > 1 in {plural(eq26_over, 'cell')}", highlight=False)
