"""Many closed loops at once: the compiled kernel (numba, `kernel.block_loop`), each run with its
own gains, limits, plant and QP.

The compiled loop calls the pieces of `kernel` (the runaway check, the plant step, the state
increment, the first-move law, the failure policy and clipping, the box-QP step), which the
one-run path (`simulate.run_loop`) calls too, so the two paths are one closed loop; the tests hold
them equal on every sample. A run is either the closed form (u clipped; the `closed` back-end) or
the exact box-constrained QP (the `daqp`, `osqp` and `clarabel` back-ends all solve that QP; here
kernel.box_qp solves it, on the steps where the unconstrained plan leaves the box). What the batch
path does not implement, `unsupported_reason` names, and callers take the one-run path and say so.

numba is a dependency: the batch path is always the compiled kernel (the numpy lockstep that ran
without numba, a second copy of the loop, is retired).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from mpc_depth import kernel as core
from mpc_depth.control.solvers import EXACT_SOLVERS  # the back-ends that solve the box-constrained QP exactly
from mpc_depth.kernel import PLANT_HEAVE, PLANT_LINEAR, POLICY_CODES, STATE_CODES
from mpc_depth.loop.simulate import (
    LoopInputs,
    Trajectory,
    design_initial,
    increment_params,
    loop_inputs,
    recorded_states,
)
from mpc_depth.vehicle.build import design_from_key, design_key, plant_from_scenario

BATCH_STATES = ("true", "model", "measured")
# the fields the batch path implements; any other field of the plant, controller or scenario that is
# not at its default (one added later, say) sends the run to the one-run path (plant.kind python
# always does: its step is the user's Python)
PLANT_FIELDS = {
    "kind",
    "preset",
    "mass",
    "added_mass",
    "linear_damping",
    "quadratic_damping",
    "buoyancy",
    "uncertainty",
    "substeps",
    "a",
    "b",
    "c",
    "discrete",
    "states",
    "input",
}
# (the Kalman filter's settings matter only with state: kalman, which the state check refuses; the
# power model only feeds the metrics, computed afterwards from u)
CONTROLLER_FIELDS = {
    "alpha",
    "beta",
    "prediction_horizon",
    "control_horizon",
    "u_max",
    "u_min",
    "solver",
    "solver_options",
    "state",
    "reference_preview",
    "on_failure",
    "u_trim",
    "kalman_process_std",
    "kalman_measurement_std",
    "kalman_disturbance",
    "kalman_disturbance_std",
    "cost",  # electrical only with solver native (unsupported_reason)
    "gamma",
}
# grid fields whose values never decide whether the batch path runs a cell: numbers it takes as they are
NEUTRAL_FIELDS = frozenset(
    {f"controller.{n}" for n in CONTROLLER_FIELDS - {"solver", "solver_options", "state"}}
    | {f"plant.{n}" for n in PLANT_FIELDS - {"kind"}}  # kind python takes the one-run path
)
SCENARIO_FIELDS = {
    "name",
    "description",
    "duration",
    "sample_time",
    "plant",
    "initial",
    "reference",
    "noise",
    "seed",
    "controller",
    "compare",
    "baseline",
    "metrics",
    "power",
}


@functools.lru_cache(maxsize=32)
def _defaults(model_class: Any, known: frozenset) -> tuple:
    return tuple(
        (name, info.get_default(call_default_factory=True))
        for name, info in model_class.model_fields.items()
        if name not in known
    )


def _non_default(model, known: set[str]) -> list[str]:
    defaults = _defaults(type(model), frozenset(known))  # type: ignore[arg-type]  # a class is hashable
    return [name for name, default in defaults if getattr(model, name) != default]


def unsupported_reason(scenario, settings) -> str | None:
    """Why the batch path cannot run this variant, or None when it can."""
    if scenario.plant.kind == "python":
        return "plant.kind python (a Python plant steps one run at a time)"
    electrical = getattr(settings, "cost", "quadratic") == "electrical"
    if electrical and settings.solver != "native":
        return (
            f"controller.cost electrical on {settings.solver!r} (the batch path solves the electrical cost "
            "with the native back-end: controller.solver native)"
        )
    if settings.solver == "native":
        if not electrical:
            return "solver 'native' with the quadratic cost (native solves the electrical cost)"
        from mpc_depth.control.solvers.native import native_options
        from mpc_depth.errors import SolverOptionError

        try:
            native_options(dict(settings.solver_options), settings.control_horizon)
        except SolverOptionError as exc:  # the one-run path reports it in the row
            return str(exc)
    elif settings.solver in EXACT_SOLVERS:
        if settings.solver_options:
            return (
                f"controller.solver_options for {settings.solver} (the batch path solves the QP exactly, "
                "without a back-end's settings)"
            )
    elif settings.solver != "closed":
        return f"solver {settings.solver!r} (the batch path runs closed, daqp, osqp, clarabel and native)"
    if settings.state not in BATCH_STATES:
        return f"controller.state {settings.state!r}"
    if scenario.power.thruster.plant_effects:
        return "power.thruster.deadband or time_constant (the thrusters' dead band and lag step one run at a time)"
    extra = (
        [f"controller.{n}" for n in _non_default(settings, CONTROLLER_FIELDS)]
        + [f"plant.{n}" for n in _non_default(scenario.plant, PLANT_FIELDS)]
        + _non_default(scenario, SCENARIO_FIELDS)
    )
    if extra:
        return "fields the batch path does not implement: " + ", ".join(extra)
    return None


@dataclass(frozen=True)
class PlantNumbers:
    """The simulated plant's numbers, as the compiled loop takes them: its kind, and the heave
    numbers (kernel.RunParams.plant) or a linear plant's matrices (RunParams.plant_matrix)."""

    kind: int  # kernel.PLANT_HEAVE or PLANT_LINEAR
    heave: tuple  # mass (with uncertainty), d1, d2, sample time, sub-steps, force; () for linear
    matrix: tuple  # A_d (by rows), B_d, C; () for heave

    @property
    def substeps(self) -> int:
        return int(self.heave[4]) if self.kind == PLANT_HEAVE else 1


@dataclass(frozen=True)
class Case:
    """One closed loop as numbers: gains, limits, QP, plant, model, and its inputs."""

    gains: tuple  # first-move gains on Δx (n), y, u(k−1) − u_trim
    gain_R: np.ndarray  # p, on R(k+1) with reference preview
    u_max: float
    u_trim: float
    preview: bool
    exact: bool  # the box-constrained QP (else the clipped closed form)
    on_failure: str
    plan: Any  # qp.PlanForm for an exact case, else None
    increment: tuple  # the state increment's parameters (kernel's module docstring)
    plant: PlantNumbers
    x0: tuple  # the initial state
    recorded: tuple  # (index, name) of the plant's states recorded beside z and v (simulate.recorded_states)
    inputs: LoopInputs
    u_min: float | None = None  # the box's lower limit; None: −u_max
    power: tuple = ()  # the electrical cost on native (_power_numbers); () for none

    @property
    def lower(self) -> float:
        """u_min as a number (−u_max for a symmetric box)."""
        return -self.u_max if self.u_min is None else self.u_min

    @property
    def n_states(self) -> int:
        return len(self.x0)

    def key(self, reference: str, sigma: float, seed) -> tuple:
        """Equal keys: the same closed loop (given the reference spec, noise sigma and seed)."""
        i = self.inputs
        return (
            self.gains,
            self.gain_R.tobytes() if self.preview else b"",
            self.u_max,
            self.lower,
            self.u_trim,
            self.preview,
            self.exact,
            self.on_failure if self.exact else "",
            self.power,
            self.increment,
            self.plant,
            self.x0,
            i.state,
            i.z0,
            i.v0,
            len(i.noise),
            reference,
            sigma,
            str(seed),
        )


@functools.lru_cache(maxsize=256)
def _prediction(design: tuple, p, m):
    from mpc_depth.control.prediction import prediction_matrices

    model = design_from_key(design)
    return model, prediction_matrices(model, p, m)


# the controller numbers (gains, gain_R, increment parameters, plan form) by _numbers_key: the cells
# of a sweep that share them find them here, and a chunk's new ones are worked out together
# (prepare_numbers)
_NUMBERS: dict[tuple, tuple] = {}
NUMBERS_KEPT = 16_384


def _numbers_key(scenario, settings) -> tuple:
    return (
        design_key(scenario),
        settings.prediction_horizon,
        settings.control_horizon,
        settings.alpha,
        settings.beta,
        settings.solver in EXACT_SOLVERS,
    )


def prepare_numbers(pairs) -> None:
    """Work out the controller numbers of each (scenario, settings) not known yet: the QPs of one
    prediction in one stacked solve (qp.first_move_gains, qp.plan_forms), whose numbers for a QP
    do not depend on the others in its stack. make_case then finds them."""
    from mpc_depth.control.qp import PlanForm, first_move_gains, hessians, plan_forms, products

    missing: dict[tuple, dict] = {}
    for scenario, settings in pairs:
        key = _numbers_key(scenario, settings)
        if key not in _NUMBERS:
            missing.setdefault(key[:3], {})[key] = None
    if len(_NUMBERS) + sum(map(len, missing.values())) > NUMBERS_KEPT:
        _NUMBERS.clear()
    for prediction_key, wanted in missing.items():
        keys = list(wanted)
        model, pred = _prediction(*prediction_key)
        _, _, Q_x, q_y, Q_r, _ = products(pred)
        H, q_u = hessians(pred, [k[3] for k in keys], [k[4] for k in keys])
        x, y, u, R = first_move_gains(H, Q_x, q_y, q_u, Q_r)
        exact = [i for i, k in enumerate(keys) if k[5]]
        G, D, D_R = plan_forms(H[exact], Q_x, q_y, q_u[exact], Q_r) if exact else (None, None, None)
        plans = dict(zip(exact, range(len(exact))))
        increment = increment_params(model)
        for i, (key, xi, yi, ui) in enumerate(zip(keys, x.tolist(), y.tolist(), u.tolist())):
            j = plans.get(i)
            plan = None if j is None else PlanForm(G=G[j], D=D[j], D_R=D_R[j])
            _NUMBERS[key] = ((*xi, yi, ui), R[i], increment, plan, model)


def _plant_numbers(scenario) -> tuple[PlantNumbers, Any]:
    """The plant's numbers and the plant (vehicle.build), kept for the next cases of the same plant."""
    p = scenario.plant
    if p.kind == "heave":
        key: tuple = (p.effective_mass, p.linear_damping, p.quadratic_damping, p.buoyancy, p.uncertainty, p.substeps)
    else:
        key = (design_key(scenario), p.uncertainty)
    key += (scenario.sample_time,)
    hit = _PLANTS.get(key)
    if hit is None:
        if len(_PLANTS) > NUMBERS_KEPT:
            _PLANTS.clear()
        plant = plant_from_scenario(scenario)
        if plant.kind == PLANT_HEAVE:
            hit = PlantNumbers(PLANT_HEAVE, plant.numbers(), ()), plant
        else:
            hit = PlantNumbers(PLANT_LINEAR, (), plant.matrix), plant
        _PLANTS[key] = hit
    return hit


_PLANTS: dict[tuple, tuple] = {}


def make_case(scenario, settings, seed=None) -> Case:
    key = _numbers_key(scenario, settings)
    if key not in _NUMBERS:
        prepare_numbers([(scenario, settings)])
    gains, gain_R, increment, plan, model = _NUMBERS[key]
    numbers, plant = _plant_numbers(scenario)
    inputs = loop_inputs(scenario, settings.state, settings.prediction_horizon, seed)
    return Case(
        gains=gains,
        gain_R=gain_R,
        u_max=float(settings.u_max),
        u_min=None if getattr(settings, "u_min", None) is None else float(settings.u_min),
        u_trim=float(settings.u_trim),
        preview=bool(settings.reference_preview),
        exact=key[5],
        on_failure=settings.on_failure,
        plan=plan,
        increment=increment,
        plant=numbers,
        x0=design_initial(model, plant, plant.initial(inputs.z0, inputs.v0)),
        recorded=recorded_states(plant),
        inputs=inputs,
        power=_power_numbers(scenario, settings) if settings.solver == "native" else (),
    )


def _power_numbers(scenario, settings) -> tuple:
    """The electrical cost's numbers as the native back-end takes them: (w, 1/ρ, exponent, tol,
    max_iter, vertices, slopes). For momentum theory and the power law cost.build_electrical's w,
    the reverse coefficient, the exponent and no envelope; for a table map cost.build_envelope's
    w = γ·Tc and its envelope's vertices and slopes (1/ρ and the exponent not read)."""
    from mpc_depth.control.controller import cost_kwargs
    from mpc_depth.control.solvers.native import native_options

    kw = cost_kwargs(settings, scenario.power)
    max_iter, tol = native_options(dict(settings.solver_options), settings.control_horizon)
    if "thruster_map" in kw:
        env = kw["thruster_map"].envelope()
        weight = float(kw["gamma"]) * float(scenario.sample_time)
        return (weight, 1.0, 1.5, tol, max_iter, tuple(env.vertices[:, 0]), tuple(env.slope))
    weight = float(kw["gamma"]) * float(scenario.sample_time) * float(kw["power_coefficient"])
    reverse = float(kw.get("reverse_efficiency_ratio", 1.0))
    return (weight, 1.0 / reverse, float(kw.get("power_exponent", 1.5)), tol, max_iter, (), ())


# ---------------------------------------------------------------------------------------------
# the compiled driver: kernel.block_loop through numba


@functools.lru_cache(maxsize=1)
def compiled_kernel():
    """The compiled batch by state kind: kernel's kernel_true, kernel_model and kernel_measured
    compiled by numba (kernel.compiled: their pieces registered as jitable, so the compiled loop
    calls the same functions the Python path calls). numba is imported there, not with the package."""
    try:
        return {kind: core.compiled(name) for kind, name in core.KERNELS.items()}
    except ImportError as exc:  # a dependency, so a broken install: say so, not a traceback
        from mpc_depth.errors import MissingDependencyError

        raise MissingDependencyError(
            f"the batch path needs numba, which cannot be imported ({exc}): reinstall mpc-depth "
            "(pip install --force-reinstall numba), or run the sweep with --no-fast (one run at a time)"
        ) from None


def _plan_arrays(cases: list[Case]) -> dict:
    """The runs' preview gains and plan forms, zero-padded to the largest horizons."""
    N = len(cases)
    p = max(len(c.gain_R) for c in cases)
    exact = [c for c in cases if c.exact]
    M = max((c.plan.G.shape[0] for c in exact), default=1)
    preview_exact = any(c.preview for c in exact)
    K = max((len(c.power[6]) for c in exact if c.power), default=0)
    a = dict(
        preview_gains=np.zeros((N, p)),
        plan_size=np.zeros(N, dtype=np.int64),
        plan_state=np.zeros((N, M, cases[0].n_states + 2)),
        plan_preview=np.zeros((N, M, p if preview_exact else 1)),
        plan_hessian=np.zeros((N, M, M)),
        max_iter=np.zeros(N, dtype=np.int64),
        electrical=np.zeros(N, dtype=np.bool_),
        power_weight=np.zeros(N),
        power_reverse=np.ones(N),
        power_exponent=np.full(N, 1.5),
        power_tol=np.zeros(N),
        power_segments=np.zeros(N, dtype=np.int64),
        power_vertices=np.zeros((N, K + 1)),
        power_slopes=np.zeros((N, max(K, 1))),
    )
    for i, c in enumerate(cases):
        a["preview_gains"][i, : len(c.gain_R)] = c.gain_R
        if c.exact:
            m, pc = c.plan.D_R.shape
            a["plan_size"][i] = m
            a["max_iter"][i] = core.qp_max_iter(m)
            if c.power:
                a["electrical"][i] = True
                a["power_weight"][i], a["power_reverse"][i], a["power_exponent"][i], a["power_tol"][i] = c.power[:4]
                a["max_iter"][i] = c.power[4]
                vertices, slopes = c.power[5], c.power[6]
                a["power_segments"][i] = len(slopes)
                a["power_vertices"][i, : len(vertices)] = vertices
                a["power_slopes"][i, : len(slopes)] = slopes
            a["plan_state"][i, :m] = c.plan.D
            a["plan_hessian"][i, :m, :m] = c.plan.G
            if c.preview:
                a["plan_preview"][i, :m, :pc] = c.plan.D_R
    return a


def _stack(cases: list[Case]) -> core.RunParams:
    """The kernel's per-run parameters (`kernel.RunParams`)."""
    return core.RunParams(
        gains=np.array([c.gains for c in cases]),
        preview=np.array([c.preview for c in cases]),
        u_min=np.array([c.lower for c in cases]),
        u_max=np.array([c.u_max for c in cases]),
        u_trim=np.array([c.u_trim for c in cases]),
        exact=np.array([c.exact for c in cases]),
        policy=np.array([POLICY_CODES[c.on_failure] for c in cases], dtype=np.int64),
        increment=np.array([c.increment for c in cases]),
        plant_kind=np.array([c.plant.kind for c in cases], dtype=np.int64),
        plant=np.array([c.plant.heave or (0.0,) * 6 for c in cases], dtype=float),
        plant_matrix=np.array([c.plant.matrix for c in cases], dtype=float).reshape(len(cases), -1),
        x0=np.array([c.x0 for c in cases], dtype=float),
        **_plan_arrays(cases),
    )


def _signals(block: list[Case], n: int, p: int) -> core.Signals:
    N = len(block)
    reference = np.zeros((N, n + p + 1))
    for i, c in enumerate(block):
        m = min(len(c.inputs.reference), n + p + 1)
        reference[i, :m] = c.inputs.reference[:m]
    return core.Signals(reference=reference, noise=np.array([c.inputs.noise for c in block]))


def _outputs(N: int, n: int, states: int) -> core.Outputs:
    return core.Outputs(
        z=np.empty((N, n)),
        v=np.empty((N, n)),
        y=np.empty((N, n)),
        u=np.empty((N, n)),
        active=np.empty((N, n), dtype=np.bool_),
        ok=np.empty((N, n), dtype=np.bool_),
        iterations=np.empty((N, n), dtype=np.int64),
        exits=np.empty((N, n), dtype=np.int64),
        diverged=np.empty(N, dtype=np.int64),
        states=np.empty((N, n, states)),
    )


def _compiled_batch(kernel, cases: list[Case], states: bool = True):
    """The runs of one length, sub-step count and state kind through the compiled loop, BLOCK runs
    per call: yields each block's outputs (`kernel.Outputs`, a contiguous row per run) as it is
    computed, so that a caller done with a block lets it go before the next is made, and the
    allocator hands the next the same memory, still in the cache (holding every block's outputs at
    once cost about as much as the loop itself, in fresh pages)."""
    n = len(cases[0].inputs.noise)
    entry = kernel[STATE_CODES[cases[0].inputs.state]]
    for s in range(0, len(cases), core.BLOCK):
        block = cases[s : s + core.BLOCK]
        params = _stack(block)
        nx = block[0].n_states
        out = _outputs(len(block), n, nx if states and block[0].plant.kind == PLANT_LINEAR else 0)
        entry(
            params,
            _signals(block, n, params.preview_gains.shape[1]),
            out,
            core.scratch(len(block), nx, params.plan_hessian.shape[1]),
            (0.0,) * nx,  # the state count as a type: the kernel is compiled for it (block_loop)
        )
        yield out


def run_blocks(cases: list[Case], method: str = "auto", states: bool = False):
    """Every case through the closed loop, a block of cases at a time: yields (the cases' indices,
    their signals) with the signals stacked, one contiguous row per case: t, r, z, v, y, u,
    active, ok, iterations, solve_time (NaN: the batch is not timed) and divk (the sample a run
    diverged at, −1 for none). `method` is auto or numba, both the compiled kernel (numpy, the
    retired lockstep, is refused). Each block's arrays are its own, so a caller that reduces a
    block and lets it go holds little memory; r and solve_time may be read-only views (one
    reference shared by the block, NaN). With `states`, a linear plant's states too (`states`,
    runs × samples × n; else runs × samples × 0: a sweep's metrics do not read them)."""
    if method not in ("auto", "numba"):
        raise ValueError(f"expected method auto | numba (the numpy lockstep is retired), found {method!r}")
    kernel = compiled_kernel()
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(cases):
        group = (len(c.inputs.noise), c.plant.kind, c.plant.substeps, c.n_states, c.inputs.state)
        groups.setdefault(group, []).append(i)
    for idx in groups.values():
        start = 0
        for out in _compiled_batch(kernel, [cases[i] for i in idx], states):
            members = idx[start : start + len(out.z)]
            start += len(out.z)
            yield members, _block_signals(cases, members, out)


def _block_signals(cases: list[Case], members: list[int], out: core.Outputs) -> dict:
    Z = out.z
    n = Z.shape[1]
    refs = [cases[i].inputs.reference for i in members]
    if all(ref is refs[0] for ref in refs):  # one reference (the cells of a sweep share it): not copied
        r = np.broadcast_to(refs[0][:n], Z.shape)
    else:
        r = np.array([ref[:n] for ref in refs])
    return {
        "t": cases[members[0]].inputs.t,
        "r": r,
        "z": Z,
        "v": out.v,
        "y": out.y,
        "u": out.u,
        "active": out.active,
        "ok": out.ok,
        "iterations": out.iterations,
        "exits": out.exits,
        "solve_time": np.broadcast_to(np.nan, Z.shape),
        "divk": out.diverged,
        "states": out.states,
    }


def run_cases(
    cases: list[Case], names: list[str] | None = None, method: str = "auto", raise_failures: bool = True
) -> list[Trajectory]:
    """Every case through the closed loop (run_blocks), as trajectories.

    A failed box-QP step (its iteration limit) is handled by the case's on_failure policy; under
    `raise` it raises SolverFailedError naming the step, unless `raise_failures` is off (the
    trajectory then records the failure in `ok` and `status`, and the caller reports it)."""
    names = names or ["mpc"] * len(cases)
    result: list[Trajectory | None] = [None] * len(cases)
    for members, block in run_blocks(cases, method, states=True):
        for row, i in enumerate(members):
            result[i] = _trajectory(names[i], cases[i], block, row)
    trajectories = cast(list[Trajectory], result)  # every slot is filled: run_blocks yields each case once
    if raise_failures:
        for case, traj in zip(cases, trajectories):
            message = failure_message(case, traj.ok, traj.status)
            if message:
                from mpc_depth.errors import SolverFailedError

                raise SolverFailedError(message)
    return trajectories


def failure_message(case: Case, ok: np.ndarray, status=None) -> str | None:
    """What `on_failure: raise` reports for a run whose QP step failed (`ok`: the run's steps
    that did not; `status`, the steps' statuses or exit codes), else None."""
    if case.on_failure != "raise" or ok.all():
        return None
    k = int(np.flatnonzero(~ok)[0])
    what = "electrical step (native)" if case.power else "box QP"
    name = "iteration_limit" if status is None else status[k]
    if not isinstance(name, str):  # an exit code (the batch's `exits`)
        name = core.QP_STATUS[int(name)]
    return f"the batch path's {what} failed at step {k} with status {name!r} (on_failure: raise)"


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
        exits = block["exits"][row]
        for k in np.flatnonzero(~ok):
            status[k] = core.QP_STATUS[int(exits[k])]
    else:
        status = ["solved"] * n
    divk = int(block["divk"][row])
    if divk >= 0:
        status[divk:] = ["diverged"] * (n - divk)
    extras = {}
    X = block["states"][row]
    if X.shape[1]:  # a linear plant: its states besides the depth and its rate, by name
        extras = {name: X[:, j].copy() for j, name in case.recorded}
    return Trajectory(
        name=name,
        t=case.inputs.t,
        r=case.inputs.reference[:n],
        z=block["z"][row],
        v=block["v"][row],
        y=block["y"][row],
        u=block["u"][row],
        solve_time=np.full(n, np.nan),
        ok=ok,
        iterations=block["iterations"][row],
        active=block["active"][row],
        status=status,
        extras=extras,
        diverged_at=diverged_at(case, divk),
    )
