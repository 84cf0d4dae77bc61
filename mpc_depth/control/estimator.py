"""A steady-state Kalman filter on the design model, for `controller.state: kalman`.

It estimates depth and heave velocity (and, with `kalman_disturbance: true`, a constant force d
entering with the input) from the noisy depth alone:

    x(k+1) = A x(k) + B (u(k) + d(k) + w(k)),   d(k+1) = d(k) + w_d(k),   y(k) = z(k) + n(k)

with w ~ N(0, σ_f²) a force noise per sample (`kalman_process_std`, N) that stands for what the
linear model leaves out (the |z'| damping, unmodelled forces), w_d ~ N(0, σ_d²) the random walk of
the disturbance (`kalman_disturbance_std`, N per sample) and n ~ N(0, σ_n²) the sensor noise
(`kalman_measurement_std`, the scenario's noise sigma unless given; at least 0.1 mm so that a
noise-free scenario still gives a well-posed filter). So Q = σ_f² B Bᵀ (⊕ σ_d²) and R = σ_n².

The gain is the steady-state one, used from the first sample: the a-priori covariance P solves the
filter's discrete algebraic Riccati equation

    P = A P Aᵀ − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ + Q,     L = P Cᵀ (C P Cᵀ + R)⁻¹

solved here by the structure-preserving doubling algorithm (quadratically convergent; the tests
check it against scipy.linalg.solve_discrete_are). Each sample: x̂(k|k−1) = A x̂(k−1|k−1) +
B (u(k−1) + d̂), x̂(k|k) = x̂(k|k−1) + L (y(k) − C x̂(k|k−1)); the controller gets Δx̂(k|k) and the
filtered depth C x̂(k|k) in place of the noisy y(k). Initial estimate: the scenario's initial state,
d̂ = 0. The closed loop (simulate.py) runs these equations inline on floats; `KalmanFilter.run`
is the same filter in matrix form, for tests and offline use.

Defaults σ_f = 0.5 N and σ_d = 0.05 N/sample. On the paper's step (β = 1e-4, 5 seeds) σ_f = 0.5 N
gives about the least steady true-depth error (1.9 mm; true-state feedback 3.7 mm); over σ_f from
0.2 to 2 N the energy moves by 6 % (38,400 to 40,800 N²) and that error stays within 1.9–3.1 mm;
at 0.1 N the filter lags (3.3 mm). The disturbance state costs some of the gain when there is no
disturbance (3.7 mm, 40,900 N²) and removes the bias when there is one (tests/test_estimator.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpc_depth.vehicle.model import DiscreteModel


@dataclass(frozen=True)
class KalmanFilter:
    """The filter's matrices and its steady-state gain (states z, v, and d when `disturbance`)."""

    A: np.ndarray  # n × n
    B: np.ndarray  # n (the input's column)
    C: np.ndarray  # n (depth row)
    Q: np.ndarray  # n × n process noise covariance
    R: float  # measurement noise variance, m²
    P: np.ndarray  # a-priori steady-state covariance (the DARE's solution)
    L: np.ndarray  # n, gain of the filtered (current) estimate
    disturbance: bool

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def posterior(self) -> np.ndarray:
        """Steady-state covariance of the filtered estimate, (I − L C) P."""
        return (np.eye(self.n_states) - np.outer(self.L, self.C)) @ self.P

    def run(self, y: np.ndarray, u: np.ndarray, x0) -> np.ndarray:
        """Filtered estimates x̂(k|k), one row per sample, for measured depths `y` and applied inputs
        `u` (u[k] applied after the estimate at k); `x0` the initial estimate (z, v[, d])."""
        y = np.asarray(y, dtype=float)
        u = np.asarray(u, dtype=float)
        x = np.zeros(self.n_states)
        x[: len(x0)] = x0
        out = np.empty((y.size, self.n_states))
        for k in range(y.size):
            if k:
                x = self.A @ x + self.B * u[k - 1]
            x = x + self.L * (y[k] - self.C @ x)
            out[k] = x
        return out


def doubling_dare(
    F: np.ndarray, G: np.ndarray, Q: np.ndarray, R: np.ndarray, tol: float = 1e-13, max_iter: int = 200
) -> np.ndarray:
    """X = Fᵀ X F − Fᵀ X G (R + Gᵀ X G)⁻¹ Gᵀ X F + Q by the structure-preserving doubling algorithm
    (Chu, Fan & Lin 2005): A₀ = F, G₀ = G R⁻¹ Gᵀ, H₀ = Q, W = I + G_k H_k,
    A_{k+1} = A_k W⁻¹ A_k, G_{k+1} = G_k + A_k W⁻¹ G_k A_kᵀ, H_{k+1} = H_k + A_kᵀ H_k W⁻¹ A_k → X."""
    n = F.shape[0]
    a = np.array(F, dtype=float)
    g = G @ np.linalg.solve(np.atleast_2d(R), G.T)
    h = np.array(Q, dtype=float)
    eye = np.eye(n)
    for _ in range(max_iter):
        w = eye + g @ h
        wa = np.linalg.solve(w, a)
        wg = np.linalg.solve(w, g)
        h_next = h + a.T @ h @ wa
        g = g + a @ wg @ a.T
        a = a @ wa
        h_next = 0.5 * (h_next + h_next.T)
        if np.max(np.abs(h_next - h)) <= tol * max(1.0, np.max(np.abs(h_next))):
            return h_next
        h = h_next
    raise ArithmeticError(f"the doubling iteration for the Riccati equation did not converge in {max_iter} steps")


def kalman_filter(
    model: DiscreteModel,
    process_std: float,
    measurement_std: float,
    disturbance: bool = False,
    disturbance_std: float = 0.05,
) -> KalmanFilter:
    """The steady-state filter of the module docstring on the (z, v) design model."""
    if not (process_std > 0 and measurement_std > 0 and (not disturbance or disturbance_std > 0)):
        raise ValueError(
            f"expected positive noise standard deviations, found process {process_std!r}, "
            f"measurement {measurement_std!r}, disturbance {disturbance_std!r}"
        )
    A, B, C = model.A, model.B.ravel(), model.C.ravel()
    n = A.shape[0]
    if disturbance:
        Aa = np.zeros((n + 1, n + 1))
        Aa[:n, :n] = A
        Aa[:n, n] = B
        Aa[n, n] = 1.0
        Ba = np.append(B, 0.0)
        Ca = np.append(C, 0.0)
        Q = np.zeros((n + 1, n + 1))
        Q[:n, :n] = process_std**2 * np.outer(B, B)
        Q[n, n] = disturbance_std**2
        A, B, C = Aa, Ba, Ca
    else:
        Q = process_std**2 * np.outer(B, B)
    R = float(measurement_std) ** 2
    P = doubling_dare(A.T, C[:, None], Q, np.array([[R]]))
    L = P @ C / (C @ P @ C + R)
    return KalmanFilter(A=A, B=B, C=C, Q=Q, R=R, P=P, L=L, disturbance=bool(disturbance))


def kalman_from_settings(model: DiscreteModel, settings) -> KalmanFilter:
    """The filter of a resolved variant (`Scenario.variants()` fills in the measurement std)."""
    if settings.kalman_measurement_std is None:
        raise ValueError(
            "kalman_measurement_std is not set: take the settings from Scenario.variants(), "
            "which fills it in from the scenario's noise"
        )
    return kalman_filter(
        model,
        settings.kalman_process_std,
        settings.kalman_measurement_std,
        settings.kalman_disturbance,
        settings.kalman_disturbance_std,
    )
