"""Electrical energy of a run, beside the paper's Σu² proxy: a thruster model and a hotel load.

Thruster: momentum (actuator-disc) theory at zero advance speed. A propeller of disc area A in
water of density ρ producing thrust T needs the ideal induced power |T|^1.5 / sqrt(2ρA); the
electrical power is that divided by an overall efficiency η (propeller figure of merit × motor ×
driver). With the heave thrust shared equally by n thrusters,

    P(T) = n (|T|/n)^1.5 / (η sqrt(2ρA)) = |T|^1.5 / (η sqrt(2ρA n))

and the run's electrical energy is Σ_k (P(u_k) + P_hotel) Tc, exact for the zero-order-hold input
(u_k is held over its sample and P depends only on |u|). The model holds while the vehicle's heave
speed is small against the induced velocity sqrt(|T|/(2ρA)) (≈ 1 m/s at 16 N for the default disc;
the paper's vehicle moves at under 0.08 m/s). Defaults (scenario `power:`): ρ = 1025 kg/m³, one
100 mm propeller (A = 7.854e-3 m²), η = 0.5, no hotel load, no battery.

Reverse thrust: many thrusters give less thrust in reverse for the same power. With
`power.reverse_efficiency_ratio` ρ (reverse efficiency over forward, default 1) a negative thrust
(u < 0, towards smaller depth) draws P(|u|)/ρ. Every joule metric and the electrical cost
(cost.py) use this one model.

Because P grows as |T|^1.5 and Σu² as T², a controller can lower Σu² and still draw more electrical
energy (it spreads thrust thinly over more samples); `energy_warnings` says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

J_PER_WH = 3600.0


def thrust_power_coefficient(density: float, disc_area: float, efficiency: float, count: int = 1) -> float:
    """k in P = k |T|^1.5 (W per N^1.5): 1 / (η sqrt(2 ρ A n))."""
    return 1.0 / (efficiency * math.sqrt(2.0 * density * disc_area * count))


def thruster_power(
    u: np.ndarray,
    density: float,
    disc_area: float,
    efficiency: float,
    count: int = 1,
    reverse_efficiency_ratio: float = 1.0,
) -> np.ndarray:
    """Electrical power (W) of the thrusters for each thrust in `u` (N); a negative thrust draws
    1/reverse_efficiency_ratio times the power of the same forward thrust."""
    u = np.asarray(u, dtype=float)
    p = np.abs(u)
    root = np.sqrt(p)
    p *= thrust_power_coefficient(density, disc_area, efficiency, count)  # k·|u|·sqrt|u|, in place: a
    p *= root  # sweep takes it of thousands of runs
    if reverse_efficiency_ratio != 1.0:
        p = np.where(u < 0, p / reverse_efficiency_ratio, p)
    return p


def power_metrics(
    u: np.ndarray,
    sample_time: float,
    *,
    density: float,
    disc_area: float,
    efficiency: float,
    count: int = 1,
    hotel_load_w: float = 0.0,
    battery_wh: float | None = None,
    reverse_efficiency_ratio: float = 1.0,
) -> dict:
    """thruster_energy_j, energy_j (thrusters + hotel), energy_wh, mean_power_w and endurance_h
    (battery_wh / mean_power_w; NaN without a battery) of a run with input `u` held per sample:
    floats for one run, arrays for a stack of runs (samples on the last axis)."""
    u = np.asarray(u, dtype=float)
    thrust_j = (
        thruster_power(u, density, disc_area, efficiency, count, reverse_efficiency_ratio).sum(axis=-1) * sample_time
    )
    return _columns(thrust_j, u, sample_time, hotel_load_w, battery_wh)


def map_power_metrics(
    u: np.ndarray, sample_time: float, tmap, *, hotel_load_w: float = 0.0, battery_wh: float | None = None
) -> dict:
    """`power_metrics` with the thrusters' power from a ThrusterMap (vehicle/thruster.py: a power law
    or a measured table), exact for the zero-order-hold input: Σ_k P(u_k)·Tc."""
    u = np.asarray(u, dtype=float)
    return _columns(tmap.energy_j(u, sample_time), u, sample_time, hotel_load_w, battery_wh)


def _columns(thrust_j, u: np.ndarray, sample_time: float, hotel_load_w: float, battery_wh: float | None) -> dict:
    """The POWER_COLUMNS from the thrusters' joules of each run (samples on u's last axis)."""
    duration = u.shape[-1] * float(sample_time)
    total_j = thrust_j + float(hotel_load_w) * duration
    with np.errstate(divide="ignore", invalid="ignore"):
        mean_w = total_j / duration if duration > 0 else np.full(np.shape(total_j), math.nan)
        if battery_wh is None:
            endurance = np.full(np.shape(total_j), math.nan)
        else:
            endurance = np.where(
                mean_w > 0,
                float(battery_wh) / np.where(mean_w > 0, mean_w, 1.0),
                np.where(np.isnan(mean_w), math.nan, math.inf),
            )
    out = {
        "thruster_energy_j": thrust_j,
        "energy_j": total_j,
        "energy_wh": total_j / J_PER_WH,
        "mean_power_w": mean_w,
        "endurance_h": endurance,
    }
    return {k: float(v) for k, v in out.items()} if u.ndim == 1 else out


POWER_COLUMNS = ("thruster_energy_j", "energy_j", "energy_wh", "mean_power_w", "endurance_h")


def scenario_power_metrics(u: np.ndarray, scenario) -> dict:
    """`power_metrics` with the scenario's `power:` section and sample time; NaN for a plant whose
    input is a fin angle (plant.input fin: no thrust to price)."""
    if scenario.plant.input == "fin":
        shape = np.shape(u)[:-1]
        return {k: (math.nan if not shape else np.full(shape, math.nan)) for k in POWER_COLUMNS}
    p = scenario.power
    t = p.thruster
    if t.model != "momentum":
        from mpc_depth.vehicle.thruster import thruster_map

        return map_power_metrics(
            u, scenario.sample_time, thruster_map(t), hotel_load_w=p.hotel_load_w, battery_wh=p.battery_wh
        )
    return power_metrics(
        u,
        scenario.sample_time,
        density=t.density,
        disc_area=t.disc_area,
        efficiency=t.efficiency,
        count=t.count,
        hotel_load_w=p.hotel_load_w,
        battery_wh=p.battery_wh,
        reverse_efficiency_ratio=p.reverse_efficiency_ratio,
    )


def scenario_power_coefficient(scenario_power) -> float:
    """k in P = k |T|^1.5 (W per N^1.5) for a scenario's `power:` section (forward thrust, model
    momentum; a power law's k = c_forward·count^(1−exponent) on |T|^exponent)."""
    t = scenario_power.thruster
    if t.model == "power_law":
        return float(t.c_forward) * float(t.count) ** (1.0 - float(t.exponent))
    if t.model != "momentum":
        raise ValueError(f"thruster model {t.model} has no power coefficient (its map is a table)")
    return thrust_power_coefficient(t.density, t.disc_area, t.efficiency, t.count)


def energy_warnings(rows: Sequence[dict]) -> list[str]:
    """One message per variant whose Σu² is below its baseline's while its electrical energy is above.

    `rows` are metrics rows (experiment.metric_rows): they carry `energy`, `baseline_energy`,
    `energy_j` and `baseline_energy_j`."""
    out = []
    for r in rows:
        e, e0 = r["energy"], r["baseline_energy"]
        j, j0 = r["energy_j"], r["baseline_energy_j"]
        if r["controller"] == r["baseline"] or any(isinstance(x, float) and math.isnan(x) for x in (e, e0, j, j0)):
            continue
        if e < e0 and j > j0:
            out.append(
                f"variant {r['controller']!r} lowers Σu² by {100 * (e0 - e) / e0:.1f} % against "
                f"{r['baseline']!r} but raises the electrical energy by {100 * (j - j0) / j0:.1f} % "
                f"({j:.4g} J against {j0:.4g} J; thruster power grows as |T|^1.5, not T²)"
            )
    return out
