"""`mpc-depth tune`: the β (optionally α) of least energy within an error budget."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.api.support import NewFolder
from mpc_depth.cli import (
    DEFAULT_WORKERS,
    EXIT_CHECK_FAILED,
    SetOption,
    WorkersOption,
    app,
    err_console,
    number_values,
    out_console,
    plural,
)
from mpc_depth.cli.examples import epilog


@app.command(epilog=epilog("tune"))
def tune(
    scenario: Annotated[
        Path, typer.Argument(metavar="SCENARIO", help="Scenario YAML file, e.g. configs/paper/sine.yaml.")
    ],
    max_error: Annotated[
        float,
        typer.Option(
            "--max-error", "-e", help="The error budget E in metres: the mean over seeds of --metric must stay <= E."
        ),
    ],
    seeds: Annotated[int, typer.Option(help="Noise seeds per point (the sweep's common streams).")] = 3,
    metric: Annotated[
        str,
        typer.Option(
            help="Error metric held to the budget: mean_abs_error (measured depth, the paper's), "
            "mean_abs_error_true, max_abs_error, mean_abs_error_steady, ..."
        ),
    ] = "mean_abs_error",
    energy_metric: Annotated[
        str, typer.Option(help="Energy minimised: energy (Σu², N²), energy_j (electrical, J) or thruster_energy_j.")
    ] = "energy",
    alpha: Annotated[
        bool, typer.Option("--alpha/--no-alpha", help="Also tune α over --alphas (β is bisected for each α).")
    ] = False,
    betas: Annotated[
        str | None,
        typer.Option(
            help="Coarse β grid, as in sweep --grid: log:-6:-2:13 for a 16 N input (default, scaled by "
            "(16 N / u_max)² for other vehicles; 0 is always added) or v1,v2,..."
        ),
    ] = None,
    alphas: Annotated[
        str | None,
        typer.Option(
            help="α grid with --alpha (default log:-2:-0.30103:6, 0.01 … 0.5 for a 16 N input, scaled by "
            "16 N / u_max for other vehicles; and the scenario's α)."
        ),
    ] = None,
    bisections: Annotated[int, typer.Option(help="Bisection steps on β at the budget's boundary.")] = 6,
    variant: Annotated[str | None, typer.Option(help="The variant to tune (the last non-baseline one).")] = None,
    root_seed: Annotated[int, typer.Option(help="Root of the noise seed sequence.")] = 0,
    set_: SetOption = None,
    workers: WorkersOption = DEFAULT_WORKERS,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder (default: runs/<name>-tune-<timestamp>).")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
) -> None:
    """Find the β (with --alpha, also α) of least energy whose mean error over seeds stays within --max-error.

    A coarse sweep over β (0 and a log grid), then bisection on β at the budget's boundary; the same noise seeds for every point. Prints the choice and the energy saved against β = 0, and writes tune.csv (every point), tune.json (the choice) and the sweeps' files. Exit 1 if no point meets the budget.
    """
    if workers < 1:
        raise typer.BadParameter(f"must be >= 1; found {workers}", param_hint="--workers")
    beta_values, alpha_values = number_values(betas, "--betas"), number_values(alphas, "--alphas")
    with err_console.status(f"tuning {scenario} …") as status:
        result = api.tune(
            scenario,
            max_error,
            seeds=seeds,
            metric=metric,
            energy_metric=energy_metric,
            tune_alpha=alpha,
            betas=beta_values,
            alphas=alpha_values,
            bisections=bisections,
            overrides=set_ or [],
            variant=variant,
            root_seed=root_seed,
            workers=workers,
            out=out or NewFolder("tune"),
            force=force,
            progress=status.update,
        )
    out_console.print(_table(result))
    for note in result.notes:
        err_console.print(f"[yellow]note:[/] {note}", highlight=False, soft_wrap=True)
    _check_choice(result)
    _print_choice(result)
    err_console.print(f"wrote {result.out_dir}/tune.csv, tune.json, coarse/, bisect/", highlight=False, soft_wrap=True)


def _check_choice(result) -> None:
    """Exit 1 (2 for a metric that is NaN everywhere) with the reason when no point meets the budget."""
    c, out_dir = result.choice, result.out_dir
    if c is None and not any(p.runs_ok for p in result.points):
        err_console.print(
            f"error: no run of any point finished ok (each diverged or failed; see the status column of "
            f"{out_dir}/coarse/sweep.csv), so no β can be chosen",
            highlight=False,
            soft_wrap=True,
            markup=False,
        )
        raise typer.Exit(EXIT_CHECK_FAILED)
    if c is None and all(math.isnan(p.error_mean) for p in result.points):
        err_console.print(
            f"error: {result.metric} is not defined for this scenario (NaN at every point: e.g. "
            "mean_abs_error_steady needs metrics.steady_windows); choose another --metric",
            highlight=False,
            soft_wrap=True,
        )
        raise typer.Exit(2)
    if c is None:
        err_console.print(
            f"no β meets {result.metric} <= {result.max_error:g} m over {plural(len(result.seeds), 'seed')}; "
            f"see {out_dir}/tune.csv",
            highlight=False,
            soft_wrap=True,
        )
        raise typer.Exit(EXIT_CHECK_FAILED)


def _print_choice(result) -> None:
    """The choice, the energy it saves against β = 0, and the --set texts that select it."""
    unit = f"{result.input_unit}²" if result.energy_metric == "energy" else "J"
    c, ref = result.choice, result.reference
    out_console.print(
        f"choice: α = {c.alpha:.4g}, β = {c.beta:.4g}: {result.metric} {c.error_mean:.5f} ± {c.error_std:.5f} m "
        f"(<= {result.max_error:g}) over {plural(len(result.seeds), 'seed')}; {result.energy_metric} {c.energy_mean:,.1f} {unit}",
        highlight=False,
        soft_wrap=True,
    )
    if ref is not None:
        out_console.print(
            f"energy saved against β = 0 (α = {ref.alpha:.4g}, {result.energy_metric} {ref.energy_mean:,.1f} {unit}, "
            f"{result.metric} {ref.error_mean:.5f} m): {result.saved_pct:.2f} %",
            highlight=False,
            soft_wrap=True,
        )
    out_console.print(
        "use it with: " + " ".join(f"--set {o}" for o in result.overrides), highlight=False, soft_wrap=True
    )


def _table(result) -> Table:
    table = Table(
        title=f"{result.scenario}: {result.variant}, {result.metric} <= {result.max_error:g} m", title_justify="left"
    )
    for col in ("stage", "α", "β", f"{result.metric} (m)", result.energy_metric, "ok"):
        table.add_column(col, justify="left" if col == "stage" else "right")
    for p in sorted(result.points, key=lambda p: (p.alpha, p.beta)):
        mark = "✓" if p.feasible else ("fail" if p.runs_ok < p.runs else "")
        chosen = " ←" if p is result.choice else ""
        err = "—" if math.isnan(p.error_mean) else f"{p.error_mean:.5f}"
        en = "—" if math.isnan(p.energy_mean) else f"{p.energy_mean:,.1f}"
        table.add_row(p.stage, f"{p.alpha:.4g}", f"{p.beta:.4g}", err, en, mark + chosen)
    return table
