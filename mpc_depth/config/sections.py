"""The sections of a scenario file as frozen pydantic models: field types, plant, initial state,
reference, noise, controller, metrics, power and disturbance."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import (
    BeforeValidator,
    Field,
    SerializerFunctionWrapHandler,
    field_validator,
    model_serializer,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from mpc_depth.config.backends import QUADRATIC_SOLVERS, SOLVERS, cone_backends
from mpc_depth.config.messages import RULE, did_you_mean, fmt_num, make_problem, raise_problems
from mpc_depth.config.thruster import ThrusterSpec
from mpc_depth.config.types import Bool, Float, Frozen, Int, Pair, Text

CONE_SOLVERS = tuple(cone_backends())  # back-ends that pose the electrical cost's power cones
_QPSOLVERS_RE = re.compile(r"qpsolvers:[A-Za-z0-9_]+")

# --------------------------------------------------------------------------------------------
# The models


class InitialState(Frozen):
    depth: Float = 0.0
    velocity: Float = 0.0


def _increasing(points: list[tuple[float, float]], field: str, what: str) -> list[InitErrorDetails]:
    problems = []
    for i in range(1, len(points)):
        if not points[i][0] > points[i - 1][0]:
            problems.append(
                make_problem(
                    (field, i, 0),
                    f"{what} times must be strictly increasing: {fmt_num(points[i][0])} follows "
                    f"{fmt_num(points[i - 1][0])}",
                    points[i][0],
                )
            )
    return problems


class StepReference(Frozen):
    kind: Literal["step"]
    levels: list[Pair] = Field(min_length=1)

    @model_validator(mode="after")
    def _times_increase(self) -> StepReference:
        raise_problems(_increasing(self.levels, "levels", "step"))
        return self


class SineReference(Frozen):
    kind: Literal["sine"]
    amplitude: Float = 1.0
    period: Float = Field(200.0, gt=0)
    offset: Float = 0.0


class TriangleReference(Frozen):
    kind: Literal["triangle"]
    low: Float = 0.0
    high: Float = 2.0
    period: Float = Field(200.0, gt=0)

    @model_validator(mode="after")
    def _low_below_high(self) -> TriangleReference:
        if not self.low < self.high:
            raise_problems([make_problem(("high",), f"high must be greater than low ({fmt_num(self.low)})", self.high)])
        return self


class WaypointsReference(Frozen):
    kind: Literal["waypoints"]
    points: list[Pair] = Field(min_length=1)

    @model_validator(mode="after")
    def _times_increase(self) -> WaypointsReference:
        raise_problems(_increasing(self.points, "points", "waypoint"))
        return self


Reference = Annotated[
    StepReference | SineReference | TriangleReference | WaypointsReference,
    Field(discriminator="kind"),
]


class NoiseSpec(Frozen):
    """White Gaussian noise on the measured depth: `dbw` (variance 10^(dbw/10) mm^2) or `std` in m."""

    dbw: Float | None = None
    std: Float | None = Field(None, ge=0)

    @model_validator(mode="after")
    def _exactly_one(self) -> NoiseSpec:
        if (self.dbw is None) == (self.std is None):
            found = "both" if self.dbw is not None else "neither"
            raise_problems(
                [
                    make_problem(
                        (),
                        f"give exactly one of dbw (noise power, dB in mm^2) or std (metres), found {found}",
                        {"dbw": self.dbw, "std": self.std},
                    )
                ]
            )
        if self.dbw is not None:
            try:
                ok = math.isfinite(self.sigma)
            except OverflowError:
                ok = False
            if not ok:
                raise_problems(
                    [make_problem(("dbw",), "too large: the noise's standard deviation overflows", self.dbw)]
                )
        return self

    @property
    def sigma(self) -> float:
        """Standard deviation in metres."""
        if self.dbw is not None:
            return math.sqrt(10.0 ** (self.dbw / 10.0)) * 1e-3
        return float(self.std or 0.0)


def cost_solver_problem(settings, thruster_model: str) -> str | None:
    """Why the variant's back-end cannot solve its electrical cost (gamma > 0), or None: the power
    term of momentum theory and a power law needs a cone back-end or native; a table map's envelope
    is a QP with rows, which every back-end but the closed form takes (native by its envelope's
    prox); native takes only the electrical cost."""
    if settings.solver == "native" and settings.cost != "electrical":
        return (
            "back-end 'native' solves the electrical cost (momentum theory, a power law or a table map's "
            f"envelope); for the quadratic cost use {', '.join(n for n in QUADRATIC_SOLVERS if n != 'closed')}"
        )
    if settings.cost != "electrical" or not settings.gamma > 0:
        return None
    if thruster_model == "table":
        if settings.solver == "closed":
            return (
                "the electrical cost of a table map is a QP with the envelope's rows; the closed form takes none: "
                "use daqp, osqp or clarabel"
            )
        return None
    if settings.solver not in CONE_SOLVERS:
        return (
            f"the electrical cost with gamma > 0 is a power-cone program; "
            f"back-end '{settings.solver}' poses no cones: use {' or '.join(CONE_SOLVERS)} "
            "(or a table map, power.thruster.model: table, whose envelope any QP back-end solves)"
        )
    return None


def _non_finite(value: Any, loc: tuple) -> list[InitErrorDetails]:
    if isinstance(value, float) and not math.isfinite(value):
        return [make_problem(loc, "must be a finite number, not NaN or infinity", value)]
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
        raise PydanticCustomError(RULE, "{msg}", {"msg": "expected a number (N) or auto"})
    if not math.isfinite(value):
        raise PydanticCustomError(RULE, "{msg}", {"msg": "must be a finite number, not NaN or infinity"})
    return value


PAPER_ALPHA, PAPER_BETA = 0.01, 1.0e-4  # the paper's energy-aware controller (its Tables 3-5): the defaults


class ControllerSettings(Frozen):
    alpha: Float = Field(PAPER_ALPHA, ge=0)
    beta: Float = Field(PAPER_BETA, ge=0)
    prediction_horizon: Int = Field(80, ge=1)
    control_horizon: Int = Field(8, ge=1)
    u_max: Float = Field(16.0, gt=0)
    # the box's lower limit (N); null: −u_max, the symmetric box. A thruster's reverse limit is not
    # its forward one, so u_min ≠ −u_max is allowed everywhere (every back-end, the batch path);
    # u_min ≤ 0 < u_max keeps 0, the input before the run, inside the box
    u_min: Float | None = Field(None, le=0, description="N, the input's lower limit; null: -u_max")
    solver: Text = "closed"
    solver_options: dict[Text, Any] = Field(default_factory=dict)
    state: Literal["true", "model", "measured", "kalman"] = "true"
    reference_preview: Bool = False
    on_failure: Literal["fallback", "hold", "raise"] = "fallback"
    # β‖U − u_trim‖²: the input the energy term pulls towards (N), or `auto`: the thrust that holds a
    # depth against the scenario's buoyancy offset and mean current (resolved by Scenario.variants)
    u_trim: Annotated[Float | Literal["auto"], BeforeValidator(_trim_value)] = 0.0
    # the Kalman filter of `state: kalman` (estimator.py); ignored by the other states
    kalman_process_std: Float = Field(KALMAN_PROCESS_STD, gt=0, description="N, force noise per sample through B")
    kalman_measurement_std: Float | None = Field(None, gt=0, description="m; null: the scenario's noise sigma")
    kalman_disturbance: Bool = False
    kalman_disturbance_std: Float = Field(KALMAN_DISTURBANCE_STD, gt=0, description="N per sample, random walk of d")
    # quadratic: the paper's cost; electrical: + gamma·Tc·Σ P(u) over the control horizon, P the
    # thruster power of `power:` (cost.py), posed with power cones (clarabel or scs), or for a table
    # map its convex envelope's epigraph, a QP (daqp, osqp, clarabel): Scenario checks the back-end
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
            raise PydanticCustomError(RULE, "qpsolvers: needs a solver name after the colon, e.g. qpsolvers:proxqp")
        hint = f"; did you mean '{value.lower()}'?" if value.lower() in SOLVERS else did_you_mean(value, SOLVERS)
        raise PydanticCustomError(
            RULE, "{msg}", {"msg": f"unknown solver '{value}'; allowed: {', '.join(SOLVERS)} or qpsolvers:NAME{hint}"}
        )

    @field_validator("solver_options")
    @classmethod
    def _finite_options(cls, value: dict[str, Any]) -> dict[str, Any]:
        raise_problems(_non_finite(value, ()), "solver_options")
        return value

    @model_serializer(mode="wrap")
    def _symmetric_box_unsaid(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """u_min is left out of the dump while it is null (the symmetric box): a scenario that does
        not set it dumps as it did before the field existed."""
        data = handler(self)
        if data.get("u_min", 0.0) is None:
            del data["u_min"]
        return data

    @property
    def lower(self) -> float:
        """The box's lower limit: u_min, or −u_max when it is null."""
        return -self.u_max if self.u_min is None else float(self.u_min)

    @model_validator(mode="after")
    def _horizons(self) -> ControllerSettings:
        if self.control_horizon > self.prediction_horizon:
            raise_problems(
                [
                    make_problem(
                        ("control_horizon",),
                        f"control_horizon (m) must not exceed prediction_horizon (p = {self.prediction_horizon})",
                        self.control_horizon,
                    )
                ]
            )
        if self.gamma > 0 and self.cost != "electrical":
            raise_problems(
                [
                    make_problem(
                        ("gamma",),
                        "gamma weighs the thrusters' energy in the electrical cost: set cost: electrical, or gamma: 0",
                        self.gamma,
                    )
                ]
            )
        return self


MAX_SAMPLES = 100_000_000  # samples of one run: 80 GB of records, days of computing (studies/check.py refuses more)


def window_has_sample(start: float, end: float, n: int, sample_time: float) -> bool:
    """Whether the half-open window [start, end) holds one of the n samples t_k = k·sample_time, as
    analysis.metrics.window_mask reads it (each end moved 1e-9 of the run's last time earlier, at
    least 1e-9 s), without the n times: the first k at or after the start, then whether it is
    before the end."""
    eps = 1e-9 * max(1.0, (n - 1) * sample_time)
    k = max(0, math.ceil((start - eps) / sample_time))
    while k > 0 and (k - 1) * sample_time >= start - eps:  # ceil's rounding, either way
        k -= 1
    while k < n and k * sample_time < start - eps:
        k += 1
    return k < n and k * sample_time < end - eps


class MetricsSpec(Frozen):
    error_window: Pair | None = None
    steady_windows: list[Pair] = Field(default_factory=list)
    settling_band: Float = Field(0.1, gt=0, lt=1)

    @model_validator(mode="after")
    def _ordered(self) -> MetricsSpec:
        problems = []
        for loc, (start, end) in self._windows():
            if not start < end:
                problems.append(make_problem(loc, "window start must be before its end", [start, end]))
        raise_problems(problems)
        return self

    def _windows(self) -> list[tuple[tuple, tuple[float, float]]]:
        out = [(("error_window",), self.error_window)] if self.error_window is not None else []
        return out + [(("steady_windows", i), w) for i, w in enumerate(self.steady_windows)]


MIN_REVERSE_RATIO = 0.01  # power.reverse_efficiency_ratio: reverse thrust at most 100 times forward's power


class PowerSpec(Frozen):
    """Electrical energy of a run: every joule metric, and the electrical cost (controller.cost)."""

    thruster: ThrusterSpec = ThrusterSpec()
    hotel_load_w: Float = Field(0.0, ge=0, description="W drawn all the time (sensors, computer)")
    battery_wh: Float | None = Field(None, gt=0, description="Wh; with it, endurance_h")
    reverse_efficiency_ratio: Float = Field(
        1.0,
        gt=0,
        le=10,
        description=(
            "efficiency in reverse (negative thrust, towards smaller depth) over forward: reverse power is "
            "P/ratio; 0.7: reverse thrust costs 1/0.7 as much power"
        ),
    )

    @field_validator("reverse_efficiency_ratio")
    @classmethod
    def _ratio_not_absurd(cls, value: float) -> float:
        # P/ratio prices every reverse thrust: a tiny ratio overflows the joules and the power cones
        if value < MIN_REVERSE_RATIO:
            raise PydanticCustomError(
                RULE,
                "{msg}",
                {
                    "msg": f"must be >= {MIN_REVERSE_RATIO:g} (reverse thrust at most {1 / MIN_REVERSE_RATIO:g} "
                    f"times the power of the same forward thrust); allowed: {MIN_REVERSE_RATIO:g} to 10"
                },
            )
        return value

    @model_validator(mode="after")
    def _ratio_is_momentum_theory(self) -> PowerSpec:
        if self.reverse_efficiency_ratio != 1.0 and self.thruster.model != "momentum":
            raise_problems(
                [
                    make_problem(
                        ("reverse_efficiency_ratio",),
                        f"prices reverse thrust under model momentum; thruster model {self.thruster.model} "
                        "has its own reverse side (c_reverse, or the reverse points): leave it 1",
                        self.reverse_efficiency_ratio,
                    )
                ]
            )
        return self


class ConstantCurrent(Frozen):
    kind: Literal["constant"]
    velocity: Float = 0.0  # m/s, positive downwards (towards greater depth)


class GaussMarkovCurrent(Frozen):
    """First-order Gauss-Markov: w = mean + x, dx = -x/τ dt + σ sqrt(2/τ) dW (stationary std σ)."""

    kind: Literal["gauss_markov"]
    mean: Float = 0.0  # m/s
    std: Float = Field(ge=0)  # m/s, stationary standard deviation
    time_constant: Float = Field(gt=0)  # s


Current = Annotated[ConstantCurrent | GaussMarkovCurrent, Field(discriminator="kind")]


class WaveComponent(Frozen):
    amplitude: Float  # N
    period: Float = Field(gt=0)  # s
    phase: Float = 0.0  # rad


class DisturbanceSpec(Frozen):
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


def none_is_empty(value: Any) -> Any:
    """`compare: {energy: }` (a null variant) means a variant with no override."""
    if isinstance(value, Mapping):
        return {k: ({} if v is None else v) for k, v in value.items()}
    return value
