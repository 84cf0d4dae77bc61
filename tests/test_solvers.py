"""Every back-end on reference QPs with known solutions; the failure policies; the registry."""

import numpy as np
import pytest
from conftest import EXACT_BACKENDS, PAPER

from mpc_depth.control.qp import EnergyQP
from mpc_depth.control.solvers import make_backend
from mpc_depth.errors import SolverFailedError, SolverNotInstalledError, SolverOptionError

# back-end -> (atol, rtol) on the solution of the reference problems below
SOLUTION_TOL = {"osqp": (1e-7, 1e-7), "clarabel": (1e-7, 1e-7), "daqp": (1e-9, 1e-9), "qpsolvers:daqp": (1e-9, 1e-9)}


def box_qp(H, A, u_max):
    """An EnergyQP holding only what a back-end's set-up reads: H, the constraint matrix, the limit."""
    from mpc_depth.control.qp import _cho_factor

    n = H.shape[0]
    z = np.zeros(n)
    return EnergyQP(
        H=np.asarray(H, float),
        A=np.asarray(A, float),
        Q_x=np.zeros((n, 2)),
        q_y=z,
        Q_r=np.zeros((n, 1)),
        q_u=z,
        u_max=u_max,
        alpha=0.0,
        beta=0.0,
        _chol=_cho_factor(np.asarray(H, float)),
    )


# (name, H, A, q, lower, upper, solution): solutions worked out by hand
REFERENCE_QPS = [
    # min (x - c)^2 per coordinate with a box: the clipped c
    (
        "separable box",
        2 * np.eye(3),
        np.eye(3),
        -2 * np.array([0.5, 3.0, -4.0]),
        -np.ones(3),
        np.ones(3),
        np.array([0.5, 1.0, -1.0]),
    ),
    # unconstrained optimum inside: x = -H^-1 q
    (
        "inactive",
        np.array([[4.0, 1.0], [1.0, 3.0]]),
        np.eye(2),
        np.array([1.0, 2.0]),
        -10 * np.ones(2),
        10 * np.ones(2),
        -np.linalg.solve([[4.0, 1.0], [1.0, 3.0]], [1.0, 2.0]),
    ),
    # cumulative constraint I_Δ: x1 <= 1 and x1 + x2 <= 1 with target (2, 2): x = (1, 0) ... see below
    # min (x1-2)^2 + (x2-2)^2 s.t. x1 <= 1, x1 + x2 <= 1 -> KKT: x1 = 1 - x2 and on the line
    # x1 + x2 = 1 the nearest point to (2,2) is (0.5, 0.5), which satisfies x1 <= 1
    (
        "cumulative",
        2 * np.eye(2),
        np.tril(np.ones((2, 2))),
        np.array([-4.0, -4.0]),
        -5 * np.ones(2),
        np.ones(2),
        np.array([0.5, 0.5]),
    ),
    # both bounds of a coordinate pinned: lower = upper
    (
        "pinned",
        2 * np.eye(2),
        np.eye(2),
        np.array([-2.0, 0.0]),
        np.array([0.3, -1.0]),
        np.array([0.3, 1.0]),
        np.array([0.3, 0.0]),
    ),
]


@pytest.mark.parametrize("backend", list(SOLUTION_TOL))
@pytest.mark.parametrize("case", REFERENCE_QPS, ids=[c[0] for c in REFERENCE_QPS])
def test_backends_on_reference_qps(backend, case):
    _, H, A, q, lower, upper, expected = case
    b = make_backend(backend)
    b.setup(box_qp(H, A, 10.0))
    sol = b.solve(q, lower, upper)
    assert sol.ok, sol.status
    atol, rtol = SOLUTION_TOL[backend]
    np.testing.assert_allclose(sol.x, expected, atol=atol, rtol=rtol)
    assert sol.solve_time > 0


def test_closed_form_ignores_the_bounds():
    b = make_backend("closed")
    H = 2 * np.eye(2)
    b.setup(box_qp(H, np.eye(2), 1.0))
    sol = b.solve(np.array([-10.0, 4.0]), -np.ones(2), np.ones(2))
    np.testing.assert_allclose(sol.x, [5.0, -2.0])


def run(overrides):
    from mpc_depth.config import load_scenario
    from mpc_depth.studies.experiment import run_scenario

    base = ["compare={energy: {}}", "baseline=energy"]
    return run_scenario(load_scenario(PAPER / "step.yaml", base + overrides)).trajectories["energy"]


FORCED_FAILURE = {
    "osqp": "controller.solver_options={max_iter: 1, polishing: false}",
    "daqp": "controller.solver_options={iter_limit: 1}",
}


@pytest.mark.parametrize("backend", sorted(FORCED_FAILURE))
def test_fallback_applies_the_clipped_closed_form(backend):
    failing = run([f"controller.solver={backend}", FORCED_FAILURE[backend], "controller.on_failure=fallback"])
    closed = run(["controller.solver=closed"])
    assert failing.solver_failures == len(failing.u)  # one iteration never solves this QP
    assert all("iter" in status for status in failing.status)  # the back-end's own status is kept
    # every step fell back: the closed-form loop exactly, and no NaN reached the plant
    assert np.all(np.isfinite(failing.u)) and np.all(np.isfinite(failing.z))
    np.testing.assert_allclose(failing.u, closed.u, rtol=0, atol=1e-12)


def test_hold_keeps_the_previous_input():
    tr = run(["controller.solver=osqp", FORCED_FAILURE["osqp"], "controller.on_failure=hold"])
    assert tr.solver_failures == len(tr.u)
    np.testing.assert_array_equal(tr.u, 0.0)  # u(-1) = 0 held throughout


def failing_controller(policy, backend="osqp"):
    from mpc_depth.control.controller import EnergyMPC
    from mpc_depth.vehicle.model import Vehicle, design_model

    options = {"osqp": {"max_iter": 1, "polishing": False}, "daqp": {"iter_limit": 1}}[backend]
    model = design_model(Vehicle(135.0727, 214.9528, -41.8985), 1.0 / 6.0)
    return EnergyMPC(
        model,
        alpha=0.01,
        beta=1e-4,
        prediction_horizon=80,
        control_horizon=8,
        u_max=16.0,
        solver=backend,
        solver_options=options,
        on_failure=policy,
    )


@pytest.mark.parametrize("backend", sorted(FORCED_FAILURE))
@pytest.mark.parametrize(
    "u_prev, held", [(7.25, 7.25), (-3.5, -3.5), (16.0, 16.0), (-16.0, -16.0), (20.0, 16.0), (-18.0, -16.0)]
)
def test_hold_keeps_a_non_zero_previous_input(backend, u_prev, held):
    """`hold` applies u(k−1) itself (clipped to ±u_max), where `fallback` applies u(k−1) plus the
    closed-form move: on a 2 cm error that move is 1.6 to 11 N here, so the two cannot be confused."""
    hold, fallback = failing_controller("hold", backend), failing_controller("fallback", backend)
    args = (5, (0.002, -0.001), 1.0, 1.02, u_prev)  # k, Δx(k), y(k), r(k), u(k−1)
    res = hold.step(*args)
    assert not res.ok and res.u == held
    assert res.active == (abs(u_prev) > 16.0)  # clipped only when u(k−1) was beyond the limit
    moved = fallback.step(*args)
    expected = max(-16.0, min(16.0, u_prev + fallback.closed_form_move(*args[1:])))
    assert not moved.ok and moved.u == pytest.approx(expected, abs=1e-12) and abs(moved.u - held) > 1.0


@pytest.mark.parametrize("name", ["closed", "osqp", "clarabel", "daqp", "scs"])
def test_the_registry_makes_the_backend_it_names(name):
    """Each name builds its own back-end: its name and exactness, and its own status on a solved QP."""
    import dataclasses
    import time

    from mpc_depth.control.solvers import REGISTRY

    if name == "scs":
        pytest.importorskip("scs")
    statuses = {"closed": "solved", "osqp": "solved", "clarabel": "Solved", "daqp": "optimal", "scs": "solved"}
    b = make_backend(name)
    assert b.name == name and b.exact == REGISTRY[name].exact == (name != "closed")
    b.setup(box_qp(2 * np.eye(2), np.eye(2), 10.0))
    before = time.perf_counter()
    sol = b.solve(np.array([-2.0, 4.0]), -10 * np.ones(2), 10 * np.ones(2))
    window = time.perf_counter() - before
    assert sol.ok and sol.status == statuses[name]
    np.testing.assert_allclose(sol.x, [1.0, -2.0], atol=1e-7)
    assert 0.0 < sol.solve_time <= window  # a duration measured inside the call, not a clock reading
    assert sol.iterations == 0 if name == "closed" else sol.iterations >= 1  # the closed form does not iterate
    with pytest.raises(AttributeError):  # a solution is a value (a named tuple)
        sol.ok = False
    with pytest.raises(dataclasses.FrozenInstanceError):
        REGISTRY[name].module = ".closed"


def test_raise_names_the_step_and_the_status():
    with pytest.raises(SolverFailedError, match=r"osqp failed at step 0 with status .*max"):
        run(["controller.solver=osqp", FORCED_FAILURE["osqp"], "controller.on_failure=raise"])


def test_missing_backend_gives_the_install_hint(monkeypatch):
    import mpc_depth.control.solvers as solvers

    real = solvers.package_version
    monkeypatch.setattr(solvers, "package_version", lambda name: None if name == "daqp" else real(name))
    with pytest.raises(SolverNotInstalledError, match=r"pip install daqp") as err:
        make_backend("daqp")
    assert "installed back-ends: closed, osqp, clarabel" in str(err.value)


def test_missing_qpsolvers_solver_lists_the_installed_ones():
    b = make_backend("qpsolvers:nosuchsolver")
    with pytest.raises(SolverNotInstalledError, match=r"installed: .*daqp.*pip install 'qpsolvers\[nosuchsolver\]'"):
        b.setup(box_qp(2 * np.eye(2), np.eye(2), 1.0))


@pytest.mark.parametrize("backend", EXACT_BACKENDS + ["closed"])
def test_unknown_solver_option_is_an_error(backend):
    with pytest.raises(SolverOptionError, match="not_an_option") as info:
        b = make_backend(backend, {"not_an_option": 1})
        b.setup(box_qp(2 * np.eye(2), np.eye(2), 1.0))
    # the message lists the options the back-end does take
    known = {
        "osqp": ["eps_abs", "max_iter"],
        "clarabel": ["max_iter", "tol_gap_abs"],
        "daqp": ["iter_limit", "primal_tol"],
        "closed": ["none (the closed form takes no options)"],
    }[backend]
    allowed = str(info.value).split("allowed: ", 1)[1]
    assert all(k in allowed for k in known), allowed
    assert "default" not in allowed.split(", ")


def test_user_options_are_passed_through_unchanged():
    b = make_backend("osqp", {"eps_abs": 1e-3, "rho": 0.5})
    assert b._settings["eps_abs"] == 1e-3 and b._settings["rho"] == 0.5 and b._settings["eps_rel"] == 1e-12


FAILING_OPTIONS = {"osqp": {"max_iter": 1, "polishing": False}, "daqp": {"iter_limit": 1}, "clarabel": {"max_iter": 1}}


@pytest.mark.parametrize("backend", sorted(FAILING_OPTIONS))
def test_a_failed_solve_hands_on_no_solution(backend):
    """A back-end that stops short reports ok=False with its own status and x=None, never a partial x."""
    H = 2 * np.array([[4.0, 1.0], [1.0, 3.0]])
    b = make_backend(backend, FAILING_OPTIONS[backend])
    b.setup(box_qp(H, np.tril(np.ones((2, 2))), 1.0))
    sol = b.solve(np.array([-40.0, 30.0]), -np.ones(2), np.ones(2))
    assert not sol.ok and sol.x is None and sol.status not in ("solved", "optimal", "Solved")


# DAQP's exit flags (its constants.h): 1 optimal, 2 soft optimal, -1 infeasible, -2 cycling, -3 unbounded,
# -4 iteration limit, -5 nonconvex, -6 overdetermined initial active set
@pytest.mark.parametrize(
    "exitflag, ok, status",
    [
        (1, True, "optimal"),
        (2, False, "soft_optimal"),
        (-1, False, "infeasible"),
        (-2, False, "cycling"),
        (-3, False, "unbounded"),
        (-4, False, "iteration_limit"),
        (-5, False, "nonconvex"),
        (-6, False, "overdetermined_initial_active_set"),
        (-9, False, "exitflag_-9"),
    ],
)
def test_daqp_exit_flags_map_to_their_status(monkeypatch, exitflag, ok, status):
    """DAQP's exit flag through a stand-in for the library (the real one cannot be made to cycle on
    demand): only `optimal` hands on a solution; every other flag is a failed solve under its own name."""
    import sys
    import types

    class Model:
        settings = {"primal_tol": 1e-6, "iter_limit": 1000}

        def setup(self, *args):
            pass

        def update(self, **kwargs):
            pass

        def solve(self):
            return np.array([0.5, -0.5]), 0.0, exitflag, {"iterations": 3}

    monkeypatch.setitem(sys.modules, "daqp", types.SimpleNamespace(Model=Model))
    b = make_backend("daqp")
    b.setup(box_qp(2 * np.eye(2), np.eye(2), 1.0))
    sol = b.solve(np.zeros(2), -np.ones(2), np.ones(2))
    assert (sol.ok, sol.status, sol.iterations) == (ok, status, 3)
    assert (sol.x is not None) == ok


@pytest.mark.parametrize("name", ["closed", "osqp", "clarabel", "daqp", "qpsolvers:daqp", "scs"])
def test_a_backend_is_exact_when_it_keeps_the_box(name):
    """`exact` says the back-end solves the box-constrained QP: on min Σ(x − c)² with c = (0.5, 3, −4) in
    [−1, 1]³ an exact back-end returns the clipped c, the closed form c itself."""
    if name == "scs":
        pytest.importorskip("scs")
    b = make_backend(name)
    b.setup(box_qp(2 * np.eye(3), np.eye(3), 1.0))
    sol = b.solve(-2 * np.array([0.5, 3.0, -4.0]), -np.ones(3), np.ones(3))
    expected = [0.5, 1.0, -1.0] if b.exact else [0.5, 3.0, -4.0]
    np.testing.assert_allclose(sol.x, expected, atol=1e-7)
    assert b.exact == (name != "closed")


class StandInQpsolvers:
    """qpsolvers' Problem, SolverError and solve_problem, the last recording its call and answering as told."""

    class SolverError(Exception):
        pass

    available_solvers = dense_solvers = ["daqp"]
    sparse_solvers: list[str] = []

    def __init__(self, answer):
        self.answer, self.calls = answer, []

    def Problem(self, *args):  # noqa: N802  # qpsolvers' name
        return args

    def solve_problem(self, problem, **kwargs):
        self.calls.append(kwargs)
        if len(self.calls) == 1:  # the set-up's check of the options: they are fine
            import types

            return types.SimpleNamespace(found=True, x=np.zeros(2))
        if isinstance(self.answer, Exception):
            raise self.answer
        return self.answer


@pytest.mark.parametrize(
    "answer, ok",
    [
        ("raise", False),
        ({"found": False, "x": [0.5, -0.5]}, False),  # not found, although an x came back
        ({"found": True, "x": None}, False),
        ({"found": True, "x": [np.nan, 0.0]}, False),
        ({"found": True, "x": [0.5, -0.5]}, True),
    ],
)
def test_qpsolvers_backend_passes_options_through_and_maps_its_answer(monkeypatch, answer, ok):
    """Through a stand-in for qpsolvers: the options reach solve_problem unchanged, next to the solver's
    name (at set-up, where they are checked, and at each solve); a SolverError, a solution not found, a
    missing or non-finite x are failed solves without x."""
    import sys
    import time
    import types

    from mpc_depth.control.solvers.qpsolvers_ import QpsolversBackend

    fake = StandInQpsolvers(None)
    fake.answer = fake.SolverError("no luck") if answer == "raise" else types.SimpleNamespace(**answer)
    monkeypatch.setitem(sys.modules, "qpsolvers", fake)
    b = QpsolversBackend("daqp", {"primal_tol": 1e-10, "iter_limit": 50})
    b.setup(box_qp(2 * np.eye(2), np.eye(2), 1.0))
    before = time.perf_counter()
    sol = b.solve(np.zeros(2), -np.ones(2), np.ones(2))
    window = time.perf_counter() - before
    assert fake.calls == [{"solver": "daqp", "primal_tol": 1e-10, "iter_limit": 50}] * 2  # set-up's check, the solve
    assert sol.ok == ok and (sol.x is not None) == ok and sol.iterations == 0
    assert 0.0 <= sol.solve_time <= window
    if answer == "raise":
        assert sol.status == "error: no luck"
    else:
        assert sol.status == ("found" if ok else "not_found")


@pytest.mark.parametrize("solver", ["osqp", "clarabel", "scs"])
def test_qpsolvers_sparse_solvers_get_sparse_matrices(solver):
    """A solver that takes only sparse matrices gets them from the set-up: qpsolvers would convert the
    dense ones at every step and print a SparseConversionWarning on the user's terminal. The answer
    is the one of qpsolvers' own conversion."""
    qpsolvers = pytest.importorskip("qpsolvers")
    if solver not in qpsolvers.available_solvers:
        pytest.skip(f"qpsolvers has no {solver}")
    import warnings

    from mpc_depth.control.solvers.qpsolvers_ import QpsolversBackend

    qp = box_qp(np.array([[2.0, 0.5, 0.0], [0.5, 2.0, 0.3], [0.0, 0.3, 1.0]]), np.eye(3), 1.0)
    b = QpsolversBackend(solver)
    b.setup(qp)
    q = np.array([-1.0, 3.0, -4.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # qpsolvers' warnings (QPWarning) fail the solve
        sol = b.solve(q, -np.ones(3), np.ones(3))
    assert sol.ok
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        G = np.vstack([qp.A, -qp.A])
        ref = qpsolvers.solve_problem(qpsolvers.Problem(qp.H, q, G, np.ones(6)), solver=solver)
    np.testing.assert_array_equal(sol.x, ref.x)


@pytest.mark.parametrize("name", ["closed", "osqp", "clarabel", "daqp", "scs"])
def test_a_backend_prints_nothing_of_its_own(name, capfd):
    """The terminal is the command line's: a back-end's set-up and solves write nothing to stdout or
    stderr (file descriptors included, where the compiled solvers print), also with an active bound."""
    if name == "scs":
        pytest.importorskip("scs")
    b = make_backend(name)
    b.setup(box_qp(2 * np.eye(3), np.eye(3), 1.0))
    for c in ([0.5, 3.0, -4.0], [0.1, 0.2, 0.3]):
        assert b.solve(-2 * np.array(c), -np.ones(3), np.ones(3)).ok
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize("name", ["closed", "osqp", "daqp", "qpsolvers:daqp", "nope"])
def test_only_the_backends_with_power_cones_take_the_electrical_cost(name):
    """make_conic_backend refuses a back-end without power cones (or an unknown one) in one sentence that
    names the ones that have them."""
    from mpc_depth.control.solvers import make_conic_backend
    from mpc_depth.errors import BackendCapabilityError

    with pytest.raises(
        BackendCapabilityError, match=rf"back-end '{name}' cannot pose .* power cones; use one of: clarabel"
    ):
        make_conic_backend(name)


@pytest.mark.parametrize(
    "options, detail",
    [
        ({"eps_abs": -1.0}, "OSQPException: 2"),
        ({"max_iter": "many"}, "osqp option max_iter='many' (str): expected a whole number"),
    ],
)
def test_osqp_refusing_its_options_is_one_sentence(options, detail):
    """An option value OSQP refuses at set-up (a negative tolerance; a string for a count) is a
    SolverOptionError naming the options and OSQP's own first words, without pybind's argument dump."""
    from mpc_depth.errors import SolverOptionError

    with pytest.raises(SolverOptionError) as err:
        make_backend("osqp", options).setup(box_qp(2 * np.eye(2), np.eye(2), 1.0))
    text = str(err.value)
    assert detail in text and "Invoked with" not in text


def test_osqp_as_configured_is_polished_to_the_active_set(paper_model):
    """OSQP at eps 1e-12 with solution polishing (its defaults here) lands on DAQP's answer to 1e-10 N on
    the paper's QPs, bounds active or not (seen: 3e-12; unpolished ADMM stops about 3e-9 away)."""
    from mpc_depth.control.prediction import prediction_matrices
    from mpc_depth.control.qp import build_qp

    pred = prediction_matrices(paper_model, 80, 8)
    rng = np.random.default_rng(0)
    for beta in (0.0, 1e-4):
        qp = build_qp(pred, 0.01, beta, 16.0)
        osqp, daqp = make_backend("osqp"), make_backend("daqp")
        osqp.setup(qp)
        daqp.setup(qp)
        for _ in range(20):
            u_prev = rng.uniform(-14, 14)
            q = qp.linear_term(rng.normal(0, 0.02, 2), rng.normal(0.5, 0.5), 1.0, u_prev)
            lower, upper = qp.bounds(u_prev)
            np.testing.assert_allclose(osqp.solve(q, lower, upper).x, daqp.solve(q, lower, upper).x, rtol=0, atol=1e-10)
