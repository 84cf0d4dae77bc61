"""`closed`: the unconstrained closed form of eq. 22, −H⁻¹q with H factorised once.

It ignores the bounds; the controller clips u(k) to [u_min, u_max] afterwards, which is the paper's
controller and not the same as the QP with the box on the horizon when a bound is active.
"""

from __future__ import annotations

import time

import numpy as np

from mpc_depth.control.qp import EnergyQP
from mpc_depth.control.solvers.base import Solution, merge_options


class ClosedForm:
    name = "closed"
    exact = False

    def __init__(self, options: dict | None = None) -> None:
        merge_options(self.name, {}, dict(options or {}), allowed=set())
        self._qp: EnergyQP = None  # type: ignore[assignment]  # set by setup() before a solve

    def setup(self, qp: EnergyQP) -> None:
        self._qp = qp

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Solution:
        t0 = time.perf_counter()
        x = self._qp.unconstrained(q)
        dt = time.perf_counter() - t0
        return Solution(x=x, ok=True, status="solved", iterations=0, solve_time=dt)
