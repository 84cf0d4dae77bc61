"""What every API function does to its arguments first: a scenario from a path or a `Scenario`, the
overrides as a list, a seed checked, the output folder prepared; and `typed`, a CSV row's text as
numbers again. Leaf of the API package: imports only the layers below it.

The argument checks (`whole_number`, `number_list`, `grid_values`, `solver_options_arg`,
`paper_name`) refuse what a function does not take with one ArgumentError (exit 2) naming the
argument and what it takes, before any work: a text where a count goes, a NaN level, an option
set that is not a mapping per back-end. A numpy array, a `range` or a tuple is a sequence of values,
as a list is."""

from __future__ import annotations

import functools
import inspect
import math
import numbers
import os
import typing
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mpc_depth.errors import ArgumentError
from mpc_depth.output.results import releases_outputs

PathLike = str | Path
# an output folder, or a function of the scenario's (sweep's) name giving a folder to create anew
OutLike = PathLike | Callable[[str], PathLike]


# local worker processes by default, in every entry point and command: one per core (rows do not
# depend on the number; 1 runs in the calling process)
DEFAULT_WORKERS = os.cpu_count() or 1
FLAGS = ("force", "resume", "timing", "plot", "fast", "check")  # the entry points' on/off arguments
FOLDERS = ("out", "dest")  # the entry points' output folders

_P = typing.ParamSpec("_P")
_R = typing.TypeVar("_R")


def flag(value, name: str) -> bool:
    """An on/off argument as a bool: True or False (a numpy bool too). A text such as "no" or a
    number is refused, since it would count as true (force="no" would overwrite a folder)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ArgumentError(f"{name}: expected True or False; found {value!r} ({type(value).__name__})")


def folder_arg(value, name: str) -> None:
    """An output folder given as a text must name one: '' would be the current folder."""
    if isinstance(value, str) and not value.strip():
        raise ArgumentError(f"{name}: an empty folder name; give one ('.' names the current folder)")


def _plain(value):
    """A numpy scalar as the Python number it holds, and a list or tuple of them as a list of
    numbers (a count of np.int64(3) is the count 3); anything else as it is."""
    if isinstance(value, np.generic) and not isinstance(value, np.bool_):
        return value.item()
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, np.generic) for v in value):
        return [v.item() for v in value]
    return value


def entry_point(func: typing.Callable[_P, _R]) -> typing.Callable[_P, _R]:
    """The decorator of the library's entry points: numpy scalars taken as the numbers they hold
    (`_plain`), the on/off arguments (FLAGS) checked as bools and the output folders (FOLDERS) as
    names before any work, and the folders' locks released when the call returns or raises
    (`releases_outputs`)."""
    signature = inspect.signature(func)
    flags = [n for n in FLAGS if n in signature.parameters]
    folders = [n for n in FOLDERS if n in signature.parameters]
    released = releases_outputs(func)

    @functools.wraps(func)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        bound = signature.bind(*args, **kwargs)
        given = bound.arguments
        for name, value in given.items():
            given[name] = _plain(value)
        for name in flags:
            if name in given:
                flag(given[name], name)
        for name in folders:
            if name in given:
                folder_arg(given[name], name)
        return released(*bound.args, **bound.kwargs)

    return wrapper


def needs_matplotlib(option: str) -> None:
    """Refuse `option` (a figure asked for) before any work when matplotlib is not installed, so
    that a run is not simulated and written only to fail at its figure."""
    from mpc_depth.errors import PlotUnavailableError
    from mpc_depth.plots import INSTALL_HINT

    try:
        import matplotlib  # noqa: F401  # imported only when a figure is asked for
    except ImportError:
        raise PlotUnavailableError(
            f"{option}: the figure needs matplotlib, which is not installed; {INSTALL_HINT}"
        ) from None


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
        raise ArgumentError(f"seed: expected a non-negative integer (or None for the scenario's); found {seed!r}")
    return int(seed)


def whole_number(value, name: str, minimum: int = 1) -> int:
    """A count (workers, seeds, points, bisections) as an int: a whole number >= `minimum` (a numpy
    integer too; not a bool, a float or a text)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < minimum:
        raise ArgumentError(f"{name}: expected a whole number >= {minimum}; found {value!r}")
    return int(value)


def positive_number(value, name: str) -> float:
    """A finite number > 0 (a budget, a level) as a float."""
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not (math.isfinite(value) and float(value) > 0)
    ):
        raise ArgumentError(f"{name}: expected a finite number > 0; found {value!r}")
    return float(value)


def _values(values, name: str) -> list:
    """A sequence of values as a list: a list, tuple, range, numpy array (its first axis) or any
    other iterable but text, bytes and mappings; one value alone is a list of one."""
    import numpy as np

    if isinstance(values, np.ndarray):
        return values.tolist() if values.ndim else [values.item()]
    if isinstance(values, (str, bytes, Mapping)):
        raise ArgumentError(f"{name}: expected a sequence of values; found {type(values).__name__} {values!r}")
    if isinstance(values, Iterable):
        return list(values)
    return [values]


def number_list(values, name: str, *, minimum: float | None = 0.0, positive: bool = False) -> list[float] | None:
    """A grid of numbers (alphas, betas, gammas, levels) as floats, each finite (and >= `minimum`,
    or > 0 with `positive`): a sequence of numbers, or text in the range grammar (``"0,1e-4"``,
    ``"0.01:0.5:50"``, ``"log:-5:-2:4"``). None stays None (the function's default grid)."""
    if values is None:
        return None
    if isinstance(values, str):
        from mpc_depth.config.grid import parse_range

        try:
            items: list = [float(v) for v in parse_range(values)]
        except ValueError as exc:
            raise ArgumentError(f"{name}: {exc}") from None
    else:
        items = _values(values, name)
    if not items:
        raise ArgumentError(f"{name}: empty; give at least one value")
    out = []
    for v in items:
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise ArgumentError(f"{name}: expected finite numbers; found {v!r} in {values!r}")
        v = float(v)
        if (positive and not v > 0) or (minimum is not None and v < minimum):
            bound = "> 0" if positive else f">= {minimum:g}"
            raise ArgumentError(f"{name}: every value must be {bound}; found {v!r}")
        out.append(v)
    return out


def grid_values(values, name: str):
    """One axis of a sweep's grid as `parse_axis` takes it: text (the range grammar) or a mapping
    ({linspace: …}) as given; any other sequence (a numpy array, a range, a tuple) as a list of its
    values; a single value as itself."""
    import numpy as np

    if isinstance(values, (str, Mapping)):
        return values
    if isinstance(values, np.ndarray) or (isinstance(values, Iterable) and not isinstance(values, bytes)):
        items = _values(values, name)
        return [v.item() if isinstance(v, np.generic) else v for v in items]
    return values.item() if isinstance(values, np.generic) else values


def grid_mapping(grid) -> dict[str, Any]:
    """`grid` as {field: axis} (grid_values of each): a mapping of dotted field names."""
    if not isinstance(grid, Mapping) or not grid:
        raise ArgumentError(
            f"grid: expected a mapping of dotted fields to values, e.g. {{'controller.beta': [0, 1e-4]}}; found {grid!r}"
        )
    bad = [k for k in grid if not isinstance(k, str)]
    if bad:
        raise ArgumentError(f"grid: field names are texts like 'controller.beta'; found {bad[0]!r}")
    return {k: grid_values(v, f"grid {k}") for k, v in grid.items()}


def solver_options_arg(options) -> dict[str, dict[str, Any]]:
    """`options` of compare_solvers: {back-end: {option: value}} (None: none)."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ArgumentError(
            f"options: expected a mapping of back-end to its options, e.g. {{'osqp': {{'eps_abs': 1e-3}}}}; "
            f"found {type(options).__name__} {options!r}"
        )
    out = {}
    for backend, opts in options.items():
        if not isinstance(backend, str):
            raise ArgumentError(f"options: back-end names are texts like 'osqp'; found {backend!r}")
        if not isinstance(opts, Mapping) or not all(isinstance(k, str) for k in opts):
            raise ArgumentError(
                f"options[{backend!r}]: expected a mapping of option name to value, e.g. {{'eps_abs': 1e-3}}; "
                f"found {type(opts).__name__} {opts!r}"
            )
        out[backend] = dict(opts)
    return out


PAPER_NAMES = ("step", "sine", "triangle")


def paper_name(name) -> str:
    """One of the paper's scenario names (step, sine, triangle), never a path."""
    if not isinstance(name, str) or name not in PAPER_NAMES:
        raise ArgumentError(f"no paper scenario {name!r}; allowed: {', '.join(PAPER_NAMES)}")
    return name


def as_scenario(scenario, overrides: Iterable[str] = (), *, check: bool = False, runs: int = 1):
    """A validated Scenario from a path or a Scenario (the overrides applied to either); with
    `check`, also fully checked for `runs` closed loops of each variant (`check_scenario`)."""
    from mpc_depth.config import Scenario, load_scenario, scenario_from_dict

    overrides = override_list(overrides)
    if isinstance(scenario, Scenario):
        sc = scenario_from_dict(scenario.to_dict(), "<scenario>", overrides) if overrides else scenario
    elif isinstance(scenario, (str, Path)):
        sc = load_scenario(scenario, overrides)
    else:
        raise TypeError(f"expected a scenario file's path or a Scenario; found {type(scenario).__name__}")
    if check:
        runs = whole_number(runs, "runs")
        check_scenario(sc, str(scenario) if isinstance(scenario, (str, Path)) else None, runs=runs)
    return sc


def check_scenario(scenario, label: str | None = None, runs: int = 1) -> None:
    """The one full check every command and API function runs before any work: every variant's
    back-end set up with its options, the problem's size estimated (studies/check.py). Raises
    SolverOptionError, SolverNotInstalledError, ProblemTooLargeError or ScenarioError, naming `label`
    (default: the scenario's file or name)."""
    from mpc_depth.studies.check import check_scenario as check

    check(scenario, label, runs=runs)


def as_scenario_file(scenario, folder: Path) -> Path:
    """A path for the functions that read the file themselves: the path as given, or a Scenario
    written to `folder` as YAML."""
    from mpc_depth.config import Scenario

    if isinstance(scenario, (str, Path)):
        return Path(scenario)
    if isinstance(scenario, Scenario):
        import yaml

        from mpc_depth.output.results import json_safe

        path = Path(folder) / f"{scenario.name}.yaml"
        path.write_text(yaml.safe_dump(json_safe(scenario.to_dict()), sort_keys=False), encoding="utf-8")
        return path
    raise TypeError(f"expected a scenario file's path or a Scenario; found {type(scenario).__name__}")


class NewFolder:
    """An `out` for a folder created anew at ``runs/<name>[-suffix]-<timestamp>`` (with a further
    suffix when it exists), as the command line writes without --out; once an API function has
    created it, `path` is that folder (None before)."""

    def __init__(self, suffix: str = "") -> None:
        self.suffix = suffix
        self.path: Path | None = None

    def __call__(self, name: str) -> Path:
        from datetime import datetime

        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        return Path("runs") / f"{name}{'-' + self.suffix if self.suffix else ''}-{stamp}"


def prepared_out(out: OutLike | None, force: bool, stale: Sequence[str] = (), name: str = "") -> Path | None:
    """The output folder ready to write: None for None; a folder given, created and locked (refused
    when it holds files, unless `force`; then the `stale` files are removed); or for a function,
    the folder it gives for `name`, created anew (with a suffix when it exists)."""
    from mpc_depth.output.results import new_output_dir, prepare_output_dir

    if out is None:
        return None
    if callable(out):
        folder = new_output_dir(out_folder(out(name), f"out({name!r}), the folder `out` gives", ""))
        if isinstance(out, NewFolder):
            out.path = folder
        return folder
    return prepare_output_dir(out_folder(out), force, stale)


def out_folder(
    out: object, what: str = "out", besides: str = ", a function of the run's name giving one, or None"
) -> Path:
    """`out` as a folder's path; a TypeError naming it (`what`) for anything but a str or os.PathLike
    (a number or a flag would otherwise reach pathlib's message, which names no argument)."""
    if isinstance(out, (str, os.PathLike)):
        return Path(out)
    raise TypeError(
        f"{what}: expected a folder's path (str or os.PathLike){besides}; found {type(out).__name__} {out!r}"
    )


def made_out(out: OutLike, force: bool, stale: Sequence[str] = (), name: str = "") -> Path:
    """`prepared_out` of an `out` that is given: the folder, never None."""
    folder = prepared_out(out, force, stale, name)
    assert folder is not None
    return folder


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
