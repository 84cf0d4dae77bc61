"""The safe YAML reader of scenario and sweep files: no tags that build objects, no duplicate keys,
no control characters, bounded size and nesting; `1e-3` is a float (as in YAML 1.2). A leaf of the
config package: `yamlio` (files) and `overrides` (`--set` values) both read through it."""

from __future__ import annotations

import re
import typing
from typing import Any

import yaml

from mpc_depth.config.messages import display_path
from mpc_depth.errors import ScenarioError


def _yaml_tag(tag: str) -> str:
    return "!!" + tag[len("tag:yaml.org,2002:") :] if tag.startswith("tag:yaml.org,2002:") else tag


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
    where = display_path(path) or "(top level)"
    if node.tag not in _SAFE_TAGS:
        problems.append(
            f"{where}: YAML tag '{_yaml_tag(node.tag)}' is not allowed: a scenario holds plain "
            f"data only ({_where(node.start_mark)})"
        )
        return problems
    if isinstance(node, yaml.MappingNode):
        first: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            problems += _check_nodes(key_node, path + ("(key)",), seen)
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            if key is not None and key_node.tag != "tag:yaml.org,2002:merge":
                if key in first:
                    problems.append(
                        f"{display_path(path + (key,))}: duplicate key ({_where(key_node.start_mark)}; "
                        f"first at {_where(first[key])})"
                    )
                else:
                    first[key] = key_node.start_mark
            problems += _check_nodes(value_node, path + (key if key is not None else "(key)",), seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            problems += _check_nodes(item, path + (i,), seen)
    return problems


MAX_FILE_CHARS = 10_000_000


def parse_yaml(text: str, label: str, path: tuple = ()) -> Any:
    """Safe-load one YAML document; refused tags and duplicate keys are reported with their field
    path (`path` is where the text goes) before anything is constructed."""
    if len(text) > MAX_FILE_CHARS:
        raise ScenarioError(
            f"{label}: {len(text):,} characters; a scenario or sweep file is at most {MAX_FILE_CHARS:,}"
        )
    loader = None
    try:
        loader = _Loader(text)  # refuses control characters (YAML's printable set)
        node = loader.get_single_node()
        if node is None:
            return None
        problems = _check_nodes(node, path, set())
        if problems:
            scenario_error([f"{label}: {p}" for p in problems])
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


def scenario_error(lines: list[str]) -> typing.NoReturn:
    err = ScenarioError("\n".join(lines))
    err.problems = lines  # one line per problem
    raise err from None
