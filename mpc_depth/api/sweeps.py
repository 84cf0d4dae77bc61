"""The Python API's sweeps: `sweep` (a grid over scenario fields × noise seeds), `tune` (the
least-energy β within an error budget) and `frontier` (the energy–error fronts of the knobs), each
returning what its command writes, as data. Part of
the API of `mpc_depth.api` (and `mpc_depth`)."""

from __future__ import annotations

import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mpc_depth.api.inputs import PathLike, prepared_out, as_scenario_file, override_list, typed
from mpc_depth.errors import ScenarioError
from mpc_depth.output.results import PARETO_PNG, SWEEP_CSV, SWEEP_FILES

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
    """

    definition: Any
    rows: list[dict]
    summary: list[dict]
    front: list[dict]
    knee: dict | None
    out_dir: Path | None = None


def sweep(file, *, grid: Mapping[str, Any] | None = None, seeds: int | list[int] | None = None,
          root_seed: int = 0, overrides: Iterable[str] = (), variant: str | None = None,
          out: PathLike | None = None, force: bool = False, resume: bool = False, workers: int = 1,
          fast: bool = True, plot: bool = False) -> SweepOutput:
    """Run a grid over scenario fields × noise seeds, as `mpc-depth sweep` does.

    Parameters
    ----------
    file : str, pathlib.Path or Scenario
        A sweep file (configs/sweeps/*.yaml), or with `grid` a scenario file or Scenario.
    grid : mapping of str to values, optional
        ``{field: values}``; values as a list, or text as ``--grid`` takes it
        (``"0:0.01:11"``, ``"log:-5:-2:4"``, ``"0,1e-4"``). Makes `file` the base scenario.
    seeds : int or list of int, optional
        With `grid`: the number of noise seeds per cell (default 1), or a list of seed indices.
    root_seed : int
        With `grid`: the root of the seed sequence.
    overrides : iterable of str
        With `grid`: ``FIELD=VALUE`` texts applied to the base scenario.
    variant : str, optional
        With `grid`: the variant whose metrics fill a row (default: the last non-baseline one).
    out : str or pathlib.Path, optional
        Write sweep.csv, sweep.json, sweep_summary.csv and pareto.csv there (without it, they are
        written to a temporary folder and removed).
    force, resume : bool
        As ``--force`` (start again in a used `out`) and ``--resume`` (complete the sweep in `out`).
    workers : int
        Local worker processes (1: in this process).
    fast : bool
        Run closed-form cells through the batch path.
    plot : bool
        Also draw pareto.png into `out` (needs matplotlib).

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
    from dataclasses import replace

    from mpc_depth.studies.sweep import load_sweep, make_sweep, parse_axis, run_sweep

    tmp = tempfile.TemporaryDirectory(prefix="mpc-depth-sweep-")
    try:
        if grid is not None:
            axes = {str(k): parse_axis(v, f"grid {k}") for k, v in grid.items()}
            base = as_scenario_file(file, Path(tmp.name))
            definition = make_sweep(base, axes, seeds=1 if seeds is None else seeds, root_seed=root_seed,
                                    overrides=override_list(overrides), variant=variant, label="grid")
        else:
            if seeds is not None or variant is not None or override_list(overrides):
                raise ScenarioError(f"{file}: a sweep file holds its seeds, variant and set; give `grid` to "
                                    "sweep a scenario file with these")
            definition = load_sweep(file)
        if not fast:
            definition = replace(definition, fast=False)
        if out is None:
            folder = Path(tmp.name) / "sweep"
            folder.mkdir()
        elif resume:
            folder = Path(out)
            if not (folder / SWEEP_CSV).exists():
                raise ScenarioError(f"{folder}: no sweep.csv to resume")
        else:
            folder = prepared_out(out, force, SWEEP_FILES)
        res = run_sweep(definition, folder, workers=workers, resume=resume)
        if plot and out is not None and res.front:
            from mpc_depth.plots import plot_pareto

            plot_pareto(res.summary, res.front, res.knee, x=definition.pareto_x, y=definition.pareto_y,
                        axes=list(definition.axes), title=definition.name, path=folder / PARETO_PNG)
        return SweepOutput(definition, [typed(r) for r in res.rows], res.summary, res.front, res.knee,
                           None if out is None else folder)
    finally:
        tmp.cleanup()


# ---------------------------------------------------------------------------------------------------
# tune


def tune(scenario, max_error: float, *, seeds: int = 3, metric: str = "mean_abs_error",
         energy_metric: str = "energy", tune_alpha: bool = False, betas: Iterable[float] | None = None,
         alphas: Iterable[float] | None = None, bisections: int = 6, overrides: Iterable[str] = (),
         variant: str | None = None, root_seed: int = 0, workers: int = 1, out: PathLike | None = None,
         force: bool = False):
    """The β (and with `tune_alpha` α) of least energy whose mean error stays within a budget,
    as `mpc-depth tune` finds it.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
        The scenario to tune.
    max_error : float
        The budget E in metres: the mean over seeds of `metric` must stay ≤ E.
    seeds : int
        Noise seeds per evaluated point (the same for every point).
    metric : str
        The error column held to the budget (mean_abs_error, mean_abs_error_true, max_abs_error, …).
    energy_metric : {"energy", "energy_j", "thruster_energy_j"}
        The energy column minimised.
    tune_alpha : bool
        Also search α (β is bisected for each α of `alphas`).
    betas, alphas : iterable of float, optional
        The coarse grids (default: 0 and 1e-6 … 1e-2, three per decade; α 0.01 … 0.5).
    bisections : int
        Bisection steps on β at the budget's boundary.
    overrides : iterable of str
        ``FIELD=VALUE`` texts applied to the scenario.
    variant : str, optional
        The variant to tune (default: the last non-baseline one).
    root_seed : int
        The root of the noise seed sequence.
    workers : int
        Local worker processes per sweep.
    out : str or pathlib.Path, optional
        Write tune.csv, tune.json and the sweeps' folders there.
    force : bool
        Write into an `out` folder that holds files already.

    Returns
    -------
    TuneResult
        ``choice`` (a TunePoint with ``alpha, beta, error_mean, energy_mean``; None when no point
        meets the budget), ``reference`` (β = 0), ``saved_pct``, ``overrides`` (the --set texts
        that select the choice) and ``points`` (the rows of tune.csv).

    Examples
    --------
    >>> import mpc_depth
    >>> result = mpc_depth.tune(mpc_depth.paper_scenario("sine"), 0.05, seeds=1, bisections=2)
    >>> result.choice.error_mean <= 0.05 and result.saved_pct > 10
    True
    >>> result.overrides[0].startswith("compare.energy.beta=")
    True
    """
    from mpc_depth.studies.tune import tune as _tune
    from mpc_depth.studies.tune import write_tune

    with tempfile.TemporaryDirectory(prefix="mpc-depth-tune-") as tmp:
        path = as_scenario_file(scenario, Path(tmp))
        folder = prepared_out(out, force) if out is not None else Path(tmp) / "tune"
        folder.mkdir(parents=True, exist_ok=True)
        result = _tune(path, max_error, folder, seeds=seeds, root_seed=root_seed, metric=metric,
                       energy_metric=energy_metric, tune_alpha=tune_alpha, betas=betas, alphas=alphas,
                       bisections=bisections, overrides=override_list(overrides), variant=variant, workers=workers)
        if out is not None:
            write_tune(folder, result)
    return result




# ---------------------------------------------------------------------------------------------------
# frontier


def frontier(scenario, *, seeds: int = 3, points: int = 8, error_metric: str = "mean_abs_error",
             families: Iterable[str] = ("alpha", "beta", "alpha_beta", "electrical"),
             alphas: Iterable[float] | None = None, betas: Iterable[float] | None = None,
             gammas: Iterable[float] | None = None, levels: Iterable[float] | None = None,
             qp_solver: str | None = None, conic_solver: str = "clarabel", overrides: Iterable[str] = (),
             variant: str | None = None, root_seed: int = 0, workers: int = 1, scheduler=None,
             out: PathLike | None = None, force: bool = False, resume: bool = False, plot: bool = False):
    """The energy–error fronts of the knobs α, β, α × β and the electrical cost, as
    `mpc-depth frontier` traces them.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
        The scenario.
    seeds : int
        Noise seeds per point (common to every point and family).
    points : int
        Values per swept knob (K α, K β with 0, K γ with 0; alpha_beta is K × K, electrical K α ×
        the K−1 γ > 0 at β = 0 and α × β at γ = 0, where it is the quadratic cost).
    error_metric : str
        The error on the fronts' axis (mean_abs_error, mean_abs_error_true, …).
    families : iterable of str
        Among alpha, beta, alpha_beta, electrical.
    alphas, betas, gammas : iterable of float, optional
        The grids (default: α 0.01 … 0.5, β 0 and 1e-6 … 3e-3, γ 0 and 1e-4 … 0.03; the scenario's
        α and β, and β = 0, are always added).
    levels : iterable of float, optional
        Error levels (m) of the summary (default: five inside the range every front covers).
    qp_solver, conic_solver : str
        Back-ends of the Σu² families (default: the scenario's exact one, else daqp) and of the
        electrical family (clarabel or scs).
    overrides : iterable of str
        ``FIELD=VALUE`` texts applied to the scenario.
    variant : str, optional
        The variant the families start from (default: the last non-baseline one).
    root_seed : int
        The root of the noise seed sequence.
    workers : int
        Local worker processes per family's sweep.
    scheduler : str or dask.distributed.Client, optional
        Run the sweeps on Dask.
    out : str or pathlib.Path, optional
        Write frontier.csv, frontier_summary.csv, frontier.json (and with `plot` frontier.png) and
        one sweep folder per family there.
    force, resume : bool
        Write into an `out` folder that holds files already; complete the sweeps in it.
    plot : bool
        Draw frontier.png (needs matplotlib and `out`).

    Returns
    -------
    frontier.FrontierResult
        ``points`` (the rows of frontier.csv), ``summary`` (frontier_summary.csv), ``levels`` and
        ``check`` (the electrical front against the best Σu² front, where all fronts overlap and
        pairwise).

    Examples
    --------
    >>> import mpc_depth
    >>> res = mpc_depth.frontier(mpc_depth.paper_scenario("step"), seeds=1, points=2, families=["alpha", "electrical"],
    ...                          gammas=[0.0, 0.01], overrides=["duration=40.0", "reference.levels=[[0.0, 1.0]]",
    ...                                                         "metrics.error_window=[0.0, 40.0]", "metrics.steady_windows=[]"])
    >>> sorted({p.family for p in res.points}), len(res.points)
    (['alpha', 'electrical'], 10)
    """
    from mpc_depth.studies.frontier import OUTPUTS, run_frontier, write_frontier

    with tempfile.TemporaryDirectory(prefix="mpc-depth-frontier-") as tmp:
        path = as_scenario_file(scenario, Path(tmp))
        if out is None:
            folder = Path(tmp) / "frontier"
        elif resume:
            folder = Path(out)
            folder.mkdir(parents=True, exist_ok=True)
        else:
            folder = prepared_out(out, force, OUTPUTS)
        result = run_frontier(path, folder, seeds=seeds, points=points, metric=error_metric, root_seed=root_seed,
                              families=families, alphas=alphas, betas=betas, gammas=gammas, levels=levels,
                              qp_solver=qp_solver, conic_solver=conic_solver, overrides=override_list(overrides),
                              variant=variant, workers=workers, scheduler=scheduler, resume=resume)
        if out is not None:
            write_frontier(folder, result)
            if plot:
                from mpc_depth.plots import plot_frontier

                plot_frontier(result, folder / "frontier.png")
    return result
