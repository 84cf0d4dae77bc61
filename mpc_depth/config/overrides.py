"""`--set FIELD=VALUE` overrides applied to a raw scenario mapping (a copy; the original is kept)."""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping
from typing import Any

from mpc_depth.config.messages import kind_of, shown
from mpc_depth.config.safe_yaml import parse_yaml
from mpc_depth.errors import ScenarioError

# --------------------------------------------------------------------------------------------
# Overrides


def as_list(overrides: Any) -> list[Any]:
    if overrides is None:
        return []
    if isinstance(overrides, str):
        return [overrides]
    if isinstance(overrides, Mapping):
        return list(overrides.items())
    return list(overrides)


def split_path(override: str) -> tuple[list[str], str]:
    if "=" not in override:
        raise ScenarioError(f"override '{override}': expected FIELD=VALUE, e.g. controller.beta=0.002")
    path, value = override.split("=", 1)
    segments = path.strip().split(".")
    if not path.strip():
        raise ScenarioError(
            f"override '{override}': the field before '=' is empty; expected FIELD=VALUE, e.g. controller.beta=0.002"
        )
    if any(not s.strip() for s in segments):
        raise ScenarioError(f"override '{override}': empty name in the field path '{path.strip()}'")
    return [s.strip() for s in segments], value


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[Any]) -> dict[str, Any]:
    """A deep copy of `data` with the overrides applied, in order.

    Each override is a string `FIELD=VALUE` (dotted path, VALUE parsed as YAML: `0.002` a float,
    `true` a bool, `[1, 2]` a list, `osqp` a string) or a `(path, value)` pair whose value is used
    as is; a mapping {path: value} is taken as such pairs. Missing mappings on the path are created
    (an unknown field is then reported by validation); digits index into lists. Setting `noise.std`
    drops `noise.dbw` and vice versa."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"overrides apply to a mapping of fields, found {kind_of(data)}")
    out = copy.deepcopy(dict(data))
    for override in as_list(overrides):
        if isinstance(override, str):
            segments, text = split_path(override)
            value = parse_yaml(text, f"override '{override}'", tuple(segments))
            name = override
        else:
            try:
                path, value = override
            except (TypeError, ValueError):
                raise ScenarioError(f"override {override!r}: expected 'FIELD=VALUE' or a (field, value) pair") from None
            name = f"{path}={value!r}"
            segments, _ = split_path(f"{path}=")
        _set_path(out, segments, value, name)
    return out


def _set_path(data: dict[str, Any], segments: list[str], value: Any, name: str) -> None:
    node: Any = data
    for i, seg in enumerate(segments[:-1]):
        if isinstance(node, dict):
            if node.get(seg) is None:
                node[seg] = {}
            node = node[seg]
        elif isinstance(node, list) and seg.isdigit() and int(seg) < len(node):
            node = node[int(seg)]
        else:
            raise ScenarioError(
                f"override '{name}': cannot go into '{'.'.join(segments[:i])}': it is {shown(node)}, not a mapping"
            )
        if not isinstance(node, (dict, list)):
            raise ScenarioError(
                f"override '{name}': cannot set a field inside '{'.'.join(segments[: i + 1])}': "
                f"it is {shown(node)}, not a mapping"
            )
    last = segments[-1]
    if isinstance(node, dict):
        node[last] = value
        if segments in (["noise", "std"], ["noise", "dbw"]):  # switch the noise kind
            node.pop("dbw" if last == "std" else "std", None)
    elif isinstance(node, list) and last.isdigit() and int(last) < len(node):
        node[int(last)] = value
    else:
        raise ScenarioError(
            f"override '{name}': '{'.'.join(segments[:-1])}' is a list of {len(node)} items; "
            f"use an index 0..{len(node) - 1} or set the whole list"
        )


def override_hint(segments: tuple, hints: list[tuple[list[str], str]]) -> str:
    """' (from override X)' when an error is at, inside or above a field set by an override."""
    segs = [str(s) for s in segments]
    for path, text in reversed(hints):
        n = min(len(path), len(segs))
        if n and path[:n] == segs[:n]:
            return f" (from override '{text}')"
    return ""
