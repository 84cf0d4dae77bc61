"""`mpc-depth plot`: the figures of run folders (depth, error, input and power against time) and sweep folders (heatmaps, line plots)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from mpc_depth import api
from mpc_depth.cli import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, app, err_console
from mpc_depth.cli.examples import epilog
from mpc_depth.errors import IncompleteResultError, PlotUnavailableError, RunFolderError

# typer's rich help keeps a docstring's line breaks and re-wraps them, so the paragraphs are single lines
HELP = "\n\n".join(
    [
        "Draw the figures of each FOLDER: trajectory.png for a run folder, heatmap.png (lineplot.png for one swept field) for a sweep folder, "
        "written into the folder.",
        "A run folder (mpc-depth run): stacked panels on one time axis, as the paper's Figures 2-5, each variant in "
        "its own colour and line style: (a) the reference and each variant's true depth, drawn downward; (b) the "
        "tracking error, r − y on the measured depth (light grey) and r − z on the true depth, with the scenario's "
        "error and steady windows shaded (the axis zooms onto the steady-state error when the transients would "
        "flatten it, and says so); (c) the input u with dashed lines at ±u_max, one panel per variant; (d) for a "
        "thrust input, the electrical power (a 5 s running mean) and the cumulative energy in Wh. The legend gives "
        "each variant's energy Σu² and its reduction against the baseline, from run.json.",
        "A sweep folder (mpc-depth sweep): for a grid over two fields (α × β), heatmap.png: the mean energy and the "
        "mean error per cell, the knee of the Pareto front and the paper's point marked; for one field, "
        "lineplot.png: both against it, mean ± 1 std over seeds.",
        "Needs matplotlib: pip install 'mpc-depth\\[plot]'. Exit 2 when a folder or its files are missing or "
        "malformed (the message names the file and the line); exit 1 when a folder has nothing to draw (every "
        "run of a sweep diverged), after drawing the others.",
    ]
)


@app.command(help=HELP, epilog=epilog("plot"))
def plot(
    folders: Annotated[
        list[Path],
        typer.Argument(
            metavar="FOLDER",
            show_default=False,
            help="Run folders written by `mpc-depth run` (trajectory.csv, and run.json for the title, windows, "
            "limits and energies) or sweep folders written by `mpc-depth sweep` (sweep.json, sweep_summary.csv).",
        ),
    ],
) -> None:
    """Draw trajectory.png in each run folder, heatmap.png or lineplot.png in each sweep folder (help text: HELP)."""
    for folder in folders:  # check them all before drawing any
        api.plot_kind(folder)
    empty = 0
    for folder in folders:
        try:
            with err_console.status(f"plotting {folder} …"):
                written = api.plot_folder(folder)
        except PlotUnavailableError as exc:
            sys.stderr.write(f"error: {exc}\n")  # unwrapped, as main() writes errors
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except RunFolderError as exc:
            raise typer.BadParameter(str(exc), param_hint="FOLDER") from None
        except IncompleteResultError as exc:  # nothing to draw (every row diverged): said, the others drawn, exit 1
            sys.stderr.write(f"error: {exc}\n")
            empty += 1
            continue
        for path in written:
            err_console.print(f"wrote {path}", highlight=False, markup=False, soft_wrap=True)
    if empty:
        raise typer.Exit(EXIT_CHECK_FAILED)
