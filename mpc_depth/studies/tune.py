"""β (optionally α) tuned to an error budget: the least energy whose mean error over seeds stays
within a bound.

A coarse sweep (sweep.make_sweep / run_sweep) over β ∈ {0} ∪ a log grid (and α over a log grid with
`tune_alpha`) finds, for each α, the feasible grid β of least mean energy; when the next larger grid
β breaks the budget, bisection on β (geometric midpoints) narrows the boundary between them. Every
evaluation runs the same noise seeds (the sweep's common streams, SeedSequence(root_seed)), so
points differ only by their settings. The answer is the evaluated point of least mean energy whose
mean error is ≤ the budget and whose runs all finished ok; the energy saved is against β = 0 at
the scenario's α. The search assumes the error grows with β between neighbouring grid points
(it does on the paper's sine, which tests/test_tune.py checks; every point's numbers are in
tune.csv, so a violation shows). The budget holds on the seeds used; on other seeds the chosen
point, which sits at the boundary, can be a hair over it: use enough seeds, or a small margin.

The swept fields are the variant's own overrides, `compare.<variant>.beta` (and `.alpha`), so a
variant that sets its own β is tuned all the same; the scenario's baseline is set to the variant for
the runs, so each (point, seed) is one closed loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from mpc_depth.errors import ArgumentError
from mpc_depth.output.results import SWEEP_FILES, TUNE_CSV, TUNE_JSON
from mpc_depth.studies.grids import input_scale, require_thrust, tune_alphas, tune_betas

ERROR_METRICS = (
    "mean_abs_error",
    "max_abs_error",
    "mean_abs_error_steady",
    "mean_abs_error_true",
    "max_abs_error_true",
    "mean_abs_error_steady_true",
)
ENERGY_METRICS = ("energy", "energy_j", "thruster_energy_j")
DEFAULT_BETAS = tune_betas()  # 0, 1e-6 … 1e-2, 3 per decade (for 16 N; studies/grids.py scales it)
DEFAULT_ALPHAS = tune_alphas()  # 0.01 … 0.5 (for 16 N)


@dataclass
class TunePoint:
    alpha: float
    beta: float
    stage: str  # "coarse" or "bisect"
    runs: int
    runs_ok: int
    error_mean: float
    error_std: float
    energy_mean: float
    energy_std: float
    feasible: bool


@dataclass
class TuneResult:
    scenario: str
    variant: str
    metric: str
    energy_metric: str
    max_error: float
    seeds: list[int]  # seed indices (the sweep's), and the noise seeds they stand for
    noise_seeds: list[int]
    root_seed: int
    points: list[TunePoint]
    choice: TunePoint | None  # None: no evaluated point meets the budget
    reference: TunePoint | None  # β = 0 at the scenario's α
    tuned_alpha: bool = False
    notes: list[str] = field(default_factory=list)
    out_dir: Path | None = None  # where the API wrote tune.csv and tune.json, if it did
    input_unit: str = "N"  # the input's unit: N for a thrust, rad for a fin (Σu² is in its square)

    @property
    def saved_pct(self) -> float:
        """Energy saved by the choice against β = 0 at the scenario's α, in %."""
        if self.choice is None or self.reference is None or not self.reference.energy_mean:
            return math.nan
        return 100.0 * (self.reference.energy_mean - self.choice.energy_mean) / self.reference.energy_mean

    @property
    def overrides(self) -> list[str]:
        """The `--set` overrides that select the choice."""
        if self.choice is None:
            return []
        beta = [f"compare.{self.variant}.beta={self.choice.beta!r}"]
        return ([f"compare.{self.variant}.alpha={self.choice.alpha!r}"] if self.tuned_alpha else []) + beta

    def to_dict(self) -> dict:
        return {
            **{k: v for k, v in asdict(self).items() if k not in ("points", "out_dir")},
            "saved_pct": self.saved_pct,
            "overrides": self.overrides,
            "points": [asdict(p) for p in self.points],
        }


def _num(text) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def _stats(values: list[float]) -> tuple[float, float]:
    a = np.array(values, dtype=float)
    if a.size == 0 or not np.all(np.isfinite(a)):
        return math.nan, math.nan
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


def _point(
    rows: list[dict], alpha: float, beta: float, stage: str, metric: str, energy_metric: str, max_error: float
) -> TunePoint:
    ok = [r for r in rows if r["status"] == "ok"]
    err = _stats([_num(r[metric]) for r in ok])
    en = _stats([_num(r[energy_metric]) for r in ok])
    feasible = len(ok) == len(rows) > 0 and math.isfinite(err[0]) and err[0] <= max_error
    return TunePoint(alpha, beta, stage, len(rows), len(ok), err[0], err[1], en[0], en[1], feasible)


def _check_options(metric: str, energy_metric: str, max_error, seeds, bisections) -> None:
    """ArgumentError for a bad option of `tune`."""
    if metric not in ERROR_METRICS:
        raise ArgumentError(f"--metric: {metric!r} is not an error metric; allowed: {', '.join(ERROR_METRICS)}")
    if energy_metric not in ENERGY_METRICS:
        raise ArgumentError(f"--energy-metric: {energy_metric!r}; allowed: {', '.join(ENERGY_METRICS)}")
    if not (isinstance(max_error, (int, float)) and math.isfinite(max_error) and max_error > 0):
        raise ArgumentError(f"--max-error: expected a positive number of metres, found {max_error!r}")
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ArgumentError(f"--seeds: expected a whole number >= 1, found {seeds!r}")
    if isinstance(bisections, bool) or not isinstance(bisections, int) or bisections < 0:
        raise ArgumentError(f"--bisections: expected a whole number >= 0, found {bisections!r}")


def _grids(alpha0: float, tune_alpha: bool, betas, alphas, scale: float = 1.0) -> tuple[list[float], list[float]]:
    """The coarse sweep's β grid (with 0) and α grid (α0 alone unless tune_alpha); the defaults on the
    vehicle's `scale` (studies/grids.py: 16 N / u_max). An α grid without tune_alpha is refused
    (it would be ignored)."""
    if alphas is not None and not tune_alpha:
        raise ArgumentError("--alphas: the α grid is searched with --alpha only (without it α stays the variant's)")
    betas = None if betas is None else list(betas)
    alphas = None if alphas is None else list(alphas)
    if betas is not None and all(isinstance(v, (int, float)) and v == 0 for v in betas):
        raise ArgumentError(f"--betas: expected a β > 0 to search (β = 0 is always in the grid); found {betas!r}")
    if alphas == []:
        raise ArgumentError("--alphas: expected α values to search; found none")
    beta_grid = sorted({float(b) for b in (tune_betas(scale) if betas is None else betas)} | {0.0})
    alpha_grid = (
        sorted({float(a) for a in (tune_alphas(scale) if alphas is None else alphas)} | {alpha0})
        if tune_alpha
        else [alpha0]
    )
    for name, grid in (("beta", beta_grid), ("alpha", alpha_grid)):
        if any(not math.isfinite(x) or x < 0 for x in grid):
            raise ArgumentError(f"--{name}s: expected numbers >= 0, found {grid!r}")
    return beta_grid, alpha_grid


def _bisect(
    alpha: float,
    points: list[TunePoint],
    evaluate,
    out_dir: Path,
    bisections: int,
    n_probe: int,
    notes: list[str],
    progress,
) -> int:
    """Refine the budget's boundary in β on the coarse row of α: bisect (geometrically) between the
    least-energy point in budget and the next larger β, appending each probe to `points` and what
    stopped the search to `notes`; returns the probe count so far (the folders' numbering)."""
    row = sorted((p for p in points if p.alpha == alpha and p.stage == "coarse"), key=lambda p: p.beta)
    feasible = [p for p in row if p.feasible]
    if not feasible:
        return n_probe
    best = min(feasible, key=lambda p: p.energy_mean)
    above = [p for p in row if p.beta > best.beta]
    if not above:
        notes.append(
            f"α = {alpha:.4g}: the largest β of the grid ({best.beta:.4g}) is within the budget; "
            "give larger --betas to search further"
        )
        return n_probe
    if above[0].feasible:
        return n_probe  # a larger β in budget but with more energy: no boundary to refine here
    lo, hi = best.beta, above[0].beta
    for _ in range(bisections):
        mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
        if not lo < mid < hi or (hi - lo) <= BETA_RTOL * hi:  # β has stopped changing: converged
            notes.append(
                f"α = {alpha:.4g}: β converged to {lo:.6g} (its bracket is within {BETA_RTOL:g} of β); "
                "no more bisections"
            )
            break
        n_probe += 1
        if progress:
            progress(f"bisection {n_probe}: α = {alpha:.4g}, β = {mid:.4g}")
        (p,) = evaluate([alpha], [mid], out_dir / "bisect" / f"{n_probe:02d}", "bisect")
        points.append(p)
        if p.feasible:
            lo = mid
        else:
            hi = mid
    return n_probe


def tune(
    base_path: str | Path,
    max_error: float,
    out_dir: str | Path,
    *,
    seeds: int = 3,
    root_seed: int = 0,
    metric: str = "mean_abs_error",
    energy_metric: str = "energy",
    tune_alpha: bool = False,
    betas: Iterable[float] | None = None,
    alphas: Iterable[float] | None = None,
    bisections: int = 6,
    overrides: Iterable[str] = (),
    variant: str | None = None,
    workers: int = 1,
    progress: Callable[[str], None] | None = None,
) -> TuneResult:
    """The tuned point of the module docstring; sweep files go below `out_dir` (which must exist):
    `coarse/` and `bisect/NN/`. Raises ArgumentError for a bad option, ScenarioError for a bad file."""
    from mpc_depth.config import load_scenario
    from mpc_depth.studies.sweep import noise_seed
    from mpc_depth.studies.sweep.definition import swept_variant

    base_path = Path(base_path)
    overrides = list(overrides)
    _check_options(metric, energy_metric, max_error, seeds, bisections)
    scenario = load_scenario(base_path, overrides)
    variant = swept_variant(scenario, variant, "--variant", base_path.name)
    if "." in variant:
        raise ArgumentError(f"--variant: cannot tune a variant whose name has a dot ({variant!r})")
    own = scenario.variant(variant)
    if energy_metric != "energy":
        require_thrust(scenario, f"--energy-metric {energy_metric}: joules price a thrust")
    alpha0 = own.alpha
    beta_grid, alpha_grid = _grids(alpha0, tune_alpha, betas, alphas, input_scale(own.u_max))
    evaluate = _Evaluator(
        base_path,
        scenario.name,
        variant,
        overrides + [f"baseline={variant}"],
        seeds,
        root_seed,
        workers,
        (metric, energy_metric, max_error),
    )
    out_dir = Path(out_dir)

    if progress:
        progress(f"coarse sweep: {len(alpha_grid)} α × {len(beta_grid)} β × {seeds} seed{'' if seeds == 1 else 's'}")
    points = evaluate(alpha_grid, beta_grid, out_dir / "coarse", "coarse")
    notes: list[str] = []
    n_probe = 0
    for alpha in alpha_grid:
        n_probe = _bisect(alpha, points, evaluate, out_dir, bisections, n_probe, notes, progress)
    feasible = [p for p in points if p.feasible]
    choice = min(feasible, key=lambda p: (p.energy_mean, -p.beta)) if feasible else None
    reference = next((p for p in points if p.alpha == alpha0 and p.beta == 0.0 and p.stage == "coarse"), None)
    if choice is None:
        notes.append(
            f"no point meets {metric} <= {max_error:g}"
            + (f" (β = 0 gives {reference.error_mean:.4g})" if reference is not None else "")
        )
    seed_list = list(range(seeds))
    return TuneResult(
        scenario.name,
        variant,
        metric,
        energy_metric,
        float(max_error),
        seed_list,
        [noise_seed(root_seed, j) for j in seed_list],
        root_seed,
        points,
        choice,
        reference,
        tune_alpha,
        notes,
        input_unit="rad" if scenario.plant.input == "fin" else "N",
    )


@dataclass(frozen=True)
class _Evaluator:
    """The tuned points of an α × β grid: a sweep below a folder of its own, one point per cell."""

    base_path: Path
    name: str
    variant: str
    overrides: list
    seeds: int
    root_seed: int
    workers: int
    judged: tuple  # (error metric, energy metric, max_error): how a cell becomes a TunePoint

    def __call__(self, alpha_values: list[float], beta_values: list[float], where: Path, stage: str) -> list[TunePoint]:
        from mpc_depth.studies.sweep import make_sweep, run_sweep

        a_field, b_field = f"compare.{self.variant}.alpha", f"compare.{self.variant}.beta"
        where.mkdir(parents=True, exist_ok=True)
        for old in SWEEP_FILES:  # a forced re-run replaces this folder's sweep
            (where / old).unlink(missing_ok=True)
        sw = make_sweep(
            self.base_path,
            {a_field: alpha_values, b_field: beta_values},
            seeds=self.seeds,
            root_seed=self.root_seed,
            overrides=self.overrides,
            variant=self.variant,
            name=f"{self.name}-tune-{stage}",
            label="tune",
        )
        res = run_sweep(sw, where, workers=self.workers)
        by_cell: dict[int, list[dict]] = {}
        for r in res.rows:
            by_cell.setdefault(int(r["cell"]), []).append(r)
        return [
            _point(by_cell.get(i, []), float(c[a_field]), float(c[b_field]), stage, *self.judged)
            for i, c in enumerate(sw.cells)
        ]


BETA_RTOL = 1e-6  # bisection on β stops once its bracket is this narrow, relative to β


def write_tune(out_dir: str | Path, result: TuneResult) -> None:
    """tune.csv (every evaluated point) and tune.json (the choice, the reference and the search)."""
    from mpc_depth.output.results import provenance, write_json, write_rows_csv

    out_dir = Path(out_dir)
    write_rows_csv(out_dir / TUNE_CSV, [asdict(p) for p in result.points])
    write_json(out_dir / TUNE_JSON, {**result.to_dict(), **provenance()})
