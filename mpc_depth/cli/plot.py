"""`mpc-depth plot`: the figures of run folders (depth, tracking error and input against time)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from . import EXIT_BAD_INPUT, app, err_console


# typer's rich help keeps a docstring's line breaks and re-wraps them, so the paragraphs are single lines
HELP = "\n\n".join([
    "Draw the figures of each RUN_DIR: trajectory.png, written into the folder.",
    "Three stacked panels on one time axis, as the paper's Figures 2-5: (a) the reference and each variant's "
    "true depth; (b) the tracking error, r − y on the measured depth (light) and r − z on the true depth (dark), "
    "with the scenario's error and steady windows shaded (the axis zooms onto the steady-state error when the "
    "transients would flatten it, and says so); (c) the input u with dashed lines at ±u_max. The legend gives "
    "each variant's energy Σu² and its reduction against the baseline, from run.json.",
    "Needs matplotlib: pip install 'mpc-depth\\[plot]'. Exit 2 when a folder or its trajectory.csv is missing "
    "or malformed.",
])


@app.command(help=HELP)
def plot(
    run_dirs: Annotated[list[Path], typer.Argument(
        metavar="RUN_DIR", show_default=False,
        help="Run folder(s) written by `mpc-depth run`, holding trajectory.csv (and run.json for the title, "
        "windows, limits and energies).")],
) -> None:
    """Draw trajectory.png in each run folder (help text: HELP)."""
    from ..plots import TRAJECTORY_FILE, PlotUnavailableError, RunFolderError, plot_run

    for run_dir in run_dirs:  # check them all before drawing any
        if not run_dir.is_dir():
            raise typer.BadParameter(f"{run_dir}: no such run folder", param_hint="RUN_DIR")
        if not (run_dir / TRAJECTORY_FILE).is_file():
            raise typer.BadParameter(f"{run_dir} holds no {TRAJECTORY_FILE}; is it a folder written by "
                                     "`mpc-depth run`?", param_hint="RUN_DIR")
    for run_dir in run_dirs:
        try:
            with err_console.status(f"plotting {run_dir} …"):
                written = plot_run(run_dir)
        except PlotUnavailableError as exc:
            sys.stderr.write(f"error: {exc}\n")  # unwrapped, as main() writes errors
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except RunFolderError as exc:
            raise typer.BadParameter(str(exc), param_hint="RUN_DIR") from None
        for path in written:
            err_console.print(f"wrote {path}", highlight=False, markup=False, soft_wrap=True)
