"""The electrical cost of a table map (cost.EnvelopeProblem) on the QP back-ends: DAQP and OSQP by
segments, Clarabel (and SCS, qpsolvers) on the lifted epigraph QP: two formulations of one problem.

**DAQP, by segments.** The envelope is linear on each of its segments [v_j, v_{j+1}], so with every
input u_i held to one segment s_i the step is a QP with a linear term of its own. DAQP solves it in
the absolute inputs u = u(k−1)·1 + I_Δ ΔU, where the segments are simple bounds (native's form:
G = I_Δ⁻ᵀ H I_Δ⁻¹, g_U = I_Δ⁻ᵀ q − G·1·u(k−1)),

    min ½uᵀGu + (g_U + w a_s)ᵀu   s.t.  max(u_min, v_{s_i}) ≤ u_i ≤ min(u_max, v_{s_i+1}),

in one workspace (G factorised once; the linear term and the bounds updated at every round; in u
the bounds are the segments' alone, not u(k−1)'s), and ΔU = I_Δ⁻¹(u − u(k−1)·1). Its
solution is the step's optimum when it is a KKT point of the whole problem: an input held at a
vertex v (not a limit of the box) is optimal there when the smooth part's derivative g_i in u_i
satisfies −w a_{right} ≤ g_i ≤ −w a_{left}, the subgradient of w·P_env at v; DAQP's multiplier of
that bound is λ_i = −(g_i + w a_{s_i}) (0 where no bound is active), so the check is
λ_i ≤ w(a_{s+1} − a_s) at a segment's upper vertex and −λ_i ≤ w(a_s − a_{s−1}) at its lower one, to
MULTIPLIER_TOL. Otherwise the input moves to the neighbouring segment, and the QP is solved again
from there: the point in hand is feasible for the new segments and not optimal there, so J falls
at every round, and there are finitely many assignments: the rounds end, at the epigraph QP's
optimum (the same problem OSQP and Clarabel solve, exactly).

The first round's segments are a guess (SegmentQP.seed): those of the unconstrained plan with the
envelope's slopes taken as a line (w a(u) ≈ c0 + c1 u, fitted to the segments near the trim input,
where the steady plan's inputs are), then those of the unconstrained plan with the slopes of the
segments in hand, PREDICT_PASSES times (none: on the paper step a pass gains nothing). Only a guess: the
answer is always DAQP's solve on the segments where the check holds, and when the guess is wrong
the check fails and the rounds run as above (the first round's point is feasible for its segments;
from there J falls): a wrong guess costs rounds, never exactness. On the paper step with a T200
table the guess is right on 84 % of the steps (one round; 1.19 on average, at most 4; from the last
step's segments, as before, 2.76 on average and at most 15). A round is one DAQP solve and a few
vector operations in Python; DAQP's workspace reads the bounds from the arrays it was set up with,
so a round writes the segments' bounds there and passes it the linear term alone (checked at setup:
`_bounds_held`; where it does not hold, the bounds are passed at every update).

OSQP takes the same rounds in ΔU (its box-QP solve on H, polished, in place of DAQP's; it gives no
multipliers: λ is read from ΔU, at the inputs on a bound): on the lifted QP its ADMM stalls short of
its 1e-12 tolerance on about one state in five of the paper's range, at any tolerance from 1e-8
down, while on the segments' box QPs it converges as on the quadratic cost.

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

from mpc_depth.control.qp import plan_form
from mpc_depth.control.solvers.base import Solution
from mpc_depth.control.solvers.daqp_ import EXIT_NAMES

MAX_ROUNDS = 64  # segment rounds per step before the step is a failed solve
PREDICT_PASSES = 0  # the guess's corrections by the slopes of the segments in hand (SegmentQP._guess)
# a vertex's multiplier may pass its slope jump by this much (DAQP's dual tolerance): two segments of
# one slope (a jump of 1e-18 on the T200 tables) do not pass an input to and fro on rounding
MULTIPLIER_TOL = 1e-12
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
        self._model: Any = None  # DAQP's workspace on the QP in u (daqp only)
        self._held = False  # whether it reads its bounds from the rows in hand (self._R)
        self.rounds = 0  # the last step's rounds (box-QP solves)

    def setup(self, problem) -> None:
        self._inner.setup(problem.qp)  # OSQP's rounds; for DAQP, its options checked
        self._problem = problem
        self._segments(problem)
        m = problem.m
        G = plan_form(problem.qp).G  # I_Δ⁻ᵀ H I_Δ⁻¹
        D = np.linalg.inv(problem.qp.A)  # I_Δ⁻¹: ΔU = D (u − u(k−1)·1)
        # the QP in u: its linear term f = w a_s + Dᵀq − G·1·u(k−1) = F z for z = [w a_s; q; u(k−1); 1],
        # and the unconstrained plan −G⁻¹ f (the guess's passes), of z too; the guess's first plan has
        # the envelope's slopes as a line, w a(u) ≈ c0 + c1 u: −(G + c1 I)⁻¹ (f without them + c0)
        F = np.hstack([np.eye(m), D.T, -G.sum(axis=1)[:, None], np.zeros((m, 1))])
        predict = -np.linalg.solve(G, F)
        c0, c1 = self._slope_line(float(problem.qp.u_trim))
        first = -np.linalg.solve(G + c1 * np.eye(m), F + np.hstack([np.zeros((m, 2 * m + 1)), np.full((m, 1), c0)]))
        self._predict = np.ascontiguousarray(predict)
        self._plain = np.ascontiguousarray(np.vstack([first[:, m:], F[:, m:]]))  # of [q; u(k−1); 1]
        self._z = np.zeros(2 * m + 2)
        self._z[-1] = 1.0
        self._z_slopes, self._z_q, self._z_plain = self._z[:m], self._z[m : 2 * m], self._z[m:]
        self._R = np.zeros((5, m))  # the rows of the segments in hand (DAQP's bounds, when held)
        self._D = np.ascontiguousarray(D)
        self._upper = np.ascontiguousarray(problem.qp.A.T)  # I_Δᵀ (OSQP's linear term in ΔU)
        self._none = bytes(m)  # m booleans all False, as bytes (the cheapest test of a small array)
        self._no_multipliers = bytes(8 * m)  # m multipliers all 0.0: no bound active
        self._take_rounds = self._box_qp_rounds
        if self.name == "daqp":
            self._model = self._daqp_model(np.ascontiguousarray(G), problem.qp)
            self._take_rounds = self._daqp_rounds

    def _slope_line(self, trim: float) -> tuple[float, float]:
        """(c0, c1): the line c0 + c1 u nearest the envelope's weighted slopes w a_j near the trim
        input (least squares over the segments whose middle is within an eighth of the box of it,
        each weighted by its width; all of them when that leaves fewer than two), c1 ≥ 0."""
        lo, hi, wa = self._rows[:3]
        middle = 0.5 * (lo + hi)
        near = np.abs(middle - trim) <= 0.125 * (hi[-1] - lo[0])
        if np.count_nonzero(near) < 2:
            near[:] = True
        width = np.sqrt(hi - lo)[near]
        fit = np.vstack([width, width * middle[near]]).T
        c0, c1 = np.linalg.lstsq(fit, width * wa[near], rcond=None)[0]
        return float(c0), max(float(c1), 0.0)

    def _segments(self, problem) -> None:
        """The segments that meet the box's interior, numbered from 0 here (segment j is the
        envelope's first + j), as rows: bounds on u, w·a_j and the multipliers' thresholds."""
        v, lo, hi = problem.vertices, problem.qp.lower, problem.qp.u_max
        first = max(int(np.searchsorted(v, lo, side="right")) - 1, 0)
        last = min(int(np.searchsorted(v, hi, side="left")) - 1, len(problem.slope) - 1)
        seg_lo = np.maximum(v[first : last + 1], lo)
        seg_hi = np.minimum(v[first + 1 : last + 2], hi)
        wa = problem.weight * problem.slope[first : last + 1]  # w·a_j
        # the multiplier beyond which a vertex is not optimal (the module docstring): the slope jump
        # above, minus the one below, and MULTIPLIER_TOL; ±∞ where the bound is a limit of the box
        jump = np.diff(wa) + MULTIPLIER_TOL
        up = np.append(np.where(seg_hi[:-1] < hi, jump, np.inf), np.inf)
        down = np.insert(np.where(seg_lo[1:] > lo, -jump, -np.inf), 0, -np.inf)
        self._rows = np.ascontiguousarray(np.vstack([seg_lo, seg_hi, wa, up, down]))
        self._interior = np.ascontiguousarray(v[first + 1 : last + 1])  # the vertices between them
        self._tol = 1e-9 * max(1.0, abs(lo), abs(hi))

    def _daqp_model(self, G: np.ndarray, qp) -> Any:
        """DAQP's workspace on the QP in u: Hessian G, simple bounds (the box until a round sets the
        segments'), with the settings DAQPBackend made of the options; whether it reads its bounds
        from the arrays it was given, the rows in hand's first two (`_bounds_held`)."""
        import daqp

        m = G.shape[0]
        R = self._R
        R[0], R[1] = qp.lower, qp.u_max
        model = daqp.Model()
        model.setup(G, np.zeros(m), np.zeros((0, m)), R[1], R[0])
        model.settings = self._inner._model.settings
        self._held = _bounds_held(model, G, R[1], R[0])
        return model

    def seed(self, q: np.ndarray, u_prev: float) -> np.ndarray:
        """The segments the rounds start from, for q and u(k−1) (`_guess`)."""
        return self._guess(self._start(q, u_prev)[: len(q)])

    def _start(self, q: np.ndarray, u_prev: float) -> np.ndarray:
        """z = [·; q; u(k−1)] set, and its product by the rows in hand: the guess's first plan (the
        first m entries) and the linear term f without the slopes (the rest)."""
        self._z_q[:] = q
        self._z[-2] = u_prev
        return self._plain.dot(self._z_plain)

    def _guess(self, plan: np.ndarray) -> np.ndarray:
        """The segments of `plan` (in u: the unconstrained plan with the slopes as a line), then of the
        unconstrained plan with the envelope's slopes on those segments (PREDICT_PASSES times, for the
        q and u(k−1) in z). A guess: any segments serve (the rounds correct them)."""
        interior, predict, z, slopes, wa = self._interior, self._predict, self._z, self._z_slopes, self._rows[2]
        seg = interior.searchsorted(plan, "right")
        for _ in range(PREDICT_PASSES):
            wa.take(seg, out=slopes, mode="clip")  # (seg is in range: clip only spares take a buffer)
            seg = interior.searchsorted(predict.dot(z), "right")
        return seg

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, u_prev: float) -> Solution:
        t0 = time.perf_counter()
        m = len(q)
        plain = self._start(q, u_prev)
        x, status, iterations = self._take_rounds(q, u_prev, self._guess(plain[:m]), plain[m:])
        return Solution(x, x is not None, status, iterations, time.perf_counter() - t0)

    def _daqp_rounds(self, q: np.ndarray, u_prev: float, seg: np.ndarray, plain: np.ndarray) -> tuple:
        """(ΔU or None, status, DAQP's iterations) from the segments `seg`: DAQP's QP in u on them (its
        linear term `plain` + w a_s) and its multipliers checked at the vertices (the module
        docstring), until they hold."""
        model: Any = self._model
        table, none, held, rows = self._rows, self._none, self._held, self._R
        iterations = 0
        for n in range(1, MAX_ROUNDS + 1):
            self.rounds = n
            if held:  # the segments' bounds written where the workspace reads them: f alone passed
                table.take(seg, axis=1, out=rows, mode="clip")  # bounds on u, w·a_s, the thresholds
                model.update(f=plain + rows[2])
            else:
                rows = table.take(seg, axis=1)
                model.update(f=plain + rows[2], bupper=rows[1], blower=rows[0])
            u, fval, exitflag, info = model.solve()
            iterations += info["iterations"]
            if exitflag != 1 or not math.isfinite(fval):
                return None, EXIT_NAMES.get(int(exitflag), f"exitflag_{exitflag}"), iterations
            lam = info["lam"]
            if lam.tobytes() != self._no_multipliers:  # a bound active: is it a vertex the input passes?
                up, down = lam > rows[3], lam < rows[4]  # to the segment above, below
                if up.tobytes() != none or down.tobytes() != none:
                    seg = seg + up - down
                    continue
            x = self._D.dot(u)  # the step's optimum, as ΔU
            x[0] -= u_prev
            return x, "optimal", iterations
        return None, "segment_limit", iterations

    def _box_qp_rounds(self, q: np.ndarray, u_prev: float, seg: np.ndarray, plain: np.ndarray) -> tuple:
        """_daqp_rounds through the back-end's box-QP adapter in ΔU (OSQP's gives no multipliers: they
        are λ = −(g + w a_s) from ΔU, g = Dᵀ(HΔU + q) the smooth part's derivative in u, D = I_Δ⁻¹)."""
        table, upper, H, tol = self._rows, self._upper, self._problem.qp.H, self._tol
        iterations = 0
        for n in range(1, MAX_ROUNDS + 1):
            self.rounds = n
            rows = table.take(seg, axis=1)
            bounds = rows[:2] - u_prev
            sol = self._inner.solve(q + upper.dot(rows[2]), bounds[0], bounds[1])
            iterations += sol.iterations
            if not sol.ok:
                return None, sol.status, iterations
            x = sol.x
            u = u_prev + np.cumsum(x)
            grad = H.dot(x) + q
            lam = np.append(grad[1:], 0.0) - grad - rows[2]
            up = (lam > rows[3]) & (u >= rows[1] - tol)  # only at a bound: OSQP's λ is not exactly 0 off it
            down = (lam < rows[4]) & (u <= rows[0] + tol)
            if not (up.any() or down.any()):
                return x, "optimal", iterations
            seg = seg + up - down
        return None, "segment_limit", iterations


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


def _bounds_held(model: Any, G: np.ndarray, upper: np.ndarray, lower: np.ndarray) -> bool:
    """Whether DAQP's workspace `model` (set up with the arrays `upper` and `lower`) reads its bounds
    from them: daqp.Model keeps the arrays it is given (contiguous float64: no copy) and derives the
    bounds' terms of its problem from them whenever the linear term is updated. Tried: bounds written
    into the arrays that exclude the unconstrained plan must hold the solution; the box written back.
    When they do not, the rounds pass the bounds at every update."""
    box = upper.copy(), lower.copy()
    span = box[0] - box[1]
    target = box[1] + 0.25 * span  # the plan for this linear term, inside the box
    upper[:] = box[1] + 0.8 * span
    lower[:] = box[1] + 0.75 * span
    model.update(f=-G.dot(target))
    u, _, exitflag, _ = model.solve()
    held = exitflag == 1 and bool(np.all((u >= lower - 1e-9) & (u <= upper + 1e-9)))
    upper[:], lower[:] = box
    model.update(f=np.zeros(len(upper)), bupper=upper, blower=lower)
    return held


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
