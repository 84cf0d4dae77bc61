"""A scenario's vehicle as the loop takes it: the controller's design model and the simulated plant,
for each `plant.kind` (heave, state_space, python; config/plant.py).

- heave: the design model is eq. 27 linearised at rest with the added mass (model.design_model),
  the plant the nonlinear heave model (plant.HeavePlant);
- state_space: the design model is the given model's zero-order hold (or the discrete matrices as
  they are), the plant the same model stepped exactly (plant.LinearPlant), with its continuous A
  scaled by (1 − uncertainty);
- python: the user's plant (config/factory.py) and its own design_model (PythonPlant adapts it).

The design model is cached by `design_key`, the numbers that decide it: the cells of a sweep share it.
"""

from __future__ import annotations

import functools
import json
import math
from types import SimpleNamespace

import numpy as np

from mpc_depth.config.factory import USER_ERRORS, design_matrices, make_plant
from mpc_depth.kernel import RUNAWAY_ERROR
from mpc_depth.vehicle.model import DiscreteModel, Vehicle, design_model, linear_model, zoh
from mpc_depth.vehicle.plant import HeavePlant, LinearPlant


def _as_tuple(m) -> tuple:
    return tuple(tuple(float(v) for v in row) if isinstance(row, list) else float(row) for row in m)


def design_key(scenario) -> tuple:
    """The numbers that decide the scenario's design model (hashable: a cache key)."""
    p = scenario.plant
    ts = scenario.sample_time
    if p.kind == "heave":
        return ("heave", p.effective_mass, p.linear_damping, p.quadratic_damping, ts)
    if p.kind == "state_space":
        return ("state_space", _as_tuple(p.a), _as_tuple(p.b), _as_tuple(p.c), p.discrete, p.state_names(), p.input, ts)
    base = scenario.base_dir
    return ("python", p.factory, json.dumps(p.options, sort_keys=True), str(base) if base else "", ts)


@functools.lru_cache(maxsize=256)
def design_from_key(key: tuple) -> DiscreteModel:
    """The design model of a `design_key`."""
    kind, ts = key[0], key[-1]
    if kind == "heave":
        _, mass, d1, d2, _ = key
        return design_model(Vehicle(mass, d1, d2), ts)
    if kind == "state_space":
        _, a, b, c, discrete, states, input_, _ = key
        n = len(a)
        return linear_model(
            np.array(a, float),
            np.array(b, float).reshape(n, 1),
            np.array(c, float).reshape(1, n),
            ts,
            discrete=discrete,
            states=states,
            input=input_,
        )
    _, factory, options, base, _ = key
    spec = SimpleNamespace(factory=factory, options=json.loads(options))
    plant = make_plant(spec, None if not base else _path(base))
    return _python_design(plant, ts)


def _path(text: str):
    from pathlib import Path

    return Path(text)


def _python_design(plant, ts: float) -> DiscreteModel:
    A, B, C = design_matrices(plant, ts)
    n = A.shape[0]
    names = tuple(getattr(plant, "state_names", ())) or tuple(f"x{i + 1}" for i in range(n))
    rate = int(getattr(plant, "rate_index", -1))
    return DiscreteModel(
        A=A, B=B, C=C, sample_time=ts, states=names, rate_index=rate, input=getattr(plant, "input", "thrust")
    )


def design_from_scenario(scenario) -> DiscreteModel:
    """The controller's model of the scenario's vehicle (see the module docstring)."""
    return design_from_key(design_key(scenario))


def plant_from_scenario(scenario):
    """The simulated plant of the scenario (HeavePlant, LinearPlant or PythonPlant), behind its
    thrusters (ThrusterPlant) when power.thruster gives a dead band or a lag."""
    plant = _bare_plant(scenario)
    thruster = scenario.power.thruster
    if thruster.plant_effects:
        from mpc_depth.vehicle.plant import ThrusterPlant
        from mpc_depth.vehicle.thruster import thruster_map

        return ThrusterPlant(plant, thruster_map(thruster), scenario.sample_time)
    return plant


def _bare_plant(scenario):
    p = scenario.plant
    ts = scenario.sample_time
    if p.kind == "heave":
        return HeavePlant(
            p.effective_mass,
            p.linear_damping,
            p.quadratic_damping,
            ts,
            uncertainty=p.uncertainty,
            substeps=p.substeps,
            buoyancy=p.buoyancy,
        )
    if p.kind == "state_space":
        model = design_from_scenario(scenario)
        if p.discrete or p.uncertainty == 0.0:
            A_d, B_d = model.A, model.B
        else:
            a, b, _ = p.matrices()
            A_d, B_d = zoh((1.0 - p.uncertainty) * a, b, ts)
        return LinearPlant(A_d, B_d, model.C, ts, model.states, model.rate_index)
    label = scenario.source or "scenario"
    return PythonPlant(make_plant(p, scenario.base_dir, label), ts, label)


class PythonPlant:
    """A user's plant (config/factory.py's protocol) with the closed loop's plant interface. An
    exception (or SystemExit) of the user's code in the loop is a ScenarioError naming plant.factory
    and the call, never a traceback of the tool."""

    kind = -1  # not a kind the compiled loop steps: the one-run path

    def __init__(self, plant, sample_time: float, label: str = "scenario") -> None:
        self.plant = plant
        self.sample_time = float(sample_time)
        self.label = label
        x0 = tuple(plant.initial_state(0.0, 0.0))
        self.n_states = len(x0)
        names = tuple(getattr(plant, "state_names", ()))
        self.state_names = names if len(names) == self.n_states else tuple(f"x{i + 1}" for i in range(self.n_states))
        self.rate_index = int(getattr(plant, "rate_index", -1))
        self.depth_state = int(getattr(plant, "depth_state", -1))

    def _call(self, what: str, func, *args, state: bool = False):
        """func(*args); with `state`, its result as a tuple of floats (the plant's state)."""
        from mpc_depth.errors import ScenarioError

        try:
            out = func(*args)
            x = tuple(float(v) for v in out) if state else out
        except USER_ERRORS as exc:
            raise ScenarioError(
                f"{self.label}: plant.factory: the plant's {what} raised {type(exc).__name__}: {exc}"
            ) from None
        if state and len(x) != getattr(self, "n_states", len(x)):
            raise ScenarioError(
                f"{self.label}: plant.factory: the plant's {what} returned {len(x)} states, where its initial "
                f"state has {self.n_states}: a plant keeps its number of states"
            )
        return x

    def initial(self, depth: float, velocity: float) -> tuple[float, ...]:
        return self._call("initial_state", self.plant.initial_state, depth, velocity, state=True)

    def depth(self, x) -> float:
        return self._call("depth", lambda x: float(self.plant.depth(x)), x)

    def within(self, x, depth: float, r: float) -> bool:
        return abs(depth - r) <= RUNAWAY_ERROR and all(math.isfinite(v) for v in x)

    def advance(self, x, u: float) -> tuple[float, ...]:
        return self._call("step", self.plant.step, x, u, self.sample_time, None, state=True)

    def advance_forced(self, x, u: float, forces, current: float) -> tuple[float, ...]:
        forcing = SimpleNamespace(force=float(forces[0]), current=float(current))
        return self._call("step", self.plant.step, x, u, self.sample_time, forcing, state=True)
