"""Reading scenario and sweep files: a safe YAML loader (no tags that build objects, no duplicate keys,
no control characters, bounded size and nesting), then validation into a `Scenario`."""

from __future__ import annotations

import re
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from ..errors import ScenarioError
from .messages import _display_path, _format_errors, _kind_of
from .overrides import _as_list, _override_hint, _split_path, apply_overrides
from .schema import Scenario

# --------------------------------------------------------------------------------------------
# Reading files


def _label(path: str | Path) -> str:
    return str(path)


def _yaml_tag(tag: str) -> str:
    return "!!" + tag[len("tag:yaml.org,2002:"):] if tag.startswith("tag:yaml.org,2002:") else tag


def _where(mark: Any) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "unknown position"


class _Loader(yaml.SafeLoader):
    """yaml.SafeLoader (same constructors: plain data only) that also reads `1e-3` and `1.0e5` as
    floats, as YAML 1.2 does; YAML 1.1 wants `1.0e-3` / `1.0e+5` and gives strings otherwise."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)

_SAFE_TAGS = {t for t in yaml.SafeLoader.yaml_constructors if t is not None} | {"tag:yaml.org,2002:merge"}


def _check_nodes(node: yaml.Node, path: tuple, seen: set[int]) -> list[str]:
    """Tags a safe loader would refuse, and duplicate keys, with their field paths (before
    anything is constructed)."""
    if id(node) in seen:
        return []
    seen.add(id(node))
    problems = []
    where = _display_path(path) or "(top level)"
    if node.tag not in _SAFE_TAGS:
        problems.append(f"{where}: YAML tag '{_yaml_tag(node.tag)}' is not allowed: a scenario holds plain "
                        f"data only ({_where(node.start_mark)})")
        return problems
    if isinstance(node, yaml.MappingNode):
        first: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            problems += _check_nodes(key_node, path + ("(key)",), seen)
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            if key is not None and key_node.tag != "tag:yaml.org,2002:merge":
                if key in first:
                    problems.append(f"{_display_path(path + (key,))}: duplicate key ({_where(key_node.start_mark)}; "
                                    f"first at {_where(first[key])})")
                else:
                    first[key] = key_node.start_mark
            problems += _check_nodes(value_node, path + (key if key is not None else "(key)",), seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            problems += _check_nodes(item, path + (i,), seen)
    return problems


MAX_FILE_CHARS = 10_000_000


def _parse_yaml(text: str, label: str, path: tuple = ()) -> Any:
    """Safe-load one YAML document; refused tags and duplicate keys are reported with their field
    path (`path` is where the text goes) before anything is constructed."""
    if len(text) > MAX_FILE_CHARS:
        raise ScenarioError(f"{label}: {len(text):,} characters; a scenario or sweep file is at most "
                            f"{MAX_FILE_CHARS:,}")
    loader = None
    try:
        loader = _Loader(text)  # refuses control characters (YAML's printable set)
        node = loader.get_single_node()
        if node is None:
            return None
        problems = _check_nodes(node, path, set())
        if problems:
            _scenario_error([f"{label}: {p}" for p in problems])
        return loader.construct_document(node)
    except yaml.MarkedYAMLError as exc:
        what = exc.problem or "invalid YAML"
        context = f" ({exc.context}, {_where(exc.context_mark)})" if exc.context and exc.context_mark else ""
        raise ScenarioError(f"{label}: YAML syntax error at {_where(exc.problem_mark)}: {what}{context}") from None
    except (yaml.YAMLError, ValueError, TypeError, OverflowError) as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(f"{label}: cannot read the YAML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise ScenarioError(f"{label}: the YAML is nested too deeply (a scenario is a few levels deep)") from None
    finally:
        if loader is not None:
            loader.dispose()


def parse_value(text: str, label: str = "value") -> Any:
    """A command-line VALUE read as YAML with the scenario loader's rules (`1e-3` is a float)."""
    return _parse_yaml(text, label)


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
    data = _parse_yaml(text, label)
    if data is None:
        raise ScenarioError(f"{label}: the file is empty; a scenario is a mapping of fields (name, duration, ...)")
    if not isinstance(data, dict):
        raise ScenarioError(f"{label}: the top level must be a mapping of fields (name: ..., duration: ...), "
                            f"found {_kind_of(data)}")
    return data


def load_scenario(path: str | Path, overrides: Iterable[Any] = ()) -> Scenario:
    """Read a YAML scenario with a safe loader, apply `--set FIELD=VALUE` overrides, validate."""
    data = load_scenario_dict(path)
    overrides = _as_list(overrides)
    return _validate(apply_overrides(data, overrides), _label(path), Path(path), overrides)


def scenario_from_dict(data: Mapping[str, Any], source: str = "<dict>", overrides: Iterable[Any] = ()) -> Scenario:
    """Validate a raw scenario mapping (as read from YAML) into a Scenario.

    `source` names the data in error messages; unless it is a placeholder like "<dict>" it is taken
    as the path of the file the data came from (the scenario's `source`, and the directory that
    relative paths are resolved against). `overrides` as for `apply_overrides`."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: the top level must be a mapping of fields (name: ..., duration: ...), "
                            f"found {_kind_of(data)}")
    overrides = _as_list(overrides)
    path = None if (source.startswith("<") and source.endswith(">")) else Path(source)
    return _validate(apply_overrides(dict(data), overrides), source, path, overrides)


def _validate(data: dict[str, Any], label: str, path: Path | None, overrides: list[Any]) -> Scenario:
    try:
        scenario = Scenario.model_validate(data)
    except RecursionError:
        raise ScenarioError(f"{label}: nested too deeply (a scenario is a few levels deep)") from None
    except ValidationError as exc:
        hints = [(_split_path(o)[0], o) for o in overrides if isinstance(o, str)]
        _scenario_error([f"{label}: {line}{_override_hint(segs, hints)}" for segs, line in _format_errors(exc)])
    if path is not None:
        scenario._source = str(path)
        scenario._base_dir = path.expanduser().resolve().parent
    return scenario


def _scenario_error(lines: list[str]) -> typing.NoReturn:
    err = ScenarioError("\n".join(lines))
    err.problems = lines  # one line per problem
    raise err from None
