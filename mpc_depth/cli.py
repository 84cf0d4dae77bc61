"""The `mpc-depth` command line: thin commands over the library.

Exit codes: 0 success; 1 a check failed (e.g. solvers disagree past --tol); 2 bad input (a scenario
or option that is missing, malformed or invalid, an output folder that exists); 3 a solver failed
with `on_failure: raise`; 130 interrupted (Ctrl-C). Messages go to stderr, tables to stdout.
"""

from __future__ import annotations

import math
import sys
from datetime import datetime
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.table import Table

from .errors import MpcDepthError, OutputExistsError, ScenarioError, SolverFailedError, SolverNotInstalledError, SolverOptionError

app = typer.Typer(
    name="mpc-depth",
    help="Energy-aware model predictive control of an AUV's depth (Yao et al., Sensors 2019): "
    "run YAML scenarios, compare conventional and energy-aware MPC, compare QP back-ends.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
out_console = Console()
err_console = Console(stderr=True)

EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_SOLVER_FAILED = 3
EXIT_INTERRUPTED = 130

SetOption = Annotated[
    Optional[list[str]],
    typer.Option("--set", "-s", metavar="FIELD=VALUE",
                 help="Override a scenario field, e.g. --set controller.beta=0.002 --set noise.std=0 "
                 "(repeatable; VALUE is read as YAML)."),
]


def _load(path: Path, overrides: list[str] | None):
    from .scenario import load_scenario

    return load_scenario(path, overrides or [])


def _fmt(value, digits: int = 5) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


METRIC_ROWS = [  # (column, label, format) in the order of the paper's tables
    ("alpha", "α", "{:.4g}"), ("beta", "β", "{:.4g}"), ("solver", "solver", "{}"),
    ("energy", "energy Σu² (N²)", "{:,.0f}"), ("reduction_pct", "reduction vs baseline (%)", "{:.2f}"),
    ("settling_time", "settling time (s)", "{:.2f}"),
    ("mean_abs_error", "mean |error| (m)", "{:.5f}"), ("mean_abs_error_steady", "mean |error|, steady windows (m)", "{:.5f}"),
    ("max_abs_error", "max |error| (m)", "{:.5f}"),
    ("mean_abs_error_true", "mean |error|, true depth (m)", "{:.5f}"), ("max_abs_error_true", "max |error|, true depth (m)", "{:.5f}"),
    ("saturated_fraction", "samples at ±u_max (%)", "{:.1%}"), ("solver_failures", "solver failures", "{}"),
    ("solve_time_median_us", "solve time, median (µs)", "{:.1f}"),
]


def _fmt(value, spec: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if spec == "{:.1%}":
        return f"{100 * value:.1f}"
    return spec.format(value)


def metrics_table(rows: list[dict], title: str) -> Table:
    """Metrics down, variants across: the layout of the paper's Tables 3-5."""
    table = Table(title=title, title_justify="left")
    table.add_column("metric")
    for row in rows:
        table.add_column(str(row["controller"]), justify="right")
    for key, label, spec in METRIC_ROWS:
        table.add_row(label, *[_fmt(row[key], spec) for row in rows])
    return table


def default_out_dir(name: str) -> Path:
    return Path("runs") / f"{name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


@app.command()
def run(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file, e.g. configs/paper/step.yaml.")],
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output folder [default: runs/<name>-<timestamp>].")] = None,
    set_: SetOption = None,
    seed: Annotated[Optional[int], typer.Option(help="Noise seed (overrides the scenario's `seed`).")] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
    timing: Annotated[bool, typer.Option("--timing/--no-timing", help="Also write wall-clock solve times to the CSV files (they differ run to run, so they are left blank by default and the files are byte-identical across runs).")] = False,
) -> None:
    """Run every controller variant of SCENARIO side by side on the nonlinear plant.

    Prints a table of the variants and writes metrics.csv (one row per variant), trajectory.csv
    (t, r and z, y, u for each variant) and run.json (the resolved scenario, versions, seed).
    """
    from .experiment import run_scenario
    from .results import prepare_output_dir, provenance, write_json, write_rows_csv, write_trajectory_csv

    sc = _load(scenario, set_)
    out_dir = prepare_output_dir(out or default_out_dir(sc.name), force)
    with err_console.status(f"running {sc.name} …") as status:
        result = run_scenario(sc, seed=seed, progress=lambda name: status.update(f"{sc.name}: {name} done"))
    write_rows_csv(out_dir / "metrics.csv", result.rows, timing=timing)
    write_trajectory_csv(out_dir / "trajectory.csv", result.trajectories, timing=timing)
    write_json(out_dir / "run.json", {
        "scenario": sc.to_dict(), "source": str(scenario), "overrides": list(set_ or []), "seed": result.seed,
        "metrics": result.rows, **provenance(),
    })
    out_console.print(metrics_table(result.rows, f"{sc.name} (seed {result.seed}, baseline {sc.baseline_name})"))
    failures = sum(r["solver_failures"] for r in result.rows)
    if failures:
        err_console.print(f"[yellow]warning:[/] {failures} failed solves were handled by the failure policy "
                          "(see solver_failures and the status columns of trajectory.csv)")
    err_console.print(f"wrote {out_dir}/metrics.csv, trajectory.csv, run.json", highlight=False)


def _parse_solver_options(specs: list[str] | None) -> dict[str, dict]:
    """`NAME.KEY=VALUE` (VALUE read as YAML) -> {NAME: {KEY: VALUE}}."""
    from .scenario import parse_value

    out: dict[str, dict] = {}
    for spec in specs or []:
        key, sep, value = spec.partition("=")
        name, dot, option = key.rpartition(".")
        if not sep or not dot or not name or not option:
            raise typer.BadParameter(f"expected NAME.KEY=VALUE, e.g. osqp.eps_abs=1e-3; found {spec!r}", param_hint="--option")
        out.setdefault(name, {})[option] = parse_value(value, f"--option {spec!r}")
    return out


@app.command("compare-solvers")
def compare_solvers(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file.")],
    solvers_: Annotated[str, typer.Option("--solvers", help="Comma-separated back-ends to compare.")] = "closed,osqp,clarabel,daqp",
    reference: Annotated[Optional[str], typer.Option(help="Exact back-end that drives the loop [default: daqp if listed, else the first exact one].")] = None,
    tol: Annotated[float, typer.Option(help="Largest first-move difference (N) an exact back-end may show.")] = 1e-6,
    option: Annotated[Optional[list[str]], typer.Option("--option", "-O", metavar="NAME.KEY=VALUE", help="A solver option for one back-end, e.g. -O osqp.eps_abs=1e-3 (repeatable).")] = None,
    variant: Annotated[Optional[list[str]], typer.Option(help="Only these variants of the scenario [default: all].")] = None,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output folder [default: runs/<name>-solvers-<timestamp>].")] = None,
    set_: SetOption = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
) -> None:
    """Run the same closed loop with several QP back-ends: disagreement, timing, own-loop metrics.

    Shadow mode: the reference back-end drives one closed loop; at every step each other back-end
    solves the same QP from the same state, and its first move is compared with the reference's, on
    steps with and without an active bound (the clipped closed form only on steps without). Then each
    back-end runs its own closed loop. Exits 1 when an exact back-end differs by more than --tol, or
    the closed form does on a step with no active bound. Writes solvers.csv.
    """
    from .compare import compare_variant, is_exact, summary_rows
    from .results import prepare_output_dir, write_rows_csv
    from .solvers import REGISTRY

    names = [s.strip() for s in solvers_.split(",") if s.strip()]
    for name in names:
        if not (name in REGISTRY or (name.startswith("qpsolvers:") and len(name) > len("qpsolvers:"))):
            raise typer.BadParameter(f"unknown back-end {name!r}; known: {', '.join(REGISTRY)}, qpsolvers:NAME", param_hint="--solvers")
    if reference is None:
        exact = [n for n in names if is_exact(n)]
        reference = "daqp" if "daqp" in names else (exact[0] if exact else None)
    if reference is None or not (reference in REGISTRY or reference.startswith("qpsolvers:")) or not is_exact(reference):
        raise typer.BadParameter(f"the reference must be an exact back-end (osqp, clarabel, daqp, qpsolvers:NAME); found {reference!r}", param_hint="--reference")
    if reference not in names:
        names.insert(0, reference)
    options = _parse_solver_options(option)
    sc = _load(scenario, set_)
    if sc.controller.solver_options and sc.controller.solver in names:
        options.setdefault(sc.controller.solver, {}).update(sc.controller.solver_options)
    variants = dict(sc.variants())
    chosen = variant or list(variants)
    for v in chosen:
        if v not in variants:
            raise typer.BadParameter(f"no variant {v!r} in {scenario}; variants: {', '.join(variants)}", param_hint="--variant")
    out_dir = prepare_output_dir(out or Path("runs") / f"{sc.name}-solvers-{datetime.now().strftime('%Y%m%d-%H%M%S')}", force)
    rows = []
    with err_console.status("comparing back-ends …") as status:
        for v in chosen:
            cmp = compare_variant(sc, v, variants[v], names, reference, options, progress=status.update)
            rows += summary_rows(cmp, tol)
    write_rows_csv(out_dir / "solvers.csv", rows, timing=True)

    table = Table(title=f"{sc.name}: max |Δu − Δu_{reference}| in N on steps with no active bound (free) and "
                  f"with one (bound); tol {tol:g} N; * drives the loop", title_justify="left")
    for col in ("variant", "solver", "free N", "bound N", "fail", "ok", "med µs", "p95 µs"):
        table.add_column(col, justify="left" if col in ("variant", "solver") else "right", no_wrap=True)
    for r in rows:
        table.add_row(r["variant"], r["solver"] + ("*" if r["role"] == "reference" else ""),
                      f"{r['max_diff_inactive']:.1e}", "—" if math.isnan(r["max_diff_active"]) else f"{r['max_diff_active']:.1e}",
                      str(r["failed_steps"]), "[green]yes[/]" if r["agrees"] else "[red]NO[/]",
                      f"{r['solve_time_median_us']:.1f}", f"{r['solve_time_p95_us']:.1f}")
    out_console.print(table)
    err_console.print(f"wrote {out_dir}/solvers.csv", highlight=False)
    bad = [r for r in rows if not r["agrees"]]
    for r in bad:
        err_console.print(f"[red]disagreement:[/] {r['variant']}/{r['solver']}: {r['steps_over_tol']} steps over {tol:g} N "
                          f"(or failed); first steps k = {r['first_bad_steps']}", highlight=False)
    if bad:
        raise typer.Exit(EXIT_CHECK_FAILED)


@app.command()
def validate(
    file: Annotated[Path, typer.Argument(help="Scenario YAML file to check.")],
    set_: SetOption = None,
) -> None:
    """Check a scenario file and name every problem (exit 2 if there is one)."""
    sc = _load(file, set_)
    names = ", ".join(name for name, _ in sc.variants())
    out_console.print(f"{file}: ok — scenario {sc.name!r}, {sc.n_samples} samples, variants: {names}", highlight=False)


@app.command()
def solvers() -> None:
    """List the QP back-ends: which are installed, their versions, and how to install the rest."""
    from .solvers import REGISTRY, is_installed, package_version

    table = Table(title="QP back-ends (controller.solver)", title_justify="left")
    table.add_column("name", no_wrap=True)
    table.add_column("installed", no_wrap=True)
    table.add_column("exact QP", no_wrap=True)
    table.add_column("notes")
    for name, info in REGISTRY.items():
        version = package_version(info.package)
        note = info.summary if is_installed(name) else f"{info.summary}; install: {info.install_hint}"
        table.add_row(name, version or "no", "yes" if info.exact else "no (u clipped)", note)
    version = package_version("qpsolvers")
    if version:
        import qpsolvers

        note = f"any solver qpsolvers knows; installed: {', '.join(sorted(qpsolvers.available_solvers))}; more: pip install 'qpsolvers[NAME]'"
    else:
        note = "any solver qpsolvers knows; install: pip install qpsolvers"
    table.add_row("qpsolvers:NAME", version or "no", "yes", note)
    out_console.print(table)


def main(argv: list[str] | None = None) -> None:
    """Entry point: map the library's errors onto exit codes, never a traceback for bad input."""
    try:
        code = app(args=argv, standalone_mode=False)  # click returns typer.Exit's code here
        sys.exit(code or 0)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except (ScenarioError, SolverNotInstalledError, SolverOptionError, OutputExistsError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(EXIT_BAD_INPUT)
    except SolverFailedError as exc:
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(EXIT_SOLVER_FAILED)
    except KeyboardInterrupt:
        sys.stderr.write("interrupted; files already written are complete\n")
        sys.exit(EXIT_INTERRUPTED)
    except MpcDepthError as exc:
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(1)
    except typer.Abort:
        sys.stderr.write("aborted\n")
        sys.exit(EXIT_INTERRUPTED)
    except Exception as exc:
        # click's usage errors (typer re-exports or vendors click, so match the interface, not the class)
        if hasattr(exc, "show") and isinstance(getattr(exc, "exit_code", None), int):
            exc.show()
            sys.exit(exc.exit_code)
        raise

if __name__ == "__main__":
    main()
