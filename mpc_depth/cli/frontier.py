"""`mpc-depth frontier`: the energy–error fronts of the knobs α, β, α × β and the electrical cost."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.api.support import NewFolder, frontier_defaults, frontier_families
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

DEFAULTS = frontier_defaults()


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
            "K α × K β × the K−1 γ > 0 (at β = 0 only with --no-electrical-beta), and α × β at γ = 0."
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
    conic_solver: Annotated[
        str | None,
        typer.Option(
            help=f"Back-end of the electrical family's γ > 0 points (default: {DEFAULTS['electrical_solver']}, the compiled "
            "solver on the batch path): native, clarabel or scs (the same front, one run at a time)."
        ),
    ] = None,
    electrical_beta: Annotated[
        bool | None,
        typer.Option(
            "--electrical-beta/--no-electrical-beta",
            help="Sweep the electrical family's γ > 0 with every β (α × β × γ, the default; K times its γ > 0 runs) "
            "or, with --no-electrical-beta, at β = 0 only.",
            show_default=False,
        ),
    ] = None,
    gap_error: Annotated[
        float,
        typer.Option(
            help="Refinement: neighbours of a family's single-controller front further apart than this in mean "
            "error (m) and than --gap-joules in mean joules are a gap; the knobs between them are bisected "
            "(log space) and run on the same seeds."
        ),
    ] = DEFAULTS["gap_error"],
    gap_joules: Annotated[
        float,
        typer.Option(help="Refinement: the joules tolerance of a gap, in % of the larger of the two neighbours."),
    ] = DEFAULTS["gap_joules_pct"],
    refine_budget: Annotated[
        int,
        typer.Option(
            help="Refinement: at most this many new points per family (0: no refinement; the grid's gaps are still "
            "reported). frontier.json records the rounds and the gaps that remain."
        ),
    ] = DEFAULTS["refine_budget"],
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

    Families: alpha (β = 0, α varied), beta (the paper's knob, at the scenario's α), alpha_beta (both), and electrical (the thrusters' power in the cost: α × β × γ for γ > 0 on the compiled native solver, --no-electrical-beta for β = 0 only, and α × β at γ = 0, where it is the quadratic cost, so that it holds every other family's points). Each family is a sweep in its own subfolder of --out (the electrical family's γ = 0 slice in electrical_gamma0; resumable, parallel, Dask). A family's front is its non-dominated evaluated controllers (single controllers, each with its α, β, γ), refined where neighbours are further apart than --gap-error and --gap-joules (rounds in <family>/refine-<k>); the lower convex hull (a mix of controllers across missions) is a second reading. Writes frontier.csv (every point, both fronts marked), frontier_summary.csv (at each error level the best single controller of each family within it, named, and the saving against the best Σu² family and against β; the hull's readings in *_hull columns), frontier.json (with the refinement and the gaps that remain) and frontier.png.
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
                electrical_with_beta=electrical_beta,
                gap_error=gap_error,
                gap_joules_pct=gap_joules,
                refine_budget=refine_budget,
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
    """The table, the electrical front's check (single controllers, then the hulls), the refinement
    and the gaps left, the notes and warnings, the files written."""
    out_console.print(_table(result))
    for line in _controller_lines(result):
        out_console.print(line, highlight=False, soft_wrap=True)
    for line in _check_lines(result):
        out_console.print(line, highlight=False, soft_wrap=True)
    for line in _refinement_lines(result.refinement):
        out_console.print(line, highlight=False, soft_wrap=True)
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


def _controller(c: dict | None) -> str:
    """A controller of frontier.json's check: its knobs, mean ± std of error and joules."""
    if not c:
        return "—"
    return (
        f"α {c['alpha']:.3g}, β {c['beta']:.3g}, γ {c['gamma']:.3g} ({c['family']}; error {c['error_mean']:.4f} ± {c['error_std']:.4f} m, "
        f"{c['energy_j_mean']:,.0f} ± {c['energy_j_std']:,.0f} J)"
    )


def _check_lines(result) -> list[str]:
    lines = []
    for check, what in ((result.check, "best single electrical controller"), (result.check_hull, "electrical hull")):
        for key, where in (("common", "where every front is defined"), ("pairwise", "wherever it and a Σu² front are")):
            c = (check or {}).get(key) or {}
            if not c.get("compared"):
                continue
            lo, hi = c["error_range"]
            against = "the best single Σu² controller" if check is result.check else "the best Σu² hull (mixes)"
            line = (
                f"{what} against {against} {where} ({lo:.4g}–{hi:.4g} m, {c['compared']} front points): "
                f"{'never more joules' if c['never_worse'] else 'more joules somewhere'}; saving from "
                f"{round(c['min_saving_pct'], 2) + 0.0:+.2f} % (at {c['min_saving_at']:.4g} m) to {c['max_saving_pct']:+.2f} % "
                f"(at {c['max_saving_at']:.4g} m)"
            )
            if c.get("max_saving_controller"):
                line += f", by {_controller(c['max_saving_controller'])} against {_controller(c['max_saving_against'])}"
            lines.append(line)
    return lines


def _refinement_lines(record: dict) -> list[str]:
    """A line per family refined, then whether gaps remain (and where frontier.json lists them)."""
    if not record:
        return []
    tol = f"{1000 * record['gap_error_m']:g} mm of error or {record['gap_joules_pct']:g} % of joules"
    lines = []
    for f, r in record["families"].items():
        copied = f" (+{r['copied']} copied from the families it holds)" if r["copied"] else ""
        state = "no gap left" if not r["gaps"] else f"{len(r['gaps'])} gap{'s' if len(r['gaps']) != 1 else ''} left"
        if r["gaps"]:
            why = {
                "budget": "the budget is spent",
                "bisected": "bisection found no point between",
                "copied": "opened by points copied in from other families after its refinement",
            }.get(r["stopped"], "")
            worst = max(r["gaps"], key=lambda g: g["error_gap_m"])
            lo = worst["lower_error"]
            state += (
                f" ({why}; the widest from {lo['error_mean']:.4f} m: "
                f"{1000 * worst['error_gap_m']:.2f} mm and {worst['joules_gap_pct']:.1f} %)"
            )
        lines.append(f"refinement of {f}: {r['rounds']} rounds, {r['added']} new points{copied}: {state}")
    if record["gaps_remain"]:
        lines.append(
            f"gaps remain: some neighbours of a front are further apart than {tol} (frontier.json: refinement); "
            "--refine-budget runs more points"
        )
    else:
        lines.append(f"no gaps remain: every front's neighbours are within {tol}")
    return lines


def _table(result) -> Table:
    fams = [f for f in frontier_families() if result.family(f)]
    table = Table(
        title=f"{result.scenario}: joules of the best single controller within each level of {result.metric} (mean "
        f"over {result.seeds} seeds); saved: by the electrical family's controller (named) against the best Σu² "
        "family's; as a mix: the same on the hulls (mixes of controllers across missions)",
        title_justify="left",
    )
    short = {"alpha": "α", "beta": "β", "alpha_beta": "α×β", "electrical": "electrical"}
    table.add_column("error (m)", justify="right", no_wrap=True)
    for f in fams:
        table.add_column(short[f] + " (J)", justify="right", no_wrap=True)
    table.add_column("best Σu²", justify="left", no_wrap=True)
    table.add_column("saved", justify="right", no_wrap=True)
    table.add_column("as a mix", justify="right", no_wrap=True)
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
        e = rows.get("electrical", {})
        saved = e.get("saving_vs_best_sumsq_pct", math.nan)
        cells.append("—" if math.isnan(saved) else f"{saved:.2f} %")
        mix = e.get("saving_vs_best_sumsq_hull_pct", math.nan)
        cells.append("—" if math.isnan(mix) else f"{mix:.2f} %")
        table.add_row(*cells)
    return table


def _controller_lines(result) -> list[str]:
    """Under the table: at each level, the electrical family's controller that the table reads and its
    seed spread, and the best Σu² family's."""
    by_level: dict[float, dict[str, dict]] = {}
    for r in result.summary:
        by_level.setdefault(r["error_level"], {})[r["family"]] = r
    lines = []
    for level, rows in by_level.items():
        best = rows.get(next(iter(rows.values()))["best_sumsq_family"])
        parts = [_row_controller(rows[f], f) for f in ("electrical",) if f in rows]
        parts += [_row_controller(best, best["family"])] if best else []
        if any(parts):
            lines.append(f"at {level:.4f} m: " + "; ".join(p for p in parts if p))
    return lines


def _row_controller(r: dict, family: str) -> str:
    if not r or math.isnan(r.get("controller_alpha", math.nan)):
        return ""
    return (
        f"{family} α {r['controller_alpha']:.3g}, β {r['controller_beta']:.3g}, γ {r['controller_gamma']:.3g} "
        f"({r['controller_error']:.4f} ± {r['controller_error_std']:.4f} m, "
        f"{r['energy_j']:,.0f} ± {r['controller_energy_j_std']:,.0f} J)"
    )
