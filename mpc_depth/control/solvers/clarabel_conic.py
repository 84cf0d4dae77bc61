"""`clarabel` for the electrical cost: the conic program of cost.py with Clarabel's power cones.

Set up once with the fixed P and A (and the cones); at each step only the linear cost q and the
right-hand side b are updated in place (Clarabel's data updates, which need presolve off), then
solved. Interior-point methods do not warm start, so none is attempted.

Accuracy: the power cones are non-symmetric, and Clarabel stops at its gap tolerance a little
inside them. On this ill-conditioned problem (the condensed Hessian's condition number is ~6e3) a
relative gap of 1e-10 still leaves first moves ~1e-4 N from the optimum, and 1e-12 costs twice the
iterations. So the solve runs at 1e-9 and the answer is then polished on its active set
(ElectricalProblem.polish: damped Newton steps on J itself), which brings the first move to within
1e-8 N of SCS at 1e-12 at a fraction of the cost; `polish: false` turns it off. The polish never
returns a point with a higher J than Clarabel's. Near the cones' tip (inputs near 0 N, with an
asymmetric power model) Clarabel sometimes stops with InsufficientProgress; that answer is taken
only when the polish reaches a KKT point from it (the problem is strictly convex, so that point is
the optimum), else the step fails and the controller's failure policy applies. Each solve stops
at base.CONIC_SOLVE_SECONDS (Clarabel's `time_limit`), rescued by the polish the same way.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from mpc_depth.control.cost import ElectricalProblem
from mpc_depth.control.solvers.base import CONIC_SOLVE_SECONDS, Solution, merge_options

DEFAULTS = {
    "verbose": False,
    "tol_gap_abs": 1e-9,
    "tol_gap_rel": 1e-9,
    "tol_feas": 1e-9,
    "tol_ktratio": 1e-7,
    # Clarabel reports AlmostSolved when only these are met; near the cones' tips (inputs near 0 N)
    # it sometimes stops there, and the polish takes it the rest of the way
    "reduced_tol_gap_abs": 1e-7,
    "reduced_tol_gap_rel": 1e-7,
    "reduced_tol_feas": 1e-7,
    "reduced_tol_ktratio": 1e-5,
    "presolve_enable": False,  # data updates need it off
    "time_limit": CONIC_SOLVE_SECONDS,  # s; a step stopped by it is rescued like InsufficientProgress
    "polish": True,  # ours, not Clarabel's: see the module docstring
}
OWN_OPTIONS = {"polish"}


class ClarabelConicBackend:
    name = "clarabel"
    exact = True
    cones = True

    def __init__(self, options: dict | None = None) -> None:
        self._options = merge_options(self.name, DEFAULTS, dict(options or {}), allowed=None)
        self._solver: Any = None  # the library's solver object, made by setup()
        self._problem: ElectricalProblem = None  # type: ignore[assignment]  # set by setup() before a solve

    def setup(self, problem: ElectricalProblem) -> None:
        import clarabel
        import scipy.sparse as sp

        from mpc_depth.errors import SolverOptionError

        settings = clarabel.DefaultSettings()
        for key, value in self._options.items():
            if key in OWN_OPTIONS:
                continue
            if not hasattr(settings, key):
                allowed = sorted(
                    [k for k in dir(settings) if not k.startswith("_") and k != "default"] + list(OWN_OPTIONS)
                )
                raise SolverOptionError(
                    f"controller.solver_options: unknown clarabel option {key!r}; allowed: {', '.join(allowed)}"
                )
            try:
                setattr(settings, key, value)
            except (TypeError, ValueError, OverflowError) as exc:
                raise SolverOptionError(f"controller.solver_options: clarabel option {key}={value!r}: {exc}") from None
        if settings.presolve_enable:
            raise SolverOptionError(
                "controller.solver_options: clarabel's presolve_enable must stay false for the "
                "electrical cost (the data are updated in place at every step)"
            )
        self._polish = bool(self._options["polish"])
        form = problem.conic_form()
        self._form = form
        self._problem = problem
        cones = [clarabel.NonnegativeConeT(form.n_nonneg)] + [clarabel.PowerConeT(form.alpha)] * form.n_power
        self._c = form.c0.copy()
        self._m = form.m
        self._status_ok = {clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved}
        # near the cones' tip (inputs near 0 N with reverse_efficiency_ratio < 1) Clarabel can stop
        # with InsufficientProgress at a point the polish takes to a KKT point: accepted only then;
        # the same for a solve stopped by its time limit (MaxTime)
        self._status_rescue = {clarabel.SolverStatus.InsufficientProgress, clarabel.SolverStatus.MaxTime}
        self._solver = clarabel.DefaultSolver(
            sp.csc_matrix(form.P), self._c, sp.csc_matrix(form.A), form.b(0.0), cones, settings
        )

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, u_prev: float) -> Solution:
        """ΔU for the linear term q and u(k−1); `lower`/`upper` (the box on I_Δ ΔU) are implied by
        u(k−1) and u_max and kept for the QP interface's shape."""
        s, form, c = self._solver, self._form, self._c
        t0 = time.perf_counter()
        c[: self._m] = q
        s.update(q=c, b=form.b0 + form.b1 * u_prev)
        sol = s.solve()
        x = np.array(sol.x[: self._m])
        finite = bool(np.all(np.isfinite(x)))
        ok = sol.status in self._status_ok and finite
        status = str(sol.status)
        if self._polish and (ok or (finite and sol.status in self._status_rescue)):
            x, info = self._problem.polish(x, q, u_prev)
            if not ok and info["converged"]:
                ok, status = True, f"{status}, polished to the optimum"
        dt = time.perf_counter() - t0
        return Solution(x=x if ok else None, ok=ok, status=status, iterations=int(sol.iterations), solve_time=dt)
