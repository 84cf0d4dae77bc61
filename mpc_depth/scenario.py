"""YAML scenario file -> validated, frozen `Scenario`.

This is the only module that knows the file format. Everything downstream takes the frozen
objects defined here (plain numbers inside), never dicts.

Public entry points:

* `load_scenario(path, overrides=())`     read a file (safe YAML), apply overrides, validate
* `load_scenario_dict(path)`              read a file into its raw dict (no validation)
* `apply_overrides(data, overrides)`      a copy of `data` with `FIELD=VALUE` overrides applied
* `scenario_from_dict(data, source)`      validate a raw dict (sweeps, tests)

Every problem is raised as one `ScenarioError` whose message has one line per problem,
``FILE: field.path: what was expected (got VALUE)``; the lines are also in its `problems`.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError, PydanticKnownError

from .errors import ScenarioError

# --------------------------------------------------------------------------------------------
# Number types: ints are accepted for floats, booleans and strings never pass as numbers.


def _not_bool_or_text(kind: str):
    def check(value: Any) -> Any:
        if isinstance(value, (bool, str, bytes)):
            raise PydanticKnownError(kind)
        return value

    return check


Float = Annotated[float, Strict()]  # strict float: int and numpy floats accepted; bool/str not
Int = Annotated[int, BeforeValidator(_not_bool_or_text("int_type"))]  # numpy ints and 80.0 accepted
Bool = Annotated[bool, Strict()]
Text = Annotated[str, Strict()]
Pair = tuple[Float, Float]

SOLVERS = ("closed", "osqp", "clarabel", "daqp", "scs")
CONE_SOLVERS = ("clarabel", "scs")  # back-ends that pose the electrical cost's power cones
_QPSOLVERS_RE = re.compile(r"qpsolvers:[A-Za-z0-9_]+")
_RULE = "scenario_rule"  # pydantic error type of the cross-field rules below


def _problem(loc: tuple, message: str, value: Any) -> InitErrorDetails:
    return InitErrorDetails(type=PydanticCustomError(_RULE, "{msg}", {"msg": message}), loc=loc, input=value)


def _raise(problems: list[InitErrorDetails], title: str = "Scenario") -> None:
    """Raise the problems as a ValidationError; pydantic prefixes the locations with the field's."""
    if problems:
        raise ValidationError.from_exception_data(title, problems)


def _relocate(exc: ValidationError, prefix: tuple) -> list[InitErrorDetails]:
    """The line errors of `exc` below `prefix`, keeping type, context and input."""
    out = []
    for err in exc.errors(include_url=False):
        ctx = dict(err.get("ctx") or {})
        ctx["msg"] = err["msg"]
        out.append(InitErrorDetails(type=PydanticCustomError(err["type"], "{msg}", ctx),
                                    loc=prefix + tuple(err["loc"]), input=err.get("input")))
    return out


def _fmt_num(x: float) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


# --------------------------------------------------------------------------------------------
# The models


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class PlantSpec(_Frozen):
    """Nonlinear heave plant: mass z'' + (linear_damping + quadratic_damping*|z'|) z' = u."""

    mass: Float = Field(135.0727, gt=0, description="kg")
    linear_damping: Float = Field(214.9528, gt=0, description="N s/m")
    quadratic_damping: Float = Field(-41.8985, description="N s^2/m^2 (the paper's sign)")
    uncertainty: Float = Field(0.0, lt=1, gt=-1, description="x: plant A_c = (1 - x) design A_c")
    substeps: Int = Field(4, ge=1, le=10000, description="RK4 sub-steps per sample (4: within 3e-9 m of 40 on the paper step)")


class InitialState(_Frozen):
    depth: Float = 0.0
    velocity: Float = 0.0


def _increasing(points: list[tuple[float, float]], field: str, what: str) -> list[InitErrorDetails]:
    problems = []
    for i in range(1, len(points)):
        if not points[i][0] > points[i - 1][0]:
            problems.append(_problem(
                (field, i, 0),
                f"{what} times must be strictly increasing: {_fmt_num(points[i][0])} follows "
                f"{_fmt_num(points[i - 1][0])}", points[i][0]))
    return problems


class StepReference(_Frozen):
    kind: Literal["step"]
    levels: list[Pair] = Field(min_length=1)

    @model_validator(mode="after")
    def _times_increase(self) -> StepReference:
        _raise(_increasing(self.levels, "levels", "step"))
        return self


class SineReference(_Frozen):
    kind: Literal["sine"]
    amplitude: Float = 1.0
    period: Float = Field(200.0, gt=0)
    offset: Float = 0.0


class TriangleReference(_Frozen):
    kind: Literal["triangle"]
    low: Float = 0.0
    high: Float = 2.0
    period: Float = Field(200.0, gt=0)

    @model_validator(mode="after")
    def _low_below_high(self) -> TriangleReference:
        if not self.low < self.high:
            _raise([_problem(("high",), f"high must be greater than low ({_fmt_num(self.low)})", self.high)])
        return self


class WaypointsReference(_Frozen):
    kind: Literal["waypoints"]
    points: list[Pair] = Field(min_length=1)

    @model_validator(mode="after")
    def _times_increase(self) -> WaypointsReference:
        _raise(_increasing(self.points, "points", "waypoint"))
        return self


Reference = Annotated[
    Union[StepReference, SineReference, TriangleReference, WaypointsReference],
    Field(discriminator="kind"),
]


class NoiseSpec(_Frozen):
    """White Gaussian noise on the measured depth: `dbw` (variance 10^(dbw/10) mm^2) or `std` in m."""

    dbw: Float | None = None
    std: Float | None = Field(None, ge=0)

    @model_validator(mode="after")
    def _exactly_one(self) -> NoiseSpec:
        if (self.dbw is None) == (self.std is None):
            found = "both" if self.dbw is not None else "neither"
            _raise([_problem((), f"give exactly one of dbw (noise power, dB in mm^2) or std (metres), "
                                 f"found {found}", {"dbw": self.dbw, "std": self.std})])
        if self.dbw is not None:
            try:
                ok = math.isfinite(self.sigma)
            except OverflowError:
                ok = False
            if not ok:
                _raise([_problem(("dbw",), "too large: the noise's standard deviation overflows", self.dbw)])
        return self

    @property
    def sigma(self) -> float:
        """Standard deviation in metres."""
        if self.dbw is not None:
            return math.sqrt(10.0 ** (self.dbw / 10.0)) * 1e-3
        return float(self.std or 0.0)


def _non_finite(value: Any, loc: tuple) -> list[InitErrorDetails]:
    if isinstance(value, float) and not math.isfinite(value):
        return [_problem(loc, "must be a finite number, not NaN or infinity", value)]
    if isinstance(value, Mapping):
        return [p for k, v in value.items() for p in _non_finite(v, loc + (k,))]
    if isinstance(value, (list, tuple)):
        return [p for i, v in enumerate(value) for p in _non_finite(v, loc + (i,))]
    return []


# Defaults of the Kalman filter's process noise (see estimator.py and README for how they were chosen)
KALMAN_PROCESS_STD = 0.5  # N
KALMAN_DISTURBANCE_STD = 0.05  # N per sample
KALMAN_MIN_MEASUREMENT_STD = 1e-4  # m: the filter's floor when the scenario has no noise


def _trim_value(value: Any) -> Any:
    """u_trim: a number (N) or the word `auto`; one clear message otherwise."""
    if isinstance(value, str) and value == "auto":
        return value
    if isinstance(value, (bool, str, bytes)) or not isinstance(value, (int, float)):
        raise PydanticCustomError(_RULE, "{msg}", {"msg": "expected a number (N) or auto"})
    if not math.isfinite(value):
        raise PydanticCustomError(_RULE, "{msg}", {"msg": "must be a finite number, not NaN or infinity"})
    return value


class ControllerSettings(_Frozen):
    alpha: Float = Field(0.01, ge=0)
    beta: Float = Field(1.0e-4, ge=0)
    prediction_horizon: Int = Field(80, ge=1)
    control_horizon: Int = Field(8, ge=1)
    u_max: Float = Field(16.0, gt=0)
    solver: Text = "closed"
    solver_options: dict[Text, Any] = Field(default_factory=dict)
    state: Literal["true", "model", "measured", "kalman"] = "true"
    reference_preview: Bool = False
    on_failure: Literal["fallback", "hold", "raise"] = "fallback"
    # β‖U − u_trim‖²: the input the energy term pulls towards (N), or `auto`: the thrust that holds a
    # depth against the scenario's buoyancy offset and mean current (resolved by Scenario.variants)
    u_trim: Annotated[Union[Float, Literal["auto"]], BeforeValidator(_trim_value)] = 0.0
    # the Kalman filter of `state: kalman` (estimator.py); ignored by the other states
    kalman_process_std: Float = Field(KALMAN_PROCESS_STD, gt=0, description="N, force noise per sample through B")
    kalman_measurement_std: Float | None = Field(None, gt=0, description="m; null: the scenario's noise sigma")
    kalman_disturbance: Bool = False
    kalman_disturbance_std: Float = Field(KALMAN_DISTURBANCE_STD, gt=0, description="N per sample, random walk of d")
    # quadratic: the paper's cost; electrical: + gamma·Tc·Σ P(u) over the control horizon, P the
    # thruster power of `power:` (cost.py), posed with power cones (clarabel or scs)
    cost: Literal["quadratic", "electrical"] = "quadratic"
    gamma: Float = Field(0.0, ge=0, description="m^2 per joule: the weight on the thrusters' energy (cost: electrical)")

    @field_validator("state", mode="before")
    @classmethod
    def _unquoted_true(cls, value: Any) -> Any:
        return "true" if value is True else value  # `state: true` unquoted in YAML is a boolean

    @field_validator("solver")
    @classmethod
    def _solver_spelling(cls, value: str) -> str:
        if value in SOLVERS or _QPSOLVERS_RE.fullmatch(value):
            return value
        if value.startswith("qpsolvers:"):
            raise PydanticCustomError(_RULE, "qpsolvers: needs a solver name after the colon, e.g. qpsolvers:proxqp")
        hint = f"; did you mean '{value.lower()}'?" if value.lower() in SOLVERS else _did_you_mean(value, SOLVERS)
        raise PydanticCustomError(
            _RULE, "{msg}", {"msg": f"unknown solver '{value}'; allowed: {', '.join(SOLVERS)} or qpsolvers:NAME{hint}"})

    @field_validator("solver_options")
    @classmethod
    def _finite_options(cls, value: dict[str, Any]) -> dict[str, Any]:
        _raise(_non_finite(value, ()), "solver_options")
        return value

    @model_validator(mode="after")
    def _horizons(self) -> ControllerSettings:
        if self.control_horizon > self.prediction_horizon:
            _raise([_problem(("control_horizon",),
                             f"control_horizon (m) must not exceed prediction_horizon (p = "
                             f"{self.prediction_horizon})", self.control_horizon)])
        if self.gamma > 0 and self.cost != "electrical":
            _raise([_problem(("gamma",), "gamma weighs the thrusters' energy in the electrical cost: set "
                             "cost: electrical, or gamma: 0", self.gamma)])
        if self.cost == "electrical" and self.gamma > 0 and self.solver not in CONE_SOLVERS:
            _raise([_problem(("solver",), f"the electrical cost with gamma > 0 is a power-cone program; "
                             f"back-end '{self.solver}' poses no cones: use {' or '.join(CONE_SOLVERS)}", self.solver)])
        return self


class MetricsSpec(_Frozen):
    error_window: Pair | None = None
    steady_windows: list[Pair] = Field(default_factory=list)
    settling_band: Float = Field(0.1, gt=0, lt=1)

    @model_validator(mode="after")
    def _ordered(self) -> MetricsSpec:
        problems = []
        for loc, (start, end) in self._windows():
            if not start < end:
                problems.append(_problem(loc, "window start must be before its end", [start, end]))
        _raise(problems)
        return self

    def _windows(self) -> list[tuple[tuple, tuple[float, float]]]:
        out = [(("error_window",), self.error_window)] if self.error_window is not None else []
        return out + [(("steady_windows", i), w) for i, w in enumerate(self.steady_windows)]


class ThrusterSpec(_Frozen):
    """Momentum theory at zero advance speed: electrical power P = n (|T|/n)^1.5 / (η sqrt(2 ρ A)) for
    the heave thrust T shared by n thrusters (energy.py). Defaults: sea water, one 100 mm propeller,
    η = 0.5 (propeller figure of merit × motor × driver)."""

    density: Float = Field(1025.0, gt=0, description="kg/m^3 (sea water)")
    disc_area: Float = Field(math.pi * 0.05**2, gt=0, description="m^2 per thruster (a 100 mm propeller)")
    efficiency: Float = Field(0.5, gt=0, le=1, description="ideal induced power / electrical power")
    count: Int = Field(1, ge=1, le=64, description="thrusters sharing the heave thrust equally")


class PowerSpec(_Frozen):
    """Electrical energy of a run: every joule metric, and the electrical cost (controller.cost)."""

    thruster: ThrusterSpec = ThrusterSpec()
    hotel_load_w: Float = Field(0.0, ge=0, description="W drawn all the time (sensors, computer)")
    battery_wh: Float | None = Field(None, gt=0, description="Wh; with it, endurance_h")
    reverse_efficiency_ratio: Float = Field(1.0, gt=0, le=10, description=(
        "efficiency in reverse (negative thrust, towards smaller depth) over forward: reverse power is "
        "P/ratio; 0.7: reverse thrust costs 1/0.7 as much power"))


class ConstantCurrent(_Frozen):
    kind: Literal["constant"]
    velocity: Float = 0.0  # m/s, positive downwards (towards greater depth)


class GaussMarkovCurrent(_Frozen):
    """First-order Gauss-Markov: w = mean + x, dx = -x/τ dt + σ sqrt(2/τ) dW (stationary std σ)."""

    kind: Literal["gauss_markov"]
    mean: Float = 0.0  # m/s
    std: Float = Field(ge=0)  # m/s, stationary standard deviation
    time_constant: Float = Field(gt=0)  # s


Current = Annotated[Union[ConstantCurrent, GaussMarkovCurrent], Field(discriminator="kind")]


class WaveComponent(_Frozen):
    amplitude: Float  # N
    period: Float = Field(gt=0)  # s
    phase: Float = 0.0  # rad


class DisturbanceSpec(_Frozen):
    """Forces and currents acting on the plant only (the controller's model does not know them):

        M z'' + (d1 + d2 |z' − w|)(z' − w) = u − buoyancy + Σ a_i sin(2π t / T_i + φ_i)

    with the vertical current w (m/s, positive down) and the buoyancy offset (N, positive: the
    vehicle is buoyant and floats up, towards smaller depth)."""

    buoyancy: Float = 0.0
    current: Current = ConstantCurrent(kind="constant")
    waves: list[WaveComponent] = Field(default_factory=list)

    @property
    def active(self) -> bool:
        """Whether any disturbance acts (all at their defaults: the plant of the paper)."""
        c = self.current
        moving = c.velocity != 0.0 if isinstance(c, ConstantCurrent) else (c.mean != 0.0 or c.std != 0.0)
        return self.buoyancy != 0.0 or moving or bool(self.waves)

    @property
    def mean_current(self) -> float:
        c = self.current
        return float(c.velocity if isinstance(c, ConstantCurrent) else c.mean)


def _none_is_empty(value: Any) -> Any:
    """`compare: {energy: }` (a null variant) means a variant with no override."""
    if isinstance(value, Mapping):
        return {k: ({} if v is None else v) for k, v in value.items()}
    return value


class Scenario(_Frozen):
    name: Text = Field(min_length=1)
    description: Text = ""
    duration: Float = Field(gt=0)
    sample_time: Float = Field(gt=0)
    plant: PlantSpec = PlantSpec()
    initial: InitialState = InitialState()
    reference: Reference
    noise: NoiseSpec = NoiseSpec(std=0.0)
    seed: Int = Field(0, ge=0)
    controller: ControllerSettings = ControllerSettings()
    compare: Annotated[dict[Text, dict[Text, Any]], BeforeValidator(_none_is_empty)] = Field(
        default_factory=lambda: {"mpc": {}})
    baseline: Text | None = None
    metrics: MetricsSpec = MetricsSpec()
    disturbance: DisturbanceSpec = DisturbanceSpec()
    power: PowerSpec = PowerSpec()

    # Where the scenario was read from: set by the loaders, not a field of the file.
    _source: str | None = PrivateAttr(None)
    _base_dir: Path | None = PrivateAttr(None)
    _variants: list | None = PrivateAttr(None)  # variants() resolved once (the scenario is frozen)

    # -- cross-field rules (each runs only when the fields it needs are valid) ----------------

    @field_validator("name")
    @classmethod
    def _name_is_a_folder_name(cls, name: str) -> str:
        # the name becomes a folder name (runs/<name>-<timestamp>)
        if any(c in name for c in "/\\\x00") or name.strip(".") == "":
            raise ValueError("the name becomes a folder name: no '/', '\\' or NUL, and not '.' or '..'")
        return name

    @field_validator("sample_time")
    @classmethod
    def _whole_samples(cls, sample_time: float, info: ValidationInfo) -> float:
        duration = info.data.get("duration")
        if duration is None:
            return sample_time
        ratio = duration / sample_time
        n = round(ratio)
        if n < 1:
            raise PydanticCustomError(_RULE, "{msg}", {"msg": (
                f"the run has no sample: duration ({_fmt_num(duration)} s) is shorter than one sample_time")})
        if abs(ratio - n) > 1e-6 * ratio:
            raise PydanticCustomError(_RULE, "{msg}", {"msg": (
                f"duration / sample_time must be a whole number of samples, but "
                f"{_fmt_num(duration)} / {sample_time:.10g} = {ratio:.6g}")})
        return sample_time

    @field_validator("reference")
    @classmethod
    def _reference_in_run(cls, ref: Any, info: ValidationInfo) -> Any:
        duration = info.data.get("duration")
        if duration is None:
            return ref
        problems = []
        if isinstance(ref, StepReference):
            for i, (t, _) in enumerate(ref.levels):
                if not 0.0 <= t < duration:
                    problems.append(_problem(("levels", i, 0), f"step time must be within the run "
                                             f"[0, {_fmt_num(duration)})", t))
        elif isinstance(ref, WaypointsReference):
            for i, (t, _) in enumerate(ref.points):
                if not 0.0 <= t <= duration:
                    problems.append(_problem(("points", i, 0), f"waypoint time must be within the run "
                                             f"[0, {_fmt_num(duration)}]", t))
        _raise(problems)
        return ref

    @field_validator("compare")
    @classmethod
    def _variants_valid(cls, compare: dict[str, dict[str, Any]], info: ValidationInfo) -> dict[str, dict[str, Any]]:
        if not compare:
            raise PydanticCustomError(_RULE, "{msg}", {"msg": "needs at least one variant, e.g. {energy: {}}"})
        base = info.data.get("controller")
        if base is None:  # the controller's own errors are reported; nothing to merge into
            return compare
        base = base.model_dump()
        problems, resolved = [], {}
        for name, override in compare.items():
            if not name.strip():
                problems.append(_problem((name,), "a variant needs a non-empty name", name))
                continue
            try:
                settings = ControllerSettings.model_validate({**base, **override})
            except ValidationError as exc:
                problems += _relocate(exc, (name,))
                continue
            resolved[name] = {k: getattr(settings, k) for k in override}
        _raise(problems)
        return resolved

    @field_validator("baseline")
    @classmethod
    def _baseline_known(cls, baseline: str | None, info: ValidationInfo) -> str | None:
        compare = info.data.get("compare")
        if baseline is not None and compare is not None and baseline not in compare:
            raise PydanticCustomError(_RULE, "{msg}", {"msg": (
                f"must name a variant of compare; allowed: {', '.join(compare)}{_did_you_mean(baseline, compare)}")})
        return baseline

    @field_validator("metrics")
    @classmethod
    def _windows_in_run(cls, metrics: MetricsSpec, info: ValidationInfo) -> MetricsSpec:
        duration = info.data.get("duration")
        if duration is None:
            return metrics
        tol = 1e-9 * duration
        problems = [
            _problem(loc, f"window must lie within the run [0, {_fmt_num(duration)}]", [start, end])
            for loc, (start, end) in metrics._windows()
            if start < -tol or end > duration + tol
        ]
        _raise(problems)
        return metrics

    @field_validator("disturbance")
    @classmethod
    def _waves_resolved(cls, dist: DisturbanceSpec, info: ValidationInfo) -> DisturbanceSpec:
        sample_time, plant = info.data.get("sample_time"), info.data.get("plant")
        if sample_time is None or plant is None:
            return dist
        h = sample_time / plant.substeps
        problems = [
            _problem(("waves", i, "period"), f"too short for the plant's RK4 sub-steps of {h:.4g} s (needs >= 10 of "
                     f"them per period, >= {10 * h:.4g} s); raise plant.substeps", w.period)
            for i, w in enumerate(dist.waves) if w.period < 10.0 * h
        ]
        _raise(problems)
        return dist

    # -- derived values ----------------------------------------------------------------------

    def trim_force(self) -> float:
        """The constant thrust (N) that holds the vehicle at rest against the buoyancy offset and
        the mean current: u = buoyancy − (d1 + d2 |w|) w (what `u_trim: auto` resolves to)."""
        d, p = self.disturbance, self.plant
        w = d.mean_current
        return float(d.buoyancy - (p.linear_damping + p.quadratic_damping * abs(w)) * w)

    def _resolved(self, settings: ControllerSettings) -> ControllerSettings:
        """`u_trim: auto` as its number; for `state: kalman`, the measurement std from the noise."""
        update: dict[str, Any] = {}
        if settings.u_trim == "auto":
            update["u_trim"] = self.trim_force()
        if settings.state == "kalman" and settings.kalman_measurement_std is None:
            update["kalman_measurement_std"] = max(self.noise.sigma, KALMAN_MIN_MEASUREMENT_STD)
        return settings.model_copy(update=update) if update else settings


    def model_copy(self, *, update=None, deep: bool = False):
        """A copy with `update` applied; the resolved variants are worked out anew for it."""
        copy = super().model_copy(update=update, deep=deep)
        copy._variants = None
        return copy

    @property
    def n_samples(self) -> int:
        return int(round(self.duration / self.sample_time))

    def variants(self) -> list[tuple[str, ControllerSettings]]:
        """Each variant's resolved controller settings (validated), in file order; `u_trim: auto` is
        replaced by its force and, for `state: kalman`, a missing kalman_measurement_std by the noise sigma."""
        if self._variants is None:
            base = self.controller.model_dump()
            self._variants = [(name, self._resolved(ControllerSettings.model_validate({**base, **ov})))
                              for name, ov in self.compare.items()]
        return list(self._variants)

    def variant(self, name: str) -> ControllerSettings:
        """One variant's resolved controller settings; KeyError naming the variants if unknown."""
        if name not in self.compare:
            raise KeyError(f"no variant {name!r}; variants: {', '.join(self.compare)}")
        return self._resolved(ControllerSettings.model_validate({**self.controller.model_dump(), **self.compare[name]}))

    @property
    def baseline_name(self) -> str:
        return self.baseline if self.baseline is not None else next(iter(self.compare))

    @property
    def error_window(self) -> tuple[float, float]:
        return self.metrics.error_window or (0.0, self.duration)

    @property
    def source(self) -> str | None:
        """The file this scenario was read from (as given to the loader), or None."""
        return self._source

    @property
    def base_dir(self) -> Path | None:
        """The absolute directory of the source file: paths inside a file are relative to it."""
        return self._base_dir

    def resolve_path(self, path: str | Path) -> Path:
        """A path written in the scenario file, made relative to that file's directory."""
        p = Path(path).expanduser()
        if p.is_absolute() or self._base_dir is None:
            return p
        return self._base_dir / p

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain JSON-able data (lists, not tuples); validates back to an
        equal scenario with `scenario_from_dict`. The source file is not included (see `source`)."""
        return self.model_dump(mode="json")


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


def _parse_yaml(text: str, label: str, path: tuple = ()) -> Any:
    """Safe-load one YAML document; refused tags and duplicate keys are reported with their field
    path (`path` is where the text goes) before anything is constructed."""
    loader = _Loader(text)
    try:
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
        raise ScenarioError(f"{label}: cannot read the YAML: {exc}") from None
    finally:
        loader.dispose()


def parse_value(text: str, label: str = "value") -> Any:
    """A command-line VALUE read as YAML with the scenario loader's rules (`1e-3` is a float)."""
    return _parse_yaml(text, label)


def load_scenario_dict(path: str | Path) -> dict[str, Any]:
    """The raw mapping of a scenario (or sweep) file, read with a safe YAML loader; no validation.

    ScenarioError naming the file if it is missing, unreadable, not YAML, or not a mapping."""
    label = _label(path)
    p = Path(path)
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


# --------------------------------------------------------------------------------------------
# Overrides


def _as_list(overrides: Any) -> list[Any]:
    if overrides is None:
        return []
    if isinstance(overrides, str):
        return [overrides]
    if isinstance(overrides, Mapping):
        return list(overrides.items())
    return list(overrides)


def _split_path(override: str) -> tuple[list[str], str]:
    if "=" not in override:
        raise ScenarioError(f"override '{override}': expected FIELD=VALUE, e.g. controller.beta=0.002")
    path, value = override.split("=", 1)
    segments = path.strip().split(".")
    if not path.strip():
        raise ScenarioError(f"override '{override}': the field before '=' is empty; expected FIELD=VALUE, "
                            f"e.g. controller.beta=0.002")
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
        raise ScenarioError(f"overrides apply to a mapping of fields, found {_kind_of(data)}")
    out = copy.deepcopy(dict(data))
    for override in _as_list(overrides):
        if isinstance(override, str):
            segments, text = _split_path(override)
            value = _parse_yaml(text, f"override '{override}'", tuple(segments))
            name = override
        else:
            try:
                path, value = override
            except (TypeError, ValueError):
                raise ScenarioError(f"override {override!r}: expected 'FIELD=VALUE' or a (field, value) pair") from None
            name = f"{path}={value!r}"
            segments, _ = _split_path(f"{path}=")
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
            raise ScenarioError(f"override '{name}': cannot go into '{'.'.join(segments[:i])}': "
                                f"it is {_show(node)}, not a mapping")
        if not isinstance(node, (dict, list)):
            raise ScenarioError(f"override '{name}': cannot set a field inside '{'.'.join(segments[:i + 1])}': "
                                f"it is {_show(node)}, not a mapping")
    last = segments[-1]
    if isinstance(node, dict):
        node[last] = value
        if segments in (["noise", "std"], ["noise", "dbw"]):  # switch the noise kind
            node.pop("dbw" if last == "std" else "std", None)
    elif isinstance(node, list) and last.isdigit() and int(last) < len(node):
        node[int(last)] = value
    else:
        raise ScenarioError(f"override '{name}': '{'.'.join(segments[:-1])}' is a list of {len(node)} items; "
                            f"use an index 0..{len(node) - 1} or set the whole list")


def _override_hint(segments: tuple, hints: list[tuple[list[str], str]]) -> str:
    """' (from override X)' when an error is at, inside or above a field set by an override."""
    segs = [str(s) for s in segments]
    for path, text in reversed(hints):
        n = min(len(path), len(segs))
        if n and path[:n] == segs[:n]:
            return f" (from override '{text}')"
    return ""


# --------------------------------------------------------------------------------------------
# Error messages


def _did_you_mean(word: Any, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def _kind_of(value: Any) -> str:
    names = {list: "a list", tuple: "a list", dict: "a mapping", str: "text", bool: "a boolean",
             int: "a number", float: "a number", type(None): "nothing (null)"}
    return names.get(type(value), f"a {type(value).__name__}")


def _show(value: Any, limit: int = 60) -> str:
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


def _display_path(segments: Iterable[Any]) -> str:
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
        elif origin in (Union, getattr(types, "UnionType", Union)):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) == 1:
                tp = args[0]
            else:
                return tp
        else:
            return tp


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _tag_map(tp: Any) -> dict[str, type[BaseModel]] | None:
    """{kind: class} if `tp` is a union of models told apart by a `kind` tag."""
    args = typing.get_args(tp) if typing.get_origin(tp) is Union else ()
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

    def __init__(self, loc: tuple) -> None:
        self.segments: list[Any] = []
        self.model: type[BaseModel] | None = None
        self.annotation: Any = None
        self.kind: str | None = None
        self.kind_of: str | None = None  # the field whose kind it is (reference, current)
        self.is_union = False
        self.key_error = False
        tp: Any = Scenario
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
                if tp is Scenario and el == "compare":  # variants are controller overrides
                    tp = dict[str, ControllerSettings]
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
        return _display_path(self.segments)


def _bound(ctx: dict, key: str) -> str:
    return _fmt_num(ctx.get(key)) if key in ctx else "?"


_TYPE_WORDS = {
    "float_type": "expected a number", "float_parsing": "expected a number",
    "int_type": "expected a whole number", "int_parsing": "expected a whole number",
    "int_from_float": "expected a whole number", "bool_type": "expected true or false",
    "bool_parsing": "expected true or false", "string_type": "expected text (a string)",
    "list_type": "expected a list", "tuple_type": "expected a list",
    "dict_type": "expected a mapping", "model_type": "expected a mapping of fields",
    "model_attributes_type": "expected a mapping of fields",
    "finite_number": "must be a finite number, not NaN or infinity",
}


def _format_errors(exc: ValidationError) -> list[tuple[tuple, str]]:
    """(segments, 'field.path: message (got VALUE)') for every line error of `exc`."""
    lines = []
    for err in exc.errors(include_url=False):
        etype, loc, ctx = err["type"], tuple(err["loc"]), dict(err.get("ctx") or {})
        value, show_value = err.get("input"), True
        where = _Where(loc)
        segments = list(where.segments)
        if etype == "extra_forbidden":
            name = loc[-1] if loc else "?"
            allowed = list(where.model.model_fields) if where.model else []
            of_kind = f" for {where.kind_of or 'the'} kind '{where.kind}'" if where.kind else ""
            msg = f"unknown field '{name}'{of_kind}; allowed: {', '.join(allowed)}{_did_you_mean(name, allowed)}"
        elif etype in ("union_tag_invalid", "union_tag_not_found"):
            tags = list(_tag_map(_unwrap(where.target)) or {})
            segments.append("kind")
            if etype == "union_tag_invalid":
                value = value.get("kind") if isinstance(value, Mapping) else value
                msg = f"unknown kind; allowed: {', '.join(tags)}{_did_you_mean(value, tags)}"
            else:
                msg, show_value = f"missing 'kind'; allowed: {', '.join(tags)}", False
        elif etype == "literal_error":
            lit = _unwrap(where.annotation) if where.annotation is not None else None
            allowed = list(typing.get_args(lit)) if typing.get_origin(lit) is Literal else []
            choices = ", ".join(map(str, allowed)) if allowed else ctx.get("expected", "?")
            msg = f"must be one of: {choices}{_did_you_mean(value, map(str, allowed))}"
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
        elif etype == "greater_than":
            msg = f"must be > {_bound(ctx, 'gt')}"
        elif etype == "greater_than_equal":
            msg = f"must be >= {_bound(ctx, 'ge')}"
        elif etype == "less_than":
            msg = f"must be < {_bound(ctx, 'lt')}"
        elif etype == "less_than_equal":
            msg = f"must be <= {_bound(ctx, 'le')}"
        elif etype == "too_short":
            n = ctx.get("min_length", 1)
            msg = f"must have at least {n} item{'s' if n != 1 else ''}"
        elif etype == "too_long":
            msg = f"must have at most {ctx.get('max_length')} items"
        elif etype == "string_too_short":
            msg = "must not be empty"
        else:
            msg = ctx.get("msg", err["msg"]) if etype == _RULE else err["msg"]
            msg = re.sub(r"^(Value error|Assertion failed), ", "", msg)
            msg = msg.split("\n")[0].split(" For further information visit")[0]
        if where.key_error:
            msg = "key " + (msg.replace("expected", "must be", 1) if msg.startswith("expected") else msg)
        got = f" (got {_show(value)})" if show_value else ""
        path = _display_path(segments)
        lines.append((tuple(segments), f"{path}: {msg}{got}" if path else f"{msg}{got}"))
    return lines
