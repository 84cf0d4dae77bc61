"""`mpc-depth reproduce`: the paper's Tables 3-7 over N noise seeds, and its figures."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Table

from mpc_depth.cli import app, default_out_dir, err_console, load_scenario_file, out_console, plural
from mpc_depth.cli.progress import make_progress
from mpc_depth.output.results import STABILITY_PNG, TABLES_CSV, TABLES_MD

PAPER_SCENARIOS = ("step.yaml", "sine.yaml", "triangle.yaml")


@app.command()
def reproduce(
    seeds: Annotated[int, typer.Option(help="Noise seeds per table entry.")] = 20,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output folder (default: runs/paper-reproduction-<timestamp>).")] = None,
    workers: Annotated[int, typer.Option(help="Local worker processes (one per core by default).")] = os.cpu_count() or 1,
    paper_dir: Annotated[Optional[Path], typer.Option(metavar="DIR", help="Folder with the paper's scenarios step.yaml, sine.yaml, triangle.yaml (default: the copies shipped with mpc-depth, as `mpc-depth init` writes them).", show_default=False)] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
    plot: Annotated[Optional[bool], typer.Option("--plot/--no-plot", help="Draw the paper's Figures 1-4 (stability map; trajectories of seed 0) as PNG (default: on when matplotlib is installed).", show_default=False)] = None,
) -> None:
    """Run the paper's Tables 3-7 over many noise seeds and set the published numbers beside them.

    Writes tables.md and tables.csv (published value, reproduced mean ± std, and whether the published value lies within mean ± 2 std), the per-seed rows of every table under table_N/, and with --plot the figures of the step, sine and triangle runs (seed 0) under figures/.
    """
    from mpc_depth.studies.experiment import run_scenario
    from mpc_depth.studies.reproduce import METRIC_LABELS, fmt_cell, reproduce_tables, tables_markdown
    from mpc_depth.output.results import atomic_write_text, output_dir, write_rows_csv, write_run
    from mpc_depth.config import load_scenario
    from mpc_depth.studies.sweep import noise_seed

    if seeds < 1:
        raise typer.BadParameter(f"must be >= 1; found {seeds}", param_hint="--seeds")
    if workers < 1:
        raise typer.BadParameter(f"must be >= 1; found {workers}", param_hint="--workers")
    if seeds < 3:
        err_console.print(f"[yellow]note:[/] with {plural(seeds, 'seed')} the std is {'zero' if seeds == 1 else 'rough'}: "
                          "the 'within' column means little; use --seeds 10 or more", highlight=False)
    if paper_dir is None:
        from mpc_depth.output.shipped import paper_dir as shipped_paper_dir

        paper_dir = shipped_paper_dir()
    missing = [n for n in PAPER_SCENARIOS if not (paper_dir / n).is_file()]
    if missing:
        raise typer.BadParameter(f"{paper_dir} lacks {', '.join(missing)} (point --paper-dir at a folder that holds them, e.g. one written by `mpc-depth init`)",
                                 param_hint="--paper-dir")
    for name in PAPER_SCENARIOS:  # every input checked before any work
        load_scenario_file(paper_dir / name, [], runs=seeds)
    import importlib.util

    has_matplotlib = importlib.util.find_spec("matplotlib") is not None
    if plot and not has_matplotlib:
        from mpc_depth.plots import INSTALL_HINT

        raise typer.BadParameter(f"needs matplotlib, which is not installed; {INSTALL_HINT}", param_hint="--plot")
    if plot is None:
        plot = has_matplotlib
        if not plot:
            err_console.print("[yellow]note:[/] matplotlib is not installed, so no figures (pip install "
                              "'mpc-depth\\[plot]')", highlight=False)
    out_dir = output_dir(out, default_out_dir("paper-reproduction"), force, (TABLES_MD, TABLES_CSV))
    from mpc_depth.studies.reproduce import planned_runs

    progress = make_progress(err_console)
    with progress:
        task = progress.add_task("reproducing", total=planned_runs(seeds))

        def on_start(label: str, n: int) -> None:
            progress.update(task, description=label)

        rows = reproduce_tables(paper_dir, seeds, out_dir, workers=workers,
                                on_progress=lambda n: progress.advance(task, n), on_start=on_start)
    write_rows_csv(out_dir / TABLES_CSV, [r.as_dict() for r in rows])
    atomic_write_text(out_dir / TABLES_MD, tables_markdown(rows, seeds))

    current = None
    table = None
    for r in rows:
        if r.table != current:
            if table is not None:
                out_console.print(table)
            current = r.table
            table = Table(title=f"{r.table.replace('_', ' ').capitalize()}: {r.title}", title_justify="left")
            for col in ("metric", "controller", "published", f"reproduced ({plural(seeds, 'seed')})", "within"):
                table.add_column(col, justify="left" if col in ("metric", "controller") else "right")
        within = {True: "[green]yes[/]", False: "[red]no[/]", None: "—"}[r.within]
        table.add_row(METRIC_LABELS.get(r.metric, r.metric), r.column, fmt_cell(r.metric, r.published),
                      f"{fmt_cell(r.metric, r.mean)} ± {fmt_cell(r.metric, r.std)}", within)
    if table is not None:
        out_console.print(table)
    judged = [r for r in rows if r.within is not None]
    out_console.print(f"{sum(r.within for r in judged)} of {len(judged)} published values lie within the reproduced "
                      "mean ± 2 std", highlight=False)

    written = [TABLES_MD, TABLES_CSV]
    if plot:
        from mpc_depth.plots import plot_run

        seed = noise_seed(0, 0)
        for name in PAPER_SCENARIOS:
            folder = out_dir / "figures" / name.removesuffix(".yaml")
            folder.mkdir(parents=True, exist_ok=True)
            result = run_scenario(load_scenario(paper_dir / name), seed=seed)
            write_run(folder, result, source=str(paper_dir / name))
            plot_run(folder)
        written.append("figures/*/trajectory.png")
        written.append(_figure_1(paper_dir, out_dir))
    err_console.print(f"wrote {out_dir}/" + ", ".join(written), highlight=False)


def _figure_1(paper_dir: Path, out_dir: Path) -> str:
    """The paper's Figure 1: eq. 26 over α ∈ [0.01, 0.5] × β ∈ [0, 0.05], beside the full loop's radius."""
    import numpy as np

    from mpc_depth.plots.stability import plot_stability
    from mpc_depth.config import load_scenario
    from mpc_depth.loop.simulate import design_from_scenario
    from mpc_depth.analysis.stability import eq26_radius, full_loop_radius, stability_grid

    sc = load_scenario(paper_dir / "step.yaml")
    model, c = design_from_scenario(sc), sc.controller
    p, m = c.prediction_horizon, c.control_horizon
    grid = stability_grid(model, p, m, np.linspace(0.01, 0.5, 50), np.linspace(0.0, 0.05, 51))
    radii = (eq26_radius(model, p, m, 0.01, 1e-4), full_loop_radius(model, p, m, 0.01, 1e-4))
    plot_stability(out_dir / "figures" / STABILITY_PNG, grid, paper_radii=radii,
                   title=f"Figure 1: spectral radius over α × β (p = {p}, m = {m})")
    return "figures/stability.png"
