"""Faults reported as what they are: a diverging loop is a result with its time (exit 1), never
a success, on every path and with every back-end, and no solver ever sees its NaN state."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import PAPER
from mpc_depth.batch import compiled_kernel, make_case, run_cases
from mpc_depth.loopcore import RUNAWAY_SPEED, state_ok
from mpc_depth.scenario import load_scenario
from mpc_depth.simulate import simulate_variant
from mpc_depth.sweep import make_sweep, run_sweep

ENTRY = shutil.which("mpc-depth", path=str(Path(sys.executable).parent)) or shutil.which("mpc-depth")
BATCH_METHODS = ["numpy"] + (["numba"] if compiled_kernel() is not None else [])
# above 5.13 m/s the paper's damping d1 + d2|v| (214.9528 − 41.8985|v|) is negative: the vehicle runs away
RUNAWAY = ["initial.velocity=6"]


def test_state_ok_bounds():
    assert state_ok(0.0, 0.0, 1.0)
    assert not state_ok(float("nan"), 0.0, 1.0)
    assert not state_ok(0.0, float("inf"), 1.0)
    assert not state_ok(0.0, RUNAWAY_SPEED * 1.01, 0.0)
    assert not state_ok(2000.0, 0.0, 0.0)
    np.testing.assert_array_equal(state_ok(np.array([0.0, np.nan]), np.zeros(2), np.zeros(2)), [True, False])


@pytest.mark.parametrize("solver", ["closed", "daqp", "osqp", "clarabel"])
def test_divergence_stops_the_one_run_loop(solver):
    sc = load_scenario(PAPER / "step.yaml", RUNAWAY + [f"controller.solver={solver}"])
    calls = []
    traj = simulate_variant(sc, "energy", sc.variant("energy"), on_step=lambda k, *a: calls.append(k))
    assert traj.diverged_at is not None and 0.0 < traj.diverged_at < 10.0
    k = int(round(traj.diverged_at / sc.sample_time))
    assert calls == list(range(k))  # the controller (and its solver) never saw the runaway state
    assert np.isnan(traj.z[k:]).all() and np.isfinite(traj.z[:k]).all()
    assert traj.status[k:] == ["diverged"] * (len(traj.z) - k)
    assert not state_ok(*_state_after(sc, traj, k))


def _state_after(sc, traj, k):
    """The state at sample k, integrated afresh from sample k − 1 with the recorded input."""
    from mpc_depth.simulate import plant_from_scenario

    z, v = plant_from_scenario(sc).step(float(traj.z[k - 1]), float(traj.v[k - 1]), float(traj.u[k - 1]))
    return z, v, traj.r[k]


@pytest.mark.parametrize("solver", ["closed", "daqp"])
@pytest.mark.parametrize("method", BATCH_METHODS)
def test_divergence_on_the_batch_paths_matches_the_one_run_path(method, solver):
    sc = load_scenario(PAPER / "step.yaml", RUNAWAY + [f"controller.solver={solver}"])
    s = sc.variant("energy")
    single = simulate_variant(sc, "energy", s)
    [batch] = run_cases([make_case(sc, s, sc.seed)], method=method)
    assert batch.diverged_at == single.diverged_at
    k = int(round(batch.diverged_at / sc.sample_time))
    np.testing.assert_allclose(batch.u[:k], single.u[:k], rtol=0, atol=1e-9)
    assert np.isnan(batch.u[k:]).all() and batch.status[k] == "diverged"


def test_a_diverging_row_beside_a_healthy_one(tmp_path):
    sw = make_sweep(PAPER / "step.yaml", {"initial.velocity": [0.0, 6.0]}, seeds=1,
                    overrides=["controller.solver=daqp"])
    result = run_sweep(sw, tmp_path, workers=1)
    assert [r["status"] for r in result.rows] == ["ok", "diverged"]
    assert [r["path"] for r in result.rows] == ["batch", "batch"]


@pytest.mark.parametrize("solver", ["closed", "osqp"])
def test_run_exits_1_naming_the_diverged_variant(tmp_path, solver):
    res = subprocess.run([ENTRY, "run", str(PAPER / "step.yaml"), "--set", RUNAWAY[0], "--set",
                          f"controller.solver={solver}", "--out", str(tmp_path / "r")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 1, res.stderr
    assert "variant 'energy' diverged at t = " in res.stderr and "Traceback" not in res.stderr
    assert (tmp_path / "r" / "metrics.csv").exists()  # the results are written, and said to be what they are
