"""Energy–error frontiers of the knobs: how many joules each way of tuning the MPC needs for a
tracking error.

Four families of controllers, each a sweep (sweep.make_sweep / run_sweep, one subfolder of the
output each, so resumable, parallel and Dask-able) over the same noise seeds (the sweeps' common
streams, SeedSequence(root_seed)):

* `alpha`: β = 0, γ = 0, α varied (the input-increment weight alone);
* `beta`: α as in the scenario, β varied (the paper's knob; the scenario's own β is a point);
* `alpha_beta`: α × β (the α grid holds the scenario's α and the β grid 0, so this family holds
  the points of `alpha` and `beta`);
* `electrical`: `cost: electrical`, α × β × γ in two sweeps: α × γ for γ > 0 at β = 0
  (`electrical/`), and its γ = 0 slice, α × β (`electrical_gamma0/`). At γ = 0 the electrical
  cost is the quadratic cost (the same loop to 1e-6 N, tests/test_electrical.py), so that slice
  runs as the quadratic cost on the QP back-end (the batch path): it is the `alpha_beta` family's
  points, on the same seeds. The family therefore holds every Σu² family's points.

The Σu² families (and the γ = 0 slice) run the box-constrained QP (`--qp-solver`, DAQP by default,
or the scenario's back-end when it is an exact one), the electrical family's γ > 0 points the
power-cone program (`--conic-solver`, Clarabel), so that every family puts the same box on the
inputs of the horizon. The clipped closed form is a different controller when the bound is active
(a few per cent of energy on the paper step), so it is used only if asked for.

A family's front is the lower convex hull of its points' mean joules against mean error, from its
least error to its least joules: the least mean joules its controllers reach at a mean error when
each mission may run any of them (one controller on a fraction of the missions and another on the
rest mixes both means linearly), so the points it leaves out are beaten at their error by such a
mix. Joules at an error level are read along it (NaN outside its range). The hull of more points is
nowhere higher, so a family that holds another's points needs no more joules at any error both
reach; straight lines between the merely non-dominated points would not keep that order (a point
of the larger family above a chord of the smaller one's front pulls its front up).
`frontier_summary.csv` gives the joules at the levels, with the saving of each family against the
best Σu² family and against `beta`, and the least joules of a single evaluated point within the
level; `compare_fronts` checks the electrical front against the lower envelope of the Σu² fronts at
every front point, where all fronts overlap and wherever the electrical front and a Σu² front do.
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
    "electrical": "electrical cost, α × γ and α × β at γ = 0",
}
GAMMA0 = "electrical_gamma0"  # the subfolder of the electrical family's γ = 0 slice
SWEEP_FILES = ("sweep.csv", "sweep.json", "sweep_summary.csv", "pareto.csv", "pareto.png")
OUTPUTS = ("frontier.csv", "frontier_summary.csv", "frontier.png", "frontier.json")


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
    on_front: bool = False  # on its family's front of joules against error
    on_front_energy: bool = False  # on its family's front of Σu² against error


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
    check: dict  # compare_fronts: the electrical front against the Σu² envelope
    notes: list[str] = field(default_factory=list)
    out_dir: Path | None = None  # where the API wrote the frontier's files, if it did
    written: list[Path] = field(default_factory=list)  # those files

    def family(self, name: str) -> list[FrontPoint]:
        return [p for p in self.points if p.family == name]


# ---------------------------------------------------------------------------------------------
# fronts and interpolation


def front(points: Sequence[FrontPoint], energy: str = "energy_j") -> list[FrontPoint]:
    """A family's front, by error: the vertices of the lower convex hull of its points (mean energy
    against mean error, both minimised) from the least error to the least energy. Points with a
    failed run are left out; of points with equal values one is kept; points on a segment are not
    vertices."""
    from mpc_depth.analysis.pareto import non_dominated

    x = np.array([getattr(p, f"{energy}_mean") for p in points], dtype=float)
    y = np.array([p.error_mean for p in points], dtype=float)
    ok = np.array([p.runs_ok == p.seeds for p in points], dtype=bool)
    x = np.where(ok, x, np.nan)
    mask = non_dominated(x, y)
    pareto = sorted((p for p, m in zip(points, mask) if m), key=lambda p: (p.error_mean, getattr(p, f"{energy}_mean")))
    hull: list[FrontPoint] = []
    for p in pareto:  # by error up, energy down: keep the turns to the left (Andrew's monotone chain)
        while len(hull) >= 2 and _not_below(hull[-2], hull[-1], p, energy):
            hull.pop()
        if hull and hull[-1].error_mean == p.error_mean:
            continue  # the same values as the last vertex (a tie kept by non_dominated)
        hull.append(p)
    return hull


def _not_below(a: FrontPoint, b: FrontPoint, c: FrontPoint, energy: str) -> bool:
    """True when b is on or above the chord from a to c (errors a < b ≤ c)."""
    ja, jb, jc = (getattr(p, f"{energy}_mean") for p in (a, b, c))
    return (jb - ja) * (c.error_mean - a.error_mean) >= (jc - ja) * (b.error_mean - a.error_mean)


def energy_at(front_points: Sequence[FrontPoint], level: float, energy: str = "energy_j") -> float:
    """The energy a front needs at error `level`: linear between its points, NaN outside them."""
    if not front_points:
        return math.nan
    e = np.array([p.error_mean for p in front_points])
    j = np.array([getattr(p, f"{energy}_mean") for p in front_points])
    if level < e[0] or level > e[-1]:
        return math.nan
    return float(np.interp(level, e, j))


def least_evaluated(points: Sequence[FrontPoint], level: float, energy: str = "energy_j") -> float:
    """The least mean energy among evaluated points whose mean error is within `level` (a budget)."""
    ok = [getattr(p, f"{energy}_mean") for p in points if p.runs_ok == p.seeds and p.error_mean <= level]
    return float(min(ok)) if ok else math.nan


def overlap(fronts: dict[str, list[FrontPoint]]) -> tuple[float, float] | None:
    """The error range every non-empty front covers, or None."""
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


def compare_fronts(fronts: dict[str, list[FrontPoint]], energy: str = "energy_j") -> dict:
    """The electrical front against the lower envelope of the Σu² fronts, at every front point
    (of either) where both are defined: both are piecewise linear, so the largest excess is at one
    of these. Two ranges: `common`, where every front is defined (the range of the error levels),
    and `pairwise`, wherever the electrical front and at least one Σu² front are. In each,
    `max_saving_pct` and `min_saving_pct` (negative: more joules somewhere) and `never_worse`."""
    elec = fronts.get("electrical") or []
    others = {f: pts for f, pts in fronts.items() if f in SUMSQ_FAMILIES and pts}
    errors = sorted({p.error_mean for pts in [elec, *others.values()] for p in pts})
    rows: list[dict[str, Any]] = []
    for e in errors:
        je = energy_at(elec, e, energy)
        at = {f: energy_at(pts, e, energy) for f, pts in others.items()}
        best = sorted((j, f) for f, j in at.items() if math.isfinite(j))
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
                "all": len(best) == len(others),
            }
        )

    def verdict(sel: list[dict]) -> dict:
        if not sel:
            return {"compared": 0, "never_worse": None}
        worst = min(sel, key=lambda r: r["saving_pct"])
        best = max(sel, key=lambda r: r["saving_pct"])
        return {
            "compared": len(sel),
            "error_range": [sel[0]["error"], sel[-1]["error"]],
            "max_saving_pct": best["saving_pct"],
            "max_saving_at": best["error"],
            "min_saving_pct": worst["saving_pct"],
            "min_saving_at": worst["error"],
            "never_worse": bool(worst["saving_pct"] >= -1e-9),
        }

    span = overlap({f: pts for f, pts in fronts.items() if pts})
    common = [r for r in rows if span is not None and span[0] <= r["error"] <= span[1]]
    return {"common": verdict(common), "pairwise": verdict(rows)}


def summary_rows(points: Sequence[FrontPoint], levels: Sequence[float]) -> list[dict]:
    """frontier_summary.csv: for each level and family, the joules (and Σu²) along its front, the
    least joules among its evaluated points within the level, and the saving against the best
    Σu² family and against `beta`."""
    fams = [f for f in FAMILIES if any(p.family == f for p in points)]
    fronts_j = {f: front([p for p in points if p.family == f], "energy_j") for f in fams}
    fronts_e = {f: front([p for p in points if p.family == f], "energy") for f in fams}
    rows = []
    for level in levels:
        at = {f: energy_at(fronts_j[f], level) for f in fams}
        sumsq = {f: at[f] for f in SUMSQ_FAMILIES if f in at and math.isfinite(at[f])}
        best_f = min(sumsq, key=lambda f: sumsq[f]) if sumsq else None
        for f in fams:
            j = at[f]
            jb = sumsq[best_f] if best_f is not None else math.nan
            jbeta = at.get("beta", math.nan)
            rows.append(
                {
                    "error_level": level,
                    "family": f,
                    "energy_j": j,
                    "energy_j_evaluated": least_evaluated([p for p in points if p.family == f], level),
                    "energy": energy_at(fronts_e[f], level, "energy"),
                    "best_sumsq_family": best_f or "",
                    "saving_vs_best_sumsq_pct": 100.0 * (jb - j) / jb if best_f and math.isfinite(j) else math.nan,
                    "saving_vs_beta_pct": 100.0 * (jbeta - j) / jbeta
                    if math.isfinite(jbeta) and math.isfinite(j)
                    else math.nan,
                }
            )
    return rows


# ---------------------------------------------------------------------------------------------
# running the families


def _family_plan(family: str, variant: str, alphas, betas, gammas, qp_solver: str, conic_solver: str):
    """The sweeps of one family: [(subfolder, axes, overrides)], the grid fields and the fixed
    fields of the variant. The electrical family is two: α × γ at β = 0 for the γ > 0 of `gammas`
    (none if there are none), and its γ = 0 slice α × β, which is the quadratic cost."""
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
        conic = (
            [
                (
                    family,
                    {f"{v}.alpha": alphas, f"{v}.gamma": positive},
                    [(f"{v}.cost", "electrical"), (f"{v}.beta", 0.0), (f"{v}.solver", conic_solver)],
                )
            ]
            if positive
            else []
        )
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
    conic_solver: str = "clarabel",
    overrides: Iterable = (),
    variant: str | None = None,
    workers: int = 1,
    scheduler=None,
    resume: bool = False,
    progress: Callable[[str], None] | None = None,
    on_progress: Callable[[int], None] | None = None,
) -> FrontierResult:
    """Every family's sweep below `out_dir/<family>/` (which is created), then the fronts.

    `resume` completes the sweeps already there (a finished one costs nothing); without it a
    family's old sweep files are replaced. `progress(text)` hears of each family as it starts,
    `on_progress(n)` of each n new rows. Raises ArgumentError for a bad option, ScenarioError for a bad file."""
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
    _conic(conic_solver, CONE_SOLVERS)
    grids = _grids(points, own, alphas, betas, gammas, families)
    level_list = _checked_size_and_levels(families, variant, grids, qp_solver, conic_solver, seeds, levels)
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
    all_points: list[FrontPoint] = []
    for family in families:
        for folder, axes, fixed in _family_plan(family, variant, *grids, qp_solver, conic_solver):
            sw, summary = run.sweep(folder, axes, fixed)
            all_points += _points(family, sw, summary, metric, variant, own)
    _mark_fronts(all_points)
    fronts = {f: front([p for p in all_points if p.family == f]) for f in families}
    if level_list is None:
        level_list = default_levels(fronts)
    if not level_list:
        notes.append("the families' fronts do not overlap in error: no error levels to compare at")
    return FrontierResult(
        scenario.name,
        variant,
        metric,
        seeds,
        root_seed,
        qp_solver,
        conic_solver,
        own.alpha,
        own.beta,
        all_points,
        level_list,
        summary_rows(all_points, level_list),
        compare_fronts(fronts),
        notes,
    )


def _checked_size_and_levels(families, variant, grids, qp_solver, conic_solver, seeds, levels) -> list[float] | None:
    """`_check_size`, then the levels given (`_checked_levels`), before any sweep runs."""
    _check_size(families, variant, grids, qp_solver, conic_solver, seeds)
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


def _check_size(families, variant, grids, qp_solver, conic_solver, seeds) -> None:
    """Refuse a frontier whose sweeps hold more rows than one sweep may (MAX_ROWS), before any grid
    cell is built or checked, naming --points and the family that is too large."""
    from mpc_depth.config.grid import MAX_ROWS

    alphas, betas, gammas = grids
    for family in families:
        for _, axes, _ in _family_plan(family, variant, alphas, betas, gammas, qp_solver, conic_solver):
            rows = math.prod(len(v) for v in axes.values()) * seeds
            if rows > MAX_ROWS:
                raise ArgumentError(
                    f"--points: the {family} family would run {rows:,} rows (its grids' product × {seeds} seeds); "
                    f"a sweep holds at most {MAX_ROWS:,}: give fewer points or seeds"
                )


def _conic(conic_solver: str, cone_solvers) -> None:
    if conic_solver not in cone_solvers:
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

    def sweep(self, folder: str, axes: dict, fixed: list) -> tuple:
        """One family's sweep (its old files replaced unless resuming): (the Sweep, its summary rows)."""
        from mpc_depth.studies.sweep import make_sweep, run_sweep

        sw = make_sweep(
            self.base_path,
            axes,
            seeds=self.seeds,
            root_seed=self.root_seed,
            overrides=self.overrides + fixed,
            variant=self.variant,
            name=f"{self.name}-frontier-{folder}",
            label=f"frontier {folder}",
        )
        where = self.out_dir / folder
        make_dirs(where)  # a dangling link there is named, not followed
        if not self.resume:
            for old in SWEEP_FILES:
                (where / old).unlink(missing_ok=True)
        if self.progress:
            what = " (γ = 0: the quadratic cost, α × β)" if folder == GAMMA0 else ""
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


def _points(family: str, sw, summary: list[dict], metric: str, variant: str, own) -> list[FrontPoint]:
    v = f"compare.{variant}"
    out = []
    for s in summary:
        alpha = float(s.get(f"{v}.alpha", own.alpha))  # every family but beta sweeps α
        beta = float(s.get(f"{v}.beta", 0.0))  # alpha and electrical at γ > 0 run at β = 0
        gamma = float(s.get(f"{v}.gamma", 0.0))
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
        )
        p.scenario_point = family == "beta" and alpha == own.alpha and beta == own.beta
        out.append(p)
    return out


def _mark_fronts(points: list[FrontPoint]) -> None:
    for f in FAMILIES:
        fam = [p for p in points if p.family == f]
        for p in front(fam, "energy_j"):
            p.on_front = True
        for p in front(fam, "energy"):
            p.on_front_energy = True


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
            "electrical_against_sumsq": result.check,
            "notes": result.notes,
            **provenance(),
        },
    )
    return [out_dir / n for n in ("frontier.csv", "frontier_summary.csv", "frontier.json")]
