"""A scenario run end to end: every variant through the closed loop, then one metrics row each."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mpc_depth.analysis.metrics import COLUMNS, EXTRA_COLUMNS, reduction_pct, stack_metrics
from mpc_depth.loop.simulate import Trajectory, simulate_variant
from mpc_depth.vehicle.energy import scenario_power_metrics
from mpc_depth.vehicle.reference import first_step

if TYPE_CHECKING:
    from mpc_depth.config.schema import Scenario


@dataclass
class RunResult:
    scenario: Scenario
    seed: int
    trajectories: dict[str, Trajectory]
    rows: list[dict]  # one per variant, keys COLUMNS + EXTRA_COLUMNS
    out_dir: Path | None = None  # where the API wrote the run's files, if it did


STACKED = ("r", "z", "y", "u", "active", "ok", "solve_time")  # the signals stacked_metrics reads


def run_metrics(
    scenario, trajectories: list[Trajectory], u_max: list[float], u_min: list[float] | None = None
) -> list[dict]:
    """The metric columns of runs of one scenario's length and metric settings (error windows,
    settling band, power model), one dict each: computed on the stacked runs at once. `u_min`: each
    run's lower input limit (None: every box symmetric, −u_max)."""
    if not trajectories:
        return []
    stack = {f: np.array([getattr(tr, f) for tr in trajectories]) for f in STACKED}
    return stacked_metrics(scenario, trajectories[0].t, stack, u_max, u_min)


def stacked_metrics(scenario, t, stack: dict, u_max: list[float], u_min: list[float] | None = None) -> list[dict]:
    """run_metrics on runs already stacked: `stack` holds the STACKED signals, runs × samples
    (the batch path's blocks come so), one contiguous row per run."""
    symmetric = u_min is None or all(lo == -hi for lo, hi in zip(u_min, u_max))
    m = stack_metrics(
        t,
        stack["r"],
        stack["z"],
        stack["y"],
        stack["u"],
        stack["active"],
        stack["ok"],
        stack["solve_time"],
        error_window=scenario.error_window,
        steady_windows=scenario.metrics.steady_windows,
        step=first_step(scenario.reference, scenario.initial.depth),
        band=scenario.metrics.settling_band,
        u_max=np.asarray(u_max, dtype=float),
        u_min=None if symmetric else np.asarray(u_min, dtype=float),
    )
    m.update(scenario_power_metrics(stack["u"], scenario))
    keys = list(m)
    columns = [np.asarray(m[k]).tolist() for k in keys]
    rows = [dict(zip(keys, values)) for values in zip(*columns)]
    for row in rows:
        row["solver_failures"] = int(row["solver_failures"])
    return rows


def metrics_key(scenario) -> tuple:
    """Runs of scenarios with equal keys can share one `run_metrics` call."""
    mt = scenario.metrics
    return (
        scenario.n_samples,
        scenario.sample_time,
        scenario.error_window,
        tuple(map(tuple, mt.steady_windows)),
        first_step(scenario.reference, scenario.initial.depth),
        mt.settling_band,
        scenario.initial.depth,
        scenario.power.model_dump_json(),
    )


def metric_rows(
    scenario,
    trajectories: dict[str, Trajectory],
    seed: int,
    computed: dict[str, dict] | None = None,
    settings: dict | None = None,
) -> list[dict]:
    """One row per variant with the columns of metrics.csv; reduction against the baseline.

    `computed` may hold a variant's `run_metrics` already (a sweep computes a batch's at once);
    a variant with computed metrics needs only its `diverged_at` of the trajectory. `settings`
    are the variants' settings, when they are not the scenario's own (a sweep cell's)."""
    settings = dict(scenario.variants()) if settings is None else settings
    baseline = scenario.baseline_name
    base_metrics = None
    rows = []
    for name, traj in trajectories.items():
        s = settings[name]
        m = (
            dict(computed[name])
            if computed and name in computed
            else run_metrics(scenario, [traj], [s.u_max], [s.lower])[0]
        )
        if name == baseline:
            base_metrics = m
        rows.append(
            {
                "scenario": scenario.name,
                "controller": name,
                "alpha": s.alpha,
                "beta": s.beta,
                "prediction_horizon": s.prediction_horizon,
                "control_horizon": s.control_horizon,
                "solver": s.solver,
                "seed": seed,
                **m,
                "u_max": s.u_max,
                "state": s.state,
                "reference_preview": s.reference_preview,
                "uncertainty": scenario.plant.uncertainty,
                "noise_std": scenario.noise.sigma,
                "baseline": baseline,
                "u_trim": s.u_trim,
                "disturbed": scenario.disturbance.active,
                "diverged_at": math.nan if traj.diverged_at is None else traj.diverged_at,
            }
        )
    base_energy = base_metrics["energy"] if base_metrics is not None else math.nan
    base_j = base_metrics["energy_j"] if base_metrics is not None else math.nan
    for row in rows:
        row["baseline_energy"] = base_energy
        row["reduction_pct"] = reduction_pct(base_energy, row["energy"])
        row["baseline_energy_j"] = base_j
        row["reduction_j_pct"] = reduction_pct(base_j, row["energy_j"])
    order = COLUMNS + EXTRA_COLUMNS
    return [{key: row[key] for key in order} for row in rows]


def diverged(result: RunResult) -> list[tuple[str, float]]:
    """(variant, time) of each variant whose loop stopped on a runaway or non-finite state."""
    return [(name, tr.diverged_at) for name, tr in result.trajectories.items() if tr.diverged_at is not None]


def unsolved(result: RunResult) -> list[tuple[str, int]]:
    """(variant, samples) of each variant that ran but had no solve succeed: its inputs are the
    failure policy's (`on_failure`), not its controller's, so its numbers describe no controller."""
    return [
        (row["controller"], row["solver_failures"])
        for row, tr in zip(result.rows, result.trajectories.values())
        if tr.diverged_at is None and len(tr.ok) and row["solver_failures"] >= len(tr.ok)
    ]


def run_scenario(scenario, seed: int | None = None, progress=None) -> RunResult:
    """Every variant of `scenario` on the same noise (seed: the scenario's unless given)."""
    seed = scenario.seed if seed is None else seed
    trajectories = {}
    for name, settings in scenario.variants():
        trajectories[name] = simulate_variant(scenario, name, settings, seed)
        if progress is not None:
            progress(name)
    return RunResult(scenario, seed, trajectories, metric_rows(scenario, trajectories, seed))
