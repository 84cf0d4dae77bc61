"""`mpc-depth solvers` and `mpc-depth compare-solvers`: the QP back-ends, and their agreement."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.api.support import NewFolder, backends, parse_solver_options
from mpc_depth.cli import EXIT_CHECK_FAILED, SetOption, app, err_console, out_console
from mpc_depth.cli.examples import epilog


@app.command(epilog=epilog("solvers"))
def solvers() -> None:
    """List the QP back-ends: which are installed, their versions, and how to install the rest."""
    table = Table(title="QP back-ends (controller.solver)", title_justify="left")
    table.add_column("name", no_wrap=True)
    table.add_column("installed", no_wrap=True)
    table.add_column("exact QP", no_wrap=True)
    table.add_column("notes")
    for row in backends():
        exact = "yes" if row.exact else "no (u clipped)"
        table.add_row(row.name, row.version or "no", exact, row.note)
    out_console.print(table)


@app.command("compare-solvers", epilog=epilog("compare-solvers"))
def compare_solvers(
    scenario: Annotated[Path, typer.Argument(metavar="SCENARIO", help="Scenario YAML file.")],
    solvers_: Annotated[
        str | None,
        typer.Option(
            "--solvers",
            help="Comma-separated back-ends to compare (default: closed,osqp,clarabel,daqp; for a variant with the electrical cost, the installed ones of clarabel, native, scs; native only there).",
        ),
    ] = None,
    reference: Annotated[
        str | None,
        typer.Option(
            help="Exact back-end that drives the loop (default: daqp if listed, else the first exact one; for the electrical cost, the first with cones)."
        ),
    ] = None,
    tol: Annotated[float, typer.Option(help="Largest first-move difference (N) an exact back-end may show.")] = 1e-6,
    conic_tol: Annotated[
        float, typer.Option(help="The same for a variant with the electrical cost (a power-cone program).")
    ] = 1e-5,
    option: Annotated[
        list[str] | None,
        typer.Option(
            "--option",
            "-O",
            metavar="NAME.KEY=VALUE",
            help="A solver option for one back-end, e.g. -O osqp.eps_abs=1e-3 (repeatable).",
        ),
    ] = None,
    variant: Annotated[
        list[str] | None, typer.Option(help="Only these variants of the scenario (default: all).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder (default: runs/<name>-solvers-<timestamp>).")
    ] = None,
    set_: SetOption = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
) -> None:
    """Run the same closed loop with several QP back-ends: disagreement, timing, own-loop metrics.

    Shadow mode: the reference back-end drives one closed loop; at every step each other back-end solves the same QP from the same state, and its first move is compared with the reference's, on steps with and without an active bound (the clipped closed form only on steps without). Then each back-end runs its own closed loop. A variant with the electrical cost is a power-cone program: the back-ends with cones are compared (to --conic-tol), and at every step each one's J must be no higher than that of the quadratic-cost solution evaluated under the electrical objective. Exits 1 when an exact back-end differs by more than the tolerance, fails the J check, or the closed form differs on a step with no active bound. Writes solvers.csv.
    """
    for value, hint in ((tol, "--tol"), (conic_tol, "--conic-tol")):
        if not (math.isfinite(value) and value >= 0):
            raise typer.BadParameter(f"must be a finite number >= 0; found {value}", param_hint=hint)
    names = list(dict.fromkeys(s.strip() for s in solvers_.split(",") if s.strip())) if solvers_ is not None else None
    with err_console.status("comparing back-ends …") as status:
        cmp = api.compare_solvers(
            scenario,
            names,
            reference=reference,
            tol=tol,
            conic_tol=conic_tol,
            options=parse_solver_options(option),
            variants=variant,
            overrides=set_ or [],
            out=out or NewFolder("solvers"),
            force=force,
            progress=status.update,
        )
    out_console.print(_table(cmp, tol, conic_tol))
    for v, skipped in cmp.skipped.items():
        for name, why in skipped.items():
            err_console.print(f"note: {v}: {name} skipped ({why})", highlight=False)
    err_console.print(f"wrote {cmp.out_dir}/solvers.csv", highlight=False)
    _report(cmp.rows, cmp.input_unit)


def _table(cmp, tol: float, conic_tol: float) -> Table:
    """solvers.csv's rows as the terminal shows them."""
    rows = cmp.rows
    electrical = any(r["cost"] == "electrical" for r in rows)
    unit = cmp.input_unit
    tols = f"tol {tol:g} {unit}" + (f" ({conic_tol:g} {unit} for the electrical cost)" if electrical else "")
    table = Table(
        title=f"{cmp.scenario}: max |Δu − Δu_ref| in {unit} on steps with no active bound (free) and "
        f"with one (bound); {tols}; * drives the loop",
        title_justify="left",
    )
    cols = (
        ["variant", "solver", f"free {unit}", f"bound {unit}", "fail"]
        + (["J check"] if electrical else [])
        + ["ok", "med µs", "p95 µs"]
    )
    for col in cols:
        table.add_column(col, justify="left" if col in ("variant", "solver") else "right", no_wrap=True)
    for r in rows:
        cells = [
            r["variant"],
            r["solver"] + ("*" if r["role"] == "reference" else ""),
            f"{r['max_diff_inactive']:.1e}",
            "—" if math.isnan(r["max_diff_active"]) else f"{r['max_diff_active']:.1e}",
            str(r["failed_steps"]),
        ]
        if electrical:
            cells.append(
                "—"
                if r["cost"] != "electrical"
                else (
                    "[green]pass[/]" if r["j_check_failed_steps"] == 0 else f"[red]{r['j_check_failed_steps']} steps[/]"
                )
            )
        cells += [
            "[green]yes[/]" if r["agrees"] else "[red]NO[/]",
            f"{r['solve_time_median_us']:.1f}",
            f"{r['solve_time_p95_us']:.1f}",
        ]
        table.add_row(*cells)
    return table


def _report(rows: list[dict], unit: str) -> None:
    """The diverged loops and the disagreements, on stderr; exit 1 if any back-end disagrees."""
    bad = [r for r in rows if not r["agrees"]]
    for r in rows:
        if not math.isnan(r["loop_diverged_at"]):
            err_console.print(
                f"error: {r['variant']}/{r['solver']}: its closed loop diverged at t = "
                f"{r['loop_diverged_at']:.3f} s, so there is nothing to compare past that; no agreement",
                highlight=False,
                markup=False,
                soft_wrap=True,
            )
    for r in bad:
        j = (
            f"; J above the quadratic-cost solution's on {r['j_check_failed_steps']} steps"
            if r["cost"] == "electrical" and r["j_check_failed_steps"]
            else ""
        )
        err_console.print(
            f"[red]disagreement:[/] {r['variant']}/{r['solver']}: {r['steps_over_tol']} steps over {r['tol']:g} {unit} "
            f"(or failed){j}; first steps k = {r['first_bad_steps']}",
            highlight=False,
        )
    if bad:
        raise typer.Exit(EXIT_CHECK_FAILED)
