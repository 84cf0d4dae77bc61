"""The native back-end on a table map's electrical cost (kernel.envelope_qp): w·Σ P_env(U_i), the
lower convex envelope of the measured points, by semismooth Newton on the envelope's closed-form prox.

Its pieces (the prox, the change of P_env) against numpy; single steps against DAQP's segments
(SegmentQP) and EnvelopeProblem.polish from rest, both exact: first moves to 1e-9 N, J no higher;
closed loops in shadow mode against DAQP's segments (1e-9 N), the batch path against the one-run
path (1e-9), and faults as results (an iteration cap, a non-finite value) on both paths.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import PAPER

from mpc_depth import kernel as core
from mpc_depth.config import load_scenario
from mpc_depth.control.controller import EnergyMPC
from mpc_depth.loop.batch import make_case, run_cases, unsupported_reason
from mpc_depth.loop.simulate import design_from_scenario, loop_inputs, plant_from_scenario, run_loop, simulate_variant
from mpc_depth.vehicle.energy import scenario_power_metrics

EXACT_ATOL = 1e-9  # N: native's first move against DAQP's segments and the polish (all three exact)
BATCH_RTOL = 1e-9
T200 = "power.thruster={preset: t200-16v}"
T200_BATCH = "power.thruster={preset: t200-16v, deadband: 0}"  # (the batch path steps no dead band)
NON_CONVEX = (
    "power.thruster={forward: [[4, 12], [8, 16], [12, 36], [16, 40], [20, 70]], reverse: [[5, 5], [10, 40], [20, 60]]}"
)
SHORT = [
    "duration=40.0",
    "reference.levels=[[0.0, 1.0], [20.0, 0.0]]",
    "metrics.error_window=[0.0, 40.0]",
    "metrics.steady_windows=[[5.0, 20.0], [25.0, 40.0]]",
]


def scenario(*overrides, solver="native", gamma=0.002, table=T200, extra=""):
    body = f"cost: electrical, solver: {solver}, alpha: 0.0535, beta: 0.0, gamma: {gamma}{extra}"
    return load_scenario(
        PAPER / "step.yaml",
        [*SHORT, table, "controller.u_min=-16", f"compare={{e: {{{body}}}}}", "baseline=e", *overrides],
    )


def controller(sc, solver=None):
    s = dict(sc.variants())["e"]
    if solver:
        s = s.model_copy(update={"solver": solver})
    return EnergyMPC.from_settings(design_from_scenario(sc), s, power=sc.power)


def random_envelope(rng, K):
    V = np.sort(rng.uniform(-20, 20, K + 1))
    A = np.sort(rng.normal(0, 10, K))
    return V, A


# ---------------------------------------------------------------------------------------------
# the pieces


def test_envelope_prox_is_the_one_dimensional_minimiser():
    """t = envelope_prox(v, c) satisfies 0 ∈ t − v + c·∂P_env(t) (at a kink the slope jump covers
    v − t), and a fine grid finds nothing lower."""
    rng = np.random.default_rng(1)
    for trial in range(300):
        K = 1 + trial % 6
        V, A = random_envelope(rng, K)
        B = np.concatenate([[0.0], np.cumsum(np.diff(A) * -V[1:-1])])  # continuous: b_j − b_{j−1} = −V_j Δa

        def P(t, A=A, B=B):
            return np.max(A * np.asarray(t)[..., None] + B, axis=-1)

        v, c = rng.uniform(-30, 30), 10.0 ** rng.uniform(-3, 0.5)
        t, where = core.envelope_prox(v, c, V, A, K)
        left, right = core.envelope_slopes(t, V, A, K)
        assert c * left - 1e-12 <= v - t <= c * right + 1e-12
        assert (where < 0) == (left != right)
        grid = np.linspace(t - 5, t + 5, 20001)
        f = 0.5 * (grid - v) ** 2 + c * P(grid)
        assert 0.5 * (t - v) ** 2 + c * P(t) <= f.min() + 1e-9


def test_envelope_change_is_the_difference():
    rng = np.random.default_rng(2)
    for _ in range(200):
        V, A = random_envelope(rng, 5)
        B = np.concatenate([[0.0], np.cumsum(np.diff(A) * -V[1:-1])])
        a, b = rng.uniform(-25, 25, 2)
        exact = np.max(A * a + B) - np.max(A * b + B)
        assert core.envelope_change(a, b, V, A, 5) == pytest.approx(exact, rel=1e-12, abs=1e-11)


# ---------------------------------------------------------------------------------------------
# single steps and closed loops


def states(n, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.normal(0, 0.01, 2), rng.normal(0.5, 0.5), float(rng.choice([0.0, 1.0])), float(rng.uniform(-12, 12))


@pytest.mark.parametrize("table", [T200, NON_CONVEX])
@pytest.mark.parametrize("gamma", [0.002, 0.05])
def test_single_steps_equal_the_segments_and_the_polish(table, gamma):
    """On states over the paper's range: native's first move equals DAQP's by segments and the
    polish's from rest (ΔU = 0) to 1e-9 N, with a J no higher than DAQP's."""
    sc = scenario(table=table, gamma=gamma)
    native, daqp = controller(sc), controller(sc, "daqp")
    qp, prob = daqp.qp, daqp.electrical
    assert type(native.backend).__name__ == "NativeBackend" and prob.slope.size >= 3
    for dx, y, r, up in states(25):
        q = qp.linear_term_held(dx, y, r, up)
        lo, hi = qp.bounds(up)
        a, b = daqp.backend.solve(q, lo, hi, up), native.backend.solve(q, lo, hi, up)
        assert a.ok and b.ok and b.status == "optimal"
        polished, info = prob.polish(np.zeros(qp.n_vars), q, up)
        assert info["polished"]
        assert abs(b.x[0] - a.x[0]) <= EXACT_ATOL and abs(b.x[0] - polished[0]) <= EXACT_ATOL
        j = prob.objective(a.x, q, up)
        assert prob.objective(b.x, q, up) <= j + 1e-12 * (1 + abs(j))


def shadow(sc):
    """The native loop with DAQP's segments shadowing it: max |first move − DAQP's| and the trajectory."""
    ctrl, oracle = controller(sc), controller(sc, "daqp")
    worst = [0.0]

    def on_step(k, dx, y, reference, u_prev, res):
        q = oracle.qp.linear_term_held(dx, y, reference, u_prev)
        sol = oracle.backend.solve(q, *oracle.qp.bounds(u_prev), u_prev)
        assert sol.ok and res.ok
        worst[0] = max(worst[0], abs(u_prev + float(sol.x[0]) - float(ctrl.backend.U[0])))

    settings = dict(sc.variants())["e"]
    inputs = loop_inputs(sc, settings.state, settings.prediction_horizon, None)
    traj = run_loop(ctrl, plant_from_scenario(sc), inputs, "e", on_step)
    return worst[0], traj


@pytest.mark.parametrize("table", [T200, NON_CONVEX])
def test_a_short_step_in_shadow_mode(table):
    worst, traj = shadow(scenario(table=table, gamma=0.01))
    assert worst <= EXACT_ATOL, worst
    sc = scenario(table=table, gamma=0.01, solver="daqp")
    ref = simulate_variant(sc, "e", dict(sc.variants())["e"])
    energy = [scenario_power_metrics(t.u, sc)["thruster_energy_j"] for t in (traj, ref)]
    assert energy[0] == pytest.approx(energy[1], rel=1e-9)


@pytest.mark.parametrize(
    "extra",
    [[], ["controller.state=measured", "controller.u_trim=1.5", "controller.reference_preview=true"]],
)
@pytest.mark.parametrize("table", [T200_BATCH, NON_CONVEX])
def test_batch_equals_one_run_on_a_table_map(extra, table):
    sc = scenario(*extra, gamma=0.01, table=table)
    settings = dict(sc.variants())["e"]
    assert unsupported_reason(sc, settings) is None
    one = simulate_variant(sc, "e", settings, 2)
    [batch] = run_cases([make_case(sc, settings, 2)])
    for field in ("u", "z", "y"):
        np.testing.assert_allclose(getattr(batch, field), getattr(one, field), rtol=BATCH_RTOL, atol=1e-12)
    np.testing.assert_array_equal(batch.iterations, one.iterations)
    np.testing.assert_array_equal(batch.active, one.active)
    assert batch.ok.all() and set(batch.status) == {"optimal"}


# ---------------------------------------------------------------------------------------------
# faults are results


def test_iteration_cap_and_non_finite_are_failed_steps_on_a_table_map():
    """A cap of 1 iteration: status iteration_limit on the steps that need more, the same on both
    paths (the policy's fallback applied alike); a NaN: status non_finite, never another solver."""
    sc = scenario(gamma=0.01, table=T200_BATCH, extra=", solver_options: {max_iter: 1}")
    settings = dict(sc.variants())["e"]
    one = simulate_variant(sc, "e", settings)
    [batch] = run_cases([make_case(sc, settings)])
    for traj in (one, batch):
        assert (~traj.ok).any() and traj.ok.any()
        assert {traj.status[k] for k in np.flatnonzero(~traj.ok)} == {"iteration_limit"}
    np.testing.assert_allclose(batch.u, one.u, rtol=BATCH_RTOL, atol=1e-12)
    np.testing.assert_array_equal(batch.ok, one.ok)
    ctrl = controller(scenario(gamma=0.01))
    sol = ctrl.backend.solve(np.full(8, math.nan), *ctrl.qp.bounds(0.0), 0.0)
    assert not sol.ok and sol.x is None and sol.status == "non_finite"
    H = ctrl.backend.G
    V, A = ctrl.backend.vertices.copy(), ctrl.backend.slopes.copy()
    A[1] = math.nan
    work, free = np.zeros(core.power_work_size(8)), np.zeros(8, dtype=np.int64)
    exit_, _ = core.envelope_qp(H, np.ones(8), -16.0, 16.0, 0.1, V, A, len(A), np.zeros(8), work, free, 100, 1e-10)
    assert exit_ == core.QP_NON_FINITE


def test_compare_solvers_compares_native_with_daqp_on_a_table_map(tmp_path):
    """compare-solvers takes native beside DAQP's segments on a table map: the same first moves to
    1e-9 N at every step of the short step, the J check passing."""
    import mpc_depth

    sc = scenario(solver="daqp", gamma=0.01)
    res = mpc_depth.compare_solvers(sc, solvers=["daqp", "native"], out=tmp_path)
    [row] = [r for r in res.rows if r["solver"] == "native"]
    assert row["agrees"] and row["j_check_failed_steps"] == 0
    assert max(row["max_diff_inactive"], row["max_diff_active"]) <= EXACT_ATOL


@pytest.mark.slow
@pytest.mark.parametrize("name", ["step.yaml", "sine.yaml", "triangle.yaml"])
@pytest.mark.parametrize("gamma", [0.002, 0.05])
def test_paper_scenarios_in_shadow_mode_on_a_table_map(name, gamma):
    body = f"cost: electrical, solver: native, alpha: 0.0535, beta: 0.0, gamma: {gamma}"
    sc = load_scenario(PAPER / name, [T200, "controller.u_min=-16", f"compare={{e: {{{body}}}}}", "baseline=e"])
    worst, _ = shadow(sc)
    assert worst <= EXACT_ATOL, worst
