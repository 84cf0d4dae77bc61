"""`mpc-depth sweep`: a grid over scenario fields × seeds, in parallel, resumable."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import TaskID

from mpc_depth import api
from mpc_depth.api.support import SWEEP_FILES, NewFolder
from mpc_depth.cli import (
    DEFAULT_WORKERS,
    EXIT_BAD_INPUT,
    EXIT_CHECK_FAILED,
    EXIT_INTERRUPTED,
    INTERRUPT_REPORTED,
    SchedulerOption,
    SetOption,
    WorkersOption,
    app,
    err_console,
    out_console,
    plural,
)
from mpc_depth.cli.examples import epilog
from mpc_depth.cli.progress import make_progress
from mpc_depth.errors import IncompleteResultError, OutputBusyError, WorkerLostError


@app.command(epilog=epilog("sweep"))
def sweep(
    file: Annotated[
        Path,
        typer.Argument(
            metavar="SWEEP", help="A sweep file (configs/sweeps/*.yaml), or a scenario file together with --grid."
        ),
    ],
    grid: Annotated[
        list[str] | None,
        typer.Option(
            "--grid",
            "-g",
            metavar="FIELD=VALUES",
            help="Sweep FIELD over VALUES: START:STOP:COUNT (linspace), log:START:STOP:COUNT (10^START … 10^STOP) or v1,v2,…; "
            "repeatable, e.g. --grid controller.beta=0:0.01:11. Makes FILE the base scenario.",
        ),
    ] = None,
    seeds: Annotated[int | None, typer.Option(help="Number of noise seeds per cell (sweep file's, or 1).")] = None,
    root_seed: Annotated[int | None, typer.Option(help="Root of the seed sequence (sweep file's, or 0).")] = None,
    variant: Annotated[
        str | None, typer.Option(help="The variant whose metrics fill a row (the last non-baseline one).")
    ] = None,
    set_: SetOption = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder (default: runs/<name>-<timestamp>).")
    ] = None,
    workers: WorkersOption = DEFAULT_WORKERS,
    scheduler: SchedulerOption = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Complete the sweep in --out: skip finished rows, run the rest.")
    ] = False,
    force: Annotated[
        bool, typer.Option("--force", help="Start again in an existing --out folder (its sweep files are replaced).")
    ] = False,
    timing: Annotated[
        bool,
        typer.Option(
            "--timing/--no-timing",
            help="Write wall-clock solve times into sweep.csv (they make rows differ run to run); refused while cells take the batch path, which times no step: add --no-fast.",
        ),
    ] = False,
    plot: Annotated[bool, typer.Option("--plot/--no-plot", help="Draw pareto.png (needs matplotlib).")] = True,
    fast: Annotated[
        bool,
        typer.Option(
            "--fast/--no-fast",
            help="Run cells through the batch path (the loop compiled by numba): the closed form, and the exact box QP for daqp, osqp and clarabel. The rows equal the one-run path's to 1e-9; --no-fast runs every cell one at a time through its back-end.",
        ),
    ] = True,
) -> None:
    """Run a grid over scenario fields × noise seeds and summarise the energy/error trade-off.

    One row per (cell, seed) in sweep.csv, appended and flushed as each run finishes: Ctrl-C or a kill leaves a valid file, and --resume completes it. At the end: sweep.csv sorted by (cell, seed), sweep_summary.csv (mean and std over seeds per cell), pareto.csv (cells not dominated in energy and error, the knee marked) and pareto.png. Rows do not depend on --workers.
    """
    axes = _grid_axes(grid)
    if not grid and (seeds is not None or root_seed is not None or variant is not None or set_):
        raise typer.BadParameter(
            f"{file} is a sweep file: its seeds, root_seed, variant and set are written in it; "
            "--seeds, --root-seed, --variant and --set go with --grid and a scenario file",
            param_hint="--seeds/--root-seed/--variant/--set",
        )
    if workers < 1:
        raise typer.BadParameter(f"must be >= 1; found {workers}", param_hint="--workers")
    if resume and out is None:
        raise typer.BadParameter("--resume needs the --out folder of the sweep to complete", param_hint="--resume")
    if resume and force:
        raise typer.BadParameter(
            "--resume keeps the rows already written and --force discards them: choose one", param_hint="--force"
        )
    view = _SweepView(scheduler, workers)
    try:
        try:
            output = api.sweep(
                file,
                grid=axes,
                seeds=seeds,
                root_seed=root_seed,
                overrides=set_ or [],
                variant=variant,
                out=out or NewFolder(),
                force=force,
                resume=resume,
                workers=workers,
                scheduler=scheduler,
                timing=timing,
                fast=fast,
                plot=plot,
                on_stage=view.stage,
                on_plan=view.plan,
                on_start=view.start,
                on_progress=view.advance,
                on_done=view.done_at,
                read_rows=False,
            )
        finally:
            view.close()
    except (KeyboardInterrupt, IncompleteResultError, WorkerLostError, OSError) as exc:
        _stopped(exc, view)
    _report(output, view.elapsed)


def _grid_axes(grid: list[str] | None) -> dict[str, str] | None:
    """--grid FIELD=VALUES texts as {FIELD: VALUES} (None without --grid); each field once."""
    if not grid:
        return None
    axes: dict[str, str] = {}
    for spec in grid:
        fieldname, sep, values = spec.partition("=")
        if not sep or not fieldname.strip():
            raise typer.BadParameter(
                f"expected FIELD=VALUES, e.g. controller.beta=0:0.01:11; found {spec!r}", param_hint="--grid"
            )
        if fieldname.strip() in axes:
            raise typer.BadParameter(
                f"{fieldname.strip()} is given twice; give each field once, with all its values", param_hint="--grid"
            )
        axes[fieldname.strip()] = values
    return axes


class _SweepView:
    """The sweep on the terminal: a spinner while the cells are checked, the plan, then the bar."""

    def __init__(self, scheduler: str | None, workers: int) -> None:
        self.scheduler, self.workers = scheduler, workers
        self.status = err_console.status("checking the sweep …")
        self.progress = make_progress(err_console, rate=True)
        self.status_on = self.progress_on = False
        self.task: TaskID | None = None
        self.done = 0
        self.out_dir: Path | None = None
        self.t0 = time.perf_counter()
        self.elapsed = 0.0

    def stage(self, text: str) -> None:
        self.status.update(text)
        if not self.status_on:
            self.status.start()
            self.status_on = True

    def close(self) -> None:
        """Stop the spinner or the bar, whichever is on (one live display at a time)."""
        if self.status_on:
            self.status.stop()
            self.status_on = False
        if self.progress_on:
            self.progress.stop()
            self.progress_on = False

    def plan(self, sw, out_dir: Path, local: int) -> None:
        self.close()
        self.out_dir = out_dir
        note = (
            ""
            if local == self.workers
            else f" of {self.workers}: the batch path runs this many rows faster than more workers start"
        )
        where = f"dask {self.scheduler}" if self.scheduler else plural(local, "worker") + note
        err_console.print(
            f"{sw.name}: {plural(len(sw.cells), 'cell')} × {plural(len(sw.seeds), 'seed')} = "
            f"{plural(sw.n_runs, 'run')} ({where}) → {out_dir}",
            highlight=False,
        )
        self.t0 = time.perf_counter()

    def start(self, todo: int, done: int) -> None:
        self.close()
        self.progress.start()
        self.progress_on = True
        self.task = self.progress.add_task("sweep", total=todo + done, completed=done, rate="—", resumed=done)
        if done:
            err_console.print(f"resuming: {plural(done, 'row')} already in sweep.csv, {todo} to run", highlight=False)

    def done_at(self, result) -> None:
        """The time the sweep's files were written (its rate leaves out the drawing of pareto.png)."""
        self.elapsed = time.perf_counter() - self.t0

    def advance(self, n: int) -> None:
        self.done += n
        rate = self.done / max(time.perf_counter() - self.t0, 1e-9)
        assert self.task is not None
        self.progress.update(self.task, advance=n, rate=f"{rate:.1f}")


def _stopped(exc: BaseException, view: _SweepView) -> None:
    """What a sweep that stopped early left, and how to complete it; the exit code."""
    if view.out_dir is None or isinstance(exc, OutputBusyError):
        raise exc
    if isinstance(exc, KeyboardInterrupt):
        err_console.print(
            f"interrupted after {plural(view.done, 'new row')}; sweep.csv holds every finished row. "
            f"Complete it with: {_resume_command(view.out_dir)}",
            highlight=False,
            soft_wrap=True,
        )
        INTERRUPT_REPORTED.append(True)
        raise typer.Exit(EXIT_INTERRUPTED)
    if isinstance(exc, IncompleteResultError):
        err_console.print(
            f"error: {exc}: {_resume_command(view.out_dir)}", highlight=False, soft_wrap=True, markup=False
        )
        raise typer.Exit(EXIT_CHECK_FAILED)
    what = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    where = f" ({exc.filename})" if isinstance(exc, OSError) and exc.filename else ""
    err_console.print(
        f"error: {what}{where}; sweep.csv holds every finished row. Once the cause is fixed, "
        f"complete it with: {_resume_command(view.out_dir)}",
        highlight=False,
        soft_wrap=True,
        markup=False,
    )
    raise typer.Exit(EXIT_BAD_INPUT)


def _report(output, elapsed: float) -> None:
    """The rows by status and path, the knee, the warnings, the files; exit 1 when rows ended in an error."""
    sw, result, out_dir = output.definition, output.run, output.out_dir
    statuses = ", ".join(f"{n} {s}" for s, n in sorted(result.statuses.items()))
    paths = ", ".join(f"{result.paths.get(p, 0)} {p}" for p in ("batch", "single"))
    out_console.print(
        f"{sw.name}: {plural(result.n_rows, 'row')} ({statuses}; path: {paths}); ran {result.ran} in "
        f"{elapsed:.1f} s ({result.ran / max(elapsed, 1e-9):.1f} rows/s)",
        highlight=False,
    )
    for reason, count in sorted(result.single_reasons.items(), key=lambda kv: -kv[1]):
        err_console.print(f"note: {plural(count, 'row')} took the one-run path: {reason}", highlight=False)
    for note in output.notes:
        err_console.print(f"[yellow]note:[/] {note}", highlight=False)
    if result.knee is not None:
        k = result.knee
        values = ", ".join(f"{a}={k[a]:.4g}" if isinstance(k[a], float) else f"{a}={k[a]}" for a in sw.axes)
        out_console.print(
            f"Pareto front: {len(result.front)} of {plural(len(result.summary), 'cell')}; knee at {values}: "
            f"{sw.pareto_x} {k[sw.pareto_x + '_mean']:.6g}, {sw.pareto_y} {k[sw.pareto_y + '_mean']:.4g} "
            f"(mean over {plural(k['runs_ok'], 'seed')})",
            highlight=False,
        )
    bad = {s: n for s, n in result.statuses.items() if s != "ok"}
    if bad:
        err_console.print(
            f"[yellow]warning:[/] {plural(sum(bad.values()), 'row is', 'rows are')} not ok ({', '.join(f'{n} {s}' for s, n in bad.items())}): "
            "see the status and error columns of sweep.csv; they are left out of the summaries"
        )
    written = [n for n in SWEEP_FILES if (out_dir / n).exists()]
    err_console.print(f"wrote {out_dir}/" + ", ".join(written), highlight=False)
    errors = result.statuses.get("error", 0)
    if not result.statuses.get("ok", 0) or errors:  # nothing to summarise, or runs that did not finish
        why = (
            f"{plural(errors, 'row')} ended in an error (see the error column)"
            if errors
            else "no row is ok, so the summaries hold nothing"
        )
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
