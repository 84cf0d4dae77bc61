"""The energy-augmented condensed QP (eqs. 14, 19-22), built once per controller.

With Γ_y = I, Γ_u = αI and Θ = βI, the cost of eq. 14 in the decision ΔU (m × 1) is

    J = ‖S_u ΔU − e‖² + α²‖ΔU‖² + β‖u(k−1)·1 + I_Δ ΔU − u_trim·1‖²,     e = R(k+1) − S_x Δx(k) − I_c y(k)

which, up to a constant, is ½ ΔUᵀ H ΔU + qᵀ ΔU with

    H = 2 (S_uᵀS_u + α² I + β I_ΔᵀI_Δ)                       (eq. 20, "E")
    q = −2 (S_uᵀ e − β I_Δᵀ 1 (u(k−1) − u_trim))             (eq. 21, "F"; the paper's u_trim = 0)

u_trim is the input the energy term pulls towards: 0 in the paper, the holding thrust when a
constant force (a buoyancy offset) must be held, so that the energy term does not trade depth error
for thrust it cannot avoid.

and the box u_min ≤ u(k−1)·1 + I_Δ ΔU ≤ u_max on every input of the control horizon (u_min = −u_max
unless the box is asymmetric: a thruster's reverse limit is not its forward one). H is fixed; only q
and the bounds change from step to step.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from mpc_depth.control.prediction import Prediction


@functools.cache
def _lapack():
    """scipy's LAPACK wrappers dpotrf and dpotrs, imported when first needed (scipy.linalg takes
    about 0.2 s to import, which a command that solves nothing need not pay)."""
    from scipy.linalg.lapack import dpotrf, dpotrs

    return dpotrf, dpotrs


def _cho_factor(H: np.ndarray) -> np.ndarray:
    """The upper Cholesky factor of the symmetric positive definite H (LAPACK's dpotrf, called
    directly: a sweep factors thousands of small H, and scipy.linalg's wrappers cost more than the
    factorisation)."""
    c, info = _lapack()[0](H, lower=0, clean=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"H is not positive definite (dpotrf info {info})")
    return c


def _cho_solve(c: np.ndarray, b: np.ndarray) -> np.ndarray:
    """H⁻¹ b from `_cho_factor`'s factor (dpotrs)."""
    x, info = _lapack()[1](c, b, lower=0)
    if info != 0:
        raise ValueError(f"dpotrs info {info}")
    return x


@dataclass(frozen=True)
class FirstMoveGain:
    """Unconstrained first move as a handful of numbers: the gains g_x, g_y, g_u, g_R of the closed
    form (eq. 23), the first row of −H⁻¹ applied to each part of q.

    Held set-point: Δu(k) = g_x·Δx(k) + g_y·(y(k) − r(k)) + g_u·(u(k−1) − u_trim).
    With preview:   Δu(k) = g_x·Δx(k) + g_y·y(k) + g_R·R(k+1) + g_u·(u(k−1) − u_trim)   (and Σ g_R == −g_y).

    x, y, u and R are the 0.1 names of the four gains (read-only, deprecated: a DeprecationWarning).
    """

    state_gain: np.ndarray  # g_x, n: on Δx(k)
    error_gain: float  # g_y: on y(k) − r(k) (on y(k) with preview)
    input_gain: float  # g_u: on u(k−1) − u_trim
    preview_gain: np.ndarray  # g_R, p: on R(k+1) with preview

    @property
    def x(self) -> np.ndarray:
        return _renamed("x", "state_gain", self.state_gain)

    @property
    def y(self) -> float:
        return _renamed("y", "error_gain", self.error_gain)

    @property
    def u(self) -> float:
        return _renamed("u", "input_gain", self.input_gain)

    @property
    def R(self) -> np.ndarray:
        return _renamed("R", "preview_gain", self.preview_gain)


def _renamed(old: str, new: str, value):
    """A 0.1 field name of FirstMoveGain: its value, with a DeprecationWarning naming the new one."""
    import warnings

    warnings.warn(
        f"FirstMoveGain.{old} is FirstMoveGain.{new}; the old name goes in the next release",
        DeprecationWarning,
        stacklevel=3,
    )
    return value


@dataclass(frozen=True)
class EnergyQP:
    """½ ΔUᵀ H ΔU + qᵀ ΔU  s.t.  lb − u(k−1) ≤ I_Δ ΔU ≤ ub − u(k−1)."""

    H: np.ndarray  # m × m, symmetric positive definite
    A: np.ndarray  # m × m, I_Δ (constraint matrix)
    Q_x: np.ndarray  # m × n:   q = Q_x Δx + q_y y + Q_r R + q_u u(k−1)
    q_y: np.ndarray  # m
    Q_r: np.ndarray  # m × p
    q_u: np.ndarray  # m
    u_max: float
    alpha: float
    beta: float
    u_trim: float = 0.0  # N: the energy term is β‖U − u_trim·1‖²
    u_min: float | None = None  # N: the box's lower limit; None: −u_max (set so by __post_init__)
    _chol: np.ndarray | None = field(repr=False, compare=False, default=None)  # H's Cholesky factor

    def __post_init__(self) -> None:
        if self.u_min is None:
            object.__setattr__(self, "u_min", -float(self.u_max))

    @property
    def lower(self) -> float:
        """u_min as a float (the field is None only before __post_init__)."""
        return float(self.u_min)  # type: ignore[arg-type]

    @property
    def n_vars(self) -> int:
        return self.H.shape[0]

    def linear_term(
        self, dx: np.ndarray | tuple[float, ...], y: float, reference: float | np.ndarray, u_prev: float
    ) -> np.ndarray:
        """q for the state increment `dx`, measured output `y`, reference (a scalar is held over p)."""
        q = self.Q_x @ np.asarray(dx, dtype=float) + self.q_y * y + self.q_u * (u_prev - self.u_trim)
        if np.ndim(reference) == 0:
            return q - self.q_y * float(reference)  # Q_r @ (r·1) = −q_y r
        return q + self.Q_r @ np.asarray(reference, dtype=float)

    def linear_term_held(self, dx, y: float, r: float, u_prev: float) -> np.ndarray:
        """`linear_term` for a held set-point r, as one matrix-vector product (the per-step path);
        dx is the state increment, a sequence of n."""
        return self._M_held.dot(np.array((*dx, y - r, u_prev - self.u_trim)))  # dot: the same gemv, less call overhead

    @property
    def _M_held(self) -> np.ndarray:
        M = self.__dict__.get("_M_held_cache")
        if M is None:
            M = np.column_stack([self.Q_x, self.q_y, self.q_u])
            object.__setattr__(self, "_M_held_cache", M)
        return M

    def bounds(self, u_prev: float) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds on I_Δ ΔU."""
        ones = self._ones
        return ones * (self.lower - u_prev), ones * (self.u_max - u_prev)

    @property
    def _ones(self) -> np.ndarray:
        ones = self.__dict__.get("_ones_cache")
        if ones is None:
            ones = np.ones(self.n_vars)
            object.__setattr__(self, "_ones_cache", ones)
        return ones

    def unconstrained(self, q: np.ndarray) -> np.ndarray:
        """The minimiser without bounds, −H⁻¹ q (eq. 22)."""
        return -_cho_solve(self._chol, np.asarray(q, dtype=float))  # type: ignore[arg-type]  # build_qp sets _chol

    def cost(self, dU: np.ndarray, q: np.ndarray) -> float:
        return float(0.5 * dU @ self.H @ dU + q @ dU)

    def first_move_gain(self) -> FirstMoveGain:
        """The first row of −H⁻¹ applied to each part of q: the closed form as a handful of numbers."""
        x, y, u, R = first_move_gains(self.H[None], self.Q_x, self.q_y, self.q_u[None], self.Q_r)
        return FirstMoveGain(state_gain=x[0], error_gain=float(y[0]), input_gain=float(u[0]), preview_gain=R[0])

    def kkt_residuals(self, dU: np.ndarray, q: np.ndarray, u_prev: float) -> dict[str, float]:
        """Stationarity, primal feasibility and complementarity of a candidate solution.

        The multipliers are recovered from the active set by least squares, so this needs no dual
        solution from the back-end and judges every back-end the same way.
        """
        lower, upper = self.bounds(u_prev)
        Ax = self.A @ dU
        scale = max(1.0, self.u_max, -self.lower)
        tol = 1e-7 * scale
        at_upper = Ax >= upper - tol
        at_lower = Ax <= lower + tol
        active = at_upper | at_lower
        grad = self.H @ dU + q
        lam = np.zeros(self.n_vars)  # signed: positive pushes against the upper bound
        if active.any():
            A_act = self.A[active]
            lam_act, *_ = np.linalg.lstsq(A_act.T, -grad, rcond=None)
            lam[active] = lam_act
        stationarity = np.abs(grad + self.A.T @ lam).max()
        primal = max(0.0, float((Ax - upper).max()), float((lower - Ax).max()))
        wrong_sign = np.where(at_upper, np.minimum(lam, 0.0), 0.0) + np.where(
            at_lower & ~at_upper, np.maximum(lam, 0.0), 0.0
        )
        return {
            "stationarity": float(stationarity),
            "primal": primal,
            "dual_sign": float(np.abs(wrong_sign).max()),
            "n_active": int(active.sum()),
        }


def products(pred: Prediction) -> tuple:
    """The products of the prediction matrices that build_qp needs, kept on the (frozen)
    prediction: a sweep builds many QPs on one prediction. Read-only, since QPs share them."""
    cached = pred.__dict__.get("products")
    if cached is None:
        S_u, I_d = pred.S_u, pred.I_delta
        cached = (
            S_u.T @ S_u,
            I_d.T @ I_d,
            2.0 * S_u.T @ pred.S_x,
            2.0 * S_u.T @ pred.I_c.ravel(),
            -2.0 * S_u.T,
            I_d.T @ np.ones(I_d.shape[0]),
        )
        for a in cached:
            a.flags.writeable = False
        object.__setattr__(pred, "products", cached)
    return cached


def hessians(pred: Prediction, alpha, beta) -> tuple[np.ndarray, np.ndarray]:
    """H of eq. 20 and q_u = 2β I_Δᵀ1 (eq. 21's part on u(k−1) − u_trim) for each (α, β): arrays of
    one shape S give H of S + (m, m) and q_u of S + (m,) (scalars: one H and one q_u)."""
    SuSu, IdId, _, _, _, Id_1 = products(pred)
    a = np.asarray(alpha, dtype=float)[..., None, None]
    b = np.asarray(beta, dtype=float)[..., None, None]
    H = 2.0 * (SuSu + a**2 * np.eye(SuSu.shape[0]) + b * IdId)
    return 0.5 * (H + np.swapaxes(H, -1, -2)), 2.0 * b[..., 0] * Id_1


def first_move_gains(H: np.ndarray, Q_x: np.ndarray, q_y: np.ndarray, q_u: np.ndarray, Q_r: np.ndarray) -> tuple:
    """`EnergyQP.first_move_gain` of a stack of QPs on one prediction (H: N × m × m, q_u: N × m;
    Q_x, q_y, Q_r shared): the first row of −H⁻¹ (H symmetric), applied to each part of q, as
    arrays x (N × n), y (N), u (N), R (N × p). Each QP's numbers do not depend on its stack."""
    e1 = np.zeros(H.shape[:-1] + (1,))
    e1[..., 0, 0] = 1.0
    row = -np.linalg.solve(H, e1)[..., 0]
    # einsum, not BLAS: a product's sums then run in one order whatever the stack's size
    return (
        np.einsum("ij,jk->ik", row, Q_x),
        np.einsum("ij,j->i", row, q_y),
        np.einsum("ij,ij->i", row, q_u),
        np.einsum("ij,jk->ik", row, Q_r),
    )


def plan_forms(H: np.ndarray, Q_x: np.ndarray, q_y: np.ndarray, q_u: np.ndarray, Q_r: np.ndarray) -> tuple:
    """`plan_form` of a stack of QPs on one prediction (as first_move_gains): G (N × m × m),
    D (N × m × (n + 2)) and D_R (N × m × p), for n design states."""
    N, m = q_u.shape
    n = Q_x.shape[1]
    rhs = np.empty((N, m, n + 2 + Q_r.shape[1]))
    rhs[:, :, :n] = Q_x
    rhs[:, :, n] = q_y
    rhs[:, :, n + 1] = q_u
    rhs[:, :, n + 2 :] = Q_r
    K = -np.linalg.solve(H, rhs)  # ΔU* = −H⁻¹q by the pieces of q
    L_inv = _difference_matrix(m)  # I_Δ⁻¹ (I_Δ is the lower triangle of ones)
    G = np.einsum("ji,njk,kl->nil", L_inv, H, L_inv)
    D = np.cumsum(K, axis=1)  # accumulated by I_Δ
    return (
        0.5 * (G + np.swapaxes(G, -1, -2)),
        np.ascontiguousarray(D[:, :, : n + 2]),
        np.ascontiguousarray(D[:, :, n + 2 :]),
    )


def build_qp(
    pred: Prediction, alpha: float, beta: float, u_max: float, u_trim: float = 0.0, u_min: float | None = None
) -> EnergyQP:
    """Assemble H and the pieces of q once (eqs. 20-21); `u_trim` as in the module docstring; the box
    [u_min, u_max] (u_min None: −u_max)."""
    _, _, Q_x, q_y, Q_r, _ = products(pred)
    H, q_u = hessians(pred, alpha, beta)
    return EnergyQP(
        H=H,
        A=pred.I_delta.copy(),
        Q_x=Q_x,
        q_y=q_y,
        Q_r=Q_r,
        q_u=q_u,
        u_max=float(u_max),
        alpha=float(alpha),
        beta=float(beta),
        u_trim=float(u_trim),
        u_min=None if u_min is None else float(u_min),
        _chol=_cho_factor(H),  # finite by construction (validated weights)
    )


@dataclass(frozen=True)
class PlanForm:
    """The QP in the plan's cumulative increments d = I_Δ ΔU = U − u(k−1)·1, where the box on U is
    a simple bound on each d_i (the form kernel.box_qp solves):

        min ½ dᵀ G d + gᵀ d,   u_min − u(k−1) ≤ d_i ≤ u_max − u(k−1),   G = I_Δ⁻ᵀ H I_Δ⁻¹

    and the unconstrained plan d* = D·(Δx, ey, u(k−1) − u_trim) + D_R·R(k+1), with ey = y − r
    for a held set-point (D_R unused) or ey = y with preview; g = −G d*."""

    G: np.ndarray  # m × m
    D: np.ndarray  # m × (n + 2)
    D_R: np.ndarray  # m × p


@functools.lru_cache(maxsize=16)
def _difference_matrix(m: int) -> np.ndarray:
    """I_Δ⁻¹ for m moves: the first-difference matrix, 1 on the diagonal and −1 below it (exactly
    what inverting the lower triangle of ones gives). Read-only: plan forms share it."""
    out = np.eye(m) - np.eye(m, k=-1)
    out.flags.writeable = False
    return out


def plan_form(qp: EnergyQP) -> PlanForm:
    """`PlanForm` of a built QP: ΔU* = −H⁻¹q split by the pieces of q, accumulated by I_Δ."""
    G, D, D_R = plan_forms(qp.H[None], qp.Q_x, qp.q_y, qp.q_u[None], qp.Q_r)
    return PlanForm(G=G[0], D=D[0], D_R=D_R[0])
