"""Shared fixtures and the tolerance table (back-end -> first-move tolerance), stated, never defaulted."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper"

# |Δu(k) difference| in N against the exact optimum, per back-end (issue: agree to 1e-6 N)
FIRST_MOVE_ATOL = {"closed": 1e-9, "osqp": 1e-6, "clarabel": 1e-6, "daqp": 1e-6}
# KKT residuals (stationarity, primal feasibility) of the back-ends' solutions
KKT_ATOL = {"osqp": 1e-6, "clarabel": 1e-6, "daqp": 1e-6}
EXACT_BACKENDS = ["osqp", "clarabel", "daqp"]


@pytest.fixture(scope="session")
def paper_model():
    from mpc_depth.model import Vehicle, design_model

    return design_model(Vehicle(135.0727, 214.9528, -41.8985), 1.0 / 6.0)


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(12345)
