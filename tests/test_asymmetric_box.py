"""The asymmetric input box u_min ≠ −u_max (a thruster's reverse limit is not its forward one):
config, every back-end, the closed form's clipping, the compiled batch, the electrical cost's
conic form and the saturation metric.

The paper's box is symmetric, ±16 N (its Table 2: u_min = −16, u_max = 16); these tests move one
side and check that the other is untouched, that the moved one binds where it should, and that the
batch path and every back-end pose the same box."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import FIRST_MOVE_ATOL, PAPER

from mpc_depth import kernel as loopcore
from mpc_depth.analysis.metrics import saturated_fraction
from mpc_depth.config import load_scenario
from mpc_depth.control.controller import EnergyMPC
from mpc_depth.control.cost import build_electrical
from mpc_depth.control.prediction import prediction_matrices
from mpc_depth.control.qp import build_qp, plan_form
from mpc_depth.control.solvers import make_backend
from mpc_depth.errors import ScenarioError
from mpc_depth.loop.batch import make_case, run_cases, unsupported_reason
from mpc_depth.loop.simulate import design_from_scenario, loop_inputs, plant_from_scenario, run_loop, simulate_variant

# |difference| between the batch and the one-run path on every sample (as tests/test_batch.py):
# the same arithmetic in another order (closed form), or the exact QP by DAQP and by kernel.box_qp
PATH_ATOL = {"closed": 1e-9, "daqp": 1e-9}
# a back-end's first move on one step's QP against kernel.box_qp's exact one (N): the tolerance
# table of conftest, and qpsolvers' DAQP at DAQP's (qpsolvers passes its other solvers their default
# tolerances, 1e-3 for OSQP, which miss the exact first move on any box, symmetric or not)
STEP_ATOL = {**FIRST_MOVE_ATOL, "qpsolvers:daqp": 1e-6, "qpsolvers:osqp": 1e-6, "qpsolvers:clarabel": 1e-6}
# qpsolvers' OSQP at 1e-9, polished (it has no warm start between steps: 1e-10 is not reached in
# 200,000 iterations on some steps, and 1e-8 leaves 4.5e-6 N) and Clarabel at tight gap tolerances
# (their defaults stop at 1e-3 or 1e-8 of the gap, which misses the exact first move on any box,
# symmetric or not): what a user gives as `controller.solver_options`
QPSOLVERS_OPTIONS = {
    "qpsolvers:osqp": {
        "eps_abs": 1e-9,
        "eps_rel": 1e-9,
        "polishing": True,
        "polish_refine_iter": 10,
        "max_iter": 400000,
    },
    "qpsolvers:clarabel": {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12},
}

# boxes that bind on one side: the reverse limit only (−2 N: the step back up to the surface needs
# reverse thrust), the forward limit only (5 N), both moved, and a reverse limit of zero
BOXES = [
    ("reverse-only", ["controller.u_min=-2"]),
    ("forward-only", ["controller.u_max=5", "controller.u_min=-16"]),
    ("both", ["controller.u_max=9", "controller.u_min=-3", "controller.state=measured"]),
    ("no-reverse", ["controller.u_min=0", "controller.beta=0.002", "controller.state=model"]),
]


SHORT = [  # the paper's step, both transients in 60 s
    "duration=60",
    "reference.levels=[[0, 1], [30, 0]]",
    "metrics.error_window=[0, 60]",
    "metrics.steady_windows=[[10, 30], [40, 60]]",
]


def scenario(overrides, name="step.yaml"):
    return load_scenario(PAPER / name, overrides)


@pytest.mark.parametrize("solver", ["closed", "daqp"])
def test_batch_equals_one_run_with_an_asymmetric_box(solver):
    """Acceptance: the compiled batch equals the one-run path to 1e-9 on every sample, with
    u_min ≠ −u_max, in one batch holding every box; and each box binds on the side it moved."""
    scenarios, settings, expected = [], [], []
    for label, overrides in BOXES + [("sine", ["controller.u_min=-1.5"])]:
        sc = scenario(overrides + [f"controller.solver={solver}"], "sine.yaml" if label == "sine" else "step.yaml")
        for name, s in sc.variants():
            assert unsupported_reason(sc, s) is None
            scenarios.append(sc)
            settings.append(s)
            expected.append(simulate_variant(sc, name, s, seed=3))
    got = run_cases([make_case(sc, s, seed=3) for sc, s in zip(scenarios, settings)])
    for g, e, s in zip(got, expected, settings):
        for field in ("z", "v", "y", "u"):
            np.testing.assert_allclose(getattr(g, field), getattr(e, field), rtol=0, atol=PATH_ATOL[solver])
        np.testing.assert_array_equal(g.active, e.active)
        assert s.lower - 1e-12 <= g.u.min() and g.u.max() <= s.u_max + 1e-12
        assert np.isclose(g.u.min(), s.lower, rtol=0, atol=1e-9)  # the lower limit binds somewhere


def test_the_bound_on_the_reverse_side_only():
    """u_min = −2 N with u_max = 16 N (closed form, clipped): the run is the symmetric run's, bit for
    bit, until the symmetric one first asks for less than −2 N; from there its input never goes
    below −2 N and sits there, while the forward side still reaches +16 N as before."""
    sym = scenario(["noise.std=0"])
    asym = scenario(["noise.std=0", "controller.u_min=-2"])
    for name, s in sym.variants():
        a_settings = asym.variant(name)
        assert (a_settings.lower, a_settings.u_max) == (-2.0, 16.0) and s.lower == -16.0
        e = simulate_variant(sym, name, s, seed=0)
        g = simulate_variant(asym, name, a_settings, seed=0)
        first = int(np.flatnonzero(e.u < -2.0)[0])
        assert first > 0
        np.testing.assert_array_equal(g.u[:first], e.u[:first])
        assert g.u[first] == -2.0 and g.u.min() == -2.0
        assert e.u.max() == 16.0 and g.u.max() == 16.0
        assert g.active[first] and g.u[first + 1] == -2.0  # clipped at −2 N, where it held on


@pytest.mark.parametrize("solver", ["closed", "daqp"])
def test_an_explicit_symmetric_box_is_the_default_bit_for_bit(solver):
    """u_min = −u_max written out is the box without u_min, on both paths, to the bit."""
    default = scenario([f"controller.solver={solver}", "controller.u_max=6"])
    explicit = scenario([f"controller.solver={solver}", "controller.u_max=6", "controller.u_min=-6"])
    for name, s in default.variants():
        t = explicit.variant(name)
        a, b = simulate_variant(default, name, s, seed=2), simulate_variant(explicit, name, t, seed=2)
        np.testing.assert_array_equal(a.u, b.u)
        [c] = run_cases([make_case(explicit, t, seed=2)], [name])
        [d] = run_cases([make_case(default, s, seed=2)], [name])
        np.testing.assert_array_equal(c.u, d.u)


def _replay(sc, variant):
    """Every step's QP of the variant's DAQP run: (controller, [(dx, y, r, u_prev)])."""
    s = sc.variant(variant).model_copy(update={"solver": "daqp"})
    ctrl = EnergyMPC.from_settings(design_from_scenario(sc), s)
    steps = []
    run_loop(
        ctrl,
        plant_from_scenario(sc),
        loop_inputs(sc, s.state, s.prediction_horizon, 1),
        on_step=lambda k, dx, y, ref, up, res: steps.append((tuple(dx), y, ref, up)),
    )
    return ctrl, steps


@pytest.mark.parametrize("box", [b for b in BOXES if b[0] != "both"], ids=lambda b: b[0])
@pytest.mark.parametrize(
    "backend", ["osqp", "clarabel", "daqp", "qpsolvers:daqp", "qpsolvers:osqp", "qpsolvers:clarabel"]
)
def test_every_backend_solves_the_asymmetric_box(backend, box):
    """Each step's QP of a closed loop with an asymmetric box, solved by the back-end and by the batch
    path's kernel.box_qp: first moves within the back-end's tolerance, on steps where the moved
    bound binds too."""
    if backend.startswith("qpsolvers:"):
        pytest.importorskip("qpsolvers")
    sc = scenario(box[1] + SHORT)
    ctrl, steps = _replay(sc, "energy")
    qp = ctrl.qp
    b = make_backend(backend, QPSOLVERS_OPTIONS.get(backend))
    b.setup(qp)
    plan = plan_form(qp)
    m = plan.G.shape[0]
    W, x = np.zeros(m, dtype=np.int64), np.zeros(m)
    work, free = np.zeros(loopcore.qp_work_size(m)), np.zeros(m, dtype=np.int64)
    worst, at_lower = 0.0, 0
    for dx, y, r, up in steps:
        q = qp.linear_term_held(dx, y, r, up)
        sol = b.solve(q, *qp.bounds(up))
        assert sol.ok, sol.status
        dstar = plan.D @ np.array([*dx, y - r, up - qp.u_trim])
        exit_, _ = loopcore.box_qp_step(plan.G, dstar, qp.lower - up, qp.u_max - up, W, x, work, free, 200)
        assert exit_ in (loopcore.QP_INTERIOR, loopcore.QP_SOLVED)
        worst = max(worst, abs(sol.x[0] - x[0]))
        at_lower += bool(np.isclose(up + x, qp.lower, rtol=0, atol=1e-9).any())
    assert worst <= STEP_ATOL[backend], worst
    if box[0] != "forward-only":
        assert at_lower > 0  # the moved lower bound is active on some steps


def test_the_electrical_cost_keeps_an_asymmetric_box(paper_model):
    """The conic form's box rows are u_min and u_max: Clarabel's plans stay in [−3, 10] N on states
    that push past both sides, touch each side, and agree with SCS to the conic tolerance (1e-5 N)."""
    qp = build_qp(prediction_matrices(paper_model, 80, 8), 0.01, 0.0, 10.0, u_min=-3.0)
    prob = build_electrical(qp, gamma=0.01, sample_time=1.0 / 6.0, power_coefficient=0.08, reverse_ratio=0.7)
    form = prob.conic_form()
    np.testing.assert_array_equal(form.b0[:16], [10.0] * 8 + [3.0] * 8)
    from mpc_depth.control.solvers import make_conic_backend

    backends = {}
    for name in ("clarabel", "scs"):
        if name == "scs":
            pytest.importorskip("scs")
        backends[name] = make_conic_backend(name)
        backends[name].setup(prob)
    touched = set()
    for dx, y, r, up in [((0.0, 0.0), 0.0, 1.0, 0.0), ((0.0, 0.0), 1.0, 0.0, 8.0), ((0.01, 0.0), 0.6, 0.0, -1.0)]:
        q = qp.linear_term_held(dx, y, r, up)
        lower, upper = qp.bounds(up)
        sols = {n: b.solve(q, lower, upper, up) for n, b in backends.items()}
        u = up + np.cumsum(sols["clarabel"].x)
        assert sols["clarabel"].ok and -3.0 - 1e-9 <= u.min() and u.max() <= 10.0 + 1e-9
        if u.min() < -3.0 + 1e-6:
            touched.add("low")
        if u.max() > 10.0 - 1e-6:
            touched.add("high")
        if "scs" in sols:
            assert sols["scs"].ok and abs(sols["scs"].x[0] - sols["clarabel"].x[0]) <= 1e-5
    assert touched == {"low", "high"}


def test_polish_holds_inputs_at_the_asymmetric_bounds(paper_model):
    """The polish (Newton on the active set) holds inputs at u_min or u_max, never at −u_max."""
    qp = build_qp(prediction_matrices(paper_model, 80, 8), 0.01, 0.0, 10.0, u_min=-3.0)
    prob = build_electrical(qp, gamma=0.01, sample_time=1.0 / 6.0, power_coefficient=0.08)
    q = qp.linear_term_held((0.0, 0.0), 1.0, 0.0, 0.0)  # 1 m too deep: wants reverse thrust
    out, info = prob.polish(np.zeros(8), q, 0.0)
    u = np.cumsum(out)
    assert info["polished"] and u.min() == -3.0 and u.min() >= -3.0


def test_saturated_fraction_counts_both_limits_of_an_asymmetric_box():
    u = np.array([[10.0, -3.0, 0.0, -10.0, 9.99999]])
    assert saturated_fraction(u, [10.0]) == 0.6  # symmetric ±10: 10, −10 and 9.99999 (within 1e-6)
    assert saturated_fraction(u, [10.0], u_min=[-3.0]) == 0.8  # [−3, 10]: −10 counts too (below)
    assert saturated_fraction(np.array([-3.0, 1.0]), 10.0, u_min=-3.0) == 0.5
    # a hair inside the lower limit (an interior point's stop) counts as at it, as at the upper one
    assert saturated_fraction(np.array([-3.0 * (1 - 1e-7), 1.0]), 10.0, u_min=-3.0) == 0.5


def test_u_min_in_the_scenario():
    """u_min above 0 is refused naming the field; the dump leaves it out while it is null (so a
    scenario without it dumps as before) and keeps it when set; a variant overrides it."""
    with pytest.raises(ScenarioError, match=r"controller\.u_min"):
        scenario(["controller.u_min=1"])
    assert "u_min" not in scenario([]).to_dict()["controller"]
    sc = scenario(["controller.u_min=-4", "compare.energy.u_min=-2"])
    assert sc.to_dict()["controller"]["u_min"] == -4.0
    assert {n: s.lower for n, s in sc.variants()} == {"conventional": -4.0, "energy": -2.0}
    assert scenario([]).variant("energy").lower == -16.0


@pytest.mark.parametrize("u_min", [math.nan, 5.0, 6.0])
def test_the_controller_refuses_a_box_without_room(paper_model, u_min):
    with pytest.raises(ValueError, match="u_min"):
        EnergyMPC(
            paper_model,
            alpha=0.01,
            beta=0.0,
            prediction_horizon=10,
            control_horizon=2,
            u_max=5.0,
            u_min=u_min,
        )
