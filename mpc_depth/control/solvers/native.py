"""`native` for the electrical cost: the kernel's compiled solver (kernel.power_qp), the one the
batch path runs, on the one-run path.

The step, in the absolute inputs U = u(k−1) + I_Δ ΔU, is

    min ½UᵀGU + g_Uᵀ U + w·Σ φ(U_i),   u_min ≤ U_i ≤ u_max,

with G = I_Δ⁻ᵀ H I_Δ⁻¹ (cost.py's H_U = DᵀHD, D = I_Δ⁻¹), g_U = I_Δ⁻ᵀ q − G·u(k−1)·1, w = γ·Tc·k and
φ(u) = u₊^e + u₋^e/ρ: a semismooth Newton method with a line search on J and coordinate-descent
sweeps (Newton's own step on J with Chebyshev's second-order correction where every input is well
inside), started from the last sample's solution with its first step on the factor in hand (the
kernel's `work` keeps both), stopped on the KKT residual of a scaled problem (kernel.POWER_TOL) or
its iteration cap. It takes momentum theory and the power law (any
exponent > 1, the reverse ratio), and a table map (cost.EnvelopeProblem): φ is then the envelope
P_env(u) = max_j (a_j u + b_j), w = γ·Tc, whose prox is closed form too (soft thresholding by the
slopes: a point moves to a kink when the slope jump covers it), by kernel.envelope_qp, the same
semismooth Newton method, which ends exactly once each input's segment, kink or limit is right.

Options: `max_iter` (the cap, default kernel.power_qp_max_iter(m)) and `tol` (default
kernel.POWER_TOL). An iteration cap or a non-finite value is a failed solve (`Solution.ok` false,
status `iteration_limit` or `non_finite`), which the controller's failure policy handles, as the
batch path does: never another solver in its place.

`plan` is the controller's per-sample call (EnergyMPC.step): the kernel's native_step from the
state increment, as the batch computes it; `solve` takes the linear term q as every back-end does
(compare-solvers' shadow mode).
"""

from __future__ import annotations

import time

import numpy as np

from mpc_depth import kernel as core
from mpc_depth.control.cost import ElectricalProblem, EnvelopeProblem
from mpc_depth.control.qp import plan_form
from mpc_depth.control.solvers.base import Solution, merge_options

OPTIONS = {"max_iter", "tol"}


def _compiled(name: str):
    try:
        return core.compiled(name)
    except ImportError as exc:
        from mpc_depth.errors import MissingDependencyError

        raise MissingDependencyError(
            f"the native back-end needs numba, which cannot be imported ({exc}): reinstall mpc-depth "
            "(pip install --force-reinstall numba), or use solver clarabel"
        ) from None


def native_options(options: dict, m: int) -> tuple[int, float]:
    """(max_iter, tol) from the back-end's options, checked (SolverOptionError otherwise)."""
    from mpc_depth.errors import SolverOptionError

    merged = merge_options("native", {"max_iter": core.power_qp_max_iter(m), "tol": core.POWER_TOL}, options, OPTIONS)
    cap, tol = merged["max_iter"], merged["tol"]
    if isinstance(cap, bool) or not isinstance(cap, int) or cap < 1:
        raise SolverOptionError(f"controller.solver_options: native max_iter must be an integer >= 1, found {cap!r}")
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (0 < tol < 1):
        raise SolverOptionError(
            f"controller.solver_options: native tol must be a number in (0, 1), found {tol!r}"
            + (" (a residual of 0 is never met: every step would end at its iteration cap)" if tol == 0 else "")
        )
    return int(cap), float(tol)


class NativeBackend:
    name = "native"
    exact = True
    cones = True  # it solves the power term (natively, not by cones)

    def __init__(self, options: dict | None = None) -> None:
        self._options = dict(options or {})
        self._problem: ElectricalProblem | EnvelopeProblem = None  # type: ignore[assignment]  # set by setup()

    def setup(self, problem) -> None:
        if not isinstance(problem, (ElectricalProblem, EnvelopeProblem)):
            from mpc_depth.errors import BackendCapabilityError

            raise BackendCapabilityError(
                "the native back-end solves the electrical cost (momentum theory, a power law or a table "
                "map's envelope); for the quadratic cost use daqp, osqp or clarabel"
            )
        m = problem.m
        self.max_iter, self.tol = native_options(self._options, m)
        self._problem = problem
        qp = problem.qp
        plan = plan_form(qp)
        self.G = np.ascontiguousarray(plan.G)
        self.D = np.ascontiguousarray(plan.D)
        self.D_R = np.ascontiguousarray(plan.D_R)
        self._Dt = np.linalg.inv(qp.A).T.copy()  # I_Δ⁻ᵀ: g_U from q
        self.weight = float(problem.weight)
        if isinstance(problem, EnvelopeProblem):  # the envelope's K segments (kernel.envelope_qp)
            self.c_rev, self.exponent = 1.0, 1.5
            self.vertices = np.ascontiguousarray(problem.vertices, dtype=float)
            self.slopes = np.ascontiguousarray(problem.slope, dtype=float)
            self.lower, self.upper = float(qp.lower), float(qp.u_max)
        else:
            self.c_rev = 1.0 / float(problem.reverse_ratio)
            self.exponent = float(problem.exponent)
            self.vertices, self.slopes = np.zeros(1), np.zeros(1)
            self.lower, self.upper = float(problem.u_min), float(problem.u_max)
        self.segments = len(self.slopes) if isinstance(problem, EnvelopeProblem) else 0
        self.U = np.zeros(m)  # the plan in U, the next sample's warm start
        self._dstar = np.zeros(m)
        self._work = np.zeros(core.power_work_size(m))
        self._free = np.zeros(m, dtype=np.int64)
        self._no_preview = np.zeros(1)
        self._step = _compiled("native_step")
        self._qp = _compiled("envelope_qp" if self.segments else "power_qp")

    def plan(self, dx: np.ndarray, ey: float, ut: float, reference, u_prev: float) -> tuple[int, int]:
        """The sample's plan into self.U from the state increment dx (an array of n), e_y (y − r,
        or y with preview, whose R(k+1) is `reference`; None without) and u(k−1) − u_trim:
        kernel.native_step. Returns (exit, iterations)."""
        preview = reference is not None
        return self._step(
            dx.shape[0],
            self.G,
            self.D,
            self.D_R,
            dx,
            ey,
            ut,
            preview,
            reference if preview else self._no_preview,
            u_prev,
            self.lower,
            self.upper,
            self.weight,
            self.c_rev,
            self.exponent,
            self.vertices,
            self.slopes,
            self.segments,
            self.U,
            self._dstar,
            self._work,
            self._free,
            self.max_iter,
            self.tol,
        )

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, u_prev: float) -> Solution:
        """ΔU for the linear term q and u(k−1) (the box on I_Δ ΔU is implied by u(k−1) and the
        limits): g_U = I_Δ⁻ᵀ q − G·u(k−1)·1, then kernel.power_qp (from the last solution it keeps;
        the last plan shifted before the first)."""
        t0 = time.perf_counter()
        U = self.U
        U[:-1] = U[1:]  # kernel.power_shift, as a slice (the kernel's is compiled: here it would be a Python loop)
        g = self._Dt.dot(q) - self.G.dot(np.full(len(q), u_prev))
        shape = (self.vertices, self.slopes, self.segments) if self.segments else (self.c_rev, self.exponent)
        exit_, iterations = self._qp(
            self.G,
            g,
            self.lower,
            self.upper,
            self.weight,
            *shape,
            U,
            self._work,
            self._free,
            self.max_iter,
            self.tol,
        )
        ok = exit_ >= 0
        x = np.diff(U, prepend=u_prev) if ok else None
        dt = time.perf_counter() - t0
        return Solution(x=x, ok=ok, status=core.QP_STATUS[exit_], iterations=int(iterations), solve_time=dt)
