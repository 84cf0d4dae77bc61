"""The Python API's checks: back-ends against each other, stability over α × β, the paper's tables.

Part of the API of `mpc_depth.api` (and `mpc_depth`): `compare_solvers`, `stability` and `reproduce`,
each returning what its command writes, as data; api/sweeps.py holds `sweep`, `tune` and `frontier`.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mpc_depth.api.inputs import (
    DEFAULT_WORKERS,
    OutLike,
    PathLike,
    as_scenario,
    entry_point,
    made_out,
    prepared_out,
    solver_options_arg,
    whole_number,
)
from mpc_depth.api.runs import paper_scenario
from mpc_depth.control.solvers import QUADRATIC_SOLVERS, SOLVERS
from mpc_depth.errors import ArgumentError, BackendCapabilityError, ScenarioError
from mpc_depth.output.results import (
    MARGINS_CSV,
    SOLVERS_CSV,
    STABILITY_CSV,
    STABILITY_PNG,
    TABLES_CSV,
    TABLES_MD,
)

__all__ = ["compare_solvers", "stability", "reproduce", "SolverComparison", "StabilityMap", "Reproduction"]


# ---------------------------------------------------------------------------------------------------
# compare-solvers


@dataclass
class SolverComparison:
    """What `compare_solvers` returns: solvers.csv as data.

    Attributes
    ----------
    rows : list of dict
        One row per (variant, back-end): ``max_diff_inactive``, ``max_diff_active`` (N),
        ``agrees``, solve times, the back-end's own closed loop (``loop_energy``, …) and, for a
        variant with the electrical cost, the J check (``j_excess_max``, ``j_check_failed_steps``).
    reference : str
        The back-end that drove the shadow loop (of the first variant; each row's ``role`` says).
    tol : float
        The tolerance in N (quadratic cost).
    conic_tol : float
        The tolerance in N for a variant with the electrical cost (a power-cone program).
    skipped : dict
        Variant -> {back-end: why it was left out}: no power cones (the electrical cost), no
        envelope rows (a table map's, for the closed form), the electrical cost only (native).
    scenario : str
        The scenario's name.
    out_dir : pathlib.Path or None
        The folder written, when `out` was given.
    input_unit : str
        The unit of the input and of the tolerances: N for a thrust, rad for a fin.
    """

    rows: list[dict]
    reference: str
    tol: float
    conic_tol: float = 1e-5
    skipped: dict = field(default_factory=dict)
    scenario: str = ""
    out_dir: Path | None = None
    input_unit: str = "N"

    @property
    def agree(self) -> bool:
        """True when every back-end agrees with the reference within its tolerance and passes the
        J check (exit 0 of the command)."""
        return all(r["agrees"] for r in self.rows)


# the default comparison of the quadratic cost: every back-end but scs, the power cones' cross-check
# (slow on the QP); a variant with the electrical cost compares the back-ends with cones
DEFAULT_SOLVERS = tuple(name for name in QUADRATIC_SOLVERS if name != "scs")
DEFAULT_CONE_SOLVERS = ("clarabel", "native", "scs")


@entry_point  # flags and folders checked; the output folder's lock ends with the call
def compare_solvers(
    scenario,
    solvers: Sequence[str] | None = None,
    *,
    reference: str | None = None,
    tol: float = 1e-6,
    conic_tol: float = 1e-5,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    variants: Sequence[str] | None = None,
    overrides: Iterable[str] = (),
    out: OutLike | None = None,
    force: bool = False,
    progress=None,
) -> SolverComparison:
    """Run the same closed loop with several QP back-ends, as `mpc-depth compare-solvers` does.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
        The scenario (checked first, as every command checks it).
    solvers, reference : optional
        Back-ends to compare (default closed, osqp, clarabel, daqp; for a variant with the
        electrical cost the installed ones of clarabel, native and scs: only back-ends with power
        cones take part there, and native only there); the exact one that drives the loop (default: daqp if listed, else the
        first exact one; for the electrical cost, the first with cones).
    tol, conic_tol : float
        The largest first-move difference (N) an exact back-end may show; the same for a variant
        with the electrical cost, whose back-ends must also pass the J check (no step's J above
        that of the quadratic-cost solution under the electrical objective).
    options, variants, overrides : optional
        Solver options per back-end, e.g. ``{"osqp": {"eps_abs": 1e-3}}`` (only for back-ends
        compared); only these variants (default: all); ``FIELD=VALUE`` texts for the scenario.
    out, force, progress : optional
        Write solvers.csv there (a function of the scenario's name: a new folder where it says);
        write into a used `out`; called with a line of text as each loop finishes.

    Returns
    -------
    SolverComparison

    Examples
    --------
    >>> import mpc_depth
    >>> cmp = mpc_depth.compare_solvers(mpc_depth.paper_scenario("step"), ["closed", "daqp"])
    >>> cmp.agree, cmp.reference
    (True, 'daqp')
    >>> sorted({row["solver"] for row in cmp.rows})
    ['closed', 'daqp']
    """
    from mpc_depth.output.results import write_rows_csv
    from mpc_depth.studies.compare import compare_variant, summary_rows

    options = solver_options_arg(options)
    given = checked_backends(solvers, reference, tol, conic_tol, options)
    sc = as_scenario(scenario, overrides, check=True)
    settings = dict(sc.variants())
    chosen = list(dict.fromkeys(_names(variants, "variants"))) if variants is not None else list(settings)
    missing = [v for v in chosen if v not in settings]
    if missing or not chosen:
        raise ArgumentError(
            f"no variant {missing[0]!r} in the scenario; variants: {', '.join(settings)}"
            if missing
            else f"variants: none given; the scenario's: {', '.join(settings)}"
        )
    table = sc.power.thruster.model == "table"
    plans = {v: comparison_plan(v, settings[v], given, reference, tol, conic_tol, table) for v in chosen}
    compared = {n for names, _, _, _ in plans.values() for n in names}
    stray = sorted(set(options) - compared)
    if stray:  # what the comparison does not run takes no options (the command line's -O alike)
        raise ArgumentError(
            f"options for {', '.join(stray)}, which is not compared (compared: {', '.join(sorted(compared))})"
        )
    opts = solver_options(sc, options, compared)
    check_comparison(sc, settings, {v: plans[v][0] for v in chosen}, opts)
    folder = prepared_out(out, force, (SOLVERS_CSV,), sc.name)
    rows = [
        row
        for v in chosen
        for row in summary_rows(
            compare_variant(sc, v, settings[v], plans[v][0], plans[v][1], opts, progress=progress), plans[v][2]
        )
    ]
    if folder is not None:
        write_rows_csv(folder / SOLVERS_CSV, rows, timing=True)
    first = plans[chosen[0]][1] if chosen else (reference or "daqp")
    skipped = {v: plan[3] for v, plan in plans.items() if plan[3]}
    unit = "rad" if sc.plant.input == "fin" else "N"
    return SolverComparison(rows, first, float(tol), float(conic_tol), skipped, sc.name, folder, unit)


def check_comparison(sc, settings: dict, names: dict[str, list[str]], opts: dict[str, dict]) -> None:
    """Every (variant, back-end) of the comparison set up once with its options, as the comparison
    will, before any folder is made: an option a back-end refuses, or one not installed, is its
    error now (the set-ups' work estimated first, as the one check does)."""
    from mpc_depth.loop.simulate import design_from_scenario
    from mpc_depth.studies.check import check_backend, check_setups

    label = sc.source or sc.name
    plan = [
        (v, settings[v].model_copy(update={"solver": n, "solver_options": opts.get(n, {})}))
        for v, backends in names.items()
        for n in backends
    ]
    model = design_from_scenario(sc)
    check_setups(label, [s for _, s in plan], model.n_states)
    for v, s in plan:
        check_backend(s, model, label, v, sc.power)


def solver_options(sc, options: Mapping[str, Any] | None, compared: set[str]) -> dict[str, dict]:
    """The options per back-end: those given, and the scenario's own for its back-end when compared."""
    opts = {k: dict(v) for k, v in (options or {}).items()}
    if sc.controller.solver_options and sc.controller.solver in compared:
        opts.setdefault(sc.controller.solver, {}).update(sc.controller.solver_options)
    return opts


def checked_backends(
    solvers: Sequence[str] | None,
    reference: str | None,
    tol: float,
    conic_tol: float,
    options: Mapping[str, Any] | None,
) -> list[str] | None:
    """`compare_solvers`'s arguments checked before any work: the tolerances, every back-end's name
    (UnknownBackendError), the options only for back-ends that take part; the names without repeats."""
    from mpc_depth.studies.compare import choose_reference, is_known

    for value, name in ((tol, "tol"), (conic_tol, "conic_tol")):
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise ArgumentError(f"{name}: expected a finite number >= 0; found {value!r}")
    given = list(dict.fromkeys(_names(solvers, "solvers"))) if solvers is not None else None
    if given is not None and not given:
        raise ArgumentError("solvers: none given; give back-ends to compare, or None for the default ones")
    if reference is not None and not isinstance(reference, str):
        raise ArgumentError(f"reference: expected a back-end's name; found {reference!r}")
    for name in given or []:
        if not is_known(name):
            choose_reference([name])  # the one sentence for an unknown back-end
    known = set(given) if given is not None else set(SOLVERS)
    stray = sorted(set(options or {}) - known - ({reference} if reference else set()))
    if stray:
        raise ArgumentError(
            f"options for {', '.join(stray)}, which is not compared (solvers {','.join(sorted(known))})"
        )
    return given


def _names(values, name: str) -> list[str]:
    """Names as a list: a text is one name, or several separated by commas (as --solvers takes them)."""
    if isinstance(values, str):
        return [v.strip() for v in values.split(",") if v.strip()]
    try:
        out = list(values)
    except TypeError:
        raise ArgumentError(f"{name}: expected names; found {type(values).__name__} {values!r}") from None
    wrong = [v for v in out if not isinstance(v, str)]
    if wrong:
        raise ArgumentError(f"{name}: expected names (texts); found {wrong[0]!r}")
    return out


def comparison_plan(
    variant: str,
    settings,
    given: list[str] | None,
    reference: str | None,
    tol: float,
    conic_tol: float,
    table: bool = False,
) -> tuple[list[str], str, float, dict[str, str]]:
    """(back-ends, reference, tolerance, {back-end left out: why}) of one variant's comparison: for the
    electrical cost the back-ends with power cones (BackendCapabilityError when none is given), or
    for a table map's (`table`: its envelope's QP) every exact back-end (native too when given),
    judged by `tol`; for the quadratic cost the back-ends given but native (the electrical cost's
    only), which cannot be its reference either."""
    from mpc_depth.control.solvers import is_installed
    from mpc_depth.studies.compare import choose_reference, has_cones, is_electrical

    if is_electrical(settings) and table:
        names = [n for n in (given if given is not None else list(DEFAULT_SOLVERS)) if n != "closed"]
        skipped = {n: "the closed form cannot take a table map's envelope" for n in given or [] if n not in names}
        if not names:
            raise BackendCapabilityError(
                f"variant {variant!r} has the electrical cost of a table map (a QP with the envelope's rows), "
                "which the closed form cannot take: compare daqp, osqp, clarabel, native"
            )
        ref = reference if reference in names else ("daqp" if "daqp" in names else names[0])
        return (names if ref in names else [ref, *names]), ref, tol, skipped
    if is_electrical(settings):
        names = given if given is not None else [n for n in DEFAULT_CONE_SOLVERS if is_installed(n)]
        skipped = {n: "no power cones for the electrical cost" for n in names if not has_cones(n)}
        names = [n for n in names if has_cones(n)]
        if not names:
            raise BackendCapabilityError(
                f"variant {variant!r} has the electrical cost (a power-cone program); none of "
                f"{', '.join(given or [])} solves its power term: compare clarabel, native or scs"
            )
        ref = reference if reference is not None and has_cones(reference) else names[0]
        return (names if ref in names else [ref, *names]), ref, conic_tol, skipped
    names = given if given is not None else list(DEFAULT_SOLVERS)
    skipped = {n: "it solves the electrical cost only" for n in names if n == "native"}
    names = [n for n in names if n not in skipped]
    if not names or reference == "native":
        instead = (
            "--reference osqp, clarabel or daqp"
            if names
            else "--solvers among osqp, clarabel, daqp (closed beside one)"
        )
        raise BackendCapabilityError(
            f"variant {variant!r} has the quadratic cost, which native does not solve (it is the electrical "
            f"cost's back-end): give {instead}, or --variant an electrical variant"
        )
    ref = choose_reference(names, reference)
    return (names if ref in names else [ref, *names]), ref, tol, skipped


# ---------------------------------------------------------------------------------------------------
# stability


@dataclass
class StabilityMap:
    """What `stability` returns: stability.csv as data, and the grid as arrays.

    Attributes
    ----------
    alphas, betas : numpy.ndarray
        The grid's axes.
    eq26_radius, full_loop_radius : numpy.ndarray
        (len(alphas), len(betas)) spectral radii; cell [i, j] is alphas[i], betas[j].
    rows : list of dict
        stability.csv: alpha, beta, eq26_radius, full_loop_radius, stable.
    scenario : str
        The scenario's name.
    prediction_horizon, control_horizon : int
        p and m of the scenario's controller.
    points : list of (str, float, float, float, float)
        (label, α, β, eq. 26 radius, full-loop radius) at each variant's α and β, the controller's
        (when no variant has them) and the paper's (when no variant has them).
    margins : list of dict
        margins.csv: at each of `points`, its label, α and β and the unconstrained loop's gain, phase
        and delay margins, sensitivity peaks and noise-to-thrust gains (`analysis.margins.LoopMargins`).
    elapsed : float
        Seconds the grid took.
    out_dir : pathlib.Path or None
        The folder written, when `out` was given; ``written``: the files written there.
    input_unit : str
        The unit of the input: N for a thrust, rad for a fin (the noise-to-input gains are per metre).
    """

    alphas: Any
    betas: Any
    eq26_radius: Any
    full_loop_radius: Any
    rows: list[dict] = field(default_factory=list)
    scenario: str = ""
    prediction_horizon: int = 0
    control_horizon: int = 0
    points: list[tuple] = field(default_factory=list)
    elapsed: float = 0.0
    out_dir: Path | None = None
    written: list[str] = field(default_factory=list)
    margins: list[dict] = field(default_factory=list)
    input_unit: str = "N"

    @property
    def stable(self) -> bool:
        """True when every cell's full-loop radius is below 1."""
        return bool((self.full_loop_radius < 1.0).all())


@entry_point  # flags and folders checked; the output folder's lock ends with the call
def stability(
    scenario=None,
    *,
    alphas="0.01:0.5:50",
    betas="0,log:-5:-1.30103:38",
    overrides: Iterable[str] = (),
    out: OutLike | None = None,
    force: bool = False,
    plot: bool = False,
) -> StabilityMap:
    """Spectral radius of eq. 26 and of the full unconstrained loop over an α × β grid,
    as `mpc-depth stability` computes it.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario, optional
        Its design model, p and m are used (default: the paper's step).
    alphas, betas : str or sequence of float
        The grid (values >= 0): values, or text ``START:STOP:COUNT``, ``log:A:B:N`` or ``v1,v2,…``.
    overrides : iterable of str
        ``FIELD=VALUE`` texts applied to the scenario.
    out : str, pathlib.Path or callable, optional
        Write stability.csv there (and stability.png with `plot`); a function of the scenario's
        name: a new folder where it says.
    force : bool
        Write into an `out` folder that holds files already.
    plot : bool
        Also draw stability.png (needs matplotlib).

    Returns
    -------
    StabilityMap

    Examples
    --------
    >>> import mpc_depth
    >>> grid = mpc_depth.stability(alphas=[0.01, 0.1], betas=[0.0, 1e-4])
    >>> grid.eq26_radius.shape, grid.stable
    ((2, 2), True)
    >>> round(float(grid.eq26_radius[0, 1]), 3)
    0.739
    """
    import time

    from mpc_depth.analysis.stability import stability_grid, stability_rows
    from mpc_depth.loop.simulate import design_from_scenario
    from mpc_depth.output.results import write_rows_csv
    from mpc_depth.studies.check import check_stability_grid

    a, b = stability_axis(alphas, "alphas", "α"), stability_axis(betas, "betas", "β")
    sc = as_scenario(paper_scenario("step") if scenario is None else scenario, overrides, check=True)
    model, c = design_from_scenario(sc), sc.controller
    label = str(scenario) if isinstance(scenario, (str, Path)) else (sc.source or sc.name)
    check_stability_grid(label, model, c.prediction_horizon, c.control_horizon, a, b)
    folder = prepared_out(out, force, (STABILITY_CSV, MARGINS_CSV, STABILITY_PNG), sc.name)
    t0 = time.perf_counter()
    try:
        grid = stability_grid(model, c.prediction_horizon, c.control_horizon, a, b)
    except ValueError as exc:
        raise ArgumentError(str(exc)) from None
    result = StabilityMap(
        grid["alpha"],
        grid["beta"],
        grid["eq26_radius"],
        grid["full_loop_radius"],
        stability_rows(grid),
        sc.name,
        c.prediction_horizon,
        c.control_horizon,
        stability_points(sc, model),
        time.perf_counter() - t0,
        folder,
    )
    result.margins = point_margins(sc, model, result.points)
    result.input_unit = "rad" if sc.plant.input == "fin" else "N"
    if folder is not None:
        write_rows_csv(folder / STABILITY_CSV, result.rows)
        result.written.append(STABILITY_CSV)
        write_rows_csv(folder / MARGINS_CSV, result.margins)
        result.written.append(MARGINS_CSV)
        if plot:
            plot_stability_map(folder / STABILITY_PNG, grid, sc, model)
            result.written.append(STABILITY_PNG)
    return result


def stability_axis(values, name: str, symbol: str):
    """One axis of the stability grid: text in the range grammar or numbers (a sequence, a numpy
    array, a range), finite and >= 0, sorted, without repeats. Raises ArgumentError naming `name`
    (ProblemTooLargeError past a sweep's MAX_ROWS values, before they are made)."""
    import numpy as np

    from mpc_depth.analysis.stability import parse_range
    from mpc_depth.config.grid import MAX_ROWS
    from mpc_depth.errors import ProblemTooLargeError

    if not isinstance(values, (str, np.ndarray)) and hasattr(values, "__len__") and len(values) > MAX_ROWS:
        raise ProblemTooLargeError(f"{name}: {len(values):,} values; an axis holds at most {MAX_ROWS:,}")
    try:
        if isinstance(values, str):
            arr = parse_range(values)
        else:
            items = values.ravel().tolist() if isinstance(values, np.ndarray) else _axis_items(values, name)
            bad = [v for v in items if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number))]
            if bad:
                raise ArgumentError(f"{name}: expected numbers; found {bad[0]!r}")
            arr = np.asarray(items, dtype=float)
    except ValueError as exc:
        if isinstance(exc, ArgumentError | ProblemTooLargeError):
            raise
        raise ArgumentError(f"{name}: {exc}") from None
    if arr.size == 0:
        raise ArgumentError(f"{name}: empty; give at least one {symbol}")
    bad = arr[~np.isfinite(arr) | (arr < 0)]
    if bad.size:
        raise ArgumentError(f"{name}: {symbol} must be finite and >= 0, found {bad[0]:g} in {_short(values)}")
    return np.unique(arr)


def _short(values) -> str:
    text = repr(values)
    return text if len(text) <= 80 else text[:77] + "..."


def _axis_items(values, name: str) -> list:
    """The values of a sequence (or of any iterable; one number alone is one value)."""
    if isinstance(values, (int, float)) and not isinstance(values, bool):
        return [values]
    try:
        return list(values)
    except TypeError:
        raise ArgumentError(f"{name}: expected numbers or text such as '0.01:0.5:50'; found {_short(values)}") from None


def stability_points(sc, model) -> list[tuple]:
    """(label, α, β, eq. 26 radius, full-loop radius) at each variant's α and β, the controller's
    and the paper's (each unless a variant has them)."""
    import numpy as np

    from mpc_depth.analysis.stability import eq26_radius, full_loop_radius
    from mpc_depth.config.sections import PAPER_ALPHA, PAPER_BETA

    p, m = sc.controller.prediction_horizon, sc.controller.control_horizon
    own = (sc.controller.alpha, sc.controller.beta)
    points = [(name, (s.alpha, s.beta)) for name, s in sc.variants()]
    if not any(np.allclose(pt, own) for _, pt in points):
        points.insert(0, ("controller", own))
    if not any(np.allclose(pt, (PAPER_ALPHA, PAPER_BETA)) for _, pt in points):
        points.append(("paper", (PAPER_ALPHA, PAPER_BETA)))
    return [
        (label, a, b, eq26_radius(model, p, m, a, b), full_loop_radius(model, p, m, a, b)) for label, (a, b) in points
    ]


def point_margins(sc, model, points: list[tuple]) -> list[dict]:
    """The rows of margins.csv: the loop margins at each point's α and β, with the grid's p and m."""
    from mpc_depth.analysis.margins import loop_margins

    p, m = sc.controller.prediction_horizon, sc.controller.control_horizon
    return [
        {"point": label, "alpha": a, "beta": b, **loop_margins(model, p, m, a, b, sc.sample_time).as_dict()}
        for label, a, b, *_ in points
    ]


def plot_stability_map(path: Path, grid, sc, model) -> None:
    """stability.png: the grid's radii, the controller's and the paper's point marked (needs matplotlib)."""
    from mpc_depth.analysis.stability import eq26_radius, full_loop_radius
    from mpc_depth.config.sections import PAPER_ALPHA, PAPER_BETA
    from mpc_depth.plots.stability import plot_stability

    c = sc.controller
    p, m = c.prediction_horizon, c.control_horizon

    def radii(a: float, b: float) -> tuple[float, float]:
        return eq26_radius(model, p, m, a, b), full_loop_radius(model, p, m, a, b)

    plot_stability(
        path,
        grid,
        title=f"{sc.name}: stability margin 1 − ρ (ρ the spectral radius) over α × β (p = {p}, m = {m}, Tc = {sc.sample_time:.4g} s)",
        own=(c.alpha, c.beta),
        own_radii=radii(c.alpha, c.beta),
        paper_radii=radii(PAPER_ALPHA, PAPER_BETA),
    )


# ---------------------------------------------------------------------------------------------------
# reproduce


@dataclass
class Reproduction:
    """What `reproduce` returns: tables.csv as data, and tables.md as text.

    Attributes
    ----------
    tables : list of TableRow
        One per published value: ``table, metric, column, published, mean, std, within``.
    markdown : str
        tables.md.
    seeds : int
        Noise seeds per table entry.
    out_dir : pathlib.Path or None
        The folder written, when `out` was given; ``written``: what was written there.
    """

    tables: list
    markdown: str
    seeds: int = 0
    out_dir: Path | None = None
    written: list[str] = field(default_factory=list)

    @property
    def rows(self) -> list[dict]:
        """tables.csv: one dict per published value."""
        return [t.as_dict() for t in self.tables]

    @property
    def within(self) -> int:
        """How many published values lie within the reproduced mean ± 2 std."""
        return sum(t.within is True for t in self.tables)


@entry_point  # flags and folders checked; the output folder's lock ends with the call
def reproduce(
    seeds: int = 20,
    *,
    paper_dir: PathLike | None = None,
    workers: int = DEFAULT_WORKERS,
    out: OutLike | None = None,
    force: bool = False,
    plot: bool = False,
    on_total=None,
    on_start=None,
    on_progress=None,
) -> Reproduction:
    """The paper's Tables 3-7 over many noise seeds, beside the published numbers, as
    `mpc-depth reproduce` runs them.

    Parameters
    ----------
    seeds : int
        Noise seeds per table entry.
    paper_dir : str or pathlib.Path, optional
        A folder with step.yaml, sine.yaml and triangle.yaml (default: the shipped ones).
    workers : int
        Local worker processes (default: one per core, as the command line).
    out : str, pathlib.Path or callable, optional
        Write tables.md, tables.csv and each table's sweep rows there (a function of the name
        "paper-reproduction": a new folder where it says).
    force : bool
        Write into an `out` folder that holds files already.
    plot : bool
        Also draw the paper's figures under `out`/figures (needs matplotlib).
    on_total, on_start, on_progress : callable, optional
        Called with the number of runs planned; with a table's label and its runs as it starts;
        with the number of runs just finished.

    Returns
    -------
    Reproduction

    Examples
    --------
    >>> import mpc_depth
    >>> result = mpc_depth.reproduce(seeds=1)
    >>> len(result.tables), sorted({t.table for t in result.tables})[0]
    (61, 'table_3')
    >>> step = {(t.metric, t.column): t for t in result.tables if t.table == "table_3"}
    >>> step["settling_time", "conventional"].published, round(step["settling_time", "conventional"].mean, 2)
    (12.67, 12.67)
    """
    from mpc_depth.output.results import atomic_write_text, write_rows_csv
    from mpc_depth.studies.reproduce import planned_runs, reproduce_tables, tables_markdown

    seeds, workers = whole_number(seeds, "seeds"), whole_number(workers, "workers")
    where = checked_paper_dir(seeds, workers, paper_dir)
    with tempfile.TemporaryDirectory(prefix="mpc-depth-reproduce-") as tmp:
        folder = made_out(out, force, (TABLES_MD, TABLES_CSV), "paper-reproduction") if out is not None else Path(tmp)
        if on_total is not None:
            on_total(planned_runs(seeds))
        tables = reproduce_tables(where, seeds, folder, workers=workers, on_progress=on_progress, on_start=on_start)
        result = Reproduction(tables, tables_markdown(tables, seeds), seeds, None if out is None else folder)
        if out is not None:
            write_rows_csv(folder / TABLES_CSV, result.rows)
            atomic_write_text(folder / TABLES_MD, result.markdown)
            result.written += [TABLES_MD, TABLES_CSV]
            if plot:
                result.written += paper_figures(where, folder)
    return result


def checked_paper_dir(seeds: int, workers: int, paper_dir: PathLike | None) -> Path:
    """`reproduce`'s arguments checked, and each paper scenario as every command checks it (for
    `seeds` runs); the folder of the paper's scenarios."""
    from mpc_depth.api.support import PAPER_SCENARIOS
    from mpc_depth.output.shipped import paper_dir as shipped_paper_dir

    seeds, workers = whole_number(seeds, "seeds"), whole_number(workers, "workers")
    where = Path(paper_dir) if paper_dir is not None else shipped_paper_dir()
    missing = [n for n in PAPER_SCENARIOS if not (where / n).is_file()]
    if missing:
        raise ArgumentError(f"paper_dir: {where} lacks {', '.join(missing)}")
    for name in PAPER_SCENARIOS:  # every input checked before any work
        scenario = as_scenario(where / name, check=True, runs=seeds)
        lacking = [v for v in ("conventional", "energy") if v not in dict(scenario.variants())]
        if lacking:
            raise ScenarioError(
                f"{where / name}: compare: reproduce runs the paper's variants conventional and energy "
                f"(the tables' two columns); this file lacks {' and '.join(lacking)}"
            )
    return where


def paper_figures(paper_dir: Path, out_dir: Path) -> list[str]:
    """The paper's figures under `out_dir`/figures: the step, sine and triangle runs of seed 0 (each
    in its run folder, trajectory.png) and Figure 1 (stability.png); what was written."""
    from mpc_depth.api.support import PAPER_SCENARIOS
    from mpc_depth.config import load_scenario
    from mpc_depth.output.results import write_run
    from mpc_depth.plots import plot_run
    from mpc_depth.studies.experiment import run_scenario
    from mpc_depth.studies.sweep import noise_seed

    seed = noise_seed(0, 0)
    for name in PAPER_SCENARIOS:
        folder = out_dir / "figures" / name.removesuffix(".yaml")
        folder.mkdir(parents=True, exist_ok=True)
        result = run_scenario(load_scenario(paper_dir / name), seed=seed)
        write_run(folder, result, source=str(paper_dir / name))
        plot_run(folder)
    return ["figures/*/trajectory.png", figure_1(paper_dir, out_dir)]


def figure_1(paper_dir: Path, out_dir: Path) -> str:
    """The paper's Figure 1: eq. 26 over α ∈ [0.01, 0.5] × β ∈ [0, 0.05], beside the full loop's radius."""
    import numpy as np

    from mpc_depth.analysis.stability import eq26_radius, full_loop_radius, stability_grid
    from mpc_depth.config import load_scenario
    from mpc_depth.loop.simulate import design_from_scenario
    from mpc_depth.plots.stability import plot_stability

    sc = load_scenario(paper_dir / "step.yaml")
    model, c = design_from_scenario(sc), sc.controller
    p, m = c.prediction_horizon, c.control_horizon
    grid = stability_grid(model, p, m, np.linspace(0.01, 0.5, 50), np.linspace(0.0, 0.05, 51))
    radii = (eq26_radius(model, p, m, 0.01, 1e-4), full_loop_radius(model, p, m, 0.01, 1e-4))
    plot_stability(
        out_dir / "figures" / STABILITY_PNG,
        grid,
        paper_radii=radii,
        title=f"Figure 1: spectral radius over α × β (p = {p}, m = {m})",
    )
    return "figures/stability.png"
