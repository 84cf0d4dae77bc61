"""Disturbances of the plant, as arrays for the closed loop: a buoyancy offset, a vertical current
(constant or first-order Gauss–Markov) and a wave-induced heave force (a sum of sinusoids).

The plant (plant.HeavePlant.step_forced) sees

    M z'' + (d1 + d2 |z' − w|)(z' − w) = u + f(t),     f(t) = −buoyancy + Σ a_i sin(2π t / T_i + φ_i)

with depth z positive down, so a positive buoyancy offset (a buoyant vehicle) pushes towards smaller
depth, and the current w (m/s, positive down) drags the vehicle through the damping of its velocity
relative to the water. The controller's design model knows none of this. Simplifications, said out
loud: the current is held constant over each sample (its own time scale is seconds to minutes, the
sample 1/6 s) and its acceleration (Froude–Krylov) force is left out; the wave force is taken at
the operating depth (no e^(−kz) decay over the run's depth changes) and evaluated at every RK4
stage, so it is integrated as a continuous force.

Gauss–Markov current: w(t) = mean + x(t), dx = −x/τ dt + σ sqrt(2/τ) dW, sampled exactly at the
sample times, x(k+1) = φ x(k) + σ sqrt(1 − φ²) ξ(k), φ = exp(−Tc/τ), x(0) ~ N(0, σ²) (stationary).
Its random numbers come from their own stream, `current_seed(seed)`, derived from the scenario's
seed, so adding a current does not change the measurement noise (and vice versa).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CURRENT_STREAM = 1  # spawn key of the current's random stream below the scenario's seed


@dataclass(frozen=True)
class PlantDisturbance:
    """The disturbance of one run as numbers: forces on the RK4 stage grid, the current per sample."""

    forces: np.ndarray  # n × (2·substeps + 1): f (N, positive down) at t_k + j·h/2, j = 0 … 2·substeps
    current: np.ndarray  # n: w (m/s, positive down), held over sample k


def current_seed(seed: int | np.random.SeedSequence) -> np.random.SeedSequence:
    """The current's own stream: SeedSequence(seed) with spawn key (CURRENT_STREAM,), independent of
    the measurement noise drawn from `default_rng(seed)`."""
    if isinstance(seed, np.random.SeedSequence):
        return np.random.SeedSequence(seed.entropy, spawn_key=tuple(seed.spawn_key) + (CURRENT_STREAM,))
    return np.random.SeedSequence(int(seed), spawn_key=(CURRENT_STREAM,))


def gauss_markov(
    n: int, sample_time: float, mean: float, std: float, time_constant: float, seed: int | np.random.SeedSequence
) -> np.ndarray:
    """n samples of a stationary first-order Gauss–Markov process (exact discretisation)."""
    rng = np.random.default_rng(current_seed(seed))
    xi = rng.standard_normal(n)
    phi = math.exp(-sample_time / time_constant)
    kick = std * math.sqrt(1.0 - phi * phi)
    x = np.empty(n)
    state = std * xi[0] if n else 0.0
    for k in range(n):
        if k:
            state = phi * state + kick * xi[k]
        x[k] = state
    return mean + x


def wave_force(t: np.ndarray, waves) -> np.ndarray:
    """Σ a_i sin(2π t / T_i + φ_i) (N) at the times `t`; `waves` has amplitude, period, phase."""
    t = np.asarray(t, dtype=float)
    f = np.zeros_like(t)
    for w in waves:
        f += w.amplitude * np.sin(2.0 * np.pi * t / w.period + w.phase)
    return f


def external_force(t: np.ndarray, spec) -> np.ndarray:
    """f(t) = −buoyancy + waves (N, positive down) for a scenario's `disturbance:` spec."""
    return wave_force(t, spec.waves) - float(spec.buoyancy)


def current_series(spec, n: int, sample_time: float, seed) -> np.ndarray:
    """The current (m/s) over n samples for a `disturbance.current` spec."""
    c = spec.current
    if c.kind == "constant":
        return np.full(n, float(c.velocity))
    return gauss_markov(n, sample_time, c.mean, c.std, c.time_constant, seed)


def plant_disturbance(spec, n: int, sample_time: float, substeps: int, seed) -> PlantDisturbance | None:
    """The arrays the closed loop needs, or None when the spec is inactive (the paper's plant)."""
    if not spec.active:
        return None
    j = np.arange(2 * substeps + 1) * (0.5 * sample_time / substeps)
    t = np.arange(n)[:, None] * sample_time + j[None, :]
    return PlantDisturbance(forces=external_force(t, spec), current=current_series(spec, n, sample_time, seed))
