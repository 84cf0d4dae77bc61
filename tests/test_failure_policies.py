"""Every failure policy (`controller.on_failure`) on every path, with one expectation table.

A QP step that fails is handled by the variant's policy (the paper solves every step; the policy
is this tool's answer to a solver that does not):

    fallback   u(k) = clip(u(k−1) + Δu(k)), Δu(k) the unconstrained closed form of eq. 23
    hold       u(k) = clip(u(k−1))
    raise      the run stops with SolverFailedError, naming the first failed step

The paths: the one-run path (simulate.run_loop with the DAQP back-end, its iteration limit set
through controller.solver_options) and the compiled batch (kernel.block_loop, its box-QP step's
iteration limit, RunParams.max_iter, set through kernel.qp_max_iter, which batch.py reads for
each case), directly and inside a sweep. A limit of a few iterations fails exactly the steps whose
active set changes: scattered steps, most with u(k−1) far from 0, so that each policy's input
differs from every other's (and from 0) on the failed steps. Each path fails its own steps (DAQP's
and the batch's active-set methods count iterations differently), so the table is checked step by
step on each trajectory: the input it recorded at each failed step against the policy's formula
on the state, measurement and u(k−1) it recorded.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER

from mpc_depth import kernel as loopcore
from mpc_depth.config import load_scenario
from mpc_depth.errors import SolverFailedError
from mpc_depth.loop import batch
from mpc_depth.loop.batch import make_case, run_cases

U_MAX = 4.0  # N: binds on the 1 m step, so the plan meets the box and its active set changes
# 60 s with the step at 10 s: the first steps are at rest (solved), the first failure comes later
BASE = [
    "compare={energy: {}}",
    "baseline=energy",
    "controller.solver=daqp",
    f"controller.u_max={U_MAX}",
    "duration=60.0",
    "reference.levels=[[0.0, 0.0], [10.0, 1.0]]",
    "metrics.error_window=[0.0, 60.0]",
    "metrics.steady_windows=[[30.0, 60.0]]",
]
DAQP_LIMIT = 3  # the one-run path: DAQP's iter_limit (1 fails every step, 10 almost none here)
KERNEL_LIMIT = 1  # the batch: box_qp's iterations (1 solves a step whose warm working set is right)
PATHS = ["single", "batch"]
# |u(k) − the policy's formula| on a failed step: the same arithmetic in another order (fallback),
# or the very number (hold)
ATOL = {"fallback": 1e-9, "hold": 0.0}
# the expectation table: the input a failed step applies, from u(k−1) and the closed form's move
EXPECTED = {
    "fallback": lambda u_prev, move: np.clip(u_prev + move, -U_MAX, U_MAX),
    "hold": lambda u_prev, move: np.clip(u_prev, -U_MAX, U_MAX),
}
RAISED = re.compile(r"failed at step (\d+) with status 'iteration_limit' \(on_failure: raise\)")


@pytest.fixture
def forced(monkeypatch):
    """The batch's box-QP iteration limit forced to KERNEL_LIMIT for the test (kernel compiled first,
    so that its registration takes the real functions)."""
    batch.compiled_kernel()
    monkeypatch.setattr(loopcore, "qp_max_iter", lambda m: KERNEL_LIMIT)


def scenario(policy: str, path: str):
    extra = [f"controller.solver_options={{iter_limit: {DAQP_LIMIT}}}"] if path == "single" else []
    return load_scenario(PAPER / "step.yaml", [*BASE, *extra, f"controller.on_failure={policy}"])


def run_path(path: str, policy: str):
    """The energy variant's trajectory on `path` (its failures forced)."""
    sc = scenario(policy, path)
    if path == "single":
        from mpc_depth.studies.experiment import run_scenario

        return run_scenario(sc).trajectories["energy"]
    [traj] = run_cases([make_case(sc, sc.variant("energy"), 0)])
    return traj


def closed_form_moves(traj, sc) -> np.ndarray:
    """Δu(k) of eq. 23 at every sample, from the recorded state (`state: true`: Δx(k) = x(k) −
    x(k−1), Δx(0) = 0), measurement, reference and u(k−1), with the controller's own gains."""
    from mpc_depth.control.controller import EnergyMPC
    from mpc_depth.loop.simulate import design_from_scenario

    settings = sc.variant("energy")
    gain = EnergyMPC.from_settings(design_from_scenario(sc), settings).qp.first_move_gain()
    x = np.column_stack([traj.z, traj.v])
    dx = np.diff(x, axis=0, prepend=x[:1])
    u_prev = np.concatenate([[0.0], traj.u[:-1]])
    ey = traj.y - traj.r
    return dx @ gain.state_gain + gain.error_gain * ey + gain.input_gain * (u_prev - settings.u_trim)


@pytest.mark.parametrize("policy", sorted(EXPECTED))
@pytest.mark.parametrize("path", PATHS)
def test_a_failed_step_applies_its_policy(path, policy, forced):
    traj = run_path(path, policy)
    failed = np.flatnonzero(~traj.ok)
    # solved and failed steps both, and a first failure after the steps at rest
    assert 0 < failed.size < len(traj.ok) // 4 and failed[0] > 0, failed
    assert all(traj.status[k] == "iteration_limit" for k in failed)
    assert all(traj.status[k] == "optimal" for k in np.flatnonzero(traj.ok))
    u_prev = np.concatenate([[0.0], traj.u[:-1]])[failed]
    move = closed_form_moves(traj, scenario(policy, path))[failed]
    np.testing.assert_allclose(traj.u[failed], EXPECTED[policy](u_prev, move), rtol=0, atol=ATOL[policy])
    # a failed step is marked active exactly when the policy's input was clipped
    unclipped = {"fallback": u_prev + move, "hold": u_prev}[policy]
    np.testing.assert_array_equal(traj.active[failed], np.abs(unclipped) > U_MAX)
    # the steps tell the policies apart: u(k−1) far from 0, moves far from 0, inside the box too
    assert np.sum(np.abs(u_prev) > 0.5) >= 3 and np.sum(np.abs(move) > 0.1) >= 3
    assert np.any((np.abs(u_prev) > 0.5) & (np.abs(u_prev) < U_MAX - 0.1))
    assert np.all(np.isfinite(traj.u)) and np.all(np.abs(traj.u) <= U_MAX)


@pytest.mark.parametrize("path", PATHS)
def test_raise_stops_at_the_first_failed_step(path, forced):
    """The loops under raise, hold and fallback are the same loop up to the first failure: raise
    names that step, the one where hold's and fallback's runs first record a failure."""
    firsts = {int(np.flatnonzero(~run_path(path, p).ok)[0]) for p in EXPECTED}
    with pytest.raises(SolverFailedError) as info:
        run_path(path, "raise")
    found = RAISED.search(str(info.value))
    assert found, str(info.value)
    assert {int(found.group(1))} == firsts and firsts != {0}
    assert str(info.value).startswith("daqp" if path == "single" else "the batch path's box QP")


@pytest.mark.parametrize("path", PATHS)
def test_a_sweep_over_the_policy_keeps_each_cells_own(path, forced, tmp_path: Path):
    """A sweep over on_failure, its failures forced on either path: each cell runs its own policy
    (the batch path does not take two cells that differ only in it for one closed loop, in one chunk
    or apart), the failed steps counted; raise's cell is an error row naming the step, the others'
    rows are kept."""
    from mpc_depth.studies.sweep import make_sweep, run_sweep
    from mpc_depth.studies.sweep.tasks import run_chunk

    extra = [f"controller.solver_options={{iter_limit: {DAQP_LIMIT}}}"] if path == "single" else []
    sw = make_sweep(
        PAPER / "step.yaml",
        {"controller.on_failure": ["fallback", "hold", "raise"]},
        seeds=1,
        overrides=[*BASE, *extra],
        variant="energy",
    )
    result = run_sweep(sw, tmp_path, workers=1)
    assert result.paths == {path: 3}
    fallback, hold, raised = result.rows
    assert (fallback["status"], hold["status"], raised["status"]) == ("solver_failures",) * 2 + ("error",)
    assert int(fallback["solver_failures"]) > 0 and int(hold["solver_failures"]) > 0
    assert float(fallback["energy"]) != float(hold["energy"])
    assert raised["error"].startswith("SolverFailedError: ") and RAISED.search(raised["error"]), raised["error"]
    # one chunk holding the three cells (the batch plans their runs together, and shares the runs of
    # cells that are one closed loop) gives the same rows as a chunk each
    together, _ = run_chunk(sw, [(cell, 0) for cell in range(3)])
    for alone, joint in zip(result.rows, together):
        for column in ("status", "solver_failures", "energy", "mean_abs_error", "error"):
            assert str(joint.get(column, "")) == str(alone[column]), (column, joint.get(column), alone[column])


@pytest.mark.parametrize("policy", ["fallback", "hold", "raise"])
def test_the_kernels_policy_on_one_step(policy):
    """kernel.applied_input, which both paths call, on one step by the table (raise's caller raises;
    the function itself falls back): a solved step applies its plan, clipped, whatever the policy; a
    failed one the table's input; a closed form that is not finite (a NaN measurement) u(k−1), so that
    no NaN reaches the plant."""
    code = loopcore.POLICY_CODES[policy]
    row = EXPECTED["hold" if policy == "hold" else "fallback"]
    for u_prev, move in [(2.5, 1.25), (-3.0, -2.0), (3.5, 1.0), (-0.75, 0.5)]:
        u, clipped = loopcore.applied_input(False, code, math.nan, u_prev, u_prev + move, -U_MAX, U_MAX)
        assert u == row(u_prev, move)
        assert clipped == (policy != "hold" and abs(u_prev + move) > U_MAX)
        for bad in (math.nan, math.inf, -math.inf):
            assert loopcore.applied_input(False, code, math.nan, u_prev, bad, -U_MAX, U_MAX) == (u_prev, False)
        assert loopcore.applied_input(True, code, u_prev + move, u_prev, math.nan, -U_MAX, U_MAX) == (
            np.clip(u_prev + move, -U_MAX, U_MAX),
            abs(u_prev + move) > U_MAX,
        )
