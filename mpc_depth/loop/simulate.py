"""The closed loop: a controller variant on the nonlinear plant with a noisy depth sensor.

Timing (the paper's): at t_k = k·Tc the depth is measured, u(k) is computed and held over
[t_k, t_k + Tc). Δx(0) = 0 and u(−1) = 0. Every variant of a scenario sees the same noise
sequence (drawn from the scenario's seed), so differences between variants are the controllers'.
"""

from __future__ import annotations

import functools
import math
import json
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from mpc_depth.control.controller import EnergyMPC
from mpc_depth.vehicle.disturbance import PlantDisturbance, plant_disturbance
from mpc_depth.vehicle.model import DiscreteModel, Vehicle, design_model
from mpc_depth.vehicle.plant import HeavePlant, measurement_noise
from mpc_depth.kernel import STATE_CODES, initial_state, state_increment, state_ok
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
    # the time (s) of the first sample whose state left loopcore's runaway bounds or was not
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
    return HeavePlant(p.mass, p.linear_damping, p.quadratic_damping, scenario.sample_time,
                      uncertainty=p.uncertainty, substeps=p.substeps)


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
    return LoopInputs(t=_times(n, ts), reference=ref, noise=noise, z0=float(scenario.initial.depth),
                      v0=float(scenario.initial.velocity), state=state, disturbance=dist)


def run_loop(controller: EnergyMPC, plant: HeavePlant, inputs: LoopInputs, name: str = "mpc",
             on_step=None) -> Trajectory:
    """Step the closed loop over all samples. Plain floats in the loop; arrays only to record.

    The controller's state increment comes from the vehicle (`true`), an internal model (`model`),
    finite differences of the noisy depth (`measured`) or the Kalman filter of `state: kalman`
    (controller.estimator), which also hands the controller the filtered depth ẑ(k|k) in place of
    y(k); the trajectory's `y` stays the measured depth. The plant is disturbed by
    `inputs.disturbance` when there is one. `on_step(k, dx0, dx1, y, reference, u_prev, result)`,
    when given, sees every controller call with the y the controller saw (the solver comparison
    replays each step's QP on other back-ends from it).
    """
    n = len(inputs.t)
    p = controller.horizon[0]
    ref = inputs.reference
    ref_list = ref.tolist()
    noise = inputs.noise.tolist()
    preview = controller.reference_preview
    kind = STATE_CODES[inputs.state]
    A = controller.model.A
    B = controller.model.B.ravel()
    kf = controller.estimator if inputs.state == "kalman" else None
    gains = (0.0, 0.0, 0.0, 0.0)
    if inputs.state == "kalman":
        if kf is None:
            raise ValueError("state 'kalman' needs a controller with its Kalman filter (EnergyMPC.from_settings "
                             "with state: kalman)")
        gains = (float(kf.L[0]), float(kf.L[1]), float(kf.L[2]) if kf.disturbance else 0.0,
                 1.0 if kf.disturbance else 0.0)
    params = tuple(float(a) for a in A.ravel()) + (float(B[0]), float(B[1]), plant.sample_time) + gains
    dist = inputs.disturbance
    if dist is not None:
        forces = dist.forces.tolist()
        currents = dist.current.tolist()

    z, v = inputs.z0, inputs.v0
    state = list(initial_state(z, v))
    u_prev = 0.0
    zs, vs, ys, us = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
    times, oks, iters, actives, statuses = [0.0] * n, [True] * n, [0] * n, [False] * n, [""] * n
    zh, vh, dh = ([0.0] * n, [0.0] * n, [0.0] * n) if kf is not None else (None, None, None)
    stopped = n
    step, plant_step = controller.step, plant.step  # bound once: the loop runs thousands of samples
    for k in range(n):
        if not state_ok(z, v, ref_list[k]):  # diverged: stop before any solver sees the state
            stopped = k
            break
        y = z + noise[k]
        dx0, dx1, y_ctrl = state_increment(kind, k, z, v, y, u_prev, state, params)
        if kf is not None:
            zh[k], vh[k], dh[k] = state[2], state[3], state[8]
        reference = ref[k + 1:k + 1 + p] if preview else ref_list[k]
        res = step(k, dx0, dx1, y_ctrl, reference, u_prev)
        if on_step is not None:
            on_step(k, dx0, dx1, y_ctrl, reference, u_prev, res)
        u = res.u
        zs[k], vs[k], ys[k], us[k] = z, v, y, u
        times[k], oks[k], iters[k], actives[k], statuses[k] = res.solve_time, res.ok, res.iterations, res.active, res.status
        if dist is None:
            z, v = plant_step(z, v, u)
        else:
            z, v = plant.step_forced(z, v, u, forces[k], currents[k])
        u_prev = u
    diverged_at = None
    if stopped < n:
        nan = math.nan
        for k in range(stopped, n):
            zs[k] = vs[k] = ys[k] = us[k] = times[k] = nan
            statuses[k] = "diverged"
            if kf is not None:
                zh[k] = vh[k] = dh[k] = nan
        diverged_at = float(inputs.t[stopped])
    extras: dict[str, np.ndarray] = {}
    if kf is not None:
        extras.update(zhat=np.array(zh), vhat=np.array(vh))
        if kf.disturbance:
            extras["dhat"] = np.array(dh)
    if dist is not None:
        extras.update(force=dist.forces[:, 0].copy(), current=dist.current.copy())
    return Trajectory(
        name=name, t=inputs.t.copy(), r=ref[:n].copy(), z=np.array(zs), v=np.array(vs), y=np.array(ys),
        u=np.array(us), solve_time=np.array(times), ok=np.array(oks, dtype=bool), iterations=np.array(iters),
        active=np.array(actives, dtype=bool), status=statuses, extras=extras, diverged_at=diverged_at,
    )


def simulate_variant(scenario, name: str, settings, seed=None, on_step=None) -> Trajectory:
    """One variant of a scenario through the closed loop."""
    controller = EnergyMPC.from_settings(design_from_scenario(scenario), settings, power=scenario.power)
    inputs = loop_inputs(scenario, settings.state, settings.prediction_horizon, seed)
    return run_loop(controller, plant_from_scenario(scenario), inputs, name, on_step)

