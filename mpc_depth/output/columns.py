"""The column reference: every column of every file mpc-depth writes, with its unit and meaning.

One place to describe a column: add a line to the group of the file that writes it. docs/outputs.md
is generated from this module (`make docs`, or `python -m mpc_depth.output.columns > docs/outputs.md`),
run.json and sweep.json carry the map of their files (`{name: {unit, description}}`), and
tests/test_outputs.py checks that the columns the writers produce and the names here are the same set.

A name in angle brackets stands for a part filled in per file: `z_<variant>` is `z_energy`,
`z_conventional`, …; `<field>` a swept field such as `controller.beta`; `<metric>_mean` one per
summarised metric (`energy_mean`, …). A unit of "" means a name, a flag or a count without unit.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Column:
    unit: str
    description: str
    when: str = ""  # empty: always written; else when the column is there

    def as_dict(self) -> dict[str, str]:
        out = {"unit": self.unit, "description": self.description}
        if self.when:
            out["when"] = self.when
        return out


def _group(entries: Mapping[str, tuple]) -> dict[str, Column]:
    return {name: Column(*spec) for name, spec in entries.items()}


# --- one row per controller variant: metrics.csv, run.json's "metrics", and (less `controller`) sweep.csv
METRICS = _group(
    {
        "scenario": ("", "the scenario's `name`"),
        "controller": ("", "the variant's name, a key of the scenario's `compare`"),
        "alpha": ("m/N", "α: Γ_u = αI, so the weight on the input increments ΔU is α² (eq. 14)"),
        "beta": ("m²/N²", "β: Θ = βI, the weight on the energy term ‖U‖² (eq. 14); 0 is conventional MPC"),
        "prediction_horizon": ("samples", "p, the prediction horizon"),
        "control_horizon": ("samples", "m, the control horizon (moves planned)"),
        "solver": ("", "the QP back-end: closed, osqp, clarabel, daqp or qpsolvers:NAME"),
        "seed": ("", "the noise seed of the run; `mpc-depth run SCENARIO --seed SEED` repeats it"),
        "energy": ("N²", "Σ u_k² over all samples (eq. 28), the paper's energy"),
        "reduction_pct": (
            "%",
            "energy saved against the baseline variant on the same noise, 100·(E_base − E)/E_base (eq. 29)",
        ),
        "mean_abs_error": (
            "m",
            "mean |r − y| on the measured (noisy) depth over metrics.error_window (the paper's convention)",
        ),
        "max_abs_error": ("m", "max |r − y| on the measured depth over metrics.error_window"),
        "mean_abs_error_steady": (
            "m",
            "mean |r − y| on the measured depth over metrics.steady_windows; empty without them",
        ),
        "mean_abs_error_true": ("m", "mean |r − z| on the true depth over metrics.error_window"),
        "max_abs_error_true": ("m", "max |r − z| on the true depth over metrics.error_window"),
        "settling_time": (
            "s",
            "time from the reference's first step until the true depth first lies within "
            "±metrics.settling_band (10 %) of the step size of the target; empty without a step",
        ),
        "saturated_fraction": ("0–1", "share of samples with the input at ±u_max"),
        "solver_failures": ("", "number of solves that failed and were handled by controller.on_failure"),
        "solve_time_median_us": (
            "µs",
            "median wall-clock solve time per step; blank unless --timing (compare-solvers: always)",
        ),
        "u_max": ("N", "the input limit, |u| ≤ u_max"),
        "state": ("", "what the controller is fed: true (the vehicle's state), model, measured or kalman"),
        "reference_preview": ("", "true: the future reference over the horizon; false: r(k) held over it (the paper)"),
        "uncertainty": ("", "x: the plant's A_c is (1 − x) times the design model's"),
        "noise_std": ("m", "σ of the depth sensor's white noise"),
        "baseline": ("", "the variant that reduction_pct and reduction_j_pct are taken against"),
        "baseline_energy": ("N²", "the baseline variant's energy on the same noise"),
        "active_fraction": ("0–1", "share of steps whose plan touches the input bound"),
        "solve_time_p95_us": ("µs", "95th percentile of the solve time per step; blank unless --timing"),
        "solve_time_max_us": ("µs", "largest solve time of a step; blank unless --timing"),
        "mean_abs_error_steady_true": (
            "m",
            "mean |r − z| on the true depth over metrics.steady_windows; empty without them",
        ),
        "thruster_energy_j": ("J", "electrical energy of the thrusters, Σ P(u_k)·Tc with P from `power:`"),
        "energy_j": ("J", "thruster energy plus the hotel load over the run"),
        "energy_wh": ("Wh", "energy_j in watt-hours"),
        "mean_power_w": ("W", "energy_j divided by the duration"),
        "endurance_h": ("h", "power.battery_wh divided by mean_power_w; empty without a battery"),
        "baseline_energy_j": ("J", "the baseline variant's energy_j on the same noise"),
        "reduction_j_pct": ("%", "electrical energy saved against the baseline variant"),
        "u_trim": ("N", "the thrust the energy term is centred on, β‖U − u_trim‖² (0 unless controller.u_trim)"),
        "disturbed": ("", "true when `disturbance:` adds forces the controller's model does not know"),
        "diverged_at": (
            "s",
            "when the loop stopped because the state left |z − r| ≤ 1000 m, |v| ≤ 100 m/s or was not "
            "finite (its metrics are then empty); empty when it ran to the end",
        ),
        # the classical loop metrics (analysis.metrics: step_metrics, integral_errors, input_stats). Step
        # ones read the true depth z over the first step's segment, from the step (t_s, z_0 → z_1) until
        # the reference next changes, as x = (z − z_0)/(z_1 − z_0); times between samples on the straight
        # line through the two neighbours. Integrals are sums over samples: each error held over Tc.
        "overshoot_pct": (
            "%",
            "step: 100·max(0, max x − 1), the peak past the target in % of the step size; empty without a step",
        ),
        "rise_time": (
            "s",
            "step: t(x first reaches 0.9) − t(x first reaches 0.1); empty without a step or if never reached",
        ),
        "settling_time_2pct": (
            "s",
            "step: t − t_s from which |x − 1| ≤ 0.02 for the rest of the segment (the classical 2 % settling "
            "time; settling_time is the paper's first entry into ±10 %); empty without a step or if never settled",
        ),
        "steady_state_bias": (
            "m",
            "step: mean of r − z (signed: positive when the vehicle stays shallower than the target) over the "
            "samples of metrics.steady_windows inside the segment, or over its last quarter without them",
        ),
        "iae": ("m·s", "IAE = Tc·Σ |r − y| over metrics.error_window, on the measured depth"),
        "ise": ("m²·s", "ISE = Tc·Σ (r − y)² over metrics.error_window, on the measured depth"),
        "itae": (
            "m·s²",
            "ITAE = Tc·Σ (t_k − a)·|r − y| over metrics.error_window [a, b), on the measured depth",
        ),
        "iae_true": ("m·s", "IAE = Tc·Σ |r − z| over metrics.error_window, on the true depth"),
        "ise_true": ("m²·s", "ISE = Tc·Σ (r − z)² over metrics.error_window, on the true depth"),
        "itae_true": ("m·s²", "ITAE = Tc·Σ (t_k − a)·|r − z| over metrics.error_window [a, b), on the true depth"),
        "u_rms": ("N", "RMS of the input over the run, √(Σ u_k² / N) (rad for a fin)"),
        "u_peak": ("N", "largest |u_k| over the run (rad for a fin)"),
        "du_rms": ("N", "RMS of the increments Δu_k = u_k − u_{k−1}, √(Σ Δu_k² / (N − 1)) (rad for a fin)"),
        "du_peak": ("N", "largest |Δu_k| between consecutive samples (rad for a fin)"),
    }
)

# --- trajectory.csv: one row per sample, the columns after t and r repeated for each variant
TRAJECTORY = _group(
    {
        "t": ("s", "sample time t_k; u(k) is applied over [t_k, t_k + Tc)"),
        "r": ("m", "reference depth r(k)"),
        "z_<variant>": ("m", "true depth (positive down)"),
        "v_<variant>": ("m/s", "true heave velocity (positive down)"),
        "y_<variant>": ("m", "measured depth: the true depth plus the sensor noise"),
        "u_<variant>": ("N", "the input (heave thrust) applied from t_k on"),
        "active_<variant>": ("", "true when the step's plan touches ±u_max"),
        "ok_<variant>": ("", "false when the step's solve failed (the failure policy chose u)"),
        "iterations_<variant>": ("", "the back-end's iterations for the step (0 for the closed form)"),
        "status_<variant>": ("", "the back-end's status for the step; diverged from the sample the loop stopped at"),
        "solve_time_us_<variant>": ("µs", "wall-clock solve time of the step", "with --timing"),
        "zhat_<variant>": ("m", "the Kalman filter's depth estimate", "with controller.state: kalman"),
        "vhat_<variant>": ("m/s", "the Kalman filter's velocity estimate", "with controller.state: kalman"),
        "dhat_<variant>": (
            "N",
            "the Kalman filter's constant-force estimate",
            "with controller.kalman_disturbance: true",
        ),
        "force_<variant>": (
            "N",
            "the disturbance force on the vehicle, −buoyancy + the waves (positive down, as the thrust u)",
            "with a disturbance",
        ),
        "current_<variant>": ("m/s", "the vertical water current", "with a disturbance"),
        "power_w_<variant>": (
            "W",
            "electrical power over the sample: the thrusters' P(u_k) by `power:` plus the hotel load "
            "(Σ power_w·Tc is energy_j)",
            "with a thrust input",
        ),
        "produced_<variant>": (
            "N",
            "the thrust the vehicle got over the sample (mean): u after the thrusters' dead band and lag",
            "with power.thruster.deadband or time_constant",
        ),
    }
)

# --- sweep.csv: one row per (cell, seed); the metrics of METRICS (less `controller`) follow these
SWEEP_ROW = _group(
    {
        "cell": ("", "the grid cell's index, the first grid field varying slowest"),
        "seed_index": ("", "the seed's index j; noise seed `seed` derives from SeedSequence(root_seed)"),
        "<field>": ("as the field", "the cell's value of a swept field, e.g. controller.beta"),
        "status": ("", "ok, diverged (see diverged_at), solver_failures, or error (see `error`)"),
        "error": ("", "what went wrong, when status is error"),
        "variant": ("", "the variant whose metrics fill the row (sweep.json: variant)"),
        "set": (
            "",
            "the --set options that make this cell from the sweep's base scenario (sweep.json: base); "
            "`mpc-depth run BASE <set> --seed <seed>` repeats the row",
        ),
        "path": (
            "",
            "the closed loop that ran the row: batch (the compiled or numpy batch path) or single (one run "
            "at a time through the back-end); the end-of-sweep line says why rows took the single path",
        ),
        "sweep_id": (
            "",
            "the fingerprint of the sweep the row belongs to (sweep.json: fingerprint): --resume refuses "
            "rows of another sweep",
        ),
    }
)

# --- sweep_summary.csv: one row per cell; pareto.csv: the cells on the front, and `knee`
SUMMARY = _group(
    {
        "cell": ("", "the grid cell's index"),
        "<field>": ("as the field", "the cell's value of a swept field"),
        "runs": ("", "rows of the cell (seeds)"),
        "runs_ok": ("", "rows of the cell whose status is ok; the means and stds are over these"),
        "<metric>_mean": ("as <metric>", "mean over the cell's ok seeds of a metric column of sweep.csv"),
        "<metric>_std": ("as <metric>", "sample standard deviation over the cell's ok seeds (0 for one seed)"),
    }
)
PARETO = {
    **SUMMARY,
    **_group(
        {
            "knee": (
                "",
                "true for the front's knee: the point farthest from the chord between its ends, axes scaled to [0, 1]; of two points, the one of less energy; "
                "no knee when the grid sweeps a field that is not a design choice (anything but controller.*, compare.* and sample_time)",
            ),
        }
    ),
}

# --- stability.csv: one row per (α, β)
STABILITY = _group(
    {
        "alpha": ("m/N", "α of the cell"),
        "beta": ("m²/N²", "β of the cell"),
        "eq26_radius": ("", "max |eig K_Δx| of eq. 26 (the paper's Figure 1)"),
        "full_loop_radius": ("", "spectral radius of the full unconstrained linear loop, state [x(k), x(k−1), u(k−1)]"),
        "stable": ("", "true when full_loop_radius < 1"),
    }
)

# --- margins.csv of `stability` (one row per point), and run.json's "margins" (one entry per variant):
# the unconstrained loop of eq. 26, the design model with the controller's linear law fed the model's
# state, broken at the plant's input: L(z) = −(C_x(z) + C_y(z) C)(zI − A)⁻¹B with
# C_x = g_x (z − 1)/(z − 1 − g_u), C_y = g_y z/(z − 1 − g_u) (analysis.margins); ω in (0, π/Tc]
MARGINS = _group(
    {
        "point": ("", "a variant's name, controller (the scenario's own α, β) or paper (α = 0.01, β = 1e-4)"),
        "alpha": ("m/N", "α of the point"),
        "beta": ("m²/N²", "β of the point"),
        "gain_margin": (
            "",
            "1/|L| where L crosses the negative real axis (the crossing closest to 1 on a log scale); empty (∞) without one",
        ),
        "gain_margin_db": ("dB", "20·log10(gain_margin)"),
        "phase_crossover": ("rad/s", "ω where the gain margin is read (π/Tc: the Nyquist frequency)"),
        "phase_margin_deg": ("°", "180° + ∠L where |L| = 1 (the smallest in size over the crossings)"),
        "gain_crossover": ("rad/s", "ω where |L| = 1 and the phase margin is read"),
        "delay_margin_s": (
            "s",
            "the smallest phase margin (rad) / ω over the gain crossovers: the extra input delay the loop stands",
        ),
        "delay_margin_samples": ("samples", "delay_margin_s / Tc"),
        "sensitivity_peak": ("", "M_s = max |S|, S = 1/(1 + L); 1/M_s is the least distance of L from −1"),
        "sensitivity_peak_frequency": ("rad/s", "ω of M_s"),
        "complementary_peak": ("", "M_t = max |T|, T = L/(1 + L)"),
        "noise_to_thrust_peak": (
            "N/m",
            "max |C_y S|: thrust per metre of depth-sensor noise at its worst frequency (rad/m for a fin)",
        ),
        "noise_to_thrust_rms": (
            "N/m",
            "‖C_y S‖₂: the thrust's standard deviation per metre of white sensor-noise standard deviation",
        ),
        "closed_loop_radius": ("", "max |eig| of the closed loop (full_loop_radius of stability.csv); < 1 is stable"),
    }
)

# --- solvers.csv: one row per (variant, back-end)
SOLVERS = _group(
    {
        "variant": ("", "the scenario's variant"),
        "solver": ("", "the back-end"),
        "role": ("", "reference (drives the shadow loop) or shadow"),
        "exact": ("", "true for a back-end that solves the box-constrained QP (not the clipped closed form)"),
        "steps": ("", "steps compared"),
        "active_steps": ("", "steps whose reference plan touches a bound"),
        "max_diff_inactive": ("N", "max |Δu − Δu_ref| of the first move on steps with no active bound"),
        "max_diff_active": ("N", "max |Δu − Δu_ref| on steps with an active bound (empty for the closed form)"),
        "failed_steps": ("", "steps whose solve failed"),
        "steps_over_tol": ("", "steps over --tol or failed"),
        "tol": ("N", "the --tol the back-end is judged by"),
        "agrees": ("", "true when no step is over --tol"),
        "first_bad_steps": ("", "the first (up to 10) step indices k over --tol, space-separated"),
        "solve_time_median_us": ("µs", "median solve time per step in shadow mode"),
        "solve_time_p95_us": ("µs", "95th percentile of the solve time per step in shadow mode"),
        "loop_energy": ("N²", "energy of the back-end's own closed loop"),
        "loop_mean_abs_error": ("m", "mean_abs_error of its own closed loop"),
        "loop_max_abs_error": ("m", "max_abs_error of its own closed loop"),
        "loop_settling_time": ("s", "settling_time of its own closed loop"),
        "loop_solver_failures": ("", "solver_failures of its own closed loop"),
        "loop_diverged_at": (
            "s",
            "when its own closed loop (or the reference's) diverged; such a back-end never agrees; empty when none did",
        ),
        "loop_max_u_diff": ("N", "max |u − u_ref| between its own closed loop and the reference's"),
        "cost": ("", "quadratic, or electrical (a power-cone program: --conic-tol and the J check apply)"),
        "j_excess_max": (
            "",
            "electrical cost: max over steps of (J − J_quadratic)/(1 + |J_quadratic|), J_quadratic the "
            "electrical objective at the quadratic-cost solution; ≤ 1e-10 passes (empty otherwise)",
        ),
        "j_check_failed_steps": ("", "electrical cost: steps whose J is above J_quadratic (or failed); 0 passes"),
    }
)

# --- frontier.csv of `frontier`: one row per evaluated point of a family
FRONTIER = _group(
    {
        "family": ("", "alpha, beta, alpha_beta or electrical"),
        "alpha": ("m/N", "α of the point"),
        "beta": ("m²/N²", "β of the point"),
        "gamma": (
            "m²/J",
            "γ of the point (electrical cost; 0 for the Σu² families and the electrical family's quadratic slice)",
        ),
        "seeds": ("", "noise seeds run (common to every point)"),
        "runs_ok": ("", "seeds whose status is ok; a point with fewer is left off the fronts"),
        "energy_j_mean": ("J", "mean over seeds of energy_j"),
        "energy_j_std": ("J", "its standard deviation over seeds"),
        "energy_mean": ("N²", "mean over seeds of Σu²"),
        "energy_std": ("N²", "its standard deviation over seeds"),
        "<metric>_mean": ("m", "mean over seeds of the error metric (frontier.json: metric)"),
        "<metric>_std": ("m", "its standard deviation over seeds"),
        "on_front": (
            "",
            "true on the family's hull of mean joules against mean error (a vertex of its lower convex hull: "
            "a mix of controllers across missions between vertices)",
        ),
        "on_front_energy": (
            "",
            "true on the family's hull of mean Σu² against mean error (a vertex of its lower convex hull)",
        ),
        "scenario_point": ("", "true for the scenario's own α and β (in the beta family)"),
        "on_single_front": (
            "",
            "true on the family's single-controller front of mean joules against mean error (no evaluated "
            "controller of the family has both fewer joules and less error): the front the figure draws",
        ),
        "on_single_front_energy": ("", "the same for mean Σu² against mean error"),
        "round": ("", "the refinement round that ran the point (0: the grid; frontier.json: refinement)"),
        "source": (
            "",
            "the sweep folder that ran it, e.g. alpha_beta/refine-2 (another family's for a point copied from "
            "a family this one holds)",
        ),
    }
)

# --- frontier_summary.csv of `frontier`: one row per (error level, family)
FRONTIER_SUMMARY = _group(
    {
        "error_level": ("m", "the error level"),
        "family": ("", "the family"),
        "energy_j": (
            "J",
            "the least mean joules of a single evaluated controller of the family whose mean error is within "
            "the level (the controller_* columns name it; empty when none is)",
        ),
        "energy_j_evaluated": ("J", "the same as energy_j (its name before the single-controller reading)"),
        "energy": ("N²", "the least mean Σu² of a single evaluated controller within the level"),
        "best_sumsq_family": (
            "",
            "the Σu² family (alpha, beta, alpha_beta) whose best single controller within the level needs "
            "the fewest joules",
        ),
        "saving_vs_best_sumsq_pct": (
            "%",
            "joules saved by this family's controller against best_sumsq_family's (both single controllers)",
        ),
        "saving_vs_beta_pct": ("%", "joules saved by this family's controller against the beta family's"),
        "controller_alpha": ("m/N", "α of the controller energy_j reads"),
        "controller_beta": ("m²/N²", "β of that controller"),
        "controller_gamma": ("m²/J", "γ of that controller (0: the quadratic cost)"),
        "controller_error": ("m", "its mean error over the seeds (at most the level)"),
        "controller_error_std": ("m", "the standard deviation of its error over the seeds"),
        "controller_energy_j_std": ("J", "the standard deviation of its joules over the seeds"),
        "energy_j_hull": (
            "J",
            "joules along the family's hull at the level: a mix of two controllers across missions, not one "
            "controller (linear between its vertices; empty outside them)",
        ),
        "energy_hull": ("N²", "Σu² along the family's Σu² hull at the level"),
        "best_sumsq_family_hull": ("", "the Σu² family whose hull needs the fewest joules at the level"),
        "saving_vs_best_sumsq_hull_pct": ("%", "joules saved by this family's hull against best_sumsq_family_hull's"),
        "saving_vs_beta_hull_pct": ("%", "joules saved by this family's hull against the beta family's hull"),
    }
)

# --- tables.csv of `reproduce`: one row per published value
TABLES = _group(
    {
        "table": ("", "the paper's table, e.g. table_3"),
        "title": ("", "the table's title"),
        "metric": ("", "the metric column (as in metrics.csv)"),
        "column": ("", "the table's column: conventional, energy, or an uncertainty x"),
        "published": ("as metric", "the paper's value"),
        "mean": ("as metric", "mean over the seeds"),
        "std": ("as metric", "sample standard deviation over the seeds"),
        "seeds": ("", "seeds with a finite value"),
        "tolerance": ("as metric", "2·std plus half a unit of the published value's last digit"),
        "within_2std": ("", "true when |published − mean| ≤ tolerance"),
    }
)

# --- tune.csv: one row per evaluated (α, β)
TUNE = _group(
    {
        "alpha": ("m/N", "α of the point"),
        "beta": ("m²/N²", "β of the point"),
        "stage": ("", "coarse (the grid) or bisect"),
        "runs": ("", "seeds run"),
        "runs_ok": ("", "seeds whose status is ok"),
        "error_mean": ("m", "mean over seeds of the error metric held to the budget (tune.json: metric)"),
        "error_std": ("m", "its standard deviation over seeds"),
        "energy_mean": ("N² or J", "mean over seeds of the energy metric minimised (tune.json: energy_metric)"),
        "energy_std": ("N² or J", "its standard deviation over seeds"),
        "feasible": ("", "true when every seed ran ok and error_mean ≤ the budget"),
    }
)


@dataclass(frozen=True)
class FileRef:
    command: str
    description: str
    groups: tuple[dict[str, Column], ...]
    drop: tuple[str, ...] = ()  # names of the groups left out of this file

    @property
    def columns(self) -> dict[str, Column]:
        out: dict[str, Column] = {}
        for group in self.groups:
            out.update({k: v for k, v in group.items() if k not in self.drop})
        return out


FILES: dict[str, FileRef] = {
    "metrics.csv": FileRef("run", "one row per controller variant, the metrics of its closed loop", (METRICS,)),
    "trajectory.csv": FileRef("run", "one row per sample: t and r, then the columns of each variant", (TRAJECTORY,)),
    "sweep.csv": FileRef(
        "sweep",
        "one row per (cell, seed): the grid values and the swept variant's metrics",
        (SWEEP_ROW, METRICS),
        drop=("controller",),
    ),
    "sweep_summary.csv": FileRef(
        "sweep", "one row per cell: mean and std over the ok seeds of each summarised metric", (SUMMARY,)
    ),
    "pareto.csv": FileRef(
        "sweep",
        "the cells that no other cell beats in both mean energy and mean error, "
        "sorted by the energy axis; columns of sweep_summary.csv, and `knee`",
        (PARETO,),
    ),
    "stability.csv": FileRef("stability", "one row per (α, β) of the grid", (STABILITY,)),
    "margins.csv": FileRef(
        "stability",
        "one row per point (each variant's α and β, the controller's and the paper's, with the grid's p and "
        "m): the classical margins of the unconstrained loop; run.json's `margins` holds the same per variant",
        (MARGINS,),
    ),
    "solvers.csv": FileRef(
        "compare-solvers",
        "one row per (variant, back-end): agreement in shadow mode, timing, and the back-end's own closed loop",
        (SOLVERS,),
    ),
    "tables.csv": FileRef(
        "reproduce", "one row per published value of Tables 3-7, beside the reproduced mean ± std", (TABLES,)
    ),
    "tune.csv": FileRef("tune", "one row per evaluated (α, β) point", (TUNE,)),
    "frontier.csv": FileRef("frontier", "one row per evaluated point of the four families", (FRONTIER,)),
    "frontier_summary.csv": FileRef(
        "frontier", "one row per (error level, family): the joules each family needs", (FRONTIER_SUMMARY,)
    ),
}


def reference(file: str) -> dict[str, dict[str, str]]:
    """{name: {unit, description}} of one file, as run.json and sweep.json carry it."""
    return {name: col.as_dict() for name, col in FILES[file].columns.items()}


def expand(
    file: str, *, variants: Iterable[str] = (), fields: Iterable[str] = (), metrics: Iterable[str] = ()
) -> dict[str, Column]:
    """The reference of `file` with its placeholders filled in: `<variant>`, `<field>`, `<metric>`."""
    fill = {"variant": list(variants), "field": list(fields), "metric": list(metrics)}
    out: dict[str, Column] = {}
    for name, col in FILES[file].columns.items():
        holes = re.findall(r"<(\w+)>", name)
        if not holes:
            out[name] = col
            continue
        (hole,) = holes
        for value in fill[hole]:
            out[name.replace(f"<{hole}>", value)] = col
    return out


def describe(file: str, column: str, **fill) -> Column | None:
    """The reference entry of one concrete column (e.g. `z_energy` of trajectory.csv), or None."""
    return expand(file, **fill).get(column)


def outputs_markdown() -> str:
    """docs/outputs.md: every file and its columns, grouped by command."""
    lines = [
        "# What mpc-depth writes",
        "",
        "Generated from `mpc_depth/columns.py` by `make docs`; edit that file, not this one. "
        "Every column of every file, with its unit. `run.json` and `sweep.json` carry the same map "
        "(`columns`: `{name: {unit, description}}`).",
        "",
        "A name in angle brackets is filled in per file: `z_<variant>` is `z_energy`, `z_conventional`, …; "
        "`<field>` a swept field such as `controller.beta`; `<metric>_mean` one per summarised metric. "
        "CSV files are UTF-8 with a header row; floats are written as the shortest text that reads back "
        "to the same number, an empty cell is a missing value (NaN), and true/false are flags.",
        "",
    ]
    for file, ref in FILES.items():
        lines += [
            f"## {file}",
            "",
            f"Written by `mpc-depth {ref.command}`: {ref.description}.",
            "",
            "| column | unit | description |",
            "|---|---|---|",
        ]
        for name, col in ref.columns.items():
            when = f" ({col.when})" if col.when else ""
            text = f"{col.description}{when}".replace("|", "\\|")
            lines.append(f"| `{name}` | {col.unit or '—'} | {text} |")
        lines.append("")
    lines += [
        "## run.json",
        "",
        "Written by `mpc-depth run`: `scenario` (the resolved scenario, every field), `source` (the file), "
        "`overrides` (the --set values), `seed`, `metrics` (the rows of metrics.csv), `margins` (per variant, "
        "the unconstrained loop's margins with the keys and units of margins.csv less point, alpha and beta, "
        "for a controller fed the true state; a `note` instead for the electrical cost, whose law is not "
        "linear, and for a variant fed a `model`, `measured` or `kalman` state, whose estimate puts its own "
        "dynamics in the loop), `columns` (the "
        "reference of metrics.csv and trajectory.csv), and provenance: `versions` (mpc-depth, Python and "
        "the numerical packages), `platform`, `command`.",
        "",
        "## sweep.json",
        "",
        "Written by `mpc-depth sweep`: `name`, `source`, `base` (the base scenario's path), `set` (the "
        "sweep's own --set values, part of every row's `set`), `axes` (field: values), `seeds` (indices), "
        "`root_seed`, `noise_streams`, `variant`, `baseline`, `pareto` (the metrics of the front's axes), `fingerprint` (a hash that --resume checks), "
        "`columns` (the reference of sweep.csv, sweep_summary.csv and pareto.csv) and the provenance of run.json.",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    print(outputs_markdown(), end="")
