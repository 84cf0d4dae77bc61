"""Prediction matrices of the velocity-form model (eqs. 6, 15-17), as pure functions.

Over a prediction horizon p and a control horizon m (Δu = 0 beyond m):

    Y_p(k+1) = S_x Δx(k) + I_c y(k) + S_u ΔU(k)        (p × 1)
    U(k)     = u(k-1) 1_m + I_Δ ΔU(k)                  (m × 1)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpc_depth.vehicle.model import DiscreteModel


@dataclass(frozen=True)
class Prediction:
    S_u: np.ndarray  # p × m
    S_x: np.ndarray  # p × n
    I_c: np.ndarray  # p × 1 (ones)
    I_delta: np.ndarray  # m × m lower-triangular ones

    @property
    def horizons(self) -> tuple[int, int]:
        return self.S_u.shape


def prediction_matrices(model: DiscreteModel, p: int, m: int) -> Prediction:
    """S_u, S_x, I_c, I_Δ of eq. 6 and eq. 17 for a single-input single-output model."""
    if not (1 <= m <= p):
        raise ValueError(f"expected 1 <= control_horizon <= prediction_horizon, found m={m}, p={p}")
    A, B, C = model.A, model.B, model.C
    n = A.shape[0]
    # markov[i] = C A^i B, powers[i] = C A^(i+1)
    markov = np.empty(p)
    powers = np.empty((p, n))
    a_pow = np.eye(n)
    for i in range(p):
        markov[i] = (C @ a_pow @ B).item()
        a_pow = a_pow @ A
        powers[i] = (C @ a_pow).ravel()
    step_resp = np.cumsum(markov)  # step_resp[i] = sum_{j=0}^{i} C A^j B
    S_x = np.cumsum(powers, axis=0)  # row i: sum_{j=1}^{i+1} C A^j
    S_u = np.zeros((p, m))
    for j in range(m):
        S_u[j:, j] = step_resp[: p - j]
    return Prediction(S_u=S_u, S_x=S_x, I_c=np.ones((p, 1)), I_delta=np.tril(np.ones((m, m))))
