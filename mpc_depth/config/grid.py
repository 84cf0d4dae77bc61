"""The one range grammar of grid axes, for `sweep --grid`, sweep files and `stability --alpha/--beta`:
a list of values, {linspace: [a, b, n]}, {logspace: [a, b, n]}, a list mixing them, or text
`a:b:n`, `log:a:b:n` or `v1,v2,...`."""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from mpc_depth.errors import MpcDepthError, ScenarioError

MAX_ROWS = 5_000_000  # rows of one sweep (cells × seeds); each row is kept in memory at the end


def parse_axis(spec: Any, where: str) -> list:
    """A grid axis: a list of values, {linspace: [a, b, n]}, {logspace: [a, b, n]} (10^a … 10^b),
    a list mixing values and such ranges (`[0, {logspace: [-5, -2, 19]}]`), or text `a:b:n`
    (linspace), `log:a:b:n` (logspace), `v1,v2,...`, or a single value."""
    if isinstance(spec, str):
        return _parse_axis_text(spec, where)
    if isinstance(spec, dict):
        if len(spec) != 1 or next(iter(spec)) not in ("linspace", "logspace"):
            raise ScenarioError(
                f"{where}: expected a list of values, {{linspace: [a, b, n]}} or {{logspace: [a, b, n]}}; found {spec!r}"
            )
        kind, args = next(iter(spec.items()))
        if not (isinstance(args, list) and len(args) == 3):
            raise ScenarioError(f"{where}.{kind}: expected [start, stop, count]; found {args!r}")
        return _space(kind, args[0], args[1], args[2], where=f"{where}.{kind}")
    if isinstance(spec, list):
        if not spec:
            raise ScenarioError(f"{where}: empty list of values; give at least one")
        values = []
        for i, item in enumerate(spec):
            values += parse_axis(item, f"{where}[{i}]") if isinstance(item, dict) else [item]
        return values
    return [spec]


def _space(kind: str, a, b, n, where: str) -> list[float]:
    for v, what in ((a, "start"), (b, "stop")):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ScenarioError(f"{where}: {what} must be a finite number; found {v!r}")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ScenarioError(f"{where}: count must be a whole number >= 1 (an empty range has no cells); found {n!r}")
    if n > MAX_ROWS:
        from mpc_depth.errors import ProblemTooLargeError

        raise ProblemTooLargeError(f"{where}: {n:,} values; a sweep holds at most {MAX_ROWS:,} rows")
    if kind == "logspace":
        _log_bounds(a, b, f"{where}: {{logspace: [{a!r}, {b!r}, {n!r}]}}")
    values = np.linspace(a, b, n) if kind == "linspace" else np.logspace(a, b, n)
    return [float(v) for v in values]


LOG_LIMIT = 300  # |exponent| of a logspace's ends: 10^±300 is inside a float's range, 10^400 is not


def _log_bounds(start: float, stop: float, what: str) -> None:
    """Refuse a logspace whose 10^end is not a finite (or is a vanishing) float, before numpy makes it."""
    for v in (start, stop):
        if abs(v) > LOG_LIMIT:
            raise ScenarioError(f"{what}: 10^{v:g} is outside the numbers a float holds; ends within ±{LOG_LIMIT}")


RANGE_HELP = (
    "expected START:STOP:COUNT (e.g. 0.01:0.5:50), log:START:STOP:COUNT (10^START … 10^STOP), "
    "a single number, or a comma list of these (e.g. 0,1e-4,0.05 or 0,log:-5:-2:10)"
)


def _number(text: str, whole: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{text.strip()!r} in {whole!r} is not a number; {RANGE_HELP}") from None
    if not math.isfinite(value):
        raise ValueError(f"{text.strip()!r} in {whole!r} is not a finite number; {RANGE_HELP}")
    return value


def parse_range(text: str) -> np.ndarray:
    """Numbers from text: "0.01:0.5:50" -> np.linspace(0.01, 0.5, 50); "log:-5:-2:4" ->
    np.logspace(-5, -2, 4); "0.01" -> [0.01]; "0,1e-4,0.05" -> those values; "0,log:-5:-2:4" -> 0
    and the logspace. Items are separated by commas, each a number or a range, and keep their order.

    Bad text raises ValueError saying what was expected. COUNT is a whole number >= 1 (1 only when
    START == STOP); more than MAX_ROWS values in all are refused."""
    if not isinstance(text, str):
        raise ValueError(f"expected text, found {type(text).__name__}; {RANGE_HELP}")
    whole = text
    text = text.strip()
    if not text:
        raise ValueError(f"empty range; {RANGE_HELP}")
    parts = text.split(",")
    if any(not part.strip() for part in parts):
        raise ValueError(f"{whole!r} has an empty item; {RANGE_HELP}")
    values = np.concatenate([_range_item(part.strip(), whole) for part in parts])
    if values.size > MAX_ROWS:
        from mpc_depth.errors import ProblemTooLargeError

        raise ProblemTooLargeError(f"{whole!r}: {values.size:,} values; a sweep holds at most {MAX_ROWS:,} rows")
    return values


def _range_item(text: str, whole: str) -> np.ndarray:
    log = text.lower().startswith("log:")
    if log:
        text = text[4:]
    if ":" not in text and not log:
        return np.array([_number(text, whole)])
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"{whole!r} has {len(parts)} fields separated by ':', not 3; {RANGE_HELP}")
    start, stop = _number(parts[0], whole), _number(parts[1], whole)
    count_text = parts[2].strip()
    if not re.fullmatch(r"\+?\d+", count_text):
        raise ValueError(f"COUNT {count_text!r} in {whole!r} is not a whole number; {RANGE_HELP}")
    count = int(count_text)
    if count < 1:
        raise ValueError(f"COUNT in {whole!r} must be at least 1, found {count}")
    if count == 1 and start != stop:
        raise ValueError(f"COUNT 1 in {whole!r} with START != STOP is ambiguous; give a single number")
    if count > MAX_ROWS:
        from mpc_depth.errors import ProblemTooLargeError

        raise ProblemTooLargeError(f"{whole!r}: {count:,} values; a sweep holds at most {MAX_ROWS:,} rows")
    if log:
        try:
            _log_bounds(start, stop, repr(whole))
        except ScenarioError as exc:
            raise ValueError(str(exc)) from None
        return np.logspace(start, stop, count)
    return np.linspace(start, stop, count)


def _is_range(item: str) -> bool:
    return ":" in item and not item.startswith("qpsolvers:")


def _parse_axis_text(text: str, where: str) -> list:
    """A text axis: comma-separated items, each a range of numbers (parse_range's: a:b:n,
    log:a:b:n) or a value of any kind read as YAML (`closed,daqp,qpsolvers:osqp`, `true,false`,
    `0,log:-5:-2:4`)."""
    from mpc_depth.config import parse_value

    items = [item.strip() for item in text.split(",")]
    if len(items) > 1 and not all(items):
        raise ScenarioError(f"{where}: an empty item in {text!r}; {RANGE_HELP}")
    values: list = []
    for item in (i for i in items if i):
        if _is_range(item):
            try:
                values += [float(v) for v in parse_range(item)]
            except ValueError as exc:
                if isinstance(exc, MpcDepthError):
                    raise
                raise ScenarioError(f"{where}: {exc}") from None
        else:
            values.append(parse_value(item, where))
    if not values:
        raise ScenarioError(f"{where}: no values in {text!r}; {RANGE_HELP}")
    if len(values) > MAX_ROWS:
        from mpc_depth.errors import ProblemTooLargeError

        raise ProblemTooLargeError(f"{where}: {len(values):,} values; a sweep holds at most {MAX_ROWS:,} rows")
    return values
