"""`mpc-depth sweep`: a grid over scenario fields × seeds, in parallel, resumable."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Annotated, Optional

import typer

from mpc_depth.errors import IncompleteResultError, OutputBusyError, WorkerLostError
from mpc_depth.cli import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_INTERRUPTED, INTERRUPT_REPORTED, SetOption, app, default_out_dir, err_console, out_console, plural
from mpc_depth.cli.progress import make_progress
from mpc_depth.output.results import PARETO_PNG, SWEEP_CSV, SWEEP_FILES



@app.command()
def sweep(
    file: Annotated[Path, typer.Argument(metavar="SWEEP", help="A sweep file (configs/sweeps/*.yaml), or a scenario file together with --grid.")],
    grid: Annotated[Optional[list[str]], typer.Option("--grid", "-g", metavar="FIELD=VALUES",
        help="Sweep FIELD over VALUES: START:STOP:COUNT (linspace), log:START:STOP:COUNT (10^START … 10^STOP) or v1,v2,…; "
             "repeatable, e.g. --grid controller.beta=0:0.01:11. Makes FILE the base scenario.")] = None,
    seeds: Annotated[Optional[int], typer.Option(help="Number of noise seeds per cell (sweep file's, or 1).")] = None,
    root_seed: Annotated[Optional[int], typer.Option(help="Root of the seed sequence (sweep file's, or 0).")] = None,
    variant: Annotated[Optional[str], typer.Option(help="The variant whose metrics fill a row (the last non-baseline one).")] = None,
    set_: SetOption = None,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output folder (default: runs/<name>-<timestamp>).")] = None,
    workers: Annotated[int, typer.Option(help="Local worker processes (one per core by default).")] = os.cpu_count() or 1,
    scheduler: Annotated[Optional[str], typer.Option(help="Dask scheduler address, e.g. tcp://HOST:8786 (needs mpc-depth\\[dask]).")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Complete the sweep in --out: skip finished rows, run the rest.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Start again in an existing --out folder (its sweep files are replaced).")] = False,
    timing: Annotated[bool, typer.Option("--timing/--no-timing", help="Write wall-clock solve times into sweep.csv (they make rows differ run to run).")] = False,
    plot: Annotated[bool, typer.Option("--plot/--no-plot", help="Draw pareto.png (needs matplotlib).")] = True,
    fast: Annotated[bool, typer.Option("--fast/--no-fast", help="Run cells through the batch path (compiled with numba when installed): the closed form, and the exact box QP for daqp, osqp and clarabel. The rows equal the one-run path's to 1e-9; --no-fast runs every cell one at a time through its back-end.")] = True,
) -> None:
    """Run a grid over scenario fields × noise seeds and summarise the energy/error trade-off.

    One row per (cell, seed) in sweep.csv, appended and flushed as each run finishes: Ctrl-C or a kill leaves a valid file, and --resume completes it. At the end: sweep.csv sorted by (cell, seed), sweep_summary.csv (mean and std over seeds per cell), pareto.csv (cells not dominated in energy and error, the knee marked) and pareto.png. Rows do not depend on --workers.
    """
    from mpc_depth.errors import ScenarioError
    from mpc_depth.output.results import output_dir
    from mpc_depth.studies.sweep import load_sweep, make_sweep, parse_axis, run_sweep

    if grid:
        axes = {}
        for spec in grid:
            fieldname, sep, values = spec.partition("=")
            if not sep or not fieldname.strip():
                raise typer.BadParameter(f"expected FIELD=VALUES, e.g. controller.beta=0:0.01:11; found {spec!r}", param_hint="--grid")
            if fieldname.strip() in axes:
                raise typer.BadParameter(f"{fieldname.strip()} is given twice; give each field once, with all its values",
                                         param_hint="--grid")
            axes[fieldname.strip()] = parse_axis(values, f"--grid {fieldname.strip()}")
        import math

        cells = math.prod(len(v) for v in axes.values())
        with err_console.status(f"checking {plural(cells, 'grid cell')} …"):  # every cell is validated first
            sw = make_sweep(file, axes, seeds=1 if seeds is None else seeds, root_seed=root_seed or 0,
                            overrides=set_ or [], variant=variant, label="command line")
    else:
        if seeds is not None or root_seed is not None or variant is not None or set_:
            raise typer.BadParameter(f"{file} is a sweep file: its seeds, root_seed, variant and set are written in it; "
                                     "--seeds, --root-seed, --variant and --set go with --grid and a scenario file",
                                     param_hint="--seeds/--root-seed/--variant/--set")
        with err_console.status(f"checking {file} and its grid cells …"):
            sw = load_sweep(file)
    if not fast:
        from dataclasses import replace

        sw = replace(sw, fast=False)
    from mpc_depth.studies.check import check_sweep

    with err_console.status(f"setting up the back-ends of {plural(len(sw.cells), 'cell')} …"):
        check_sweep(sw)
    if workers < 1:
        raise typer.BadParameter(f"must be >= 1; found {workers}", param_hint="--workers")
    if resume and out is None:
        raise typer.BadParameter("--resume needs the --out folder of the sweep to complete", param_hint="--resume")
    if resume and force:
        raise typer.BadParameter("--resume keeps the rows already written and --force discards them: choose one", param_hint="--force")
    if resume:
        out_dir = Path(out)
        if not (out_dir / SWEEP_CSV).exists():
            raise ScenarioError(f"{out_dir}: no sweep.csv to resume")
        from mpc_depth.output.results import lock_output_dir

        lock_output_dir(out_dir)
    else:
        out_dir = output_dir(out, default_out_dir(sw.name), force, SWEEP_FILES)

    from mpc_depth.studies.sweep import useful_workers

    local = useful_workers(sw, sw.n_runs, workers)
    note = "" if local == workers else f" of {workers}: the batch path runs this many rows faster than more workers start"
    where = f"dask {scheduler}" if scheduler else plural(local, "worker") + note
    err_console.print(f"{sw.name}: {plural(len(sw.cells), 'cell')} × {plural(len(sw.seeds), 'seed')} = "
                      f"{plural(sw.n_runs, 'run')} ({where}) → {out_dir}", highlight=False)
    progress = make_progress(err_console, rate=True)
    state = {"task": None, "done": 0, "t0": time.perf_counter()}

    def on_start(todo: int, done: int) -> None:
        state["task"] = progress.add_task("sweep", total=todo + done, completed=done, rate="—", resumed=done)
        if done:
            err_console.print(f"resuming: {plural(done, 'row')} already in sweep.csv, {todo} to run", highlight=False)

    def on_progress(n: int) -> None:
        state["done"] += n
        rate = state["done"] / max(time.perf_counter() - state["t0"], 1e-9)
        progress.update(state["task"], advance=n, rate=f"{rate:.1f}")

    try:
        with progress:
            result = run_sweep(sw, out_dir, workers=workers, scheduler=scheduler, resume=resume, timing=timing,
                               on_progress=on_progress, on_start=on_start)
    except KeyboardInterrupt:
        err_console.print(f"interrupted after {plural(state['done'], 'new row')}; sweep.csv holds every finished row. "
                          f"Complete it with: {_resume_command(out_dir)}", highlight=False, soft_wrap=True)
        INTERRUPT_REPORTED.append(True)
        raise typer.Exit(EXIT_INTERRUPTED)
    except IncompleteResultError as exc:
        err_console.print(f"error: {exc}: {_resume_command(out_dir)}", highlight=False, soft_wrap=True, markup=False)
        raise typer.Exit(EXIT_CHECK_FAILED)
    except (WorkerLostError, OSError) as exc:
        if isinstance(exc, OutputBusyError):
            raise
        what = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        where = f" ({exc.filename})" if isinstance(exc, OSError) and exc.filename else ""
        err_console.print(f"error: {what}{where}; sweep.csv holds every finished row. Once the cause is fixed, "
                          f"complete it with: {_resume_command(out_dir)}", highlight=False, soft_wrap=True, markup=False)
        raise typer.Exit(EXIT_BAD_INPUT)
    elapsed = time.perf_counter() - state["t0"]
    if plot and result.front:
        _plot_pareto(sw, out_dir, result)
    statuses = ", ".join(f"{n} {s}" for s, n in sorted(result.statuses.items()))
    paths = ", ".join(f"{result.paths.get(p, 0)} {p}" for p in ("batch", "single"))
    out_console.print(f"{sw.name}: {plural(result.n_rows, 'row')} ({statuses}; path: {paths}); ran {result.ran} in "
                      f"{elapsed:.1f} s ({result.ran / max(elapsed, 1e-9):.1f} rows/s)", highlight=False)
    for reason, count in sorted(result.single_reasons.items(), key=lambda kv: -kv[1]):
        err_console.print(f"note: {plural(count, 'row')} took the one-run path: {reason}",
                          highlight=False)
    if result.knee is not None:
        k = result.knee
        values = ", ".join(f"{a}={k[a]:.4g}" if isinstance(k[a], float) else f"{a}={k[a]}" for a in sw.axes)
        out_console.print(f"Pareto front: {len(result.front)} of {plural(len(result.summary), 'cell')}; knee at {values}: "
                          f"{sw.pareto_x} {k[sw.pareto_x + '_mean']:.6g}, {sw.pareto_y} {k[sw.pareto_y + '_mean']:.4g} "
                          f"(mean over {plural(k['runs_ok'], 'seed')})", highlight=False)
    bad = {s: n for s, n in result.statuses.items() if s != "ok"}
    if bad:
        err_console.print(f"[yellow]warning:[/] {plural(sum(bad.values()), 'row is', 'rows are')} not ok ({', '.join(f'{n} {s}' for s, n in bad.items())}): "
                          "see the status and error columns of sweep.csv; they are left out of the summaries")
    written = [n for n in SWEEP_FILES if (out_dir / n).exists()]
    err_console.print(f"wrote {out_dir}/" + ", ".join(written), highlight=False)
    errors = result.statuses.get("error", 0)
    if not result.statuses.get("ok", 0) or errors:  # nothing to summarise, or runs that did not finish
        why = (f"{plural(errors, 'row')} ended in an error (see the error column)" if errors
               else "no row is ok, so the summaries hold nothing")
        err_console.print(f"error: {why}", highlight=False, markup=False, soft_wrap=True)
        raise typer.Exit(EXIT_CHECK_FAILED)


def _resume_command(out_dir: Path) -> str:
    """This command line again, with --resume and --out (and without --force)."""
    import shlex
    import sys

    args = ["mpc-depth"] + [a for a in sys.argv[1:] if a not in ("--force", "--resume")]
    if "--out" not in args and "-o" not in args:
        args += ["--out", str(out_dir)]
    return shlex.join(args + ["--resume"])


def _plot_pareto(sw, out_dir: Path, result) -> None:
    from mpc_depth.errors import PlotUnavailableError
    from mpc_depth.plots import plot_pareto

    try:
        plot_pareto(result.summary, result.front, result.knee, x=sw.pareto_x, y=sw.pareto_y,
                    axes=list(sw.axes), title=sw.name, path=Path(out_dir) / PARETO_PNG)
    except PlotUnavailableError as exc:
        err_console.print(f"[yellow]note:[/] no pareto.png: {exc}", highlight=False)
