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

from mpc_depth.errors import ScenarioError
from mpc_depth.control.solvers import SOLVERS
from mpc_depth.output.results import SOLVERS_CSV, STABILITY_CSV, STABILITY_PNG, TABLES_CSV, TABLES_MD

from mpc_depth.api.inputs import PathLike, as_scenario, prepared_out
from mpc_depth.api.runs import paper_scenario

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
        Variant -> back-ends left out because they pose no power cones.
    """

    rows: list[dict]
    reference: str
    tol: float
    conic_tol: float = 1e-5
    skipped: dict = field(default_factory=dict)

    @property
    def agree(self) -> bool:
        """True when every back-end agrees with the reference within its tolerance and passes the
        J check (exit 0 of the command)."""
        return all(r["agrees"] for r in self.rows)


# the default comparison of the quadratic cost: every back-end but scs, the power cones' cross-check
# (slow on the QP); a variant with the electrical cost compares the back-ends with cones
DEFAULT_SOLVERS = tuple(name for name in SOLVERS if name != "scs")
DEFAULT_CONE_SOLVERS = ("clarabel", "scs")


def compare_solvers(scenario, solvers: Sequence[str] | None = None, *,
                    reference: str | None = None, tol: float = 1e-6, conic_tol: float = 1e-5,
                    options: Mapping[str, Mapping[str, Any]] | None = None, variants: Sequence[str] | None = None,
                    overrides: Iterable[str] = (), out: PathLike | None = None, force: bool = False,
                    progress=None) -> SolverComparison:
    """Run the same closed loop with several QP back-ends, as `mpc-depth compare-solvers` does.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
        The scenario.
    solvers : sequence of str, optional
        Back-ends to compare (closed, osqp, clarabel, daqp, scs, qpsolvers:NAME); default
        closed, osqp, clarabel, daqp, and for a variant with the electrical cost the installed
        ones of clarabel and scs (only back-ends with power cones take part in such a variant).
    reference : str, optional
        The exact back-end that drives the loop (default: daqp if listed, else the first exact one;
        for the electrical cost, the first with cones).
    tol : float
        The largest first-move difference (N) an exact back-end may show.
    conic_tol : float
        The same for a variant with the electrical cost; its back-ends must also pass the J check
        (no step's J above that of the quadratic-cost solution under the electrical objective).
    options : mapping, optional
        Solver options per back-end, e.g. ``{"osqp": {"eps_abs": 1e-3}}``.
    variants : sequence of str, optional
        Only these variants (default: all).
    overrides : iterable of str
        ``FIELD=VALUE`` texts applied to the scenario.
    out : str or pathlib.Path, optional
        Write solvers.csv there.
    force : bool
        Write into an `out` folder that holds files already.
    progress : callable, optional
        Called with a line of text as each loop finishes.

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
    from mpc_depth.studies.compare import choose_reference, compare_variant, has_cones, is_electrical, is_known, summary_rows
    from mpc_depth.output.results import write_rows_csv
    from mpc_depth.control.solvers import is_installed

    for value, name in ((tol, "tol"), (conic_tol, "conic_tol")):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise ScenarioError(f"{name}: expected a finite number >= 0; found {value!r}")
    given = list(dict.fromkeys(solvers)) if solvers is not None else None
    from mpc_depth.control.solvers import REGISTRY

    for name in given or []:
        if not is_known(name):
            raise ScenarioError(f"unknown back-end {name!r}; known: {', '.join(REGISTRY)}, qpsolvers:NAME")
    sc = as_scenario(scenario, overrides)
    settings = dict(sc.variants())
    chosen = list(variants or settings)
    for v in chosen:
        if v not in settings:
            raise ScenarioError(f"no variant {v!r} in the scenario; variants: {', '.join(settings)}")
    plans, skipped = {}, {}
    for v in chosen:
        if is_electrical(settings[v]):
            names = given if given is not None else [n for n in DEFAULT_CONE_SOLVERS if is_installed(n)]
            skipped[v] = [n for n in names if not has_cones(n)]
            names = [n for n in names if has_cones(n)]
            if not names:
                raise ScenarioError(f"variant {v!r} has the electrical cost (a power-cone program); none of "
                                    f"{', '.join(given or [])} poses cones: compare clarabel or scs")
            ref = reference if reference is not None and has_cones(reference) else names[0]
            plans[v] = (names if ref in names else [ref, *names], ref, conic_tol)
        else:
            names = given if given is not None else list(DEFAULT_SOLVERS)
            ref = choose_reference(names, reference)
            plans[v] = (names if ref in names else [ref, *names], ref, tol)
    opts = {k: dict(v) for k, v in (options or {}).items()}
    compared = {n for names, _, _ in plans.values() for n in names}
    if sc.controller.solver_options and sc.controller.solver in compared:
        opts.setdefault(sc.controller.solver, {}).update(sc.controller.solver_options)
    folder = prepared_out(out, force, (SOLVERS_CSV,))
    rows = []
    for v in chosen:
        names, ref, v_tol = plans[v]
        rows += summary_rows(compare_variant(sc, v, settings[v], names, ref, opts, progress=progress), v_tol)
    if folder is not None:
        write_rows_csv(folder / SOLVERS_CSV, rows, timing=True)
    first = plans[chosen[0]][1] if chosen else (reference or "daqp")
    return SolverComparison(rows, first, float(tol), float(conic_tol), {v: n for v, n in skipped.items() if n})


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
    """

    alphas: Any
    betas: Any
    eq26_radius: Any
    full_loop_radius: Any
    rows: list[dict] = field(default_factory=list)

    @property
    def stable(self) -> bool:
        """True when every cell's full-loop radius is below 1."""
        return bool((self.full_loop_radius < 1.0).all())


def stability(scenario=None, *, alphas="0.01:0.5:50", betas="0,log:-5:-1.30103:38", overrides: Iterable[str] = (),
              out: PathLike | None = None, force: bool = False, plot: bool = False) -> StabilityMap:
    """Spectral radius of eq. 26 and of the full unconstrained loop over an α × β grid,
    as `mpc-depth stability` computes it.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario, optional
        Its design model, p and m are used (default: the paper's step).
    alphas, betas : str or sequence of float
        The grid: values, or text ``START:STOP:COUNT``, ``log:A:B:N`` or ``v1,v2,…``.
    overrides : iterable of str
        ``FIELD=VALUE`` texts applied to the scenario.
    out : str or pathlib.Path, optional
        Write stability.csv there (and stability.png with `plot`).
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
    import numpy as np

    from mpc_depth.output.results import write_rows_csv
    from mpc_depth.loop.simulate import design_from_scenario
    from mpc_depth.analysis.stability import parse_range, stability_grid, stability_rows

    def axis(values, name):
        try:
            arr = parse_range(values) if isinstance(values, str) else np.asarray(values, dtype=float)
        except ValueError as exc:
            raise ScenarioError(f"{name}: {exc}") from None
        return np.unique(arr)


    sc = as_scenario(paper_scenario("step") if scenario is None else scenario, overrides)
    a, b = axis(alphas, "alphas"), axis(betas, "betas")
    c = sc.controller
    try:
        grid = stability_grid(design_from_scenario(sc), c.prediction_horizon, c.control_horizon, a, b)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    result = StabilityMap(grid["alpha"], grid["beta"], grid["eq26_radius"], grid["full_loop_radius"],
                          stability_rows(grid))
    folder = prepared_out(out, force, (STABILITY_CSV, STABILITY_PNG))
    if folder is not None:
        write_rows_csv(folder / STABILITY_CSV, result.rows)
        if plot:
            from mpc_depth.plots.stability import plot_stability

            plot_stability(folder / STABILITY_PNG, grid, title=f"{sc.name}: spectral radius over α × β "
                           f"(p = {c.prediction_horizon}, m = {c.control_horizon})", own=(c.alpha, c.beta))
    return result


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
    """

    tables: list
    markdown: str

    @property
    def rows(self) -> list[dict]:
        """tables.csv: one dict per published value."""
        return [t.as_dict() for t in self.tables]

    @property
    def within(self) -> int:
        """How many published values lie within the reproduced mean ± 2 std."""
        return sum(t.within is True for t in self.tables)


def reproduce(seeds: int = 20, *, paper_dir: PathLike | None = None, workers: int = 1,
              out: PathLike | None = None, force: bool = False) -> Reproduction:
    """The paper's Tables 3-7 over many noise seeds, beside the published numbers, as
    `mpc-depth reproduce` runs them (without the figures).

    Parameters
    ----------
    seeds : int
        Noise seeds per table entry.
    paper_dir : str or pathlib.Path, optional
        A folder with step.yaml, sine.yaml and triangle.yaml (default: the shipped ones).
    workers : int
        Local worker processes.
    out : str or pathlib.Path, optional
        Write tables.md, tables.csv and each table's sweep rows there.
    force : bool
        Write into an `out` folder that holds files already.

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
    from mpc_depth.studies.reproduce import reproduce_tables, tables_markdown
    from mpc_depth.output.results import atomic_write_text, write_rows_csv
    from mpc_depth.output.shipped import paper_dir as shipped_paper_dir

    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ScenarioError(f"seeds: expected a whole number >= 1; found {seeds!r}")
    where = Path(paper_dir) if paper_dir is not None else shipped_paper_dir()
    with tempfile.TemporaryDirectory(prefix="mpc-depth-reproduce-") as tmp:
        folder = prepared_out(out, force, (TABLES_MD, TABLES_CSV)) if out is not None else Path(tmp)
        tables = reproduce_tables(where, seeds, folder, workers=workers)
        result = Reproduction(tables, tables_markdown(tables, seeds))
        if out is not None:
            write_rows_csv(folder / TABLES_CSV, result.rows)
            atomic_write_text(folder / TABLES_MD, result.markdown)
    return result
