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

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from mpc_depth.api.inputs import (
    OutLike,
    PathLike,
    as_scenario,
    check_seed,
    entry_point,
    needs_matplotlib,
    override_list,
    prepared_out,
)
from mpc_depth.errors import ArgumentError
from mpc_depth.output.results import RUN_FILES

if TYPE_CHECKING:  # the return types, for the reader and the API reference's links
    from mpc_depth.config.schema import Scenario
    from mpc_depth.studies.experiment import RunResult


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
    from mpc_depth.output.shipped import paper_dir

    path = paper_dir() / f"{name}.yaml"
    if not path.is_file():
        raise ArgumentError(f"no paper scenario {name!r}; allowed: step, sine, triangle")
    return path


def load_scenario(path: PathLike, overrides: Iterable[str] = ()) -> Scenario:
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
    from mpc_depth.config import load_scenario as load

    return load(path, override_list(overrides))


def validate(path: PathLike, overrides: Iterable[str] = (), runs: int = 1) -> Scenario:
    """Read a scenario file and run the full check every command runs first (`mpc-depth validate`):
    every variant's back-end set up with its options, the problem's size estimated for `runs`
    closed loops of each variant.

    Returns
    -------
    Scenario
        The validated, frozen scenario.

    Raises
    ------
    MpcDepthError
        ScenarioError (the file), SolverOptionError, SolverNotInstalledError, ProblemTooLargeError.

    Examples
    --------
    >>> import mpc_depth.api
    >>> mpc_depth.api.validate(mpc_depth.api.paper_scenario("step")).n_samples
    2400
    """
    return as_scenario(path if isinstance(path, (str, Path)) else path, overrides, check=True, runs=runs)


def run_scenario(scenario, seed: int | None = None, progress=None) -> RunResult:
    """Every variant of a loaded scenario on the same noise (`run` without files; see there).

    Examples
    --------
    >>> import mpc_depth
    >>> rows = mpc_depth.run_scenario(mpc_depth.load_scenario(mpc_depth.paper_scenario("step"))).rows
    >>> round(rows[0]["settling_time"], 2)
    12.67
    """
    from mpc_depth.studies.experiment import run_scenario as run_it

    return run_it(scenario, seed=check_seed(seed), progress=progress)


def plot_run(run_dir: PathLike) -> list[Path]:
    """Draw trajectory.png into a folder written by `run` (or `mpc-depth run`); needs matplotlib.

    Three panels on one time axis: the depth (drawn downward) against the reference, the tracking
    error with the scenario's windows shaded, and the input with the limits. Returns the paths written.
    """
    from mpc_depth.plots import plot_run as draw

    return draw(run_dir)


def plot_kind(folder: PathLike) -> str:
    """What `plot_folder` draws for `folder`: "run" (it holds trajectory.csv) or "sweep" (it holds
    sweep_summary.csv). Raises ArgumentError for a folder that is neither, or no folder."""
    from mpc_depth.output.results import SWEEP_CSV, SWEEP_SUMMARY_CSV, TRAJECTORY_CSV

    path = Path(folder)
    if not path.is_dir():
        raise ArgumentError(f"{folder}: no such folder")
    if (path / TRAJECTORY_CSV).is_file():
        return "run"
    if (path / SWEEP_SUMMARY_CSV).is_file():
        return "sweep"
    if (path / SWEEP_CSV).is_file():  # rows, but no summary: the sweep stopped before its end
        raise ArgumentError(
            f"{folder} holds {SWEEP_CSV} but no {SWEEP_SUMMARY_CSV}: the sweep stopped before its end; "
            f"complete it with `mpc-depth sweep ... --out {folder} --resume`, then plot"
        )
    raise ArgumentError(
        f"{folder} holds neither {TRAJECTORY_CSV} nor {SWEEP_SUMMARY_CSV}; is it a folder "
        "written by `mpc-depth run` or `mpc-depth sweep`?"
    )


def plot_folder(folder: PathLike) -> list[Path]:
    """Draw the figure of a run folder (`plot_run`) or of a sweep folder (`plot_sweep`), as
    `mpc-depth plot` does; returns the paths written. Raises ArgumentError for another folder."""
    return plot_run(folder) if plot_kind(folder) == "run" else plot_sweep(folder)


def plot_sweep(sweep_dir: PathLike, metrics: Sequence[str] | None = None) -> list[Path]:
    """Draw heatmap.png (lineplot.png for one swept field) into a folder written by `sweep` with `out` (or `mpc-depth sweep`); needs matplotlib.

    For a sweep over two fields (α × β), one heatmap per metric (default: mean energy and mean
    error); for one field, the metrics against it. Returns the paths written.
    """
    from mpc_depth.plots import plot_sweep as draw

    return draw(sweep_dir, [metrics] if isinstance(metrics, str) else metrics)


@entry_point  # force checked as a bool, dest as a name
def init_configs(dest: PathLike, force: bool = False) -> list[Path]:
    """Copy the shipped configs (paper/, sweeps/, examples/) into `dest`, as `mpc-depth init` does.

    Examples
    --------
    >>> import mpc_depth, tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     written = mpc_depth.init_configs(tmp)
    ...     sorted({p.relative_to(tmp).parts[0] for p in written})
    ['examples', 'paper', 'sweeps', 'vehicles']
    """
    from mpc_depth.output.shipped import init_configs as copy

    return copy(dest, force)


@entry_point  # flags and folders checked; the output folder's lock ends with the call
def run(
    scenario,
    *,
    seed: int | None = None,
    overrides: Iterable[str] = (),
    out: OutLike | None = None,
    force: bool = False,
    timing: bool = False,
    plot: bool = False,
    progress=None,
) -> RunResult:
    """Run every controller variant of a scenario side by side, as `mpc-depth run` does.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
        A scenario file, or a scenario from `load_scenario`; checked as every command checks it.
    seed : int, optional
        The noise seed (default: the scenario's ``seed``); a ``seed`` of a sweep row as it is.
    overrides : iterable of str
        ``FIELD=VALUE`` texts, as ``--set`` takes them (e.g. ``"controller.beta=0.002"``).
    out : str, pathlib.Path or callable, optional
        Also write metrics.csv, trajectory.csv and run.json into this folder (a function of the
        scenario's name: a new folder where it says, as the command line's default).
    force, timing, plot : bool
        Write into an `out` folder that holds files already; keep the wall-clock solve times in
        the CSV files; also draw trajectory.png into `out` (needs matplotlib).
    progress : callable, optional
        Called with each variant's name as its loop finishes.

    Returns
    -------
    RunResult
        ``rows``: the rows of metrics.csv, one per variant; ``trajectories``: {variant: Trajectory}
        with arrays ``t, r, z, v, y, u`` and per-step solver records; ``scenario``, ``seed``;
        ``out_dir``: the folder written (None without `out`).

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
    from mpc_depth.output.results import write_run
    from mpc_depth.studies.experiment import run_scenario

    overrides = override_list(overrides)
    seed = check_seed(seed)
    if plot and out is not None:
        needs_matplotlib("plot")
    sc = as_scenario(scenario, overrides, check=True)
    folder = prepared_out(out, force, RUN_FILES, sc.name)
    result = run_scenario(sc, seed=seed, progress=progress)
    result.out_dir = folder
    if folder is not None:
        write_run(
            folder,
            result,
            source=str(scenario) if isinstance(scenario, (str, Path)) else None,
            overrides=list(overrides),
            timing=timing,
        )
        if plot:
            from mpc_depth.plots import plot_run

            plot_run(folder)
    return result


def run_warnings(result) -> list[str]:
    """What a run's results warn of, as `mpc-depth run` prints it: each variant whose unconstrained
    linear loop (full state) is not stable, then what the energy metrics say (vehicle/energy.py)."""
    from mpc_depth.analysis.stability import full_loop_radius
    from mpc_depth.loop.simulate import design_from_scenario
    from mpc_depth.vehicle.energy import energy_warnings

    sc = result.scenario
    model = design_from_scenario(sc)
    out = []
    for name, s in sc.variants():
        radius = full_loop_radius(model, s.prediction_horizon, s.control_horizon, s.alpha, s.beta)
        if radius >= 1.0:
            fed = (
                "" if s.state == "true" else f"; computed fed the true state, this variant is fed its {s.state!r} state"
            )
            out.append(
                f"variant {name!r}: the full closed loop's spectral radius is {radius:.4f} >= 1 (unstable "
                f"without the input limit{fed}); see `mpc-depth stability`"
            )
    from mpc_depth.vehicle.thruster import envelope_warnings

    return out + list(energy_warnings(result.rows)) + envelope_warnings(sc)


def diverged(result) -> list[tuple[str, float]]:
    """(variant, time in s) of each variant of a `run` result whose loop stopped on a runaway
    (|z − r| > RUNAWAY_ERROR or |v| > RUNAWAY_SPEED) or a non-finite state."""
    from mpc_depth.studies.experiment import diverged as gone

    return gone(result)


def unsolved(result) -> list[tuple[str, int]]:
    """(variant, samples) of each variant of a `run` result for which every solve failed: its
    inputs came from the failure policy (`on_failure`), so its metrics are not its controller's."""
    from mpc_depth.studies.experiment import unsolved as never

    return never(result)
