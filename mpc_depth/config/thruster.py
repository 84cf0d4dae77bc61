"""The scenario's `power.thruster:` section: what a thrust costs in watts, and what the thrusters can do.

Three models of one thruster's electrical power P₁(T) at zero advance speed (T ≥ 0 forward, the
reverse side by |T|):

- `momentum` (the default): actuator-disc theory, P₁ = |T|^1.5 / (η sqrt(2ρA)) (`density`,
  `disc_area`, `efficiency`), reverse thrust priced by `power.reverse_efficiency_ratio`;
- `power_law`: P₁ = c_forward·T^exponent forward, c_reverse·|T|^exponent reverse (W, T in N;
  exponent > 1, default 1.5);
- `table`: measured (thrust N, power W) points, forward and reverse, as YAML lists `forward:` and
  `reverse:` (thrust magnitudes increasing, (0, 0) implied), or a CSV file beside the scenario,
  `csv: FILE`, whose header names the units (`thrust_n` or `thrust_kgf`, and `power_w`) and whose
  signed thrust (negative: reverse) increases down the file. The CSV is read when the scenario is;
  its points become `forward` and `reverse`, and `source` keeps the file's name.

Common fields: `count` thrusters share the heave thrust equally (the total power is
count·P₁(T/count)); `max_forward` and `max_reverse` per thruster give the input box (count·max,
as u_max and −u_min; a table's default is its last point); `deadband` (N per thruster): a smaller
thrust is not produced; `time_constant` (s): a first-order lag from the command to the thrust, in
the plant only; `orientation`: which way forward thrust pushes the vehicle, `down` (+u, the default)
or `up`. `preset: t200-16v` (or t200-12v, t200-20v) fills a T200 table from Blue Robotics' bollard
data (package data in `config/thrusters/`, cited there); a field given beside it overrides it.

The bad maps are refused with the file and the field named: a thrust that does not increase, a
negative power, a power other than 0 at zero thrust, fewer than 2 points on a side, a missing CSV,
and a CSV whose units cannot be told apart.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import re
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import (
    Field,
    SerializerFunctionWrapHandler,
    ValidationInfo,
    model_serializer,
    model_validator,
)
from pydantic_core import InitErrorDetails

from mpc_depth.config.messages import did_you_mean, fmt_num, make_problem, raise_problems
from mpc_depth.config.types import Float, Frozen, Int, Pair, Text

THRUSTER_MODELS = ("momentum", "power_law", "table")
MOMENTUM_FIELDS = ("density", "disc_area", "efficiency")
POWER_LAW_FIELDS = ("c_forward", "c_reverse", "exponent")
TABLE_FIELDS = ("forward", "reverse", "csv", "source")
MODEL_FIELDS = {"momentum": MOMENTUM_FIELDS, "power_law": POWER_LAW_FIELDS, "table": TABLE_FIELDS}
# the fields beyond the 0.1 section (density, disc_area, efficiency, count): left out of the dump while
# at their defaults, so that a scenario without them dumps as it did
NEW_FIELDS = (
    "preset",
    "model",
    "c_forward",
    "c_reverse",
    "exponent",
    "forward",
    "reverse",
    "csv",
    "source",
    "max_forward",
    "max_reverse",
    "deadband",
    "time_constant",
    "orientation",
)
G0 = 9.80665  # m/s², standard gravity: kgf to N
MAX_EXPONENT = 4.0
MIN_POINTS = 2  # points of non-zero thrust a table's side needs
POWER_FALL = 0.05  # a side's power may fall this share of its largest power as thrust rises (measurement noise)
_PACKAGE, _FOLDER = "mpc_depth.config", "thrusters"
# a CSV header's column: its quantity and its unit, e.g. "thrust_n", "Force (Kg f)", "power_w", "Power (W)"
_COLUMN = re.compile(r"^\s*(thrust|force|power)\s*[_ (\[]*\s*([a-z ]*?)\s*[)\]]?\s*$", re.IGNORECASE)
_UNITS = {"thrust": {"n": 1.0, "kgf": G0, "kg f": G0}, "power": {"w": 1.0}}


class ThrusterSpec(Frozen):
    """One thruster's power map and limits, and how many share the heave thrust (module docstring).
    Defaults: momentum theory in sea water, one 100 mm propeller, η = 0.5, no limits of its own."""

    preset: Text | None = None
    model: Literal["momentum", "power_law", "table"] = "momentum"
    # momentum
    density: Float = Field(1025.0, gt=0, description="kg/m^3 (sea water)")
    disc_area: Float = Field(math.pi * 0.05**2, gt=0, description="m^2 per thruster (a 100 mm propeller)")
    efficiency: Float = Field(0.5, gt=0, le=1, description="ideal induced power / electrical power")
    count: Int = Field(1, ge=1, le=64, description="thrusters sharing the heave thrust equally")
    # power_law
    c_forward: Float | None = Field(None, gt=0, description="W per N^exponent, forward thrust")
    c_reverse: Float | None = Field(None, gt=0, description="W per N^exponent, reverse thrust")
    exponent: Float = Field(1.5, gt=1, le=MAX_EXPONENT, description="P = c |T|^exponent (momentum theory: 1.5)")
    # table
    forward: list[Pair] | None = Field(None, description="(thrust N, power W) points, thrust increasing")
    reverse: list[Pair] | None = Field(None, description="(|thrust| N, power W) points, |thrust| increasing")
    csv: Text | None = Field(None, description="a CSV of signed thrust and power beside the scenario")
    source: Text | None = Field(None, description="where the table comes from (the CSV's name, a citation)")
    # common
    max_forward: Float | None = Field(None, gt=0, description="N per thruster; a table's default: its last point")
    max_reverse: Float | None = Field(None, ge=0, description="N per thruster (magnitude)")
    deadband: Float = Field(0.0, ge=0, description="N per thruster: a smaller thrust is not produced")
    time_constant: Float | None = Field(None, gt=0, description="s: first-order lag from command to thrust")
    orientation: Literal["down", "up"] = "down"

    @model_validator(mode="before")
    @classmethod
    def _filled(cls, data: Any, info: ValidationInfo) -> Any:
        """The preset's fields under the ones given, and a CSV table read into forward and reverse."""
        if not isinstance(data, dict):
            return data
        if data.get("preset") is not None:
            _preset_model(data)
            data = {**_preset_fields(data["preset"]), **data}
        if "model" not in data:  # the fields say which model: a table's points, a power law's coefficients
            if any(data.get(f) is not None for f in TABLE_FIELDS):
                data = {**data, "model": "table"}
            elif any(data.get(f) is not None for f in ("c_forward", "c_reverse")):
                data = {**data, "model": "power_law"}
        if data.get("csv") is not None:
            data = _with_csv(data, info.context or {})
        return data

    @model_validator(mode="after")
    def _model_rules(self) -> ThrusterSpec:
        raise_problems(_model_problems(self))
        return self

    @model_serializer(mode="wrap")
    def _new_fields_unsaid(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """The fields added with the power maps are left out while at their defaults (a scenario
        without them dumps as before); a table read from a CSV dumps as its points (csv dropped)."""
        data = handler(self)
        defaults = type(self).model_fields
        for name in NEW_FIELDS:
            if name in data and (name == "csv" or data[name] == defaults[name].get_default()):
                del data[name]
        if self.model == "momentum" or "model" not in data:
            return data
        return {k: v for k, v in data.items() if k not in _foreign(self.model)}

    # -- derived -------------------------------------------------------------------------------

    def limits(self) -> tuple[float | None, float | None]:
        """(the largest forward thrust, the largest reverse thrust) per thruster, N: the fields, or a
        table's last points; None where neither gives one."""
        fwd, rev = self.max_forward, self.max_reverse
        if self.model == "table":
            fwd = fwd if fwd is not None else self.forward[-1][0]  # type: ignore[index]  # checked
            rev = rev if rev is not None else self.reverse[-1][0]  # type: ignore[index]
        return fwd, rev

    def box(self) -> tuple[float | None, float | None]:
        """(u_min, u_max) of the vehicle's heave input from the limits: count × the limit per thruster,
        forward thrust pushing down (+u) or up (orientation); None where no limit is given."""
        fwd, rev = self.limits()
        down, up = (fwd, rev) if self.orientation == "down" else (rev, fwd)
        return (None if up is None else -self.count * up, None if down is None else self.count * down)

    @property
    def plant_effects(self) -> bool:
        """Whether the plant sees the thruster (a dead band or a lag), not only the metrics and cost."""
        return self.deadband > 0.0 or self.time_constant is not None


def _preset_model(data: dict) -> None:
    """A preset is a measured table: a `model` other than table beside it would drop the table (and
    the limits it gives) without a word, so it is refused."""
    model = data.get("model")
    if model is not None and model != "table":
        raise_problems(
            [
                make_problem(
                    ("model",),
                    f"thruster preset {data['preset']!r} is a measured table (model table); model {model} beside it "
                    "would discard the table: leave out the preset, or the model",
                    model,
                )
            ]
        )


def _deadband_problems(spec: ThrusterSpec) -> list[InitErrorDetails]:
    """A dead band as wide as every limit the thruster has lets no thrust through at all."""
    limits = [v for v in spec.limits() if v is not None and v > 0]
    if spec.deadband > 0 and limits and spec.deadband >= max(limits):
        return [
            make_problem(
                ("deadband",),
                f"the dead band ({fmt_num(spec.deadband)} N a thruster) reaches the thruster's largest thrust "
                f"({fmt_num(max(limits))} N): no thrust would ever be produced",
                spec.deadband,
            )
        ]
    return []


def _foreign(model: str) -> set[str]:
    return {f for other, fields in MODEL_FIELDS.items() if other != model for f in fields}


def _model_problems(spec: ThrusterSpec) -> list[InitErrorDetails]:
    given = spec.model_fields_set
    problems = []
    for name in sorted(_foreign(spec.model) & given):
        if spec.preset is not None and name in _preset_fields(spec.preset):
            continue
        owner = next(m for m, fields in MODEL_FIELDS.items() if name in fields)
        problems.append(
            make_problem(
                (name,),
                f"is a field of thruster model {owner}, not of model {spec.model} (model {spec.model} takes "
                f"{', '.join(MODEL_FIELDS[spec.model])})",
                getattr(spec, name),
            )
        )
    if spec.model == "power_law":
        for name in ("c_forward", "c_reverse"):
            if getattr(spec, name) is None:
                problems.append(
                    make_problem((name,), "model power_law needs c_forward and c_reverse (W per N^exponent)", None)
                )
    if spec.model == "table":
        problems += _table_problems(spec)
    if not problems:
        problems += _deadband_problems(spec)
    return problems


def _table_problems(spec: ThrusterSpec) -> list[InitErrorDetails]:
    where = f"{spec.source}: " if spec.csv is not None and spec.source else ""
    problems = []
    for side in ("forward", "reverse"):
        points = getattr(spec, side)
        if points is None:
            problems.append(
                make_problem(
                    (side,), "model table needs forward and reverse points [[thrust N, power W], ...], or csv", None
                )
            )
            continue
        problems += side_problems(points, side, where)
    if problems:
        return problems
    for side, limit in (("forward", spec.max_forward), ("reverse", spec.max_reverse)):
        top = getattr(spec, side)[-1][0]
        if limit is not None and limit > top * (1 + 1e-12):
            problems.append(
                make_problem(
                    (f"max_{side}",),
                    f"beyond the table's largest {side} thrust ({fmt_num(top)} N): the map cannot price it",
                    limit,
                )
            )
    return problems


def side_problems(points: list, side: str, where: str = "", loc: tuple | None = None) -> list[InitErrorDetails]:
    """One side's points: at least MIN_POINTS of non-zero thrust, thrust magnitudes ≥ 0 and strictly
    increasing, powers ≥ 0 and 0 at zero thrust ((0, 0) is implied when not given)."""
    loc = (side,) if loc is None else loc
    nonzero = sum(1 for t, _ in points if t != 0)
    if nonzero < MIN_POINTS:
        return [
            make_problem(
                loc,
                f"{where}{side}: a table needs at least {MIN_POINTS} points of non-zero thrust, found {nonzero}",
                points,
            )
        ]
    problems = []
    for i, (t, p) in enumerate(points):
        if t < 0:
            problems.append(
                make_problem(
                    loc + (i, 0), f"{where}{side} thrust is a magnitude (N, >= 0); the side says the direction", t
                )
            )
        if p < 0:
            problems.append(make_problem(loc + (i, 1), f"{where}{side}: power must be >= 0 W", p))
        if t == 0 and p != 0:
            problems.append(make_problem(loc + (i, 1), f"{where}{side}: the power at zero thrust must be 0 W", p))
        if i and not t > points[i - 1][0]:
            problems.append(
                make_problem(
                    loc + (i, 0),
                    f"{where}{side} thrust must increase strictly: {fmt_num(t)} N follows {fmt_num(points[i - 1][0])} N",
                    t,
                )
            )
    return problems or _falling_power(points, side, where, loc)


def _falling_power(points: list, side: str, where: str, loc: tuple) -> list[InitErrorDetails]:
    """A side whose power falls, as its thrust rises, by more than POWER_FALL of its largest power
    below a power measured at a smaller thrust: more thrust for less power is no thruster's (columns
    swapped or reversed, a typing slip); the bollard data's last points dip by a few tenths of a
    percent, which is kept as measured."""
    top = max(p for _, p in points)
    peak_t, peak = 0.0, 0.0
    for i, (t, p) in enumerate(points):
        if p > peak:
            peak_t, peak = t, p
        elif peak - p > POWER_FALL * top:
            return [
                make_problem(
                    loc + (i, 1),
                    f"{where}{side}: power falls from {fmt_num(peak)} W at {fmt_num(peak_t)} N to {fmt_num(p)} W at "
                    f"{fmt_num(t)} N; a thruster's power rises with its thrust (a fall of up to "
                    f"{100 * POWER_FALL:g} % of the side's largest power is taken as measurement noise)",
                    p,
                )
            ]
    return []


# -- presets -------------------------------------------------------------------------------------


@functools.cache
def _catalogue() -> dict:
    text = resources.files(_PACKAGE).joinpath(_FOLDER, "thrusters.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)


def preset_names() -> list[str]:
    return sorted(_catalogue()["presets"])


def citation() -> str:
    """The shipped tables' source (Blue Robotics' bollard data)."""
    return str(_catalogue()["citation"])


def preset_info(name: str) -> dict:
    """A thruster preset's title, figures and fields (its table's points, limits and dead band)."""
    entry = _catalogue()["presets"][name]
    return {"name": name, "title": entry["title"], "figures": dict(entry["figures"]), **_preset_fields(name)}


@functools.cache
def _preset_table(name: str) -> tuple[tuple, tuple]:
    entry = _catalogue()["presets"][name]
    text = resources.files(_PACKAGE).joinpath(_FOLDER, entry["csv"]).read_text(encoding="utf-8")
    forward, reverse, problems = parse_table_csv(text, entry["csv"])
    if problems:  # package data: a broken file is a packaging error, said in full
        raise ValueError(f"thruster preset {name}: {'; '.join(problems)}")
    return tuple(map(tuple, forward)), tuple(map(tuple, reverse))


def _preset_fields(name: Any) -> dict:
    if not isinstance(name, str) or name not in _catalogue()["presets"]:
        names = preset_names()
        raise_problems(
            [
                make_problem(
                    ("preset",),
                    f"unknown thruster preset {name!r}; presets: {', '.join(names)}{did_you_mean(name, names)}",
                    name,
                )
            ]
        )
    entry = _catalogue()["presets"][name]
    forward, reverse = _preset_table(name)
    return {
        "model": "table",
        "forward": [list(p) for p in forward],
        "reverse": [list(p) for p in reverse],
        "source": f"{entry['title']}: {citation()}",
        "deadband": float(entry["deadband"]),
    }


# -- CSV tables ----------------------------------------------------------------------------------


def _with_csv(data: dict, context: dict) -> dict:
    """data with the CSV's points as forward and reverse, its name as source; problems name the file."""
    name = data["csv"]
    if not isinstance(name, str):
        return data  # the field's own type error says so
    for side in ("forward", "reverse"):
        if data.get(side) is not None:
            raise_problems(
                [make_problem((side,), f"give the table as csv ({name}) or as forward/reverse points, not both", "…")]
            )
    base = context.get("base_dir")
    path = Path(name).expanduser()
    if not path.is_absolute() and base is not None:
        path = Path(base) / path
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        where = f" (looked in {path.parent})" if base is not None else ""
        raise_problems([make_problem(("csv",), f"no such file: {name}{where}", name)])
    except (OSError, UnicodeDecodeError) as exc:
        raise_problems([make_problem(("csv",), f"cannot read {name}: {exc}", name)])
    forward, reverse, problems = parse_table_csv(text, name)
    if problems:
        raise_problems([make_problem(("csv",), p, name) for p in problems])
    return {**data, "forward": forward, "reverse": reverse, "source": data.get("source") or name}


def _column_unit(header: str) -> tuple[str, float] | None:
    """(quantity, factor to N or W) of a header cell, or None when it names no known unit."""
    m = _COLUMN.match(header)
    if not m:
        return None
    quantity = "thrust" if m.group(1).lower() in ("thrust", "force") else "power"
    unit = m.group(2).strip().lower()
    factor = _UNITS[quantity].get(unit)
    return None if factor is None else (quantity, factor)


def parse_table_csv(text: str, name: str) -> tuple[list[list[float]], list[list[float]], list[str]]:
    """(forward points, reverse points as magnitudes, problems) of a CSV table: `#` lines are comments;
    the header names a thrust column with its unit (thrust_n, thrust_kgf, or `Force (Kg f)` as Blue
    Robotics writes it) and a power column (power_w); other columns are ignored. Thrust is signed
    (negative: reverse) and increases strictly down the file; (0, 0) is implied."""
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        return [], [], [f"{name}: no header and no rows (expected a header such as thrust_n,power_w)"]
    rows = list(csv.reader(io.StringIO("\n".join(lines))))
    header = [h.strip() for h in rows[0]]
    columns: dict[str, list[tuple[int, float]]] = {"thrust": [], "power": []}
    for j, h in enumerate(header):
        found = _column_unit(h)
        if found is not None:
            columns[found[0]].append((j, found[1]))
    named = [h for h in header if re.match(r"^\s*(thrust|force|power)", h, re.IGNORECASE)]
    if len(columns["thrust"]) != 1 or len(columns["power"]) != 1:
        return (
            [],
            [],
            [
                f"{name}: the units cannot be told apart from the header {named or header}: name one thrust "
                "column with its unit (thrust_n or thrust_kgf) and one power column in watts (power_w)"
            ],
        )
    (jt, kt), (jp, kp) = columns["thrust"][0], columns["power"][0]
    points: list[tuple[float, float, int]] = []
    for i, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        try:
            t, p = float(row[jt]) * kt, float(row[jp]) * kp
        except (IndexError, ValueError):
            return [], [], [f"{name}: row {i}: expected numbers in columns {header[jt]} and {header[jp]}, found {row}"]
        if not (math.isfinite(t) and math.isfinite(p)):
            return [], [], [f"{name}: row {i}: thrust and power must be finite numbers, found {row}"]
        points.append((t, p, i))
    problems = []
    for (t0, _, _), (t1, _, i) in zip(points, points[1:]):
        if not t1 > t0:
            problems.append(
                f"{name}: row {i}: thrust must increase strictly down the file (signed, negative: reverse): "
                f"{fmt_num(t1)} N follows {fmt_num(t0)} N"
            )
    for t, p, i in points:
        if p < 0:
            problems.append(f"{name}: row {i}: power must be >= 0 W, found {fmt_num(p)}")
        if t == 0 and p != 0:
            problems.append(f"{name}: row {i}: the power at zero thrust must be 0 W, found {fmt_num(p)}")
    forward = [[t, p] for t, p, _ in points if t > 0]
    reverse = [[-t, p] for t, p, _ in reversed(points) if t < 0]
    for side, pts in (("forward", forward), ("reverse", reverse)):
        if len(pts) < MIN_POINTS and not problems:
            problems.append(
                f"{name}: {side}: a table needs at least {MIN_POINTS} points of non-zero thrust, found {len(pts)}"
            )
    return forward, reverse, problems
