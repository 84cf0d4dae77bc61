"""The electrical cost (cost.py): its conic form, the J check, Clarabel against SCS, γ = 0 as the
quadratic cost, the schema rules and the reverse-efficiency power model.

The numerics are tight (first moves in N, J relative); closed-loop behaviour loose. The full paper
step (2400 steps, with and without noise) is behind the `slow` marker; the default tests use a
40 s step, which has the same transient, bound and noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import PAPER

from mpc_depth.config import load_scenario
from mpc_depth.control.controller import EnergyMPC
from mpc_depth.control.cost import ElectricalProblem, build_electrical
from mpc_depth.control.prediction import prediction_matrices
from mpc_depth.control.qp import build_qp
from mpc_depth.errors import BackendCapabilityError, ScenarioError
from mpc_depth.loop.simulate import design_from_scenario, loop_inputs, plant_from_scenario, run_loop, simulate_variant
from mpc_depth.vehicle.energy import scenario_power_coefficient, thrust_power_coefficient, thruster_power

# tolerances, stated: first move in N between two conic back-ends (issue: 1e-5 N), between the
# electrical cost at γ = 0 and the quadratic cost (issue: 1e-6 N), and the J check's slack
# (J(solution) ≤ J(quadratic-cost solution) + J_RTOL·(1 + |J|), rounding only)
CONIC_FIRST_MOVE_ATOL = 1e-5
GAMMA0_ATOL = 1e-6
J_RTOL = 1e-10

SHORT = [
    "duration=40.0",
    "reference.levels=[[0.0, 1.0], [20.0, 0.0]]",
    "metrics.error_window=[0.0, 40.0]",
    "metrics.steady_windows=[[5.0, 20.0], [25.0, 40.0]]",
]
ELECTRICAL = ["controller.cost=electrical", "controller.solver=clarabel", "controller.beta=0"]


def scenario(*overrides, short=True):
    return load_scenario(PAPER / "step.yaml", (SHORT if short else []) + list(overrides))


@pytest.fixture(scope="module")
def qp(paper_model):
    return build_qp(prediction_matrices(paper_model, 80, 8), 0.01, 0.0, 16.0)


K = thrust_power_coefficient(1025.0, math.pi * 0.05**2, 0.5)


def problem(qp, gamma=0.01, rho=1.0) -> ElectricalProblem:
    return build_electrical(qp, gamma=gamma, sample_time=1.0 / 6.0, power_coefficient=K, reverse_ratio=rho)


def states(n, seed=3):
    """(dx, y, r, u_prev) drawn over the range the paper's loops visit."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.normal(0, 0.01, 2), rng.normal(0.5, 0.5), float(rng.choice([0.0, 1.0])), float(rng.uniform(-12, 12))


# ---------------------------------------------------------------------------------------------
# the problem


@pytest.mark.parametrize(
    "rho, gamma, n_vars, n_nonneg, n_power",
    [
        (1.0, 0.01, 16, 16, 8),  # [ΔU, t]; the box; (t_i, 1, u_i)
        (0.7, 0.01, 24, 32, 8),  # [ΔU, t, v]; the box and v ≥ u, v ≥ −ρ^(−2/3) u; (t_i, 1, v_i)
        (0.7, 0.0, 8, 16, 0),  # γ = 0: the box QP itself
    ],
)
def test_conic_form_shapes(qp, rho, gamma, n_vars, n_nonneg, n_power):
    form = problem(qp, gamma, rho).conic_form()
    assert (form.n_vars, form.n_nonneg, form.n_power) == (n_vars, n_nonneg, n_power)
    assert form.A.shape == (n_nonneg + 3 * n_power, n_vars)
    np.testing.assert_array_equal(form.P[:8, :8], np.triu(qp.H))


def test_objective_is_the_issue_cost_up_to_a_constant(paper_model):
    """J = ‖Y − R‖² + α²‖ΔU‖² + β‖U‖² + γ·Tc·Σ P(u), computed from the prediction directly, differs
    from `objective` by the same constant for any two plans."""
    pred = prediction_matrices(paper_model, 80, 8)
    qp = build_qp(pred, 0.02, 3e-4, 16.0)
    prob = build_electrical(qp, gamma=0.02, sample_time=1.0 / 6.0, power_coefficient=K, reverse_ratio=0.7)
    dx, y, r, u_prev = np.array([0.003, -0.01]), 0.4, 1.0, 2.5
    q = qp.linear_term(dx, y, r, u_prev)
    e = r - pred.S_x @ dx - pred.I_c.ravel() * y

    def direct(dU):
        u = u_prev + pred.I_delta @ dU
        power = np.where(u >= 0, K * np.abs(u) ** 1.5, K * np.abs(u) ** 1.5 / 0.7)
        return np.sum((pred.S_u @ dU - e) ** 2) + 0.02**2 * dU @ dU + 3e-4 * u @ u + 0.02 * (1.0 / 6.0) * power.sum()

    rng = np.random.default_rng(0)
    a, b = rng.normal(0, 2, 8), rng.normal(0, 2, 8)
    assert direct(a) - direct(b) == pytest.approx(
        prob.objective(a, q, u_prev) - prob.objective(b, q, u_prev), rel=1e-10
    )


def test_reverse_ratio_in_the_power_model():
    u = np.array([-4.0, 0.0, 4.0])
    sym = thruster_power(u, 1025.0, 0.01, 0.5)
    asym = thruster_power(u, 1025.0, 0.01, 0.5, reverse_efficiency_ratio=0.7)
    assert sym[0] == sym[2] and asym[2] == sym[2] and asym[1] == 0.0
    assert asym[0] == pytest.approx(sym[0] / 0.7, rel=1e-15)


def test_joule_metrics_use_the_reverse_ratio():
    from mpc_depth.vehicle.energy import scenario_power_metrics

    u = np.array([-3.0, 2.0, -1.0])
    plain = scenario_power_metrics(u, scenario())["thruster_energy_j"]
    rev = scenario_power_metrics(u, scenario("power.reverse_efficiency_ratio=0.7"))["thruster_energy_j"]
    k = scenario_power_coefficient(scenario().power)
    assert plain == pytest.approx(k * (3**1.5 + 2**1.5 + 1) / 6.0, rel=1e-12)
    assert rev == pytest.approx(k * (3**1.5 / 0.7 + 2**1.5 + 1 / 0.7) / 6.0, rel=1e-12)


@pytest.mark.parametrize("rho", [1.0, 0.7])
def test_polish_never_raises_j(qp, rho):
    """From any point inside the box, the polish returns one whose J is no higher."""
    prob = problem(qp, 0.01, rho)
    rng = np.random.default_rng(1)
    for dx, y, r, u_prev in states(40):
        q = qp.linear_term(dx, y, r, u_prev)
        dU = np.diff(np.concatenate([[u_prev], np.clip(u_prev + np.cumsum(rng.normal(0, 3, 8)), -16, 16)]))
        out, info = prob.polish(dU, q, u_prev)
        assert prob.objective(out, q, u_prev) <= prob.objective(dU, q, u_prev) + 1e-13 * (
            1 + abs(prob.objective(dU, q, u_prev))
        )
        assert np.abs(u_prev + np.cumsum(out)).max() <= 16.0 + 1e-12


# ---------------------------------------------------------------------------------------------
# the back-ends on single steps


def conic_step(backend_name, prob, q, u_prev, options=None):
    from mpc_depth.control.solvers import make_conic_backend

    b = make_conic_backend(backend_name, options)
    b.setup(prob)
    lower, upper = prob.qp.bounds(u_prev)
    return b.solve(q, lower, upper, u_prev)


@pytest.mark.parametrize("rho", [1.0, 0.7])
def test_clarabel_beats_the_quadratic_solution_and_perturbations(qp, rho):
    """The J check on single steps, and local optimality: no feasible nudge of the answer lowers J."""
    from mpc_depth.control.solvers import make_backend, make_conic_backend

    prob = problem(qp, 0.02, rho)
    b = make_conic_backend("clarabel")
    b.setup(prob)
    d = make_backend("daqp")
    d.setup(qp)
    rng = np.random.default_rng(2)
    for dx, y, r, u_prev in states(25):
        q = qp.linear_term(dx, y, r, u_prev)
        lower, upper = qp.bounds(u_prev)
        sol, quad = b.solve(q, lower, upper, u_prev), d.solve(q, lower, upper)
        assert sol.ok and quad.ok
        j, jq = prob.objective(sol.x, q, u_prev), prob.objective(quad.x, q, u_prev)
        assert j <= jq + J_RTOL * (1 + abs(jq))
        for _ in range(5):
            nudge = sol.x + rng.normal(0, 1e-3, 8)
            if np.abs(u_prev + np.cumsum(nudge)).max() <= 16.0:
                assert j <= prob.objective(nudge, q, u_prev) + 1e-12 * (1 + abs(j))


@pytest.mark.parametrize("rho", [1.0, 0.7])
def test_clarabel_and_scs_agree_on_single_steps(qp, rho):
    pytest.importorskip("scs")
    prob = problem(qp, 0.01, rho)
    for dx, y, r, u_prev in states(8, seed=5):
        q = qp.linear_term(dx, y, r, u_prev)
        a, b = conic_step("clarabel", prob, q, u_prev), conic_step("scs", prob, q, u_prev)
        assert a.ok and b.ok, (a.status, b.status)
        assert abs(a.x[0] - b.x[0]) <= CONIC_FIRST_MOVE_ATOL


def test_no_cones_no_electrical_cost(paper_model):
    with pytest.raises(BackendCapabilityError, match="power cones"):
        from mpc_depth.control.solvers import make_conic_backend

        make_conic_backend("daqp")
    sc = scenario(*ELECTRICAL, "controller.gamma=0.01")
    with pytest.raises(ValueError, match="power coefficient"):
        EnergyMPC.from_settings(paper_model, sc.variant("energy"))  # no `power:` given


# ---------------------------------------------------------------------------------------------
# closed loops


def loop_with_checks(sc, name="energy", scs=False):
    """The electrical variant's closed loop on Clarabel, with, at every step, the J check against the
    DAQP solution of the quadratic cost and (optionally) SCS's first move from the same state."""
    s = sc.variant(name)
    model = design_from_scenario(sc)
    ctrl = EnergyMPC.from_settings(model, s, power=sc.power)
    quad = EnergyMPC.from_settings(
        model, s.model_copy(update={"solver": "daqp", "solver_options": {}, "cost": "quadratic", "gamma": 0.0})
    )
    other = (
        EnergyMPC.from_settings(model, s.model_copy(update={"solver": "scs", "solver_options": {}}), power=sc.power)
        if scs
        else None
    )
    prob = ctrl.electrical
    excess, diff = [], []

    def on_step(k, dx, y, r, u_prev, res):
        q = ctrl.qp.linear_term_held(dx, y, r, u_prev)
        lower, upper = ctrl.qp.bounds(u_prev)
        sol = ctrl.backend.solve(q, lower, upper, u_prev)
        qs = quad.backend.solve(q, lower, upper)
        jq = prob.objective(qs.x, q, u_prev)
        excess.append((prob.objective(sol.x, q, u_prev) - jq) / (1 + abs(jq)))
        if other is not None:
            o = other.backend.solve(q, lower, upper, u_prev)
            diff.append(abs(o.x[0] - sol.x[0]) if o.ok else math.inf)

    traj = run_loop(ctrl, plant_from_scenario(sc), loop_inputs(sc, s.state, s.prediction_horizon), name, on_step)
    return traj, np.array(excess), np.array(diff)


@pytest.mark.parametrize("noise", [[], ["noise.std=0"]], ids=["noise", "no-noise"])
def test_gamma_zero_is_the_quadratic_loop(noise):
    """Acceptance: cost electrical with γ = 0 equals the quadratic-cost loop to 1e-6 N."""
    quad = scenario("controller.beta=0", "controller.solver=daqp", *noise)
    tq = simulate_variant(quad, "energy", quad.variant("energy"))
    for solver in ("clarabel", "scs"):
        if solver == "scs":
            pytest.importorskip("scs")
        sc = scenario(*ELECTRICAL, "controller.gamma=0", f"controller.solver={solver}", *noise)
        te = simulate_variant(sc, "energy", sc.variant("energy"))
        assert te.solver_failures == 0
        assert np.abs(te.u - tq.u).max() <= GAMMA0_ATOL, solver


@pytest.mark.parametrize("rho", [1.0, 0.7])
def test_j_check_at_every_step_of_a_short_loop(rho):
    """Acceptance (short run): at every step the electrical solution's J is no higher than that of
    the quadratic-cost solution; and the electrical loop draws fewer joules."""
    sc = scenario(*ELECTRICAL, "controller.gamma=0.01", f"power.reverse_efficiency_ratio={rho}")
    traj, excess, _ = loop_with_checks(sc)
    assert traj.solver_failures == 0
    assert np.all(excess <= J_RTOL), excess.max()
    from mpc_depth.vehicle.energy import scenario_power_metrics

    quad = sc.model_copy(
        update={"controller": sc.controller.model_copy(update={"cost": "quadratic", "gamma": 0.0, "solver": "daqp"})}
    )
    tq = simulate_variant(quad, "energy", quad.variant("energy"))
    assert scenario_power_metrics(traj.u, sc)["energy_j"] < scenario_power_metrics(tq.u, sc)["energy_j"]


def test_electrical_variants_take_the_one_run_path():
    from mpc_depth.loop.batch import unsupported_reason

    sc = scenario(*ELECTRICAL, "controller.gamma=0.01")
    reason = unsupported_reason(sc, sc.variant("energy"))
    assert reason is not None and "controller.cost" in reason
    sc0 = scenario("controller.cost=electrical")  # γ = 0 on the closed form: still not the batch path's default
    assert "controller.cost" in unsupported_reason(sc0, sc0.variant("energy"))


@pytest.mark.slow
@pytest.mark.parametrize("noise", [[], ["noise.std=0"]], ids=["noise", "no-noise"])
def test_paper_step_clarabel_against_scs_and_the_j_check(noise):
    """Acceptance on the full paper step: Clarabel and SCS agree on every first move to 1e-5 N, and
    the J check holds at every one of the 2400 steps."""
    pytest.importorskip("scs")
    sc = scenario(*ELECTRICAL, "controller.gamma=0.01", *noise, short=False)
    traj, excess, diff = loop_with_checks(sc, scs=True)
    assert traj.solver_failures == 0 and len(diff) == 2400
    assert diff.max() <= CONIC_FIRST_MOVE_ATOL
    assert np.all(excess <= J_RTOL)


@pytest.mark.slow
@pytest.mark.parametrize("noise", [[], ["noise.std=0"]], ids=["noise", "no-noise"])
def test_paper_step_gamma_zero_is_the_quadratic_loop(noise):
    quad = scenario("controller.beta=0", "controller.solver=daqp", *noise, short=False)
    sc = scenario(*ELECTRICAL, "controller.gamma=0", *noise, short=False)
    tq = simulate_variant(quad, "energy", quad.variant("energy"))
    te = simulate_variant(sc, "energy", sc.variant("energy"))
    assert np.abs(te.u - tq.u).max() <= GAMMA0_ATOL


# ---------------------------------------------------------------------------------------------
# the schema


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["controller.gamma=0.01"], "controller.gamma: gamma weighs the thrusters' energy in the electrical cost"),
        (
            ["controller.cost=electrical", "controller.gamma=0.01", "controller.solver=daqp"],
            "controller.solver: the electrical cost with gamma > 0 is a power-cone program; back-end 'daqp' poses no cones",
        ),
        (["controller.cost=electrical", "controller.gamma=-1"], "controller.gamma: must be >= 0"),
        (["controller.cost=joules"], "controller.cost: must be one of: quadratic, electrical"),
        (["power.reverse_efficiency_ratio=0"], "power.reverse_efficiency_ratio: must be > 0"),
        (["compare.energy.cost=electrical", "compare.energy.gamma=0.1"], "compare.energy.solver: the electrical cost"),
    ],
)
def test_schema_rules(overrides, message):
    with pytest.raises(ScenarioError) as exc:
        scenario(*overrides)
    assert message in str(exc.value)


def test_electrical_on_a_cone_back_end_validates():
    sc = scenario(*ELECTRICAL, "controller.gamma=0.01", "power.reverse_efficiency_ratio=0.7")
    s = sc.variant("energy")
    assert (s.cost, s.gamma, s.solver, sc.power.reverse_efficiency_ratio) == ("electrical", 0.01, "clarabel", 0.7)
    assert sc.variant("conventional").cost == "electrical"  # variants inherit the controller's cost


@pytest.mark.slow  # compare-solvers twice on the electrical cost (41 s on 2 busy cores); .ci/run gates the same command
def test_compare_solvers_gates_the_conic_problem(tmp_path):
    """compare-solvers on an electrical variant: the cone back-ends only, the J check, exit 0; a
    loose SCS exits 1."""
    import csv

    from test_cli import cli

    pytest.importorskip("scs")
    args = ["compare-solvers", PAPER / "step.yaml", "--variant", "energy"]
    for o in SHORT + ["compare.energy.cost=electrical", "compare.energy.gamma=0.01", "compare.energy.solver=clarabel"]:
        args += ["--set", o]
    res = cli(*args, "--out", tmp_path / "ok")
    assert res.returncode == 0, res.stderr + res.stdout
    rows = {r["solver"]: r for r in csv.DictReader(open(tmp_path / "ok" / "solvers.csv"))}
    assert set(rows) == {"clarabel", "native", "scs"} and rows["clarabel"]["role"] == "reference"
    assert all(r["cost"] == "electrical" and r["j_check_failed_steps"] == "0" for r in rows.values())
    assert float(rows["scs"]["max_diff_inactive"]) <= CONIC_FIRST_MOVE_ATOL
    loose = cli(
        *args,
        "--solvers",
        "clarabel,scs,daqp",
        "-O",
        "scs.eps_abs=1e-3",
        "-O",
        "scs.eps_rel=1e-3",
        "--out",
        tmp_path / "loose",
    )
    assert loose.returncode == 1 and "disagreement" in loose.stderr
    assert "daqp skipped" in loose.stderr
