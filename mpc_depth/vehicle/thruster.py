"""The heave thrusters as numbers: the power map (W for a thrust), its convex envelope for the
electrical cost, and the dead band and lag the plant applies.

`ThrusterMap` is one object built from the scenario's `power.thruster:` section (`thruster_map`)
and shared by the metrics (energy.py), the electrical cost (control/cost.py) and the plant
(vehicle/plant.py's `ThrusterPlant`). The heave input u (N, positive down) is shared equally by
`count` thrusters; a thruster's forward thrust pushes down (+u) or, with `orientation: up`, up.

The power of the total thrust u is count·P₁(T) with T = ±u/count the thrust of one thruster in its
own sense (forward T ≥ 0):

- momentum: P₁ = k₁|T|^1.5, k₁ = 1/(η sqrt(2ρA)), reverse thrust over `reverse_efficiency_ratio` ρ
  (energy.py keeps this model's own arithmetic, so its numbers are those of before the maps);
- power law: P₁ = c_f T^e forward, c_r |T|^e reverse, so count·P₁(u/count) = c·count^(1−e)·|u|^e;
- table: P₁ interpolated linearly between the measured points, (0, 0) first. Linear
  interpolation is monotone (between two points it never leaves the interval of their powers, so
  the map rises wherever the data rise and adds no overshoot), and it is the data as measured,
  convex or not: the metrics use it as it is.

Zero-order hold: u(k) is held over its sample, so the energy of the run is Σ_k count·P₁(u_k/count)·Tc,
exactly, for any of the maps (`energy_j`).

The electrical cost needs a convex map. A power law with e > 1 is convex (power cones); a table need
not be, so the cost uses its lower convex envelope on the signed thrust axis: the lower hull of the
points (−reverse, 0, forward), which lies under every point and touches the hull's vertices, as the
maximum of its segments' lines a_j u + b_j (`envelope`). Its largest gap to the data is reported
(`envelope_gap`) and warned about past 5 % of the table's largest power.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

ENVELOPE_WARN = 0.05  # the envelope's largest gap, as a share of the table's largest power, past which a run warns


@dataclass(frozen=True)
class Envelope:
    """The lower convex envelope of a table as lines: P_env(u) = max_j (slope_j·u + intercept_j) for
    the total heave thrust u (N) and power (W), over the box [u_low, u_high] the table spans."""

    slope: np.ndarray  # W/N, increasing
    intercept: np.ndarray  # W
    vertices: np.ndarray  # (u, P) of the hull's vertices, u increasing
    u_low: float
    u_high: float

    def __call__(self, u) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        return np.max(self.slope * u[..., None] + self.intercept, axis=-1)


@dataclass(frozen=True)
class ThrusterMap:
    """The heave thrusters' power map, limits, dead band and lag (the module docstring)."""

    model: str  # momentum | power_law | table
    count: int = 1
    orientation: str = "down"  # forward thrust pushes down (+u) or up
    c_forward: float = 0.0  # momentum and power law: W per N^exponent, per thruster
    c_reverse: float = 0.0
    exponent: float = 1.5
    forward: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # table: (T N, P W), (0, 0) first
    reverse: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    deadband: float = 0.0  # N per thruster
    time_constant: float | None = None  # s

    @property
    def sign(self) -> float:
        """+1 when forward thrust is +u (down), −1 when it is −u."""
        return 1.0 if self.orientation == "down" else -1.0

    def per_thruster(self, t) -> np.ndarray:
        """P₁(t) in W for one thruster's signed thrust t (N, forward > 0), elementwise."""
        t = np.asarray(t, dtype=float)
        a = np.abs(t)
        if self.model == "table":
            fwd = np.interp(a, self.forward[:, 0], self.forward[:, 1])
            rev = np.interp(a, self.reverse[:, 0], self.reverse[:, 1])
            return np.where(t >= 0, fwd, rev)
        p = a**self.exponent
        return np.where(t >= 0, self.c_forward * p, self.c_reverse * p)

    def power(self, u) -> np.ndarray:
        """The thrusters' electrical power (W) for the total heave thrust u (N): count·P₁(±u/count)."""
        u = np.asarray(u, dtype=float)
        return self.count * self.per_thruster(self.sign * u / self.count)

    def energy_j(self, u, sample_time: float) -> np.ndarray:
        """Σ_k P(u_k)·Tc over the last axis: the exact energy of the zero-order-hold input."""
        return self.power(u).sum(axis=-1) * float(sample_time)

    # -- the plant's thrust ---------------------------------------------------------------------

    def produced(self, u: float) -> float:
        """The thrust the dead band lets through (N, total): 0 when one thruster's share is below it."""
        if self.deadband > 0.0 and abs(u) < self.deadband * self.count:
            return 0.0 * u
        return u

    # -- the electrical cost ---------------------------------------------------------------------

    def points(self) -> np.ndarray:
        """The table's points on the total signed thrust axis (u N, P W), u increasing, (0, 0) once."""
        if self.model != "table":
            raise ValueError(f"model {self.model} has no table points")
        s, n = self.sign, self.count
        fwd = np.column_stack([s * n * self.forward[:, 0], n * self.forward[:, 1]])
        rev = np.column_stack([-s * n * self.reverse[:, 0], n * self.reverse[:, 1]])
        pts = np.vstack([fwd[fwd[:, 0] != 0], rev[rev[:, 0] != 0], [[0.0, 0.0]]])
        return pts[np.argsort(pts[:, 0], kind="stable")]

    def envelope(self) -> Envelope:
        """The lower convex envelope of the table (module docstring): Andrew's monotone chain on the
        points sorted by thrust, keeping the lower hull."""
        pts = self.points()
        hull: list[tuple[float, float]] = []
        for u, p in pts:
            while len(hull) >= 2:
                (u1, p1), (u2, p2) = hull[-2], hull[-1]
                if (u2 - u1) * (p - p1) - (p2 - p1) * (u - u1) <= 0.0:  # hull[-1] on or above the chord
                    hull.pop()
                else:
                    break
            hull.append((float(u), float(p)))
        v = np.array(hull)
        slope = np.diff(v[:, 1]) / np.diff(v[:, 0])
        intercept = v[:-1, 1] - slope * v[:-1, 0]
        return Envelope(slope=slope, intercept=intercept, vertices=v, u_low=float(v[0, 0]), u_high=float(v[-1, 0]))

    def power_law_fit(self, exponent: float = 1.5) -> dict:
        """The least-squares power law through a table's points, one thruster, each side:
        c = Σ P·T^e / Σ T^(2e) minimises Σ (P − c·T^e)² over the points with T > 0, so the fit is the
        table's `model: power_law` (`c_forward`, `c_reverse`, `exponent`). With each side's RMS
        residual as a share of its RMS power."""
        if self.model != "table":
            raise ValueError(f"model {self.model} has no table points to fit")
        out: dict = {"exponent": float(exponent)}
        for side, pts in (("forward", self.forward), ("reverse", self.reverse)):
            t, p = pts[pts[:, 0] > 0, 0], pts[pts[:, 0] > 0, 1]
            basis = t**exponent
            c = float(p @ basis / (basis @ basis))
            out[f"c_{side}"] = c
            out[f"rms_share_{side}"] = float(np.sqrt(np.mean((p - c * basis) ** 2) / np.mean(p**2)))
        return out

    def envelope_gap(self) -> dict:
        """The envelope's largest gap to the table: W, as a share of the table's largest power, and where."""
        pts = self.points()
        env = self.envelope()
        gap = pts[:, 1] - env(pts[:, 0])
        i = int(np.argmax(gap))
        top = float(pts[:, 1].max())
        return {
            "envelope_gap_w": float(max(gap[i], 0.0)),
            "envelope_gap_share": float(max(gap[i], 0.0) / top) if top > 0 else 0.0,
            "envelope_gap_at_n": float(pts[i, 0]),
            "envelope_segments": int(len(env.slope)),
        }


def thruster_map(spec, reverse_efficiency_ratio: float = 1.0) -> ThrusterMap:
    """The ThrusterMap of a scenario's `power.thruster:` section (config/thruster.py's ThrusterSpec)."""
    common = {
        "count": int(spec.count),
        "orientation": spec.orientation,
        "deadband": float(spec.deadband),
        "time_constant": None if spec.time_constant is None else float(spec.time_constant),
    }
    if spec.model == "momentum":
        k1 = 1.0 / (spec.efficiency * math.sqrt(2.0 * spec.density * spec.disc_area))
        return ThrusterMap(
            model="momentum", c_forward=k1, c_reverse=k1 / float(reverse_efficiency_ratio), exponent=1.5, **common
        )
    if spec.model == "power_law":
        return ThrusterMap(
            model="power_law",
            c_forward=float(spec.c_forward),
            c_reverse=float(spec.c_reverse),
            exponent=float(spec.exponent),
            **common,
        )
    return ThrusterMap(model="table", forward=with_origin(spec.forward), reverse=with_origin(spec.reverse), **common)


def with_origin(points) -> np.ndarray:
    """A side's (T, P) points as an array with (0, 0) first (added unless the table has it)."""
    a = np.asarray(points, dtype=float).reshape(-1, 2)
    if a.shape[0] == 0 or a[0, 0] != 0.0:
        a = np.vstack([[0.0, 0.0], a])
    return a


def thruster_metadata(scenario) -> dict:
    """run.json's `thruster` entry for a table map: its model, count and the envelope's largest gap
    (ThrusterMap.envelope_gap); {} for the other models (their maps are convex: no envelope)."""
    spec = scenario.power.thruster
    if spec.model != "table" or scenario.plant.input == "fin":
        return {}
    tmap = thruster_map(spec)
    return {"thruster": {"model": "table", "count": int(spec.count), "source": spec.source, **tmap.envelope_gap()}}


def envelope_warnings(scenario) -> list[str]:
    """One message when a variant's electrical cost uses a table's envelope whose largest gap to the
    data is over ENVELOPE_WARN of the table's largest power."""
    meta = thruster_metadata(scenario).get("thruster")
    if meta is None or meta["envelope_gap_share"] <= ENVELOPE_WARN:
        return []
    users = [n for n, s in scenario.variants() if s.cost == "electrical" and s.gamma > 0]
    if not users:
        return []
    return [
        f"the electrical cost of {', '.join(map(repr, users))} prices thrust by the table's convex envelope, "
        f"which lies up to {meta['envelope_gap_w']:.4g} W ({100 * meta['envelope_gap_share']:.1f} % of the "
        f"table's largest power) under the data at {meta['envelope_gap_at_n']:.4g} N; the joules use the data"
    ]
