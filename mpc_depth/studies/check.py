"""The one full check of a scenario that every command runs before any work.

Validation (mpc_depth.config) says a file is well formed; this says it can run here: every variant's QP
back-end is set up with its options (a misspelt option, a value the solver refuses, a back-end
that is not installed), and the problem's size is estimated and refused when it is far beyond
this machine. Commands call `check_scenario` (run, validate, compare-solvers, stability, tune,
reproduce) or `check_sweep` (every distinct back-end setting of a sweep's cells), so the same bad
input gives the same error, and the same exit code, from all of them.

Numbers that are valid one by one can still make a problem no solver can run: a weight so large
that the tracking term is lost in rounding (α², β or the power weight γ many orders above it), a
Hessian that overflows or is hopelessly conditioned, a run of more samples than any machine
holds. `check_weights` refuses them naming the field (`controller.alpha`, `compare.NAME.beta`,
`power.reverse_efficiency_ratio`, …) and what is allowed, on the scales of the scenario's own
design model (any plant kind, an input in N or rad). The check's own work (setting up each
variant's back-end, of order m³) is estimated first and refused past CHECK_SECONDS, and
`check_stability_grid` does the same for an α × β grid.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from typing import Any

import numpy as np

from mpc_depth.config.sections import MAX_SAMPLES
from mpc_depth.errors import (
    ArgumentError,
    ProblemTooLargeError,
    ScenarioError,
    SolverNotInstalledError,
    SolverOptionError,
)

MAX_SECONDS = 7 * 24 * 3600.0  # a week of computing, estimated: beyond that a command is refused
STEP_SECONDS = 2e-6  # plant and loop per sample of one run (the one-run path, with margin)
FLOP_SECONDS = 2e-9  # per floating-point operation of the controller
RECORD_BYTES = 800.0  # memory per sample of one run at its peak (measured: about 530 B, paper step, 2 variants)

# The check's own work: the QP built (prediction, products, factorisation) and each variant's back-end
# set up, of order m³ + p·m² per variant. Seconds per unit measured at p = m = 1500 and 2000 (2 cores):
# closed 0.3e-9, daqp 0.5e-9 to 0.8e-9, osqp 1.2e-9, clarabel 0.7e-9 (the same with power cones),
# scs 2.3e-9 (3e-9 with power cones); with about a factor 2 of margin. The prediction's loop takes
# about 8 µs per sample of the prediction horizon.
CHECK_SECONDS = 30.0  # the check refuses what it estimates would take longer
SETUP_SECONDS = {"closed": 0.5e-9, "daqp": 1.2e-9, "osqp": 2.0e-9, "clarabel": 1.2e-9, "scs": 3.5e-9}
SETUP_SECONDS_OTHER = 3.0e-9  # qpsolvers:NAME (it solves the QP once when given options)
CONE_SETUP_FACTOR = {"scs": 1.4}  # the power-cone program's set-up over the QP's
HORIZON_SECONDS = 1e-5  # per prediction-horizon sample (the prediction's loop)

# The weights on the design model's own scale: the tracking term's curvature is S_uᵀS_u (depth per
# input unit, squared, over the horizon), whatever the plant kind or input unit
MAX_CONDITION = 1e14  # of H (1-norm, LAPACK's estimate): beyond it the solve's digits are noise
MAX_WEIGHT_RATIO = 1e14  # α² or β·I_ΔᵀI_Δ over S_uᵀS_u (their mean eigenvalues): the depth error lost
# the power term at u_max over the tracking term of the same input: past 1 the controller hardly moves;
# at 1e6 SCS takes 0.3 s a step, at 1e15 Clarabel fails most steps
MAX_POWER_RATIO = 1e4

# A stability grid holds every cell's m × m solve and (2n+1)² loop matrix at once, and a row per cell
GRID_CELL_SECONDS = 2e-5  # per cell, beside 1e-9 · (m³ + 10 (2n+1)³) (measured: 1e-5 to 4e-5)
GRID_ROW_BYTES = 600.0  # a row of stability.csv as a dict, and its line


def memory_bytes() -> int:
    """This machine's physical memory."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def estimate(n_samples: int, p: int, m: int, runs: int = 1, held: int = 1) -> tuple[float, float]:
    """(bytes, seconds) of `runs` closed loops of n samples with horizons p, m, roughly: the
    prediction and QP matrices and the recorded samples in memory; per sample the loop and the
    controller's work (matrix products of order p·m and m², an active-set solve of order m³);
    `held` runs are in memory at once (a scenario's variants)."""
    matrices = 8.0 * (4 * p * m + 4 * m * m + 2 * p)
    record = RECORD_BYTES * n_samples  # per run: the loop's records, the trajectory, its share of trajectory.csv
    flops = 4.0 * p * m + 2.0 * m * m + (m**3) / 3.0
    return matrices + held * record, runs * n_samples * (STEP_SECONDS + FLOP_SECONDS * flops)


def _size(label: str, what: str, n_samples: int, p: int, m: int, runs: int, held: int = 1) -> None:
    nbytes, seconds = estimate(n_samples, p, m, runs, held)
    limit = memory_bytes() // 2
    if nbytes > limit or seconds > MAX_SECONDS:
        raise ProblemTooLargeError(
            f"{label}: {what} is far beyond this machine: {n_samples:,} samples, p = {p:,}, m = {m:,}, {runs:,} "
            f"run{'s' if runs != 1 else ''} need about {nbytes / 2**30:,.1f} GiB (this machine: "
            f"{memory_bytes() / 2**30:,.0f} GiB) and {seconds / 3600:,.1f} h of computing (the limit: "
            f"{MAX_SECONDS / 3600:,.0f} h); shorten the run, the horizons or the grid"
        )


def check_samples(label: str, scenario) -> None:
    """Refuse a run of more than MAX_SAMPLES samples (duration / sample_time), before any estimate
    with numbers of hundreds of digits."""
    ratio = scenario.duration / scenario.sample_time
    if not ratio <= MAX_SAMPLES:
        raise ProblemTooLargeError(
            f"{label}: duration: {scenario.duration:.6g} s at sample_time {scenario.sample_time:.6g} s is "
            f"{ratio:.3g} samples, far beyond this machine: a run holds at most {MAX_SAMPLES:,} samples; "
            "shorten duration or lengthen sample_time"
        )


def setup_seconds(settings, n_states: int = 2) -> float:
    """The estimated seconds to build one variant's QP and set up its back-end (CHECK_SECONDS)."""
    p, m = float(settings.prediction_horizon), float(settings.control_horizon)
    per = SETUP_SECONDS.get(settings.solver, SETUP_SECONDS_OTHER)
    if getattr(settings, "cost", "quadratic") == "electrical":
        per *= CONE_SETUP_FACTOR.get(settings.solver, 1.0)
    return HORIZON_SECONDS * p * (1.0 + n_states / 8.0) + per * (m**3 + p * m * m)


def check_setups(label: str, items: list, n_states: int = 2) -> None:
    """Refuse the set-ups of `items` (variants' settings) whose estimated work is past
    CHECK_SECONDS, before any of them."""
    seconds = sum(setup_seconds(s, n_states) for s in items)
    if seconds > CHECK_SECONDS:
        worst = max(items, key=lambda s: setup_seconds(s, n_states))
        raise ProblemTooLargeError(
            f"{label}: setting up the back-ends of {len(items):,} variant{'s' if len(items) != 1 else ''} "
            f"(the largest: p = {worst.prediction_horizon:,}, m = {worst.control_horizon:,}, solver "
            f"{worst.solver}) would take about {_duration(seconds)} before any run; the limit is "
            f"{_duration(CHECK_SECONDS)}: shorten the horizons (controller.control_horizon, prediction_horizon)"
        )


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:,.0f} min"
    return f"{seconds / 3600:,.3g} h"


def check_backend(settings, model, label: str, variant: str, power=None) -> None:
    """Set up the variant's back-end with its options on its QP (or, with `cost: electrical`, its
    power-cone program, which needs the scenario's `power:`); errors name file and variant."""
    from mpc_depth.control.controller import EnergyMPC

    try:
        EnergyMPC.from_settings(model, settings, power=power)
    except (SolverOptionError, SolverNotInstalledError) as exc:
        raise type(exc)(f"{label}: variant {variant!r} (solver {settings.solver}): {exc}") from None


# ---------------------------------------------------------------------------------------------------
# the weights on the design model's scale


def _field(scenario, variant: str, key: str) -> str:
    """Where a variant's `key` comes from: its own override (compare.NAME.key) or the controller."""
    override = scenario.compare.get(variant) or {}
    return f"compare.{variant}.{key}" if key in override else f"controller.{key}"


def _products(model, p: int, m: int, cache: dict | None) -> tuple[np.ndarray, np.ndarray, float, float]:
    """S_uᵀS_u and I_ΔᵀI_Δ of the model's prediction over p, m, and their traces (kept in `cache`:
    a sweep's cells share them)."""
    from mpc_depth.control.prediction import prediction_matrices

    key = (id(model), p, m)
    if cache is not None and key in cache:
        return cache[key][1:]
    with np.errstate(over="ignore", invalid="ignore"):
        pred = prediction_matrices(model, p, m)
        SuSu, IdId = pred.S_u.T @ pred.S_u, pred.I_delta.T @ pred.I_delta
    out = (model, SuSu, IdId, float(np.trace(SuSu)), float(np.trace(IdId)))
    if cache is not None:  # the model kept with them: its id is not reused while the cache lives
        cache[key] = out
    return out[1:]


def _condition(H: np.ndarray) -> float:
    """H's condition number (1-norm, LAPACK's estimate from the Cholesky factor); inf when H is not
    positive definite."""
    from scipy.linalg.lapack import dpocon, dpotrf

    c, info = dpotrf(H, lower=0, clean=1)
    if info != 0:
        return math.inf
    rcond, info = dpocon(c, float(np.abs(H).sum(axis=0).max()))
    return math.inf if info != 0 or not rcond > 0 else 1.0 / rcond


def check_weights(label: str, scenario, variant: str, settings, model, cache: dict | None = None) -> None:
    """Refuse weights no solver can run on the design model's scale, naming the field: α² or β more
    than MAX_WEIGHT_RATIO times the tracking term S_uᵀS_u (the depth error lost in rounding), a
    Hessian that is not finite or whose condition number passes MAX_CONDITION, and (cost:
    electrical) a power term more than MAX_POWER_RATIO times the tracking term at u_max."""
    s = settings
    p, m = s.prediction_horizon, s.control_horizon
    where = f"{label}: variant {variant!r}"
    SuSu, IdId, trace, trace_id = _products(model, p, m, cache)
    track = trace / m  # the tracking term's mean curvature (depth² per input unit²)
    if not (math.isfinite(track) and track > 0):
        raise ScenarioError(
            f"{where}: {_field(scenario, variant, 'prediction_horizon')}: the predicted depth over p = {p:,} samples "
            f"{'overflows' if not math.isfinite(track) else 'does not respond to the input'}: shorten it"
        )
    a_max = math.sqrt(MAX_WEIGHT_RATIO * track)
    if not s.alpha <= a_max:
        raise ScenarioError(
            f"{where}: {_field(scenario, variant, 'alpha')} = {s.alpha:.6g}: its weight α² is more than "
            f"{MAX_WEIGHT_RATIO:.0e} times the tracking term's, so the depth error is lost in rounding; "
            f"allowed: α <= {a_max:.3g} for this vehicle and horizon"
        )
    b_max = MAX_WEIGHT_RATIO * trace / trace_id
    if not s.beta <= b_max:
        raise ScenarioError(
            f"{where}: {_field(scenario, variant, 'beta')} = {s.beta:.6g}: the energy term is more than "
            f"{MAX_WEIGHT_RATIO:.0e} times the tracking term, so the depth error is lost in rounding; "
            f"allowed: β <= {b_max:.3g} for this vehicle and horizon"
        )
    with np.errstate(over="ignore", invalid="ignore"):
        H = 2.0 * (SuSu + s.alpha**2 * np.eye(m) + s.beta * IdId)
    cond = _condition(0.5 * (H + H.T)) if np.all(np.isfinite(H)) else math.inf
    if not cond <= MAX_CONDITION:
        lam = float(np.abs(SuSu).sum(axis=0).max())
        raise ScenarioError(
            f"{where}: the QP's Hessian with {_field(scenario, variant, 'alpha')} = {s.alpha:.6g} and "
            f"{_field(scenario, variant, 'beta')} = {s.beta:.6g} is hopelessly conditioned (condition "
            f"number {'inf' if math.isinf(cond) else f'{cond:.2g}'}, at most {MAX_CONDITION:.0e}): raise "
            f"α to at least {math.sqrt(lam / MAX_CONDITION):.3g}, or shorten "
            f"{_field(scenario, variant, 'prediction_horizon')} (p = {p:,})"
        )
    electrical = getattr(s, "cost", "quadratic") == "electrical" and s.gamma > 0 and scenario.power is not None
    if electrical and scenario.power.thruster.model != "table":
        _check_power(where, scenario, variant, s, trace)
    elif electrical:  # a table's envelope: linear rows, a QP, with the same weight against tracking
        _check_table_power(where, scenario, variant, s, trace)


def _refuse_gamma(where: str, scenario, variant: str, s, per_gamma: float, term: str, at: str) -> None:
    """γ refused when its power term, per_gamma·γ times the tracking term at `at`, passes
    MAX_POWER_RATIO: the field named, with the largest γ allowed."""
    g_max = MAX_POWER_RATIO / per_gamma if per_gamma > 0 else math.inf
    if not s.gamma <= g_max:
        raise ScenarioError(
            f"{where}: {_field(scenario, variant, 'gamma')} = {s.gamma:.6g}: the thrusters' {term} is more than "
            f"{MAX_POWER_RATIO:.0e} times the tracking term at {at}, so the solve fails or the controller never "
            f"moves; allowed: gamma <= {g_max:.3g} m² per joule for this vehicle"
        )


def _check_table_power(where: str, scenario, variant: str, s, trace: float) -> None:
    """A table map's power term γ·Tc·m·P_env(u) at the box's wider limit u against the tracking
    term tr(S_uᵀS_u)·u² there: refused past MAX_POWER_RATIO, naming γ (as `_check_power`)."""
    from mpc_depth.vehicle.thruster import thruster_map

    tmap = thruster_map(scenario.power.thruster, float(scenario.power.reverse_efficiency_ratio))
    envelope = tmap.envelope()
    u = max(abs(float(s.u_max)), abs(float(s.lower)))
    power = float(max(envelope(float(s.u_max)), envelope(float(s.lower))))
    if not (u > 0 and power > 0):
        return
    with np.errstate(over="ignore"):
        per_gamma = float(np.float64(scenario.sample_time) * s.control_horizon * power / (u * u * trace))
    _refuse_gamma(where, scenario, variant, s, per_gamma, "power term (the table's envelope)", "the input limit")


def _check_power(where: str, scenario, variant: str, s, trace: float) -> None:
    """The electrical cost's power term γ·Tc·k·m·u_max^1.5/min(ρ, 1) against the tracking term
    tr(S_uᵀS_u)·u_max² at the same input: refused past MAX_POWER_RATIO, naming γ or ρ."""
    from mpc_depth.vehicle.energy import scenario_power_coefficient

    k = scenario_power_coefficient(scenario.power)
    rho = float(scenario.power.reverse_efficiency_ratio)
    m, u = s.control_horizon, float(s.u_max)
    with np.errstate(over="ignore"):
        per_gamma = float(np.float64(scenario.sample_time) * k * m / (np.sqrt(u) * trace))  # ratio / γ at ρ = 1
    _refuse_gamma(where, scenario, variant, s, per_gamma, "power term", "u_max")
    if not s.gamma * per_gamma / min(rho, 1.0) <= MAX_POWER_RATIO:
        raise ScenarioError(
            f"{where}: power.reverse_efficiency_ratio = {rho:.6g}: reverse thrust's power (P/ratio) weighted "
            f"by {_field(scenario, variant, 'gamma')} = {s.gamma:.6g} is more than {MAX_POWER_RATIO:.0e} times "
            f"the tracking term; allowed: ratio >= {s.gamma * per_gamma / MAX_POWER_RATIO:.3g} at this gamma"
        )


def check_kalman(label: str, scenario, variant: str, s, model) -> None:
    """A variant's Kalman filter (state: kalman), designed as its run will design it: the Riccati
    equation must give a finite gain, else the standard deviations that set it are named (a std of
    1e300 N or 1e-300 m overflows or makes the equation singular)."""
    from mpc_depth.control.estimator import kalman_from_settings

    try:
        with np.errstate(all="ignore"):
            kf = kalman_from_settings(model, s)
        ok = bool(np.all(np.isfinite(kf.L)) and np.all(np.isfinite(kf.P)))
    except (ArithmeticError, np.linalg.LinAlgError, ValueError):
        ok = False
    if ok:
        return
    keys = ["kalman_process_std"] + (["kalman_disturbance_std"] if s.kalman_disturbance else [])
    given = [f"{_field(scenario, variant, k)} = {getattr(s, k):.6g}" for k in keys]
    given.append(
        f"{_field(scenario, variant, 'kalman_measurement_std')} = {s.kalman_measurement_std:.6g} m "
        "(the scenario's noise sigma unless set)"
    )
    raise ScenarioError(
        f"{label}: variant {variant!r}: the Kalman filter has no finite gain for {', '.join(given)}: its Riccati "
        "equation overflows or is singular; give standard deviations on the vehicle's scale (N, m)"
    )


def check_power_model(label: str, scenario) -> None:
    """The power model must price the run in finite numbers: at u_max for the whole run, its joules,
    mean power and endurance are finite (a hotel load of 1e308 W made every joule column inf)."""
    from mpc_depth.vehicle.energy import scenario_power_metrics

    if scenario.plant.input == "fin":
        return
    u = np.full((1, scenario.n_samples), float(scenario.controller.u_max))
    with np.errstate(all="ignore"):
        m = scenario_power_metrics(u, scenario)
    bad = [k for k in ("energy_j", "mean_power_w") if not np.all(np.isfinite(m[k]))]
    if bad:
        p = scenario.power
        raise ScenarioError(
            f"{label}: power: the model gives an {bad[0]} that is not a finite number over this run (hotel_load_w "
            f"{p.hotel_load_w:g} W, thruster {p.thruster.model_dump()}); use the vehicle's physical values"
        )


# ---------------------------------------------------------------------------------------------------
# the scenario, the sweep, the stability grid


def _finite_model(label: str, scenario, model) -> None:
    if not (np.all(np.isfinite(model.A)) and np.all(np.isfinite(model.B)) and np.abs(model.B).max() > 0):
        pl = scenario.plant
        what = (
            f"mass {pl.effective_mass:g} kg and damping {pl.linear_damping:g} N s/m give"
            if pl.kind == "heave"
            else f"kind {pl.kind} gives"
        )
        raise ScenarioError(
            f"{label}: plant: {what} a design model with non-finite or zero entries over sample_time "
            f"{scenario.sample_time:g} s; use physical values"
        )


def check_scenario(scenario, label: str | None = None, runs: int = 1) -> None:
    """The full check of a validated scenario, for `runs` closed loops of each variant."""
    from mpc_depth.loop.simulate import design_from_scenario

    label = label or scenario.source or scenario.name
    check_samples(label, scenario)
    variants = scenario.variants()
    for name, s in variants:
        _size(
            label,
            f"variant {name!r}",
            scenario.n_samples,
            s.prediction_horizon,
            s.control_horizon,
            runs * len(variants),
            held=len(variants),
        )
    model = design_from_scenario(scenario)
    _finite_model(label, scenario, model)
    check_setups(label, [s for _, s in variants], model.n_states)
    cache: dict = {}
    for name, s in variants:
        check_weights(label, scenario, name, s, model, cache)
    for name, s in variants:
        if s.state == "kalman":
            check_kalman(label, scenario, name, s, model)
    check_power_model(label, scenario)
    for name, s in variants:
        check_backend(s, model, label, name, scenario.power)


# the controller fields that decide which back-end a variant sets up, and how (check_sweep's key)
BACKEND_FIELDS = {"solver", "solver_options", "prediction_horizon", "control_horizon", "state", "cost"}
# the sections whose values change neither the design model nor a variant's weights (check_weights' key)
WEIGHT_FREE = {"noise", "seed", "reference", "initial", "metrics", "disturbance", "description", "name"}


def _backend_neutral(field: str) -> bool:
    return field.startswith("controller.") and field.count(".") == 1 and field[11:] not in BACKEND_FIELDS


def _weight_free(field: str) -> bool:
    return field.split(".", 1)[0] in WEIGHT_FREE


MAX_CHECKED_CELLS = 4096  # beyond it, the corners of the grid's numeric axes (the extremes of each weight)


def _cells_to_check(sweep) -> list[int]:
    """The cells whose weights check_weights checks: every cell of a grid of at most
    MAX_CHECKED_CELLS; else each combination of the extremes (smallest, largest) of every numeric
    axis with every value of the others, the cells where each weight bound (largest α, β, γ,
    horizon; smallest ratio, u_max, α at the conditioning bound) is tightest."""
    n = len(sweep.cells)
    if n <= MAX_CHECKED_CELLS:
        return list(range(n))
    picks = []
    for values in sweep.axes.values():
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        if numeric and len(values) > 2:
            picks.append(
                sorted(
                    {min(range(len(values)), key=values.__getitem__), max(range(len(values)), key=values.__getitem__)}
                )
            )
        else:
            picks.append(list(range(len(values))))
    if math.prod(len(p) for p in picks) > MAX_CHECKED_CELLS:
        return list(range(n))  # many values of text or list fields: every cell
    strides = [math.prod(len(v) for v in list(sweep.axes.values())[k + 1 :]) for k in range(len(picks))]
    return [sum(i * st for i, st in zip(combo, strides)) for combo in itertools.product(*picks)]


def check_cells(sweep) -> None:
    """Every checked cell's run length and distinct weights (check_weights: also the Kalman filters
    and power models), for the variants a row runs: a grid over α or β sets up one back-end, but
    each cell has its own Hessian. check_sweep calls it after the back-ends; a frontier, whose
    back-ends are checked elsewhere, calls it alone."""
    from mpc_depth.loop.simulate import design_from_scenario
    from mpc_depth.studies.sweep.definition import alike_key

    cache: dict = {}
    seen: set = set()
    for cell in _cells_to_check(sweep):
        key = alike_key(sweep.cells[cell], _weight_free)
        if key in seen:
            continue
        seen.add(key)
        sc, settings = sweep.cell_settings(cell)
        label = f"{sweep.source}: grid cell {cell}"
        check_samples(label, sc)
        model = design_from_scenario(sc)
        for name in sweep.run_names:
            st = settings[name]
            weights = (id(model), name, st.prediction_horizon, st.control_horizon, st.alpha, st.beta, st.cost)
            weights += (st.gamma, st.u_max, repr(sc.power)) if st.cost == "electrical" else ()
            if weights not in seen:  # cells that share a variant's weights share its Hessian
                seen.add(weights)
                check_weights(label, sc, name, st, model, cache)
    _check_cell_filters(sweep)


def _check_cell_filters(sweep) -> None:
    """Each checked cell's Kalman filters (check_kalman), one per distinct design and std, and its
    power model (check_power_model), one per distinct power section: the noise (a weight-free
    field) sets a filter's measurement std when the filter has none of its own."""
    from mpc_depth.loop.simulate import design_from_scenario

    seen: set = set()
    for cell in _cells_to_check(sweep):
        sc, settings = sweep.cell_settings(cell)
        label = f"{sweep.source}: grid cell {cell}"
        power = ("power", repr(sc.power), sc.n_samples, sc.controller.u_max, sc.plant.input)
        if power not in seen:
            seen.add(power)
            check_power_model(label, sc)
        for name in sweep.run_names:
            st = settings[name]
            if st.state != "kalman":
                continue
            model = design_from_scenario(sc)
            key = (
                id(model),
                st.kalman_process_std,
                st.kalman_measurement_std,
                st.kalman_disturbance,
                st.kalman_disturbance_std,
            )
            if key not in seen:
                seen.add(key)
                check_kalman(label, sc, name, st, model)


def _backend_setups(sweep) -> list[tuple[int, str, Any, Any]]:
    """(cell, variant, settings, scenario) of each distinct back-end setting (solver, options,
    horizons, state, cost) among the sweep's cells, for the variants a row runs."""
    from mpc_depth.studies.sweep.definition import alike_key

    seen: set = set()
    groups: set = set()
    out = []
    for cell, values in enumerate(sweep.cells):
        # cells that differ only in controller numbers outside BACKEND_FIELDS set up the same
        # back-ends (make_sweep has validated every cell already): one of them is checked
        group = alike_key(values, _backend_neutral)
        if group in groups:
            continue
        groups.add(group)
        sc = sweep.cell_scenario(cell)
        settings = dict(sc.variants())
        for name in sweep.run_names:
            s = settings[name]
            key = (
                s.solver,
                json.dumps(s.solver_options, sort_keys=True, default=str),
                s.prediction_horizon,
                s.control_horizon,
                s.state,
                s.cost,
            )
            if key not in seen:
                seen.add(key)
                out.append((cell, name, s, sc))
    return out


def check_sweep(sweep) -> None:
    """Every distinct back-end setting (solver, options, horizons) among the sweep's cells set up
    once, every distinct cell's weights checked, and the whole sweep's size estimated."""
    from mpc_depth.loop.simulate import design_from_scenario

    first = sweep.cell_scenario(0)
    base = sweep.parsed_base or first
    check_scenario(base, str(sweep.base_path))  # what every cell shares, in the words `run` uses
    check_cells(sweep)
    setups = _backend_setups(sweep)
    for cell, name, s, sc in setups:
        _size(sweep.source, f"cell {cell}, variant {name!r}", sc.n_samples, s.prediction_horizon, s.control_horizon, 1)
    check_setups(sweep.source, [s for _, _, s, _ in setups], design_from_scenario(first).n_states)
    for cell, name, s, sc in setups:
        check_backend(s, design_from_scenario(sc), f"{sweep.source}: grid cell {cell}", name, sc.power)
    s = first.variant(sweep.variant)
    _, per_run = estimate(first.n_samples, s.prediction_horizon, s.control_horizon, 1)
    total_seconds = per_run * sweep.n_runs * len(sweep.run_names)
    if total_seconds > MAX_SECONDS * max(1, os.cpu_count() or 1):
        raise ProblemTooLargeError(
            f"{sweep.source}: {sweep.n_runs:,} runs × {len(sweep.run_names)} variants of {first.n_samples:,} samples "
            f"need about {total_seconds / 3600:,.0f} h of computing on the one-run path; the limit is "
            f"{MAX_SECONDS / 3600:,.0f} h per core: shrink the grid or the seeds"
        )


STABILITY_SECONDS = 3600.0  # one batch with no progress and no resume: an hour at most


def stability_estimate(cells: int, m: int, n_states: int) -> tuple[float, float]:
    """(bytes, seconds) of a stability grid of `cells` cells for m moves and n design states: every
    cell's m × m matrix and its loop matrices are held at once, and its row of stability.csv."""
    k = 2.0 * n_states + 1.0
    per_cell = 8.0 * (1.1 * float(m) ** 2 + 3.0 * k * k + 4.0 * n_states + 16.0) + GRID_ROW_BYTES
    seconds = float(cells) * (GRID_CELL_SECONDS + 1e-9 * (float(m) ** 3 + 10.0 * k**3))
    return float(cells) * per_cell, seconds


def check_stability_grid(label: str, model, p: int, m: int, alphas, betas) -> None:
    """Refuse an α × β stability grid beyond half this machine's memory or STABILITY_SECONDS,
    saying the estimate and the limit, and an α or β that swamps the tracking term (as
    check_weights refuses a variant's), before any cell is computed."""
    n_alpha, n_beta, n_states = len(alphas), len(betas), model.n_states
    cells = n_alpha * n_beta
    nbytes, seconds = stability_estimate(cells, m, n_states)
    limit = memory_bytes() // 2
    if nbytes > limit or seconds > STABILITY_SECONDS:
        raise ProblemTooLargeError(
            f"{label}: a stability grid of {n_alpha:,} α × {n_beta:,} β = {cells:,} cells (p = {p:,}, m = {m:,}, "
            f"{n_states} states) needs about {nbytes / 2**30:,.1f} GiB (the limit: {limit / 2**30:,.1f} GiB, half "
            f"this machine's) and {_duration(seconds)} of computing (the limit: {_duration(STABILITY_SECONDS)}); "
            "use fewer α or β values (or a shorter control horizon)"
        )
    _, _, trace, trace_id = _products(model, p, m, None)
    a_max, b_max = math.sqrt(MAX_WEIGHT_RATIO * trace / m), MAX_WEIGHT_RATIO * trace / trace_id
    for name, symbol, values, top in (("alphas", "α", alphas, a_max), ("betas", "β", betas, b_max)):
        if not float(max(values)) <= top:
            raise ArgumentError(
                f"{label}: {name}: {symbol} = {float(max(values)):.6g} is more than {MAX_WEIGHT_RATIO:.0e} times the "
                f"tracking term's weight, so the depth error is lost in rounding; allowed: {symbol} <= {top:.3g} "
                f"for this vehicle and horizon (p = {p:,}, m = {m:,})"
            )
