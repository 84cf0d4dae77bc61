"""`mpc-depth run` and `mpc-depth validate`: a scenario's variants side by side."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.api.support import RUNAWAY_ERROR, RUNAWAY_SPEED, NewFolder
from mpc_depth.cli import EXIT_CHECK_FAILED, SetOption, app, err_console, out_console, plural
from mpc_depth.cli.examples import epilog

METRIC_ROWS = [  # (column, label, format) in the order of the paper's tables
    ("alpha", "α", "{:.4g}"),
    ("beta", "β", "{:.4g}"),
    ("solver", "solver", "{}"),
    ("energy", "energy Σu² (N²)", "{:,.0f}"),
    ("reduction_pct", "reduction vs baseline (%)", "{:.2f}"),
    ("settling_time", "settling time (s)", "{:.2f}"),
    ("mean_abs_error", "mean |error| (m)", "{:.5f}"),
    ("mean_abs_error_steady", "mean |error|, steady windows (m)", "{:.5f}"),
    ("max_abs_error", "max |error| (m)", "{:.5f}"),
    ("mean_abs_error_true", "mean |error|, true depth (m)", "{:.5f}"),
    ("max_abs_error_true", "max |error|, true depth (m)", "{:.5f}"),
    ("mean_abs_error_steady_true", "mean |error|, steady, true depth (m)", "{:.5f}"),
    ("energy_wh", "electrical energy (Wh)", "{:.4f}"),
    ("reduction_j_pct", "electrical reduction (%)", "{:.2f}"),
    ("mean_power_w", "mean electrical power (W)", "{:.3f}"),
    ("endurance_h", "endurance on the battery (h)", "{:.1f}"),
    ("saturated_fraction", "samples at a limit (%)", "{:.1%}"),
    ("solver_failures", "solver failures", "{}"),
    ("solve_time_median_us", "solve time, median (µs)", "{:.1f}"),
]


def fmt_cell(value, spec: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if spec == "{:.1%}":
        return f"{100 * value:.1f}"
    return spec.format(value)


# shown only when some variant has a value (the joule rows have none for a fin input)
OPTIONAL_ROWS = {"mean_abs_error_steady_true", "endurance_h", "energy_wh", "reduction_j_pct", "mean_power_w"}


def _has_value(rows: list[dict], key: str) -> bool:
    return any(not (isinstance(r[key], float) and math.isnan(r[key])) for r in rows)


def metrics_table(rows: list[dict], title: str, input_unit: str = "N") -> Table:
    """Metrics down, variants across: the layout of the paper's Tables 3-5 (Σu² in input_unit²: N
    for a thrust, rad for a fin)."""
    table = Table(title=title, title_justify="left")
    table.add_column("metric")
    for row in rows:
        table.add_column(str(row["controller"]), justify="right")
    for key, label, spec in METRIC_ROWS:
        if key in OPTIONAL_ROWS and not _has_value(rows, key):
            continue
        if key == "energy" and input_unit != "N":
            label, spec = f"energy Σu² ({input_unit}²)", "{:.4g}"
        table.add_row(label, *[fmt_cell(row[key], spec) for row in rows])
    return table


@app.command(epilog=epilog("run"))
def run(
    scenario: Annotated[
        Path, typer.Argument(metavar="SCENARIO", help="Scenario YAML file, e.g. configs/paper/step.yaml.")
    ],
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder (default: runs/<name>-<timestamp>).")
    ] = None,
    set_: SetOption = None,
    seed: Annotated[int | None, typer.Option(min=0, help="Noise seed (overrides the scenario's `seed`).")] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
    timing: Annotated[
        bool,
        typer.Option(
            "--timing/--no-timing",
            help="Also write wall-clock solve times to the CSV files (they differ run to run, so they are left blank by default and the files are byte-identical across runs).",
        ),
    ] = False,
    plot: Annotated[
        bool,
        typer.Option(
            "--plot/--no-plot", help="Also draw trajectory.png: depth, error and input against time (needs matplotlib)."
        ),
    ] = False,
) -> None:
    """Run every controller variant of SCENARIO side by side on the nonlinear plant.

    Prints a table of the variants and writes metrics.csv (one row per variant), trajectory.csv (t, r and z, y, u for each variant) and run.json (the resolved scenario, versions, seed); with --plot also trajectory.png.
    """
    with err_console.status(f"running {scenario} …") as status:
        result = api.run(
            scenario,
            seed=seed,
            overrides=set_ or [],
            out=out or NewFolder(),
            force=force,
            timing=timing,
            plot=plot,
            progress=lambda name: status.update(f"{scenario.stem}: {name} done"),
        )
    sc, out_dir = result.scenario, result.out_dir
    title = f"{sc.name} (seed {result.seed}, baseline {sc.baseline_name})"
    out_console.print(metrics_table(result.rows, title, "rad" if sc.plant.input == "fin" else "N"))
    for message in api.run_warnings(result):
        err_console.print(f"[yellow]warning:[/] {message}", highlight=False)
    failures = sum(r["solver_failures"] for r in result.rows)
    if failures:
        err_console.print(
            f"[yellow]warning:[/] {plural(failures, 'failed solve was', 'failed solves were')} handled by the failure policy "
            "(see solver_failures and the status columns of trajectory.csv)"
        )
    written = "metrics.csv, trajectory.csv, run.json" + (", trajectory.png" if plot else "")
    err_console.print(f"wrote {out_dir}/{written}", highlight=False)
    _report_failed(api.diverged(result), api.unsolved(result), dict(sc.variants()))


def _report_failed(gone: list[tuple[str, float]], unsolved: list[tuple[str, int]], settings: dict) -> None:
    """An error line for each variant that diverged or never had a solve succeed, and exit 1 if one did."""
    for name, n in unsolved:
        err_console.print(
            f"error: variant {name!r}: every one of its {n} solves failed, so its inputs are the failure "
            f"policy's (on_failure: {settings[name].on_failure}) and its metrics describe no controller (see the ok and status "
            "columns of trajectory.csv; loosen the back-end's options or choose another solver)",
            highlight=False,
            markup=False,
            soft_wrap=True,
        )
    for name, t in gone:
        err_console.print(
            f"error: variant {name!r} diverged at t = {t:.3f} s: its state left |z − r| ≤ "
            f"{RUNAWAY_ERROR:g} m, |v| ≤ {RUNAWAY_SPEED:g} m/s or was not finite, so the loop stopped "
            "there (its metrics are NaN; trajectory.csv says 'diverged' from that sample on)",
            highlight=False,
            markup=False,
            soft_wrap=True,
        )
    if gone or unsolved:
        raise typer.Exit(EXIT_CHECK_FAILED)


@app.command(epilog=epilog("validate"))
def validate(
    file: Annotated[Path, typer.Argument(metavar="FILE", help="Scenario YAML file to check.")],
    set_: SetOption = None,
) -> None:
    """Check a scenario file and name every problem (exit 2 if there is one)."""
    sc = api.validate(file, set_ or [])
    names = ", ".join(name for name, _ in sc.variants())
    out_console.print(f"{file}: ok — scenario {sc.name!r}, {sc.n_samples} samples, variants: {names}", highlight=False)
