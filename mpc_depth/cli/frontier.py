"""`mpc-depth frontier`: the energy–error fronts of the knobs α, β, α × β and the electrical cost."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.api.support import NewFolder, frontier_families
from mpc_depth.cli import (
    DEFAULT_WORKERS,
    EXIT_INTERRUPTED,
    INTERRUPT_REPORTED,
    SchedulerOption,
    SetOption,
    WorkersOption,
    app,
    err_console,
    number_values,
    out_console,
)
from mpc_depth.cli.examples import epilog


@app.command(epilog=epilog("frontier"))
def frontier(
    scenario: Annotated[
        Path, typer.Argument(metavar="SCENARIO", help="Scenario YAML file, e.g. configs/paper/step.yaml.")
    ],
    seeds: Annotated[int, typer.Option(help="Noise seeds per point (common to every point and family).")] = 3,
    points: Annotated[
        int,
        typer.Option(
            help="Values per swept knob: K α, K β (with 0), K γ (with 0); alpha_beta is K × K, electrical "
            "K α × the K−1 γ > 0 at β = 0, and α × β at γ = 0."
        ),
    ] = 8,
    error_metric: Annotated[
        str,
        typer.Option(
            help="The error on the fronts' x axis: mean_abs_error (measured depth, the paper's), "
            "mean_abs_error_true, mean_abs_error_steady, max_abs_error, ..."
        ),
    ] = "mean_abs_error",
    families: Annotated[
        str, typer.Option(help="Comma-separated families: alpha, beta, alpha_beta, electrical.")
    ] = "alpha,beta,alpha_beta,electrical",
    levels: Annotated[
        str | None,
        typer.Option(
            help="Error levels (m) for frontier_summary.csv, e.g. 0.057,0.06,0.065 "
            "(default: 5 levels inside the range every front covers)."
        ),
    ] = None,
    alphas: Annotated[
        str | None,
        typer.Option(
            help="α values, as in sweep --grid (default: K values 0.01 … 0.5 for a 16 N input, log-spaced, scaled by "
            "16 N / u_max for other vehicles; the scenario's α is added)."
        ),
    ] = None,
    betas: Annotated[
        str | None,
        typer.Option(
            help="β values (default: 0 and K−1 values 1e-6 … 3e-3 for a 16 N input, scaled by (16 N / u_max)²; "
            "0 and the scenario's β are added)."
        ),
    ] = None,
    gammas: Annotated[
        str | None, typer.Option(help="γ values in m²/J (default: 0 and K−1 values 1e-4 … 0.03).")
    ] = None,
    qp_solver: Annotated[
        str | None,
        typer.Option(
            help="Back-end of the Σu² families (default: the scenario's if it is an exact one, else daqp; closed: the clipped closed form)."
        ),
    ] = None,
    conic_solver: Annotated[str, typer.Option(help="Back-end of the electrical family: clarabel or scs.")] = "clarabel",
    variant: Annotated[
        str | None, typer.Option(help="The variant whose settings the families start from (the last non-baseline one).")
    ] = None,
    root_seed: Annotated[int, typer.Option(help="Root of the noise seed sequence.")] = 0,
    set_: SetOption = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            help="Output folder (default: runs/<name>-frontier-<timestamp>); one subfolder per family holds its sweep.",
        ),
    ] = None,
    workers: WorkersOption = DEFAULT_WORKERS,
    scheduler: SchedulerOption = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Complete the sweeps in --out: finished rows are kept, the rest run.")
    ] = False,
    force: Annotated[bool, typer.Option("--force", help="Start again in an existing --out folder.")] = False,
    plot: Annotated[bool, typer.Option("--plot/--no-plot", help="Draw frontier.png (needs matplotlib).")] = True,
) -> None:
    """Trace the energy–error fronts of four ways of tuning the MPC, on common noise seeds.

    Families: alpha (β = 0, α varied), beta (the paper's knob, at the scenario's α), alpha_beta (both), and electrical (the thrusters' power in the cost: α × γ at β = 0, and α × β at γ = 0, where it is the quadratic cost, so that it holds every other family's points). Each family is a sweep in its own subfolder of --out (the electrical family's γ = 0 slice in electrical_gamma0; resumable, parallel, Dask). A front is the lower convex hull of the family's points. Writes frontier.csv (every point, its front marked), frontier_summary.csv (joules each family needs at the error levels, and the saving against the best Σu² family and against β), frontier.json and frontier.png.
    """
    _check_runs(workers, resume, out, force)
    fams = _families(families)
    level_values = number_values(levels, "--levels")
    if level_values is not None and any(not math.isfinite(v) or v <= 0 for v in level_values):
        raise typer.BadParameter(f"expected positive numbers of metres, found {level_values!r}", param_hint="--levels")
    grids = {
        name: number_values(text, f"--{name}")
        for name, text in (("alphas", alphas), ("betas", betas), ("gammas", gammas))
    }
    t0 = time.perf_counter()
    done = {"rows": 0}
    default = NewFolder("frontier")
    try:
        with err_console.status(f"frontier of {scenario} …") as status:

            def progress(text: str) -> None:
                status.update(f"{text} ({done['rows']} runs done, {time.perf_counter() - t0:.0f} s)")
                err_console.print(text, highlight=False)

            result = api.frontier(
                scenario,
                seeds=seeds,
                points=points,
                error_metric=error_metric,
                families=fams,
                levels=level_values,
                qp_solver=qp_solver,
                conic_solver=conic_solver,
                overrides=set_ or [],
                variant=variant,
                root_seed=root_seed,
                workers=workers,
                scheduler=scheduler,
                out=out or default,
                force=force,
                resume=resume,
                plot=plot,
                progress=progress,
                on_progress=lambda n: done.__setitem__("rows", done["rows"] + n),
                **grids,
            )
    except KeyboardInterrupt:
        err_console.print(
            f"interrupted after {done['rows']} runs; each family's sweep.csv holds its finished rows. "
            f"Complete it with: {_resume_command(out or default.path)}",
            highlight=False,
            soft_wrap=True,
        )
        INTERRUPT_REPORTED.append(True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    _report(result, time.perf_counter() - t0)


def _resume_command(folder) -> str:
    """The command as it was given, with --resume and --out FOLDER (and without --force): the same
    seeds, points and grids, which a resume must have."""
    import shlex
    import sys

    args, skip = [], False
    for arg in sys.argv[1:]:
        if skip:
            skip = False
            continue
        if arg in ("--out", "-o"):
            skip = True
            continue
        if arg.startswith("--out=") or arg in ("--force", "--resume"):
            continue
        args.append(arg)
    return shlex.join(["mpc-depth", *args, "--resume", "--out", str(folder)])


def _check_runs(workers: int, resume: bool, out: Path | None, force: bool) -> None:
    """--workers at least 1; --resume with --out and without --force."""
    if workers < 1:
        raise typer.BadParameter(f"must be >= 1; found {workers}", param_hint="--workers")
    if resume and out is None:
        raise typer.BadParameter("--resume needs the --out folder of the frontier to complete", param_hint="--resume")
    if resume and force:
        raise typer.BadParameter(
            "--resume keeps the rows already written and --force discards them: choose one", param_hint="--force"
        )


def _families(text: str) -> list[str]:
    """--families as a list, each one of the known families."""
    known = frontier_families()
    fams = [f.strip() for f in text.split(",") if f.strip()]
    bad = [f for f in fams if f not in known]
    if bad or not fams:
        raise typer.BadParameter(
            f"unknown {', '.join(map(repr, bad)) or 'none given'}; allowed: {', '.join(known)}", param_hint="--families"
        )
    return fams


def _report(result, elapsed: float) -> None:
    """The table, the electrical front's check, the notes and warnings, the files written."""
    out_console.print(_table(result))
    for key, where in (("common", "where every front is defined"), ("pairwise", "wherever it and a Σu² front are")):
        c = result.check.get(key) or {}
        if c.get("compared"):
            lo, hi = c["error_range"]
            out_console.print(
                f"electrical front against the best Σu² front {where} ({lo:.4g}–{hi:.4g} m, {c['compared']} front points): "
                f"{'never more joules' if c['never_worse'] else 'more joules somewhere'}; saving from "
                f"{round(c['min_saving_pct'], 2) + 0.0:+.2f} % (at {c['min_saving_at']:.4g} m) to {c['max_saving_pct']:+.2f} % "
                f"(at {c['max_saving_at']:.4g} m)",
                highlight=False,
                soft_wrap=True,
            )
    for note in result.notes:
        err_console.print(f"[yellow]note:[/] {note}", highlight=False, soft_wrap=True)
    bad_points = [p for p in result.points if p.runs_ok < p.seeds]
    if bad_points:
        err_console.print(
            f"[yellow]warning:[/] {len(bad_points)} points have runs that are not ok (see the family's "
            "sweep.csv); they are left off the fronts",
            highlight=False,
            soft_wrap=True,
        )
    out_console.print(f"{len(result.points)} points × {result.seeds} seeds in {elapsed:.1f} s", highlight=False)
    err_console.print(
        f"wrote {result.out_dir}/" + ", ".join(p.name for p in result.written) + ", and the families' sweep folders",
        highlight=False,
        soft_wrap=True,
    )


def _table(result) -> Table:
    fams = [f for f in frontier_families() if result.family(f)]
    table = Table(
        title=f"{result.scenario}: joules needed at each level of {result.metric} (mean over {result.seeds} seeds, "
        "along each family's front; saved: by the electrical cost against the best Σu² family)",
        title_justify="left",
    )
    short = {"alpha": "α", "beta": "β", "alpha_beta": "α×β", "electrical": "electrical"}
    table.add_column("error (m)", justify="right", no_wrap=True)
    for f in fams:
        table.add_column(short[f] + " (J)", justify="right", no_wrap=True)
    table.add_column("best Σu²", justify="left", no_wrap=True)
    table.add_column("saved", justify="right", no_wrap=True)
    by_level: dict[float, dict[str, dict]] = {}
    for r in result.summary:
        by_level.setdefault(r["error_level"], {})[r["family"]] = r
    for level, rows in by_level.items():
        cells = [f"{level:.4f}"]
        for f in fams:
            j = rows[f]["energy_j"] if f in rows else math.nan
            cells.append("—" if math.isnan(j) else f"{j:,.1f}")
        any_row = next(iter(rows.values()))
        cells.append(short.get(any_row["best_sumsq_family"], "—"))
        e = rows.get("electrical", {}).get("saving_vs_best_sumsq_pct", math.nan)
        cells.append("—" if math.isnan(e) else f"{e:.2f} %")
        table.add_row(*cells)
    return table
