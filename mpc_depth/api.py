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
import numbers
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .errors import ScenarioError
from .results import RUN_FILES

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
    from .experiment import run_scenario as run_it

    return run_it(scenario, seed=check_seed(seed), progress=progress)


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


def override_list(overrides) -> list[str]:
    """`overrides` as a list of ``FIELD=VALUE`` texts: one text alone is one override (not a
    sequence of characters); anything else that is not text is refused with what was found."""
    if isinstance(overrides, str):
        return [overrides]
    try:
        out = list(overrides)
    except TypeError:
        raise TypeError(f"overrides: expected FIELD=VALUE texts; found {type(overrides).__name__}") from None
    wrong = [o for o in out if not isinstance(o, str)]
    if wrong:
        raise TypeError(f"overrides: expected FIELD=VALUE texts; found {wrong[0]!r} ({type(wrong[0]).__name__})")
    return out


def check_seed(seed) -> int | None:
    """A noise seed as `seed:` takes it: None (the scenario's) or a non-negative integer."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or int(seed) < 0:
        raise ValueError(f"seed: expected a non-negative integer (or None for the scenario's); found {seed!r}")
    return int(seed)


def _scenario(scenario, overrides: Iterable[str] = ()):
    """A validated Scenario from a path or a Scenario (the overrides applied to either)."""
    from .scenario import Scenario, load_scenario, scenario_from_dict

    overrides = override_list(overrides)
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

    overrides = override_list(overrides)
    seed = check_seed(seed)
    sc = _scenario(scenario, overrides)
    folder = _out_dir(out, force, RUN_FILES)
    result = run_scenario(sc, seed=seed)
    if folder is not None:
        write_run(folder, result, source=str(scenario) if isinstance(scenario, (str, Path)) else None,
                  overrides=list(overrides), timing=timing)
        if plot:
            from .plots import plot_run

            plot_run(folder)
    return result


from .api_sweeps import SweepOutput, frontier, sweep, tune  # noqa: E402
from .api_checks import (Reproduction, SolverComparison, StabilityMap, compare_solvers, reproduce,  # noqa: E402
                     stability)
