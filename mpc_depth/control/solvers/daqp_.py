"""`daqp`: the DAQP dual active-set solver, exact on this small dense QP and the fastest measured.

A `daqp.Model` workspace is allocated once; the linear term and bounds are updated per step.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from mpc_depth.control.qp import EnergyQP
from mpc_depth.control.solvers.base import Solution, merge_options

DEFAULTS: dict = {"primal_tol": 1e-9}
EXIT_NAMES = {
    1: "optimal",
    2: "soft_optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration_limit",
    -5: "nonconvex",
    -6: "overdetermined_initial_active_set",
}


class DAQPBackend:
    name = "daqp"
    exact = True

    def __init__(self, options: dict | None = None) -> None:
        self._options = merge_options(self.name, DEFAULTS, dict(options or {}), allowed=None)
        self._model: Any = None  # the library's solver object, made by setup()

    def setup(self, qp: EnergyQP) -> None:
        import daqp

        from mpc_depth.errors import SolverOptionError

        lower, upper = qp.bounds(0.0)
        model = daqp.Model()
        model.setup(np.ascontiguousarray(qp.H), np.zeros(qp.n_vars), np.ascontiguousarray(qp.A), upper, lower)
        settings = model.settings
        unknown = sorted(set(self._options) - set(settings))
        if unknown:
            raise SolverOptionError(
                f"controller.solver_options: unknown daqp option(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(sorted(settings))}"
            )
        try:
            model.settings = {**settings, **self._options}
        except (TypeError, ValueError, OverflowError) as exc:
            raise SolverOptionError(f"controller.solver_options: daqp refused {self._options}: {exc}") from None
        self._model = model

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Solution:
        model = self._model
        t0 = time.perf_counter()
        model.update(f=q, bupper=upper, blower=lower)
        x, fval, exitflag, info = model.solve()
        dt = time.perf_counter() - t0
        ok = exitflag == 1 and math.isfinite(fval)  # the objective is NaN or infinite whenever x is
        return Solution(
            x=x if ok else None,  # a new array from each solve
            ok=ok,
            status="optimal" if exitflag == 1 else EXIT_NAMES.get(int(exitflag), f"exitflag_{exitflag}"),
            iterations=int(info["iterations"]),
            solve_time=dt,
        )
