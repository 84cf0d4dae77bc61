"""A scenario run end to end: every variant through the closed loop, then one metrics row each."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .energy import scenario_power_metrics
from .metrics import COLUMNS, EXTRA_COLUMNS, reduction_pct, trajectory_metrics
from .reference import first_step
from .simulate import Trajectory, simulate_variant


@dataclass
class RunResult:
    scenario: object
    seed: int
    trajectories: dict[str, Trajectory]
    rows: list[dict]  # one per variant, keys COLUMNS + EXTRA_COLUMNS


def metric_rows(scenario, trajectories: dict[str, Trajectory], seed: int) -> list[dict]:
    """One row per variant with the columns of metrics.csv; reduction against the baseline."""
    step = first_step(scenario.reference, scenario.initial.depth)
    settings = dict(scenario.variants())
    baseline = scenario.baseline_name
    base_metrics = None
    rows = []
    for name, traj in trajectories.items():
        s = settings[name]
        m = trajectory_metrics(traj, error_window=scenario.error_window, steady_windows=scenario.metrics.steady_windows,
                               step=step, band=scenario.metrics.settling_band, u_max=s.u_max)
        m.update(scenario_power_metrics(traj.u, scenario))
        if name == baseline:
            base_metrics = m
        rows.append({
            "scenario": scenario.name, "controller": name, "alpha": s.alpha, "beta": s.beta,
            "prediction_horizon": s.prediction_horizon, "control_horizon": s.control_horizon, "solver": s.solver,
            "seed": seed, **m, "u_max": s.u_max, "state": s.state, "reference_preview": s.reference_preview,
            "uncertainty": scenario.plant.uncertainty, "noise_std": scenario.noise.sigma, "baseline": baseline,
            "u_trim": s.u_trim, "disturbed": scenario.disturbance.active,
        })
    base_energy = base_metrics["energy"] if base_metrics is not None else math.nan
    base_j = base_metrics["energy_j"] if base_metrics is not None else math.nan
    for row in rows:
        row["baseline_energy"] = base_energy
        row["reduction_pct"] = reduction_pct(base_energy, row["energy"])
        row["baseline_energy_j"] = base_j
        row["reduction_j_pct"] = reduction_pct(base_j, row["energy_j"])
    order = COLUMNS + EXTRA_COLUMNS
    return [{key: row[key] for key in order} for row in rows]


def run_scenario(scenario, seed: int | None = None, progress=None) -> RunResult:
    """Every variant of `scenario` on the same noise (seed: the scenario's unless given)."""
    seed = scenario.seed if seed is None else seed
    trajectories = {}
    for name, settings in scenario.variants():
        trajectories[name] = simulate_variant(scenario, name, settings, seed)
        if progress is not None:
            progress(name)
    return RunResult(scenario, seed, trajectories, metric_rows(scenario, trajectories, seed))
