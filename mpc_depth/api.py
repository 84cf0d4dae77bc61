"""The Python API: what each command does, as a function that returns its results as data.

Each function takes a scenario (a path, or a `Scenario` from `load_scenario`) and returns a result
object holding what the command writes: rows as lists of dicts with the columns of the CSV files
(docs/outputs.md), numbers as numbers. Give `out` to also write the command's files there (a new or
empty folder; `force=True` writes into a used one); without it nothing is written, except the
temporary files a sweep needs while it runs.

>>> import mpc_depth
>>> result = mpc_depth.run(mpc_depth.paper_scenario("step"))
>>> [row["controller"] for row in result.rows]
['conventional', 'energy']
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ScenarioError

__all__ = ["run", "sweep", "tune", "compare_solvers", "stability", "reproduce", "paper_scenario", "load_scenario",
           "run_scenario", "plot_run", "plot_sweep", "init_configs", "SweepOutput", "SolverComparison", "StabilityMap",
           "Reproduction"]

PathLike = str | Path


def paper_scenario(name: str = "step") -> Path:
    """The path of one of the paper's scenarios as shipped with the package.

    Parameters
    ----------
    name : {"step", "sine", "triangle"}
        Table 3 (step), 4 (sine) or 5 (triangle).

    Returns
    -------
    pathlib.Path
        ``.../configs/paper/<name>.yaml`` inside the installed package.

    Examples
    --------
    >>> from mpc_depth import paper_scenario
    >>> paper_scenario("sine").name
    'sine.yaml'
    """
    from .shipped import paper_dir

    path = paper_dir() / f"{name}.yaml"
    if not path.is_file():
        raise ScenarioError(f"no paper scenario {name!r}; allowed: step, sine, triangle")
    return path


def load_scenario(path: PathLike, overrides: Iterable[str] = ()):
    """Read, check and freeze a scenario file.

    Parameters
    ----------
    path : str or pathlib.Path
        A scenario YAML file (configs/paper/step.yaml, or your own).
    overrides : iterable of str
        ``FIELD=VALUE`` texts, as ``--set`` takes them.

    Returns
    -------
    Scenario
        A validated, frozen pydantic model; ``scenario.variants()`` lists (name, settings).

    Raises
    ------
    ScenarioError
        Naming the file, the field and what is allowed, for every problem found.

    Examples
    --------
    >>> import mpc_depth
    >>> sc = mpc_depth.load_scenario(mpc_depth.paper_scenario("step"), ["controller.beta=0.002"])
    >>> sc.name, sc.controller.beta, [name for name, _ in sc.variants()]
    ('paper-step', 0.002, ['conventional', 'energy'])
    """
    from .scenario import load_scenario as load

    return load(path, list(overrides))


def run_scenario(scenario, seed: int | None = None, progress=None):
    """Every variant of a loaded scenario on the same noise (`run` without files; see there).

    Examples
    --------
    >>> import mpc_depth
    >>> rows = mpc_depth.run_scenario(mpc_depth.load_scenario(mpc_depth.paper_scenario("step"))).rows
    >>> round(rows[0]["settling_time"], 2)
    12.67
    """
    from .experiment import run_scenario as run_it

    return run_it(scenario, seed=seed, progress=progress)


def plot_run(run_dir: PathLike) -> list[Path]:
    """Draw trajectory.png into a folder written by `run` (or `mpc-depth run`); needs matplotlib.

    Three panels on one time axis: the depth (drawn downward) against the reference, the tracking
    error with the scenario's windows shaded, and the input with the limits. Returns the paths written.
    """
    from .plots import plot_run as draw

    return draw(run_dir)


def plot_sweep(sweep_dir: PathLike, metrics: Sequence[str] | None = None) -> list[Path]:
    """Draw heatmap.png into a folder written by `sweep` with `out` (or `mpc-depth sweep`); needs matplotlib.

    For a sweep over two fields (α × β), one heatmap per metric (default: mean energy and mean
    error); for one field, the metrics against it. Returns the paths written.
    """
    from .plots import plot_sweep as draw

    return draw(sweep_dir, metrics)


def init_configs(dest: PathLike, force: bool = False) -> list[Path]:
    """Copy the shipped configs (paper/, sweeps/, examples/) into `dest`, as `mpc-depth init` does.

    Examples
    --------
    >>> import mpc_depth, tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     written = mpc_depth.init_configs(tmp)
    ...     sorted({p.relative_to(tmp).parts[0] for p in written})
    ['examples', 'paper', 'sweeps']
    """
    from .shipped import init_configs as copy

    return copy(dest, force)


def _scenario(scenario, overrides: Iterable[str] = ()):
    """A validated Scenario from a path or a Scenario (the overrides applied to either)."""
    from .scenario import Scenario, load_scenario, scenario_from_dict

    overrides = list(overrides)
    if isinstance(scenario, Scenario):
        return scenario_from_dict(scenario.to_dict(), "<scenario>", overrides) if overrides else scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(scenario, overrides)
    raise TypeError(f"expected a scenario file's path or a Scenario; found {type(scenario).__name__}")


def _scenario_file(scenario, folder: Path) -> Path:
    """A path for the functions that read the file themselves: the path as given, or a Scenario
    written to `folder` as YAML."""
    from .scenario import Scenario

    if isinstance(scenario, (str, Path)):
        return Path(scenario)
    if isinstance(scenario, Scenario):
        import yaml

        from .results import _finite

        path = Path(folder) / f"{scenario.name}.yaml"
        path.write_text(yaml.safe_dump(_finite(scenario.to_dict()), sort_keys=False), encoding="utf-8")
        return path
    raise TypeError(f"expected a scenario file's path or a Scenario; found {type(scenario).__name__}")


def _out_dir(out: PathLike | None, force: bool, stale: Sequence[str] = ()) -> Path | None:
    from .results import prepare_output_dir

    return None if out is None else prepare_output_dir(Path(out), force, stale)


def typed(row: Mapping[str, Any]) -> dict[str, Any]:
    """A row read back from a CSV file with its text turned into numbers and flags: '' -> NaN,
    'true'/'false' -> bool, whole numbers -> int, other numbers -> float; other text is kept."""
    out = {}
    for key, value in row.items():
        if not isinstance(value, str):
            out[key] = value
        elif value == "":
            out[key] = math.nan
        elif value in ("true", "false"):
            out[key] = value == "true"
        else:
            try:
                out[key] = int(value)
            except ValueError:
                try:
                    out[key] = float(value)
                except ValueError:
                    out[key] = value
    return out


# ---------------------------------------------------------------------------------------------------
# run


def run(scenario, *, seed: int | None = None, overrides: Iterable[str] = (), out: PathLike | None = None,
        force: bool = False, timing: bool = False, plot: bool = False):
    """Run every controller variant of a scenario side by side, as `mpc-depth run` does.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
        A scenario file, or a scenario from `load_scenario`.
    seed : int, optional
        The noise seed (default: the scenario's ``seed``); a ``seed`` of a sweep row as it is.
    overrides : iterable of str
        ``FIELD=VALUE`` texts, as ``--set`` takes them (e.g. ``"controller.beta=0.002"``).
    out : str or pathlib.Path, optional
        Also write metrics.csv, trajectory.csv and run.json into this folder.
    force : bool
        Write into an `out` folder that holds files already.
    timing : bool
        Keep the wall-clock solve times in the CSV files written to `out`.
    plot : bool
        Also draw trajectory.png into `out` (needs matplotlib).

    Returns
    -------
    RunResult
        ``rows``: the rows of metrics.csv, one per variant; ``trajectories``: {variant: Trajectory}
        with arrays ``t, r, z, v, y, u`` and per-step solver records; ``scenario``, ``seed``.

    Examples
    --------
    >>> import mpc_depth
    >>> result = mpc_depth.run(mpc_depth.paper_scenario("step"))
    >>> energy = {row["controller"]: row["energy"] for row in result.rows}
    >>> round(100 * (1 - energy["energy"] / energy["conventional"]), 1)
    34.8
    >>> result.trajectories["energy"].u.shape
    (2400,)
    >>> quieter = mpc_depth.run(mpc_depth.paper_scenario("step"), overrides=["noise.std=0"], seed=3)
    >>> quieter.seed, round(quieter.rows[0]["mean_abs_error_steady"], 6)
    (3, 0.0)
    """
    from .experiment import run_scenario
    from .results import write_run

    sc = _scenario(scenario, overrides)
    folder = _out_dir(out, force, ("metrics.csv", "trajectory.csv", "run.json", "trajectory.png"))
    result = run_scenario(sc, seed=seed)
    if folder is not None:
        write_run(folder, result, source=str(scenario) if isinstance(scenario, (str, Path)) else None,
                  overrides=list(overrides), timing=timing)
        if plot:
            from .plots import plot_run

            plot_run(folder)
    return result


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

    from .sweep import load_sweep, make_sweep, parse_axis, run_sweep

    tmp = tempfile.TemporaryDirectory(prefix="mpc-depth-sweep-")
    try:
        if grid is not None:
            axes = {str(k): parse_axis(v, f"grid {k}") for k, v in grid.items()}
            base = _scenario_file(file, Path(tmp.name))
            definition = make_sweep(base, axes, seeds=1 if seeds is None else seeds, root_seed=root_seed,
                                    overrides=list(overrides), variant=variant, label="grid")
        else:
            if seeds is not None or variant is not None or list(overrides):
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
            if not (folder / "sweep.csv").exists():
                raise ScenarioError(f"{folder}: no sweep.csv to resume")
        else:
            folder = _out_dir(out, force, ("sweep.csv", "sweep.json", "sweep_summary.csv", "pareto.csv", "pareto.png"))
        res = run_sweep(definition, folder, workers=workers, resume=resume)
        if plot and out is not None and res.front:
            from .plots import plot_pareto

            plot_pareto(res.summary, res.front, res.knee, x=definition.pareto_x, y=definition.pareto_y,
                        axes=list(definition.axes), title=definition.name, path=folder / "pareto.png")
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
    from .tune import tune as _tune
    from .tune import write_tune

    with tempfile.TemporaryDirectory(prefix="mpc-depth-tune-") as tmp:
        path = _scenario_file(scenario, Path(tmp))
        folder = _out_dir(out, force) if out is not None else Path(tmp) / "tune"
        folder.mkdir(parents=True, exist_ok=True)
        result = _tune(path, max_error, folder, seeds=seeds, root_seed=root_seed, metric=metric,
                       energy_metric=energy_metric, tune_alpha=tune_alpha, betas=betas, alphas=alphas,
                       bisections=bisections, overrides=list(overrides), variant=variant, workers=workers)
        if out is not None:
            write_tune(folder, result)
    return result


# ---------------------------------------------------------------------------------------------------
# compare-solvers


@dataclass
class SolverComparison:
    """What `compare_solvers` returns: solvers.csv as data.

    Attributes
    ----------
    rows : list of dict
        One row per (variant, back-end): ``max_diff_inactive``, ``max_diff_active`` (N),
        ``agrees``, solve times, and the back-end's own closed loop (``loop_energy``, …).
    reference : str
        The back-end that drove the shadow loop.
    tol : float
        The tolerance in N.
    """

    rows: list[dict]
    reference: str
    tol: float

    @property
    def agree(self) -> bool:
        """True when every back-end agrees with the reference within `tol` (exit 0 of the command)."""
        return all(r["agrees"] for r in self.rows)


def compare_solvers(scenario, solvers: Sequence[str] = ("closed", "osqp", "clarabel", "daqp"), *,
                    reference: str | None = None, tol: float = 1e-6,
                    options: Mapping[str, Mapping[str, Any]] | None = None, variants: Sequence[str] | None = None,
                    overrides: Iterable[str] = (), out: PathLike | None = None, force: bool = False,
                    progress=None) -> SolverComparison:
    """Run the same closed loop with several QP back-ends, as `mpc-depth compare-solvers` does.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
        The scenario.
    solvers : sequence of str
        Back-ends to compare (closed, osqp, clarabel, daqp, qpsolvers:NAME).
    reference : str, optional
        The exact back-end that drives the loop (default: daqp if listed, else the first exact one).
    tol : float
        The largest first-move difference (N) an exact back-end may show.
    options : mapping, optional
        Solver options per back-end, e.g. ``{"osqp": {"eps_abs": 1e-3}}``.
    variants : sequence of str, optional
        Only these variants (default: all).
    overrides : iterable of str
        ``FIELD=VALUE`` texts applied to the scenario.
    out : str or pathlib.Path, optional
        Write solvers.csv there.
    force : bool
        Write into an `out` folder that holds files already.
    progress : callable, optional
        Called with a line of text as each loop finishes.

    Returns
    -------
    SolverComparison

    Examples
    --------
    >>> import mpc_depth
    >>> cmp = mpc_depth.compare_solvers(mpc_depth.paper_scenario("step"), ["closed", "daqp"])
    >>> cmp.agree, cmp.reference
    (True, 'daqp')
    >>> sorted({row["solver"] for row in cmp.rows})
    ['closed', 'daqp']
    """
    from .compare import choose_reference, compare_variant, summary_rows
    from .results import write_rows_csv

    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol >= 0):
        raise ScenarioError(f"tol: expected a finite number >= 0; found {tol!r}")
    names = list(dict.fromkeys(solvers))
    reference = choose_reference(names, reference)
    if reference not in names:
        names.insert(0, reference)
    sc = _scenario(scenario, overrides)
    opts = {k: dict(v) for k, v in (options or {}).items()}
    if sc.controller.solver_options and sc.controller.solver in names:
        opts.setdefault(sc.controller.solver, {}).update(sc.controller.solver_options)
    settings = dict(sc.variants())
    chosen = list(variants or settings)
    for v in chosen:
        if v not in settings:
            raise ScenarioError(f"no variant {v!r} in the scenario; variants: {', '.join(settings)}")
    folder = _out_dir(out, force, ("solvers.csv",))
    rows = []
    for v in chosen:
        rows += summary_rows(compare_variant(sc, v, settings[v], names, reference, opts, progress=progress), tol)
    if folder is not None:
        write_rows_csv(folder / "solvers.csv", rows, timing=True)
    return SolverComparison(rows, reference, float(tol))


# ---------------------------------------------------------------------------------------------------
# stability


@dataclass
class StabilityMap:
    """What `stability` returns: stability.csv as data, and the grid as arrays.

    Attributes
    ----------
    alphas, betas : numpy.ndarray
        The grid's axes.
    eq26_radius, full_loop_radius : numpy.ndarray
        (len(alphas), len(betas)) spectral radii; cell [i, j] is alphas[i], betas[j].
    rows : list of dict
        stability.csv: alpha, beta, eq26_radius, full_loop_radius, stable.
    """

    alphas: Any
    betas: Any
    eq26_radius: Any
    full_loop_radius: Any
    rows: list[dict] = field(default_factory=list)

    @property
    def stable(self) -> bool:
        """True when every cell's full-loop radius is below 1."""
        return bool((self.full_loop_radius < 1.0).all())


def stability(scenario=None, *, alphas="0.01:0.5:50", betas="0,log:-5:-1.30103:38", overrides: Iterable[str] = (),
              out: PathLike | None = None, force: bool = False, plot: bool = False) -> StabilityMap:
    """Spectral radius of eq. 26 and of the full unconstrained loop over an α × β grid,
    as `mpc-depth stability` computes it.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario, optional
        Its design model, p and m are used (default: the paper's step).
    alphas, betas : str or sequence of float
        The grid: values, or text ``START:STOP:COUNT``, ``log:A:B:N`` or ``v1,v2,…``.
    overrides : iterable of str
        ``FIELD=VALUE`` texts applied to the scenario.
    out : str or pathlib.Path, optional
        Write stability.csv there (and stability.png with `plot`).
    force : bool
        Write into an `out` folder that holds files already.
    plot : bool
        Also draw stability.png (needs matplotlib).

    Returns
    -------
    StabilityMap

    Examples
    --------
    >>> import mpc_depth
    >>> grid = mpc_depth.stability(alphas=[0.01, 0.1], betas=[0.0, 1e-4])
    >>> grid.eq26_radius.shape, grid.stable
    ((2, 2), True)
    >>> round(float(grid.eq26_radius[0, 1]), 3)
    0.739
    """
    import numpy as np

    from .results import write_rows_csv
    from .simulate import design_from_scenario
    from .stability import parse_range, stability_grid, stability_rows

    def axis(values, name):
        try:
            arr = parse_range(values) if isinstance(values, str) else np.asarray(values, dtype=float)
        except ValueError as exc:
            raise ScenarioError(f"{name}: {exc}") from None
        return np.unique(arr)

    sc = _scenario(paper_scenario("step") if scenario is None else scenario, overrides)
    a, b = axis(alphas, "alphas"), axis(betas, "betas")
    c = sc.controller
    try:
        grid = stability_grid(design_from_scenario(sc), c.prediction_horizon, c.control_horizon, a, b)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    result = StabilityMap(grid["alpha"], grid["beta"], grid["eq26_radius"], grid["full_loop_radius"],
                          stability_rows(grid))
    folder = _out_dir(out, force, ("stability.csv", "stability.png"))
    if folder is not None:
        write_rows_csv(folder / "stability.csv", result.rows)
        if plot:
            from .plots import plot_stability

            plot_stability(folder / "stability.png", grid, title=f"{sc.name}: spectral radius over α × β "
                           f"(p = {c.prediction_horizon}, m = {c.control_horizon})", own=(c.alpha, c.beta))
    return result


# ---------------------------------------------------------------------------------------------------
# reproduce


@dataclass
class Reproduction:
    """What `reproduce` returns: tables.csv as data, and tables.md as text.

    Attributes
    ----------
    tables : list of TableRow
        One per published value: ``table, metric, column, published, mean, std, within``.
    markdown : str
        tables.md.
    """

    tables: list
    markdown: str

    @property
    def rows(self) -> list[dict]:
        """tables.csv: one dict per published value."""
        return [t.as_dict() for t in self.tables]

    @property
    def within(self) -> int:
        """How many published values lie within the reproduced mean ± 2 std."""
        return sum(t.within is True for t in self.tables)


def reproduce(seeds: int = 20, *, paper_dir: PathLike | None = None, workers: int = 1,
              out: PathLike | None = None, force: bool = False) -> Reproduction:
    """The paper's Tables 3-7 over many noise seeds, beside the published numbers, as
    `mpc-depth reproduce` runs them (without the figures).

    Parameters
    ----------
    seeds : int
        Noise seeds per table entry.
    paper_dir : str or pathlib.Path, optional
        A folder with step.yaml, sine.yaml and triangle.yaml (default: the shipped ones).
    workers : int
        Local worker processes.
    out : str or pathlib.Path, optional
        Write tables.md, tables.csv and each table's sweep rows there.
    force : bool
        Write into an `out` folder that holds files already.

    Returns
    -------
    Reproduction

    Examples
    --------
    >>> import mpc_depth
    >>> result = mpc_depth.reproduce(seeds=1)
    >>> len(result.tables), sorted({t.table for t in result.tables})[0]
    (61, 'table_3')
    >>> step = {(t.metric, t.column): t for t in result.tables if t.table == "table_3"}
    >>> step["settling_time", "conventional"].published, round(step["settling_time", "conventional"].mean, 2)
    (12.67, 12.67)
    """
    from .reproduce import reproduce_tables, tables_markdown
    from .results import atomic_write_text, write_rows_csv
    from .shipped import paper_dir as shipped_paper_dir

    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ScenarioError(f"seeds: expected a whole number >= 1; found {seeds!r}")
    where = Path(paper_dir) if paper_dir is not None else shipped_paper_dir()
    with tempfile.TemporaryDirectory(prefix="mpc-depth-reproduce-") as tmp:
        folder = _out_dir(out, force, ("tables.md", "tables.csv")) if out is not None else Path(tmp)
        tables = reproduce_tables(where, seeds, folder, workers=workers)
        result = Reproduction(tables, tables_markdown(tables, seeds))
        if out is not None:
            write_rows_csv(folder / "tables.csv", result.rows)
            atomic_write_text(folder / "tables.md", result.markdown)
    return result
