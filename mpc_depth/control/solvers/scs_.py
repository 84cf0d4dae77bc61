"""`scs`: the SCS splitting conic solver (an optional extra: pip install 'mpc-depth[scs]').

A second, independent conic back-end: it solves the electrical cost's power-cone program
(cost.py) to cross-check Clarabel, and the quadratic cost's box QP as a conic program without
cones. Set up once; b and c are updated in place per step and each solve is warm-started from the
last. SCS is a first-order method: on this ill-conditioned problem it needs tight tolerances
(1e-12) and hundreds of iterations per step, milliseconds where Clarabel takes a fraction of
one, so it is a cross-check, not the back-end to run sweeps with. Its answer is not polished
(`polish: true` applies the same active-set refinement as Clarabel's), so that the comparison
sets two independent numerical paths side by side. A solve that stops at the iteration limit or
at its time limit (SOLVED_INACCURATE: a few steps near the cones' tip with an asymmetric power
model, or near a reference step; base.CONIC_SOLVE_SECONDS) is taken only if the polish reaches a
KKT point from it, and says so in its status.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from mpc_depth.control.cost import ElectricalProblem
from mpc_depth.control.qp import EnergyQP
from mpc_depth.control.solvers.base import CONIC_SOLVE_SECONDS, Solution, merge_options

DEFAULTS = {
    "eps_abs": 1e-12,
    "eps_rel": 1e-12,
    "eps_infeas": 1e-12,
    "max_iters": 100_000,
    "time_limit_secs": CONIC_SOLVE_SECONDS,  # a stop like max_iters (SOLVED_INACCURATE: the polish's rescue)
    "verbose": False,
    "polish": False,  # ours, not SCS's
}
OWN_OPTIONS = {"polish"}
STATUS_OK = {1}  # SOLVED
STATUS_RESCUE = {2}  # SOLVED_INACCURATE (the iteration or time limit): taken only if the polish reaches a KKT point


class _SCS:
    name = "scs"
    exact = True
    cones = True

    def __init__(self, options: dict | None = None) -> None:
        self._options = merge_options(self.name, DEFAULTS, dict(options or {}), allowed=None)
        self._solver: Any = None  # the library's solver object, made by setup()
        self._problem: ElectricalProblem = None  # type: ignore[assignment]  # set by setup() before a solve

    def _setup(self, problem: ElectricalProblem) -> None:
        import scipy.sparse as sp
        import scs

        from mpc_depth.errors import SolverOptionError

        form = problem.conic_form()
        self._form, self._problem, self._m = form, problem, form.m
        self._c = form.c0.copy()
        self._polish = bool(self._options["polish"])
        cone: dict[str, int | list[float]] = {"l": form.n_nonneg}
        if form.n_power:
            cone["p"] = [form.alpha] * form.n_power
        settings = {k: v for k, v in self._options.items() if k not in OWN_OPTIONS}
        data = {"P": sp.csc_matrix(form.P), "A": sp.csc_matrix(form.A), "b": form.b(0.0), "c": self._c.copy()}
        try:
            self._solver = scs.SCS(data, cone, **settings)
        except TypeError as exc:
            raise SolverOptionError(f"controller.solver_options: scs refused {settings}: {exc}") from None

    def _solve(self, q: np.ndarray, b: np.ndarray, u_prev: float) -> Solution:
        c = self._c
        t0 = time.perf_counter()
        c[: self._m] = q
        self._solver.update(b=b, c=c)
        out = self._solver.solve(warm_start=True)
        info = out["info"]
        x = np.array(out["x"][: self._m])
        finite = bool(np.all(np.isfinite(x)))
        code = int(info["status_val"])
        ok = code in STATUS_OK and finite
        status = str(info["status"])
        if finite and (code in STATUS_RESCUE or (ok and self._polish)):
            polished, pinfo = self._problem.polish(x, q, u_prev)
            if ok:
                x = polished
            elif pinfo["converged"]:
                x, ok, status = polished, True, f"{status}, polished to the optimum"
        dt = time.perf_counter() - t0
        return Solution(x=x if ok else None, ok=ok, status=status, iterations=int(info["iter"]), solve_time=dt)


class SCSConicBackend(_SCS):
    """The electrical cost (ElectricalProblem), with power cones."""

    def setup(self, problem: ElectricalProblem) -> None:
        self._setup(problem)

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, u_prev: float) -> Solution:
        return self._solve(q, self._form.b0 + self._form.b1 * u_prev, u_prev)


class SCSBackend(_SCS):
    """The quadratic cost's box QP (EnergyQP) as a conic program with nonnegative rows only."""

    def setup(self, qp: EnergyQP) -> None:
        self._setup(ElectricalProblem(qp=qp, weight=0.0))

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Solution:
        # without cones the rows are the box: I_Δ ΔU ≤ upper, −I_Δ ΔU ≤ −lower
        u_prev = -0.5 * float(lower[0] + upper[0])
        return self._solve(q, np.concatenate([upper, -lower]), u_prev)
