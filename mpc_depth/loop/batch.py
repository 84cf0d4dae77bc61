"""Many closed loops at once: a compiled kernel (numba, optional) or the runs stepped in lockstep
with numpy arrays, each run with its own gains, limits, plant and QP.

Both drivers call the pieces of `loopcore` (the plant step, the state increment, the first-move law
and clipping, the box-QP step), which the one-run path (`simulate.run_loop`) calls too, so the
three paths are one closed loop; the tests hold them equal on every sample. A run is either the
closed form (u clipped; the `closed` back-end) or the exact box-constrained QP (the `daqp`, `osqp`
and `clarabel` back-ends all solve that QP; here loopcore.box_qp solves it, on the steps where the
unconstrained plan leaves the box). What the batch path does not implement, `unsupported_reason`
names, and callers take the one-run path and say so.

numba is an optional extra (`pip install 'mpc-depth[fast]'`); without it the numpy lockstep runs.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np

from mpc_depth import kernel as core
from mpc_depth.kernel import QP_ITERATION_LIMIT, QP_SOLVED, STATE_CODES
from mpc_depth.loop.simulate import LoopInputs, Trajectory, loop_inputs

BATCH_STATES = ("true", "model", "measured")
from mpc_depth.control.solvers import EXACT_SOLVERS  # noqa: E402  (the back-ends that solve the box-constrained QP exactly)
POLICY_CODES = {"fallback": 0, "hold": 1, "raise": 2}
# the fields the batch path implements; any other field of the plant, controller or scenario that is
# not at its default (one added later, say) sends the run to the one-run path
PLANT_FIELDS = {"mass", "linear_damping", "quadratic_damping", "uncertainty", "substeps"}
# (the Kalman filter's settings matter only with state: kalman, which the state check refuses; the
# power model only feeds the metrics, computed afterwards from u)
CONTROLLER_FIELDS = {"alpha", "beta", "prediction_horizon", "control_horizon", "u_max", "solver", "solver_options",
                     "state", "reference_preview", "on_failure", "u_trim", "kalman_process_std",
                     "kalman_measurement_std", "kalman_disturbance", "kalman_disturbance_std"}
# grid fields whose values never decide whether the batch path runs a cell: numbers it takes as they are
NEUTRAL_FIELDS = frozenset({f"controller.{n}" for n in CONTROLLER_FIELDS - {"solver", "solver_options", "state"}}
                           | {f"plant.{n}" for n in PLANT_FIELDS})
SCENARIO_FIELDS = {"name", "description", "duration", "sample_time", "plant", "initial", "reference", "noise", "seed",
                   "controller", "compare", "baseline", "metrics", "power"}


@functools.lru_cache(maxsize=32)
def _defaults(model_class, known: frozenset) -> tuple:
    return tuple((name, info.get_default(call_default_factory=True))
                 for name, info in model_class.model_fields.items() if name not in known)


def _non_default(model, known: set[str]) -> list[str]:
    return [name for name, default in _defaults(type(model), frozenset(known)) if getattr(model, name) != default]


def unsupported_reason(scenario, settings) -> str | None:
    """Why the batch path cannot run this variant, or None when it can."""
    if settings.solver in EXACT_SOLVERS:
        if settings.solver_options:
            return (f"controller.solver_options for {settings.solver} (the batch path solves the QP exactly, "
                    "without a back-end's settings)")
    elif settings.solver != "closed":
        return f"solver {settings.solver!r} (the batch path runs closed, daqp, osqp and clarabel)"
    if settings.state not in BATCH_STATES:
        return f"controller.state {settings.state!r}"
    extra = ([f"controller.{n}" for n in _non_default(settings, CONTROLLER_FIELDS)]
             + [f"plant.{n}" for n in _non_default(scenario.plant, PLANT_FIELDS)]
             + _non_default(scenario, SCENARIO_FIELDS))
    if extra:
        return "fields the batch path does not implement: " + ", ".join(extra)
    return None


@dataclass(frozen=True)
class Case:
    """One closed loop as numbers: gains, limits, QP, plant, model, and its inputs."""

    gains: tuple[float, float, float, float]  # first-move gains on Δx0, Δx1, y, u(k−1) − u_trim
    gain_R: np.ndarray  # p, on R(k+1) with reference preview
    u_max: float
    u_trim: float
    preview: bool
    exact: bool  # the box-constrained QP (else the clipped closed form)
    on_failure: str
    plan: object  # qp.PlanForm for an exact case, else None
    model: tuple[float, float, float, float, float, float]  # a00 a01 a10 a11 b0 b1
    plant: tuple[float, float, float, float, int]  # mass (with uncertainty), d1, d2, sample time, substeps
    inputs: LoopInputs

    def key(self, reference: str, sigma: float, seed) -> tuple:
        """Equal keys: the same closed loop (given the reference spec, noise sigma and seed)."""
        i = self.inputs
        return (self.gains, self.gain_R.tobytes() if self.preview else b"", self.u_max, self.u_trim, self.preview,
                self.exact, self.on_failure if self.exact else "", self.model, self.plant, i.state, i.z0, i.v0,
                len(i.noise), reference, sigma, str(seed))


@functools.lru_cache(maxsize=256)
def _prediction(mass, d1, d2, ts, p, m):
    from mpc_depth.vehicle.model import Vehicle, design_model
    from mpc_depth.control.prediction import prediction_matrices

    model = design_model(Vehicle(mass, d1, d2), ts)
    return model, prediction_matrices(model, p, m)


# the controller numbers (gains, gain_R, model, plan form) by _numbers_key: the cells of a sweep
# that share them find them here, and a chunk's new ones are worked out together (prepare_numbers)
_NUMBERS: dict[tuple, tuple] = {}
NUMBERS_KEPT = 16_384


def _numbers_key(scenario, settings) -> tuple:
    pl = scenario.plant
    return (pl.mass, pl.linear_damping, pl.quadratic_damping, scenario.sample_time, settings.prediction_horizon,
            settings.control_horizon, settings.alpha, settings.beta, settings.solver in EXACT_SOLVERS)


def prepare_numbers(pairs) -> None:
    """Work out the controller numbers of each (scenario, settings) not known yet: the QPs of one
    prediction in one stacked solve (qp.first_move_gains, qp.plan_forms), whose numbers for a QP
    do not depend on the others in its stack. make_case then finds them."""
    from mpc_depth.control.qp import PlanForm, products, first_move_gains, hessians, plan_forms

    missing: dict[tuple, dict] = {}
    for scenario, settings in pairs:
        key = _numbers_key(scenario, settings)
        if key not in _NUMBERS:
            missing.setdefault(key[:6], {})[key] = None
    if len(_NUMBERS) + sum(map(len, missing.values())) > NUMBERS_KEPT:
        _NUMBERS.clear()
    for prediction_key, keys in missing.items():
        keys = list(keys)
        model, pred = _prediction(*prediction_key)
        _, _, Q_x, q_y, Q_r, _ = products(pred)
        H, q_u = hessians(pred, [k[6] for k in keys], [k[7] for k in keys])
        x, y, u, R = first_move_gains(H, Q_x, q_y, q_u, Q_r)
        exact = [i for i, k in enumerate(keys) if k[8]]
        G, D, D_R = plan_forms(H[exact], Q_x, q_y, q_u[exact], Q_r) if exact else (None, None, None)
        plans = dict(zip(exact, range(len(exact))))
        A, B = model.A.ravel(), model.B.ravel()
        numbers = tuple(float(a) for a in A) + (float(B[0]), float(B[1]))
        for i, (key, (x0, x1), yi, ui) in enumerate(zip(keys, x.tolist(), y.tolist(), u.tolist())):
            j = plans.get(i)
            plan = None if j is None else PlanForm(G=G[j], D=D[j], D_R=D_R[j])
            _NUMBERS[key] = ((x0, x1, yi, ui), R[i], numbers, plan)


def make_case(scenario, settings, seed=None) -> Case:
    pl = scenario.plant
    key = _numbers_key(scenario, settings)
    if key not in _NUMBERS:
        prepare_numbers([(scenario, settings)])
    gains, gain_R, model, plan = _NUMBERS[key]
    return Case(gains=gains, gain_R=gain_R, u_max=float(settings.u_max), u_trim=float(settings.u_trim),
                preview=bool(settings.reference_preview), exact=key[8], on_failure=settings.on_failure, plan=plan,
                model=model, plant=(pl.mass / (1.0 - pl.uncertainty), pl.linear_damping, pl.quadratic_damping,
                                    scenario.sample_time, int(pl.substeps)),
                inputs=loop_inputs(scenario, settings.state, settings.prediction_horizon, seed))


def _params(case: Case) -> tuple:
    """The state increment's parameters (loopcore's module docstring); no Kalman gains here."""
    return case.model + (case.plant[3], 0.0, 0.0, 0.0, 0.0)



# ---------------------------------------------------------------------------------------------
# the compiled driver: loopcore.batch_kernel through numba


@functools.lru_cache(maxsize=1)
def compiled_kernel():
    """The compiled batch by state kind: loopcore's kernel_true, kernel_model and kernel_measured
    compiled by numba (their pieces registered as jitable, so the compiled loop calls the same
    functions the Python paths call), or None without numba (or with MPC_DEPTH_NO_NUMBA set).

    The loop allocates nothing, so it is compiled without numba's reference counting (`_nrt`),
    which otherwise counts every array handed to a function at every step; a numba that does not
    know the option compiles the same loop with counting (slower, the same numbers)."""
    if os.environ.get("MPC_DEPTH_NO_NUMBA"):
        return None
    try:
        import numba
        from numba.extending import register_jitable
    except ImportError:
        return None
    from numba.core import options as numba_options

    options = {"_nrt": False} if hasattr(getattr(numba_options, "DefaultOptions", None), "_nrt") else {}
    for name in core.JITTED:  # the loop inlined into each kernel, where its state kind is a constant
        register_jitable(forceinline=name in core.INLINED, **options)(getattr(core, name))
    return {kind: numba.njit(cache=True, nogil=True, **options)(getattr(core, name))
            for kind, name in core.KERNELS.items()}


def _stack(cases: list[Case], plans: bool):
    """The kernel's per-run parameter arrays."""
    N = len(cases)
    p = max(len(c.gain_R) for c in cases)
    exact = [c for c in cases if c.exact]
    M = max((c.plan.G.shape[0] for c in exact), default=1)
    preview_exact = any(c.preview for c in exact)
    GR = np.zeros((N, p))
    D = np.zeros((N, M, 4))
    DR = np.zeros((N, M, p if preview_exact else 1))
    GD = np.zeros((N, M, M))
    MM = np.zeros(N, dtype=np.int64)
    for i, c in enumerate(cases):
        GR[i, : len(c.gain_R)] = c.gain_R
        if c.exact and plans:
            m, pc = c.plan.D_R.shape
            MM[i] = m
            D[i, :m] = c.plan.D
            GD[i, :m, :m] = c.plan.G
            if c.preview:
                DR[i, :m, :pc] = c.plan.D_R
    return dict(G4=np.array([c.gains for c in cases]), GR=GR, PRE=np.array([c.preview for c in cases]),
                UMAX=np.array([c.u_max for c in cases]), UTRIM=np.array([c.u_trim for c in cases]),
                EXACT=np.array([c.exact for c in cases]),
                POLICY=np.array([POLICY_CODES[c.on_failure] for c in cases], dtype=np.int64), MM=MM, D=D, DR=DR,
                GD=GD, PARAMS=np.array([_params(c) for c in cases]), PLANT=np.array([c.plant for c in cases], dtype=float),
                STATE=np.array([STATE_CODES[c.inputs.state] for c in cases], dtype=np.int64),
                Z0=np.array([c.inputs.z0 for c in cases]), V0=np.array([c.inputs.v0 for c in cases]))


def _compiled_batch(kernel, cases: list[Case]):
    """The runs of one length, sub-step count and state kind through the compiled loop, BLOCK runs
    per call: yields each block's outputs (a contiguous row per run) as it is computed, so that a
    caller done with a block lets it go before the next is made, and the allocator hands the next
    the same memory, still in the cache (holding every block's outputs at once cost about as much
    as the loop itself, in fresh pages)."""
    n = len(cases[0].inputs.noise)
    entry = kernel[STATE_CODES[cases[0].inputs.state]]
    for s in range(0, len(cases), core.BLOCK):
        block = cases[s:s + core.BLOCK]
        N = len(block)
        a = _stack(block, plans=True)
        p = a["GR"].shape[1]
        REF = np.zeros((N, n + p + 1))
        for i, c in enumerate(block):
            m = min(len(c.inputs.reference), n + p + 1)
            REF[i, :m] = c.inputs.reference[:m]
        NOISE = np.array([c.inputs.noise for c in block])
        out = (np.empty((N, n)), np.empty((N, n)), np.empty((N, n)), np.empty((N, n)), np.empty((N, n), dtype=np.bool_),
               np.empty((N, n), dtype=np.bool_), np.empty((N, n), dtype=np.int64), np.empty(N, dtype=np.int64))
        entry(a["G4"], a["GR"], a["PRE"], a["UMAX"], a["UTRIM"], a["EXACT"], a["POLICY"], a["MM"], a["D"], a["DR"],
              a["GD"], a["PARAMS"], a["PLANT"], a["Z0"], a["V0"], REF, NOISE, *out,
              *core.scratch(N, a["GD"].shape[1], a["PARAMS"].shape[1]))
        yield out


# ---------------------------------------------------------------------------------------------
# the numpy lockstep: every run of a group one element of the arrays


def _lockstep(cases: list[Case]):
    with np.errstate(over="ignore", invalid="ignore"):  # a run on its way to divergence overflows
        return _lockstep_steps(cases)


def _lockstep_steps(cases: list[Case]):
    """Runs of one length, sub-step count, state kind and preview setting, stepped together with
    the loopcore pieces on arrays; an exact run's box-QP step is called on it alone."""
    n = len(cases[0].inputs.noise)
    N = len(cases)
    a = _stack(cases, plans=False)
    g = a["G4"].T
    u_max, u_trim = a["UMAX"], a["UTRIM"]
    plant = a["PLANT"].T
    kind = int(a["STATE"][0])
    preview = bool(cases[0].preview)
    substeps = int(plant[4][0])
    inv_m = 1.0 / plant[0]
    c1, c2, h = plant[1] * inv_m, plant[2] * inv_m, plant[3] / substeps
    P = a["PARAMS"].T
    noise = np.array([c.inputs.noise for c in cases])
    ref = np.array([c.inputs.reference[:n] for c in cases])
    pre_term = np.zeros((N, n))
    if preview:  # g_R·R(k+1) for every k, up front
        for i, c in enumerate(cases):
            p = len(c.gain_R)
            R = np.lib.stride_tricks.sliding_window_view(c.inputs.reference[1:n + p], p)[:n]
            pre_term[i] = R @ c.gain_R
    exact = [i for i, c in enumerate(cases) if c.exact]
    qp = {i: _qp_work(cases[i]) for i in exact}
    z = a["Z0"].copy()
    v = a["V0"].copy()
    S = np.array(core.initial_state(z, v))
    u_prev = np.zeros(N)
    Z, V, Y, U = (np.empty((N, n)) for _ in range(4))
    ACT, OK = np.empty((N, n), dtype=bool), np.ones((N, n), dtype=bool)
    ITERS = np.zeros((N, n), dtype=np.int64)
    DIVK = np.full(N, -1, dtype=np.int64)
    no_forces = np.zeros(1)
    for k in range(n):
        newly = (DIVK < 0) & ~core.state_ok(z, v, ref[:, k])
        DIVK[newly] = k
        dead = DIVK >= 0
        if dead.any():  # a diverged run stops: NaN from there on, and its QP is never posed
            z, v = np.where(dead, np.nan, z), np.where(dead, np.nan, v)
        y = z + noise[:, k]
        dx0, dx1, yc = core.state_increment(kind, k, z, v, y, u_prev, S, P)
        ey = yc if preview else yc - ref[:, k]
        u = core.first_move(g[0], g[1], g[2], g[3], dx0, dx1, ey, pre_term[:, k], u_prev, u_trim)
        active = np.zeros(N, dtype=bool)
        for i in exact:
            if dead[i]:
                continue
            w = qp[i]
            up = u_prev[i]
            R = cases[i].inputs.reference[k + 1:k + 1 + w["DR"].shape[1]] if preview else None
            dstar = w["D"] @ np.array((dx0[i], dx1[i], ey[i], up - u_trim[i]))
            if preview:
                dstar = dstar + w["DR"] @ R
            exit_, ITERS[i, k] = core.box_qp_step(w["G"], dstar, -u_max[i] - up, u_max[i] - up, w["W"], w["x"],
                                                  w["work"], w["free"], w["max_iter"])
            if exit_ == QP_SOLVED:
                u[i] = up + w["x"][0]
            elif exit_ == QP_ITERATION_LIMIT:
                OK[i, k] = False
                if cases[i].on_failure == "hold":
                    u[i] = up
            if OK[i, k]:
                active[i] = core.plan_active(w["x"], up, u_max[i])
        u, clipped = core.clip_input(u, u_max)
        for i in range(N):
            if not (cases[i].exact and OK[i, k]):
                active[i] = clipped[i]
        if dead.any():
            u = np.where(dead, np.nan, u)
            active = active & ~dead
        Z[:, k], V[:, k], Y[:, k], U[:, k], ACT[:, k] = z, v, y, u, active
        z, v = core.plant_step(z, v, u, inv_m, c1, c2, h, substeps, False, no_forces, 0.0)
        u_prev = u
    return Z, V, Y, U, ACT, OK, ITERS, DIVK


def _qp_work(case: Case) -> dict:
    plan = case.plan
    m = plan.G.shape[0]
    return {"G": plan.G, "D": plan.D, "DR": plan.D_R, "W": np.zeros(m, dtype=np.int64), "x": np.zeros(m),
            "work": np.zeros(core.qp_work_size(m)), "free": np.zeros(m, dtype=np.int64), "max_iter": core.qp_max_iter(m)}


def _lockstep_key(case: Case) -> tuple:
    return (len(case.inputs.noise), case.plant[4], case.inputs.state, case.preview)


def run_blocks(cases: list[Case], method: str = "auto"):
    """Every case through the closed loop, a block of cases at a time: yields (the cases' indices,
    their signals) with the signals stacked, one contiguous row per case: t, r, z, v, y, u,
    active, ok, iterations, solve_time (NaN: the batch is not timed) and divk (the sample a run
    diverged at, −1 for none). `method` is auto (numba if installed), numba or numpy. Each block's
    arrays are its own, so a caller that reduces a block and lets it go holds little memory; r
    and solve_time may be read-only views (one reference shared by the block, NaN)."""
    kernel = compiled_kernel() if method in ("auto", "numba") else None
    if method == "numba" and kernel is None:
        raise ImportError("the numba kernel needs numba: pip install 'mpc-depth[fast]'")
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(cases):
        key = (len(c.inputs.noise), c.plant[4], c.inputs.state) if kernel is not None else _lockstep_key(c)
        groups.setdefault(key, []).append(i)
    for idx in groups.values():
        group = [cases[i] for i in idx]
        if kernel is not None:
            outs = _compiled_batch(kernel, group)
        else:
            outs = [_lockstep(group)]
        start = 0
        for Z, V, Y, U, ACT, OK, ITERS, DIVK in outs:
            members = idx[start:start + len(Z)]
            start += len(Z)
            n = Z.shape[1]
            first = cases[members[0]].inputs
            refs = [cases[i].inputs.reference for i in members]
            if all(ref is refs[0] for ref in refs):  # one reference (the cells of a sweep share it): not copied
                r = np.broadcast_to(refs[0][:n], Z.shape)
            else:
                r = np.array([ref[:n] for ref in refs])
            yield members, {"t": first.t, "r": r, "z": Z, "v": V, "y": Y, "u": U, "active": ACT, "ok": OK,
                            "iterations": ITERS, "solve_time": np.broadcast_to(np.nan, Z.shape), "divk": DIVK}


def run_cases(cases: list[Case], names: list[str] | None = None, method: str = "auto",
              raise_failures: bool = True) -> list[Trajectory]:
    """Every case through the closed loop (run_blocks), as trajectories.

    A failed box-QP step (its iteration limit) is handled by the case's on_failure policy; under
    `raise` it raises SolverFailedError naming the step, unless `raise_failures` is off (the
    trajectory then records the failure in `ok` and `status`, and the caller reports it)."""
    names = names or ["mpc"] * len(cases)
    result: list[Trajectory | None] = [None] * len(cases)
    for members, block in run_blocks(cases, method):
        for row, i in enumerate(members):
            result[i] = _trajectory(names[i], cases[i], block, row)
    if raise_failures:
        for case, traj in zip(cases, result):
            message = failure_message(case, traj.ok)
            if message:
                from mpc_depth.errors import SolverFailedError

                raise SolverFailedError(message)
    return result  # type: ignore[return-value]


def failure_message(case: Case, ok: np.ndarray) -> str | None:
    """What `on_failure: raise` reports for a run whose box-QP step failed (`ok`: the run's steps
    that did not), else None."""
    if case.on_failure != "raise" or ok.all():
        return None
    k = int(np.flatnonzero(~ok)[0])
    return f"the batch path's box QP failed at step {k} with status 'iteration_limit' (on_failure: raise)"


def diverged_at(case: Case, divk: int) -> float | None:
    """The time a run diverged at, from the sample run_blocks gives (None for −1)."""
    return None if divk < 0 else float(case.inputs.t[int(divk)])


def _trajectory(name, case, block: dict, row: int) -> Trajectory:
    # the drivers hand over contiguous rows: numpy's reductions (u @ u) sum a strided row in another
    # order, and the metrics must not depend on how many runs shared the batch
    ok = block["ok"][row]
    n = len(ok)
    if case.exact:
        status = ["optimal"] * n
        for k in np.flatnonzero(~ok):
            status[k] = "iteration_limit"
    else:
        status = ["solved"] * n
    divk = int(block["divk"][row])
    if divk >= 0:
        status[divk:] = ["diverged"] * (n - divk)
    return Trajectory(name=name, t=case.inputs.t, r=case.inputs.reference[:n], z=block["z"][row], v=block["v"][row],
                      y=block["y"][row], u=block["u"][row], solve_time=np.full(n, np.nan), ok=ok,
                      iterations=block["iterations"][row], active=block["active"][row], status=status,
                      diverged_at=diverged_at(case, divk))
