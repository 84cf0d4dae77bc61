"""`mpc-depth reproduce`: the paper's Tables 3-7 over N noise seeds, and its figures."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.api.support import (
    INSTALL_HINT,
    PAPER_SCENARIOS,
    NewFolder,
    format_table_value,
    matplotlib_available,
    table_metric_label,
)
from mpc_depth.cli import DEFAULT_WORKERS, WorkersOption, app, err_console, out_console, plural
from mpc_depth.cli.examples import epilog
from mpc_depth.cli.progress import make_progress


@app.command(epilog=epilog("reproduce"))
def reproduce(
    seeds: Annotated[int, typer.Option(help="Noise seeds per table entry.")] = 20,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder (default: runs/paper-reproduction-<timestamp>).")
    ] = None,
    workers: WorkersOption = DEFAULT_WORKERS,
    paper_dir: Annotated[
        Path | None,
        typer.Option(
            metavar="DIR",
            help="Folder with the paper's scenarios step.yaml, sine.yaml, triangle.yaml (default: the copies shipped with mpc-depth, as `mpc-depth init` writes them).",
            show_default=False,
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
    plot: Annotated[
        bool | None,
        typer.Option(
            "--plot/--no-plot",
            help="Draw the paper's Figures 1-4 (stability map; trajectories of seed 0) as PNG (default: on when matplotlib is installed).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Run the paper's Tables 3-7 over many noise seeds and set the published numbers beside them.

    Writes tables.md and tables.csv (published value, reproduced mean ± std, and whether the published value lies within mean ± 2 std), the per-seed rows of every table under table_N/, and with --plot the figures of the step, sine and triangle runs (seed 0) under figures/.
    """
    if seeds < 1:
        raise typer.BadParameter(f"must be >= 1; found {seeds}", param_hint="--seeds")
    if workers < 1:
        raise typer.BadParameter(f"must be >= 1; found {workers}", param_hint="--workers")
    if seeds < 3:
        err_console.print(
            f"[yellow]note:[/] with {plural(seeds, 'seed')} the std is {'zero' if seeds == 1 else 'rough'}: "
            "the 'within' column means little; use --seeds 10 or more",
            highlight=False,
        )
    missing = [n for n in PAPER_SCENARIOS if paper_dir is not None and not (paper_dir / n).is_file()]
    if missing:
        raise typer.BadParameter(
            f"{paper_dir} lacks {', '.join(missing)} (point --paper-dir at a folder that holds them, e.g. one written by `mpc-depth init`)",
            param_hint="--paper-dir",
        )
    if plot and not matplotlib_available():
        raise typer.BadParameter(f"needs matplotlib, which is not installed; {INSTALL_HINT}", param_hint="--plot")
    if plot is None:
        plot = matplotlib_available()
        if not plot:
            err_console.print(
                "[yellow]note:[/] matplotlib is not installed, so no figures (pip install 'mpc-depth\\[plot]')",
                highlight=False,
            )
    progress = make_progress(err_console)
    task = progress.add_task("reproducing", total=None)

    started = []

    def on_total(n: int) -> None:  # the inputs are checked: the bar starts
        progress.update(task, total=n)
        progress.start()
        started.append(True)

    try:
        result = api.reproduce(
            seeds,
            paper_dir=paper_dir,
            workers=workers,
            out=out or NewFolder(),
            force=force,
            plot=plot,
            on_total=on_total,
            on_start=lambda label, n: progress.update(task, description=label),
            on_progress=lambda n: progress.advance(task, n),
        )
    finally:
        if started:
            progress.stop()
    _print_tables(result)
    err_console.print(f"wrote {result.out_dir}/" + ", ".join(result.written), highlight=False)
    if result.tables and not any(r.within is not None for r in result.tables):
        # every reproduced value is missing (every run diverged or failed): the files hold what ran
        raise _nothing_judged(result)


def _nothing_judged(result):
    from mpc_depth.errors import IncompleteResultError

    return IncompleteResultError(
        f"reproduce: no published value could be judged: every reproduced value is missing (the runs diverged "
        f"or failed; see the sweeps in {result.out_dir})"
    )


def _print_tables(result) -> None:
    """Each table: the published values beside the reproduced mean ± std; then how many lie within."""
    current = None
    table = None
    for r in result.tables:
        if r.table != current:
            if table is not None:
                out_console.print(table)
            current = r.table
            table = Table(title=f"{r.table.replace('_', ' ').capitalize()}: {r.title}", title_justify="left")
            for col in ("metric", "controller", "published", f"reproduced ({plural(result.seeds, 'seed')})", "within"):
                table.add_column(col, justify="left" if col in ("metric", "controller") else "right")
        within = {True: "[green]yes[/]", False: "[red]no[/]", None: "—"}[r.within]
        assert table is not None
        table.add_row(
            table_metric_label(r.metric),
            r.column,
            format_table_value(r.metric, r.published),
            f"{format_table_value(r.metric, r.mean)} ± {format_table_value(r.metric, r.std)}",
            within,
        )
    if table is not None:
        out_console.print(table)
    judged = [r for r in result.tables if r.within is not None]
    out_console.print(
        f"{sum(r.within for r in judged)} of {len(judged)} published values lie within the reproduced mean ± 2 std",
        highlight=False,
    )
