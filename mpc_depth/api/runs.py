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

from mpc_depth.api.inputs import PathLike, prepared_out, as_scenario, check_seed, override_list
from mpc_depth.errors import ScenarioError
from mpc_depth.output.results import RUN_FILES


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
    from mpc_depth.config import load_scenario as load

    return load(path, override_list(overrides))


def run_scenario(scenario, seed: int | None = None, progress=None):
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


def plot_sweep(sweep_dir: PathLike, metrics: Sequence[str] | None = None) -> list[Path]:
    """Draw heatmap.png into a folder written by `sweep` with `out` (or `mpc-depth sweep`); needs matplotlib.

    For a sweep over two fields (α × β), one heatmap per metric (default: mean energy and mean
    error); for one field, the metrics against it. Returns the paths written.
    """
    from mpc_depth.plots import plot_sweep as draw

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
    from mpc_depth.output.shipped import init_configs as copy

    return copy(dest, force)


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
    from mpc_depth.studies.experiment import run_scenario
    from mpc_depth.output.results import write_run

    overrides = override_list(overrides)
    seed = check_seed(seed)
    sc = as_scenario(scenario, overrides)
    folder = prepared_out(out, force, RUN_FILES)
    result = run_scenario(sc, seed=seed)
    if folder is not None:
        write_run(folder, result, source=str(scenario) if isinstance(scenario, (str, Path)) else None,
                  overrides=list(overrides), timing=timing)
        if plot:
            from mpc_depth.plots import plot_run

            plot_run(folder)
    return result
