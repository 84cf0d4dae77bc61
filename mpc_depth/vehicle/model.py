"""The design model: eq. 27 linearised at v_z = 0, discretised exactly (zero-order hold), and its
velocity form (eqs. 3-4).

The controller predicts with this linear model; the plant in `plant.py` is the nonlinear eq. 27.
The mismatch between the two (the |z'| damping term, and the uncertainty x) is deliberate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Vehicle:
    """Heave dynamics mass z'' + (linear_damping + quadratic_damping |z'|) z' = u (eq. 27)."""

    mass: float
    linear_damping: float
    quadratic_damping: float

    def continuous(self, velocity: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(A_c, B_c) of the heave dynamics linearised at z' = `velocity`, state [z, z']."""
        # d/dv [(d1 + d2 |v|) v] = d1 + 2 d2 |v|
        damping = self.linear_damping + 2.0 * self.quadratic_damping * abs(velocity)
        a_c = np.array([[0.0, 1.0], [0.0, -damping / self.mass]])
        b_c = np.array([[0.0], [1.0 / self.mass]])
        return a_c, b_c


@dataclass(frozen=True)
class DiscreteModel:
    """x(k+1) = A x(k) + B u(k), y(k) = C x(k); the velocity form shares A, B, C (eqs. 3-4)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    sample_time: float

    @property
    def n_states(self) -> int:
        return self.A.shape[0]


def zoh(a_c: np.ndarray, b_c: np.ndarray, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation through the matrix exponential of [[A, B], [0, 0]]."""
    n, m = b_c.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a_c
    block[:n, n:] = b_c
    from scipy.linalg import expm  # imported when first needed: scipy.linalg takes about 0.2 s

    phi = expm(block * sample_time)
    return phi[:n, :n], phi[:n, n:]


def design_model(vehicle: Vehicle, sample_time: float, velocity: float = 0.0) -> DiscreteModel:
    """The controller's model: `vehicle` linearised at `velocity`, ZOH with `sample_time`, C = [1, 0]."""
    a, b = zoh(*vehicle.continuous(velocity), sample_time)
    return DiscreteModel(A=a, B=b, C=np.array([[1.0, 0.0]]), sample_time=sample_time)
