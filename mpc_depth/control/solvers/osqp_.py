"""`osqp`: OSQP, set up once, q and bounds updated per step, warm-started.

OSQP's default tolerance (1e-3) is far too loose on this ill-conditioned Hessian (condition
number 3e3-1.6e4): its first move can be 1.4 N off. The defaults below make it agree with the
exact back-ends to 1e-6 N; solution polishing recovers the exact active set.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from mpc_depth.control.qp import EnergyQP
from mpc_depth.control.solvers.base import Solution, merge_options

DEFAULTS = {
    # 1e-9 still leaves the first move up to 2.6e-6 N off on the conventional (β = 0) problem
    "eps_abs": 1e-12,
    "eps_rel": 1e-12,
    "max_iter": 200000,
    "polishing": True,
    "polish_refine_iter": 10,
    "verbose": False,
    "warm_starting": True,
}


class _Discard:
    """A stand-in for sys.stdout during a solve: OSQP 1.x prints "Polishing not needed ..." through
    Python's stdout on every solve without an active set, whatever `verbose` says (osqp issue #785)."""

    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        pass


_DISCARD = _Discard()


class OSQPBackend:
    name = "osqp"
    exact = True

    def __init__(self, options: dict | None = None) -> None:
        self._settings = merge_options(self.name, DEFAULTS, dict(options or {}), allowed=None)
        self._solver: Any = None  # the library's solver object, made by setup()

    def setup(self, qp: EnergyQP) -> None:
        import osqp
        import scipy.sparse as sp

        from mpc_depth.errors import SolverOptionError

        settings_cls = getattr(getattr(osqp, "ext_builtin", None), "OSQPSettings", None)
        if settings_cls is not None:
            allowed = {k for k in vars(settings_cls) if not k.startswith("_")}
            unknown = sorted(set(self._settings) - allowed)
            if unknown:
                raise SolverOptionError(
                    f"controller.solver_options: unknown osqp option(s) {', '.join(map(repr, unknown))}; "
                    f"allowed: {', '.join(sorted(allowed))}"
                )
        m = qp.n_vars
        lower, upper = qp.bounds(0.0)
        self._solver = osqp.OSQP()
        try:
            self._solver.setup(
                sp.csc_matrix(np.triu(qp.H)), np.zeros(m), sp.csc_matrix(qp.A), lower, upper, **self._settings
            )
        except Exception as exc:  # osqp raises its own OSQPException (a data or settings error code)
            first = " ".join(str(exc).split("Invoked with")[0].split())  # pybind's argument dump left out
            raise SolverOptionError(
                f"controller.solver_options: osqp refused its options {self._settings} "
                f"({type(exc).__name__}: {first or 'no detail'}); see the osqp settings"
            ) from None
        self._solved = {osqp.SolverStatus.OSQP_SOLVED}
        self._sigint = osqp.SolverStatus.OSQP_SIGINT

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Solution:
        s = self._solver
        stdout = sys.stdout
        sys.stdout = _DISCARD
        try:
            t0 = time.perf_counter()
            s.update(q=q, l=lower, u=upper)
            res = s.solve(raise_error=False)
            dt = time.perf_counter() - t0
        finally:
            sys.stdout = stdout
        info = res.info
        if info.status_val == int(self._sigint):  # OSQP caught Ctrl-C itself: pass it on, not a failed solve
            raise KeyboardInterrupt
        ok = info.status_val in {int(v) for v in self._solved} and np.all(np.isfinite(res.x))
        return Solution(
            x=np.array(res.x) if ok else None,
            ok=bool(ok),
            status=str(info.status),
            iterations=int(info.iter),
            solve_time=dt,
        )
