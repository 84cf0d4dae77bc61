"""The closed loop: a controller variant on the nonlinear plant with a noisy depth sensor.

Timing (the paper's): at t_k = k·Tc the depth is measured, u(k) is computed and held over
[t_k, t_k + Tc). Δx(0) = 0 and u(−1) = 0. Every variant of a scenario sees the same noise
sequence (drawn from the scenario's seed), so differences between variants are the controllers'.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from .controller import EnergyMPC
from .disturbance import PlantDisturbance, plant_disturbance
from .model import DiscreteModel, Vehicle, design_model
from .plant import HeavePlant, measurement_noise
from .reference import reference_signal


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


def loop_inputs(scenario, state: str, horizon: int, seed=None) -> LoopInputs:
    """The run's inputs; the reference and (for an integer seed) the noise are kept for the next
    runs that share them, as the variants of a scenario and the cells of a sweep do."""
    n = scenario.n_samples
    ts = scenario.sample_time
    ref = _reference(scenario.reference.model_dump_json(), n + horizon + 1, ts, float(scenario.initial.depth))
    seed = scenario.seed if seed is None else seed
    sigma = float(scenario.noise.sigma)
    noise = _noise(sigma, n, seed) if isinstance(seed, int) else measurement_noise(sigma, n, seed)
    dist = plant_disturbance(scenario.disturbance, n, ts, scenario.plant.substeps, seed)
    return LoopInputs(t=np.arange(n) * ts, reference=ref, noise=noise, z0=float(scenario.initial.depth),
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
    ts = plant.sample_time
    ref = inputs.reference
    ref_list = ref.tolist()
    noise = inputs.noise.tolist()
    preview = controller.reference_preview
    state = inputs.state
    A = controller.model.A
    B = controller.model.B.ravel()
    a00, a01, a10, a11 = (float(a) for a in A.ravel())
    b0, b1 = float(B[0]), float(B[1])
    kf = controller.estimator if state == "kalman" else None
    if state == "kalman":
        if kf is None:
            raise ValueError("state 'kalman' needs a controller with its Kalman filter (EnergyMPC.from_settings "
                             "with state: kalman)")
        l0, l1 = float(kf.L[0]), float(kf.L[1])
        l2 = float(kf.L[2]) if kf.disturbance else 0.0
        with_d = kf.disturbance
    dist = inputs.disturbance
    if dist is not None:
        forces = dist.forces.tolist()
        currents = dist.current.tolist()

    z, v = inputs.z0, inputs.v0
    z_prev, v_prev = z, v  # Δx(0) = 0
    xm0, xm1 = z, v  # internal-model state estimate
    xm0_prev, xm1_prev = z, v
    y_prev = None
    vm_prev = inputs.v0  # finite-difference velocity estimate
    xf0, xf1, xf2 = z, v, 0.0  # Kalman estimate x̂(k|k) (d̂ = xf2)
    xf0_prev = xf1_prev = None
    u_prev = 0.0
    zs, vs, ys, us = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
    times, oks, iters, actives, statuses = [0.0] * n, [True] * n, [0] * n, [False] * n, [""] * n
    zh, vh, dh = ([0.0] * n, [0.0] * n, [0.0] * n) if kf is not None else (None, None, None)
    for k in range(n):
        y = z + noise[k]
        y_ctrl = y
        if state == "true":
            dx0, dx1 = z - z_prev, v - v_prev
        elif state == "model":
            if k > 0:
                xm0, xm1 = a00 * xm0 + a01 * xm1 + b0 * u_prev, a10 * xm0 + a11 * xm1 + b1 * u_prev
            dx0, dx1 = xm0 - xm0_prev, xm1 - xm1_prev
            xm0_prev, xm1_prev = xm0, xm1
        elif state == "measured":
            if y_prev is None:
                dx0 = dx1 = 0.0
            else:
                vm = (y - y_prev) / ts
                dx0, dx1 = y - y_prev, vm - vm_prev
                vm_prev = vm
            y_prev = y
        else:  # kalman: predict with u(k−1) (+ d̂), correct with y(k)
            if k > 0:
                f = u_prev + xf2 if with_d else u_prev
                xf0, xf1 = a00 * xf0 + a01 * xf1 + b0 * f, a10 * xf0 + a11 * xf1 + b1 * f
            innovation = y - xf0
            xf0, xf1, xf2 = xf0 + l0 * innovation, xf1 + l1 * innovation, xf2 + l2 * innovation
            if xf0_prev is None:
                xf0_prev, xf1_prev = xf0, xf1
            dx0, dx1 = xf0 - xf0_prev, xf1 - xf1_prev
            xf0_prev, xf1_prev = xf0, xf1
            y_ctrl = xf0
            zh[k], vh[k], dh[k] = xf0, xf1, xf2
        reference = ref[k + 1:k + 1 + p] if preview else ref_list[k]
        res = controller.step(k, dx0, dx1, y_ctrl, reference, u_prev)
        if on_step is not None:
            on_step(k, dx0, dx1, y_ctrl, reference, u_prev, res)
        u = res.u
        zs[k], vs[k], ys[k], us[k] = z, v, y, u
        times[k], oks[k], iters[k], actives[k], statuses[k] = res.solve_time, res.ok, res.iterations, res.active, res.status
        z_prev, v_prev = z, v
        if dist is None:
            z, v = plant.step(z, v, u)
        else:
            z, v = plant.step_forced(z, v, u, forces[k], currents[k])
        u_prev = u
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
        active=np.array(actives, dtype=bool), status=statuses, extras=extras,
    )


def simulate_variant(scenario, name: str, settings, seed=None, on_step=None) -> Trajectory:
    """One variant of a scenario through the closed loop."""
    controller = EnergyMPC.from_settings(design_from_scenario(scenario), settings, power=scenario.power)
    inputs = loop_inputs(scenario, settings.state, settings.prediction_horizon, seed)
    return run_loop(controller, plant_from_scenario(scenario), inputs, name, on_step)

