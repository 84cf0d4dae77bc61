"""The whole scenario: its sections and the cross-field rules between them (`Scenario`)."""

from __future__ import annotations

import math
import unicodedata
from pathlib import Path
from typing import Annotated, Any

from pydantic import (
    BeforeValidator,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from mpc_depth.config.messages import RULE, did_you_mean, fmt_num, make_problem, raise_problems, relocate
from mpc_depth.config.plant import PlantSpec
from mpc_depth.config.sections import (
    KALMAN_MIN_MEASUREMENT_STD,
    MAX_SAMPLES,
    ControllerSettings,
    DisturbanceSpec,
    Float,
    Frozen,
    InitialState,
    Int,
    MetricsSpec,
    NoiseSpec,
    PowerSpec,
    Reference,
    SineReference,
    StepReference,
    Text,
    TriangleReference,
    WaypointsReference,
    cost_solver_problem,
    none_is_empty,
    window_has_sample,
)


def _variant_field(scenario, name: str, field: str) -> tuple:
    """Where a variant's resolved `field` comes from: its own override, or the base controller."""
    return ("compare", name, field) if field in scenario.compare[name] else ("controller", field)


def thrust_only_problems(scenario, why: str = "plant.input is fin") -> list[tuple[tuple, str]]:
    """(location, message) of each thrust-only feature the scenario asks of a fin input: the
    electrical cost of a variant, a power section (config/factory.py asks it of a Python plant whose
    object says input fin)."""
    out = []
    for name, settings in scenario.variants():
        if settings.cost == "electrical":
            out.append(
                (
                    _variant_field(scenario, name, "cost"),
                    f"the electrical cost prices thrust in watts; {why} (a fin angle, rad): use cost quadratic",
                )
            )
    if scenario.power != PowerSpec():
        out.append(
            (
                ("power",),
                f"the power model (joules, Wh) prices thrust; {why} (a fin angle, rad), so there is no thrust "
                "to price: remove the power section",
            )
        )
    return out


def vehicle_problems(scenario) -> list:
    """The plant's limits on the rest of the scenario (thrust-only features on a fin, a state kind
    the model cannot give, disturbances a linear plant does not take)."""
    plant = scenario.plant
    problems = []
    depth, _ = plant.depth_and_rate()
    for name, settings in scenario.variants():
        if settings.state == "measured" and plant.kind == "state_space" and depth < 0:
            problems.append(
                make_problem(
                    _variant_field(scenario, name, "state"),
                    "state measured takes the depth from the sensor as one state of the model, but plant.c combines "
                    "states; use state model or kalman",
                    "measured",
                )
            )
    if plant.input == "fin":
        problems += [make_problem(loc, message, "…") for loc, message in thrust_only_problems(scenario)]
    if plant.kind == "state_space" and scenario.disturbance.active:
        problems.append(
            make_problem(
                ("disturbance",),
                "buoyancy, currents and waves act on the heave plant (kind heave) or a python plant; a "
                "state_space plant takes none",
                "…",
            )
        )
    return problems


def folder_name_problem(name: str) -> str | None:
    """Why `name` (a scenario's or a sweep's) cannot name a folder, runs/<name>-<timestamp>, or None."""
    if any(c in name for c in "/\\\x00") or name.strip(".") == "":
        return "the name becomes a folder name: no '/', '\\' or NUL, and not '.' or '..'"
    if any(unicodedata.category(c) in ("Cc", "Cf") for c in name):  # terminal escapes, bells, bidi marks
        return "the name becomes a folder name and is printed: no control or format characters"
    return None


def _beyond_table(scenario, lower: float, upper: float) -> list:
    """An explicit u_max or u_min past the thrust a table's map prices (count × its last points)."""
    problems, seen = [], set()
    for name, settings in [("", scenario.controller)] + scenario.variants():
        for field, value, limit in (("u_max", settings.u_max, upper), ("u_min", settings.lower, lower)):
            if value <= limit * (1 + 1e-12) if field == "u_max" else value >= limit * (1 + 1e-12):
                continue
            loc = ("controller", field) if not name else _variant_field(scenario, name, field)
            if loc in seen:
                continue
            seen.add(loc)
            problems.append(
                make_problem(
                    loc,
                    f"beyond the thruster table's range ({lower:g} to {upper:g} N for "
                    f"{scenario.power.thruster.count} thrusters): the map cannot price it",
                    value,
                )
            )
    return problems


def _aliased(ref, sample_time: float) -> bool:
    """A periodic reference its samples cannot show: a sine of at most two samples a period (at two,
    sin(πk) = 0 at every sample: flat), a triangle of fewer than two (at two it still alternates)."""
    if isinstance(ref, SineReference):
        return ref.period <= 2 * sample_time
    return isinstance(ref, TriangleReference) and ref.period < 2 * sample_time


def _empty_windows(metrics: MetricsSpec, duration: float, sample_time: float) -> list:
    """The problems of the metrics' windows that hold no sample of the run (for a run of at most
    MAX_SAMPLES samples: a longer one is refused as such, before it starts)."""
    n = int(round(duration / sample_time))
    if not 0 < n <= MAX_SAMPLES:
        return []
    return [
        make_problem(
            loc,
            f"holds no sample: a window [start, end) takes the samples start <= t < end, and they fall "
            f"every {fmt_num(sample_time)} s from 0 to {fmt_num((n - 1) * sample_time)} s",
            [start, end],
        )
        for loc, (start, end) in metrics._windows()
        if not window_has_sample(start, end, n, sample_time)
    ]


class Scenario(Frozen):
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
    compare: Annotated[dict[Text, dict[Text, Any]], BeforeValidator(none_is_empty)] = Field(
        default_factory=lambda: {"mpc": dict[str, Any]()}
    )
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
        problem = folder_name_problem(name)
        if problem:
            raise ValueError(problem)
        return name

    @field_validator("sample_time")
    @classmethod
    def _whole_samples(cls, sample_time: float, info: ValidationInfo) -> float:
        duration = info.data.get("duration")
        if duration is None:
            return sample_time
        ratio = duration / sample_time
        if not math.isfinite(ratio):
            raise PydanticCustomError(
                RULE, "{msg}", {"msg": "duration / sample_time overflows; a run holds at most 100,000,000 samples"}
            )
        n = round(ratio)
        if n < 1:
            raise PydanticCustomError(
                RULE,
                "{msg}",
                {"msg": (f"the run has no sample: duration ({fmt_num(duration)} s) is shorter than one sample_time")},
            )
        if abs(ratio - n) > 1e-6 * ratio:
            raise PydanticCustomError(
                RULE,
                "{msg}",
                {
                    "msg": (
                        f"duration / sample_time must be a whole number of samples, but "
                        f"{fmt_num(duration)} / {sample_time:.10g} = {ratio:.6g}"
                    )
                },
            )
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
                    problems.append(
                        make_problem(("levels", i, 0), f"step time must be within the run [0, {fmt_num(duration)})", t)
                    )
        elif isinstance(ref, WaypointsReference):
            for i, (t, _) in enumerate(ref.points):
                if not 0.0 <= t <= duration:
                    problems.append(
                        make_problem(
                            ("points", i, 0), f"waypoint time must be within the run [0, {fmt_num(duration)}]", t
                        )
                    )
        sample_time = info.data.get("sample_time")
        if sample_time is not None and _aliased(ref, sample_time):
            problems.append(
                make_problem(
                    ("period",),
                    f"{'at most' if isinstance(ref, SineReference) else 'shorter than'} two samples (2 × "
                    f"sample_time = {fmt_num(2 * sample_time)} s): the sampled reference is another, slower "
                    "wave (aliased), or flat",
                    ref.period,
                )
            )
        raise_problems(problems)
        return ref

    @field_validator("compare")
    @classmethod
    def _variants_valid(cls, compare: dict[str, dict[str, Any]], info: ValidationInfo) -> dict[str, dict[str, Any]]:
        if not compare:
            raise PydanticCustomError(RULE, "{msg}", {"msg": "needs at least one variant, e.g. {energy: {}}"})
        base = info.data.get("controller")
        if base is None:  # the controller's own errors are reported; nothing to merge into
            return compare
        base = base.model_dump()
        problems, resolved = [], {}
        for name, override in compare.items():
            if not name.strip():
                problems.append(make_problem((name,), "a variant needs a non-empty name", name))
                continue
            try:
                settings = ControllerSettings.model_validate({**base, **override})
            except ValidationError as exc:
                problems += relocate(exc, (name,))
                continue
            resolved[name] = {k: getattr(settings, k) for k in override}
        raise_problems(problems)
        return resolved

    @field_validator("initial")
    @classmethod
    def _velocity_has_a_state(cls, initial: InitialState, info: ValidationInfo) -> InitialState:
        plant = info.data.get("plant")
        if plant is not None and initial.velocity != 0.0 and plant.kind == "state_space":
            if plant.depth_and_rate()[1] < 0:
                raise_problems(
                    [
                        make_problem(
                            ("velocity",),
                            f"no state of the plant ({', '.join(plant.state_names())}) is the depth's rate, so an "
                            "initial velocity has no state to set; leave it 0",
                            initial.velocity,
                        )
                    ]
                )
        return initial

    @model_validator(mode="after")
    def _vehicle_rules(self) -> Scenario:
        """What the plant's kind and input allow of the controller, disturbance and power sections."""
        raise_problems(vehicle_problems(self))
        return self

    @model_validator(mode="after")
    def _thruster_box(self) -> Scenario:
        """The input box from the thruster section (count × its limits), where the controller does not
        give u_max or u_min itself; a table's map cannot price a thrust beyond its last point, so an
        explicit limit past it is refused."""
        thruster = self.power.thruster
        lower, upper = thruster.box()
        given = self.controller.model_fields_set
        update = {}
        if upper is not None and "u_max" not in given:
            update["u_max"] = upper
        if lower is not None and "u_min" not in given:
            update["u_min"] = lower
        if update:
            object.__setattr__(self, "controller", self.controller.model_copy(update=update))
            self._variants = None
        if thruster.model == "table" and lower is not None and upper is not None:  # a table has both
            raise_problems(_beyond_table(self, lower, upper))
        return self

    @model_validator(mode="after")
    def _cost_solvers(self) -> Scenario:
        """Each variant's electrical cost on a back-end that can solve it (sections.cost_solver_problem)."""
        model = self.power.thruster.model
        why = cost_solver_problem(self.controller, model)
        if why is not None:  # the controller's own: every variant that keeps its solver has it too
            raise_problems([make_problem(("controller", "solver"), why, self.controller.solver)])
        problems = []
        base = self.controller.model_dump()
        for name, override in self.compare.items():
            settings = ControllerSettings.model_validate({**base, **override})
            why = cost_solver_problem(settings, model)
            if why is not None:
                problems.append(make_problem(("compare", name, "solver"), why, settings.solver))
        raise_problems(problems)
        return self

    @field_validator("baseline")
    @classmethod
    def _baseline_known(cls, baseline: str | None, info: ValidationInfo) -> str | None:
        compare = info.data.get("compare")
        if baseline is not None and compare is not None and baseline not in compare:
            raise PydanticCustomError(
                RULE,
                "{msg}",
                {
                    "msg": (
                        f"must name a variant of compare; allowed: {', '.join(compare)}{did_you_mean(baseline, compare)}"
                    )
                },
            )
        return baseline

    @field_validator("metrics")
    @classmethod
    def _windows_in_run(cls, metrics: MetricsSpec, info: ValidationInfo) -> MetricsSpec:
        duration = info.data.get("duration")
        if duration is None:
            return metrics
        tol = 1e-9 * duration
        problems = [
            make_problem(loc, f"window must lie within the run [0, {fmt_num(duration)}]", [start, end])
            for loc, (start, end) in metrics._windows()
            if start < -tol or end > duration + tol
        ]
        sample_time = info.data.get("sample_time")
        if not problems and sample_time is not None:
            problems = _empty_windows(metrics, duration, sample_time)
        raise_problems(problems)
        return metrics

    @field_validator("disturbance")
    @classmethod
    def _waves_resolved(cls, dist: DisturbanceSpec, info: ValidationInfo) -> DisturbanceSpec:
        sample_time, plant = info.data.get("sample_time"), info.data.get("plant")
        if sample_time is None or plant is None:
            return dist
        h = sample_time / plant.substeps
        problems = [
            make_problem(
                ("waves", i, "period"),
                f"too short for the plant's RK4 sub-steps of {h:.4g} s (needs >= 10 of "
                f"them per period, >= {10 * h:.4g} s); raise plant.substeps",
                w.period,
            )
            for i, w in enumerate(dist.waves)
            if w.period < 10.0 * h
        ]
        raise_problems(problems)
        return dist

    # -- derived values ----------------------------------------------------------------------

    def trim_force(self) -> float:
        """The constant thrust (N) that holds the vehicle at rest against the buoyancy offset and
        the mean current: u = buoyancy − (d1 + d2 |w|) w (what `u_trim: auto` resolves to)."""
        d, p = self.disturbance, self.plant
        w = d.mean_current
        buoyancy = d.buoyancy + p.buoyancy if p.buoyancy else d.buoyancy
        if p.kind != "heave":
            return float(buoyancy)
        return float(buoyancy - (p.linear_damping + p.quadratic_damping * abs(w)) * w)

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
            self._variants = [
                (name, self._resolved(ControllerSettings.model_validate({**base, **ov})))
                for name, ov in self.compare.items()
            ]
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
