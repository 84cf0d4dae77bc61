"""Reading scenario and sweep files: a safe YAML loader (no tags that build objects, no duplicate keys,
no control characters, bounded size and nesting), then validation into a `Scenario`."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from mpc_depth.config.factory import check_scenario_plant
from mpc_depth.config.messages import format_errors, kind_of
from mpc_depth.config.overrides import apply_overrides, as_list, override_hint, split_path
from mpc_depth.config.safe_yaml import parse_yaml, scenario_error
from mpc_depth.config.schema import ControllerSettings, Scenario
from mpc_depth.errors import ScenarioError

# --------------------------------------------------------------------------------------------
# Reading files


def _label(path: str | Path) -> str:
    return str(path)


def parse_value(text: str, label: str = "value") -> Any:
    """A command-line VALUE read as YAML with the scenario loader's rules (`1e-3` is a float)."""
    return parse_yaml(text, label)


def load_scenario_dict(path: str | Path) -> dict[str, Any]:
    """The raw mapping of a scenario (or sweep) file, read with a safe YAML loader; no validation.

    ScenarioError naming the file if it is missing, unreadable, not YAML, or not a mapping."""
    label = _label(path)
    p = Path(path)
    if p.exists() and not p.is_dir() and not p.is_file():
        raise ScenarioError(f"{label}: not a regular file (a pipe or a device); give a scenario file")
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{label}: no such file") from None
    except IsADirectoryError:
        raise ScenarioError(f"{label}: is a directory, not a scenario file") from None
    except PermissionError:
        raise ScenarioError(f"{label}: cannot read the file (permission denied)") from None
    except OSError as exc:
        raise ScenarioError(f"{label}: cannot read the file ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{label}: not a UTF-8 text file (bad byte at offset {exc.start})") from None
    data = parse_yaml(text, label)
    if data is None:
        raise ScenarioError(f"{label}: the file is empty; a scenario is a mapping of fields (name, duration, ...)")
    if not isinstance(data, dict):
        raise ScenarioError(
            f"{label}: the top level must be a mapping of fields (name: ..., duration: ...), found {kind_of(data)}"
        )
    return data


def load_scenario(path: str | Path, overrides: Iterable[Any] = ()) -> Scenario:
    """Read a YAML scenario with a safe loader, apply `--set FIELD=VALUE` overrides, validate."""
    data = load_scenario_dict(path)
    overrides = as_list(overrides)
    return _validate(apply_overrides(data, overrides), _label(path), Path(path), overrides)


def scenario_from_dict(data: Mapping[str, Any], source: str = "<dict>", overrides: Iterable[Any] = ()) -> Scenario:
    """Validate a raw scenario mapping (as read from YAML) into a Scenario.

    `source` names the data in error messages; unless it is a placeholder like "<dict>" it is taken
    as the path of the file the data came from (the scenario's `source`, and the directory that
    relative paths are resolved against). `overrides` as for `apply_overrides`."""
    if not isinstance(data, Mapping):
        raise ScenarioError(
            f"{source}: the top level must be a mapping of fields (name: ..., duration: ...), found {kind_of(data)}"
        )
    overrides = as_list(overrides)
    path = None if (source.startswith("<") and source.endswith(">")) else Path(source)
    return _validate(apply_overrides(dict(data), overrides), source, path, overrides)


def _validate(data: dict[str, Any], label: str, path: Path | None, overrides: list[Any]) -> Scenario:
    try:
        # a table's CSV (power.thruster.csv) is read beside the file
        context = {"base_dir": None if path is None else path.expanduser().resolve().parent}
        scenario = Scenario.model_validate(data, context=context)
    except RecursionError:
        raise ScenarioError(f"{label}: nested too deeply (a scenario is a few levels deep)") from None
    except ValidationError as exc:
        hints = [(split_path(o)[0], o) for o in overrides if isinstance(o, str)]
        scenario_error(
            [
                f"{label}: {line}{override_hint(segs, hints)}"
                for segs, line in format_errors(exc, Scenario, ControllerSettings)
            ]
        )
    if path is not None:
        scenario._source = str(path)
        scenario._base_dir = path.expanduser().resolve().parent
    check_scenario_plant(scenario, label)  # a user's Python plant: imported, built and stepped once
    return scenario
