"""The native back-end: the kernel's compiled solver for the electrical cost (kernel.power_qp).

Its pieces (the 1-D closed form, the KKT residual) against independent numpy; single steps against
a KKT check of its own (the gradient of J and the bounds' multipliers, in numpy) and against
Clarabel's polished answer; closed loops in shadow mode against Clarabel (the same loop, both
solving the same problem each sample: first moves to 1e-7 N, the run's thruster energy to 1e-9
relative); the batch path against the one-run path (1e-9); faults as results (an iteration cap, a
non-finite value: a failed step the failure policy handles, never another solver); the refusals.
The paper's three scenarios in full are behind the `slow` marker; the default tests use a 40 s step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import PAPER

from mpc_depth import kernel as core
from mpc_depth.config import load_scenario
from mpc_depth.control.controller import EnergyMPC
from mpc_depth.control.cost import build_electrical
from mpc_depth.control.prediction import prediction_matrices
from mpc_depth.control.qp import build_qp
from mpc_depth.control.solvers import make_conic_backend
from mpc_depth.errors import BackendCapabilityError, ScenarioError, SolverFailedError, SolverOptionError
from mpc_depth.loop.batch import make_case, run_cases, unsupported_reason
from mpc_depth.loop.simulate import design_from_scenario, loop_inputs, plant_from_scenario, run_loop, simulate_variant
from mpc_depth.vehicle.energy import scenario_power_metrics, thrust_power_coefficient

FIRST_MOVE_ATOL = 1e-7  # N, native against Clarabel's polished first move (the issue)
ENERGY_RTOL = 1e-9  # a run's thruster energy, native against Clarabel
BATCH_RTOL = 1e-9  # the batch path against the one-run path
KKT_TOL = 1e-9  # the independent KKT check, in the scaled problem (the solver stops at 1e-10, then one step more)
GAMMAS = (0.0017, 0.01, 0.05)  # the example's γ, a tenth of the grid's top, and a large one
K = thrust_power_coefficient(1025.0, math.pi * 0.05**2, 0.5)
SHORT = [
    "duration=40.0",
    "reference.levels=[[0.0, 1.0], [20.0, 0.0]]",
    "metrics.error_window=[0.0, 40.0]",
    "metrics.steady_windows=[[5.0, 20.0], [25.0, 40.0]]",
]


def electrical(solver="native", gamma=0.0017, alpha=0.0535, beta=0.0, **extra):
    fields = {"cost": "electrical", "solver": solver, "alpha": alpha, "beta": beta, "gamma": gamma, **extra}
    body = ", ".join(f"{k}: {v}" for k, v in fields.items())
    return [f"compare={{e: {{{body}}}}}", "baseline=e"]


def scenario(*overrides, name="step.yaml", short=True):
    return load_scenario(PAPER / name, (SHORT if short and name == "step.yaml" else []) + list(overrides))


def kkt_residual(u, H, g, w, c_rev, e, lo, hi):
    """The KKT residual of min ½uᵀHu + gᵀu + w·Σφ(u_i), lo ≤ u ≤ hi, in the solver's scaling, by
    numpy alone: ∇J = Hu + g + w·φ'(u) must be the bounds' multiplier (≥ 0 at lo, ≤ 0 at hi, 0
    inside)."""
    a = np.abs(u)
    slope = e * np.sign(u) * a ** (e - 1.0)
    slope = np.where(u < 0, c_rev * slope, slope)
    grad = H @ u + g + w * slope
    assert np.all(u >= lo) and np.all(u <= hi)
    r = np.where(u <= lo, np.maximum(-grad, 0.0), np.where(u >= hi, np.maximum(grad, 0.0), np.abs(grad)))
    return float(r.max()) / (max(abs(lo), abs(hi)) * float(np.diag(H).max()))


# ---------------------------------------------------------------------------------------------
# the pieces


@pytest.mark.parametrize("e", [1.5, 1.2, 2.0, 3.0])
@pytest.mark.parametrize("c_rev", [1.0, 1 / 0.7])
def test_prox_is_the_one_dimensional_minimiser(e, c_rev):
    """power_prox(v, λ) minimises ½(t − v)² + λφ(t): its stationarity holds, and no nearby t does
    better. For e = 1.5 the closed form is that of the issue: for ½h t² + b t + wc|t|^1.5 with b < 0,
    √t = −2b/(1.5wc + √(2.25w²c² − 4hb))."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        v, lam = rng.normal(0, 5), 10.0 ** rng.uniform(-3, 2)
        t = core.power_prox(v, lam, c_rev, e)
        c = 1.0 if v > 0 else c_rev

        def f(s, v=v, lam=lam, c=c):
            return 0.5 * (s - v) ** 2 + lam * c * abs(s) ** e

        assert np.sign(t) == np.sign(v)
        assert t - v + lam * c * e * np.sign(t) * abs(t) ** (e - 1) == pytest.approx(0.0, abs=1e-12 * (1 + abs(v)))
        for dt in (1e-6, -1e-6):
            assert f(t) <= f(t + dt * (1 + abs(t)))
    h, b, w = 3.0, -2.0, 0.7
    s = -2 * b / (1.5 * w + math.sqrt(2.25 * w * w - 4 * h * b))
    assert core.power_prox(-b / h, w / h, 1.0, 1.5) == pytest.approx(s * s, rel=1e-15)


def test_power_change_is_the_difference():
    rng = np.random.default_rng(5)
    for e in (1.5, 1.3):
        for _ in range(100):
            a, b = rng.normal(0, 3, 2)
            exact = core.power_term(a, 1.4, e) - core.power_term(b, 1.4, e)
            assert core.power_change(a, b, 1.4, e) == pytest.approx(exact, rel=1e-12, abs=1e-14)
    # near values: the difference of two powers cancels; the change does not
    assert core.power_change(2.0 + 1e-12, 2.0, 1.0, 1.5) == pytest.approx(1.5 * math.sqrt(2.0) * 1e-12, rel=1e-6)


def random_problem(rng, m=8, asymmetric=True):
    A = rng.normal(0, 1, (m, m))
    H = A @ A.T + 0.05 * np.eye(m)
    lo, hi = (-10.0, 16.0) if asymmetric else (-16.0, 16.0)
    return H, rng.normal(0, 20, m), lo, hi


@pytest.mark.parametrize("e", [1.5, 1.25, 2.5])
@pytest.mark.parametrize("rho", [1.0, 0.7])
def test_power_qp_meets_an_independent_kkt_check(e, rho):
    rng = np.random.default_rng(6)
    iterations = []
    for trial in range(60):
        H, g, lo, hi = random_problem(rng, asymmetric=trial % 2 == 0)
        w = 10.0 ** rng.uniform(-2, 1)
        x = rng.uniform(lo, hi, 8) if trial % 3 else np.zeros(8)
        work, free = np.zeros(core.power_work_size(8)), np.zeros(8, dtype=np.int64)
        exit_, it = core.power_qp(H, g, lo, hi, w, 1 / rho, e, x, work, free, 200, core.POWER_TOL)
        assert exit_ == core.QP_SOLVED
        assert kkt_residual(x, H, g, w, 1 / rho, e, lo, hi) <= KKT_TOL
        iterations.append(it)
    assert np.median(iterations) <= 10


@pytest.mark.parametrize("nf", [1, 3, 7, 8, 9, 12])
def test_factor_and_solve_on_a_block_and_by_rows(nf):
    """power_factor and power_solve (as plain Python) solve (H + diag curv)_II y = b on a free list
    I, on the block of POWER_BLOCK rows padded with the identity (nf ≤ 8, room for it) and on nf
    rows (nf > 8, or no room): against numpy."""
    rng = np.random.default_rng(11)
    m = 12
    A = rng.normal(0, 1, (m, m))
    H = A @ A.T + 0.1 * np.eye(m)
    curv = rng.uniform(0, 1, m)
    free = np.sort(rng.choice(m, nf, replace=False))
    b = rng.normal(0, 1, nf)
    exact = np.linalg.solve(H[np.ix_(free, free)] + np.diag(curv[free]), b)
    for room in (core.POWER_BLOCK, nf):  # the block's room, or only nf's
        size = max(room, nf)
        L, inv, rhs = np.zeros(size * size), np.zeros(size), np.zeros(size)
        rhs[:nf] = b
        assert core.power_factor(H, curv, free, nf, L, inv)
        core.power_solve(L, inv, nf, rhs)
        np.testing.assert_allclose(rhs[:nf], exact, rtol=1e-10, atol=1e-12)
    assert not core.power_factor(-H, curv * 0, free, nf, np.zeros(144), np.zeros(12))  # not positive definite


@pytest.mark.parametrize("m", [3, 8, 12])
@pytest.mark.parametrize("e", [1.5, 1.8])
def test_power_qp_from_its_last_solution(m, e):
    """A sequence of nearby problems with one `work` (the start is the last solution, its first
    step on the factor in hand) ends where a fresh work does, in fewer iterations; horizons below,
    at and above the factor's block of 8 rows."""
    rng = np.random.default_rng(12)
    A = rng.normal(0, 1, (m, m))
    H = A @ A.T + 0.05 * np.eye(m)
    work, free = np.zeros(core.power_work_size(m)), np.zeros(m, dtype=np.int64)
    x = np.zeros(m)
    warm, cold = [], []
    g0 = rng.normal(0, 20, m)
    for k in range(40):
        g = g0 * math.cos(0.05 * k) + rng.normal(0, 0.2, m)
        exit_, it = core.power_qp(H, g, -10.0, 16.0, 0.5, 1.4, e, x, work, free, 200, core.POWER_TOL)
        assert exit_ == core.QP_SOLVED
        assert kkt_residual(x, H, g, 0.5, 1.4, e, -10.0, 16.0) <= KKT_TOL
        y = np.zeros(m)
        exit_, it0 = core.power_qp(H, g, -10.0, 16.0, 0.5, 1.4, e, y, np.zeros_like(work), free, 200, core.POWER_TOL)
        assert exit_ == core.QP_SOLVED
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)
        warm.append(it)
        cold.append(it0)
    assert np.mean(warm[1:]) < np.mean(cold[1:])
    # a work kept from another problem is a start only: the answer is this one's
    exit_, _ = core.power_qp(2.0 * H, -g, -10.0, 16.0, 0.5, 1.4, e, x, work, free, 200, core.POWER_TOL)
    assert exit_ == core.QP_SOLVED and kkt_residual(x, 2.0 * H, -g, 0.5, 1.4, e, -10.0, 16.0) <= KKT_TOL


@pytest.fixture(scope="module")
def paper_qp(paper_model):
    return build_qp(prediction_matrices(paper_model, 80, 8), 0.0535, 0.0, 16.0, 0.0, -12.0)


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("rho", [1.0, 0.7])
def test_single_steps_equal_clarabel(paper_qp, gamma, rho):
    """On random paper steps (an asymmetric box), native's first move equals Clarabel's polished one,
    and the solution passes the KKT check; in ΔU and in U the same plan."""
    prob = build_electrical(paper_qp, gamma=gamma, sample_time=1 / 6, power_coefficient=K, reverse_ratio=rho)
    clarabel, native = make_conic_backend("clarabel"), make_conic_backend("native")
    clarabel.setup(prob)
    native.setup(prob)
    D, Hu, Dt = prob._u_space()
    rng = np.random.default_rng(7)
    for _ in range(25):
        dx, y, r, up = rng.normal(0, 0.01, 2), rng.normal(0.5, 0.5), float(rng.choice([0.0, 1.0])), rng.uniform(-12, 16)
        q = paper_qp.linear_term(dx, y, r, up)
        lower, upper = paper_qp.bounds(up)
        a, b = clarabel.solve(q, lower, upper, up), native.solve(q, lower, upper, up)
        assert a.ok and b.ok and b.status == "optimal"
        assert abs(a.x[0] - b.x[0]) <= FIRST_MOVE_ATOL
        g = Dt @ q - Hu @ np.full(8, up)
        assert kkt_residual(native.U, Hu, g, prob.weight, 1 / rho, 1.5, -12.0, 16.0) <= KKT_TOL
        np.testing.assert_allclose(up + np.cumsum(b.x), native.U, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# closed loops: shadow mode against Clarabel, and the batch path


def shadow(sc):
    """The native loop with Clarabel shadowing it: (max |first move − Clarabel's|, native's
    trajectory). Clarabel solves, at each sample, the problem native solved."""
    settings = dict(sc.variants())["e"]
    model = design_from_scenario(sc)
    ctrl = EnergyMPC.from_settings(model, settings, power=sc.power)
    oracle = EnergyMPC.from_settings(model, settings.model_copy(update={"solver": "clarabel"}), power=sc.power)
    worst = [0.0]

    def on_step(k, dx, y, reference, u_prev, res):
        q = oracle.qp.linear_term_held(dx, y, reference, u_prev)
        lower, upper = oracle.qp.bounds(u_prev)
        sol = oracle.backend.solve(q, lower, upper, u_prev)
        assert sol.ok and res.ok
        worst[0] = max(worst[0], abs(u_prev + float(sol.x[0]) - float(ctrl.backend.U[0])))

    inputs = loop_inputs(sc, settings.state, settings.prediction_horizon, None)
    traj = run_loop(ctrl, plant_from_scenario(sc), inputs, "e", on_step)
    return worst[0], traj


def energy(sc, traj):
    return scenario_power_metrics(traj.u, sc)["thruster_energy_j"]


def check_against_clarabel(sc):
    worst, traj = shadow(sc)
    assert worst <= FIRST_MOVE_ATOL, worst
    ref = simulate_variant(sc, "e", dict(sc.variants())["e"].model_copy(update={"solver": "clarabel"}))
    assert energy(sc, traj) == pytest.approx(energy(sc, ref), rel=ENERGY_RTOL)


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("rho", [1.0, 0.7])
def test_short_step_in_shadow_mode(gamma, rho):
    check_against_clarabel(scenario(*electrical(gamma=gamma), f"power.reverse_efficiency_ratio={rho}"))


def test_power_law_map_in_shadow_mode():
    """A power law with its own exponent and reverse coefficient (1/ρ = c_reverse/c_forward)."""
    law = "power.thruster={model: power_law, c_forward: 2.0, c_reverse: 2.9, exponent: 1.6}"
    check_against_clarabel(scenario(*electrical(gamma=0.01), law))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["step.yaml", "sine.yaml", "triangle.yaml"])
@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("rho", [1.0, 0.7])
def test_paper_scenarios_in_shadow_mode(name, gamma, rho):
    check_against_clarabel(
        scenario(*electrical(gamma=gamma), f"power.reverse_efficiency_ratio={rho}", name=name, short=False)
    )


@pytest.mark.parametrize(
    "extra",
    [
        [],
        ["controller.u_min=-10.0", "power.reverse_efficiency_ratio=0.7"],  # an asymmetric box
        ["controller.state=measured", "controller.u_trim=1.5", "controller.reference_preview=true"],
    ],
)
def test_batch_equals_one_run(extra):
    sc = scenario(*electrical(gamma=0.01, beta=1e-4), *extra)
    settings = dict(sc.variants())["e"]
    assert unsupported_reason(sc, settings) is None
    one = simulate_variant(sc, "e", settings, 2)
    [batch] = run_cases([make_case(sc, settings, 2)])
    for field in ("u", "z", "y"):
        np.testing.assert_allclose(getattr(batch, field), getattr(one, field), rtol=BATCH_RTOL, atol=1e-12)
    np.testing.assert_array_equal(batch.iterations, one.iterations)
    np.testing.assert_array_equal(batch.active, one.active)
    assert energy(sc, batch) == pytest.approx(energy(sc, one), rel=BATCH_RTOL)
    assert batch.ok.all() and set(batch.status) == {"optimal"}


def test_a_gamma_sweep_takes_the_batch_path(tmp_path):
    """γ > 0 cells with solver native run on the batch path (`path` batch), and their rows equal
    the one-run path's (--no-fast) to 1e-9."""
    from dataclasses import replace

    from mpc_depth.studies.sweep import make_sweep, parse_axis, run_sweep

    rows = {}
    for fast in (True, False):
        sw = make_sweep(
            PAPER / "step.yaml",
            {"compare.e.gamma": parse_axis("0.001,0.01,0.03", "grid")},
            seeds=1,
            overrides=SHORT + electrical(beta=1e-4),
        )
        out = tmp_path / str(fast)
        out.mkdir()
        res = run_sweep(replace(sw, fast=fast), out)
        assert res.paths == {"batch" if fast else "single": 3}
        rows[fast] = res.rows
    for a, b in zip(rows[True], rows[False]):
        assert a["status"] == b["status"] == "ok"
        for key in ("energy", "thruster_energy_j", "mean_abs_error"):
            assert float(a[key]) == pytest.approx(float(b[key]), rel=BATCH_RTOL)


# ---------------------------------------------------------------------------------------------
# faults are results


# γ of the sine sweep (`sweep configs/paper/sine.yaml --grid controller.gamma=0.0001:0.03:10010 --set
# controller.cost=electrical --set controller.solver=native`, seed 0's stream) whose runs each had a
# step at the iteration cap: inputs whose optimum lies near 0 swung from side to side under Newton's
# step on J (kernel.power_stop_at_zero)
NEAR_ZERO_GAMMAS = (0.004966330302727546, 0.011738565291237886, 0.013784873613747627, 0.02086778898990908)


def test_inputs_near_zero_converge_on_both_paths():
    """The sine's energy variant (α 0.01, β 1e-4) at those γ: every step solved, in at most 20
    iterations (the cap is 130; the rest of such a run takes at most 9), the batch equal to the
    one-run path, and at the first γ every first move equal to Clarabel's to 1e-7 N (shadow mode)."""
    seed = 4334430513956379144

    def sine(gamma):
        return scenario(*electrical(gamma=gamma, alpha=0.01, beta=1e-4), f"seed={seed}", name="sine.yaml")

    cases = [make_case(sine(g), dict(sine(g).variants())["e"], seed) for g in NEAR_ZERO_GAMMAS]
    for g, batch in zip(NEAR_ZERO_GAMMAS, run_cases(cases)):
        assert batch.ok.all() and batch.iterations.max() <= 20, (g, int(batch.iterations.max()))
    worst, one = shadow(sine(NEAR_ZERO_GAMMAS[0]))
    assert worst <= FIRST_MOVE_ATOL, worst
    assert one.ok.all() and one.iterations.max() <= 20
    np.testing.assert_array_equal(one.u, run_cases(cases[:1])[0].u)


def test_iteration_cap_is_a_failed_step_on_both_paths():
    """A cap of 1 iteration: the steps that need more fail with status iteration_limit, the policy
    (fallback: the clipped closed form) applies, on the one-run and the batch path alike; under
    `raise` the run stops naming the step."""
    sc = scenario(*electrical(gamma=0.01, solver_options="{max_iter: 1}"))
    settings = dict(sc.variants())["e"]
    assert unsupported_reason(sc, settings) is None
    one = simulate_variant(sc, "e", settings)
    [batch] = run_cases([make_case(sc, settings)])
    for traj in (one, batch):
        failed = ~traj.ok
        assert failed.any() and traj.ok.any()
        assert {traj.status[k] for k in np.flatnonzero(failed)} == {"iteration_limit"}
    np.testing.assert_allclose(batch.u, one.u, rtol=BATCH_RTOL, atol=1e-12)
    np.testing.assert_array_equal(batch.ok, one.ok)
    # the fallback is the closed form: a failed step's input is the clipped closed form, not Clarabel's
    ctrl = EnergyMPC.from_settings(design_from_scenario(sc), settings, power=sc.power)
    seen = []

    def on_step(k, dx, y, reference, u_prev, res):
        if not res.ok:
            u, _ = core.clip_input(ctrl._closed_form_input(dx, y, reference, u_prev), ctrl.u_min, ctrl.u_max)
            seen.append(res.u == u)

    run_loop(ctrl, plant_from_scenario(sc), loop_inputs(sc, "true", 80, None), "e", on_step)
    assert seen and all(seen)
    raising = scenario(*electrical(gamma=0.01, solver_options="{max_iter: 1}", on_failure="raise"))
    s = dict(raising.variants())["e"]
    with pytest.raises(SolverFailedError, match="iteration_limit"):
        simulate_variant(raising, "e", s)
    with pytest.raises(SolverFailedError, match="iteration_limit"):
        run_cases([make_case(raising, s)])


def test_non_finite_is_a_failed_step():
    """A NaN in the problem: power_qp says non-finite; the back-end's solve fails (no x); in the
    batch every step fails with status non_finite and the policy (hold) keeps u(k−1)."""
    H, g, lo, hi = random_problem(np.random.default_rng(8))
    g[3] = math.nan
    x, work, free = np.zeros(8), np.zeros(core.power_work_size(8)), np.zeros(8, dtype=np.int64)
    assert core.power_qp(H, g, lo, hi, 0.5, 1.0, 1.5, x, work, free, 100, 1e-10)[0] == core.QP_NON_FINITE
    assert core.power_qp(H, g * 0 + 1, lo, hi, math.inf, 1.0, 1.5, x, work, free, 100, 1e-10)[0] == core.QP_NON_FINITE
    sc = scenario(*electrical(gamma=0.01, on_failure="hold"))
    settings = dict(sc.variants())["e"]
    ctrl = EnergyMPC.from_settings(design_from_scenario(sc), settings, power=sc.power)
    q = np.full(8, math.nan)
    sol = ctrl.backend.solve(q, *ctrl.qp.bounds(0.0), 0.0)
    assert not sol.ok and sol.x is None and sol.status == "non_finite"
    res = ctrl.step(0, [math.nan, 0.0], 0.0, 1.0, 2.0)
    assert not res.ok and res.status == "non_finite" and res.u == 2.0
    case = make_case(sc, settings)
    case.plan.D[0, 0] = math.nan  # (a copy would be cleaner; the numbers cache is cleared below)
    try:
        [traj] = run_cases([case], raise_failures=False)
    finally:
        from mpc_depth.loop import batch

        batch._NUMBERS.clear()
    assert not traj.ok.any() and set(traj.status) == {"non_finite"}
    np.testing.assert_array_equal(traj.u, 0.0)  # held at u(−1) = 0 throughout


# ---------------------------------------------------------------------------------------------
# where native does not apply


def test_native_refuses_what_it_cannot_solve():
    with pytest.raises(ScenarioError, match="native.*daqp"):
        scenario("controller.solver=native")  # the quadratic cost
    sc = scenario()
    with pytest.raises(BackendCapabilityError, match="native.*daqp"):
        EnergyMPC.from_settings(design_from_scenario(sc), sc.controller.model_copy(update={"solver": "native"}))
    capped = scenario(*electrical(solver_options="{max_iter: 0}"))
    with pytest.raises(SolverOptionError, match="max_iter"):
        EnergyMPC.from_settings(design_from_scenario(capped), dict(capped.variants())["e"], power=capped.power)
    with pytest.raises(SolverOptionError, match="max_iter"):
        make_case(capped, dict(capped.variants())["e"])
    with pytest.raises(SolverOptionError, match="unknown native"):
        EnergyMPC.from_settings(
            design_from_scenario(sc),
            dict(scenario(*electrical()).variants())["e"].model_copy(update={"solver_options": {"eps": 1.0}}),
            power=sc.power,
        )
    for bad, why in ((0, "never met"), (0.0, "never met"), (1.0, r"\(0, 1\)"), (-1e-9, r"\(0, 1\)")):
        tight = scenario(*electrical(solver_options=f"{{tol: {bad}}}"))
        with pytest.raises(SolverOptionError, match=why):  # a tolerance of 0 would cap every step
            make_case(tight, dict(tight.variants())["e"])


def test_compare_solvers_compares_native_with_clarabel(tmp_path):
    import mpc_depth

    sc = scenario(*electrical(solver="clarabel", gamma=0.01))
    res = mpc_depth.compare_solvers(sc, solvers=["clarabel", "native"], out=tmp_path)
    [row] = [r for r in res.rows if r["solver"] == "native"]
    assert row["agrees"] and row["max_diff_inactive"] <= FIRST_MOVE_ATOL and row["j_check_failed_steps"] == 0
