"""Batch sweeps: a grid over scenario fields × noise seeds, run in parallel, resumable.

A sweep is a base scenario, a grid of dotted fields (each a list of values), and seeds. Every
(cell, seed) is one row: the swept variant's metrics, with the baseline variant's energy of the
same cell and seed for the reduction. Rows are appended to `sweep.csv` and flushed as they finish,
so an interrupted sweep leaves a valid file that `--resume` completes; at the end the file is
rewritten sorted by (cell, seed), so its content does not depend on the number of workers or the
order of completion.

Noise seeds come from numpy's SeedSequence(root_seed): with `noise_streams: common` (the default)
seed j is the same stream in every cell (common random numbers: cells differ only by their
settings); with `per_cell` each (cell, seed) gets its own stream, spawned from (cell, j).
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import MpcDepthError, ScenarioError
from .metrics import COLUMNS, EXTRA_COLUMNS

SWEEP_FIELDS = {"name", "description", "base", "set", "grid", "seeds", "root_seed", "variant", "noise_streams", "pareto"}
PARETO_FIELDS = {"x", "y"}
SUMMARY_METRICS = ["energy", "reduction_pct", "energy_j", "reduction_j_pct", "mean_power_w", "mean_abs_error",
                   "max_abs_error", "mean_abs_error_steady", "mean_abs_error_true", "max_abs_error_true",
                   "mean_abs_error_steady_true", "settling_time", "saturated_fraction", "solver_failures"]
MAX_ROWS = 5_000_000  # rows of one sweep (cells × seeds); each row is kept in memory at the end
BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


# ---------------------------------------------------------------------------------------------
# grid values


def parse_axis(spec: Any, where: str) -> list:
    """A grid axis: a list of values, {linspace: [a, b, n]}, {logspace: [a, b, n]} (10^a … 10^b),
    a list mixing values and such ranges (`[0, {logspace: [-5, -2, 19]}]`), or text `a:b:n`
    (linspace), `log:a:b:n` (logspace), `v1,v2,...`, or a single value."""
    if isinstance(spec, str):
        return _parse_axis_text(spec, where)
    if isinstance(spec, dict):
        if len(spec) != 1 or next(iter(spec)) not in ("linspace", "logspace"):
            raise ScenarioError(f"{where}: expected a list of values, {{linspace: [a, b, n]}} or {{logspace: [a, b, n]}}; found {spec!r}")
        kind, args = next(iter(spec.items()))
        if not (isinstance(args, list) and len(args) == 3):
            raise ScenarioError(f"{where}.{kind}: expected [start, stop, count]; found {args!r}")
        return _space(kind, *args, where=f"{where}.{kind}")
    if isinstance(spec, list):
        if not spec:
            raise ScenarioError(f"{where}: empty list of values; give at least one")
        values = []
        for i, item in enumerate(spec):
            values += parse_axis(item, f"{where}[{i}]") if isinstance(item, dict) else [item]
        return values
    return [spec]


def _space(kind: str, a, b, n, where: str) -> list[float]:
    for v, what in ((a, "start"), (b, "stop")):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ScenarioError(f"{where}: {what} must be a finite number; found {v!r}")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ScenarioError(f"{where}: count must be a whole number >= 1 (an empty range has no cells); found {n!r}")
    if n > MAX_ROWS:
        from .errors import ProblemTooLargeError

        raise ProblemTooLargeError(f"{where}: {n:,} values; a sweep holds at most {MAX_ROWS:,} rows")
    values = np.linspace(a, b, n) if kind == "linspace" else np.logspace(a, b, n)
    return [float(v) for v in values]


def _parse_axis_text(text: str, where: str) -> list:
    from .scenario import parse_value

    parts = text.split(":") if "," not in text else [text]  # a list may hold values with colons (qpsolvers:NAME)
    try:
        if len(parts) == 3:
            return _space("linspace", float(parts[0]), float(parts[1]), int(parts[2]), where)
        if len(parts) == 4 and parts[0] in ("log", "logspace"):
            return _space("logspace", float(parts[1]), float(parts[2]), int(parts[3]), where)
    except ValueError as exc:
        if isinstance(exc, MpcDepthError):
            raise
        raise ScenarioError(f"{where}: expected start:stop:count (e.g. 0:0.01:11) or log:a:b:n; found {text!r}") from None
    if ":" in text and "," not in text and not text.startswith("qpsolvers:"):
        raise ScenarioError(f"{where}: expected start:stop:count (e.g. 0:0.01:11) or log:a:b:n; found {text!r}")
    values = [parse_value(v.strip(), where) for v in text.split(",") if v.strip()]
    if not values:
        raise ScenarioError(f"{where}: no values in {text!r}")
    return values


# ---------------------------------------------------------------------------------------------
# the sweep definition


def noise_seed(root_seed: int, seed_index: int, cell: int | None = None) -> int:
    """Seed `seed_index` of the SeedSequence rooted at `root_seed` (and spawned from `cell` when
    given), as a 63-bit integer a scenario's `seed:` accepts."""
    key = (seed_index,) if cell is None else (cell, seed_index)
    return int(np.random.SeedSequence(root_seed, spawn_key=key).generate_state(1, np.uint64)[0] >> np.uint64(1))


def controller_cell(base, values: dict[str, Any], cache: dict):
    """The base scenario with controller fields set, validated as the whole scenario would be, or
    None when a value is refused (the caller then validates the whole scenario for its message).

    Only the controller and the variants merged into it depend on controller fields, so
    validating the new controller and each variant's merged settings is the scenario's whole
    check; this is what lets a sweep over controller fields skip re-reading the rest per cell."""
    from pydantic import ValidationError

    from .scenario import ControllerSettings

    # `cache` (one per base scenario) keeps its controller's dump and the variants cells share
    if "dump" not in cache:
        cache["dump"] = base.controller.model_dump()
    try:
        controller = ControllerSettings.model_validate({**cache["dump"], **values})
        variants = []
        for name, override in base.compare.items():
            if not override:  # the variant is the controller itself
                variants.append((name, base._resolved(controller)))
                continue
            free = tuple(sorted((k, repr(v)) for k, v in values.items() if k not in override))
            key = (name, free)
            if key not in cache:  # the same merged settings in every cell that differs only in `override`'s fields
                if len(cache) > 4096:
                    cache.clear()
                    cache["dump"] = base.controller.model_dump()
                cache[key] = base._resolved(ControllerSettings.model_validate(
                    {**cache["dump"], **values, **override}))
            variants.append((name, cache[key]))
    except ValidationError:
        return None
    scenario = base.model_copy(update={"controller": controller})
    scenario._variants = variants
    scenario._source, scenario._base_dir = base._source, base._base_dir
    return scenario


@dataclass(frozen=True)
class Sweep:
    name: str
    base_path: Path
    base: dict  # the base scenario as read (overrides in `set` applied), not yet validated
    axes: dict[str, list]  # dotted field -> values, in grid order
    seeds: list[int]  # seed indices
    root_seed: int
    variant: str
    baseline: str
    noise_streams: str
    pareto_x: str = "energy"
    pareto_y: str = "mean_abs_error"
    source: str = "<sweep>"
    description: str = ""
    fast: bool = True  # closed-form cells through the batch path (batch.py); results equal to 1e-9
    _cells: list = field(default_factory=list, compare=False, repr=False)
    _scenarios: dict = field(default_factory=dict, compare=False, repr=False)
    _base_scenario: Any = field(default=None, compare=False, repr=False)
    _cell_cache: dict = field(default_factory=dict, compare=False, repr=False)

    def __getstate__(self):  # ship the definition to workers, not the caches
        state = dict(self.__dict__)
        state["_scenarios"] = {}
        state["_base_scenario"] = None
        state["_cell_cache"] = {}
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)

    @property
    def cells(self) -> list[dict[str, Any]]:
        """Every grid cell as {field: value}, the first axis varying slowest."""
        if not self._cells:
            names = list(self.axes)
            self._cells.extend(dict(zip(names, combo)) for combo in itertools.product(*self.axes.values()))
        return self._cells

    def seed_for(self, cell: int, seed_index: int) -> int:
        """The noise seed of (cell, seed): a 63-bit integer from SeedSequence, usable as `seed:`."""
        return noise_seed(self.root_seed, seed_index, cell if self.noise_streams == "per_cell" else None)

    def cell_scenario(self, cell: int):
        """The validated scenario of one cell: the base with the cell's grid values set (kept for
        the other seeds of the cell; a frozen Scenario is safe to share)."""
        cache = self._scenarios
        if cell not in cache:
            if len(cache) > 4096:
                cache.clear()
            cache[cell] = self._resolve(cell)
        return cache[cell]

    def _resolve(self, cell: int):
        from .scenario import scenario_from_dict

        values = self.cells[cell]
        if self._base_scenario is None:
            base = scenario_from_dict(self.base, str(self.base_path))
            object.__setattr__(self, "_base_scenario", base)
        fields = [f.split(".", 1)[1] for f in values if f.startswith("controller.") and f.count(".") == 1]
        if len(fields) == len(values):
            quick = controller_cell(self._base_scenario, dict(zip(fields, values.values())), self._cell_cache)
            if quick is not None:
                return quick
        # any other field, or a value the quick check refuses: the whole scenario validated, whose
        # error names the file and the field
        return scenario_from_dict(self.base, str(self.base_path), list(values.items()))

    def fingerprint(self) -> str:
        """A hash of everything that determines the rows (each row carries it as `sweep_id`): a
        resumed sweep must match it."""
        cached = self.__dict__.get("_fingerprint")
        if cached is not None:
            return cached
        blob = json.dumps({"base": self.base, "axes": self.axes, "seeds": self.seeds, "root": self.root_seed,
                           "variant": self.variant, "baseline": self.baseline, "noise": self.noise_streams},
                          sort_keys=True, default=str)
        value = hashlib.sha256(blob.encode()).hexdigest()[:16]
        object.__setattr__(self, "_fingerprint", value)
        return value

    @property
    def run_names(self) -> list[str]:
        """The variants each (cell, seed) runs: the baseline and the swept variant."""
        return [self.baseline] if self.baseline == self.variant else [self.baseline, self.variant]

    @property
    def n_runs(self) -> int:
        return len(self.cells) * len(self.seeds)


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; every cell's scenario is validated before anything runs."""
    from .scenario import load_scenario_dict

    path = Path(path)
    data = load_scenario_dict(path)  # the same safe YAML reading as a scenario
    label = str(path)
    unknown = sorted(set(data) - SWEEP_FIELDS)
    if unknown:
        raise ScenarioError(f"{label}: unknown field(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(sorted(SWEEP_FIELDS))}")
    for required in ("base", "grid"):
        if required not in data:
            raise ScenarioError(f"{label}: {required}: missing; a sweep needs a base scenario and a grid")
    if not isinstance(data["base"], str):
        raise ScenarioError(f"{label}: base: expected the path of a scenario file; found {data['base']!r}")
    base_path = (path.parent / data["base"]).resolve()
    if not base_path.is_file():
        raise ScenarioError(f"{label}: base: no scenario file {data['base']!r} (looked for {base_path})")
    grid = data["grid"]
    if not isinstance(grid, dict) or not grid:
        raise ScenarioError(f"{label}: grid: expected a mapping of dotted fields to values, e.g. controller.beta: [0, 1.0e-4]")
    axes = {str(k): parse_axis(v, f"{label}: grid.{k}") for k, v in grid.items()}
    pareto = data.get("pareto") or {}
    if not isinstance(pareto, dict) or set(pareto) - PARETO_FIELDS:
        raise ScenarioError(f"{label}: pareto: allowed fields: x, y (metric columns); found {pareto!r}")
    return make_sweep(base_path, axes, seeds=data.get("seeds", 1), root_seed=data.get("root_seed", 0),
                      overrides=data.get("set") or [], variant=data.get("variant"),
                      noise_streams=data.get("noise_streams", "common"), name=data.get("name"),
                      pareto_x=pareto.get("x", "energy"), pareto_y=pareto.get("y", "mean_abs_error"),
                      label=label, description=str(data.get("description", "")))


def make_sweep(base_path: str | Path, axes: dict[str, list], *, seeds: int | list[int] = 1, root_seed: int = 0,
               overrides: Iterable[str] = (), variant: str | None = None, noise_streams: str = "common",
               name: str | None = None, pareto_x: str = "energy", pareto_y: str = "mean_abs_error",
               label: str = "<command line>", description: str = "") -> Sweep:
    """A checked Sweep from its parts (the sweep file's fields, or the command line's)."""
    from .scenario import apply_overrides, load_scenario_dict, scenario_from_dict

    base_path = Path(base_path)
    base = apply_overrides(load_scenario_dict(base_path), list(overrides))
    scenario = scenario_from_dict(base, str(base_path))  # the base itself must be valid
    if isinstance(seeds, bool) or not (isinstance(seeds, int) or (isinstance(seeds, list) and seeds)):
        raise ScenarioError(f"{label}: seeds: expected a number of seeds >= 1 or a non-empty list of seed indices; found {seeds!r}")
    if isinstance(seeds, int):
        if seeds < 1:
            raise ScenarioError(f"{label}: seeds: must be >= 1 (zero seeds runs nothing); found {seeds}")
        if seeds > MAX_ROWS:
            from .errors import ProblemTooLargeError

            raise ProblemTooLargeError(f"{label}: seeds: {seeds:,}; a sweep holds at most {MAX_ROWS:,} rows")
        seeds = list(range(seeds))
    if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ScenarioError(f"{label}: seeds: seed indices must be distinct whole numbers >= 0; found {seeds!r}")
    if isinstance(root_seed, bool) or not isinstance(root_seed, int) or root_seed < 0:
        raise ScenarioError(f"{label}: root_seed: expected a whole number >= 0; found {root_seed!r}")
    if noise_streams not in ("common", "per_cell"):
        raise ScenarioError(f"{label}: noise_streams: allowed: common, per_cell; found {noise_streams!r}")
    names = [n for n, _ in scenario.variants()]
    baseline = scenario.baseline_name
    if variant is None:
        others = [n for n in names if n != baseline]
        variant = others[-1] if others else baseline
    if variant not in names:
        raise ScenarioError(f"{label}: variant: {variant!r} is not a variant of {base_path.name}; allowed: {', '.join(names)}")
    for metric in (pareto_x, pareto_y):
        if metric not in SUMMARY_METRICS:
            raise ScenarioError(f"{label}: pareto: {metric!r} is not a metric column; allowed: {', '.join(SUMMARY_METRICS)}")
    if not axes:
        raise ScenarioError(f"{label}: grid: give at least one field to sweep")
    n_rows = math.prod(len(v) for v in axes.values()) * len(seeds)
    if n_rows > MAX_ROWS:
        from .errors import ProblemTooLargeError

        raise ProblemTooLargeError(f"{label}: {' × '.join(f'{len(v):,}' for v in axes.values())} cells × {len(seeds):,} "
                                   f"seeds = {n_rows:,} rows; a sweep holds at most {MAX_ROWS:,} (its rows and "
                                   "summaries are kept in memory): split it, or use fewer values")
    if "seed" in axes:
        raise ScenarioError(f"{label}: grid: seed cannot be a grid field: a sweep's noise seeds come from its seeds "
                            "and root_seed (every row's seed column holds the one it ran); sweep seeds with "
                            "seeds: N (--seeds N) or seeds: [indices]")
    sweep = Sweep(name=name or f"{scenario.name}-sweep", base_path=base_path, base=base, axes=axes, seeds=list(seeds),
                  root_seed=root_seed, variant=variant, baseline=baseline, noise_streams=noise_streams,
                  pareto_x=pareto_x, pareto_y=pareto_y, source=label, description=description)
    _check_cells(sweep, label)
    return sweep


def _check_cells(sweep: Sweep, label: str) -> None:
    """Validate every cell; report the first few bad ones with the grid values that made them."""
    problems = []
    for i, cell in enumerate(sweep.cells):
        try:
            sweep.cell_scenario(i)
        except ScenarioError as exc:
            values = ", ".join(f"{k}={v!r}" for k, v in cell.items())
            problems.append(f"{label}: grid cell {i} ({values}):\n  " + str(exc).replace("\n", "\n  "))
            if len(problems) >= 3:
                problems.append(f"{label}: (stopped after 3 bad cells of {len(sweep.cells)})")
                break
    if problems:
        raise ScenarioError("\n".join(problems))


# ---------------------------------------------------------------------------------------------
# one (cell, seed): the task a worker runs


def row_columns(sweep: Sweep) -> list[str]:
    return (["cell", "seed_index"] + list(sweep.axes) + ["status", "error", "variant", "path", "sweep_id"]
            + [c for c in COLUMNS + EXTRA_COLUMNS if c != "controller"])


PATHS = ("batch", "single")  # the `path` column: which closed loop ran the row


def _simulate_each(scenario, names, settings, seed):
    from .simulate import simulate_variant

    return {n: simulate_variant(scenario, n, settings[n], seed) for n in names}


def _row_status(traj, metrics) -> str:
    if traj.diverged_at is not None:
        return "diverged"
    return "solver_failures" if metrics["solver_failures"] else "ok"


def _row(sweep: Sweep, cell: int, seed_index: int, path: str) -> dict[str, Any]:
    return {"cell": cell, "seed_index": seed_index, **sweep.cells[cell], "status": "ok", "error": "",
            "variant": sweep.variant, "path": path, "sweep_id": sweep.fingerprint()}


def _fill_row(row: dict, sweep: Sweep, scenario, trajectories, seed, computed=None) -> dict:
    from .experiment import metric_rows

    metrics = {r["controller"]: r for r in metric_rows(scenario, trajectories, seed, computed)}[sweep.variant]
    row["status"] = _row_status(trajectories[sweep.variant], metrics)
    metrics.pop("controller")
    row.update(metrics)
    return row


def run_task(sweep: Sweep, cell: int, seed_index: int) -> dict:
    """The row of one (cell, seed) on the one-run path. Never raises for a bad run: the row says
    what happened (its status and error)."""
    seed = sweep.seed_for(cell, seed_index)
    row = _row(sweep, cell, seed_index, "single")
    try:
        scenario = sweep.cell_scenario(cell)
        settings = dict(scenario.variants())
        _fill_row(row, sweep, scenario, _simulate_each(scenario, sweep.run_names, settings, seed), seed)
    except Exception as exc:  # a failed run is a row with its reason, not a crashed sweep
        row["status"] = "error"
        row["error"] = f"{type(exc).__name__}: {exc}".replace("\n", " ")[:500]
        row["seed"] = seed
    return row


def batch_reason(sweep: Sweep, cell: int) -> str | None:
    """Why a cell's runs cannot take the batch path (batch.unsupported_reason of its variants),
    or None when they can."""
    from .batch import unsupported_reason

    if not sweep.fast:
        return "--no-fast"
    scenario = sweep.cell_scenario(cell)
    settings = dict(scenario.variants())
    for name in sweep.run_names:
        reason = unsupported_reason(scenario, settings[name])
        if reason:
            return f"{name}: {reason}"
    return None


def _batch_rows(sweep: Sweep, tasks: list[tuple[int, int]]) -> list[dict]:
    """Rows of tasks the batch path runs, all in one batch. Identical runs (a baseline shared by
    cells that differ only in the swept variant's settings, on common noise) run once, and the
    metrics of runs with the same metric settings are computed on them stacked."""
    from .batch import failure_message, make_case, run_cases
    from .experiment import metrics_key, run_metrics
    from .simulate import reference_text

    unique: dict[tuple, int] = {}
    cases, owners, plans = [], [], []
    for cell, seed_index in tasks:
        scenario = sweep.cell_scenario(cell)
        settings = dict(scenario.variants())
        seed = sweep.seed_for(cell, seed_index)
        plan = {}
        for name in sweep.run_names:
            case = make_case(scenario, settings[name], seed)
            key = case.key(reference_text(scenario.reference), scenario.noise.sigma, seed)
            if key not in unique:
                unique[key] = len(cases)
                cases.append(case)
                owners.append((scenario, settings[name].u_max))
            plan[name] = unique[key]
        plans.append((cell, seed_index, scenario, seed, plan))
    trajectories = run_cases(cases, raise_failures=False)
    groups: dict[tuple, list[int]] = {}
    for i, (scenario, _) in enumerate(owners):
        groups.setdefault(metrics_key(scenario), []).append(i)
    computed: list[dict | None] = [None] * len(cases)
    for idx in groups.values():
        for i, m in zip(idx, run_metrics(owners[idx[0]][0], [trajectories[i] for i in idx], [owners[i][1] for i in idx])):
            computed[i] = m
    rows = []
    for cell, seed_index, scenario, seed, plan in plans:
        row = _row(sweep, cell, seed_index, "batch")
        runs = {name: replace(trajectories[i], name=name) for name, i in plan.items()}
        _fill_row(row, sweep, scenario, runs, seed, {name: computed[i] for name, i in plan.items()})
        failed = [failure_message(cases[i], trajectories[i]) for i in plan.values()]
        failed = [f for f in failed if f]
        if failed:
            row["status"] = "error"
            row["error"] = "SolverFailedError: " + failed[0]
        rows.append(row)
    return rows


def run_chunk(sweep: Sweep, tasks: list[tuple[int, int]]) -> tuple[list[dict], dict[str, int]]:
    """Rows of several tasks, and why tasks took the one-run path ({reason: count}): the tasks the
    batch path implements run there together (unless `sweep.fast` is off), the rest one at a time."""
    batch, single, reasons = [], [], {}
    for task in tasks:
        reason = batch_reason(sweep, task[0])
        if reason is None:
            batch.append(task)
        else:
            single.append(task)
            reasons[reason] = reasons.get(reason, 0) + 1
    rows = _batch_rows(sweep, batch) if batch else []
    rows += [run_task(sweep, cell, seed_index) for cell, seed_index in single]
    return rows, reasons


def format_rows(columns: list[str], rows: list[dict], timing: bool) -> str:
    """Rows as sweep.csv lines (timing columns blank unless `timing`)."""
    import io

    from .results import TIMING_COLUMNS, cell

    blank = () if timing else TIMING_COLUMNS
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(
        ["" if k in blank else cell(row.get(k, math.nan)) for k in columns] for row in rows)
    return buf.getvalue()


def chunk_output(sweep: Sweep, tasks: list[tuple[int, int]], timing: bool) -> tuple[str, int, dict[str, int]]:
    """What a worker sends back for a chunk: its rows as CSV lines, their count, and the one-run
    reasons (formatting in the worker keeps the main process's share of the work small)."""
    rows, reasons = run_chunk(sweep, tasks)
    return format_rows(row_columns(sweep), rows, timing), len(rows), reasons


def _pin_blas_threads() -> None:
    for var in BLAS_THREAD_VARS:
        os.environ[var] = "1"


def _worker_init(parent: int) -> None:
    """A sweep worker: one BLAS thread, and it ends itself when the main process is gone (killed
    with SIGKILL, say), so that no orphan keeps computing."""
    import threading
    import time

    _pin_blas_threads()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="mpc-depth-parent-watch").start()


# ---------------------------------------------------------------------------------------------
# the CSV: append as rows finish, resume from what is there


def _row_lines(path: Path, columns: list[str]) -> list[str]:
    """The whole row lines of a sweep.csv, header checked (a last line cut short by a kill is dropped)."""
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as fh:
        text = fh.read()
    if not text:
        return []
    if not text.endswith("\n"):  # a row cut short
        text = text[: text.rfind("\n") + 1]
    lines = text.splitlines(keepends=True)
    header = next(csv.reader(lines[:1]), None)
    if header != columns:
        raise ScenarioError(f"{path}: its columns do not match this sweep's; use another --out, or --force to start again")
    return lines[1:]


def read_rows(path: Path, columns: list[str]) -> list[dict]:
    """Rows already in a sweep.csv (a last line cut short by a kill is dropped)."""
    return [dict(zip(columns, r)) for r in csv.reader(_row_lines(path, columns)) if len(r) == len(columns)]


class RowWriter:
    """Appends rows to a CSV and flushes after each write, so a kill loses at most the rows being written."""

    def __init__(self, path: Path, columns: list[str], timing: bool) -> None:
        new = not path.exists() or path.stat().st_size == 0
        self._fh = open(path, "a", newline="", encoding="utf-8")
        self._columns = columns
        self._timing = timing
        if new:
            from .results import csv_text

            self.write_text(csv_text(columns, []))

    def write(self, row: dict) -> None:
        self.write_text(format_rows(self._columns, [row], self._timing))

    def write_text(self, text: str) -> None:
        """Whole CSV lines (format_rows'), in one write and one flush."""
        self._fh.write(text)
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


# ---------------------------------------------------------------------------------------------
# executors


def _chunks(tasks: list[tuple[int, int]], size: int) -> list[list[tuple[int, int]]]:
    return [tasks[i:i + size] for i in range(0, len(tasks), size)]


def execute(sweep: Sweep, tasks: list[tuple[int, int]], on_chunk: Callable[[str, int, dict[str, int]], None], *,
            workers: int = 1, scheduler: str | None = None, chunk_size: int | None = None, timing: bool = False) -> None:
    """Run `tasks` and hand each finished chunk (chunk_output: CSV text, row count, one-run
    reasons) to `on_chunk`, in completion order."""
    if not tasks:
        return
    workers = useful_workers(sweep, len(tasks), workers)
    if chunk_size is None:  # a few chunks per worker; the batch path wants them large
        cap = 256 if sweep.fast else 16
        chunk_size = max(1, min(cap, len(tasks) // (4 * max(1, workers)) or 1))
    if scheduler is not None:
        _execute_dask(sweep, tasks, on_chunk, scheduler, chunk_size, timing)
    elif workers <= 1:
        for chunk in _chunks(tasks, chunk_size):
            on_chunk(*chunk_output(sweep, chunk, timing))
    else:
        _execute_processes(sweep, tasks, on_chunk, workers, chunk_size, timing)


FAST_ROWS_PER_WORKER = 2000  # a spawned worker costs ~1 s to start; the batch path runs thousands of rows/s


def useful_workers(sweep: Sweep, n_tasks: int, workers: int) -> int:
    """Local workers worth starting: all of them, except for a sweep the batch path can run whole,
    where a worker only pays for its start-up past about FAST_ROWS_PER_WORKER rows."""
    if workers <= 1 or not sweep.fast:
        return workers
    if any(batch_reason(sweep, cell) for cell in {0, len(sweep.cells) - 1}):
        return workers
    return max(1, min(workers, n_tasks // FAST_ROWS_PER_WORKER))


def _execute_processes(sweep, tasks, on_chunk, workers, chunk_size, timing) -> None:
    import concurrent.futures as cf
    import multiprocessing as mp

    saved = {v: os.environ.get(v) for v in BLAS_THREAD_VARS}
    _pin_blas_threads()  # inherited by the spawned workers: one BLAS thread each
    try:
        ctx = mp.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                                    initargs=(os.getpid(),)) as pool:
            futures = [pool.submit(chunk_output, sweep, chunk, timing) for chunk in _chunks(tasks, chunk_size)]
            try:
                for fut in cf.as_completed(futures):
                    on_chunk(*fut.result())
            except cf.process.BrokenProcessPool:
                from .errors import WorkerLostError

                raise WorkerLostError("a sweep worker process died (killed, or out of memory); the rows it had "
                                      "finished are in sweep.csv") from None
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


SCHEDULER_TIMEOUT = 15.0  # s for a Dask scheduler to answer, handshake included


def _connect(Client, address: str):
    """A Dask client of the scheduler at `address`, or ScenarioError within SCHEDULER_TIMEOUT: a
    listener that is not Dask (which never completes the handshake) must not hang the sweep."""
    import threading

    box: dict = {}

    def connect() -> None:
        try:
            box["client"] = Client(address, timeout=SCHEDULER_TIMEOUT)
        except BaseException as exc:  # handed to the caller below, which reports it
            box["error"] = exc

    thread = threading.Thread(target=connect, daemon=True, name="mpc-depth-dask-connect")
    thread.start()
    thread.join(SCHEDULER_TIMEOUT + 2.0)
    if "client" in box:
        return box["client"]
    why = f"{type(box['error']).__name__}: {box['error']}" if "error" in box else f"no answer within {SCHEDULER_TIMEOUT:g} s"
    raise ScenarioError(f"--scheduler {address}: cannot reach a Dask scheduler there ({' '.join(why.split())}); "
                        "give the address of a running dask scheduler as tcp://HOST:PORT")


def _execute_dask(sweep, tasks, on_chunk, scheduler, chunk_size, timing) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        from .errors import SolverNotInstalledError

        raise SolverNotInstalledError("--scheduler needs dask.distributed: pip install 'mpc-depth[dask]'") from None
    if isinstance(scheduler, str):
        client = _connect(Client, scheduler)
    else:
        client = scheduler
    try:
        [remote_sweep] = client.scatter([sweep], broadcast=True)
        futures = [client.submit(chunk_output, remote_sweep, chunk, timing, pure=False)
                   for chunk in _chunks(tasks, chunk_size)]
        try:
            for fut in as_completed(futures):
                on_chunk(*fut.result())
        except BaseException:
            client.cancel(futures)
            raise
    finally:
        if isinstance(scheduler, str):
            client.close()


def pending_tasks(sweep: Sweep, done: Iterable[dict]) -> list[tuple[int, int]]:
    finished = {(int(r["cell"]), int(r["seed_index"])) for r in done}
    return [(c, s) for c in range(len(sweep.cells)) for s in sweep.seeds if (c, s) not in finished]


# ---------------------------------------------------------------------------------------------
# the whole sweep


@dataclass
class SweepResult:
    rows: list[dict]  # as read back from sweep.csv, sorted by (cell, seed_index)
    summary: list[dict]
    front: list[dict]
    knee: dict | None
    ran: int  # runs done by this call (the rest were resumed)
    statuses: dict[str, int]
    paths: dict[str, int] = field(default_factory=dict)  # rows by the closed loop that ran them (`path`)
    single_reasons: dict[str, int] = field(default_factory=dict)  # why this call's one-run rows took that path


def run_sweep(sweep: Sweep, out_dir: Path, *, workers: int = 1, scheduler=None, resume: bool = False,
              timing: bool = False, on_start: Callable[[int, int], None] | None = None,
              on_progress: Callable[[int], None] | None = None) -> SweepResult:
    """Run every (cell, seed) not yet in `out_dir/sweep.csv`, then write the summaries.

    `out_dir` must exist. Without `resume`, sweep.csv must not exist yet. `on_start(todo, done)`
    is called once the pending work is known, `on_progress(n)` after each n new rows are written.
    """
    from .results import atomic_write_text, csv_text, lock_output_dir, provenance, write_json

    out_dir = Path(out_dir)
    csv_path = out_dir / "sweep.csv"
    meta_path = out_dir / "sweep.json"
    columns = row_columns(sweep)
    lock_output_dir(out_dir)  # one command at a time in a sweep folder (a second --resume is refused)
    if not resume and csv_path.exists():
        raise ScenarioError(f"{csv_path} exists; pass --resume to complete it, or --force to start again")
    done = []
    if resume:
        if meta_path.exists():
            try:
                previous = json.loads(meta_path.read_text(encoding="utf-8"))
            except (ValueError, UnicodeDecodeError) as exc:
                raise ScenarioError(f"{meta_path}: not a sweep.json this tool wrote ({exc}); the rows of sweep.csv "
                                    "carry the sweep's fingerprint, so delete sweep.json to resume from them") from None
            if not isinstance(previous, dict) or previous.get("fingerprint") != sweep.fingerprint():
                raise ScenarioError(f"{meta_path}: this folder holds a different sweep (the base, grid or seeds "
                                    "changed); resume it with the same sweep, or use another --out")
        done = read_rows(csv_path, columns)
        other = {r["sweep_id"] for r in done} - {sweep.fingerprint()}
        if other:
            raise ScenarioError(f"{csv_path}: its rows belong to a different sweep (sweep_id {', '.join(sorted(other))}, "
                                f"this one is {sweep.fingerprint()}); resume it with the same sweep, or use another --out")
        for r in done:
            try:
                cell, seed_index = int(r["cell"]), int(r["seed_index"])
            except ValueError:
                raise ScenarioError(f"{csv_path}: a row's cell or seed_index is not a number "
                                    f"({r['cell']!r}, {r['seed_index']!r}); the file is damaged") from None
            if not (0 <= cell < len(sweep.cells) and seed_index in sweep.seeds):
                raise ScenarioError(f"{csv_path}: a row names cell {cell}, seed {seed_index}, which this sweep does "
                                    "not have; the file is damaged or from another sweep")
    write_json(meta_path, {"name": sweep.name, "source": sweep.source, "base": str(sweep.base_path),
                           "axes": sweep.axes, "seeds": sweep.seeds, "root_seed": sweep.root_seed,
                           "noise_streams": sweep.noise_streams, "variant": sweep.variant, "baseline": sweep.baseline,
                           "fingerprint": sweep.fingerprint(), **provenance()})
    if resume and csv_path.exists():
        # drop a torn last line (and any duplicate) for good before appending after it
        unique = {(r["cell"], r["seed_index"]): r for r in done}
        done = list(unique.values())
        atomic_write_text(csv_path, csv_text(columns, ([r[c] for c in columns] for r in done)))
    todo = pending_tasks(sweep, done)
    if on_start is not None:
        on_start(len(todo), len(done))
    writer = RowWriter(csv_path, columns, timing)
    reasons: dict[str, int] = {}
    try:
        def record(text: str, n: int, single: dict[str, int]) -> None:
            writer.write_text(text)
            for reason, count in single.items():
                reasons[reason] = reasons.get(reason, 0) + count
            if on_progress is not None:
                on_progress(n)

        execute(sweep, todo, record, workers=workers, scheduler=scheduler, timing=timing)
    finally:
        writer.close()
    result = finish_sweep(sweep, out_dir, ran=len(todo))
    result.single_reasons = reasons
    keys = {(int(r["cell"]), int(r["seed_index"])) for r in result.rows}
    if len(result.rows) != sweep.n_runs or len(keys) != sweep.n_runs:
        from .errors import IncompleteResultError

        raise IncompleteResultError(f"{csv_path} holds {len(result.rows)} rows ({len(keys)} distinct) where the sweep has "
                                    f"{sweep.n_runs} (cells × seeds); the summaries are of what is there. Complete it "
                                    "with --resume")
    return result


def finish_sweep(sweep: Sweep, out_dir: Path, ran: int = 0) -> SweepResult:
    """Sort sweep.csv by (cell, seed) and write sweep_summary.csv, pareto.csv (and pareto.png)."""
    from .pareto import pareto_rows, summarize
    from .results import atomic_write_text, csv_text, write_rows_csv

    columns = row_columns(sweep)
    csv_path = Path(out_dir) / "sweep.csv"
    lines = _row_lines(csv_path, columns)
    parsed = [(r, line) for r, line in zip(csv.reader(lines), lines) if len(r) == len(columns)]
    order = sorted(range(len(parsed)), key=lambda i: (int(parsed[i][0][0]), int(parsed[i][0][1])))
    if order != list(range(len(parsed))) or len(parsed) != len(lines):  # rewritten only when needed
        parsed = [parsed[i] for i in order]
        atomic_write_text(csv_path, csv_text(columns, []) + "".join(line for _, line in parsed))
    rows = [dict(zip(columns, r)) for r, _ in parsed]
    summary = summarize(rows, sweep.cells, SUMMARY_METRICS)
    front, knee = pareto_rows(summary, sweep.pareto_x, sweep.pareto_y)
    write_rows_csv(Path(out_dir) / "sweep_summary.csv", summary)
    write_rows_csv(Path(out_dir) / "pareto.csv", front)
    statuses: dict[str, int] = {}
    paths: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        paths[r["path"]] = paths.get(r["path"], 0) + 1
    return SweepResult(rows, summary, front, knee, ran, statuses, paths)
