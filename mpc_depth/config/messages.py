"""Error messages of scenario and sweep files: each problem as `FILE: field.path: what was expected
(got VALUE)`, with hints (did you mean ...) and the value shown as the user wrote it."""

from __future__ import annotations

import difflib
import math
import re
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

RULE = "scenario_rule"  # pydantic error type of the cross-field rules below


def make_problem(loc: tuple, message: str, value: Any) -> InitErrorDetails:
    return InitErrorDetails(type=PydanticCustomError(RULE, "{msg}", {"msg": message}), loc=loc, input=value)


def raise_problems(problems: list[InitErrorDetails], title: str = "Scenario") -> None:
    """Raise the problems as a ValidationError; pydantic prefixes the locations with the field's."""
    if problems:
        raise ValidationError.from_exception_data(title, problems)


def relocate(exc: ValidationError, prefix: tuple) -> list[InitErrorDetails]:
    """The line errors of `exc` below `prefix`, keeping type, context and input."""
    out = []
    for err in exc.errors(include_url=False):
        ctx = dict(err.get("ctx") or {})
        ctx["msg"] = err["msg"]
        out.append(
            InitErrorDetails(
                type=PydanticCustomError(err["type"], "{msg}", ctx),
                loc=prefix + tuple(err["loc"]),
                input=err.get("input"),
            )
        )
    return out


def fmt_num(x: float) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


# --------------------------------------------------------------------------------------------
# Error messages


def did_you_mean(word: Any, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def kind_of(value: Any) -> str:
    names = {
        list: "a list",
        tuple: "a list",
        dict: "a mapping",
        str: "text",
        bool: "a boolean",
        int: "a number",
        float: "a number",
        type(None): "nothing (null)",
    }
    return names.get(type(value), f"a {type(value).__name__}")


def shown(value: Any, limit: int = 60) -> str:
    """A value as the user would write it in YAML, shortened."""

    budget = [limit + 1]  # characters still wanted: stop expanding (aliases can nest or loop) past it

    def fmt(v: Any, depth: int = 0) -> str:
        if budget[0] <= 0 or depth > 20:
            return "..."
        out = _fmt_one(v, depth)
        budget[0] -= len(out)
        return out

    def _fmt_one(v: Any, depth: int) -> str:
        if v is None:
            return "null"
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            if math.isnan(v):
                return ".nan"
            if math.isinf(v):
                return ".inf" if v > 0 else "-.inf"
            return repr(v)
        if isinstance(v, str):
            return repr(v)
        if isinstance(v, Mapping):
            parts = []
            for k, x in v.items():
                if budget[0] <= 0:
                    parts.append("...")
                    break
                parts.append(f"{k}: {fmt(x, depth + 1)}")
            return "{" + ", ".join(parts) + "}"
        if isinstance(v, (list, tuple, set, frozenset)):
            parts = []
            for x in v:
                if budget[0] <= 0:
                    parts.append("...")
                    break
                parts.append(fmt(x, depth + 1))
            return "[" + ", ".join(parts) + "]"
        return repr(v)

    text = fmt(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def display_path(segments: Iterable[Any]) -> str:
    out = ""
    for s in segments:
        if isinstance(s, int):
            out += f"[{s}]"
        else:
            out += ("." if out else "") + str(s)
    return out


def _unwrap(tp: Any) -> Any:
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in _UNIONS:
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) == 1:
                tp = args[0]
            else:
                return tp
        else:
            return tp


_UNIONS = (Union, types.UnionType)  # Union[A, B] and A | B


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _tag_map(tp: Any) -> dict[str, type[BaseModel]] | None:
    """{kind: class} if `tp` is a union of models told apart by a `kind` tag."""
    args = typing.get_args(tp) if typing.get_origin(tp) in _UNIONS else ()
    if args and all(_is_model(a) and "kind" in a.model_fields for a in args):
        return {typing.get_args(a.model_fields["kind"].annotation)[0]: a for a in args}
    return None


def _child(tp: Any) -> Any:
    """The type of the elements one loc step below `tp` (list item, dict value, tuple item)."""
    tp = _unwrap(tp)
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is dict:
        return args[1] if len(args) == 2 else Any
    if origin in (list, tuple, set, frozenset) and args:
        return args[0]
    return Any


class _Where:
    """What an error's loc points at: the display segments, the model holding the last named
    field, that field's annotation, and the reference kind on the way."""

    def __init__(self, loc: tuple, root: type[BaseModel], variant: type[BaseModel]) -> None:
        self.segments: list[Any] = []
        self.model: type[BaseModel] | None = None
        self.annotation: Any = None
        self.kind: str | None = None
        self.kind_of: str | None = None  # the field whose kind it is (reference, current)
        self.is_union = False
        self.key_error = False
        tp: Any = root
        for el in loc:
            tp = _unwrap(tp)
            tags = _tag_map(tp)
            if tags is not None and el in tags:  # the kind tag pydantic puts in the loc
                self.kind, tp = el, tags[el]
                self.kind_of = str(self.segments[-1]) if self.segments else None
                continue
            if el == "[key]":  # the key itself is wrong, not its value
                self.key_error = True
                continue
            is_dict = typing.get_origin(tp) is dict
            self.segments.append(str(el) if is_dict else el)
            if _is_model(tp):
                self.model = tp
                field = tp.model_fields.get(el) if isinstance(el, str) else None
                self.annotation = field.annotation if field else None
                if tp is root and el == "compare":  # variants are controller overrides
                    tp = dict[str, variant]  # type: ignore[valid-type]  # a model class given at run time
                else:
                    tp = self.annotation if field else Any
            elif tags is not None:  # a rule's loc below the reference, without the tag
                tp = Any
            else:
                tp = _child(tp)
        self.is_union = _tag_map(_unwrap(tp)) is not None
        self.target = tp

    @property
    def path(self) -> str:
        return display_path(self.segments)


def _bound(ctx: dict, key: str) -> str:
    return fmt_num(ctx[key]) if key in ctx else "?"


_TYPE_WORDS = {
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "int_type": "expected a whole number",
    "int_parsing": "expected a whole number",
    "int_from_float": "expected a whole number",
    "bool_type": "expected true or false",
    "bool_parsing": "expected true or false",
    "string_type": "expected text (a string)",
    "list_type": "expected a list",
    "tuple_type": "expected a list",
    "dict_type": "expected a mapping",
    "model_type": "expected a mapping of fields",
    "model_attributes_type": "expected a mapping of fields",
    "finite_number": "must be a finite number, not NaN or infinity",
}


def format_errors(exc: ValidationError, root: type[BaseModel], variant: type[BaseModel]) -> list[tuple[tuple, str]]:
    """(segments, 'field.path: message (got VALUE)') for every line error of `exc`, raised by validating
    `root` (the Scenario), whose `compare` maps variant names to `variant` models (ControllerSettings)."""
    return [_error_line(err, root, variant) for err in exc.errors(include_url=False)]


def _error_line(err: Any, root: type[BaseModel], variant: type[BaseModel]) -> tuple[tuple, str]:
    """One pydantic line error as (segments, 'field.path: message (got VALUE)')."""
    where = _Where(tuple(err["loc"]), root, variant)
    segments = list(where.segments)
    msg, value, show_value = _message(err, where, segments)
    if where.key_error:
        msg = "key " + (msg.replace("expected", "must be", 1) if msg.startswith("expected") else msg)
    got = f" (got {shown(value)})" if show_value else ""
    path = display_path(segments)
    return tuple(segments), f"{path}: {msg}{got}" if path else f"{msg}{got}"


def _message(err: Any, where: _Where, segments: list) -> tuple[str, Any, bool]:
    """The message of one line error, the value to show and whether to show it; `segments` gains or
    loses the segment the message is about (a union's `kind`, a pair's item)."""
    etype, loc, ctx = err["type"], tuple(err["loc"]), dict(err.get("ctx") or {})
    value, show_value = err.get("input"), True
    if etype == "extra_forbidden":
        name = loc[-1] if loc else "?"
        allowed = list(where.model.model_fields) if where.model else []
        of_kind = f" for {where.kind_of or 'the'} kind '{where.kind}'" if where.kind else ""
        msg = f"unknown field '{name}'{of_kind}; allowed: {', '.join(allowed)}{did_you_mean(name, allowed)}"
    elif etype in ("union_tag_invalid", "union_tag_not_found"):
        tags = list(_tag_map(_unwrap(where.target)) or {})
        segments.append("kind")
        if etype == "union_tag_invalid":
            value = value.get("kind") if isinstance(value, Mapping) else value
            msg = f"unknown kind; allowed: {', '.join(tags)}{did_you_mean(value, tags)}"
        else:
            msg, show_value = f"missing 'kind'; allowed: {', '.join(tags)}", False
    elif etype == "literal_error":
        lit = _unwrap(where.annotation) if where.annotation is not None else None
        allowed = list(typing.get_args(lit)) if typing.get_origin(lit) is Literal else []
        choices = ", ".join(map(str, allowed)) if allowed else ctx.get("expected", "?")
        msg = f"must be one of: {choices}{did_you_mean(value, map(str, allowed))}"
    elif etype == "missing" and segments and isinstance(segments[-1], int):
        segments.pop()  # an item short in a (time, value) pair
        msg = "expected a pair of 2 numbers [a, b]"
    elif etype == "too_long" and ctx.get("field_type") == "Tuple":
        msg = f"expected a pair of 2 numbers [a, b], found {ctx.get('actual_length')} items"
    elif etype == "missing":
        msg, show_value = "required field missing", False
    elif etype in _TYPE_WORDS:
        msg = _TYPE_WORDS[etype]
        if etype in ("model_type", "model_attributes_type") and where.is_union:
            tags = list(_tag_map(_unwrap(where.target)) or {})
            msg = f"expected a mapping with a kind ({', '.join(tags)}) and its fields"
    else:
        msg = _limit_message(etype, ctx) or _rule_message(err, etype, ctx)
    return msg, value, show_value


def _limit_message(etype: str, ctx: dict) -> str | None:
    """The message of a bound or length error, or None for any other type."""
    if etype == "greater_than":
        return f"must be > {_bound(ctx, 'gt')}"
    if etype == "greater_than_equal":
        return f"must be >= {_bound(ctx, 'ge')}"
    if etype == "less_than":
        return f"must be < {_bound(ctx, 'lt')}"
    if etype == "less_than_equal":
        return f"must be <= {_bound(ctx, 'le')}"
    if etype == "too_short":
        n = ctx.get("min_length", 1)
        return f"must have at least {n} item{'s' if n != 1 else ''}"
    if etype == "too_long":
        return f"must have at most {ctx.get('max_length')} items"
    if etype == "string_too_short":
        return "must not be empty"
    return None


def _rule_message(err: Any, etype: str, ctx: dict) -> str:
    """A cross-field rule's message (or pydantic's own), on one line, without pydantic's prefixes."""
    msg = ctx.get("msg", err["msg"]) if etype == RULE else err["msg"]
    msg = re.sub(r"^(Value error|Assertion failed), ", "", msg)
    return msg.split("\n")[0].split(" For further information visit")[0]
