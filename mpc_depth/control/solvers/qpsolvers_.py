"""`qpsolvers:NAME`: any solver that qpsolvers knows, through `qpsolvers.solve_problem`.

qpsolvers has no set-up/update life cycle, so the problem is handed over whole at every step;
options are passed through to the named solver unchanged. What a solver prints through Python's
stdout during a step is discarded unless the options ask for `verbose` (OSQP 1.x prints a line on
every solve without an active set, whatever `verbose` says: osqp issue #785).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from mpc_depth.control.qp import EnergyQP
from mpc_depth.control.solvers.base import Solution


class QpsolversBackend:
    exact = True

    def __init__(self, solver: str, options: dict | None = None) -> None:
        self.name = f"qpsolvers:{solver}"
        self._solver = solver
        self._options = dict(options or {})

    def setup(self, qp: EnergyQP) -> None:
        import qpsolvers

        from mpc_depth.errors import SolverNotInstalledError

        if self._solver not in qpsolvers.available_solvers:
            raise SolverNotInstalledError(
                f"qpsolvers has no installed solver {self._solver!r}; installed: "
                f"{', '.join(sorted(qpsolvers.available_solvers)) or 'none'} "
                f"(install one with: pip install 'qpsolvers[{self._solver}]')"
            )
        self._qpsolvers = qpsolvers
        self._H = qp.H
        self._G = np.vstack([qp.A, -qp.A])
        sparse, dense = getattr(qpsolvers, "sparse_solvers", ()), getattr(qpsolvers, "dense_solvers", ())
        if self._solver in sparse and self._solver not in dense:
            import scipy.sparse as sp  # what such a solver takes: qpsolvers would convert (and warn) each step

            self._H, self._G = sp.csc_matrix(self._H), sp.csc_matrix(self._G)
        if self._options:  # the options checked by the solver itself, on this QP from rest
            from mpc_depth.errors import SolverOptionError

            lower, upper = qp.bounds(0.0)
            problem = qpsolvers.Problem(self._H, np.zeros(qp.n_vars), self._G, np.concatenate([upper, -lower]))
            try:
                qpsolvers.solve_problem(problem, solver=self._solver, **self._options)
            except Exception as exc:  # each solver raises its own kind for a bad option
                raise SolverOptionError(
                    f"controller.solver_options: {self.name} refused {self._options}: "
                    f"{type(exc).__name__}: {' '.join(str(exc).split())}"
                ) from None

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Solution:
        qps = self._qpsolvers
        problem = qps.Problem(self._H, q, self._G, np.concatenate([upper, -lower]))
        stdout = sys.stdout
        if not self._options.get("verbose"):
            from mpc_depth.control.solvers.osqp_ import DISCARD

            sys.stdout = DISCARD
        t0 = time.perf_counter()
        try:
            sol = qps.solve_problem(problem, solver=self._solver, **self._options)
        except qps.SolverError as exc:
            return Solution(x=None, ok=False, status=f"error: {exc}", iterations=0, solve_time=time.perf_counter() - t0)
        finally:
            sys.stdout = stdout
        dt = time.perf_counter() - t0
        ok = bool(sol.found) and sol.x is not None and bool(np.all(np.isfinite(sol.x)))
        return Solution(
            x=np.array(sol.x) if ok else None, ok=ok, status="found" if ok else "not_found", iterations=0, solve_time=dt
        )
