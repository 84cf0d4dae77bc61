"""Energy–error frontiers of the knobs: how many joules each way of tuning the MPC needs for a
tracking error, read as single controllers an engineer can pick.

Four families of controllers, each a sweep (sweep.make_sweep / run_sweep, one subfolder of the
output each, so resumable, parallel and Dask-able) over the same noise seeds (the sweeps' common
streams, SeedSequence(root_seed)):

* `alpha`: β = 0, γ = 0, α varied (the input-increment weight alone);
* `beta`: α as in the scenario, β varied (the paper's knob; the scenario's own β is a point);
* `alpha_beta`: α × β (the α grid holds the scenario's α and the β grid 0, so this family holds
  the points of `alpha` and `beta`);
* `electrical`: `cost: electrical`, α × β × γ in two sweeps: α × γ for γ > 0 at β = 0
  (`electrical/`; α × β × γ when ELECTRICAL_WITH_BETA), and its γ = 0 slice, α × β
  (`electrical_gamma0/`). At γ = 0 the electrical cost is the quadratic cost (the same loop to
  1e-6 N, tests/test_electrical.py), so that slice runs as the quadratic cost on the QP back-end
  (the batch path): it is the `alpha_beta` family's points, on the same seeds. The family therefore
  holds every Σu² family's points.

The Σu² families (and the γ = 0 slice) run the box-constrained QP (`--qp-solver`, DAQP by default,
or the scenario's back-end when it is an exact one), the electrical family's γ > 0 points
ELECTRICAL_SOLVER (`--conic-solver`; the compiled native solver, on the batch path), so that every family
puts the same box on the inputs of the horizon. The clipped closed form is a different controller
when the bound is active (a few per cent of energy on the paper step), so it is used only if asked
for.

Two readings of a family's points (mean joules against mean error over the seeds):

* **the single-controller front** (`single_front`): the non-dominated evaluated controllers, each
  with its α, β, γ. At an error level it reads the least mean joules of an evaluated controller
  whose mean error is within the level (`best_within`), and names it. This is the front the figure
  draws first, `frontier_summary.csv` reads (`energy_j`, `controller_*`) and the refinement fills
  in; every saving this module states is between two such controllers.
* **the hull** (`front`): the lower convex hull of the points, the least mean joules at a mean error
  when each mission may run any of the family's controllers (one controller on a fraction of the
  missions and another on the rest mixes both means linearly). It is a mix of controllers across
  missions, not a controller; its readings are the `*_hull` columns.

A family that holds another's points needs no more joules at any level under either reading (a
minimum over more points; a hull of more points).

**Adaptive refinement** (`refine_family`): where two neighbouring points of a family's
single-controller front are more than `gap_error` (default 0.5 mm) apart in mean error *and* more
than `gap_joules_pct` (default 2 %, of the larger) apart in mean joules, the knobs between them are
bisected (each knob in log space when both ends are > 0, else linearly: 0 and β give β/2) and the new
controllers run on the same seeds, round after round, until no such gap remains or the budget of
new points per family is spent. Besides the straight path between the two, the corners between them
and the paths through those, a knob at a time, are bisected (`candidates`): a front of several knobs
may turn from one knob to another between two points. A gap none of whose candidates, REFINE_DEPTH
levels deep, is on the front between them stays, and is recorded as such. So every reading of a refined front is within 0.5 mm of
error, or 2 % of joules, of its neighbour. The new points of `alpha` and `beta` are also points of
`alpha_beta`, and those of the three Σu² families points of `electrical` (its γ = 0 slice): they are
copied there (the same loop on the same seeds), so the order between the families holds after
refinement; likewise a γ = 0 point the electrical refinement runs is copied into alpha_beta (and
into alpha or beta when it is theirs), so a saving is never a refinement the other family missed.
Each round is one sweep, `<family>/refine-<round>/` (resumable like the others).

`frontier_summary.csv` gives the joules at the levels, with the saving of each family against the
best Σu² family and against `beta`, on both readings; `compare_fronts` checks the electrical front
against the lower envelope of the Σu² fronts at every front point, where all fronts overlap and
wherever the electrical front and a Σu² front do, and names the controllers at the largest saving.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mpc_depth.errors import ArgumentError
from mpc_depth.output.results import make_dirs
from mpc_depth.studies.grids import frontier_alphas, frontier_betas, input_scale, require_thrust

FAMILIES = ("alpha", "beta", "alpha_beta", "electrical")
SUMSQ_FAMILIES = ("alpha", "beta", "alpha_beta")
FAMILY_LABELS = {
    "alpha": "α alone (β = 0)",
    "beta": "β at the scenario's α (the paper's knob)",
    "alpha_beta": "α × β",
    "electrical": "electrical cost (γ ≥ 0: power in the cost)",
}
GAMMA0 = "electrical_gamma0"  # the subfolder of the electrical family's γ = 0 slice
SWEEP_FILES = ("sweep.csv", "sweep.json", "sweep_summary.csv", "pareto.csv", "pareto.png")
OUTPUTS = ("frontier.csv", "frontier_summary.csv", "frontier.png", "frontier.json")

# The back-end of the electrical family's γ > 0 points (the power term), the one place it is named:
# "native", the compiled solver (kernel.power_qp) on the batch path; clarabel and scs give the same
# front (every γ > 0 point to 3.7e-10 relative on the paper step) at about 6× the time.
ELECTRICAL_SOLVER = "native"
# The default electrical grid: True sweeps α × β × γ (γ > 0 with β > 0 too), False γ > 0 at β = 0 only
# (α × γ; --no-electrical-beta). On the batch path the fuller grid costs seconds; on Clarabel it is
# K times the γ > 0 runs, about 25–40 more minutes on the paper step with 3 seeds. The refinement
# reaches β > 0 with γ > 0 either way, between a γ > 0 and a β > 0 neighbour.
ELECTRICAL_WITH_BETA = True

# Adaptive refinement's defaults (module docstring): a gap is more than GAP_ERROR (m) of mean error
# and more than GAP_JOULES_PCT (%) of mean joules between neighbours of a single-controller front
GAP_ERROR = 5e-4
GAP_JOULES_PCT = 2.0
REFINE_BUDGET = 100  # new points per family
REFINE_DEPTH = 4  # bisection levels tried per gap (1/2; 1/4, 3/4; …: 15 points) before it is left as found


def default_gammas(points: int) -> list[float]:
    return [0.0] + [float(g) for g in np.geomspace(1e-4, 0.03, max(points - 1, 1))]


@dataclass
class FrontPoint:
    """One evaluated point of a family: its settings and means over the seeds."""

    family: str
    alpha: float
    beta: float
    gamma: float
    seeds: int
    runs_ok: int
    energy_j_mean: float
    energy_j_std: float
    energy_mean: float
    energy_std: float
    error_mean: float
    error_std: float
    scenario_point: bool = False  # the scenario's own α and β (the paper's point on its scenarios)
    on_front: bool = False  # a vertex of its family's hull of joules against error
    on_front_energy: bool = False  # a vertex of its family's hull of Σu² against error
    on_single_front: bool = False  # on its family's single-controller front of joules against error
    on_single_front_energy: bool = False  # on its family's single-controller front of Σu² against error
    round: int = 0  # the refinement round that ran it (0: the grid)
    source: str = ""  # the sweep folder that ran it, relative to the frontier's (a copy: another family's)

    @property
    def knobs(self) -> tuple[float, float, float]:
        return (self.alpha, self.beta, self.gamma)

    @property
    def ok(self) -> bool:
        return self.runs_ok == self.seeds


@dataclass
class FrontierResult:
    scenario: str
    variant: str
    metric: str
    seeds: int
    root_seed: int
    qp_solver: str
    conic_solver: str
    scenario_alpha: float
    scenario_beta: float
    points: list[FrontPoint]
    levels: list[float]
    summary: list[dict]
    check: dict  # compare_fronts on the single-controller fronts: the electrical against the Σu² envelope
    notes: list[str] = field(default_factory=list)
    out_dir: Path | None = None  # where the API wrote the frontier's files, if it did
    written: list[Path] = field(default_factory=list)  # those files
    check_hull: dict = field(default_factory=dict)  # the same on the hulls (mixes of controllers)
    refinement: dict = field(default_factory=dict)  # refinement_record: tolerances, budget, rounds, gaps left

    def family(self, name: str) -> list[FrontPoint]:
        return [p for p in self.points if p.family == name]


def describe(p: FrontPoint | None, metric: str = "error") -> dict | None:
    """A controller as frontier.json names it: its knobs, and mean ± std over seeds of error and joules."""
    if p is None:
        return None
    return {
        "family": p.family,
        "alpha": p.alpha,
        "beta": p.beta,
        "gamma": p.gamma,
        f"{metric}_mean": p.error_mean,
        f"{metric}_std": p.error_std,
        "energy_j_mean": p.energy_j_mean,
        "energy_j_std": p.energy_j_std,
    }


def controller_text(p: FrontPoint) -> str:
    """α, β, γ of a controller, e.g. 'α 0.0535, β 0, γ 0.00173'."""
    return f"α {p.alpha:.3g}, β {p.beta:.3g}, γ {p.gamma:.3g}"


# ---------------------------------------------------------------------------------------------
# fronts and readings


def _ok_finite(p: FrontPoint, energy: str) -> bool:
    return p.ok and math.isfinite(p.error_mean) and math.isfinite(getattr(p, f"{energy}_mean"))


def single_front(points: Sequence[FrontPoint], energy: str = "energy_j") -> list[FrontPoint]:
    """A family's single-controller front, by error up (so energy down): its evaluated points that no
    other beats in both mean energy and mean error. Points with a failed run are left out; of points
    with equal values one is kept (the first)."""
    from mpc_depth.analysis.pareto import non_dominated

    x = np.array([getattr(p, f"{energy}_mean") for p in points], dtype=float)
    y = np.array([p.error_mean for p in points], dtype=float)
    x = np.where(np.array([p.ok for p in points], dtype=bool), x, np.nan)
    mask = non_dominated(x, y)
    out: list[FrontPoint] = []
    for p in sorted((p for p, m in zip(points, mask) if m), key=lambda p: (p.error_mean, getattr(p, f"{energy}_mean"))):
        if out and out[-1].error_mean == p.error_mean:
            continue  # the same values as the last one (a tie kept by non_dominated)
        out.append(p)
    return out


def best_within(points: Sequence[FrontPoint], level: float, energy: str = "energy_j") -> FrontPoint | None:
    """The evaluated controller of least mean energy among those whose mean error is within `level`
    (an error budget), the lesser error on a tie; None when there is none."""
    ok = [p for p in points if _ok_finite(p, energy) and p.error_mean <= level]
    return min(ok, key=lambda p: (getattr(p, f"{energy}_mean"), p.error_mean)) if ok else None


def least_evaluated(points: Sequence[FrontPoint], level: float, energy: str = "energy_j") -> float:
    """The least mean energy among evaluated points whose mean error is within `level` (a budget)."""
    p = best_within(points, level, energy)
    return math.nan if p is None else float(getattr(p, f"{energy}_mean"))


def front(points: Sequence[FrontPoint], energy: str = "energy_j") -> list[FrontPoint]:
    """A family's hull, by error: the vertices of the lower convex hull of its points (mean energy
    against mean error, both minimised) from the least error to the least energy, a mix of
    controllers across missions between them. Points with a failed run are left out; of points with
    equal values one is kept; points on a segment are not vertices."""
    hull: list[FrontPoint] = []
    for p in single_front(points, energy):  # by error up, energy down: keep the left turns (Andrew's monotone chain)
        while len(hull) >= 2 and _not_below(hull[-2], hull[-1], p, energy):
            hull.pop()
        hull.append(p)
    return hull


def _not_below(a: FrontPoint, b: FrontPoint, c: FrontPoint, energy: str) -> bool:
    """True when b is on or above the chord from a to c (errors a < b ≤ c)."""
    ja, jb, jc = (getattr(p, f"{energy}_mean") for p in (a, b, c))
    return (jb - ja) * (c.error_mean - a.error_mean) >= (jc - ja) * (b.error_mean - a.error_mean)


def energy_at(front_points: Sequence[FrontPoint], level: float, energy: str = "energy_j") -> float:
    """The energy a hull needs at error `level`: linear between its vertices, NaN outside them."""
    if not front_points:
        return math.nan
    e = np.array([p.error_mean for p in front_points])
    j = np.array([getattr(p, f"{energy}_mean") for p in front_points])
    if level < e[0] or level > e[-1]:
        return math.nan
    return float(np.interp(level, e, j))


def overlap(fronts: dict[str, list[FrontPoint]]) -> tuple[float, float] | None:
    """The error range every non-empty front covers, or None. (A family's single-controller front
    and its hull start and end at the same points.)"""
    ranges = [(f[0].error_mean, f[-1].error_mean) for f in fronts.values() if f]
    if not ranges:
        return None
    lo, hi = max(r[0] for r in ranges), min(r[1] for r in ranges)
    return (lo, hi) if lo < hi else None


def default_levels(fronts: dict[str, list[FrontPoint]], count: int = 5) -> list[float]:
    """`count` error levels evenly inside the overlap of the fronts (its ends left out)."""
    span = overlap(fronts)
    if span is None:
        return []
    lo, hi = span
    return [float(lo + (hi - lo) * (i + 1) / (count + 1)) for i in range(count)]


def compare_fronts(fronts: dict[str, list[FrontPoint]], energy: str = "energy_j", reading: str = "single") -> dict:
    """The electrical front against the lower envelope of the Σu² fronts, at every front point (of
    either) where both are defined. `reading` "single": the fronts are single-controller fronts,
    read as the best controller within each error (defined between a front's least error and its
    last point's, so that no saving is read against a family's cheapest controller far below the
    error; a step function, so its extremes are at these points); "hull": hulls, read linearly between vertices
    (defined between a hull's ends; piecewise linear, so the same holds). Two ranges: `common`, where
    every front is defined (the range of the error levels), and `pairwise`, wherever the electrical
    front and at least one Σu² front are. In each, `max_saving_pct` and `min_saving_pct` (negative:
    more joules somewhere) and `never_worse`; on single fronts also the controllers at the largest
    saving (`max_saving_controller`, and `max_saving_against` of the best Σu² family)."""
    elec = fronts.get("electrical") or []
    others = {f: pts for f, pts in fronts.items() if f in SUMSQ_FAMILIES and pts}
    errors = sorted({p.error_mean for pts in [elec, *others.values()] for p in pts})

    def read(pts, e) -> tuple[float, FrontPoint | None]:
        if reading == "hull":
            return energy_at(pts, e, energy), None
        p = best_within(pts, e, energy) if pts and e <= pts[-1].error_mean else None
        return (math.nan, None) if p is None else (float(getattr(p, f"{energy}_mean")), p)

    rows: list[dict[str, Any]] = []
    for e in errors:
        je, pe = read(elec, e)
        at = {f: read(pts, e) for f, pts in others.items()}
        best = sorted((j, f) for f, (j, _) in at.items() if math.isfinite(j))
        if not math.isfinite(je) or not best:
            continue
        jb, fb = best[0]
        rows.append(
            {
                "error": e,
                "electrical": je,
                "best_sumsq": jb,
                "best_family": fb,
                "saving_pct": 100.0 * (jb - je) / jb,
                "controller": pe,
                "against": at[fb][1],
            }
        )

    def verdict(sel: list[dict]) -> dict:
        if not sel:
            return {"compared": 0, "never_worse": None}
        worst = min(sel, key=lambda r: r["saving_pct"])
        best = max(sel, key=lambda r: r["saving_pct"])
        out = {
            "compared": len(sel),
            "error_range": [sel[0]["error"], sel[-1]["error"]],
            "max_saving_pct": best["saving_pct"],
            "max_saving_at": best["error"],
            "min_saving_pct": worst["saving_pct"],
            "min_saving_at": worst["error"],
            "never_worse": bool(worst["saving_pct"] >= -1e-9),
        }
        if reading == "single":
            out["max_saving_controller"] = describe(best["controller"])
            out["max_saving_against"] = describe(best["against"])
        return out

    span = overlap({f: pts for f, pts in fronts.items() if pts})
    common = [r for r in rows if span is not None and span[0] <= r["error"] <= span[1]]
    return {"common": verdict(common), "pairwise": verdict(rows), "reading": reading}


def summary_rows(points: Sequence[FrontPoint], levels: Sequence[float]) -> list[dict]:
    """frontier_summary.csv: for each level and family, the best single evaluated controller within
    the level (its joules, knobs and seed spread; the least Σu² of one, too), the saving against the
    best Σu² family and against `beta` on that reading; then the same on the hulls (`*_hull`: a mix
    of controllers across missions, linear between vertices)."""
    fams = [f for f in FAMILIES if any(p.family == f for p in points)]
    by = {f: [p for p in points if p.family == f] for f in fams}
    hull_j = {f: front(by[f], "energy_j") for f in fams}
    hull_e = {f: front(by[f], "energy") for f in fams}

    def saving(ref: float, j: float) -> float:
        return 100.0 * (ref - j) / ref if math.isfinite(ref) and math.isfinite(j) else math.nan

    def best_sumsq(at: dict[str, float]) -> str | None:
        sumsq = {f: at[f] for f in SUMSQ_FAMILIES if f in at and math.isfinite(at[f])}
        return min(sumsq, key=lambda f: sumsq[f]) if sumsq else None

    rows = []
    for level in levels:
        single = {f: best_within(by[f], level) for f in fams}
        at = {f: (math.nan if p is None else p.energy_j_mean) for f, p in single.items()}
        at_hull = {f: energy_at(hull_j[f], level) for f in fams}
        best_f, best_h = best_sumsq(at), best_sumsq(at_hull)
        for f in fams:
            p = single[f]
            pe = best_within(by[f], level, "energy")
            rows.append(
                {
                    "error_level": level,
                    "family": f,
                    "energy_j": at[f],
                    "energy_j_evaluated": at[f],
                    "energy": math.nan if pe is None else pe.energy_mean,
                    "best_sumsq_family": best_f or "",
                    "saving_vs_best_sumsq_pct": saving(at[best_f], at[f]) if best_f else math.nan,
                    "saving_vs_beta_pct": saving(at.get("beta", math.nan), at[f]),
                    "controller_alpha": math.nan if p is None else p.alpha,
                    "controller_beta": math.nan if p is None else p.beta,
                    "controller_gamma": math.nan if p is None else p.gamma,
                    "controller_error": math.nan if p is None else p.error_mean,
                    "controller_error_std": math.nan if p is None else p.error_std,
                    "controller_energy_j_std": math.nan if p is None else p.energy_j_std,
                    "energy_j_hull": at_hull[f],
                    "energy_hull": energy_at(hull_e[f], level, "energy"),
                    "best_sumsq_family_hull": best_h or "",
                    "saving_vs_best_sumsq_hull_pct": saving(at_hull[best_h], at_hull[f]) if best_h else math.nan,
                    "saving_vs_beta_hull_pct": saving(at_hull.get("beta", math.nan), at_hull[f]),
                }
            )
    return rows


# ---------------------------------------------------------------------------------------------
# adaptive refinement

Knobs = tuple[float, float, float]  # (α, β, γ)
Evaluate = Callable[[list[Knobs], int], list[FrontPoint]]  # the new controllers of a round, run on the seeds


def gaps(single: Sequence[FrontPoint], gap_error: float = GAP_ERROR, gap_joules_pct: float = GAP_JOULES_PCT):
    """The neighbours (a, b) of a single-controller front (by error up) more than `gap_error` apart in
    mean error and more than `gap_joules_pct` % (of a's, the larger) apart in mean joules."""
    out = []
    for a, b in zip(single, single[1:]):
        if b.error_mean - a.error_mean > gap_error and _joules_gap_pct(a, b) > gap_joules_pct:
            out.append((a, b))
    return out


def _joules_gap_pct(a: FrontPoint, b: FrontPoint) -> float:
    top = max(abs(a.energy_j_mean), abs(b.energy_j_mean))
    return 100.0 * abs(a.energy_j_mean - b.energy_j_mean) / top if top > 0 else 0.0


def between(a: Knobs, b: Knobs, t: float) -> Knobs:
    """The knobs a fraction t of the way from a to b: each in log space when both ends are > 0, else
    linearly (from 0 to β: t·β), and as it is when both ends are equal."""

    def one(x: float, y: float) -> float:
        if x == y:
            return x
        if x > 0 and y > 0:
            return float(math.exp(math.log(x) + t * (math.log(y) - math.log(x))))
        return float(x + t * (y - x))

    return (one(a[0], b[0]), one(a[1], b[1]), one(a[2], b[2]))


def bisections(depth: int = REFINE_DEPTH) -> list[float]:
    """The fractions tried along a path, in order: 1/2; 1/4, 3/4; 1/8, 3/8, …; down to 1/2**depth."""
    return [k / 2**d for d in range(1, depth + 1) for k in range(1, 2**d, 2)]


def candidates(a: Knobs, b: Knobs, depth: int = REFINE_DEPTH) -> list[Knobs]:
    """The knobs tried between two neighbours a and b, in order. First the straight path (every knob
    moving at once, `between`); when more than one knob differs, then the corners (some knobs at b's
    values, the rest at a's) and the paths through them, a knob at a time: the front of a family of
    several knobs may turn from one knob to another between two points, where the straight path
    runs through dominated controllers. Each path is bisected level by level (`bisections`), a
    level of every path before the next."""
    differ = [i for i in range(3) if a[i] != b[i]]
    corners: list[Knobs] = []
    for mask in range(1, 2 ** len(differ) - 1):
        at_b = {i for j, i in enumerate(differ) if mask >> j & 1}
        pick = [b[i] if i in at_b else a[i] for i in range(3)]
        corners.append((pick[0], pick[1], pick[2]))
    paths: list[tuple[Knobs, Knobs]] = [(a, b)] + [leg for c in corners for leg in ((a, c), (c, b))]
    out: list[Knobs] = []
    seen = {_key(a), _key(b)}
    for d in range(1, depth + 1):
        level = [k / 2**d for k in range(1, 2**d, 2)]
        for n, (start, end) in enumerate(paths):
            for t in level:
                k = between(start, end, t)
                if _key(k) not in seen:
                    seen.add(_key(k))
                    out.append(k)
            if d == 1 and n == 0:  # after the straight path's midpoint, the corners
                for corner in corners:
                    if _key(corner) not in seen:
                        seen.add(_key(corner))
                        out.append(corner)
    return out


def _key(k: Knobs) -> tuple:
    return tuple(float(f"{v:.12g}") for v in k)


@dataclass
class FamilyRefinement:
    """What refining one family did: the points it ran, its rounds, and the gaps left (each a
    record: the two neighbours, how far apart, and why it stays: the budget or the bisection)."""

    added: list[FrontPoint] = field(default_factory=list)
    rounds: int = 0
    gaps: list[dict] = field(default_factory=list)
    stopped: str = "no gap"  # "no gap", "budget" (spent with gaps left), "bisected" (gaps no bisection filled) or
    # "copied" (opened by points copied in after the family's refinement ended)
    copied: int = 0  # points copied in from the families it holds


def refine_family(
    points: Sequence[FrontPoint],
    evaluate: Evaluate,
    *,
    gap_error: float = GAP_ERROR,
    gap_joules_pct: float = GAP_JOULES_PCT,
    budget: int = REFINE_BUDGET,
    depth: int = REFINE_DEPTH,
) -> FamilyRefinement:
    """Refine a family's single-controller front: each round takes, for every gap (`gaps`, the widest
    first in units of the tolerances), the first of its `candidates` (the knobs between its ends,
    bisected) not run yet, and runs them all with `evaluate(knobs, round)` (the same seeds), until no
    gap is left, every gap's candidates are run, or `budget` new points are. `points` is not changed."""
    pts = list(points)
    tried = {_key(p.knobs) for p in pts}
    out = FamilyRefinement()
    while True:
        open_gaps = gaps(single_front(pts), gap_error, gap_joules_pct)
        if not open_gaps:
            out.stopped = "no gap"
            break
        open_gaps.sort(
            key=lambda g: -min((g[1].error_mean - g[0].error_mean) / gap_error, _joules_gap_pct(*g) / gap_joules_pct)
        )
        todo: list[Knobs] = []
        left: list[tuple[FrontPoint, FrontPoint, str]] = []
        for a, b in open_gaps:
            k = next((k for k in candidates(a.knobs, b.knobs, depth) if _key(k) not in tried), None)
            if k is None:
                left.append((a, b, "bisected"))
            elif len(out.added) + len(todo) >= budget:
                left.append((a, b, "budget"))
            else:
                tried.add(_key(k))
                todo.append(k)
        if not todo:
            out.gaps = [_gap_record(a, b, why) for a, b, why in left]
            out.stopped = "budget" if any(why == "budget" for _, _, why in left) else "bisected"
            break
        out.rounds += 1
        new = evaluate(todo, out.rounds)
        out.added += new
        pts += new
    return out


GAP_REASONS = {
    "budget": "the budget of new points is spent",
    "bisected": "every candidate between them (bisections of the knobs, to REFINE_DEPTH levels) is run, none "
    "on the front between them",
    "copied": "points another family ran, copied in after this family's refinement ended, opened it (the "
    "budget is not spent)",
}


def _gap_record(a: FrontPoint, b: FrontPoint, why: str) -> dict:
    return {
        "lower_error": describe(a),
        "lower_joules": describe(b),
        "error_gap_m": b.error_mean - a.error_mean,
        "joules_gap_pct": _joules_gap_pct(a, b),
        "stopped": why,
        "why": GAP_REASONS[why],
    }


def family_holds(own_alpha: float | None = None) -> Callable[[str, Knobs], bool]:
    """Whether a family holds a controller with these knobs: alpha β = γ = 0, beta α = the scenario's
    (`own_alpha`) and γ = 0, alpha_beta γ = 0, electrical every one."""

    def holds(family: str, knobs: Knobs) -> bool:
        a, b, g = knobs
        return {
            "alpha": b == 0 and g == 0,
            "beta": own_alpha is not None and a == own_alpha and g == 0,
            "alpha_beta": g == 0,
            "electrical": True,
        }.get(family, False)

    return holds


def refine_families(
    points: list[FrontPoint],
    families: Sequence[str],
    evaluate: Callable[[str, list[Knobs], int], list[FrontPoint]],
    *,
    holds: Callable[[str, Knobs], bool] | None = None,
    gap_error: float = GAP_ERROR,
    gap_joules_pct: float = GAP_JOULES_PCT,
    budget: int = REFINE_BUDGET,
    depth: int = REFINE_DEPTH,
) -> dict[str, FamilyRefinement]:
    """`refine_family` for each of `families` in FAMILIES' order, the new points appended to `points`.
    A point one family runs is a controller of every family that `holds` it (`family_holds`: alpha's
    are alpha_beta's and electrical's, electrical's at γ = 0 alpha_beta's, …): it is copied into each
    before that one is refined, and into the families refined before it at the end (the same loop
    on the same seeds), so no family's front misses a controller another ran. The gaps recorded are
    those of the final fronts."""
    holds = holds or family_holds()
    done: dict[str, FamilyRefinement] = {}
    order = [f for f in FAMILIES if f in families]
    for f in order:
        copied = _share(points, f, [p for r in done.values() for p in r.added], holds)

        def run_round(knobs: list[Knobs], rnd: int, f: str = f) -> list[FrontPoint]:
            return evaluate(f, knobs, rnd)

        r = refine_family(
            [p for p in points if p.family == f],
            run_round,
            gap_error=gap_error,
            gap_joules_pct=gap_joules_pct,
            budget=budget,
            depth=depth,
        )
        r.copied = copied
        points += r.added
        done[f] = r
    for f in order:  # back: what the later families ran
        r = done[f]
        r.copied += _share(points, f, [p for q in done.values() for p in q.added], holds)
        own = [p for p in points if p.family == f]
        tried = {_key(p.knobs) for p in own}
        left = gaps(single_front(own), gap_error, gap_joules_pct)
        spent = len(r.added) >= budget
        r.gaps = [
            _gap_record(
                a,
                b,
                "bisected"
                if all(_key(k) in tried for k in candidates(a.knobs, b.knobs, depth))
                else ("budget" if spent else "copied"),
            )
            for a, b in left
        ]
        reasons = {g["stopped"] for g in r.gaps}
        r.stopped = "no gap" if not left else next(w for w in ("budget", "copied", "bisected") if w in reasons)
    return done


def _share(points: list[FrontPoint], family: str, ran: Sequence[FrontPoint], holds) -> int:
    """Copy into `family` the points of `ran` (run for other families) that it holds and has no point
    with the same knobs of; how many."""
    have = {_key(p.knobs) for p in points if p.family == family}
    copies = []
    for p in ran:
        if p.family != family and holds(family, p.knobs) and _key(p.knobs) not in have:
            have.add(_key(p.knobs))
            copies.append(_copy(p, family))
    points += copies
    return len(copies)


def _copy(p: FrontPoint, family: str) -> FrontPoint:
    from dataclasses import replace

    return replace(
        p,
        family=family,
        scenario_point=False,
        on_front=False,
        on_front_energy=False,
        on_single_front=False,
        on_single_front_energy=False,
    )


def refinement_record(done: dict[str, FamilyRefinement], gap_error, gap_joules_pct, budget, depth) -> dict:
    """frontier.json's `refinement`: the tolerances, the budget, and per family its rounds, points
    and the gaps that remain."""
    return {
        "gap_error_m": gap_error,
        "gap_joules_pct": gap_joules_pct,
        "rule": "a gap: neighbours of a single-controller front more than gap_error_m apart in mean error "
        "and more than gap_joules_pct % (of the larger) apart in mean joules",
        "budget_per_family": budget,
        "bisection_depth": depth,
        "gaps_remain": any(r.gaps for r in done.values()),
        "families": {
            f: {"rounds": r.rounds, "added": len(r.added), "copied": r.copied, "stopped": r.stopped, "gaps": r.gaps}
            for f, r in done.items()
        },
    }


# ---------------------------------------------------------------------------------------------
# running the families


def _family_plan(
    family: str, variant: str, alphas, betas, gammas, qp_solver: str, conic_solver: str, with_beta: bool = False
):
    """The sweeps of one family: [(subfolder, axes, overrides)], the grid fields and the fixed
    fields of the variant. The electrical family is two: α × γ at β = 0 for the γ > 0 of `gammas`
    (none if there are none; α × β × γ `with_beta`), and its γ = 0 slice α × β, which is the
    quadratic cost."""
    v = f"compare.{variant}"
    quadratic = [(f"{v}.cost", "quadratic"), (f"{v}.gamma", 0.0), (f"{v}.solver", qp_solver)]
    if family == "alpha":
        return [(family, {f"{v}.alpha": alphas}, quadratic + [(f"{v}.beta", 0.0)])]
    if family == "beta":
        return [(family, {f"{v}.beta": betas}, quadratic)]
    if family == "alpha_beta":
        return [(family, {f"{v}.alpha": alphas, f"{v}.beta": betas}, quadratic)]
    if family == "electrical":
        positive = [g for g in gammas if g > 0]
        electrical: list[tuple[str, Any]] = [(f"{v}.cost", "electrical"), (f"{v}.solver", conic_solver)]
        axes = {f"{v}.alpha": alphas, f"{v}.beta": betas, f"{v}.gamma": positive} if with_beta else {}
        if not with_beta:
            axes, electrical = {f"{v}.alpha": alphas, f"{v}.gamma": positive}, electrical + [(f"{v}.beta", 0.0)]
        conic = [(family, axes, electrical)] if positive else []
        return conic + [(GAMMA0, {f"{v}.alpha": alphas, f"{v}.beta": betas}, quadratic)]
    raise ArgumentError(f"unknown family {family!r}; allowed: {', '.join(FAMILIES)}")


def _grid(values, name: str) -> list[float]:
    out = sorted({float(v) for v in values})
    if not out or any(not math.isfinite(v) or v < 0 for v in out):
        raise ArgumentError(f"--{name}: expected numbers >= 0, found {list(values)!r}")
    return out


def run_frontier(
    base_path: str | Path,
    out_dir: str | Path,
    *,
    seeds: int = 3,
    points: int = 8,
    metric: str = "mean_abs_error",
    root_seed: int = 0,
    families: Iterable[str] = FAMILIES,
    alphas: Iterable[float] | None = None,
    betas: Iterable[float] | None = None,
    gammas: Iterable[float] | None = None,
    levels: Iterable[float] | None = None,
    qp_solver: str | None = None,
    conic_solver: str | None = None,
    electrical_with_beta: bool | None = None,
    gap_error: float | None = None,
    gap_joules_pct: float | None = None,
    refine_budget: int | None = None,
    overrides: Iterable = (),
    variant: str | None = None,
    workers: int = 1,
    scheduler=None,
    resume: bool = False,
    progress: Callable[[str], None] | None = None,
    on_progress: Callable[[int], None] | None = None,
) -> FrontierResult:
    """Every family's sweep below `out_dir/<family>/` (which is created), the refinement of each
    family's single-controller front (`refine_families`: its rounds in `out_dir/<family>/refine-<k>/`,
    at most `refine_budget` new points a family, 0 for none), then the fronts.

    `conic_solver` is the electrical family's back-end (None: ELECTRICAL_SOLVER),
    `electrical_with_beta` its grid (None: ELECTRICAL_WITH_BETA); `gap_error` (m), `gap_joules_pct`
    and `refine_budget` default to GAP_ERROR, GAP_JOULES_PCT and REFINE_BUDGET. `resume` completes the sweeps
    already there (a finished one costs nothing); without it a family's old sweep files are
    replaced. `progress(text)` hears of each family and round as it starts, `on_progress(n)` of
    each n new rows. Raises ArgumentError for a bad option, ScenarioError for a bad file."""
    from mpc_depth.config import CONE_SOLVERS, load_scenario
    from mpc_depth.studies.sweep.definition import swept_variant

    base_path = Path(base_path)
    overrides = list(overrides)
    families = _checked_options(metric, seeds, points, families)
    scenario = load_scenario(base_path, overrides)
    variant = swept_variant(scenario, variant, "--variant", base_path.name)
    if "." in variant:
        raise ArgumentError(f"--variant: a variant whose name has a dot ({variant!r}) cannot be swept")
    own = scenario.variant(variant)
    require_thrust(scenario, "frontier: its fronts are the thrusters' joules (energy_j)")
    notes: list[str] = []
    qp_solver = _qp_solver(own, qp_solver, notes)
    conic_solver = ELECTRICAL_SOLVER if conic_solver is None else conic_solver
    _conic(conic_solver, CONE_SOLVERS)
    with_beta = ELECTRICAL_WITH_BETA if electrical_with_beta is None else bool(electrical_with_beta)
    tolerances = _refinement_options(gap_error, gap_joules_pct, refine_budget)
    grids = _grids(points, own, alphas, betas, gammas, families)
    level_list = _checked_size_and_levels(families, variant, grids, qp_solver, conic_solver, seeds, levels, with_beta)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    run = _FamilyRun(
        base_path,
        out_dir,
        overrides + [f"baseline={variant}"],
        variant,
        scenario.name,
        seeds,
        root_seed,
        workers,
        scheduler,
        resume,
        progress,
        on_progress,
    )
    plans = [  # every family's sweep defined and checked before any runs
        (family, folder, run.define(folder, axes, fixed))
        for family in families
        for folder, axes, fixed in _family_plan(family, variant, *grids, qp_solver, conic_solver, with_beta)
    ]
    all_points: list[FrontPoint] = []
    for family, folder, sw in plans:
        sw, summary = run.run(folder, sw)
        all_points += _points(family, sw, summary, metric, variant, own, folder)
    done = _refine(run, all_points, families, own, metric, (qp_solver, conic_solver), tolerances)
    head: _Head = (scenario.name, variant, metric, seeds, root_seed, qp_solver, conic_solver, own.alpha, own.beta)
    return _result(head, all_points, families, level_list, notes, refinement_record(done, *tolerances, REFINE_DEPTH))


_Head = tuple[str, str, str, int, int, str, str, float, float]  # FrontierResult's fields up to `points`


def _result(head: _Head, points: list[FrontPoint], families, levels, notes: list[str], refinement: dict):
    """The FrontierResult of the points (their fronts marked), at `levels` (None: default_levels)."""
    _mark_fronts(points)
    fronts = {f: single_front([p for p in points if p.family == f]) for f in families}
    hulls = {f: front([p for p in points if p.family == f]) for f in families}
    if levels is None:
        levels = default_levels(fronts)
    if not levels:
        notes.append("the families' fronts do not overlap in error: no error levels to compare at")
    return FrontierResult(
        *head,
        points,
        levels,
        summary_rows(points, levels),
        compare_fronts(fronts),
        notes,
        check_hull=compare_fronts(hulls, reading="hull"),
        refinement=refinement,
    )


def _refinement_options(gap_error, gap_joules_pct, refine_budget) -> tuple[float, float, int]:
    """(gap_error, gap_joules_pct, refine_budget), the defaults filled in, checked."""
    out = (
        GAP_ERROR if gap_error is None else gap_error,
        GAP_JOULES_PCT if gap_joules_pct is None else gap_joules_pct,
        REFINE_BUDGET if refine_budget is None else refine_budget,
    )
    _checked_refinement(*out)
    return out


def _refine(run: _FamilyRun, points: list[FrontPoint], families, own, metric: str, solvers, tolerances):
    """`refine_families` on the sweeps of `run`: each family's round k a sweep in
    `<family>/refine-<k>/` whose cells set the whole variant (`_variant_cell`)."""
    qp_solver, conic_solver = solvers
    gap_error, gap_joules_pct, budget = tolerances
    fields = _variant_fields(run.base_path, run.overrides, run.variant)

    def evaluate(family: str, knobs: list[Knobs], rnd: int) -> list[FrontPoint]:
        folder = f"{family}/refine-{rnd}"
        cells = [_variant_cell(fields, k, qp_solver, conic_solver) for k in knobs]
        axes = {f"compare.{run.variant}": cells}
        sw, summary = run.sweep(folder, axes, [], what=f" (refinement round {rnd})", stale_ok=True)
        return _points(family, sw, summary, metric, run.variant, own, folder, rnd)

    holds = family_holds(own.alpha)
    return refine_families(
        points, families, evaluate, holds=holds, gap_error=gap_error, gap_joules_pct=gap_joules_pct, budget=budget
    )


def _variant_fields(base_path: Path, overrides: list, variant: str) -> dict:
    """The variant's own fields in the scenario (with the overrides): a refinement cell sets the
    whole variant, these with its knobs."""
    from mpc_depth.config import apply_overrides, load_scenario_dict

    data = apply_overrides(load_scenario_dict(base_path), overrides)
    own = (data.get("compare") or {}).get(variant)
    return dict(own) if isinstance(own, dict) else {}


def _variant_cell(fields: dict, knobs: Knobs, qp_solver: str, conic_solver: str) -> dict:
    """One refinement cell, the variant's mapping: its fields, α, β, γ, and the cost and back-end
    its γ takes (γ > 0: the electrical cost on the conic back-end; 0: the quadratic cost on the QP)."""
    a, b, g = knobs
    cost, solver = ("electrical", conic_solver) if g > 0 else ("quadratic", qp_solver)
    return {**fields, "alpha": a, "beta": b, "gamma": g, "cost": cost, "solver": solver}


def _checked_refinement(gap_error, gap_joules_pct, budget) -> None:
    """The tolerances finite numbers > 0 and the budget a whole number >= 0."""
    for name, value in (("--gap-error", gap_error), ("--gap-joules", gap_joules_pct)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
            raise ArgumentError(f"{name}: expected a finite number > 0; found {value!r}")
    if isinstance(budget, bool) or not isinstance(budget, int) or not 0 <= budget <= MAX_POINTS:
        raise ArgumentError(f"--refine-budget: expected a whole number from 0 to {MAX_POINTS:,}; found {budget!r}")


def _checked_size_and_levels(
    families, variant, grids, qp_solver, conic_solver, seeds, levels, with_beta=False
) -> list[float] | None:
    """`_check_size`, then the levels given (`_checked_levels`), before any sweep runs."""
    _check_size(families, variant, grids, qp_solver, conic_solver, seeds, with_beta)
    return _checked_levels(levels)


def _checked_levels(levels) -> list[float] | None:
    """The error levels given, sorted: finite numbers > 0 (m), at least one; None for the default."""
    if levels is None:
        return None
    values = [levels] if isinstance(levels, (int, float)) else list(levels)
    bad = [v for v in values if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < math.inf]
    if bad or not values:
        found = f"found {bad[0]!r}" if bad else "none given"
        raise ArgumentError(f"--levels: expected error levels as finite numbers > 0 (m); {found}")
    return sorted(float(v) for v in values)


def _check_size(families, variant, grids, qp_solver, conic_solver, seeds, with_beta=False) -> None:
    """Refuse a frontier whose sweeps hold more rows than one sweep may (MAX_ROWS), before any grid
    cell is built or checked, naming --points and the family that is too large."""
    from mpc_depth.config.grid import MAX_ROWS

    alphas, betas, gammas = grids
    for family in families:
        for _, axes, _ in _family_plan(family, variant, alphas, betas, gammas, qp_solver, conic_solver, with_beta):
            rows = math.prod(len(v) for v in axes.values()) * seeds
            if rows > MAX_ROWS:
                raise ArgumentError(
                    f"--points: the {family} family would run {rows:,} rows (its grids' product × {seeds} seeds); "
                    f"a sweep holds at most {MAX_ROWS:,}: give fewer points or seeds"
                )


def _conic(conic_solver: str, cone_solvers) -> None:
    if conic_solver not in cone_solvers and conic_solver != ELECTRICAL_SOLVER:
        raise ArgumentError(
            f"--conic-solver: {conic_solver!r} poses no power cones; allowed: {', '.join(cone_solvers)}"
        )


def _qp_solver(own, qp_solver: str | None, notes: list[str]) -> str:
    """The back-end of the Σu² families: as given, else the scenario's (daqp for its closed form or a
    qpsolvers back-end, with a note)."""
    if qp_solver is not None:
        return qp_solver
    if own.solver == "closed":
        notes.append(
            "the Σu² families run the box-constrained QP (daqp), not the scenario's clipped closed form, "
            "so that every family has the same box on the horizon; --qp-solver closed runs the closed form"
        )
    return own.solver if own.solver not in ("closed",) and not own.solver.startswith("qpsolvers:") else "daqp"


def _grids(points: int, own, alphas, betas, gammas, families) -> tuple[list[float], list[float], list[float]]:
    """The α, β and γ grids (the defaults scaled to the vehicle's input, studies/grids.py). The
    scenario's α and β, and β = 0, are always in them: α × β then holds
    the points of the alpha and beta families, and the electrical family (α × β at γ = 0) those of all three."""
    _used_grids(families, alphas, betas, gammas)
    scale = input_scale(own.u_max)  # the defaults on the vehicle's scale (studies/grids.py)
    alpha_grid = _grid((frontier_alphas(points, scale) if alphas is None else list(alphas)) + [own.alpha], "alphas")
    beta_grid = _grid((frontier_betas(points, scale) if betas is None else list(betas)) + [0.0, own.beta], "betas")
    gamma_grid = _grid(default_gammas(points) if gammas is None else gammas, "gammas")
    if "electrical" in families and not any(g > 0 for g in gamma_grid):
        raise ArgumentError(
            "--gammas: the electrical family needs a γ > 0 (its γ = 0 slice is the α × β family, the quadratic "
            "cost); give one, or leave electrical out of --families"
        )
    return alpha_grid, beta_grid, gamma_grid


def _used_grids(families: list[str], alphas, betas, gammas) -> None:
    """Refuse a grid no family asked for takes (it would be ignored): --betas without the beta,
    alpha_beta or electrical family, --gammas without electrical (α is in every family)."""
    for option, values, takers in (
        ("--betas", betas, ("beta", "alpha_beta", "electrical")),
        ("--gammas", gammas, ("electrical",)),
    ):
        if values is not None and not set(takers) & set(families):
            raise ArgumentError(
                f"{option}: no family of --families {','.join(families)} takes it (it is for {', '.join(takers)})"
            )


MAX_POINTS = 10_000  # values per swept knob: more is a typo, and its grid alone would take long to build


def _checked_options(metric: str, seeds, points, families: Iterable[str] | str) -> list[str]:
    """The error metric, the counts and the families checked (a text is comma-separated names, as
    --families takes them); the families without repeats."""
    from mpc_depth.studies.tune import ERROR_METRICS

    if metric not in ERROR_METRICS:
        raise ArgumentError(f"--error-metric: {metric!r} is not an error metric; allowed: {', '.join(ERROR_METRICS)}")
    for name, value, low in (("seeds", seeds, 1), ("points", points, 2)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ArgumentError(f"--{name}: expected a whole number >= {low}, found {value!r}")
    if points > MAX_POINTS:
        raise ArgumentError(f"--points: at most {MAX_POINTS:,} values per knob; found {points:,}")
    if isinstance(families, str):
        families = [f.strip() for f in families.split(",") if f.strip()]
    families = list(dict.fromkeys(families))
    unknown = [f for f in families if f not in FAMILIES]
    if unknown or not families:
        raise ArgumentError(
            f"--families: {'unknown ' + ', '.join(map(repr, unknown)) if unknown else 'none given'}; "
            f"allowed: {', '.join(FAMILIES)}"
        )
    return families


@dataclass(frozen=True)
class _FamilyRun:
    """How each of a frontier's sweeps runs: below `out_dir/<folder>/`, on the same base, seeds and workers."""

    base_path: Path
    out_dir: Path
    overrides: list
    variant: str
    name: str
    seeds: int
    root_seed: int
    workers: int
    scheduler: object
    resume: bool
    progress: Callable[[str], None] | None
    on_progress: Callable[[int], None] | None

    def define(self, folder: str, axes: dict, fixed: list):
        """One family's Sweep, every cell validated and its weights checked as `sweep` checks a
        grid's (studies/check.py: an α, β or γ that swamps the tracking term is refused)."""
        from mpc_depth.studies.check import check_cells
        from mpc_depth.studies.sweep import make_sweep

        sw = make_sweep(
            self.base_path,
            axes,
            seeds=self.seeds,
            root_seed=self.root_seed,
            overrides=self.overrides + fixed,
            variant=self.variant,
            name=f"{self.name}-frontier-{folder.replace('/', '-')}",
            label=f"frontier {folder}",
        )
        check_cells(sw)
        return sw

    def sweep(self, folder: str, axes: dict, fixed: list, what: str = "", stale_ok: bool = False) -> tuple:
        """One family's sweep (`define`), then `run`: (the Sweep, its summary rows)."""
        return self.run(folder, self.define(folder, axes, fixed), what, stale_ok)

    def run(self, folder: str, sw, what: str = "", stale_ok: bool = False) -> tuple:
        """Run a defined sweep in its folder (its old files replaced unless resuming): (the Sweep,
        its summary rows). `stale_ok` (a refinement round): when resuming, a sweep there that is not
        this one (a round of other tolerances or a changed front) is replaced rather than refused."""
        from mpc_depth.studies.sweep import run_sweep

        where = self.out_dir / folder
        make_dirs(where)  # a dangling link there is named, not followed
        if not self.resume or (stale_ok and _stale(where, sw)):
            for old in SWEEP_FILES:
                (where / old).unlink(missing_ok=True)
        if self.progress:
            what = " (γ = 0: the quadratic cost, α × β)" if folder == GAMMA0 else what
            self.progress(f"{folder}{what}: {len(sw.cells)} points × {self.seeds} seeds = {sw.n_runs} runs")
        res = run_sweep(
            sw,
            where,
            workers=self.workers,
            scheduler=self.scheduler,
            resume=self.resume and (where / "sweep.csv").exists(),
            on_progress=self.on_progress,
        )
        return sw, res.summary


def _stale(where: Path, sw) -> bool:
    """True when `where` holds a sweep.json of another sweep than `sw` (or one that cannot be read)."""
    import json

    meta = where / "sweep.json"
    if not meta.is_file():
        return False
    try:
        return json.loads(meta.read_text(encoding="utf-8")).get("fingerprint") != sw.fingerprint()
    except (OSError, ValueError, AttributeError):
        return True


def _points(
    family: str, sw, summary: list[dict], metric: str, variant: str, own, source: str = "", rnd: int = 0
) -> list[FrontPoint]:
    v = f"compare.{variant}"
    out = []
    for s in summary:
        cell: dict = s[v] if isinstance(s.get(v), dict) else {}  # a refinement cell sets the whole variant
        alpha = float(cell.get("alpha", s.get(f"{v}.alpha", own.alpha)))  # every family but beta sweeps α
        beta = float(cell.get("beta", s.get(f"{v}.beta", 0.0)))  # alpha and electrical at γ > 0 run at β = 0
        gamma = float(cell.get("gamma", s.get(f"{v}.gamma", 0.0)))
        p = FrontPoint(
            family,
            alpha,
            beta,
            gamma,
            len(sw.seeds),
            int(s["runs_ok"]),
            s["energy_j_mean"],
            s["energy_j_std"],
            s["energy_mean"],
            s["energy_std"],
            s[f"{metric}_mean"],
            s[f"{metric}_std"],
            round=rnd,
            source=source or family,
        )
        p.scenario_point = family == "beta" and rnd == 0 and alpha == own.alpha and beta == own.beta
        out.append(p)
    return out


def _mark_fronts(points: list[FrontPoint]) -> None:
    for f in FAMILIES:
        fam = [p for p in points if p.family == f]
        for p in fam:
            p.on_front = p.on_front_energy = p.on_single_front = p.on_single_front_energy = False
        for p in front(fam, "energy_j"):
            p.on_front = True
        for p in front(fam, "energy"):
            p.on_front_energy = True
        for p in single_front(fam, "energy_j"):
            p.on_single_front = True
        for p in single_front(fam, "energy"):
            p.on_single_front_energy = True


def empty_fronts(result: FrontierResult) -> str | None:
    """Why some family has nothing on its front (every point failed a run or has no finite error or
    energy), or None when every family has a front: a frontier with an empty front is not a result."""
    empty = [f for f in dict.fromkeys(p.family for p in result.points) if not any(p.on_front for p in result.family(f))]
    if not empty:
        return None
    points = [p for p in result.points if p.family in empty]
    failed = sum(p.runs_ok < p.seeds for p in points)
    nan = sum(p.runs_ok == p.seeds and not math.isfinite(p.error_mean) for p in points)
    why = []
    if failed:
        why.append(f"{failed} of the {len(points)} points have runs that are not ok (diverged or failed)")
    if nan:
        why.append(
            f"{nan} of the {len(points)} points have no {result.metric} (NaN: does the scenario give it a window?)"
        )
    return f"no front for {', '.join(empty)}: " + "; ".join(why or ["no point has a finite energy and error"])


# ---------------------------------------------------------------------------------------------
# files


def point_rows(result: FrontierResult) -> list[dict]:
    """frontier.csv: one row per evaluated point."""
    m = result.metric
    return [
        {
            "family": p.family,
            "alpha": p.alpha,
            "beta": p.beta,
            "gamma": p.gamma,
            "seeds": p.seeds,
            "runs_ok": p.runs_ok,
            "energy_j_mean": p.energy_j_mean,
            "energy_j_std": p.energy_j_std,
            "energy_mean": p.energy_mean,
            "energy_std": p.energy_std,
            f"{m}_mean": p.error_mean,
            f"{m}_std": p.error_std,
            "on_front": p.on_front,
            "on_front_energy": p.on_front_energy,
            "scenario_point": p.scenario_point,
            "on_single_front": p.on_single_front,
            "on_single_front_energy": p.on_single_front_energy,
            "round": p.round,
            "source": p.source or p.family,
        }
        for p in result.points
    ]


def write_frontier(out_dir: str | Path, result: FrontierResult) -> list[Path]:
    """frontier.csv, frontier_summary.csv and frontier.json (frontier.png: plots.plot_frontier)."""
    from mpc_depth.output.results import provenance, write_json, write_rows_csv

    out_dir = Path(out_dir)
    write_rows_csv(out_dir / "frontier.csv", point_rows(result))
    write_rows_csv(out_dir / "frontier_summary.csv", result.summary)
    write_json(
        out_dir / "frontier.json",
        {
            "scenario": result.scenario,
            "variant": result.variant,
            "metric": result.metric,
            "seeds": result.seeds,
            "root_seed": result.root_seed,
            "qp_solver": result.qp_solver,
            "conic_solver": result.conic_solver,
            "scenario_alpha": result.scenario_alpha,
            "scenario_beta": result.scenario_beta,
            "levels": result.levels,
            "electrical_solver": result.conic_solver,
            "electrical_against_sumsq": result.check,
            "electrical_against_sumsq_hull": result.check_hull,
            "refinement": result.refinement,
            "notes": result.notes,
            **provenance(),
        },
    )
    return [out_dir / n for n in ("frontier.csv", "frontier_summary.csv", "frontier.json")]
