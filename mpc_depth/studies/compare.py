"""Back-ends compared on the same problem: shadow mode, their own closed loops, and timing.

Shadow mode: one closed loop is driven by the reference back-end; at every step, every back-end
solves the same QP from the same state, and its first move is compared with the reference's,
separately on steps where the reference's plan touches a bound and steps where it does not.
The clipped closed form is a different controller when a bound is active, so it is judged on
inactive steps only. Each back-end then runs its own closed loop, for its metrics.

A variant with the electrical cost (γ > 0) of a table map is a QP (the envelope's epigraph): every
back-end but the closed form takes it. Otherwise it is a power-cone program: only the back-ends with cones
(clarabel, scs) take part, the others are listed as skipped, and at every step each one's J is
also checked against the J of the quadratic-cost solution (DAQP) evaluated under the electrical
objective: the electrical optimum can never be worse than it, whatever solved it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from mpc_depth.control.controller import EnergyMPC
from mpc_depth.control.solvers import REGISTRY
from mpc_depth.loop.simulate import design_from_scenario, loop_inputs, plant_from_scenario, run_loop, simulate_variant
from mpc_depth.studies.experiment import metric_rows

J_RTOL = 1e-10  # J check: J(solution) ≤ J(quadratic-cost solution) + J_RTOL·(1 + |J|)


@dataclass
class ShadowRecord:
    """One back-end's first moves against the reference's, step by step."""

    solver: str
    exact: bool
    diff: list[float] = field(default_factory=list)  # |Δu − Δu_ref| (NaN when the back-end failed)
    solve_time: list[float] = field(default_factory=list)
    ok: list[bool] = field(default_factory=list)
    j_excess: list[float] = field(default_factory=list)  # electrical cost: (J − J_quadratic)/(1 + |J_quadratic|)


@dataclass
class VariantComparison:
    variant: str
    reference: str
    active: np.ndarray  # bool per step: the reference's plan touches a bound
    t: np.ndarray
    shadows: dict[str, ShadowRecord]
    loop_rows: dict[str, dict]  # solver -> the metrics row of its own closed loop
    loop_u_diff: dict[str, float]  # solver -> max |u − u_ref| over its own closed loop
    electrical: bool = False  # the variant's step is the power-cone program
    skipped: list[str] = field(default_factory=list)  # back-ends that cannot pose it


def is_exact(name: str) -> bool:
    return name.startswith("qpsolvers:") or REGISTRY[name].exact


def has_cones(name: str) -> bool:
    return name in REGISTRY and REGISTRY[name].cones


def is_electrical(settings) -> bool:
    """The variant's step is a power-cone program (cost: electrical with γ > 0)."""
    return getattr(settings, "cost", "quadratic") == "electrical" and getattr(settings, "gamma", 0.0) > 0


def is_known(name: str) -> bool:
    """A registered back-end, or qpsolvers:NAME."""
    return name in REGISTRY or (name.startswith("qpsolvers:") and len(name) > len("qpsolvers:"))


def choose_reference(names: list[str], reference: str | None = None) -> str:
    """The exact back-end that drives the shadow loop: `reference` if given (checked), else daqp
    when listed, else the first exact one of `names`. Raises UnknownBackendError or BackendCapabilityError naming what is wrong."""
    from mpc_depth.errors import BackendCapabilityError, UnknownBackendError

    for name in names:
        if not is_known(name):
            raise UnknownBackendError(f"unknown back-end {name!r}; known: {', '.join(REGISTRY)}, qpsolvers:NAME")
    if reference is None:
        exact = [n for n in names if is_exact(n)]
        reference = "daqp" if "daqp" in names else (exact[0] if exact else None)
    if reference is None or not is_known(reference) or not is_exact(reference):
        raise BackendCapabilityError(
            "the reference must be an exact back-end (osqp, clarabel, daqp, qpsolvers:NAME); "
            f"found {reference or 'no exact back-end among the solvers'}"
        )
    return reference


def compare_variant(
    scenario,
    variant: str,
    settings,
    solvers: list[str],
    reference: str,
    options: dict[str, dict] | None = None,
    progress=None,
) -> VariantComparison:
    """Shadow-mode comparison, then each back-end's own closed loop, for one variant."""
    options = options or {}
    electrical = is_electrical(settings)
    skipped: list[str] = []
    if electrical and scenario.power.thruster.model == "table":  # the envelope's QP: any back-end but closed
        skipped = [s for s in solvers if s == "closed"]
        solvers = [s for s in solvers if s != "closed"]
        reference = reference if reference in solvers else solvers[0]
    elif electrical:
        solvers, skipped, reference = _cone_solvers(variant, solvers, reference)
    shadow = _Shadow(scenario, settings, reference, [s for s in solvers if s != reference], options, electrical)
    inputs = loop_inputs(scenario, settings.state, settings.prediction_horizon)
    ref_traj = run_loop(shadow.ref_ctrl, plant_from_scenario(scenario), inputs, variant, shadow.on_step)
    if progress:
        progress(f"{variant}: shadow mode done")
    loop_rows, loop_u_diff = _own_loops(scenario, variant, shadow, ref_traj, progress)
    return VariantComparison(
        variant,
        reference,
        np.array(shadow.active, dtype=bool),
        ref_traj.t,
        shadow.records,
        loop_rows,
        loop_u_diff,
        electrical,
        skipped,
    )


def _cone_solvers(variant: str, solvers: list[str], reference: str) -> tuple[list[str], list[str], str]:
    """The back-ends of `solvers` that pose power cones, those skipped, and the reference among them."""
    skipped = [s for s in solvers if not has_cones(s)]
    solvers = [s for s in solvers if has_cones(s)]
    if not solvers:
        from mpc_depth.errors import BackendCapabilityError

        raise BackendCapabilityError(
            f"variant {variant!r} has the electrical cost (a power-cone program): compare "
            "back-ends with cones, e.g. --solvers clarabel,scs"
        )
    return solvers, skipped, reference if reference in solvers else solvers[0]


class _Shadow:
    """The reference back-end's closed loop with every other back-end solving the same QP beside it at
    each step (each with its own controller, and so its own QP and warm start, on the same model)."""

    def __init__(self, scenario, settings, reference: str, shadow_names: list[str], options: dict, electrical: bool):
        self.settings, self.options = settings, options
        self.reference, self.shadow_names = reference, shadow_names
        self.records = {name: ShadowRecord(name, is_exact(name)) for name in [reference, *shadow_names]}
        self.active: list[bool] = []
        model = design_from_scenario(scenario)
        power = scenario.power
        self.ref_ctrl = EnergyMPC.from_settings(model, self.with_solver(reference), power=power)
        self.controllers = {
            name: EnergyMPC.from_settings(model, self.with_solver(name), power=power) for name in shadow_names
        }
        self.problem = self.ref_ctrl.electrical if electrical else None
        self.quadratic = (
            EnergyMPC.from_settings(
                model,
                settings.model_copy(update={"solver": "daqp", "solver_options": {}, "cost": "quadratic", "gamma": 0.0}),
            )
            if electrical
            else None
        )

    def with_solver(self, name: str):
        return self.settings.model_copy(update={"solver": name, "solver_options": self.options.get(name, {})})

    def j_excess(self, x, q, u_prev, j_quadratic) -> float:
        """The electrical cost J at `x` above the quadratic QP's optimum, relative (NaN without `x`)."""
        if x is None or self.problem is None:
            return math.nan
        return (self.problem.objective(x, q, u_prev) - j_quadratic) / (1.0 + abs(j_quadratic))

    def on_step(self, k, dx, y, reference_value, u_prev, res):
        """run_loop's hook: record the reference's step, then solve the same QP with every other back-end."""
        qp = self.ref_ctrl.qp
        q = qp.linear_term(dx, y, reference_value, u_prev)
        lower, upper = qp.bounds(u_prev)
        ref_move = res.u - u_prev  # the reference's applied move (already clipped)
        self.active.append(res.active)
        ref = self.records[self.reference]
        ref.diff.append(0.0)
        ref.solve_time.append(res.solve_time)
        ref.ok.append(res.ok)
        jq = math.nan
        if self.problem is not None:
            qsol = self.quadratic.backend.solve(q, lower, upper)
            jq = self.problem.objective(qsol.x, q, u_prev) if qsol.ok else math.nan
            ref_sol = self.ref_ctrl.backend.solve(q, lower, upper, u_prev)  # its ΔU (the step gave only u)
            ref.j_excess.append(self.j_excess(ref_sol.x, q, u_prev, jq))
        for name, ctrl in self.controllers.items():
            self._shadow_step(name, ctrl, (dx, y, reference_value, u_prev), q, (lower, upper), ref_move, jq)

    def _shadow_step(self, name, ctrl, point, q, box, ref_move, jq) -> None:
        """One other back-end's move at this step, against the reference's."""
        dx, y, reference_value, u_prev = point
        lower, upper = box
        sol = None
        if ctrl.closed_form:
            t0 = time.perf_counter()
            move = ctrl.closed_form_move(dx, y, reference_value, u_prev)
            ok, st = True, time.perf_counter() - t0
        else:
            sol = (
                ctrl.backend.solve(q, lower, upper)
                if ctrl.electrical is None
                else ctrl.backend.solve(q, lower, upper, u_prev)
            )
            ok, st = sol.ok, sol.solve_time
            move = float(sol.x[0]) if sol.ok else math.nan
        rec = self.records[name]
        rec.diff.append(abs(move - ref_move) if ok else math.nan)
        rec.solve_time.append(st)
        rec.ok.append(ok)
        if self.problem is not None:
            rec.j_excess.append(self.j_excess(sol.x if sol is not None and sol.ok else None, q, u_prev, jq))


def _own_loops(scenario, variant: str, shadow: _Shadow, ref_traj, progress) -> tuple[dict, dict]:
    """Each back-end's own closed loop: its metrics row, and its largest |u| difference from the reference's."""
    loop_rows, loop_u_diff = {}, {}
    for name in [shadow.reference, *shadow.shadow_names]:
        s = shadow.with_solver(name)
        traj = ref_traj if name == shadow.reference else simulate_variant(scenario, variant, s)
        loop_rows[name] = metric_rows(_single(scenario, variant, s), {variant: traj}, scenario.seed)[0]
        loop_u_diff[name] = float(np.max(np.abs(traj.u - ref_traj.u)))
        if progress:
            progress(f"{variant}: {name} closed loop done")
    return loop_rows, loop_u_diff


def _single(scenario, variant, settings):
    """The scenario with only `variant`, under `settings`, as its own baseline."""
    return scenario.model_copy(
        update={
            "controller": settings,
            "compare": {variant: {}},
            "baseline": variant,
        }
    )


def summary_rows(cmp: VariantComparison, tol: float) -> list[dict]:
    """One row per back-end for solvers.csv, with the verdict against `tol` (and, for the
    electrical cost, the J check against the quadratic-cost solution)."""
    rows = []
    inactive = ~cmp.active
    for name, rec in cmp.shadows.items():
        diff = np.array(rec.diff, dtype=float)
        st = np.array(rec.solve_time, dtype=float) * 1e6
        ok = np.array(rec.ok, dtype=bool)
        d_in = diff[inactive]
        d_act = diff[cmp.active]
        max_in = float(np.nanmax(d_in)) if np.any(np.isfinite(d_in)) else math.nan
        max_act = float(np.nanmax(d_act)) if np.any(np.isfinite(d_act)) else math.nan
        judged = diff if rec.exact else np.where(inactive, diff, 0.0)
        bad = np.flatnonzero((judged > tol) | ~ok)
        jx = np.array(rec.j_excess, dtype=float)
        j_bad = int(np.count_nonzero(~(jx <= J_RTOL))) if cmp.electrical else 0  # NaN (a failed solve) counts
        loop = cmp.loop_rows[name]
        at = [r.get("diverged_at", math.nan) for r in (loop, cmp.loop_rows.get(cmp.reference, {}))]
        diverged = any(not math.isnan(t) for t in at)
        rows.append(
            {
                "variant": cmp.variant,
                "solver": name,
                "role": "reference" if name == cmp.reference else "shadow",
                "exact": rec.exact,
                "steps": len(diff),
                "active_steps": int(cmp.active.sum()),
                "max_diff_inactive": max_in,
                "max_diff_active": max_act if rec.exact else math.nan,
                "failed_steps": int((~ok).sum()),
                "steps_over_tol": len(bad),
                "tol": tol,
                # a loop that diverged compares nothing past its end: it never agrees (the loops' diverged_at says when)
                "agrees": len(bad) == 0 and j_bad == 0 and not diverged,
                "first_bad_steps": " ".join(str(k) for k in bad[:10]),
                "loop_diverged_at": next((t for t in at if not math.isnan(t)), math.nan),
                "cost": "electrical" if cmp.electrical else "quadratic",
                "j_excess_max": float(np.nanmax(jx)) if cmp.electrical and np.any(np.isfinite(jx)) else math.nan,
                "j_check_failed_steps": j_bad if cmp.electrical else math.nan,
                "solve_time_median_us": float(np.median(st)),
                "solve_time_p95_us": float(np.percentile(st, 95)),
                "loop_energy": loop["energy"],
                "loop_mean_abs_error": loop["mean_abs_error"],
                "loop_max_abs_error": loop["max_abs_error"],
                "loop_settling_time": loop["settling_time"],
                "loop_solver_failures": loop["solver_failures"],
                "loop_max_u_diff": cmp.loop_u_diff[name],
            }
        )
    return rows
