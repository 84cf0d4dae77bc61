"""EnergyMPC: one controller variant, from its settings to u(k) at every sample.

The QP (H, the pieces of q, the bounds) is built once in the constructor and the back-end set up
once; `step` only forms the new linear term and bounds. The closed form takes a fast path: its
first move is a precomputed gain applied to a handful of floats.

Saturation: the applied input is always clipped to the box [u_min, u_max] (u_min = −u_max unless
the box is asymmetric). Failure policy when a QP back-end does
not solve: `fallback` applies the clipped closed form, `hold` keeps u(k−1), `raise` stops with
`SolverFailedError`. A NaN never reaches the plant. The policy and the clipping are
`kernel.applied_input`, which the compiled batch applies too.

With `u_trim` the energy term is β‖U − u_trim‖² (qp.py); with `state: kalman` the controller owns
its Kalman filter (`estimator`), which the closed loop (simulate.py) runs on the noisy depth.

With `cost: electrical` the cost gains γ·Tc·Σ P(u) (cost.py): the step is a power-cone program,
solved by a conic back-end (clarabel or scs) set up once, or by the kernel's compiled solver
(`native`, the batch path's: `_native_step`); `electrical` holds the problem. With
γ = 0 on a back-end without cones it is the quadratic cost's QP.
"""

from __future__ import annotations

import math
from itertools import accumulate
from time import perf_counter
from typing import Any, NamedTuple

import numpy as np

from mpc_depth.control.prediction import prediction_matrices
from mpc_depth.control.qp import EnergyQP, build_qp
from mpc_depth.control.solvers import REGISTRY, make_backend
from mpc_depth.errors import SolverFailedError
from mpc_depth.kernel import (
    POLICY_CODES,
    QP_STATUS,
    applied_input,
    clip_input,
    first_move,
    move_increment,
    plan_active,
)
from mpc_depth.vehicle.model import DiscreteModel


class StepResult(NamedTuple):  # a tuple: made at every sample, so cheaper than a dataclass
    u: float
    solve_time: float  # s
    ok: bool  # the back-end solved (the closed form always does)
    iterations: int
    active: bool  # a bound was active: the clipped first move (closed) or the plan touching the box (QP)
    status: str


class EnergyMPC:
    """Velocity-form MPC with the quadratic energy term β‖U − u_trim‖² (Γ_y = I, Γ_u = αI, Θ = βI)."""

    def __init__(
        self,
        model: DiscreteModel,
        *,
        alpha: float,
        beta: float,
        prediction_horizon: int,
        control_horizon: int,
        u_max: float,
        u_min: float | None = None,
        solver: str = "closed",
        solver_options: dict | None = None,
        reference_preview: bool = False,
        on_failure: str = "fallback",
        u_trim: float = 0.0,
        estimator=None,
        cost: str = "quadratic",
        gamma: float = 0.0,
        power_coefficient: float | None = None,
        reverse_efficiency_ratio: float = 1.0,
        power_exponent: float = 1.5,
        thruster_map=None,
    ) -> None:
        if on_failure not in ("fallback", "hold", "raise"):
            raise ValueError(f"expected on_failure fallback | hold | raise, found {on_failure!r}")
        if isinstance(u_trim, str) or not math.isfinite(u_trim):
            raise ValueError(
                f"expected u_trim as a finite number of newtons, found {u_trim!r} "
                "(`auto` is resolved by Scenario.variants())"
            )
        self.model = model
        self.prediction = prediction_matrices(model, prediction_horizon, control_horizon)
        if u_min is not None and not (math.isfinite(u_min) and u_min < u_max):
            raise ValueError(f"expected u_min a finite number below u_max ({u_max!r}), found {u_min!r}")
        self.qp: EnergyQP = build_qp(self.prediction, alpha, beta, u_max, u_trim, u_min)
        self.u_trim = float(u_trim)
        self.estimator = estimator  # estimator.KalmanFilter for `state: kalman`, else None
        self.u_max = float(u_max)
        self.u_min = self.qp.lower  # −u_max for a symmetric box
        self.solver = solver
        self.reference_preview = bool(reference_preview)
        self.on_failure = on_failure
        self._policy = POLICY_CODES[on_failure]
        gain = self.qp.first_move_gain()
        # (g_x of the n states, g_y, g_u): the kernel's first_move takes them as one sequence
        self._g = [float(g) for g in gain.state_gain] + [float(gain.error_gain), float(gain.input_gain)]
        self._n = model.n_states
        self._gR = gain.preview_gain
        self.electrical: Any = None  # cost.ElectricalProblem (power cones) or EnvelopeProblem (a table map)
        self.backend: Any = None  # the step's back-end, set up below
        if cost not in ("quadratic", "electrical"):
            raise ValueError(f"expected cost quadratic | electrical, found {cost!r}")
        cones = solver in REGISTRY and REGISTRY[solver].cones
        table = thruster_map is not None and thruster_map.model == "table"
        if solver == "native" and cost != "electrical":
            from mpc_depth.errors import BackendCapabilityError

            raise BackendCapabilityError(
                "the native back-end solves the electrical cost (momentum theory, a power law or a table "
                "map's envelope); for the quadratic cost use daqp, osqp or clarabel"
            )
        if cost == "electrical" and table and (gamma > 0 or solver == "native"):  # the envelope (cost.py)
            self._setup_envelope(thruster_map, gamma, solver, solver_options)
        elif cost == "electrical" and (gamma > 0 or (cones and not table)):
            self._setup_cones(
                cones, solver, solver_options, gamma, power_coefficient, reverse_efficiency_ratio, power_exponent
            )
        else:
            self.backend = make_backend(solver, solver_options)
            self.backend.setup(self.qp)
        self.closed_form = solver == "closed"
        self._native = solver == "native"  # the kernel's electrical step, from the state increment

    def _setup_cones(
        self, cones: bool, solver: str, solver_options, gamma: float, k, reverse_ratio: float, exponent: float
    ) -> None:
        """The power-cone electrical cost (cost.ElectricalProblem: momentum theory or a power law)."""
        if not cones:
            from mpc_depth.control.solvers import cone_backends
            from mpc_depth.errors import BackendCapabilityError

            raise BackendCapabilityError(
                f"the electrical cost with gamma > 0 needs a back-end with power cones "
                f"({', '.join(cone_backends())}); {solver!r} has none"
            )
        if k is None:
            raise ValueError(
                "the electrical cost needs the thruster's power coefficient: "
                "EnergyMPC.from_settings(model, settings, power=scenario.power)"
            )
        from mpc_depth.control.cost import build_electrical
        from mpc_depth.control.solvers import make_conic_backend

        self.electrical = build_electrical(
            self.qp,
            gamma=gamma,
            sample_time=self.model.sample_time,
            power_coefficient=k,
            reverse_ratio=reverse_ratio,
            exponent=exponent,
        )
        self.backend = make_conic_backend(solver, solver_options)
        self.backend.setup(self.electrical)

    def _setup_envelope(self, thruster_map, gamma: float, solver: str, solver_options) -> None:
        """The table map's electrical cost (cost.EnvelopeProblem) and its back-end (solvers/envelope.py)."""
        from mpc_depth.control.cost import build_envelope
        from mpc_depth.control.solvers.envelope import make_envelope_backend

        self.electrical = build_envelope(self.qp, thruster_map, gamma=gamma, sample_time=self.model.sample_time)
        self.backend = make_envelope_backend(solver, solver_options)
        self.backend.setup(self.electrical)

    @classmethod
    def from_settings(cls, model: DiscreteModel, settings, power=None) -> EnergyMPC:
        """From a scenario's resolved ControllerSettings (`Scenario.variants()`), or anything with the
        same attributes; `state: kalman` builds the Kalman filter on `model`. `power` is the
        scenario's `power:` section, which `cost: electrical` needs."""
        estimator = None
        if getattr(settings, "state", None) == "kalman":
            from mpc_depth.control.estimator import kalman_from_settings

            estimator = kalman_from_settings(model, settings)
        return cls(
            model,
            alpha=settings.alpha,
            beta=settings.beta,
            prediction_horizon=settings.prediction_horizon,
            control_horizon=settings.control_horizon,
            u_max=settings.u_max,
            u_min=getattr(settings, "u_min", None),
            solver=settings.solver,
            solver_options=dict(settings.solver_options),
            reference_preview=settings.reference_preview,
            on_failure=settings.on_failure,
            u_trim=getattr(settings, "u_trim", 0.0),
            estimator=estimator,
            **cost_kwargs(settings, power),
        )

    @property
    def horizon(self) -> tuple[int, int]:
        return self.prediction.horizons

    def closed_form_move(self, dx, y: float, reference, u_prev: float, *legacy) -> float:
        """Δu(k) of the unconstrained closed form (eq. 23), before clipping, for Δx(k) = dx (a
        sequence of the design model's n states)."""
        if legacy:
            dx, y, reference, u_prev = _legacy("closed_form_move", dx, y, reference, u_prev, *legacy)
        ey, ref_term = self._reference_terms(y, reference)
        return move_increment(self._n, self._g, dx, ey, ref_term, u_prev, self.u_trim)

    def _reference_terms(self, y: float, reference) -> tuple[float, float]:
        if self.reference_preview:
            return y, float(self._gR @ reference)
        return y - reference, 0.0

    def _closed_form_input(self, dx, y: float, reference, u_prev: float) -> float:
        ey, ref_term = self._reference_terms(y, reference)
        return first_move(self._n, self._g, dx, ey, ref_term, u_prev, self.u_trim)

    def step(self, k: int, dx, y: float, reference, u_prev: float, *legacy) -> StepResult:
        """u(k) from Δx(k) = dx (a sequence of the design model's n states), the measured y(k), the
        reference and u(k−1).

        `reference` is r(k) (a float, held over the horizon) or, with reference_preview, the
        vector R(k+1) of the next p set-points. (The 0.1 form step(k, dx0, dx1, y, reference,
        u_prev) of the 2-state model still works, with a DeprecationWarning.)
        """
        if legacy:
            dx, y, reference, u_prev = _legacy("step", dx, y, reference, u_prev, *legacy)
        if self.closed_form:
            t0 = perf_counter()
            u, clipped = clip_input(self._closed_form_input(dx, y, reference, u_prev), self.u_min, self.u_max)
            return StepResult(u, perf_counter() - t0, True, 0, clipped, "solved")
        if self._native:
            return self._native_step(k, dx, y, reference, u_prev)
        qp = self.qp
        if self.reference_preview:
            q = qp.linear_term(dx, y, reference, u_prev)
        else:
            q = qp.linear_term_held(dx, y, reference, u_prev)
        lower, upper = qp.bounds(u_prev)
        if self.electrical is None:
            sol = self.backend.solve(q, lower, upper)
        else:
            sol = self.backend.solve(q, lower, upper, u_prev)
        if sol.ok:
            x = sol.x
            u, _ = applied_input(True, self._policy, u_prev + float(x[0]), u_prev, math.nan, self.u_min, self.u_max)
            active = plan_active(
                list(accumulate(x.tolist())), u_prev, self.u_min, self.u_max
            )  # the plan I_Δ ΔU (cumsum's sums)
            return StepResult(u, sol.solve_time, True, sol.iterations, active, sol.status)
        if self.on_failure == "raise":
            raise SolverFailedError(f"{self.solver} failed at step {k} with status {sol.status!r} (on_failure: raise)")
        u_closed = u_prev if self.on_failure == "hold" else self._closed_form_input(dx, y, reference, u_prev)
        u, clipped = applied_input(
            False, self._policy, math.nan, u_prev, u_closed, self.u_min, self.u_max
        )  # the failure policy
        return StepResult(u, sol.solve_time, False, sol.iterations, clipped, sol.status)

    def _native_step(self, k: int, dx, y: float, reference, u_prev: float) -> StepResult:
        """The `native` back-end's sample: kernel.native_step from the state increment, as the
        compiled batch takes it (the plan in the inputs U, its first move applied as it is), then
        the failure policy on a failed step (an iteration cap, a non-finite value)."""
        t0 = perf_counter()
        backend = self.backend
        if self.reference_preview:
            ey, R = y, reference
        else:
            ey, R = y - reference, None
        exit_, iterations = backend.plan(np.array(dx, dtype=float), ey, u_prev - self.u_trim, R, u_prev)
        if exit_ >= 0:
            U = backend.U
            u, _ = applied_input(True, self._policy, float(U[0]), u_prev, math.nan, self.u_min, self.u_max)
            active = plan_active(U.tolist(), 0.0, self.u_min, self.u_max)
            return StepResult(u, perf_counter() - t0, True, iterations, active, QP_STATUS[exit_])
        status = QP_STATUS[exit_]
        if self.on_failure == "raise":
            raise SolverFailedError(f"native failed at step {k} with status {status!r} (on_failure: raise)")
        u_closed = u_prev if self.on_failure == "hold" else self._closed_form_input(dx, y, reference, u_prev)
        u, clipped = applied_input(False, self._policy, math.nan, u_prev, u_closed, self.u_min, self.u_max)
        return StepResult(u, perf_counter() - t0, False, iterations, clipped, status)


def _legacy(method: str, dx0, dx1, y, reference, u_prev) -> tuple:
    """The 0.1 arguments (dx0, dx1, y, reference, u_prev) as (dx, y, reference, u_prev), warned."""
    import warnings

    warnings.warn(
        f"EnergyMPC.{method}(k, dx0, dx1, ...) is EnergyMPC.{method}(k, dx, ...) with dx the state increment "
        "as one sequence; the old form goes in the next release",
        DeprecationWarning,
        stacklevel=3,
    )
    return (dx0, dx1), y, reference, u_prev


def cost_kwargs(settings, power) -> dict:
    """The electrical cost's arguments of EnergyMPC from the settings and the `power:` section."""
    cost = getattr(settings, "cost", "quadratic")
    if cost == "quadratic":
        return {}
    out = {"cost": cost, "gamma": float(getattr(settings, "gamma", 0.0))}
    if power is not None:
        from mpc_depth.vehicle.energy import scenario_power_coefficient

        t = power.thruster
        if t.model == "table":  # the envelope of the measured points (cost.EnvelopeProblem)
            from mpc_depth.vehicle.thruster import thruster_map

            out["thruster_map"] = thruster_map(t)
            return out
        out["power_coefficient"] = scenario_power_coefficient(power)
        if t.model == "power_law":  # k·|T|^e forward, the reverse side c_reverse = c_forward / ratio
            out["reverse_efficiency_ratio"] = float(t.c_forward) / float(t.c_reverse)
            out["power_exponent"] = float(t.exponent)
        else:
            out["reverse_efficiency_ratio"] = float(power.reverse_efficiency_ratio)
    return out
