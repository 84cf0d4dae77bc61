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


class HeavePlant:
    """(M / (1 − x)) z'' + (d1 + d2 |z'|) z' = u, integrated over one sample with u held."""

    def __init__(self, mass: float, linear_damping: float, quadratic_damping: float, sample_time: float,
                 uncertainty: float = 0.0, substeps: int = 4) -> None:
        if not uncertainty < 1.0:
            raise ValueError(f"expected uncertainty x < 1, found {uncertainty}")
        self.mass = float(mass) / (1.0 - float(uncertainty))
        self.linear_damping = float(linear_damping)
        self.quadratic_damping = float(quadratic_damping)
        self.sample_time = float(sample_time)
        self.substeps = int(substeps)

    def step(self, z: float, v: float, u: float) -> tuple[float, float]:
        """The state one sample later. Plain floats throughout: numpy scalars here double the run time.

        RK4 on v' = (u − (d1 + d2|v|) v)/M with z' = v; the stages of z are the v stages, so z
        needs no evaluation of its own. |v| is written as a comparison (cheaper than abs()).
        """
        inv_m = 1.0 / self.mass
        c1 = self.linear_damping * inv_m
        c2 = self.quadratic_damping * inv_m
        h = self.sample_time / self.substeps
        h2 = 0.5 * h
        h6 = h / 6.0
        f = float(u) * inv_m
        for _ in range(self.substeps):
            a1 = f - (c1 + c2 * (v if v >= 0.0 else -v)) * v
            v2 = v + h2 * a1
            a2 = f - (c1 + c2 * (v2 if v2 >= 0.0 else -v2)) * v2
            v3 = v + h2 * a2
            a3 = f - (c1 + c2 * (v3 if v3 >= 0.0 else -v3)) * v3
            v4 = v + h * a3
            a4 = f - (c1 + c2 * (v4 if v4 >= 0.0 else -v4)) * v4
            z += h6 * (v + 2.0 * (v2 + v3) + v4)
            v += h6 * (a1 + 2.0 * (a2 + a3) + a4)
        return z, v


    def step_forced(self, z: float, v: float, u: float, forces, current: float = 0.0) -> tuple[float, float]:
        """`step` with an external force and a vertical current (disturbance.py):

            M v' = u + f(t) − (d1 + d2 |v − w|)(v − w),   z' = v

        `forces` holds f (N, positive down) at the 2·substeps + 1 times t_k + j·h/2 (RK4 evaluates
        each sub-step at its start, middle and end); the current w (m/s, positive down) is held over
        the sample. With forces all 0 and w = 0 this is `step` to rounding (tested)."""
        inv_m = 1.0 / self.mass
        c1 = self.linear_damping * inv_m
        c2 = self.quadratic_damping * inv_m
        h = self.sample_time / self.substeps
        h2 = 0.5 * h
        h6 = h / 6.0
        w = float(current)
        fu = float(u)
        for i in range(self.substeps):
            f0 = (fu + forces[2 * i]) * inv_m
            fm = (fu + forces[2 * i + 1]) * inv_m
            f1 = (fu + forces[2 * i + 2]) * inv_m
            r = v - w
            a1 = f0 - (c1 + c2 * (r if r >= 0.0 else -r)) * r
            v2 = v + h2 * a1
            r = v2 - w
            a2 = fm - (c1 + c2 * (r if r >= 0.0 else -r)) * r
            v3 = v + h2 * a2
            r = v3 - w
            a3 = fm - (c1 + c2 * (r if r >= 0.0 else -r)) * r
            v4 = v + h * a3
            r = v4 - w
            a4 = f1 - (c1 + c2 * (r if r >= 0.0 else -r)) * r
            z += h6 * (v + 2.0 * (v2 + v3) + v4)
            v += h6 * (a1 + 2.0 * (a2 + a3) + a4)
        return z, v


def noise_sigma_from_dbw(dbw: float) -> float:
    """Standard deviation in metres of noise whose power is `dbw` dB in mm² (28 dBW -> 0.02512 m)."""
    return math.sqrt(10.0 ** (dbw / 10.0)) * 1e-3


def measurement_noise(sigma: float, n_samples: int, seed: int | np.random.SeedSequence) -> np.ndarray:
    """White Gaussian depth noise, one draw per sample, from a numpy Generator seeded by `seed`."""
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, 1.0, n_samples) * float(sigma)
