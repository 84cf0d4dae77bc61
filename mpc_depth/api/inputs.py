"""What every API function does to its arguments first: a scenario from a path or a `Scenario`, the
overrides as a list, a seed checked, the output folder prepared; and `typed`, a CSV row's text as
numbers again. Leaf of the API package: imports only the layers below it."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

PathLike = str | Path
# an output folder, or a function of the scenario's (sweep's) name giving a folder to create anew
OutLike = PathLike | Callable[[str], PathLike]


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
        folder = new_output_dir(Path(out(name)))
        if isinstance(out, NewFolder):
            out.path = folder
        return folder
    return prepare_output_dir(Path(out), force, stale)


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
