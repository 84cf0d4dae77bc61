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
from mpc_depth.kernel import STATE_CODES, initial_state, state_increment, state_ok
from mpc_depth.vehicle.disturbance import PlantDisturbance, plant_disturbance
from mpc_depth.vehicle.model import DiscreteModel, Vehicle, design_model
from mpc_depth.vehicle.plant import HeavePlant, measurement_noise
from mpc_depth.vehicle.reference import reference_signal


@dataclass
class Trajectory:
    """One closed-loop run, sample by sample."""

    name: str
    t: np.ndarray
    r: np.ndarray  # reference r(k)
    z: np.ndarray  # true depth
    v: np.ndarray  # true heave velocity
    y: np.ndarray  # measured depth
    u: np.ndarray  # applied input
    solve_time: np.ndarray  # s per step
    ok: np.ndarray  # bool, the back-end solved
    iterations: np.ndarray
    active: np.ndarray  # bool, a bound was active
    status: list[str] = field(default_factory=list)
    # per-sample series of the extended loop, by name: zhat, vhat (and dhat) of the Kalman
    # filter; force (N, the external force at t_k) and current (m/s) of a disturbed plant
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


def design_from_scenario(scenario) -> DiscreteModel:
    """The controller's model: the scenario's nominal vehicle, linearised at v_z = 0, ZOH."""
    plant = scenario.plant
    vehicle = Vehicle(plant.mass, plant.linear_damping, plant.quadratic_damping)
    return design_model(vehicle, scenario.sample_time)


def plant_from_scenario(scenario) -> HeavePlant:
    p = scenario.plant
    return HeavePlant(
        p.mass,
        p.linear_damping,
        p.quadratic_damping,
        scenario.sample_time,
        uncertainty=p.uncertainty,
        substeps=p.substeps,
    )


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


def _increment_params(controller: EnergyMPC, plant: HeavePlant, inputs: LoopInputs) -> tuple:
    """The state increment's parameters (kernel's module docstring), with the Kalman gains of
    `state: kalman`."""
    kf = controller.estimator if inputs.state == "kalman" else None
    gains = (0.0, 0.0, 0.0, 0.0)
    if inputs.state == "kalman":
        if kf is None:
            raise ValueError(
                "state 'kalman' needs a controller with its Kalman filter (EnergyMPC.from_settings with state: kalman)"
            )
        gains = (
            float(kf.L[0]),
            float(kf.L[1]),
            float(kf.L[2]) if kf.disturbance else 0.0,
            1.0 if kf.disturbance else 0.0,
        )
    A = controller.model.A
    B = controller.model.B.ravel()
    return tuple(float(a) for a in A.ravel()) + (float(B[0]), float(B[1]), plant.sample_time) + gains


def run_loop(
    controller: EnergyMPC, plant: HeavePlant, inputs: LoopInputs, name: str = "mpc", on_step=None
) -> Trajectory:
    """Step the closed loop over all samples. Plain floats in the loop; arrays only to record.

    The controller's state increment comes from the vehicle (`true`), an internal model (`model`),
    finite differences of the noisy depth (`measured`) or the Kalman filter of `state: kalman`
    (controller.estimator), which also hands the controller the filtered depth ẑ(k|k) in place of
    y(k); the trajectory's `y` stays the measured depth. The plant is disturbed by
    `inputs.disturbance` when there is one. `on_step(k, dx0, dx1, y, reference, u_prev, result)`,
    when given, sees every controller call with the y the controller saw (the solver comparison
    replays each step's QP on other back-ends from it). One sample is the compiled loop's
    (kernel.block_loop): runaway check, measure, estimate, plan with the failure policy and
    clipping (EnergyMPC.step), record, plant step.
    """
    n = len(inputs.t)
    p = controller.horizon[0]
    ref = inputs.reference
    ref_list = ref.tolist()
    noise = inputs.noise.tolist()
    preview = controller.reference_preview
    kind = STATE_CODES[inputs.state]
    kalman = inputs.state == "kalman"
    params = _increment_params(controller, plant, inputs)
    dist = inputs.disturbance
    if dist is not None:
        forces, currents = dist.forces.tolist(), dist.current.tolist()
    z, v = inputs.z0, inputs.v0
    state = list(initial_state(z, v))
    u_prev = 0.0
    rec = _Record(n, kalman)
    step, plant_step = controller.step, plant.step  # bound once: the loop runs thousands of samples
    for k in range(n):
        if not state_ok(z, v, ref_list[k]):  # diverged: stop before any solver sees the state
            rec.stop(k)
            break
        y = z + noise[k]
        dx0, dx1, y_ctrl = state_increment(kind, k, z, v, y, u_prev, state, params)
        if kalman:
            rec.zh[k], rec.vh[k], rec.dh[k] = state[2], state[3], state[8]
        reference = ref[k + 1 : k + 1 + p] if preview else ref_list[k]
        res = step(k, dx0, dx1, y_ctrl, reference, u_prev)
        if on_step is not None:
            on_step(k, dx0, dx1, y_ctrl, reference, u_prev, res)
        u = res.u
        rec.zs[k], rec.vs[k], rec.ys[k], rec.us[k] = z, v, y, u
        rec.times[k], rec.oks[k], rec.iters[k], rec.actives[k], rec.statuses[k] = (
            res.solve_time,
            res.ok,
            res.iterations,
            res.active,
            res.status,
        )
        if dist is None:
            z, v = plant_step(z, v, u)
        else:
            z, v = plant.step_forced(z, v, u, forces[k], currents[k])
        u_prev = u
    return rec.trajectory(name, inputs, controller, n)


class _Record:
    """run_loop's per-sample records, as lists (a list's item assignment is faster than an array's)."""

    def __init__(self, n: int, kalman: bool) -> None:
        self.zs, self.vs, self.ys, self.us = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
        self.times, self.oks, self.iters = [0.0] * n, [True] * n, [0] * n
        self.actives, self.statuses = [False] * n, [""] * n
        self.kalman = kalman
        self.zh, self.vh, self.dh = ([0.0] * n, [0.0] * n, [0.0] * n) if kalman else ([], [], [])
        self.stopped = n

    def stop(self, k: int) -> None:
        """The run diverged at sample k: NaN from there on."""
        self.stopped = k
        nan = math.nan
        for j in range(k, len(self.zs)):
            self.zs[j] = self.vs[j] = self.ys[j] = self.us[j] = self.times[j] = nan
            self.statuses[j] = "diverged"
            if self.kalman:
                self.zh[j] = self.vh[j] = self.dh[j] = nan

    def trajectory(self, name: str, inputs: LoopInputs, controller: EnergyMPC, n: int) -> Trajectory:
        diverged_at = float(inputs.t[self.stopped]) if self.stopped < n else None
        extras: dict[str, np.ndarray] = {}
        if self.kalman:
            extras.update(zhat=np.array(self.zh), vhat=np.array(self.vh))
            if controller.estimator.disturbance:
                extras["dhat"] = np.array(self.dh)
        dist = inputs.disturbance
        if dist is not None:
            extras.update(force=dist.forces[:, 0].copy(), current=dist.current.copy())
        return Trajectory(
            name=name,
            t=inputs.t.copy(),
            r=inputs.reference[:n].copy(),
            z=np.array(self.zs),
            v=np.array(self.vs),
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
