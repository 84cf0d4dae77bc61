"""`clarabel`: the Clarabel interior-point solver; the box as two non-negative cones.

Set up once; q and the right-hand side b are updated in place per step (Clarabel's data
updates). Interior-point methods do not warm start, so none is attempted.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from mpc_depth.control.qp import EnergyQP
from mpc_depth.control.solvers.base import Solution, merge_options

DEFAULTS = {
    "verbose": False,
    # 1e-11 still leaves one first move of the triangle scenario 5e-6 N off; 1e-13 agrees to 2e-8
    "tol_gap_abs": 1e-13,
    "tol_gap_rel": 1e-13,
    "tol_feas": 1e-13,
    "tol_ktratio": 1e-9,
    "presolve_enable": False,
    # the KKT system's static regularisation (default 1e-8) moves a first move of the 3-state lag model
    # (120 N, cond H 3e5) 1.2e-6 N; 1e-12 keeps every shipped scenario within 1e-6 (.ci/run's gates)
    "static_regularization_constant": 1e-12,
}


class ClarabelBackend:
    name = "clarabel"
    exact = True

    def __init__(self, options: dict | None = None) -> None:
        self._options = merge_options(self.name, DEFAULTS, dict(options or {}), allowed=None)
        self._solver: Any = None  # the library's solver object, made by setup()

    def setup(self, qp: EnergyQP) -> None:
        import clarabel
        import scipy.sparse as sp

        from mpc_depth.errors import SolverOptionError

        settings = clarabel.DefaultSettings()
        for key, value in self._options.items():
            if not hasattr(settings, key):
                allowed = sorted(k for k in dir(settings) if not k.startswith("_") and k != "default")
                raise SolverOptionError(
                    f"controller.solver_options: unknown clarabel option {key!r}; allowed: {', '.join(allowed)}"
                )
            try:
                setattr(settings, key, value)
            except (TypeError, ValueError, OverflowError) as exc:
                raise SolverOptionError(f"controller.solver_options: clarabel option {key}={value!r}: {exc}") from None
        m = qp.n_vars
        self._m = m
        G = np.vstack([qp.A, -qp.A])
        lower, upper = qp.bounds(0.0)
        self._status_ok = {clarabel.SolverStatus.Solved}
        # the objective scaled to max |H| <= 1 (its minimiser is the same): the tolerances are absolute,
        # and a fin input in rad can give max |H| ~ 1e5, where 1e-13 is out of reach (InsufficientProgress)
        self._scale = 1.0 / max(1.0, float(np.abs(qp.H).max()))
        self._solver = clarabel.DefaultSolver(
            sp.csc_matrix(np.triu(qp.H) * self._scale),
            np.zeros(m),
            sp.csc_matrix(G),
            np.concatenate([upper, -lower]),
            [clarabel.NonnegativeConeT(G.shape[0])],
            settings,
        )

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Solution:
        s = self._solver
        t0 = time.perf_counter()
        s.update(q=q * self._scale if self._scale != 1.0 else q, b=np.concatenate([upper, -lower]))
        sol = s.solve()
        dt = time.perf_counter() - t0
        x = np.array(sol.x)
        ok = sol.status in self._status_ok and np.all(np.isfinite(x))
        return Solution(
            x=x if ok else None, ok=bool(ok), status=str(sol.status), iterations=int(sol.iterations), solve_time=dt
        )
