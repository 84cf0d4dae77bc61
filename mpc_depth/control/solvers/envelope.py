"""The electrical cost of a table map (cost.EnvelopeProblem) on the QP back-ends: DAQP and OSQP by
segments, Clarabel (and SCS, qpsolvers) on the lifted epigraph QP: two formulations of one problem.

**DAQP, by segments.** The envelope is linear on each of its segments [v_j, v_{j+1}], so with every
input u_i held to one segment s_i the step is the box QP of qp.py with a linear term of its own,

    min ½ΔUᵀHΔU + (q + w I_Δᵀ a_s)ᵀΔU   s.t.  max(u_min, v_{s_i}) ≤ u_i ≤ min(u_max, v_{s_i+1}),

which DAQP solves on the same H as the quadratic cost (one factorisation, bounds and linear term
updated). Its solution is the step's optimum when it is a KKT point of the whole problem: an input
held at a vertex v (not a limit of the box) is optimal there when the smooth part's derivative g_i
in u_i satisfies −w a_{right} ≤ g_i ≤ −w a_{left}, the subgradient of w·P_env at v. Otherwise it moves
to the neighbouring segment, and the QP is solved again from there: the point in hand is feasible
for the new segments and not optimal there, so J falls at every round, and there are finitely many
assignments: the rounds end, at the epigraph QP's optimum (the same problem OSQP and Clarabel solve,
exactly). The segments are warm-started from the step before (on the paper step with a T200 table:
about 3 rounds a step on average, at most 15; each round is one DAQP solve and a few vector
operations in Python, which is why the step costs several quadratic-cost steps).

OSQP takes the same rounds (its box-QP solve, polished, in place of DAQP's): on the lifted QP its
ADMM stalls short of its 1e-12 tolerance on about one state in five of the paper's range, at any
tolerance from 1e-8 down, while on the segments' box QPs it converges as on the quadratic cost.

**Clarabel, SCS, qpsolvers.** The lifted QP (cost.LiftedQP: [ΔU, t'], one row per input and
segment) through the back-end's own box-QP adapter: an interior point on the epigraph, a check of
the segments' answer by another formulation. An interior point stops a little inside, and on the
envelope's kinks (where many inputs sit: the cost is piecewise linear) its first move can be a few
1e-6 N from the optimum at any tolerance Clarabel reaches (2.7e-6 N on 2 steps of the paper step
with a T200 table). Its answer is then polished to the exact optimum on its active set
(cost.EnvelopeProblem.polish: a primal active-set method on the envelope's pieces, seeded by the
interior point, checked by its KKT conditions; the raw answer is kept when the polish does not reach
them); `polish: false` in the solver options turns it off.

Both take `solve(q, lower, upper, u_prev)` as the conic adapters do (lower and upper, the plain box,
are not needed: the problem holds it).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from mpc_depth.control.solvers.base import Solution
from mpc_depth.control.solvers.daqp_ import EXIT_NAMES

MAX_ROUNDS = 64  # segment rounds per step before the step is a failed solve
# Clarabel on the lifted QP: its box-QP tolerances (1e-13) leave a step AlmostSolved about one time in
# 25 (the epigraph's LP part); at 1e-12 first moves are within 1e-8 N of the segments', and a step
# that 1e-12 leaves unsolved is tried again at 1e-13; one state in 25 of the paper's range stays
# AlmostSolved at both, a failed step (the failure policy applies)
LIFTED_DEFAULTS = {"clarabel": {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "tol_ktratio": 1e-8}}


class SegmentQP:
    """A box-QP back-end (daqp, osqp) on the table map's electrical cost, by segments (the module
    docstring); DAQP's workspace is called directly, the per-step path."""

    exact = True

    def __init__(self, name: str = "daqp", options: dict | None = None) -> None:
        from mpc_depth.control.solvers import make_backend

        self.name = name
        self._inner: Any = make_backend(name, options)
        self._problem: Any = None  # cost.EnvelopeProblem, set by setup()
        self._seg: np.ndarray | None = None

    def setup(self, problem) -> None:
        self._inner.setup(problem.qp)
        self._problem = problem
        v, lo, hi = problem.vertices, problem.qp.lower, problem.qp.u_max
        # the segments that meet the box's interior, and per segment its bounds on u and whether each
        # bound is a vertex of the envelope (a kink: its multiplier is checked) or a limit of the box
        self._first = max(int(np.searchsorted(v, lo, side="right")) - 1, 0)
        self._last = min(int(np.searchsorted(v, hi, side="left")) - 1, len(problem.slope) - 1)
        self._lo = np.maximum(v[:-1], lo)
        self._hi = np.minimum(v[1:], hi)
        index = np.arange(len(problem.slope))
        self._lo_kink = (self._lo > lo) & (index > self._first)
        self._hi_kink = (self._hi < hi) & (index < self._last)
        self._wa = problem.weight * problem.slope  # w·a_j
        self._tol = 1e-9 * max(1.0, abs(lo), abs(hi))
        self._seg = None

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, u_prev: float) -> Solution:
        p = self._problem
        daqp = self.name == "daqp"
        model: Any = self._inner._model if daqp else None  # DAQP's workspace, called directly
        t0 = time.perf_counter()
        seg = self._seg
        if seg is None:
            start = min(max(int(np.searchsorted(p.vertices, u_prev, side="right")) - 1, self._first), self._last)
            seg = np.full(p.m, start)
        iterations = 0
        wa, tol = self._wa, self._tol
        for _round in range(MAX_ROUNDS):
            lo, hi, slope = self._lo[seg], self._hi[seg], wa[seg]
            lin = q + np.cumsum(slope[::-1])[::-1]  # q + w I_Δᵀ a_s
            if daqp:
                model.update(f=lin, bupper=hi - u_prev, blower=lo - u_prev)
                x, fval, exitflag, info = model.solve()
                iterations += int(info["iterations"])
                ok = exitflag == 1 and math.isfinite(fval)
                status = "optimal" if exitflag == 1 else EXIT_NAMES.get(int(exitflag), f"exitflag_{exitflag}")
            else:
                sol = self._inner.solve(lin, lo - u_prev, hi - u_prev)
                x, ok, status = sol.x, sol.ok, sol.status
                iterations += sol.iterations
            if not ok:
                self._seg = None
                return Solution(None, False, status, iterations, time.perf_counter() - t0)
            u = u_prev + np.cumsum(x)
            at_hi = (u >= hi - tol) & self._hi_kink[seg]
            at_lo = (u <= lo + tol) & self._lo_kink[seg]
            if not (at_hi.any() or at_lo.any()):  # no input at a kink: the segments' optimum is the step's
                self._seg = seg
                return Solution(x, True, "optimal", iterations, time.perf_counter() - t0)
            grad = p.qp.H @ x + q  # the smooth part's gradient in ΔU; in u: Dᵀ grad (D = I_Δ⁻¹)
            g = grad - np.append(grad[1:], 0.0)
            up = at_hi & (g + wa[np.minimum(seg + 1, self._last)] < 0.0)
            down = at_lo & (g + wa[np.maximum(seg - 1, self._first)] > 0.0)
            if not (up.any() or down.any()):
                self._seg = seg
                return Solution(x, True, "optimal", iterations, time.perf_counter() - t0)
            seg = seg + up - down
        self._seg = None
        return Solution(None, False, "segment_limit", iterations, time.perf_counter() - t0)


class LiftedBackend:
    """A QP back-end (osqp, clarabel, qpsolvers:NAME) on the lifted epigraph QP: x = [ΔU, t]."""

    exact = True

    def __init__(self, name: str, options: dict | None = None) -> None:
        from mpc_depth.control.solvers import make_backend

        self.name = name
        options = dict(options or {})
        self._polish = bool(options.pop("polish", True))  # ours (cost.EnvelopeProblem.polish), not the back-end's
        self._inner = make_backend(name, {**LIFTED_DEFAULTS.get(name, {}), **options})
        # a second try, for a step the first leaves unsolved (AlmostSolved): the back-end's own box-QP
        # tolerances (a looser third, 1e-10, would solve it but miss the first move by up to 3e-6 N)
        tries = [options] if name in LIFTED_DEFAULTS and not options else []
        self._again = [make_backend(name, o) for o in tries]
        self._problem: Any = None  # cost.EnvelopeProblem, set by setup()

    def setup(self, problem) -> None:
        self._problem = problem
        self._inner.setup(problem.lifted())
        for backend in self._again:
            backend.setup(problem.lifted())

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, u_prev: float) -> Solution:
        p = self._problem
        lo, hi = p.lifted().bounds(u_prev)
        sol = self._inner.solve(p.lifted_linear(q), lo, hi)
        for backend in self._again:
            if sol.ok:
                break
            again = backend.solve(p.lifted_linear(q), lo, hi)
            sol = again._replace(
                iterations=sol.iterations + again.iterations, solve_time=sol.solve_time + again.solve_time
            )
        x = None if sol.x is None else np.array(sol.x[: p.m])
        ok = sol.ok and x is not None and bool(np.all(np.isfinite(x)))
        if ok and self._polish:  # the interior point's answer to the exact optimum (EnvelopeProblem.polish)
            t0 = time.perf_counter()
            x, info = p.polish(x, q, u_prev)
            # the raw answer is kept when the polish does not reach the KKT point: said in the status
            status = sol.status if info["polished"] else f"{sol.status} (unpolished)"
            sol = sol._replace(status=status, solve_time=sol.solve_time + time.perf_counter() - t0)
        return Solution(x if ok else None, ok, sol.status, sol.iterations, sol.solve_time)


def make_envelope_backend(name: str, options: dict | None = None):
    """The table map's electrical-cost back-end by name: daqp and osqp by segments, native by its
    compiled solver (kernel.envelope_qp), the others (clarabel, scs, qpsolvers:NAME) on the lifted
    QP; the closed form cannot take it."""
    if name in ("daqp", "osqp"):
        return SegmentQP(name, options)
    if name == "native":  # the kernel's compiled solver, by the envelope's prox (solvers/native.py)
        from mpc_depth.control.solvers.native import NativeBackend

        return NativeBackend(options)
    if name == "closed":
        from mpc_depth.errors import BackendCapabilityError

        raise BackendCapabilityError(
            "the electrical cost of a table map is a QP with the envelope's rows; the closed form takes "
            "no rows: use daqp, osqp or clarabel"
        )
    return LiftedBackend(name, options)


__all__ = ["SegmentQP", "LiftedBackend", "make_envelope_backend", "MAX_ROUNDS"]
