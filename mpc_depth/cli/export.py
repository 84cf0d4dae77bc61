"""`mpc-depth export`: a controller variant as dependency-free C, and `--check` in the closed loop."""

from __future__ import annotations

import math
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.api.support import NewFolder
from mpc_depth.cli import EXIT_CHECK_FAILED, SetOption, app, err_console, out_console
from mpc_depth.cli.examples import epilog


class Precision(str, Enum):
    double = "double"
    float = "float"


class OnCap(str, Enum):
    fallback = "fallback"
    hold = "hold"


@app.command("export", epilog=epilog("export"))
def export(
    scenario: Annotated[Path, typer.Argument(metavar="SCENARIO", help="Scenario YAML file.")],
    variant: Annotated[str | None, typer.Option(help="The variant to export (the last non-baseline one).")] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder (default: runs/<name>-export-<timestamp>).")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing output folder.")] = False,
    precision: Annotated[
        Precision, typer.Option(help="The C's floating-point type: double, or float for an FPU without doubles.")
    ] = Precision.double,
    prefix: Annotated[
        str, typer.Option(help="Prefix of the C names and the files' name (a C identifier).")
    ] = "depth_mpc",
    on_cap: Annotated[
        OnCap | None,
        typer.Option(
            "--on-cap",
            help="What the C applies when the box QP reaches its iteration cap: fallback (the clipped closed form) or hold (u(k-1)); default: the variant's on_failure.",
            show_default=False,
        ),
    ] = None,
    max_iter: Annotated[
        int | None,
        typer.Option(
            "--max-iter",
            min=1,
            help="The box QP's iteration cap (default: twice the sampled bound, printed).",
            show_default=False,
        ),
    ] = None,
    check: Annotated[
        bool,
        typer.Option(
            "--check",
            help="Compile the C with the system compiler, run the scenario's closed loop with it in place of the Python controller and compare; exits 1 past the tolerance.",
        ),
    ] = False,
    bound_seeds: Annotated[
        int | None,
        typer.Option(
            "--bound-seeds", min=1, help="Noise streams the iteration bound samples (default 20).", show_default=False
        ),
    ] = None,
    set_: SetOption = None,
) -> None:
    """Write the controller as C99 with no dynamic memory: <prefix>.h/.c, an example main.c, a Makefile, a CMakeLists.txt and a README.md.

    The C is the closed form with clipping (solver closed) or the exact box QP (daqp or clarabel: the kernel's active-set method, warm-started, with an iteration cap), with the scenario's state source (true, model, measured or a Kalman filter), u_trim and the input box. OSQP, qpsolvers back-ends, solver options and the electrical cost are refused.

    The box QP's iterations are bounded by sampling the scenario's closed loop over noise streams (printed, and stated in the README); the default cap is twice that.

    --check compiles the folder, loads it through ctypes and runs the whole closed loop with the C in place of the Python controller, on the Python plant with the same noise: the largest |u_C − u_Python| (at most 1e-12 N in double; in float the energy and mean error within 1e-3 relative), the C step's time (median, p99) against the compiled kernel's per step on the same inputs, and the most iterations used.

    """
    result = api.export(
        scenario,
        variant=variant,
        overrides=set_ or [],
        out=out or NewFolder("export"),
        force=force,
        precision=precision.value,
        prefix=prefix,
        on_cap=on_cap.value if on_cap is not None else None,
        max_iter=max_iter,
        check=check,
        bound_seeds=bound_seeds,
    )
    spec = result.spec
    law = (
        f"box QP, m = {spec.plan_size}, cap {spec.max_iter} ({spec.on_cap} on the cap)"
        if spec.exact
        else "closed form, clipped"
    )
    out_console.print(
        f"{spec.scenario}: variant {spec.variant} ({spec.solver}: {law}; state {spec.state}, "
        f"{spec.n} design states, {spec.precision}), fingerprint {spec.fingerprint}",
        highlight=False,
    )
    if result.bound is not None:
        out_console.print(result.bound.text(), highlight=False)
    err_console.print(f"wrote {result.out_dir}/{', '.join(result.written)}", highlight=False)
    if result.check is not None:
        out_console.print(_check_table(result.check, spec.solver))
        if not result.check.passed:
            err_console.print(f"[red]check failed:[/] {result.check.problem}", highlight=False)
            raise typer.Exit(EXIT_CHECK_FAILED)
        if result.check.precision == "double":
            out_console.print(
                "check passed: the C is the Python controller over the whole closed loop", highlight=False
            )
        else:
            out_console.print(
                "check passed: the float C's energy and mean error are within "
                f"{result.check.tolerance:g} (relative) of the Python controller's",
                highlight=False,
            )


def _figure(value: float, spec: str) -> str:
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def _check_table(c, solver: str) -> Table:
    """The check's figures, one a row."""
    table = Table(title=f"--check: C ({c.precision}) against Python, {c.samples:,} samples", title_justify="left")
    table.add_column("", no_wrap=True)
    table.add_column("value", justify="right", no_wrap=True)
    tol = f"<= {c.tolerance:g} N" if c.precision == "double" else "reported"
    which = "the kernel's box QP; " if not math.isnan(c.backend_diff) else ""
    table.add_row(f"max |u_C − u_Python| ({which}{tol})", _figure(c.max_abs_diff, ".3g") + " N")
    if c.precision == "float":
        table.add_row(f"energy, relative change (< {c.tolerance:g})", _figure(c.energy_rel, ".3g"))
        table.add_row(f"mean error, relative change (< {c.tolerance:g})", _figure(c.mean_error_rel, ".3g"))
    if not math.isnan(c.backend_diff):
        table.add_row(
            f"max |u_C − u_{solver}| ({solver}'s own closed loop; reported)", _figure(c.backend_diff, ".3g") + " N"
        )
    table.add_row(
        "C step in the loop, median / p99", f"{_figure(c.step_median_us, '.3f')} / {_figure(c.step_p99_us, '.3f')} µs"
    )
    table.add_row("C step, replay of the loop", _figure(c.c_per_step_us, ".4f") + " µs")
    table.add_row("compiled kernel, the same inputs", _figure(c.kernel_per_step_us, ".4f") + " µs")
    table.add_row("C / kernel", _figure(c.ratio, ".2f"))
    table.add_row("most box-QP iterations, steps at the cap", f"{c.max_iterations}, {c.capped_steps}")
    return table
