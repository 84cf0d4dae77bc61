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

from mpc_depth.kernel import plant_step


class HeavePlant:
    """(M / (1 − x)) z'' + (d1 + d2 |z'|) z' = u, integrated over one sample with u held."""

    def __init__(
        self,
        mass: float,
        linear_damping: float,
        quadratic_damping: float,
        sample_time: float,
        uncertainty: float = 0.0,
        substeps: int = 4,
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

    def step(self, z: float, v: float, u: float) -> tuple[float, float]:
        """The state one sample later (kernel.plant_step: RK4 with u held)."""
        return plant_step(z, v, u, *self.coefficients, False, (), 0.0)

    def step_forced(self, z: float, v: float, u: float, forces, current: float = 0.0) -> tuple[float, float]:
        """`step` with an external force and a vertical current (disturbance.py):

            M v' = u + f(t) − (d1 + d2 |v − w|)(v − w),   z' = v

        `forces` holds f (N, positive down) at the 2·substeps + 1 times t_k + j·h/2 (RK4 evaluates
        each sub-step at its start, middle and end); the current w (m/s, positive down) is held over
        the sample. With forces all 0 and w = 0 this is `step` bit for bit (tested)."""
        return plant_step(z, v, u, *self.coefficients, True, forces, current)


def noise_sigma_from_dbw(dbw: float) -> float:
    """Standard deviation in metres of noise whose power is `dbw` dB in mm² (28 dBW -> 0.02512 m)."""
    return math.sqrt(10.0 ** (dbw / 10.0)) * 1e-3


def measurement_noise(sigma: float, n_samples: int, seed: int | np.random.SeedSequence) -> np.ndarray:
    """White Gaussian depth noise, one draw per sample, from a numpy Generator seeded by `seed`."""
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, 1.0, n_samples) * float(sigma)
