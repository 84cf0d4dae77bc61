"""What every API function does to its arguments first: a scenario from a path or a `Scenario`, the
overrides as a list, a seed checked, the output folder prepared; and `typed`, a CSV row's text as
numbers again. Leaf of the API package: imports only the layers below it."""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

PathLike = str | Path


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


def as_scenario(scenario, overrides: Iterable[str] = ()):
    """A validated Scenario from a path or a Scenario (the overrides applied to either)."""
    from mpc_depth.config import Scenario, load_scenario, scenario_from_dict

    overrides = override_list(overrides)
    if isinstance(scenario, Scenario):
        return scenario_from_dict(scenario.to_dict(), "<scenario>", overrides) if overrides else scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(scenario, overrides)
    raise TypeError(f"expected a scenario file's path or a Scenario; found {type(scenario).__name__}")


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


def prepared_out(out: PathLike | None, force: bool, stale: Sequence[str] = ()) -> Path | None:
    from mpc_depth.output.results import prepare_output_dir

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
