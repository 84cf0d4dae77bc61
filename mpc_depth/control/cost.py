"""The electrical cost: the thruster's power in the MPC objective, posed as a conic program.

With `controller.cost: electrical` the MPC minimises, over the increments ΔU of the control horizon,

    J = ‖Y − R‖² + α²‖ΔU‖² + β‖U − u_trim‖² + γ·Tc·Σ_{i<m} P(u(k+i))

where u(k+i) = u(k−1) + (I_Δ ΔU)_i is the total thrust (u_trim only moves the quadratic term) and
P is the thruster's electrical power from the scenario's `power:` model (energy.py, no hotel load:
it is constant):

    P(T) = k·T^1.5 for T ≥ 0 (forward),   P(T) = k·|T|^1.5 / ρ for T < 0 (reverse)

with ρ = power.reverse_efficiency_ratio (1: symmetric). The quadratic part is the QP of qp.py,
½ΔUᵀHΔU + qᵀΔU up to a constant, so

    J = ½ΔUᵀHΔU + qᵀΔU + w·Σ φ(u_i),   w = γ·Tc·k,   φ(u) = u₊^1.5 + u₋^1.5/ρ.

φ is convex, and each step is an exact convex conic program. Its epigraph uses one 3-dimensional
power cone K_pow(2/3) = {(x, y, z): x^(2/3) y^(1/3) ≥ |z|, x, y ≥ 0} per input of the horizon:

* symmetric (ρ = 1): t_i ≥ |u_i|^1.5 is (t_i, 1, u_i) ∈ K_pow(2/3); the cost is w·Σ t_i;
* asymmetric: φ(u) = g(u)^1.5 with the gauge g(u) = max(u, −ρ^(−2/3)·u) ≥ 0, so one cone on a new
  variable v_i ≥ g(u_i) (two linear rows) does what a split T = T⁺ − T⁻ with two cones would, with
  half the cones: (t_i, 1, v_i) ∈ K_pow(2/3), v_i ≥ u_i, v_i ≥ −ρ^(−2/3) u_i.

The box u_min ≤ u_i ≤ u_max stays on every input (u_min = −u_max unless the box is asymmetric).
Variables x = [ΔU, t (, v)]; the solver-neutral
form is min ½xᵀPx + cᵀx s.t. Ax + s = b, s ∈ R₊^(n_nonneg) × K_pow(2/3)^m (nonnegative rows first,
as Clarabel and SCS both order them). P and A are fixed; per step only c's ΔU block (= q) and
b = b0 + b1·u(k−1) change, so a back-end is set up once and updated in place.

With w = 0 the cones are left out and the conic program is the box QP itself.

`objective` evaluates J (up to the constant) directly from ΔU, with no cone: the solver-independent
optimality check compares it between the electrical solution and the quadratic-cost one. `polish`
refines an interior-point answer on its active set with damped Newton steps on J itself (interior
points stop a little inside; the condensed Hessian's condition number of ~6e3 turns a tiny
objective gap into first moves 1e-4 N apart, see README).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mpc_depth.control.qp import EnergyQP

POWER_CONE_ALPHA = 2.0 / 3.0  # x^(2/3) y^(1/3) ≥ |z|: with y = 1, x ≥ |z|^1.5


@dataclass(frozen=True)
class ConicForm:
    """min ½xᵀPx + cᵀx  s.t.  Ax + s = b,  s ∈ R₊^n_nonneg × K_pow(2/3)^n_power.

    P is the upper triangle (dense here, the back-ends convert); c = c0 with its first m entries
    replaced by q at each step; b = b0 + b1·u(k−1)."""

    P: np.ndarray
    c0: np.ndarray
    A: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    n_nonneg: int
    n_power: int
    m: int  # the first m variables are ΔU
    alpha: float = POWER_CONE_ALPHA  # the cones' K_pow(α): α = 1/exponent, t ≥ |v|^exponent

    @property
    def n_vars(self) -> int:
        return self.A.shape[1]

    def c(self, q: np.ndarray) -> np.ndarray:
        out = self.c0.copy()
        out[: self.m] = q
        return out

    def b(self, u_prev: float) -> np.ndarray:
        return self.b0 + self.b1 * u_prev


@dataclass(frozen=True)
class ElectricalProblem:
    """The electrical-cost MPC step: the box QP of qp.py plus w·Σ φ(u_i) (module docstring)."""

    qp: EnergyQP
    weight: float  # w = γ·Tc·k, in J-cost units per N^1.5 (m² per N^1.5)
    reverse_ratio: float = 1.0  # ρ: reverse efficiency / forward efficiency
    gamma: float = 0.0
    exponent: float = 1.5  # P = k|T|^exponent (momentum theory: 1.5; a power law: any > 1)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.weight) and self.weight >= 0):
            raise ValueError(f"expected a power weight w >= 0, found {self.weight!r}")
        if not (math.isfinite(self.exponent) and self.exponent > 1):
            raise ValueError(f"expected a power exponent > 1 (a power cone), found {self.exponent!r}")
        if not (math.isfinite(self.reverse_ratio) and self.reverse_ratio > 0):
            raise ValueError(f"expected a reverse efficiency ratio > 0, found {self.reverse_ratio!r}")

    @property
    def m(self) -> int:
        return self.qp.n_vars

    @property
    def u_max(self) -> float:
        return self.qp.u_max

    @property
    def u_min(self) -> float:
        return self.qp.lower

    @property
    def symmetric(self) -> bool:
        return self.reverse_ratio == 1.0

    # -- the objective, evaluated directly ---------------------------------------------------

    def phi(self, u: np.ndarray) -> np.ndarray:
        """u₊^1.5 + u₋^1.5/ρ, elementwise (the power per unit k)."""
        u = np.asarray(u, dtype=float)
        a = np.abs(u) * np.sqrt(np.abs(u)) if self.exponent == 1.5 else np.abs(u) ** self.exponent
        return a if self.symmetric else np.where(u >= 0, a, a / self.reverse_ratio)

    def inputs(self, dU: np.ndarray, u_prev: float) -> np.ndarray:
        """The planned inputs u(k+i) = u(k−1) + (I_Δ ΔU)_i."""
        return u_prev + np.cumsum(dU)

    def objective(self, dU: np.ndarray, q: np.ndarray, u_prev: float) -> float:
        """J up to its constant: ½ΔUᵀHΔU + qᵀΔU + w·Σ φ(u_i); the same number whatever solved."""
        dU = np.asarray(dU, dtype=float)
        return float(0.5 * dU @ self.qp.H @ dU + q @ dU + self.weight * self.phi(self.inputs(dU, u_prev)).sum())

    # -- the conic form ----------------------------------------------------------------------

    def conic_form(self) -> ConicForm:
        cached = self._cache.get("form")
        if cached is not None:
            return cached
        m, qp, u_max = self.m, self.qp, self.u_max
        L = qp.A  # I_Δ, lower triangular ones
        with_cones = self.weight > 0.0
        n = m if not with_cones else (2 * m if self.symmetric else 3 * m)
        P = np.zeros((n, n))
        P[:m, :m] = np.triu(qp.H)
        c0 = np.zeros(n)
        rows, b0, b1 = [], [], []

        def row(du=None, t=None, v=None, const=0.0, per_u=0.0):
            r = np.zeros(n)
            if du is not None:
                r[:m] = du
            if t is not None:
                r[m + t] = -1.0
            if v is not None:
                r[2 * m + v] = -1.0
            rows.append(r)
            b0.append(const)
            b1.append(per_u)

        for i in range(m):  # u_i ≤ u_max:  slack = u_max − u(k−1) − L_i ΔU
            row(du=L[i], const=u_max, per_u=-1.0)
        for i in range(m):  # u_i ≥ u_min: slack = −u_min + u(k−1) + L_i ΔU
            row(du=-L[i], const=-self.u_min, per_u=1.0)
        n_cones = 0
        if with_cones:
            c0[m : 2 * m] = self.weight
            if not self.symmetric:
                r = self.reverse_ratio ** (-2.0 / 3.0 if self.exponent == 1.5 else -1.0 / self.exponent)
                for i in range(m):  # v_i ≥ u_i:      slack = v_i − u(k−1) − L_i ΔU
                    row(du=L[i], v=i, per_u=-1.0)
                for i in range(m):  # v_i ≥ −r u_i:   slack = v_i + r u(k−1) + r L_i ΔU
                    row(du=-r * L[i], v=i, per_u=r)
            n_nonneg = len(rows)
            for i in range(m):  # (t_i, 1, u_i or v_i) ∈ K_pow(2/3)
                row(t=i)
                row(const=1.0)
                if self.symmetric:
                    row(du=-L[i], per_u=1.0)  # slack = u(k−1) + L_i ΔU = u_i
                else:
                    row(v=i)  # slack = v_i
                n_cones += 1
        else:
            n_nonneg = len(rows)
        alpha = POWER_CONE_ALPHA if self.exponent == 1.5 else 1.0 / self.exponent
        form = ConicForm(P, c0, np.array(rows), np.array(b0), np.array(b1), n_nonneg, n_cones, m, alpha)
        self._cache["form"] = form
        return form

    # -- polishing ---------------------------------------------------------------------------

    def _u_space(self):
        cached = self._cache.get("u_space")
        if cached is None:
            D = np.linalg.inv(self.qp.A)  # ΔU = D (u − u(k−1)·1)
            cached = (D, D.T @ self.qp.H @ D, D.T.copy())
            self._cache["u_space"] = cached
        return cached

    def polish(
        self, dU: np.ndarray, q: np.ndarray, u_prev: float, *, max_newton: int = 40, max_rounds: int = 4
    ) -> tuple[np.ndarray, dict]:
        """An answer no worse than `dU` (by `objective`), refined on its active set.

        In the inputs u = u(k−1) + I_Δ ΔU: those within 1e-6 of a bound (relative) are held there and
        Newton steps on J move the others, until a step is below 1e-12·u_max (Newton converges
        quadratically from an interior-point answer, but slowly where an input is near 0 N, where
        φ'' is unbounded: with a stop at 1e-7·u_max and 8 steps a first move was left 1.5e-7 N off,
        with a KKT residual of 6.5e-8; these take up to 40 steps).
        An input a step would take past its bound is held at it; a held input whose multiplier has
        the wrong sign is released and the round repeated. The refined point is returned only if
        its J is no higher than the given one's, up to rounding (else the given point, with
        polished False).
        Returns (ΔU, info): info has `polished`, `converged` (polished, the last Newton step below
        1e-12·u_max and every held input's multiplier of the right sign: a KKT point of this
        strictly convex problem, so its optimum), `rounds`, `newton` (steps) and `step` (the size
        of the last Newton step, N)."""
        D, Hu, Dt = self._u_space()
        u_max = self.u_max
        lin = Dt @ q
        u_min = self.u_min
        newton = _HeldNewton(Hu, lin, u_prev, u_max, self.weight, self.reverse_ratio, u_min, self.exponent)
        u0 = np.minimum(np.maximum(u_prev + np.cumsum(dU), u_min), u_max)
        u = u0.copy()
        held = (u >= u_max * (1.0 - 1e-6)) | (u <= u_min * (1.0 - 1e-6))
        any_held = bool(held.any())
        if any_held:
            u[held] = newton.bound(u[held])
        steps, rounds, last = 0, 0, math.inf
        while rounds < max_rounds:
            rounds += 1
            u, held, any_held, taken, last = newton.round(u, held, any_held, max_newton, last)
            steps += taken
            if not any_held:
                break
            wrong = newton.wrong_sign(u, held)
            if not wrong.any() and last <= newton.small:
                break
            held = held & ~wrong
            any_held = bool(held.any())
        converged = last <= newton.small
        if converged and any_held:
            converged = not newton.wrong_sign(u, held).any()
        f0, f1 = self._objective_u(u0, u_prev, Hu, lin), self._objective_u(u, u_prev, Hu, lin)
        # "no higher" up to the rounding of J's cancelling terms (½ΔUᵀHΔU ≈ −½qᵀΔU near the optimum)
        polished = bool(math.isfinite(f1) and f1 <= f0 + 1e-13 * (1.0 + abs(f0)))
        du = D @ ((u if polished else u0) - u_prev)
        return du, {
            "polished": polished,
            "converged": polished and converged,
            "rounds": rounds,
            "newton": steps,
            "step": math.sqrt(last),
        }

    def _objective_u(self, u: np.ndarray, u_prev: float, Hu: np.ndarray, lin: np.ndarray) -> float:
        """`objective` in the inputs u (Hu = DᵀHD, lin = Dᵀq): the same J up to the constant."""
        d = u - u_prev
        return float(d @ (0.5 * (Hu @ d) + lin)) + self.weight * float(self.phi(u).sum())


def build_electrical(
    qp: EnergyQP,
    *,
    gamma: float,
    sample_time: float,
    power_coefficient: float,
    reverse_ratio: float = 1.0,
    exponent: float = 1.5,
) -> ElectricalProblem:
    """The electrical-cost step for `qp`: w = γ·Tc·k with k from energy.thrust_power_coefficient."""
    if not (math.isfinite(gamma) and gamma >= 0):
        raise ValueError(f"expected gamma >= 0 (m² per joule), found {gamma!r}")
    return ElectricalProblem(
        qp=qp,
        weight=float(gamma) * float(sample_time) * float(power_coefficient),
        reverse_ratio=float(reverse_ratio),
        gamma=float(gamma),
        exponent=float(exponent),
    )


class _HeldNewton:
    """Newton steps on J in the inputs u (Hu = DᵀHD, lin = Dᵀq) with some inputs held at their bounds:
    the rounds of `ElectricalProblem.polish`."""

    def __init__(
        self,
        Hu: np.ndarray,
        lin: np.ndarray,
        u_prev: float,
        u_max: float,
        weight: float,
        reverse_ratio: float,
        u_min: float | None = None,
        exponent: float = 1.5,
    ):
        self.Hu, self.lin, self.u_prev, self.u_max = Hu, lin, u_prev, u_max
        self.u_min = -u_max if u_min is None else u_min
        self.middle = 0.5 * (self.u_min + u_max)  # 0 for a symmetric box
        self.weight, self.reverse_ratio = weight, reverse_ratio
        self.sym = reverse_ratio == 1.0
        self.small = (1e-12 * max(u_max, -self.u_min)) ** 2  # a step below 1e-12 of the larger limit, squared
        self.mult_tol = 1e-12 * (1.0 + float(np.abs(lin).max()))
        self.exponent = exponent

    def side(self, u: np.ndarray) -> np.ndarray:
        """+1 for an input at (or towards) u_max, −1 at u_min (sign(u) for a symmetric box)."""
        return np.where(u > self.middle, 1.0, np.where(u < self.middle, -1.0, 0.0))

    def bound(self, u: np.ndarray) -> np.ndarray:
        """The bound each input is held at: u_max above the box's middle, u_min below."""
        return np.where(u > self.middle, self.u_max, self.u_min)

    def gradient(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """∂J/∂u, and sqrt|u| (the Hessian's power term reuses it)."""
        e = self.exponent
        r = np.sqrt(np.abs(u)) if e == 1.5 else np.abs(u)
        gphi = 1.5 * np.sign(u) * r if e == 1.5 else e * np.sign(u) * r ** (e - 1.0)
        if not self.sym:
            gphi[u < 0] /= self.reverse_ratio
        return self.Hu @ (u - self.u_prev) + self.lin + self.weight * gphi, r

    def wrong_sign(self, u: np.ndarray, held: np.ndarray) -> np.ndarray:
        """The held inputs whose multiplier has the wrong sign: at +u_max, ∂J/∂u ≤ 0 (J would fall
        going higher)."""
        g, _ = self.gradient(u)
        return held & (self.side(u) * g > self.mult_tol)

    def round(self, u: np.ndarray, held: np.ndarray, any_held: bool, max_newton: int, last: float):
        """Newton steps on the free inputs until a step is small, an input would pass its bound (it is
        then held there), or `max_newton` steps. Returns (u, held, any_held, steps, last: the last
        step's squared size)."""
        from scipy.linalg.lapack import dposv

        idx = np.flatnonzero(~held) if any_held else None
        Hff = self.Hu if idx is None else self.Hu[np.ix_(idx, idx)]
        if idx is not None and idx.size == 0:
            last = 0.0  # every input at a bound: nothing left to move
        steps = 0
        for _ in range(max_newton if (idx is None or idx.size) else 0):
            g, r = self.gradient(u)
            e = self.exponent
            hphi = 0.75 / np.maximum(r, 1e-9) if e == 1.5 else e * (e - 1.0) * np.maximum(r, 1e-18) ** (e - 2.0)
            if not self.sym:
                hphi[u < 0] /= self.reverse_ratio
            if idx is None:
                _, step, info = dposv(Hff + np.diag(self.weight * hphi), -g)
            else:
                _, step, info = dposv(Hff + np.diag(self.weight * hphi[idx]), -g[idx])
            if info != 0:
                break
            if idx is None:
                u = u + step
            else:
                u = u.copy()
                u[idx] += step
            steps += 1
            last = float(step @ step)
            out = (u > self.u_max) | (u < self.u_min)
            if out.any():  # hold them at the bound and go on with the rest
                u[out] = self.bound(u[out])
                held = held | out
                any_held = True
                break
            if last <= self.small:
                break
        return u, held, any_held, steps, last


# ---------------------------------------------------------------------------------------------
# the electrical cost of a measured table: its lower convex envelope as a piecewise-linear epigraph


@dataclass(frozen=True)
class LiftedQP:
    """The envelope's epigraph QP in the variables x = [ΔU, t] (2m), in the form the QP back-ends
    take (qp.EnergyQP's H, A, n_vars and bounds(u(k−1))), so that OSQP, Clarabel and qpsolvers solve
    it with their box-QP adapters unchanged:

        min ½ΔUᵀHΔU + qᵀΔU + Σ t'_i
        s.t. u_min − u(k−1) ≤ (I_Δ ΔU)_i ≤ u_max − u(k−1)
             w a_j (I_Δ ΔU)_i − t'_i ≤ −w b_j − w a_j u(k−1)     (every input i, every segment j)

    (t' = w·t, the weighted power). H here is blkdiag(H, 0) (singular in t': positive semi-definite,
    which OSQP and Clarabel take)."""

    H: np.ndarray
    A: np.ndarray
    m: int
    lo0: np.ndarray
    hi0: np.ndarray
    lo1: np.ndarray  # the bounds are lo0 + lo1·u(k−1), hi0 + hi1·u(k−1)
    hi1: np.ndarray

    @property
    def n_vars(self) -> int:
        return self.H.shape[0]

    def bounds(self, u_prev: float) -> tuple[np.ndarray, np.ndarray]:
        return self.lo0 + self.lo1 * u_prev, self.hi0 + self.hi1 * u_prev


@dataclass(frozen=True)
class EnvelopeProblem:
    """The electrical-cost step of a table map: the box QP of qp.py plus w·Σ P_env(u_i), with P_env
    the table's lower convex envelope (vehicle/thruster.py) as the maximum of its lines
    slope_j·u + intercept_j (W) and w = γ·Tc (m² per W per sample). Convex and piecewise linear, so the
    step is a QP: `lifted` poses its epigraph for OSQP and Clarabel; the DAQP adapter
    (solvers/envelope.py) solves it by segments instead, with the same optimum."""

    qp: EnergyQP
    weight: float  # w = γ·Tc
    slope: np.ndarray  # W/N, increasing
    intercept: np.ndarray  # W
    vertices: np.ndarray  # the envelope's breakpoints (N), increasing: len(slope) + 1
    gamma: float = 0.0
    gap: dict = field(default_factory=dict, compare=False)  # ThrusterMap.envelope_gap of the table
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.weight) and self.weight >= 0):
            raise ValueError(f"expected a power weight w >= 0, found {self.weight!r}")
        if self.vertices[0] > self.qp.lower + 1e-9 or self.vertices[-1] < self.qp.u_max - 1e-9:
            raise ValueError(
                f"the table's envelope spans [{self.vertices[0]:g}, {self.vertices[-1]:g}] N, "
                f"not the input box [{self.qp.lower:g}, {self.qp.u_max:g}] N"
            )

    @property
    def m(self) -> int:
        return self.qp.n_vars

    def envelope(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        return np.max(self.slope * u[..., None] + self.intercept, axis=-1)

    def objective(self, dU: np.ndarray, q: np.ndarray, u_prev: float) -> float:
        """J up to its constant: ½ΔUᵀHΔU + qᵀΔU + w·Σ P_env(u_i); the same number whatever solved."""
        dU = np.asarray(dU, dtype=float)
        u = u_prev + np.cumsum(dU)
        return float(0.5 * dU @ self.qp.H @ dU + q @ dU + self.weight * self.envelope(u).sum())

    def polish(
        self, dU: np.ndarray, q: np.ndarray, u_prev: float, *, max_rounds: int | None = None
    ) -> tuple[np.ndarray, dict]:
        """The step's exact optimum from an interior-point answer `dU` (Clarabel's, SCS's on the lifted
        QP), by a primal active-set method in the inputs u on the envelope's pieces.

        Each input is either free inside one segment (where w·P_env is linear, slope a_j) or fixed: at a
        limit of the box or at an interior vertex of the envelope (a kink). Inputs within 1e-6 of a
        limit or a vertex (relative to the box) start fixed there; the others free in their segment.
        A round solves the free inputs' stationarity, H_U,ff d_f = −(lin + w a + H_U,fx d_x)_f with
        d = u − u(k−1) (H_U = DᵀHD, lin = Dᵀq), and moves towards that point as far as every free input
        stays in its segment: one that would leave is fixed at the boundary it meets. When no input
        blocks, the fixed inputs' multipliers are checked against the subgradient of w·P_env there
        (at a vertex v_k: −w a_k ≤ g_i ≤ −w a_(k−1); at u_max: g_i + w a ≤ 0; at u_min: g_i + w a ≥ 0,
        g the smooth part's derivative); the most violated one is released into the segment on its
        side. J falls at every move and no assignment repeats (H_U is positive definite): the rounds
        end at the KKT point, the optimum of this strictly convex problem: in a few rounds from an
        interior point's answer, in one round per segment end crossed from a poor one (a few hundred
        from ΔU = 0 on a T200 table). Returns (ΔU, info): info has `polished` (the KKT point was
        reached within `max_rounds`, 2m(J + 2) by default for J segments, and its J is no higher than
        the given point's, up to rounding; else the given ΔU) and `rounds`."""
        m = self.m
        max_rounds = 2 * m * (len(self.slope) + 2) if max_rounds is None else max_rounds
        D = self._cache.get("D")
        if D is None:
            D = self._cache["D"] = np.linalg.inv(self.qp.A)
            self._cache["Hu"] = D.T @ self.qp.H @ D
        Hu, lin = self._cache["Hu"], D.T @ q
        lo, hi, v, wa = self.qp.lower, self.qp.u_max, self.vertices, self.weight * self.slope
        tol = 1e-6 * max(1.0, abs(lo), abs(hi))
        kinks = [k for k in range(1, len(v) - 1) if lo + tol < v[k] < hi - tol]  # vertices inside the box
        u0 = np.minimum(np.maximum(u_prev + np.cumsum(np.asarray(dU, dtype=float)), lo), hi)
        u, seg, fixed = self._polish_start(u0, kinks, tol)

        def side_slope(i: int, up: bool) -> float:
            """w·a of the segment on one side of fixed input i (up: towards u_max)."""
            return float(wa[self._side_segment(fixed[i], up)])

        rounds = 0
        done = False
        while rounds < max_rounds:
            rounds += 1
            free = np.flatnonzero(seg >= 0)
            d = u - u_prev
            if free.size:
                fx = np.flatnonzero(seg < 0)
                rhs = -(lin[free] + wa[seg[free]] + Hu[np.ix_(free, fx)] @ d[fx])
                target = u_prev + np.linalg.solve(Hu[np.ix_(free, free)], rhs)
                step = target - u[free]
                top = np.minimum(v[seg[free] + 1], hi)
                bottom = np.maximum(v[seg[free]], lo)
                with np.errstate(divide="ignore", invalid="ignore"):
                    reach = np.where(
                        step > 0, (top - u[free]) / step, np.where(step < 0, (bottom - u[free]) / step, np.inf)
                    )
                t = float(np.min(reach)) if reach.size else np.inf
                if t < 1.0:  # a free input meets its segment's end: fixed there
                    b = int(np.argmin(reach))
                    u[free] = u[free] + max(t, 0.0) * step
                    i = int(free[b])
                    end = top[b] if step[b] > 0 else bottom[b]
                    u[i] = end
                    fixed[i] = "hi" if end >= hi else "lo" if end <= lo else int(np.argmin(np.abs(v - end)))
                    seg[i] = -1
                    continue
                u[free] = target
            g = Hu @ (u - u_prev) + lin  # the smooth part's derivative in u
            worst, release = _most_violated(g, seg, fixed, side_slope)
            if release is None or worst <= 1e-12 * (1.0 + float(np.abs(lin).max())):
                done = True
                break
            i, up = release
            seg[i], fixed[i] = self._side_segment(fixed[i], up), None
        f0 = self._objective_u(u0, u_prev, Hu, lin)
        f1 = self._objective_u(u, u_prev, Hu, lin)
        polished = bool(done and math.isfinite(f1) and f1 <= f0 + 1e-13 * (1.0 + abs(f0)))
        return D @ ((u if polished else u0) - u_prev), {"polished": polished, "rounds": rounds}

    def _objective_u(self, u: np.ndarray, u_prev: float, Hu: np.ndarray, lin: np.ndarray) -> float:
        d = u - u_prev
        return float(d @ (0.5 * (Hu @ d) + lin)) + self.weight * float(self.envelope(u).sum())

    def _side_segment(self, f, up: bool) -> int:
        """The segment on one side (up: towards u_max) of where a fixed input is (f: 'lo', 'hi' or a
        vertex index)."""
        v = self.vertices
        x = self.qp.lower if f == "lo" else self.qp.u_max if f == "hi" else v[f]
        j = int(np.searchsorted(v, x, side="right")) - 1 if up else int(np.searchsorted(v, x, side="left")) - 1
        return min(max(j, 0), len(self.slope) - 1)

    def _polish_start(self, u0: np.ndarray, kinks: list, tol: float) -> tuple[np.ndarray, np.ndarray, list]:
        """polish's start: per input the segment it is in (free) or −1, and where it is fixed ('lo',
        'hi' or a vertex index): within `tol` of a limit or of a vertex inside the box, it is there."""
        lo, hi, v = self.qp.lower, self.qp.u_max, self.vertices
        u = u0.copy()
        seg = np.full(self.m, -1)
        fixed: list = [None] * self.m
        for i in range(self.m):
            near = [k for k in kinks if abs(u[i] - v[k]) <= tol]
            if u[i] <= lo + tol:
                fixed[i], u[i] = "lo", lo
            elif u[i] >= hi - tol:
                fixed[i], u[i] = "hi", hi
            elif near:
                fixed[i], u[i] = near[0], v[near[0]]
            else:
                seg[i] = min(max(int(np.searchsorted(v, u[i], side="right")) - 1, 0), len(self.slope) - 1)
        return u, seg, fixed

    def lifted(self) -> LiftedQP:
        """The epigraph QP in [ΔU, t'] with t' = w·t (the power term's weight folded into the rows, so
        that t' is on the scale of the tracking cost: OSQP and Clarabel converge on it as on the box
        QP). The rows' lower bounds are finite, far below anything they meet (−10 × the largest
        weighted power and slope term, and more): Clarabel takes no infinite bound."""
        cached = self._cache.get("lifted")
        if cached is not None:
            return cached
        m, J, L, w = self.m, len(self.slope), self.qp.A, self.weight
        H = np.zeros((2 * m, 2 * m))
        H[:m, :m] = self.qp.H
        epi = np.zeros((m * J, 2 * m))
        for i in range(m):
            epi[i * J : (i + 1) * J, :m] = (w * self.slope)[:, None] * L[i]
            epi[i * J : (i + 1) * J, m + i] = -1.0
        ones = np.ones(m)
        reach = float(np.abs(self.vertices).max())
        floor = -10.0 * w * (float(np.abs(self.intercept).max()) + 2.0 * float(np.abs(self.slope).max()) * reach) - 1.0
        lifted = LiftedQP(
            H=H,
            A=np.vstack([np.hstack([L, np.zeros((m, m))]), epi]),
            m=m,
            lo0=np.concatenate([ones * self.qp.lower, np.full(m * J, floor)]),
            hi0=np.concatenate([ones * self.qp.u_max, np.tile(-w * self.intercept, m)]),
            lo1=np.concatenate([-ones, np.zeros(m * J)]),
            hi1=np.concatenate([-ones, np.tile(-w * self.slope, m)]),
        )
        self._cache["lifted"] = lifted
        return lifted

    def lifted_linear(self, q: np.ndarray) -> np.ndarray:
        """The lifted QP's linear term [q, 1] (t' = w·t carries the weight)."""
        return np.concatenate([q, np.ones(self.m)])


def _most_violated(g: np.ndarray, seg: np.ndarray, fixed: list, side_slope) -> tuple[float, tuple[int, bool] | None]:
    """polish's release: among the fixed inputs, the one whose multiplier most violates the subgradient
    of w·P_env (g the smooth part's derivative; side_slope(i, up) the w·a beside input i), as
    (violation, (input, up)), or (0, None) when none does."""
    worst, release = 0.0, None
    for i in map(int, np.flatnonzero(seg < 0)):
        f = fixed[i]
        up = g[i] + side_slope(i, True) if f != "hi" else np.inf  # < 0: J falls going up
        down = g[i] + side_slope(i, False) if f != "lo" else -np.inf  # > 0: J falls going down
        if up < -worst:
            worst, release = -up, (i, True)
        if down > worst:
            worst, release = down, (i, False)
    return worst, release


def build_envelope(qp: EnergyQP, tmap, *, gamma: float, sample_time: float) -> EnvelopeProblem:
    """The table map's electrical-cost step for `qp` (tmap: vehicle/thruster.py's ThrusterMap)."""
    if not (math.isfinite(gamma) and gamma >= 0):
        raise ValueError(f"expected gamma >= 0 (m² per joule), found {gamma!r}")
    env = tmap.envelope()
    return EnvelopeProblem(
        qp=qp,
        weight=float(gamma) * float(sample_time),
        slope=env.slope,
        intercept=env.intercept,
        vertices=env.vertices[:, 0].copy(),
        gamma=float(gamma),
        gap=tmap.envelope_gap(),
    )
