"""The closed loop: a controller variant on the nonlinear plant with a noisy depth sensor.

Timing (the paper's): at t_k = k·Tc the depth is measured, u(k) is computed and held over
[t_k, t_k + Tc). Δx(0) = 0 and u(−1) = 0. Every variant of a scenario sees the same noise
sequence (drawn from the scenario's seed), so differences between variants are the controllers'.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from mpc_depth.control.controller import EnergyMPC
from mpc_depth.kernel import STATE_CODES, initial_state, state_increment
from mpc_depth.vehicle.build import design_from_scenario, plant_from_scenario
from mpc_depth.vehicle.disturbance import PlantDisturbance, plant_disturbance
from mpc_depth.vehicle.model import DiscreteModel
from mpc_depth.vehicle.plant import measurement_noise
from mpc_depth.vehicle.reference import reference_signal

__all__ = [
    "LoopInputs",
    "Trajectory",
    "design_from_scenario",
    "loop_inputs",
    "plant_from_scenario",
    "run_loop",
    "simulate_variant",
]


@dataclass
class Trajectory:
    """One closed-loop run, sample by sample."""

    name: str
    t: np.ndarray
    r: np.ndarray  # reference r(k)
    z: np.ndarray  # true depth
    v: np.ndarray  # true heave velocity (the depth-rate state; NaN when no state of the plant is)
    y: np.ndarray  # measured depth
    u: np.ndarray  # applied input
    solve_time: np.ndarray  # s per step
    ok: np.ndarray  # bool, the back-end solved
    iterations: np.ndarray
    active: np.ndarray  # bool, a bound was active
    status: list[str] = field(default_factory=list)
    # per-sample series of the extended loop, by name: the plant's other states (by their names,
    # for a plant whose states are not just z and v), zhat, vhat (and dhat; <state>hat for each
    # design state) of the Kalman filter; force (N, the external force at t_k) and current (m/s)
    # of a disturbed plant
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    # the time (s) of the first sample whose state left the kernel's runaway bounds or was not
    # finite: the loop stopped there (NaN samples from there on); None when it did not diverge
    diverged_at: float | None = None

    @property
    def solver_failures(self) -> int:
        return int(np.count_nonzero(~self.ok))


@dataclass(frozen=True)
class LoopInputs:
    """Everything a run needs besides the controller, as numbers and arrays."""

    t: np.ndarray  # n samples
    reference: np.ndarray  # r at t_0 ... t_{n+p} (extended past the end for preview)
    noise: np.ndarray  # n samples, metres
    z0: float
    v0: float
    state: str  # "true" | "model" | "measured" | "kalman"
    disturbance: PlantDisturbance | None = None  # None: the paper's undisturbed plant


@functools.lru_cache(maxsize=64)
def _noise(sigma: float, n: int, seed: int) -> np.ndarray:
    out = measurement_noise(sigma, n, seed)
    out.flags.writeable = False  # shared by the runs that ask for the same stream
    return out


@functools.lru_cache(maxsize=256)
def _reference(reference_json: str, n: int, ts: float, initial_depth: float) -> np.ndarray:
    spec = SimpleNamespace(**json.loads(reference_json))
    out = reference_signal(spec, np.arange(n) * ts, initial_depth)
    out.flags.writeable = False
    return out


@functools.lru_cache(maxsize=64)
def _times(n: int, ts: float) -> np.ndarray:
    out = np.arange(n) * ts
    out.flags.writeable = False  # shared by the runs of one length and sample time
    return out


_SPEC_TEXT: dict[int, tuple] = {}


def reference_text(spec) -> str:
    """The reference spec as JSON text (a cache key for its signal); kept per spec object, since
    the cells of a sweep share one."""
    hit = _SPEC_TEXT.get(id(spec))
    if hit is None or hit[0] is not spec:
        if len(_SPEC_TEXT) > 1024:
            _SPEC_TEXT.clear()
        hit = _SPEC_TEXT[id(spec)] = (spec, spec.model_dump_json())
    return hit[1]


def loop_inputs(scenario, state: str, horizon: int, seed=None) -> LoopInputs:
    """The run's inputs; the reference and (for an integer seed) the noise are kept for the next
    runs that share them, as the variants of a scenario and the cells of a sweep do."""
    n = scenario.n_samples
    ts = scenario.sample_time
    ref = _reference(reference_text(scenario.reference), n + horizon + 1, ts, float(scenario.initial.depth))
    seed = scenario.seed if seed is None else seed
    sigma = float(scenario.noise.sigma)
    noise = _noise(sigma, n, seed) if isinstance(seed, int) else measurement_noise(sigma, n, seed)
    dist = plant_disturbance(scenario.disturbance, n, ts, scenario.plant.substeps, seed)
    return LoopInputs(
        t=_times(n, ts),
        reference=ref,
        noise=noise,
        z0=float(scenario.initial.depth),
        v0=float(scenario.initial.velocity),
        state=state,
        disturbance=dist,
    )


def increment_params(model: DiscreteModel, kalman=None) -> tuple:
    """The state increment's parameters (kernel's module docstring) for the design model, with the
    gains of `kalman` (estimator.KalmanFilter) for `state: kalman`."""
    n = model.n_states
    gains = (0.0,) * (n + 2)
    if kalman is not None:
        L = [float(v) for v in kalman.L]
        gains = tuple(L[:n]) + ((L[n], 1.0) if kalman.disturbance else (0.0, 0.0))
    A = tuple(float(a) for a in model.A.ravel())
    B = tuple(float(b) for b in model.B.ravel())
    C = tuple(float(c) for c in model.C.ravel())
    return A + B + (float(model.sample_time),) + gains + C + (float(max(model.depth_index, 0)), float(model.rate_index))


def recorded_states(plant) -> tuple[tuple[int, str], ...]:
    """The plant's states a trajectory records by name, beside z and v: none for the heave plant,
    else every state but the depth and its rate."""
    if plant.state_names == ("z", "v"):
        return ()
    skip = (plant.depth_state, plant.rate_index)
    return tuple((j, name) for j, name in enumerate(plant.state_names) if j not in skip)


def design_initial(model: DiscreteModel, plant, x0) -> tuple:
    """The increment's initial state: the plant's own state when it is the design model's (same
    size), else the design model's state at the plant's initial depth, at rest."""
    if len(x0) == model.n_states:
        return tuple(x0)
    return model.initial_state(plant.depth(x0), 0.0)


def run_loop(controller: EnergyMPC, plant, inputs: LoopInputs, name: str = "mpc", on_step=None) -> Trajectory:
    """Step the closed loop over all samples. Plain floats in the loop; arrays only to record.

    The controller's state increment comes from the vehicle (`true`: the plant's state, which must
    be the design model's), an internal model (`model`), finite differences of the noisy depth
    (`measured`) or the Kalman filter of `state: kalman` (controller.estimator), which also hands
    the controller the filtered depth C x̂(k|k) in place of y(k); the trajectory's `y` stays the
    measured depth. The plant (vehicle.plant's HeavePlant or LinearPlant, or a user's Python plant,
    vehicle.build) is disturbed by `inputs.disturbance` when there is one. `on_step(k, dx, y,
    reference, u_prev, result)`, when given, sees every controller call with the y the controller
    saw (the solver comparison replays each step's QP on other back-ends from it). One sample is
    the compiled loop's (kernel.block_loop): runaway check, measure, estimate, plan with the failure
    policy and clipping (EnergyMPC.step), record, plant step.
    """
    n = len(inputs.t)
    model = controller.model
    p = controller.horizon[0]
    ref = inputs.reference
    ref_list = ref.tolist()
    noise = inputs.noise.tolist()
    preview = controller.reference_preview
    kind = STATE_CODES[inputs.state]
    kalman = inputs.state == "kalman"
    if kalman and controller.estimator is None:
        raise ValueError(
            "state 'kalman' needs a controller with its Kalman filter (EnergyMPC.from_settings with state: kalman)"
        )
    params = increment_params(model, controller.estimator if kalman else None)
    dist = inputs.disturbance
    if dist is not None:
        forces, currents = dist.forces.tolist(), dist.current.tolist()
    x = plant.initial(inputs.z0, inputs.v0)
    nx = model.n_states
    if kind == STATE_CODES["true"] and len(x) != nx:
        raise ValueError(
            f"state 'true' feeds the plant's state to the controller: the plant has {len(x)} states, the "
            f"design model {nx}; use state model, measured or kalman"
        )
    state = [0.0] * (3 * nx + 3)
    initial_state(nx, design_initial(model, plant, x), max(model.depth_index, 0), model.rate_index, state)
    dx = [0.0] * nx
    u_prev = 0.0
    rec = _Record(n, kalman, plant, model)
    step, advance, depth_of, within = controller.step, plant.advance, plant.depth, plant.within
    for k in range(n):
        z = depth_of(x)
        if not within(x, z, ref_list[k]):  # diverged: stop before any solver sees the state
            rec.stop(k)
            break
        y = z + noise[k]
        y_ctrl = state_increment(kind, k, nx, x, y, u_prev, state, params, dx)
        if kalman:
            rec.estimates(k, state, nx)
        reference = ref[k + 1 : k + 1 + p] if preview else ref_list[k]
        res = step(k, dx, y_ctrl, reference, u_prev)
        if on_step is not None:
            on_step(k, dx, y_ctrl, reference, u_prev, res)
        u = res.u
        rec.zs[k], rec.ys[k], rec.us[k] = z, y, u
        rec.xs[k] = x
        rec.times[k], rec.oks[k], rec.iters[k], rec.actives[k], rec.statuses[k] = (
            res.solve_time,
            res.ok,
            res.iterations,
            res.active,
            res.status,
        )
        x = advance(x, u) if dist is None else plant.advance_forced(x, u, forces[k], currents[k])
        u_prev = u
    return rec.trajectory(name, inputs, controller, n)


class _Record:
    """run_loop's per-sample records, as lists (a list's item assignment is faster than an array's)."""

    def __init__(self, n: int, kalman: bool, plant, model: DiscreteModel) -> None:
        self.zs, self.ys, self.us = [0.0] * n, [0.0] * n, [0.0] * n
        self.xs: list = [()] * n
        self.times, self.oks, self.iters = [0.0] * n, [True] * n, [0] * n
        self.actives, self.statuses = [False] * n, [""] * n
        self.kalman = kalman
        self.plant, self.model = plant, model
        self.hats: list = [()] * n if kalman else []
        self.stopped = n

    def estimates(self, k: int, state: list, nx: int) -> None:
        """The Kalman filter's x̂(k|k) and d̂ of sample k."""
        self.hats[k] = tuple(state[nx : 2 * nx]) + (state[3 * nx + 2],)

    def stop(self, k: int) -> None:
        """The run diverged at sample k: NaN from there on."""
        self.stopped = k
        nan = math.nan
        blank = (nan,) * self.plant.n_states
        for j in range(k, len(self.zs)):
            self.zs[j] = self.ys[j] = self.us[j] = self.times[j] = nan
            self.xs[j] = blank
            self.statuses[j] = "diverged"
            if self.kalman:
                self.hats[j] = (nan,) * (self.model.n_states + 1)

    def states(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The heave velocity (the depth-rate state, else NaN) and the plant's other states by name."""
        plant = self.plant
        X = np.array(self.xs, dtype=float).reshape(len(self.xs), plant.n_states)
        rate = plant.rate_index
        v = X[:, rate].copy() if rate >= 0 else np.full(len(self.xs), math.nan)
        return v, {name: X[:, j].copy() for j, name in recorded_states(plant)}

    def trajectory(self, name: str, inputs: LoopInputs, controller: EnergyMPC, n: int) -> Trajectory:
        diverged_at = float(inputs.t[self.stopped]) if self.stopped < n else None
        v, extras = self.states()
        if self.kalman:
            H = np.array(self.hats, dtype=float).reshape(n, self.model.n_states + 1)
            names = self.model.states
            extras.update({f"{s}hat": H[:, j].copy() for j, s in enumerate(names)})
            if controller.estimator.disturbance:
                extras["dhat"] = H[:, -1].copy()
        dist = inputs.disturbance
        if dist is not None:
            extras.update(force=dist.forces[:, 0].copy(), current=dist.current.copy())
        produced = getattr(self.plant, "produced", None)  # a ThrusterPlant's thrust, after dead band and lag
        if produced is not None:
            thrust = np.full(n, math.nan)
            thrust[: len(produced)] = produced
            extras["produced"] = thrust
        return Trajectory(
            name=name,
            t=inputs.t.copy(),
            r=inputs.reference[:n].copy(),
            z=np.array(self.zs),
            v=v,
            y=np.array(self.ys),
            u=np.array(self.us),
            solve_time=np.array(self.times),
            ok=np.array(self.oks, dtype=bool),
            iterations=np.array(self.iters),
            active=np.array(self.actives, dtype=bool),
            status=self.statuses,
            extras=extras,
            diverged_at=diverged_at,
        )


def simulate_variant(scenario, name: str, settings, seed=None, on_step=None) -> Trajectory:
    """One variant of a scenario through the closed loop."""
    controller = EnergyMPC.from_settings(design_from_scenario(scenario), settings, power=scenario.power)
    inputs = loop_inputs(scenario, settings.state, settings.prediction_horizon, seed)
    return run_loop(controller, plant_from_scenario(scenario), inputs, name, on_step)
