"""The controller to export, as numbers: one variant of a scenario, refused when the C cannot be it.

`controller_spec` builds the variant's `EnergyMPC` (control/controller.py) and takes every number the
C needs from it, so the C's constant data and the Python controller it is checked against are the
same matrices: the first-move gains of eq. 23 (g_x, g_y, g_u, and g_R with reference preview), the
QP in the plan's cumulative increments (qp.plan_form: G, D, D_R), the state increment's parameters
(kernel.py's module docstring: the design model's A, B, C, the Kalman gains) and the initial state.

What the C covers: the closed form with clipping (`closed`) and the exact box-constrained QP (the
back-ends that solve it exactly, `daqp` and `clarabel`, whose answer the kernel's active-set
`box_qp` gives too); every state source (true, model, measured, kalman); any design model; u_trim;
the input box as separate u_min and u_max. What it does not: `osqp` (an answer to a tolerance, not
the QP's), `qpsolvers:NAME` and `scs`, back-end options (they tune a solver the C does not have),
and the electrical cost (its compiled solver is not written yet). Each is refused with an
ArgumentError (exit 2) that names the field and what to do.

`KernelController` is the exported controller in Python: the kernel's pieces on the spec's numbers
(first_move, box_qp_step, applied_input), one sample at a time, as the compiled batch runs them.
It is the reference the C is checked against for the box QP (for the closed form the reference is
EnergyMPC itself), and it runs every state kind (the batch runs three).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field

import numpy as np

from mpc_depth import kernel as core
from mpc_depth.control.controller import EnergyMPC, StepResult
from mpc_depth.errors import ArgumentError
from mpc_depth.loop.simulate import design_initial, increment_params
from mpc_depth.vehicle.build import design_from_scenario, plant_from_scenario

EXACT_EXPORTED = ("daqp", "clarabel")  # back-ends whose QP the C's box QP solves exactly
PRECISIONS = ("double", "float")
ON_CAP = ("fallback", "hold")  # what the C applies when the box QP reaches its iteration cap
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int "
    "long register restrict return short signed sizeof static struct switch typedef union unsigned void "
    "volatile while _Bool _Complex _Imaginary main".split()
)
PREFIX_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,30}")  # (a leading _ is the C library's)
MAX_ITER_CAP = 2**31 - 1  # the C's iteration counter is an int32_t
# <prefix>.h beside the C's #include <...>: a standard header's name would shadow it (CMake puts the
# folder on the include path)
C_HEADERS = frozenset(
    "assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal stdalign stdarg "
    "stdatomic stdbool stddef stdint stdio stdlib stdnoreturn string tgmath threads time uchar wchar wctype".split()
)
# the library's CMake target is named <prefix>: names CMake keeps for its own targets (any case)
CMAKE_RESERVED = frozenset(
    "all all_build clean depend edit_cache help install list_install_components package package_source "
    "preinstall rebuild_cache run_tests test zero_check".split()
)


@dataclass(frozen=True)
class ControllerSpec:
    """Every number of one exported controller (the module docstring), and where it came from."""

    scenario: str  # the scenario's name
    source: str  # its file (or "<scenario>")
    variant: str
    fingerprint: str  # sha256 of the scenario's resolved settings and the variant, first 16 hex digits
    state: str  # true | model | measured | kalman
    states: tuple[str, ...]  # the design model's state names
    input: str  # thrust (N) | fin (rad)
    sample_time: float
    gains: tuple[float, ...]  # g_x (n), g_y, g_u of eq. 23
    preview: bool
    preview_gains: tuple[float, ...]  # g_R (p), with preview
    prediction_horizon: int
    u_min: float
    u_max: float
    u_trim: float
    exact: bool  # the box QP (else the clipped closed form)
    solver: str
    plan_hessian: np.ndarray = field(repr=False)  # G, m × m (exact)
    plan_state: np.ndarray = field(repr=False)  # D, m × (n + 2)
    plan_preview: np.ndarray = field(repr=False)  # D_R, m × p
    increment: tuple[float, ...] = ()  # the state increment's parameters (kernel's module docstring)
    x0: tuple[float, ...] = ()  # the design model's state before sample 0
    design: tuple = ()  # (A_d, B_d, C) of the design model, for the example's plant
    on_cap: str = "fallback"
    max_iter: int = 0  # the box QP's iteration cap (0 for the closed form)
    precision: str = "double"
    prefix: str = "depth_mpc"

    @property
    def n(self) -> int:
        return len(self.x0)

    @property
    def plan_size(self) -> int:
        """m, the plan's moves the box QP solves for (0 for the closed form)."""
        return self.plan_hessian.shape[0] if self.exact else 0

    @property
    def measured_size(self) -> int:
        """Numbers in the step's y: the measured depth, and for `state: true` the vehicle's n states."""
        return 1 + (self.n if self.state == "true" else 0)

    @property
    def reference_size(self) -> int:
        """Numbers in the step's r: r(k), or R(k+1) … R(k+p) with reference preview."""
        return self.prediction_horizon if self.preview else 1

    @property
    def policy(self) -> int:
        """The kernel's failure policy code of `on_cap`."""
        return core.POLICY_CODES[self.on_cap]


def choose_variant(scenario, variant: str | None) -> str:
    """The variant named, else the last that is not the baseline (the baseline when alone), as tune
    and sweep choose; ArgumentError naming the variants for an unknown name."""
    names = list(scenario.compare)
    if variant is None:
        others = [n for n in names if n != scenario.baseline_name]
        return others[-1] if others else scenario.baseline_name
    if not isinstance(variant, str) or variant not in names:
        raise ArgumentError(
            f"variant: {variant!r} is not a variant of {scenario.source or scenario.name}; variants: {', '.join(names)}"
        )
    return variant


def check_prefix(prefix) -> str:
    """A C identifier of at most 31 characters that is not a keyword, not a standard header's name
    (<prefix>.h would shadow it) and not a target name CMake reserves: the names' prefix."""
    if not isinstance(prefix, str) or not PREFIX_PATTERN.fullmatch(prefix) or prefix in C_KEYWORDS:
        raise ArgumentError(
            f"prefix: expected a C identifier (a letter, then letters, digits or _; at most 31; not a C keyword), found {prefix!r}"
        )
    if prefix.lower() in C_HEADERS:
        raise ArgumentError(
            f"prefix: {prefix!r} names a standard C header ({prefix}.h would shadow <{prefix.lower()}.h> "
            "in the build); choose another prefix"
        )
    if prefix.lower() in CMAKE_RESERVED:
        raise ArgumentError(
            f"prefix: {prefix!r} is a target name CMake reserves (the library's target is named after the "
            "prefix); choose another prefix"
        )
    return prefix


_DEFINED = re.compile(r"^\s*#define\s+(\w+)|^static\b[^=;{(]*?\b(\w+)\s*[\[(]", re.MULTILINE)


def check_names(prefix: str, files: dict[str, str]) -> None:
    """Refuse a prefix whose public names (<prefix>_step, <PREFIX>_ITERATION_LIMIT, …) are names the
    C files define for themselves (a static function, a macro): the C would not compile, or a
    macro would change the meaning of a status."""
    public = set(re.findall(rf"\b(?:{prefix}|{prefix.upper()})_\w+", files[f"{prefix}.h"]))
    for name in (f"{prefix}.c", "main.c"):
        own = {a or b for a, b in _DEFINED.findall(files[name])} - {f"{prefix.upper()}_H"}
        clash = sorted(public & own)
        if clash:
            raise ArgumentError(
                f"prefix: {prefix!r} makes the public name {clash[0]}, which {name} defines for itself; "
                "choose another prefix"
            )


def check_exportable(where: str, settings) -> None:
    """Refuse a variant the C cannot be (the module docstring), naming the field."""
    if settings.cost == "electrical" and settings.gamma > 0:
        raise ArgumentError(
            f"{where}.cost: electrical cannot be exported yet: the C holds the quadratic cost's controllers "
            "(the closed form and the box QP), and the electrical cost's compiled solver is not written; "
            "export a variant with the quadratic cost (--variant NAME, or cost: quadratic)"
        )
    solver = settings.solver
    if solver != "closed" and solver not in EXACT_EXPORTED:
        why = (
            "OSQP answers to a tolerance, not the QP's exact solution"
            if solver == "osqp"
            else "a qpsolvers back-end is a library the C does not have"
            if solver.startswith("qpsolvers:")
            else f"{solver} is not a box-QP solver the C has"
        )
        raise ArgumentError(
            f"{where}.solver: {solver!r} cannot be exported ({why}); the C runs the closed form (closed) or the "
            f"exact box QP ({', '.join(EXACT_EXPORTED)}): --set controller.solver=daqp exports the same QP, solved exactly"
        )
    if settings.solver_options:
        raise ArgumentError(
            f"{where}.solver_options: {', '.join(map(str, settings.solver_options))} tune the {solver} back-end, which "
            "the C does not have (it solves the box QP exactly with its own active-set method); remove them to export"
        )


def check_request(scenario, variant, precision: str, prefix, on_cap) -> str:
    """Every refusal that needs no computing, before any (the variant's back-end and cost, the
    precision, the prefix, on_cap): the variant's name."""
    if precision not in PRECISIONS:
        raise ArgumentError(f"precision: expected {' | '.join(PRECISIONS)}, found {precision!r}")
    check_prefix(prefix)
    if on_cap is not None and on_cap not in ON_CAP:
        raise ArgumentError(f"on_cap: expected {' | '.join(ON_CAP)}, found {on_cap!r}")
    name = choose_variant(scenario, variant)
    check_exportable(f"compare.{name}" if scenario.compare[name] else "controller", scenario.variant(name))
    return name


def scenario_fingerprint(scenario, variant: str) -> str:
    """The scenario's resolved settings and the variant, hashed: the same scenario, the same text."""
    blob = json.dumps({"scenario": scenario.to_dict(), "variant": variant}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def controller_spec(
    scenario,
    variant: str | None = None,
    *,
    precision: str = "double",
    prefix: str = "depth_mpc",
    on_cap: str | None = None,
    max_iter: int | None = None,
) -> tuple[ControllerSpec, EnergyMPC]:
    """The variant's numbers (`ControllerSpec`) and its Python controller, after the refusals.
    `on_cap` defaults to the variant's on_failure (raise: fallback, with the status saying so);
    `max_iter` to kernel.qp_max_iter(m) (the export's iteration bound replaces it)."""
    name = check_request(scenario, variant, precision, prefix, on_cap)
    settings = scenario.variant(name)
    if on_cap is None:
        on_cap = "hold" if settings.on_failure == "hold" else "fallback"
    model = design_from_scenario(scenario)
    mpc = EnergyMPC.from_settings(model, settings, power=scenario.power)
    exact = settings.solver != "closed"
    plan = None
    if exact:
        from mpc_depth.control.qp import plan_form

        plan = plan_form(mpc.qp)
    m = plan.G.shape[0] if plan is not None else 0
    if max_iter is None:
        max_iter = core.qp_max_iter(m) if exact else 0
    elif not exact:  # a setting that would change nothing: the closed form does not iterate
        raise ArgumentError(
            f"max_iter: variant {name!r} solves with the closed form, which has no iterations to cap; leave "
            "--max-iter out, or export a variant on the box QP (controller.solver: daqp)"
        )
    elif isinstance(max_iter, bool) or not isinstance(max_iter, int) or not 1 <= max_iter <= MAX_ITER_CAP:
        raise ArgumentError(
            f"max_iter: expected a whole number from 1 to {MAX_ITER_CAP:,} (the C counts iterations in an "
            f"int32_t), found {max_iter!r}"
        )
    plant = plant_from_scenario(scenario)
    x0 = design_initial(model, plant, plant.initial(float(scenario.initial.depth), float(scenario.initial.velocity)))
    u_max = float(settings.u_max)
    u_min = float(settings.lower)  # the box's lower limit: u_min, or −u_max for a symmetric box
    empty = np.zeros((0, 0))
    spec = ControllerSpec(
        scenario=scenario.name,
        source=str(scenario.source or "<scenario>"),
        variant=name,
        fingerprint=scenario_fingerprint(scenario, name),
        state=settings.state,
        states=tuple(model.states),
        input=model.input,
        sample_time=float(model.sample_time),
        gains=tuple(float(g) for g in mpc._g),
        preview=bool(settings.reference_preview),
        preview_gains=tuple(float(g) for g in mpc._gR),
        prediction_horizon=int(settings.prediction_horizon),
        u_min=u_min,
        u_max=u_max,
        u_trim=float(mpc.u_trim),
        exact=exact,
        solver=settings.solver,
        plan_hessian=plan.G if plan is not None else empty,
        plan_state=plan.D if plan is not None else empty,
        plan_preview=plan.D_R if plan is not None else empty,
        increment=increment_params(model, mpc.estimator if settings.state == "kalman" else None),
        x0=tuple(float(v) for v in x0),
        design=(model.A.copy(), model.B.ravel().copy(), model.C.ravel().copy()),
        on_cap=on_cap,
        max_iter=int(max_iter),
        precision=precision,
        prefix=prefix,
    )
    return spec, mpc


def with_cap(spec: ControllerSpec, max_iter: int) -> ControllerSpec:
    """The spec with another iteration cap."""
    from dataclasses import replace

    return replace(spec, max_iter=int(max_iter))


class KernelController:
    """The exported controller in Python (the module docstring), with EnergyMPC's interface as
    simulate.run_loop calls it: `step(k, dx, y, reference, u_prev)` on the state increment the loop
    computed (kernel.state_increment), returning a StepResult."""

    def __init__(self, spec: ControllerSpec, mpc: EnergyMPC) -> None:
        self.spec = spec
        self.model = mpc.model
        self.estimator = mpc.estimator
        self.reference_preview = spec.preview
        self.horizon = mpc.horizon
        m = spec.plan_size
        self._n = spec.n
        self._g = list(spec.gains)
        self._gR = list(spec.preview_gains)
        self._G = np.ascontiguousarray(spec.plan_hessian)
        self._D = spec.plan_state.tolist()
        self._DR = spec.plan_preview.tolist()
        self._W = np.zeros(m, dtype=np.int64)
        self._x = np.zeros(m)
        self._dstar = np.zeros(m)
        self._work = np.zeros(core.qp_work_size(m))
        self._free = np.zeros(m, dtype=np.int64)

    def step(self, k: int, dx, y: float, reference, u_prev: float) -> StepResult:
        s = self.spec
        n = self._n
        if s.preview:
            acc = 0.0
            for j, g in enumerate(self._gR):
                acc += g * float(reference[j])
            ey = y
        else:
            acc = 0.0
            ey = y - reference
        u_closed = core.first_move(n, self._g, dx, ey, acc, u_prev, s.u_trim)
        u, ok, iters = u_closed, True, 0
        if s.exact:
            ut = u_prev - s.u_trim
            for r, row in enumerate(self._D):
                t = row[0] * dx[0]
                for j in range(1, n):
                    t += row[j] * dx[j]
                t = t + row[n] * ey + row[n + 1] * ut
                if s.preview:
                    for j, d in enumerate(self._DR[r]):
                        t += d * float(reference[j])
                self._dstar[r] = t
            exit_, iters = core.box_qp_step(
                self._G,
                self._dstar,
                s.u_min - u_prev,
                s.u_max - u_prev,
                self._W,
                self._x,
                self._work,
                self._free,
                s.max_iter,
            )
            if exit_ == core.QP_SOLVED:
                u = u_prev + float(self._x[0])
            ok = exit_ != core.QP_ITERATION_LIMIT
        u, clipped = core.applied_input(ok, s.policy, u, u_prev, u_closed, s.u_min, s.u_max)
        active = (
            core.plan_active(self._x, u_prev, s.u_min, s.u_max) if s.exact and ok else clipped
        )  # as the batch records it
        return StepResult(float(u), 0.0, bool(ok), int(iters), bool(active), "optimal" if ok else "iteration_limit")


FLOAT_MAX = float(np.finfo(np.float32).max)  # the largest `float` constant the C may hold


def finite_spec(spec: ControllerSpec) -> None:
    """Every number of the spec finite (a design model that overflowed is refused, not written),
    and with --precision float within float's range (a larger constant does not compile)."""
    values = [*spec.gains, *spec.preview_gains, *spec.increment, *spec.x0, spec.u_min, spec.u_max, spec.u_trim]
    values.append(spec.sample_time)
    arrays = [spec.plan_hessian, spec.plan_state, spec.plan_preview, *spec.design]
    if not all(math.isfinite(v) for v in values) or not all(np.isfinite(a).all() for a in arrays):
        raise ArgumentError(f"{spec.source}: the controller's numbers are not all finite; it cannot be exported")
    if spec.precision == "float":
        largest = max([abs(v) for v in values] + [float(np.abs(a).max()) for a in arrays if a.size])
        if largest > FLOAT_MAX:
            raise ArgumentError(
                f"{spec.source}: precision float: a number of the controller ({largest:.6g}) is beyond float's range "
                f"(±{FLOAT_MAX:.6g}); export it in double (--precision double) or with the vehicle's physical values"
            )
