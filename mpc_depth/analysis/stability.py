"""Stability of the unconstrained loop: eq. 26 of the paper, and the full linear closed loop.

Pure numerics (numbers and arrays in, numbers and arrays out). With Γ_y = I, Γ_u = αI (so the ΔU
weight is α²), Θ = βI, K_{U→u} = [1 0 … 0], I_c = 1_p and C = [1, 0], the unconstrained first move
(eqs. 20-23) for a held reference r is

    Δu(k) = g_x Δx(k) + g_y (y(k) − r) + g_u u(k−1)

    M   = S_uᵀS_u + α² I + β I_ΔᵀI_Δ                        (= H/2 of `qp.build_qp`, eq. 20)
    g_x = −e₁ᵀ M⁻¹ S_uᵀ S_x,   g_y = −e₁ᵀ M⁻¹ S_uᵀ I_c,   g_u = −e₁ᵀ M⁻¹ β I_Δᵀ 1_m

(the numbers `EnergyQP.first_move_gain()` returns as state_gain, error_gain, input_gain).

**Eq. 26.** Substituting y(k) = C x(k−1) + C Δx(k) into Δx(k+1) = A Δx(k) + B Δu(k) gives eq. 25,

    Δx(k+1) = (A + B g_x + B g_y C) Δx(k) + B g_y (C x(k−1) − r) + B g_u u(k−1),

and K_Δx = A + B g_x + B g_y C = A − B K_{U→u} M⁻¹ S_uᵀ (S_x + I_c C) is eq. 26. The paper reads its
eigenvalues as the loop's; but C x(k−1) and u(k−1) are not exogenous inputs, they are states of the
loop, and the energy term feeds u(k−1) back (g_u ≠ 0 when β > 0). So the radius of eq. 26 is not the
loop's stability margin.

**The full loop.** With the design model as the plant and r = 0, the state ξ(k) = [x(k), x(k−1),
u(k−1)] (2n + 1 = 5 states) evolves as

    Δx(k) = x(k) − x(k−1),  y(k) = C x(k),  u(k) = u(k−1) + g_x Δx(k) + g_y y(k) + g_u u(k−1),
    x(k+1) = A x(k) + B u(k),

which is linear, ξ(k+1) = Φ ξ(k) (`full_loop_matrix`). Its spectrum, measured and tested:

* n eigenvalues are exactly 0 (structural, harmless): the consistency residual
  x(k) − A x(k−1) − B u(k−1) of an arbitrary initial ξ is wiped out in one step, since x(k+1) is
  built from x(k) and u(k) by the plant equation itself.
* The other n + 1 are the closed loop proper (on states that satisfy the plant equation, the loop is
  [x(k), u(k−1)]: the plant and the controller's integrator on u).
* There is **no** eigenvalue at 1, for β = 0 as for β > 0 (at the paper's model, β = 0, α = 0.01 the
  loop's eigenvalues are 0.789 ± 0.174j and 0.728): the integrator on u is closed through y, so the
  loop has integral action and is asymptotically stable, and the free constant of the Δ-form does
  not exist in these coordinates because the plant equation pins it.

Where a unit eigenvalue does appear is the Δ-form realisation [Δx(k), y(k), u(k−1)] with the velocity
model Δx(k+1) = A Δx(k) + B Δu(k) (`delta_form_matrix`, n + 2 states). It carries Δx and u(k−1) as
independent states, one more than the physical loop has: the constant of integration that
differencing x(k+1) = A x(k) + B u(k) throws away (it is the same as a constant additive disturbance
on the plant). That direction is a constant of motion: an eigenvalue of exactly 1 for every α and β
(not only for β = 0). With β = 0 its eigenvector is the level of u alone (the pure integrator on u:
invisible in y and Δx); with β > 0 it is a level of u with the matching steady offset of y that the
energy term trades (g_y y + g_u u = 0). It is uncontrollable, from the reference and from every
state that satisfies the plant equation (its left eigenvector annihilates them), so no physical
trajectory ever excites it. The Δ-form's other eigenvalues are exactly the non-zero eigenvalues of
`full_loop_matrix`. `full_loop_radius` therefore reports max |eig Φ| in the physical coordinates,
which is the radius the user should care about: it contains neither the structural 1 of the Δ-form
nor anything else to exclude (the structural zeros do not change a maximum).

`stability_grid` computes both radii on an α × β grid with the prediction matrices built once and
one batched m × m solve and one batched eigenvalue call for the whole grid.
"""

from __future__ import annotations

import math

import numpy as np

from mpc_depth.config.grid import parse_range  # the one range grammar, shared with sweep --grid
from mpc_depth.control.prediction import Prediction, prediction_matrices
from mpc_depth.control.qp import build_qp
from mpc_depth.vehicle.model import DiscreteModel

__all__ = [
    "eq26_matrix",
    "eq26_radius",
    "full_loop_matrix",
    "full_loop_radius",
    "delta_form_matrix",
    "stability_grid",
    "parse_range",
]


def _check_siso(model: DiscreteModel) -> None:
    n = model.A.shape[0]
    if model.A.shape != (n, n) or model.B.shape != (n, 1) or model.C.shape != (1, n):
        raise ValueError(
            f"expected a single-input single-output model (A n×n, B n×1, C 1×n), found "
            f"A {model.A.shape}, B {model.B.shape}, C {model.C.shape}"
        )


def _check_weight(name: str, value) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"expected {name} >= 0 and finite, found {value!r}")
    return value


def _weights(alpha, beta) -> tuple[float, float]:
    return _check_weight("alpha", alpha), _check_weight("beta", beta)


def _prediction(model: DiscreteModel, p: int, m: int) -> Prediction:
    _check_siso(model)
    return prediction_matrices(model, int(p), int(m))


def _gains(model: DiscreteModel, p: int, m: int, alpha: float, beta: float) -> tuple[np.ndarray, float, float]:
    """(g_x as 1 × n, g_y, g_u) from the library's own QP (`EnergyQP.first_move_gain`)."""
    alpha, beta = _weights(alpha, beta)
    gain = build_qp(_prediction(model, p, m), alpha, beta, math.inf).first_move_gain()
    return np.asarray(gain.state_gain, dtype=float).reshape(1, -1), float(gain.error_gain), float(gain.input_gain)


def _spectral_radius(matrix: np.ndarray) -> float:
    return float(np.abs(np.linalg.eigvals(matrix)).max())


# ---------------------------------------------------------------------------------------------------
# eq. 26


def eq26_matrix(model: DiscreteModel, p: int, m: int, alpha: float, beta: float) -> np.ndarray:
    """K_Δx of eq. 26: A − B K_{U→u} (S_uᵀS_u + α²I + β I_ΔᵀI_Δ)⁻¹ S_uᵀ (S_x + I_c C), n × n.

    Built from `prediction_matrices` as the paper writes it; it equals A + B g_x + B g_y C with the
    gains of `EnergyQP.first_move_gain()` (tested to 1e-12).
    """
    alpha, beta = _weights(alpha, beta)
    pred = _prediction(model, p, m)
    S_u, S_x, I_c, I_d = pred.S_u, pred.S_x, pred.I_c, pred.I_delta
    M = S_u.T @ S_u + alpha**2 * np.eye(m) + beta * I_d.T @ I_d
    first_row = np.linalg.solve(M, S_u.T @ (S_x + I_c @ model.C))[:1]  # K_{U→u} M⁻¹ S_uᵀ (S_x + I_c C)
    return model.A - model.B @ first_row


def eq26_radius(model: DiscreteModel, p: int, m: int, alpha: float, beta: float) -> float:
    """max |eig K_Δx| of eq. 26 (the paper's Figure 1)."""
    return _spectral_radius(eq26_matrix(model, p, m, alpha, beta))


# ---------------------------------------------------------------------------------------------------
# the full loop


def _full_loop_from_gains(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, g_x: np.ndarray, g_y: float, g_u: float
) -> np.ndarray:
    n = A.shape[0]
    u_row = np.zeros((1, 2 * n + 1))  # u(k) as a function of ξ(k) = [x(k), x(k−1), u(k−1)]
    u_row[:, :n] = g_x + g_y * C
    u_row[:, n : 2 * n] = -g_x
    u_row[0, 2 * n] = 1.0 + g_u
    phi = np.zeros((2 * n + 1, 2 * n + 1))
    phi[:n, :n] = A
    phi[:n] += B @ u_row  # x(k+1) = A x(k) + B u(k)
    phi[n : 2 * n, :n] = np.eye(n)  # x(k) becomes the previous state
    phi[2 * n :] = u_row  # u(k) becomes the previous input
    return phi


def full_loop_matrix(model: DiscreteModel, p: int, m: int, alpha: float, beta: float) -> np.ndarray:
    """Φ of the unconstrained linear closed loop, r = 0, ξ(k+1) = Φ ξ(k), ξ = [x(k), x(k−1), u(k−1)].

    The design model is the plant; the controller is the velocity-form MPC of `controller.EnergyMPC`
    without clipping, Δu(k) = g_x Δx(k) + g_y y(k) + g_u u(k−1) with the gains of
    `EnergyQP.first_move_gain()`. (2n + 1) × (2n + 1); see the module docstring for its spectrum
    (n structural zeros, no structural unit eigenvalue).
    """
    g_x, g_y, g_u = _gains(model, p, m, alpha, beta)
    return _full_loop_from_gains(model.A, model.B, model.C, g_x, g_y, g_u)


def full_loop_radius(model: DiscreteModel, p: int, m: int, alpha: float, beta: float) -> float:
    """max |eig Φ| of `full_loop_matrix`: the decay rate per sample of the unconstrained loop.

    Nothing is excluded: the physical coordinates have no structural eigenvalue at 1 (the one of the
    Δ-form, `delta_form_matrix`, is uncontrollable and does not exist here), and the n structural
    zeros cannot change the maximum. Below 1 means asymptotically stable.
    """
    return _spectral_radius(full_loop_matrix(model, p, m, alpha, beta))


def delta_form_matrix(model: DiscreteModel, p: int, m: int, alpha: float, beta: float) -> np.ndarray:
    """The same loop in Δ-form coordinates s = [Δx(k), y(k), u(k−1)], s(k+1) = Ψ s(k), r = 0.

    Δx(k+1) = A Δx(k) + B Δu(k), y(k+1) = y(k) + C Δx(k+1), u(k) = u(k−1) + Δu(k). (n + 2) × (n + 2).
    It has an eigenvalue of exactly 1 for every α, β (the integration constant the Δ-form carries as
    an extra state; uncontrollable); its other eigenvalues are the non-zero ones of
    `full_loop_matrix`. Kept for analysis and tests; `full_loop_radius` does not use it.
    """
    g_x, g_y, g_u = _gains(model, p, m, alpha, beta)
    A, B, C = model.A, model.B, model.C
    n = A.shape[0]
    psi = np.zeros((n + 2, n + 2))
    psi[:n, :n] = A
    psi[n, :n] = (C @ A).ravel()
    psi[n, n] = 1.0
    psi[n + 1, n + 1] = 1.0
    b_delta = np.vstack([B, C @ B, [[1.0]]])  # where Δu(k) enters
    g = np.hstack([g_x, [[g_y]], [[g_u]]])  # Δu(k) = g s(k)
    return psi + b_delta @ g


# ---------------------------------------------------------------------------------------------------
# the grid


def stability_grid(model: DiscreteModel, p: int, m: int, alphas, betas) -> dict[str, np.ndarray]:
    """Both radii on the α × β grid.

    Returns {"alpha": (nα,), "beta": (nβ,), "eq26_radius": (nα, nβ), "full_loop_radius": (nα, nβ)};
    cell [i, j] is alphas[i], betas[j]. The prediction matrices are built once; the m × m solves
    and the eigenvalue problems of all cells are done as batches. Agrees with `eq26_radius` and
    `full_loop_radius` cell by cell to 1e-12 (tested). At α = β = 0 the matrix S_uᵀS_u is solved
    alone; for the paper's model its condition number is ~1e10, so there the radii of any two
    ways of solving agree to ~1e-8 only.
    """
    alphas = np.atleast_1d(np.asarray(alphas, dtype=float))
    betas = np.atleast_1d(np.asarray(betas, dtype=float))
    if alphas.ndim != 1 or betas.ndim != 1 or alphas.size == 0 or betas.size == 0:
        raise ValueError("expected alphas and betas as non-empty 1-d sequences of numbers")
    for name, values in (("alpha", alphas), ("beta", betas)):
        bad = values[~np.isfinite(values) | (values < 0)]
        if bad.size:
            raise ValueError(f"expected every {name} >= 0 and finite, found {bad[0]!r}")
    pred = _prediction(model, p, m)
    A, B, C = model.A, model.B, model.C
    n = A.shape[0]
    S_u, S_x, I_c, I_d = pred.S_u, pred.S_x, pred.I_c, pred.I_delta
    StS = S_u.T @ S_u
    DtD = I_d.T @ I_d
    a2 = (alphas**2)[:, None, None, None]
    bb = betas[None, :, None, None]
    M = StS + a2 * np.eye(m) + bb * DtD  # (nα, nβ, m, m)
    e1 = np.zeros((m, 1))
    e1[0] = 1.0
    w = np.linalg.solve(M, np.broadcast_to(e1, M.shape[:-1] + (1,)))[..., 0]  # M⁻¹ e₁ (M symmetric)
    g_x = -w @ (S_u.T @ S_x)  # (nα, nβ, n)
    g_y = -w @ (S_u.T @ I_c.ravel())  # (nα, nβ)
    g_u = -(w @ (I_d.T @ np.ones(m))) * betas[None, :]
    # eq. 26: A + B (g_x + g_y C)
    gain = g_x + g_y[..., None] * C.ravel()
    K = A + B.ravel()[:, None] * gain[..., None, :]
    # full loop, as in _full_loop_from_gains
    u_row = np.concatenate([gain, -g_x, (1.0 + g_u)[..., None]], axis=-1)  # (nα, nβ, 2n+1)
    phi = np.zeros(u_row.shape[:-1] + (2 * n + 1, 2 * n + 1))
    phi[..., :n, :n] = A
    phi[..., :n, :] += B.ravel()[:, None] * u_row[..., None, :]
    phi[..., n : 2 * n, :n] = np.eye(n)
    phi[..., 2 * n, :] = u_row
    return {
        "alpha": alphas.copy(),
        "beta": betas.copy(),
        "eq26_radius": np.abs(np.linalg.eigvals(K)).max(axis=-1),
        "full_loop_radius": np.abs(np.linalg.eigvals(phi)).max(axis=-1),
    }


def stability_rows(grid: dict[str, np.ndarray]) -> list[dict]:
    """The rows of stability.csv from a `stability_grid` result: one per (α, β), α varying slowest."""
    eq26, full = grid["eq26_radius"], grid["full_loop_radius"]
    return [
        {
            "alpha": float(a),
            "beta": float(b),
            "eq26_radius": float(eq26[i, j]),
            "full_loop_radius": float(full[i, j]),
            "stable": bool(full[i, j] < 1.0),
        }
        for i, a in enumerate(grid["alpha"])
        for j, b in enumerate(grid["beta"])
    ]
