"""DAQP and OSQP by segments on a table map's electrical cost (solvers/envelope.py's SegmentQP): the
first round's segments are a guess (SegmentQP.seed), and the rounds reach the step's exact optimum
from any segments: a wrong guess costs rounds, never the answer; the check at the vertices reads
DAQP's multipliers, which are −(g + w a_s) (g the smooth part's derivative in u)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import PAPER
from test_native_envelope import NON_CONVEX, SHORT, T200  # the same maps and short step

from mpc_depth.config import load_scenario
from mpc_depth.control.controller import EnergyMPC
from mpc_depth.control.qp import plan_form
from mpc_depth.control.solvers import envelope
from mpc_depth.loop.simulate import design_from_scenario, simulate_variant

EXACT = 1e-9  # N: plans of two exact solves of the step


def scenario(table=T200, gamma=0.002, solver="daqp"):
    body = f"cost: electrical, solver: {solver}, alpha: 0.0535, beta: 0.0, gamma: {gamma}"
    return load_scenario(
        PAPER / "step.yaml", [*SHORT, table, "controller.u_min=-16", f"compare={{e: {{{body}}}}}", "baseline=e"]
    )


def controller(sc, solver="daqp"):
    s = dict(sc.variants())["e"].model_copy(update={"solver": solver})
    return EnergyMPC.from_settings(design_from_scenario(sc), s, power=sc.power)


def steps(ctrl, n, seed=3):
    """(q, lower, upper, u(k−1)) of n states over the range the paper's loops visit."""
    rng = np.random.default_rng(seed)
    qp = ctrl.qp
    for _ in range(n):
        dx, y, r, up = rng.normal(0, 0.01, 2), rng.normal(0.5, 0.5), float(rng.choice([0.0, 1.0])), rng.uniform(-12, 12)
        yield (qp.linear_term_held(dx, y, r, up), *qp.bounds(up), float(up))


def optimum(ctrl, q, u_prev):
    """The step's optimum by EnvelopeProblem.polish from rest: another exact method, no segments."""
    x, info = ctrl.electrical.polish(np.zeros(ctrl.qp.n_vars), q, u_prev)
    assert info["polished"]
    return x


def seeded(backend, seg):
    """The back-end with its guess replaced by the segments `seg` (numbered as SegmentQP's rows)."""
    backend._guess = lambda plan: np.array(seg, dtype=np.intp)
    return backend


@pytest.mark.parametrize("table", [T200, NON_CONVEX])
@pytest.mark.parametrize("gamma", [0.002, 0.05])
def test_any_seed_reaches_the_steps_optimum(table, gamma):
    """From random segments, and from the lowest and the highest for every input: the plan of the
    guessed seed's solve to 1e-9 N, and the polish's from rest, with a J no higher (to rounding)."""
    ctrl = controller(scenario(table, gamma))
    backend, prob, m = ctrl.backend, ctrl.electrical, ctrl.qp.n_vars
    segments = backend._rows.shape[1]
    rng = np.random.default_rng(7)
    for q, lo, hi, up in steps(ctrl, 12):
        guess = backend.solve(q, lo, hi, up)
        assert guess.ok and guess.status == "optimal"
        polished = optimum(ctrl, q, up)
        assert np.max(np.abs(guess.x - polished)) <= EXACT
        for seg in [*rng.integers(0, segments, (4, m)), np.zeros(m), np.full(m, segments - 1)]:
            sol = seeded(envelope.SegmentQP("daqp"), seg)
            sol.setup(prob)
            res = sol.solve(q, lo, hi, up)
            assert res.ok and res.status == "optimal", res.status
            assert np.max(np.abs(res.x - guess.x)) <= EXACT
            assert prob.objective(res.x, q, up) <= prob.objective(polished, q, up) + 1e-12


def test_a_wrong_seed_costs_rounds_not_the_answer():
    """Steps whose guess is right (one round), started again with one input a segment off: more
    rounds, the same plan; OSQP's rounds (no multipliers: they are read from ΔU) the same."""
    ctrl = controller(scenario())
    backend, prob = ctrl.backend, ctrl.electrical
    segments = backend._rows.shape[1]
    moved = 0
    for q, lo, hi, up in steps(ctrl, 25):
        right = backend.solve(q, lo, hi, up)
        if backend.rounds != 1:
            continue
        seg = backend.seed(q, up)  # the segments of the one round
        u = up + np.cumsum(right.x)
        inside = np.flatnonzero((backend._rows[0, seg] + 1e-6 < u) & (u < backend._rows[1, seg] - 1e-6))
        if inside.size == 0:
            continue
        i = int(inside[0])  # its optimum is not in the segment beside: the first round cannot end it
        off = seg.copy()
        off[i] += 1 if seg[i] + 1 < segments else -1
        for name in ("daqp", "osqp"):
            wrong = seeded(envelope.SegmentQP(name), off)
            wrong.setup(prob)
            res = wrong.solve(q, lo, hi, up)
            assert res.ok and wrong.rounds >= 2, (name, wrong.rounds)
            assert np.max(np.abs(res.x - right.x)) <= (EXACT if name == "daqp" else 1e-6)
        moved += 1
    assert moved >= 5


def test_daqps_multipliers_are_the_kinks_check():
    """On the segments of the first round, DAQP's multipliers of the bounds on u equal −(g + w a_s)
    (g = Gu + g_U the smooth part's derivative in u, G = I_Δ⁻ᵀ H I_Δ⁻¹, g_U = I_Δ⁻ᵀ q − G·1·u(k−1)):
    what the check at the vertices compares with the slope jumps; bounds not active, exactly 0."""
    import daqp

    ctrl = controller(scenario(gamma=0.05))
    backend = ctrl.backend
    G = np.ascontiguousarray(plan_form(ctrl.qp).G)
    Dt = np.linalg.inv(ctrl.qp.A).T
    m = len(G)
    model = daqp.Model()
    model.setup(G, np.zeros(m), np.zeros((0, m)), np.full(m, 16.0), np.full(m, -16.0))
    model.settings = {**model.settings, "primal_tol": 1e-9}
    active = 0
    for q, _lo, _hi, up in steps(ctrl, 25):
        rows = backend._rows.take(backend.seed(q, up), axis=1)
        g_u = Dt @ q - G @ np.full(m, up)
        model.update(f=rows[2] + g_u, bupper=rows[1], blower=rows[0])
        u, _, exitflag, info = model.solve()
        assert exitflag == 1
        lam, g = info["lam"], G @ u + g_u
        at_bound = (u <= rows[0] + 1e-9) | (u >= rows[1] - 1e-9)
        np.testing.assert_allclose(lam, np.where(at_bound, -(g + rows[2]), 0.0), atol=1e-12)
        assert np.all(lam[~at_bound] == 0.0)
        active += int(np.count_nonzero(lam))
    assert active > 0


def test_the_bounds_written_in_place_are_daqps_and_passing_them_gives_the_same_plans(monkeypatch):
    """daqp.Model reads the bounds from the arrays it was set up with (the rounds write the segments'
    there and pass the linear term alone): so on this daqp; with the bounds passed at every update
    instead (as when it would not), the same plans (to rounding: DAQP's warm starts differ)."""
    ctrl = controller(scenario(gamma=0.05))
    assert ctrl.backend._held
    monkeypatch.setattr(envelope, "_bounds_held", lambda *args: False)
    passed = envelope.SegmentQP("daqp")
    passed.setup(ctrl.electrical)
    assert not passed._held
    for q, lo, hi, up in steps(ctrl, 25):
        a, b = ctrl.backend.solve(q, lo, hi, up), passed.solve(q, lo, hi, up)
        assert a.ok and b.ok
        np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)


def test_the_guess_is_right_on_most_steps_of_the_paper_step(monkeypatch):
    """The short paper step with the T200 table: one round on two steps in three (the guess right),
    1.47 on average, at most 4 (from the last step's segments: 2.6, at most 13); every step optimal."""
    sc = scenario()
    rounds = []
    original = envelope.SegmentQP.solve

    def counted(self, *args):
        sol = original(self, *args)
        rounds.append(self.rounds)
        return sol

    monkeypatch.setattr(envelope.SegmentQP, "solve", counted)
    traj = simulate_variant(sc, "e", dict(sc.variants())["e"])
    assert traj.ok.all() and set(traj.status) == {"optimal"}
    assert len(rounds) == len(traj.u)
    assert np.mean(rounds) <= 1.7 and max(rounds) <= 5, (np.mean(rounds), max(rounds))


@pytest.mark.parametrize("name", ["daqp", "osqp"])
def test_the_round_limit_is_a_failed_step(name, monkeypatch):
    """MAX_ROUNDS reached (here 1, from a wrong seed): status segment_limit, no plan; the same seed
    with the limit as shipped: the optimum."""
    ctrl = controller(scenario())
    q, lo, hi, up = next(steps(ctrl, 1))
    backend = seeded(envelope.SegmentQP(name), np.zeros(ctrl.qp.n_vars))
    backend.setup(ctrl.electrical)
    with monkeypatch.context() as patch:
        patch.setattr(envelope, "MAX_ROUNDS", 1)
        res = backend.solve(q, lo, hi, up)
    assert not res.ok and res.x is None and res.status == "segment_limit"
    res = backend.solve(q, lo, hi, up)
    assert res.ok and backend.rounds > 1
    assert np.max(np.abs(res.x - optimum(ctrl, q, up))) <= (EXACT if name == "daqp" else 1e-6)


def test_a_failed_daqp_solve_is_a_failed_step():
    """A NaN linear term: DAQP's objective is not finite, the step fails (no plan), and the next
    step solves."""
    ctrl = controller(scenario())
    q, lo, hi, up = next(steps(ctrl, 1))
    res = ctrl.backend.solve(np.full(ctrl.qp.n_vars, math.nan), lo, hi, up)
    assert not res.ok and res.x is None
    res = ctrl.backend.solve(q, lo, hi, up)
    assert res.ok and np.max(np.abs(res.x - optimum(ctrl, q, up))) <= EXACT
