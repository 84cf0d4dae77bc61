"""Shared fixtures, the tolerance table (back-end -> first-move tolerance, stated, never defaulted) and
the subprocess timeout, scaled for a loaded machine."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# Hypothesis draws the same examples on every run (derived from each test), and keeps no database of
# past failures between runs: a property test passes or fails the same way every time.
settings.register_profile("mpc-depth", derandomize=True, database=None)
settings.load_profile("mpc-depth")

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper"

# |Δu(k) difference| in N against the exact optimum, per back-end (issue: agree to 1e-6 N)
FIRST_MOVE_ATOL = {"closed": 1e-9, "osqp": 1e-6, "clarabel": 1e-6, "daqp": 1e-6}
# KKT residuals (stationarity, primal feasibility) of the back-ends' solutions
KKT_ATOL = {"osqp": 1e-6, "clarabel": 1e-6, "daqp": 1e-6}
EXACT_BACKENDS = ["osqp", "clarabel", "daqp"]

# Subprocess timeouts are there to stop a hung command, not to time it: every one is multiplied by
# MPC_DEPTH_TEST_TIMEOUT_FACTOR (default 1; raise it on a slow or shared machine).
TIMEOUT_FACTOR = float(os.environ.get("MPC_DEPTH_TEST_TIMEOUT_FACTOR", "1") or 1)


def timeout(seconds: float) -> float:
    """A subprocess timeout of `seconds` on an idle machine, scaled by TIMEOUT_FACTOR."""
    return seconds * TIMEOUT_FACTOR


@pytest.fixture(scope="session")
def paper_model():
    from mpc_depth.vehicle.model import Vehicle, design_model

    return design_model(Vehicle(135.0727, 214.9528, -41.8985), 1.0 / 6.0)


@pytest.fixture
def rng():
    """A generator of the test's own: the same inputs whatever runs before it, or with -k."""
    return np.random.default_rng(12345)


@pytest.fixture
def figures(monkeypatch):
    """Every matplotlib Figure saved during the test, captured as it is saved (the plotted objects)."""
    from matplotlib.figure import Figure

    saved = []
    original = Figure.savefig

    def capture(self, *args, **kwargs):
        saved.append(self)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", capture)
    return saved
