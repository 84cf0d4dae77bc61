"""The simulated vehicle: the nonlinear heave dynamics of eq. 27, and the depth sensor's noise.

The controller's design model (`model.py`) is eq. 27 linearised at v_z = 0 and discretised exactly;
this plant keeps the |z'| damping term and integrates it with fixed-step RK4 while u is held over
the sample (zero-order hold). The model uncertainty x of the paper's section 4.4 scales the
plant's continuous-time A_c by (1 − x) with B_c kept; for the output z that is the same as the
mass M/(1 − x) with the damping coefficients unchanged, which is how it is applied here.
"""

from __future__ import annotations

import math

import numpy as np

from mpc_depth.config.plant import depth_state
from mpc_depth.kernel import PLANT_HEAVE, PLANT_LINEAR, linear_state_ok, linear_step, output_of, plant_step, state_ok
from mpc_depth.vehicle.model import rest_state


class HeavePlant:
    """(M / (1 − x)) z'' + (d1 + d2 |z'|) z' = u − buoyancy, integrated over one sample with u held.

    The closed loop steps every plant through the same few methods (`initial`, `depth`, `within`,
    `advance`, `advance_forced`), on its state as a tuple: here (z, v)."""

    kind = PLANT_HEAVE
    n_states = 2
    state_names = ("z", "v")
    depth_state = 0
    rate_index = 1

    def __init__(
        self,
        mass: float,
        linear_damping: float,
        quadratic_damping: float,
        sample_time: float,
        uncertainty: float = 0.0,
        substeps: int = 4,
        buoyancy: float = 0.0,
    ) -> None:
        if not uncertainty < 1.0:
            raise ValueError(f"expected uncertainty x < 1, found {uncertainty}")
        self.mass = float(mass) / (1.0 - float(uncertainty))
        self.linear_damping = float(linear_damping)
        self.quadratic_damping = float(quadratic_damping)
        self.sample_time = float(sample_time)
        self.substeps = int(substeps)
        inv_m = 1.0 / self.mass
        # (1/M, d1/M, d2/M, h, substeps): the numbers kernel.plant_step takes
        self.coefficients = (
            inv_m,
            self.linear_damping * inv_m,
            self.quadratic_damping * inv_m,
            self.sample_time / self.substeps,
            self.substeps,
        )
        self.force = -float(buoyancy)  # N, positive down: a buoyant vehicle is pushed up

    def step(self, z: float, v: float, u: float) -> tuple[float, float]:
        """The state one sample later (kernel.plant_step: RK4 with u held)."""
        return plant_step(z, v, u + self.force, *self.coefficients, False, (), 0.0)

    # -- the closed loop's plant interface ------------------------------------------------------

    def initial(self, depth: float, velocity: float) -> tuple[float, float]:
        return (float(depth), float(velocity))

    def depth(self, x) -> float:
        return x[0]

    def within(self, x, depth: float, r: float) -> bool:
        """Whether the state is inside the runaway bounds (kernel.state_ok)."""
        return bool(state_ok(x[0], x[1], r))

    def advance(self, x, u: float) -> tuple[float, float]:
        return plant_step(x[0], x[1], u + self.force, *self.coefficients, False, (), 0.0)

    def advance_forced(self, x, u: float, forces, current: float) -> tuple[float, float]:
        return plant_step(x[0], x[1], u + self.force, *self.coefficients, True, forces, current)

    def numbers(self) -> tuple:
        """The compiled loop's row of heave numbers (kernel.RunParams.plant)."""
        return (self.mass, self.linear_damping, self.quadratic_damping, self.sample_time, self.substeps, self.force)

    def step_forced(self, z: float, v: float, u: float, forces, current: float = 0.0) -> tuple[float, float]:
        """`step` with an external force and a vertical current (disturbance.py):

            M v' = u + f(t) − (d1 + d2 |v − w|)(v − w),   z' = v

        `forces` holds f (N, positive down) at the 2·substeps + 1 times t_k + j·h/2 (RK4 evaluates
        each sub-step at its start, middle and end); the current w (m/s, positive down) is held over
        the sample. With forces all 0 and w = 0 this is `step` bit for bit (tested)."""
        return plant_step(z, v, u + self.force, *self.coefficients, True, forces, current)


class LinearPlant:
    """x(k+1) = A_d x(k) + B_d u(k), depth = C x: a linear model stepped exactly (its zero-order
    hold is exact for u held over the sample), with the closed loop's plant interface."""

    kind = PLANT_LINEAR

    def __init__(self, A_d, B_d, C, sample_time: float, state_names: tuple[str, ...], rate_index: int = -1) -> None:
        A_d = np.asarray(A_d, dtype=float)
        n = A_d.shape[0]
        self.n_states = n
        self.sample_time = float(sample_time)
        self.state_names = tuple(state_names)
        self.rate_index = int(rate_index)
        self.matrix = tuple(
            float(v)
            for v in np.concatenate([A_d.ravel(), np.asarray(B_d, float).ravel(), np.asarray(C, float).ravel()])
        )  # A_d by rows, B_d, C: kernel.linear_step's F
        self._C = np.asarray(C, dtype=float).ravel()
        self.depth_state = depth_state(self._C)

    def initial(self, depth: float, velocity: float) -> tuple[float, ...]:
        return rest_state(self._C, self.rate_index, depth, velocity)

    def depth(self, x) -> float:
        n = self.n_states
        return output_of(self.matrix, n * n + n, x, 0, n)

    def within(self, x, depth: float, r: float) -> bool:
        return bool(linear_state_ok(self.n_states, x, depth, r))

    def advance(self, x, u: float) -> tuple[float, ...]:
        out = [0.0] * self.n_states
        linear_step(self.n_states, x, u, self.matrix, out)
        return tuple(out)

    def advance_forced(self, x, u: float, forces, current: float) -> tuple[float, ...]:
        raise NotImplementedError("a linear plant takes no disturbance (the scenario check refuses it)")


class ThrusterPlant:
    """A plant behind its thrusters: the commanded thrust u passes a dead band and a first-order lag
    (vehicle/thruster.py's ThrusterMap: `deadband`, `time_constant`) before the vehicle feels it. The
    controller is not told: it plans with its design model and meets them as model mismatch, as a
    real controller would.

    The dead band: c = 0 when one thruster's share |u|/count is below `deadband`, else c = u. The
    lag: τ f' = c − f, so over a sample with c held f(s) = c + (f(t_k) − c) e^(−s/τ), exactly. A heave
    plant feels f at each RK4 stage time (as an external force, disturbance.py's mechanism, beside any
    disturbance of its own); a linear or Python plant, whose step holds its input, gets the sample's
    mean thrust c + (f(t_k) − c)(τ/Tc)(1 − e^(−Tc/τ)). `produced` holds each sample's mean thrust (the
    trajectory's `produced` column). The lag's state f lives here, reset by `initial` (one run per
    `initial`, as the loop calls it)."""

    def __init__(self, inner, tmap, sample_time: float) -> None:
        self.inner = inner
        self.tmap = tmap
        self.kind = inner.kind
        self.n_states = inner.n_states
        self.state_names = inner.state_names
        self.depth_state = inner.depth_state
        self.rate_index = inner.rate_index
        self.sample_time = float(sample_time)
        self.tau = tmap.time_constant
        self.heave = isinstance(inner, HeavePlant)
        if self.tau is not None:
            h = self.sample_time / inner.substeps if self.heave else self.sample_time
            stages = 2 * inner.substeps + 1 if self.heave else 1
            self._decay = np.exp(-np.arange(stages) * 0.5 * h / self.tau)  # e^(−s/τ) at the stage times
            # the mean of e^(−s/τ) over the sample, τ/Tc·(1 − e^(−Tc/τ)), with expm1: 1 − exp lost every
            # digit once Tc/τ fell near the rounding (τ = 1e14 s gave 1.11, 1e300 s gave 0, so the whole command was recorded)
            self._mean = -self.tau / self.sample_time * math.expm1(-self.sample_time / self.tau)
            self._end = math.exp(-self.sample_time / self.tau)
        self.thrust = 0.0
        self.produced: list[float] = []

    def __getattr__(self, name: str):  # the inner plant's other attributes (numbers, coefficients, ...)
        return getattr(self.inner, name)

    def initial(self, depth: float, velocity: float):
        self.thrust = 0.0
        self.produced = []
        return self.inner.initial(depth, velocity)

    def depth(self, x) -> float:
        return self.inner.depth(x)

    def within(self, x, depth: float, r: float) -> bool:
        return self.inner.within(x, depth, r)

    def advance(self, x, u: float):
        return self._step(x, u, None, 0.0)

    def advance_forced(self, x, u: float, forces, current: float):
        return self._step(x, u, forces, current)

    def _step(self, x, u: float, forces, current: float):
        c = self.tmap.produced(u)
        if self.tau is None:
            self.produced.append(c)
            return self.inner.advance(x, c) if forces is None else self.inner.advance_forced(x, c, forces, current)
        f0 = self.thrust
        self.thrust = c + (f0 - c) * self._end
        self.produced.append(c + (f0 - c) * self._mean)
        if self.heave:  # the lagged thrust at the RK4 stage times, as a force
            lag = c + (f0 - c) * self._decay
            total = lag if forces is None else lag + np.asarray(forces, dtype=float)
            return self.inner.advance_forced(x, 0.0, total, current)
        mean = self.produced[-1]
        return self.inner.advance(x, mean) if forces is None else self.inner.advance_forced(x, mean, forces, current)


def noise_sigma_from_dbw(dbw: float) -> float:
    """Standard deviation in metres of noise whose power is `dbw` dB in mm² (28 dBW -> 0.02512 m)."""
    return math.sqrt(10.0 ** (dbw / 10.0)) * 1e-3


def measurement_noise(sigma: float, n_samples: int, seed: int | np.random.SeedSequence) -> np.ndarray:
    """White Gaussian depth noise, one draw per sample, from a numpy Generator seeded by `seed`."""
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, 1.0, n_samples) * float(sigma)
