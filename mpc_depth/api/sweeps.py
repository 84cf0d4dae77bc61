"""The Python API's sweeps: `sweep` (a grid over scenario fields × noise seeds), `tune` (the
least-energy β within an error budget) and `frontier` (the energy–error fronts of the knobs), each
returning what its command writes, as data. Part of
the API of `mpc_depth.api` (and `mpc_depth`)."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mpc_depth.api.inputs import (
    DEFAULT_WORKERS,
    OutLike,
    as_scenario,
    as_scenario_file,
    entry_point,
    flag,
    grid_mapping,
    made_out,
    number_list,
    out_folder,
    override_list,
    typed,
)
from mpc_depth.errors import ArgumentError, OutputError
from mpc_depth.output.results import PARETO_PNG, SWEEP_CSV, SWEEP_FILES

if TYPE_CHECKING:  # the return types, for the reader and the API reference's links
    from mpc_depth.studies.frontier import FrontierResult
    from mpc_depth.studies.tune import TuneResult

__all__ = ["sweep", "tune", "frontier", "SweepOutput"]


# ---------------------------------------------------------------------------------------------------
# sweep


@dataclass
class SweepOutput:
    """What `sweep` returns: the files of `mpc-depth sweep` as data.

    Attributes
    ----------
    definition : Sweep
        The checked sweep (its ``axes``, ``cells``, ``seeds``, ``variant``, ``baseline``).
    rows : list of dict
        sweep.csv: one row per (cell, seed), sorted by (cell, seed), numbers as numbers.
    summary : list of dict
        sweep_summary.csv: one row per cell, ``<metric>_mean`` and ``<metric>_std`` over the ok seeds.
    front : list of dict
        pareto.csv: the cells no other cell beats in both mean energy and mean error, with ``knee``.
    knee : dict or None
        The front's knee (a row of `front`).
    out_dir : pathlib.Path or None
        The folder written, when `out` was given.
    run : SweepResult or None
        How the rows came about: ``statuses`` (rows per status), ``paths`` (rows per path: batch,
        single), ``ran`` (rows run now, not resumed), ``n_rows``, ``single_reasons``.
    notes : list of str
        What was left undone and why (no pareto.png without matplotlib).
    """

    definition: Any
    summary: list[dict]
    front: list[dict]
    knee: dict | None
    out_dir: Path | None = None
    run: Any = None
    notes: list[str] = field(default_factory=list)
    read_rows: list[dict] | None = field(default=None, repr=False)  # the rows, once read

    @property
    def rows(self) -> list[dict]:
        """sweep.csv's rows, numbers as numbers: read from `out_dir`/sweep.csv when first asked for
        (a sweep of thousands of rows returns without reading them back)."""
        if self.read_rows is None:
            self.read_rows = [typed(r) for r in self.run.rows]
        return self.read_rows


@entry_point  # flags and folders checked; the output folder's lock ends with the call
def sweep(
    file,
    *,
    grid: Mapping[str, Any] | None = None,
    seeds: int | list[int] | None = None,
    root_seed: int | None = None,
    overrides: Iterable[str] = (),
    variant: str | None = None,
    out: OutLike | None = None,
    force: bool = False,
    resume: bool = False,
    workers: int = DEFAULT_WORKERS,
    scheduler=None,
    timing: bool = False,
    fast: bool = True,
    plot: bool = False,
    on_stage=None,
    on_plan=None,
    on_start=None,
    on_progress=None,
    on_done=None,
    read_rows: bool = True,
) -> SweepOutput:
    """Run a grid over scenario fields × noise seeds, as `mpc-depth sweep` does.

    Parameters
    ----------
    file, grid : optional
        A sweep file (configs/sweeps/*.yaml), or with `grid` (``{field: values}``, values as a list
        or as ``--grid`` text: ``"0:0.01:11"``, ``"log:-5:-2:4"``, ``"0,1e-4"``) a base scenario.
    seeds, root_seed, overrides, variant : optional
        With `grid`: the number of noise seeds per cell (default 1) or a list of seed indices; the
        root of the seed sequence (default 0); ``FIELD=VALUE`` texts applied to the base scenario;
        the variant whose metrics fill a row (default: the last non-baseline one).
    out : str, pathlib.Path or callable, optional
        Write sweep.csv, sweep.json, sweep_summary.csv and pareto.csv there (a function of the
        sweep's name: a new folder where it says); without it, a temporary folder is used.
    force, resume : bool
        As ``--force`` (start again in a used `out`) and ``--resume`` (complete the sweep in `out`).
    workers, scheduler : optional
        Local worker processes (default: one per core, as the command line; 1: in this process); a
        Dask scheduler address or Client.
    timing, fast, plot : bool
        Keep wall-clock solve times in sweep.csv (refused while cells take the batch path, which
        times no step: with ``fast=False`` every cell is timed); run closed-form cells through the
        batch path;
        draw pareto.png into `out` (without matplotlib: a note in ``notes``).
    on_stage, on_plan, on_start, on_progress : callable, optional
        Called with a line of text as each check starts; with (definition, folder, local workers)
        before the runs; with (rows to run, rows resumed); with the number of rows just finished.
    on_done : callable, optional
        Called with the `SweepResult` once the files are written, before pareto.png is drawn.
    read_rows : bool
        Read sweep.csv's rows back before returning (default); False leaves them to be read from
        `out` when ``rows`` is first asked for (a front end that does not print them).

    Returns
    -------
    SweepOutput

    Examples
    --------
    >>> import mpc_depth
    >>> result = mpc_depth.sweep(mpc_depth.paper_scenario("sine"), grid={"controller.beta": [0.0, 1e-4, 1e-3]})
    >>> [row["controller.beta"] for row in result.rows]
    [0.0, 0.0001, 0.001]
    >>> [round(row["reduction_pct"], 1) for row in result.rows]
    [0.0, 22.0, 44.4]
    >>> result.rows[1]["set"]
    '--set controller.beta=0.0001'
    """
    from mpc_depth.studies.sweep import run_sweep, useful_workers

    with tempfile.TemporaryDirectory(prefix="mpc-depth-sweep-") as tmp:
        definition = sweep_definition(file, grid, seeds, root_seed, overrides, variant, Path(tmp), on_stage)
        definition = definition if fast else replace(definition, fast=False)
        if timing:
            untimed_cells(definition)
        checked_sweep(definition, on_stage)
        folder = sweep_folder(definition.name, out, force, resume, workers, Path(tmp))
        if on_plan is not None:
            on_plan(definition, folder, useful_workers(definition, definition.n_runs, workers))
        res = run_sweep(
            definition,
            folder,
            workers=workers,
            scheduler=scheduler,
            resume=resume,
            timing=timing,
            on_progress=on_progress,
            on_start=on_start,
        )
        if on_done is not None:
            on_done(res)
        notes = draw_pareto(definition, folder, res) if plot and out is not None and res.front else []
        # without `out` the folder is temporary: its rows are read before it goes
        rows = [typed(r) for r in res.rows] if read_rows or out is None else None
        return SweepOutput(
            definition, res.summary, res.front, res.knee, None if out is None else folder, res, notes, rows
        )


def untimed_cells(definition) -> None:
    """Refuse `timing` for a sweep with cells on the batch path, which times no step (their
    solve_time columns would stay blank); the cells the one-run path takes are timed."""
    from mpc_depth.studies.sweep.tasks import batch_reason

    if not definition.fast:
        return
    batched = sum(batch_reason(definition, cell) is None for cell in range(len(definition.cells)))
    if batched:
        raise ArgumentError(
            f"timing (--timing): {batched} of {len(definition.cells)} cells take the batch path (fast, the "
            "default), which runs many runs in one compiled loop and times no step, so their solve_time "
            "columns would stay blank; with fast=False (--no-fast) every cell runs through its back-end and "
            "its steps are timed"
        )


def checked_sweep(definition, on_stage=None) -> None:
    """The one full check of a sweep (studies/check.py), as every command runs it before any work."""
    from mpc_depth.studies.check import check_sweep

    if on_stage is not None:
        on_stage(
            f"setting up the back-ends of {len(definition.cells)} cell{'' if len(definition.cells) == 1 else 's'} …"
        )
    check_sweep(definition)


def sweep_definition(file, grid, seeds, root_seed, overrides, variant, tmp: Path, on_stage=None):
    """`sweep`'s Sweep: from a sweep file, or from a base scenario and a grid (every cell validated)."""
    from mpc_depth.studies.sweep import load_sweep, make_sweep, parse_axis

    if grid is None:
        if seeds is not None or root_seed is not None or variant is not None or override_list(overrides):
            raise ArgumentError(
                f"{file}: a sweep file holds its seeds, root_seed, variant and set; give `grid` to "
                "sweep a scenario file with these"
            )
        if on_stage is not None:
            on_stage(f"checking {file} and its grid cells …")
        return load_sweep(file)
    axes = {k: parse_axis(v, f"grid {k}") for k, v in grid_mapping(grid).items()}
    if on_stage is not None:
        cells = math.prod(len(v) for v in axes.values())
        on_stage(f"checking {cells} grid cell{'' if cells == 1 else 's'} …")
    return make_sweep(
        as_scenario_file(file, tmp),
        axes,
        seeds=1 if seeds is None else seeds,
        root_seed=root_seed or 0,
        overrides=override_list(overrides),
        variant=variant,
        label="grid",
    )


def sweep_folder(name: str, out: OutLike | None, force: bool, resume: bool, workers: int, tmp: Path) -> Path:
    """The folder a sweep writes into: `out` prepared (or, to resume, the sweep folder there, locked);
    without `out`, a folder in `tmp`. Raises ArgumentError for arguments that do not go together."""
    from mpc_depth.output.results import lock_output_dir

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ArgumentError(f"workers: expected a whole number >= 1; found {workers!r}")
    if resume and (out is None or callable(out)):
        raise ArgumentError("resume: needs the `out` folder of the sweep to complete")
    if resume and force:
        raise ArgumentError("resume keeps the rows already written and force discards them: choose one")
    if out is None:
        folder = tmp / "sweep"
        folder.mkdir()
        return folder
    if not resume:
        return made_out(out, force, SWEEP_FILES, name)
    assert not callable(out)
    folder = out_folder(out)
    if not (folder / SWEEP_CSV).exists():
        raise OutputError(f"{folder}: no sweep.csv to resume")
    lock_output_dir(folder)
    return folder


def draw_pareto(definition, folder: Path, res) -> list[str]:
    """pareto.png of a finished sweep; without matplotlib, the note that says why there is none."""
    from mpc_depth.errors import PlotUnavailableError
    from mpc_depth.plots import plot_pareto

    try:
        plot_pareto(
            res.summary,
            res.front,
            res.knee,
            x=definition.pareto_x,
            y=definition.pareto_y,
            axes=list(definition.axes),
            title=definition.name,
            path=folder / PARETO_PNG,
        )
    except PlotUnavailableError as exc:
        return [f"no pareto.png: {exc}"]
    return []


# ---------------------------------------------------------------------------------------------------
# tune


@entry_point  # flags and folders checked; the output folder's lock ends with the call
def tune(
    scenario,
    max_error: float,
    *,
    seeds: int = 3,
    metric: str = "mean_abs_error",
    energy_metric: str = "energy",
    tune_alpha: bool = False,
    betas: Iterable[float] | None = None,
    alphas: Iterable[float] | None = None,
    bisections: int = 6,
    overrides: Iterable[str] = (),
    variant: str | None = None,
    root_seed: int = 0,
    workers: int = DEFAULT_WORKERS,
    out: OutLike | None = None,
    force: bool = False,
    progress=None,
) -> TuneResult:
    """The β (and with `tune_alpha` α) of least energy whose mean error stays within a budget,
    as `mpc-depth tune` finds it (the scenario checked first, as every command checks it).

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
        The scenario to tune.
    max_error : float
        The budget E in metres: the mean over seeds of `metric` must stay ≤ E.
    seeds, root_seed : int
        Noise seeds per evaluated point (the same for every point); the root of their sequence.
    metric, energy_metric : str
        The error column held to the budget (mean_abs_error, mean_abs_error_true, max_abs_error, …);
        the energy column minimised (energy, energy_j or thruster_energy_j).
    tune_alpha, betas, alphas, bisections : optional
        Also search α (β is bisected for each α of `alphas`); the coarse grids (default: 0 and
        1e-6 … 1e-2, three per decade; α 0.01 … 0.5); bisection steps on β at the budget's boundary.
    overrides, variant, workers : optional
        ``FIELD=VALUE`` texts applied to the scenario; the variant to tune (default: the last
        non-baseline one); local worker processes per sweep (default: one per core).
    out, force, progress : optional
        Write tune.csv, tune.json and the sweeps' folders there (a function of the scenario's name:
        a new folder); write into a used one; called with a line of text as each stage starts.

    Returns
    -------
    TuneResult
        ``choice`` (a TunePoint with ``alpha, beta, error_mean, energy_mean``; None when no point
        meets the budget), ``reference`` (β = 0), ``saved_pct``, ``overrides`` (the --set texts
        that select the choice), ``points`` (tune.csv's rows), ``out_dir`` (the folder written).

    Examples
    --------
    >>> import mpc_depth
    >>> result = mpc_depth.tune(mpc_depth.paper_scenario("sine"), 0.05, seeds=1, bisections=2)
    >>> result.choice.error_mean <= 0.05 and result.saved_pct > 10
    True
    >>> result.overrides[0].startswith("compare.energy.beta=")
    True
    """
    from mpc_depth.studies.tune import tune as find
    from mpc_depth.studies.tune import write_tune

    sc = as_scenario(scenario, overrides, check=True)
    with tempfile.TemporaryDirectory(prefix="mpc-depth-tune-") as tmp:
        folder = made_out(out, force, (), sc.name) if out is not None else Path(tmp) / "tune"
        folder.mkdir(parents=True, exist_ok=True)
        result = find(
            as_scenario_file(scenario, Path(tmp)),
            max_error,
            folder,
            seeds=seeds,
            root_seed=root_seed,
            metric=metric,
            energy_metric=energy_metric,
            tune_alpha=tune_alpha,
            betas=betas,
            alphas=alphas,
            bisections=bisections,
            overrides=override_list(overrides),
            variant=variant,
            workers=workers,
            progress=progress,
        )
        if out is not None:
            write_tune(folder, result)
    result.out_dir = None if out is None else folder
    return result


# ---------------------------------------------------------------------------------------------------
# frontier


@entry_point  # flags and folders checked; the output folder's lock ends with the call
def frontier(
    scenario,
    *,
    seeds: int = 3,
    points: int = 8,
    error_metric: str = "mean_abs_error",
    families: Iterable[str] = ("alpha", "beta", "alpha_beta", "electrical"),
    alphas: Iterable[float] | None = None,
    betas: Iterable[float] | None = None,
    gammas: Iterable[float] | None = None,
    levels: Iterable[float] | None = None,
    qp_solver: str | None = None,
    conic_solver: str | None = None,
    overrides: Iterable[str] = (),
    variant: str | None = None,
    root_seed: int = 0,
    workers: int = DEFAULT_WORKERS,
    scheduler=None,
    out: OutLike | None = None,
    force: bool = False,
    resume: bool = False,
    plot: bool = False,
    progress=None,
    on_progress=None,
    gap_error: float | None = None,
    gap_joules_pct: float | None = None,
    refine_budget: int | None = None,
    electrical_with_beta: bool | None = None,
) -> FrontierResult:
    """The energy–error fronts of the knobs α, β, α × β and the electrical cost, as
    `mpc-depth frontier` traces them (the scenario checked first, as every command checks it).

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
        The scenario.
    seeds, points : int
        Noise seeds per point (common to every point and family); values per swept knob (K α, K β
        with 0, K γ with 0; alpha_beta is K × K, electrical K α × K β × the K−1 γ > 0 (at β = 0
        only with ``electrical_with_beta=False``) and α × β at γ = 0, where it is the quadratic cost).
    error_metric, families, alphas, betas, gammas, levels : optional
        The error on the fronts' axis (mean_abs_error, …); the families (alpha, beta, alpha_beta,
        electrical); the grids (default: α 0.01 … 0.5, β 0 and 1e-6 … 3e-3, γ 0 and 1e-4 … 0.03;
        the scenario's α and β, and β = 0, always added); the summary's error levels (m).
    qp_solver, conic_solver, overrides, variant, root_seed, workers, scheduler : optional
        Back-ends of the Σu² families (default: the scenario's exact one, else daqp) and of the
        electrical family (default: studies.frontier.ELECTRICAL_SOLVER, native; or clarabel, scs); ``FIELD=VALUE`` texts; the variant the families start
        from; the root of the seed sequence; local workers per sweep (default: one per core); a Dask
        scheduler or Client.
    out, force, resume, plot, progress, on_progress : optional
        Write frontier.csv, frontier_summary.csv, frontier.json and a sweep folder per family into
        `out` (a function of the scenario's name: a new folder); write into a used one; complete
        the sweeps in it; draw frontier.png (without matplotlib: a note in ``notes``); callables
        given a line of text as each family starts, and the number of runs just finished.
    gap_error, gap_joules_pct, refine_budget, electrical_with_beta : optional
        The refinement of each family's single-controller front: a gap is neighbours more than
        `gap_error` m apart in mean error and more than `gap_joules_pct` % apart in mean joules; at
        most `refine_budget` new points a family (0: none); `electrical_with_beta` sweeps γ > 0 with
        every β. Defaults: studies.frontier's GAP_ERROR (0.5 mm), GAP_JOULES_PCT (2 %),
        REFINE_BUDGET and ELECTRICAL_WITH_BETA.

    Returns
    -------
    frontier.FrontierResult
        ``points`` (frontier.csv), ``summary`` (frontier_summary.csv), ``levels``, ``check`` (the
        electrical front against the best Σu² front), ``notes``, ``out_dir`` and ``written``.

    Examples
    --------
    >>> import mpc_depth
    >>> res = mpc_depth.frontier(mpc_depth.paper_scenario("step"), seeds=1, points=2, families=["alpha", "electrical"],
    ...                          gammas=[0.0, 0.01], refine_budget=0, overrides=["duration=40.0", "reference.levels=[[0.0, 1.0]]",
    ...                                                         "metrics.error_window=[0.0, 40.0]", "metrics.steady_windows=[]"])
    >>> sorted({p.family for p in res.points}), len(res.points)
    (['alpha', 'electrical'], 14)
    """
    from mpc_depth.studies.frontier import OUTPUTS, run_frontier

    alphas, betas, gammas = (
        number_list(v, f"--{n}") for n, v in (("alphas", alphas), ("betas", betas), ("gammas", gammas))
    )
    if isinstance(levels, str):  # the range grammar; a sequence is checked with the options
        levels = number_list(levels, "--levels", minimum=None, positive=True)
    if electrical_with_beta is not None:
        electrical_with_beta = flag(electrical_with_beta, "electrical_with_beta")
    sc = as_scenario(scenario, overrides, check=True)
    with tempfile.TemporaryDirectory(prefix="mpc-depth-frontier-") as tmp:
        folder = frontier_folder(sc.name, out, force, resume, Path(tmp), OUTPUTS)
        result = run_frontier(
            as_scenario_file(scenario, Path(tmp)),
            folder,
            seeds=seeds,
            points=points,
            metric=error_metric,
            root_seed=root_seed,
            families=families,
            alphas=alphas,
            betas=betas,
            gammas=gammas,
            levels=levels,
            qp_solver=qp_solver,
            conic_solver=conic_solver,
            electrical_with_beta=electrical_with_beta,
            gap_error=gap_error,
            gap_joules_pct=gap_joules_pct,
            refine_budget=refine_budget,
            overrides=override_list(overrides),
            variant=variant,
            workers=workers,
            scheduler=scheduler,
            resume=resume,
            progress=progress,
            on_progress=on_progress,
        )
        from mpc_depth.studies.frontier import empty_fronts

        nothing = empty_fronts(result)
        result.out_dir, result.written = (
            (None, []) if out is None else (folder, write_frontier_files(result, folder, plot and nothing is None))
        )
    if nothing is not None:  # the files are written (the points as they are); the result is not one
        from mpc_depth.errors import IncompleteResultError

        where = f"; {result.out_dir}/frontier.csv holds the points" if result.out_dir is not None else ""
        raise IncompleteResultError(f"frontier: {nothing}{where}")
    return result


def frontier_folder(name: str, out: OutLike | None, force: bool, resume: bool, tmp: Path, stale) -> Path:
    """The folder `frontier` writes into: `out` prepared (to resume: as it is), else one in `tmp`."""
    if resume and (out is None or callable(out)):
        raise ArgumentError("resume: needs the `out` folder of the frontier to complete")
    if resume and force:
        raise ArgumentError("resume keeps the rows already written and force discards them: choose one")
    if out is None:
        return tmp / "frontier"
    if not resume:
        return made_out(out, force, stale, name)
    assert not callable(out)
    folder = out_folder(out)
    _check_resumable(folder)
    return folder


def _check_resumable(folder: Path) -> None:
    """A folder to resume holds a frontier: its frontier.json or a family's sweep.json (a misspelt
    folder, or a run's or a sweep's, is refused rather than started afresh or written into)."""
    from mpc_depth.errors import OutputError
    from mpc_depth.studies.frontier import FAMILIES, GAMMA0

    if not folder.is_dir():
        raise OutputError(f"--resume: {folder}: no such folder, so nothing to resume (leave out --resume to start)")
    marks = [folder / "frontier.json"] + [folder / f / "sweep.json" for f in (*FAMILIES, GAMMA0)]
    if not any(m.is_file() for m in marks):
        raise OutputError(
            f"--resume: {folder} holds no frontier (no frontier.json, no family folder with a sweep.json): "
            "resume the folder a frontier was interrupted in, or leave out --resume to start"
        )


def write_frontier_files(result, folder: Path, plot: bool) -> list[Path]:
    """frontier.csv, frontier_summary.csv, frontier.json and with `plot` frontier.png (without
    matplotlib: a note in ``result.notes``); the paths written."""
    from mpc_depth.errors import PlotUnavailableError
    from mpc_depth.studies.frontier import write_frontier

    written = write_frontier(folder, result)
    if plot:
        from mpc_depth.plots import plot_frontier

        try:
            written.append(plot_frontier(result, folder / "frontier.png"))
        except PlotUnavailableError as exc:
            result.notes.insert(0, f"no frontier.png: {exc}")
    return written
