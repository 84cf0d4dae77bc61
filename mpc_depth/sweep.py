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

from .errors import ScenarioError
from .metrics import COLUMNS, EXTRA_COLUMNS

SWEEP_FIELDS = {"name", "description", "base", "set", "grid", "seeds", "root_seed", "variant", "noise_streams", "pareto"}
PARETO_FIELDS = {"x", "y"}
SUMMARY_METRICS = ["energy", "reduction_pct", "energy_j", "reduction_j_pct", "mean_power_w", "mean_abs_error",
                   "max_abs_error", "mean_abs_error_steady", "mean_abs_error_true", "max_abs_error_true",
                   "mean_abs_error_steady_true", "settling_time", "saturated_fraction", "solver_failures"]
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
    values = np.linspace(a, b, n) if kind == "linspace" else np.logspace(a, b, n)
    return [float(v) for v in values]


def _parse_axis_text(text: str, where: str) -> list:
    from .scenario import parse_value

    if "," in text and ":" in text:  # a list mixing values and ranges: 0,log:-5:-2:4
        values = []
        for item in text.split(","):
            if not item.strip():
                raise ScenarioError(f"{where}: an empty item in {text!r}")
            values += _parse_axis_text(item.strip(), where)
        return values
    parts = text.split(":")
    try:
        if len(parts) == 3:
            return _space("linspace", float(parts[0]), float(parts[1]), int(parts[2]), where)
        if len(parts) == 4 and parts[0] in ("log", "logspace"):
            return _space("logspace", float(parts[1]), float(parts[2]), int(parts[3]), where)
    except ValueError:
        raise ScenarioError(f"{where}: expected start:stop:count (e.g. 0:0.01:11) or log:a:b:n; found {text!r}") from None
    if ":" in text:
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
    fast: bool = True  # closed-form cells through the batch path (fastloop); results equal to 1e-9
    overrides: tuple[str, ...] = ()  # the sweep's own `set` (FIELD=VALUE texts), applied to `base` already
    _cells: list = field(default_factory=list, compare=False, repr=False)
    _scenarios: dict = field(default_factory=dict, compare=False, repr=False)

    def __getstate__(self):  # ship the definition to workers, not the caches
        state = dict(self.__dict__)
        state["_scenarios"] = {}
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
        from .scenario import scenario_from_dict

        cache = self._scenarios
        if cell not in cache:
            if len(cache) > 4096:
                cache.clear()
            cache[cell] = scenario_from_dict(self.base, str(self.base_path), list(self.cells[cell].items()))
        return cache[cell]

    def set_options(self, cell: int) -> str:
        """The `--set` options that make `cell` from the base scenario file, shell-quoted:
        `mpc-depth run BASE <these> --seed SEED` repeats a row of the cell."""
        import shlex

        texts = list(self.overrides) + [override_text(k, v) for k, v in self.cells[cell].items()]
        return " ".join(f"--set {shlex.quote(t)}" for t in texts)

    def fingerprint(self) -> str:
        """A hash of everything that determines the rows: a resumed sweep must match it."""
        blob = json.dumps({"base": self.base, "axes": self.axes, "seeds": self.seeds, "root": self.root_seed,
                           "variant": self.variant, "baseline": self.baseline, "noise": self.noise_streams},
                          sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    @property
    def run_names(self) -> list[str]:
        """The variants each (cell, seed) runs: the baseline and the swept variant."""
        return [self.baseline] if self.baseline == self.variant else [self.baseline, self.variant]

    @property
    def n_runs(self) -> int:
        return len(self.cells) * len(self.seeds)


def override_text(fieldname: str, value: Any) -> str:
    """`FIELD=VALUE` whose VALUE reads back (as YAML) to `value`: floats at full precision."""
    from .scenario import parse_value

    if isinstance(value, str):
        try:
            plain = parse_value(value) == value
        except ScenarioError:
            plain = False
        return f"{fieldname}={value if plain else json.dumps(value)}"
    if isinstance(value, float):
        return f"{fieldname}={value!r}"
    return f"{fieldname}={json.dumps(value, default=str)}"


def _override_texts(overrides: Iterable[Any]) -> tuple[str, ...]:
    from .scenario import _as_list

    out = []
    for o in _as_list(overrides):
        out.append(o if isinstance(o, str) else override_text(str(o[0]), o[1]))
    return tuple(out)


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
    sweep = Sweep(name=name or f"{scenario.name}-sweep", base_path=base_path, base=base, axes=axes, seeds=list(seeds),
                  root_seed=root_seed, variant=variant, baseline=baseline, noise_streams=noise_streams,
                  pareto_x=pareto_x, pareto_y=pareto_y, source=label, description=description,
                  overrides=_override_texts(overrides))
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
    return (["cell", "seed_index"] + list(sweep.axes) + ["status", "error", "variant", "set"]
            + [c for c in COLUMNS + EXTRA_COLUMNS if c != "controller"])


def _simulate_each(scenario, names, settings, seed):
    from .simulate import simulate_variant

    return {n: simulate_variant(scenario, n, settings[n], seed) for n in names}


def run_task(sweep: Sweep, cell: int, seed_index: int, simulate=_simulate_each) -> dict:
    """The row of one (cell, seed). Never raises for a bad run: the row says what happened.

    `simulate(scenario, names, settings, seed) -> {name: Trajectory}` runs the closed loops
    (the one-run path by default; run_chunk hands in trajectories of the fast batch path)."""
    from .experiment import metric_rows

    seed = sweep.seed_for(cell, seed_index)
    row: dict[str, Any] = {"cell": cell, "seed_index": seed_index, **sweep.cells[cell], "status": "ok", "error": "",
                           "variant": sweep.variant, "set": sweep.set_options(cell)}
    try:
        scenario = sweep.cell_scenario(cell)
        settings = dict(scenario.variants())
        trajectories = simulate(scenario, sweep.run_names, settings, seed)
        metrics = {r["controller"]: r for r in metric_rows(scenario, trajectories, seed)}[sweep.variant]
        traj = trajectories[sweep.variant]
        if not (np.all(np.isfinite(traj.z)) and np.all(np.isfinite(traj.u))) or np.max(np.abs(traj.z - traj.r)) > 1e3:
            row["status"] = "unstable"
        elif metrics["solver_failures"]:
            row["status"] = "solver_failures"
        metrics.pop("controller")
        row.update(metrics)
    except Exception as exc:  # a row with the reason, not a crashed sweep
        row["status"] = "error"
        row["error"] = f"{type(exc).__name__}: {exc}".replace("\n", " ")[:500]
        row["seed"] = seed
    return row


def _fast_trajectories(sweep: Sweep, tasks: list[tuple[int, int]]) -> dict[tuple[int, int], dict]:
    """Trajectories of the tasks the closed-form batch path can run, all in one batch; identical
    runs (a baseline shared by cells that differ only in the swept variant's β) are run once."""
    from .fastloop import make_case, run_cases, unsupported_reason

    plans: dict[tuple[int, int], dict[str, object]] = {}
    unique: dict[tuple, int] = {}
    cases = []
    for cell, seed_index in tasks:
        try:
            scenario = sweep.cell_scenario(cell)
            settings = dict(scenario.variants())
            if any(unsupported_reason(scenario, settings[n]) for n in sweep.run_names):
                continue
            seed = sweep.seed_for(cell, seed_index)
            plan = {}
            for name in sweep.run_names:
                case = make_case(scenario, settings[name], seed)
                key = case.key(repr(scenario.reference), scenario.noise.sigma, seed)
                if key not in unique:
                    unique[key] = len(cases)
                    cases.append(case)
                plan[name] = unique[key]
            plans[(cell, seed_index)] = plan
        except Exception:  # the one-run path reports it in the row
            continue
    trajectories = run_cases(cases)
    return {task: {name: replace(trajectories[i], name=name) for name, i in plan.items()} for task, plan in plans.items()}


def run_chunk(sweep: Sweep, tasks: list[tuple[int, int]]) -> list[dict]:
    """Rows of several tasks: the closed-form ones through the fast batch path (unless
    `sweep.fast` is off), the rest one run at a time."""
    fast = _fast_trajectories(sweep, tasks) if sweep.fast else {}
    rows = []
    for cell, seed_index in tasks:
        done = fast.get((cell, seed_index))
        rows.append(run_task(sweep, cell, seed_index, (lambda *_, done=done: done) if done else _simulate_each))
    return rows


def _pin_blas_threads() -> None:
    for var in BLAS_THREAD_VARS:
        os.environ[var] = "1"


# ---------------------------------------------------------------------------------------------
# the CSV: append as rows finish, resume from what is there


def read_rows(path: Path, columns: list[str]) -> list[dict]:
    """Rows already in a sweep.csv (a last line cut short by a kill is dropped)."""
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as fh:
        text = fh.read()
    if not text:
        return []
    if not text.endswith("\n"):  # a row cut short
        text = text[: text.rfind("\n") + 1]
    reader = csv.reader(text.splitlines())
    header = next(reader, None)
    if header != columns:
        raise ScenarioError(f"{path}: its columns do not match this sweep's; use another --out, or --force to start again")
    return [dict(zip(header, r)) for r in reader if len(r) == len(header)]


class RowWriter:
    """Appends rows to a CSV and flushes each, so a kill loses at most the row being written."""

    def __init__(self, path: Path, columns: list[str], timing: bool) -> None:
        from .results import TIMING_COLUMNS

        new = not path.exists() or path.stat().st_size == 0
        self._fh = open(path, "a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._fh, lineterminator="\n")
        self._columns = columns
        self._blank = set() if timing else set(TIMING_COLUMNS)
        if new:
            self._writer.writerow(columns)
            self._fh.flush()

    def write(self, row: dict) -> None:
        from .results import cell

        self._writer.writerow(["" if k in self._blank else cell(row.get(k, math.nan)) for k in self._columns])
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


# ---------------------------------------------------------------------------------------------
# executors


def _chunks(tasks: list[tuple[int, int]], size: int) -> list[list[tuple[int, int]]]:
    return [tasks[i:i + size] for i in range(0, len(tasks), size)]


def execute(sweep: Sweep, tasks: list[tuple[int, int]], on_row: Callable[[dict], None], *, workers: int = 1,
            scheduler: str | None = None, chunk_size: int | None = None) -> None:
    """Run `tasks` and hand each finished row to `on_row` (in completion order)."""
    if not tasks:
        return
    workers = useful_workers(sweep, len(tasks), workers)
    if chunk_size is None:  # a few chunks per worker; the batch path wants them large
        cap = 256 if sweep.fast else 16
        chunk_size = max(1, min(cap, len(tasks) // (4 * max(1, workers)) or 1))
    if scheduler is not None:
        _execute_dask(sweep, tasks, on_row, scheduler, chunk_size)
    elif workers <= 1:
        for chunk in _chunks(tasks, chunk_size):
            for row in run_chunk(sweep, chunk):
                on_row(row)
    else:
        _execute_processes(sweep, tasks, on_row, workers, chunk_size)


FAST_ROWS_PER_WORKER = 2000  # a spawned worker costs ~0.8 s to start; the batch path does ~1,000 rows/s


def useful_workers(sweep: Sweep, n_tasks: int, workers: int) -> int:
    """Local workers worth starting: all of them, except for a sweep the batch path can run whole,
    where a worker only pays for its start-up past about FAST_ROWS_PER_WORKER rows."""
    if workers <= 1 or not sweep.fast:
        return workers
    from .fastloop import unsupported_reason

    try:
        first, last = sweep.cell_scenario(0), sweep.cell_scenario(len(sweep.cells) - 1)
    except Exception:
        return workers
    for sc in (first, last):
        settings = dict(sc.variants())
        if any(unsupported_reason(sc, settings[n]) for n in sweep.run_names):
            return workers
    return max(1, min(workers, n_tasks // FAST_ROWS_PER_WORKER))


def _execute_processes(sweep, tasks, on_row, workers, chunk_size) -> None:
    import concurrent.futures as cf
    import multiprocessing as mp

    saved = {v: os.environ.get(v) for v in BLAS_THREAD_VARS}
    _pin_blas_threads()  # inherited by the spawned workers: one BLAS thread each
    try:
        ctx = mp.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_pin_blas_threads) as pool:
            futures = [pool.submit(run_chunk, sweep, chunk) for chunk in _chunks(tasks, chunk_size)]
            try:
                for fut in cf.as_completed(futures):
                    for row in fut.result():
                        on_row(row)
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


def _execute_dask(sweep, tasks, on_row, scheduler, chunk_size) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        from .errors import SolverNotInstalledError

        raise SolverNotInstalledError("--scheduler needs dask.distributed: pip install 'mpc-depth[dask]'") from None
    if isinstance(scheduler, str):
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, ValueError, TypeError) as exc:
            raise ScenarioError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({exc}); "
                                "give its address as tcp://HOST:PORT") from None
    else:
        client = scheduler
    try:
        [remote_sweep] = client.scatter([sweep], broadcast=True)
        futures = [client.submit(run_chunk, remote_sweep, chunk, pure=False) for chunk in _chunks(tasks, chunk_size)]
        try:
            for fut in as_completed(futures):
                for row in fut.result():
                    on_row(row)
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


def run_sweep(sweep: Sweep, out_dir: Path, *, workers: int = 1, scheduler=None, resume: bool = False,
              timing: bool = False, on_row: Callable[[dict], None] | None = None,
              on_start: Callable[[int, int], None] | None = None) -> SweepResult:
    """Run every (cell, seed) not yet in `out_dir/sweep.csv`, then write the summaries.

    `out_dir` must exist. Without `resume`, sweep.csv must not exist yet. `on_start(todo, done)`
    is called once the pending work is known, `on_row(row)` after each row is written.
    """
    from .columns import reference
    from .results import provenance, write_json

    out_dir = Path(out_dir)
    csv_path = out_dir / "sweep.csv"
    meta_path = out_dir / "sweep.json"
    columns = row_columns(sweep)
    if resume and meta_path.exists():
        previous = json.loads(meta_path.read_text())
        if previous.get("fingerprint") != sweep.fingerprint():
            raise ScenarioError(f"{meta_path}: this folder holds a different sweep (the base, grid or seeds changed); "
                                "resume it with the same sweep, or use another --out")
    elif csv_path.exists() and not resume:
        raise ScenarioError(f"{csv_path} exists; pass --resume to complete it, or --force to start again")
    write_json(meta_path, {"name": sweep.name, "source": sweep.source, "base": str(sweep.base_path),
                           "axes": sweep.axes, "seeds": sweep.seeds, "root_seed": sweep.root_seed,
                           "noise_streams": sweep.noise_streams, "variant": sweep.variant, "baseline": sweep.baseline,
                           "set": list(sweep.overrides), "pareto": {"x": sweep.pareto_x, "y": sweep.pareto_y},
                           "fingerprint": sweep.fingerprint(),
                           "columns": {f: reference(f) for f in ("sweep.csv", "sweep_summary.csv", "pareto.csv")},
                           **provenance()})
    done = read_rows(csv_path, columns) if resume else []
    if resume and csv_path.exists():
        # drop a torn last line for good before appending after it
        from .results import atomic_write_text, csv_text

        atomic_write_text(csv_path, csv_text(columns, ([r[c] for c in columns] for r in done)))
    todo = pending_tasks(sweep, done)
    if on_start is not None:
        on_start(len(todo), len(done))
    writer = RowWriter(csv_path, columns, timing)
    try:
        def record(row: dict) -> None:
            writer.write(row)
            if on_row is not None:
                on_row(row)

        execute(sweep, todo, record, workers=workers, scheduler=scheduler)
    finally:
        writer.close()
    return finish_sweep(sweep, out_dir, ran=len(todo))


def finish_sweep(sweep: Sweep, out_dir: Path, ran: int = 0) -> SweepResult:
    """Sort sweep.csv by (cell, seed) and write sweep_summary.csv, pareto.csv (and pareto.png)."""
    from .pareto import pareto_rows, summarize
    from .results import atomic_write_text, csv_text, write_rows_csv

    columns = row_columns(sweep)
    csv_path = Path(out_dir) / "sweep.csv"
    rows = sorted(read_rows(csv_path, columns), key=lambda r: (int(r["cell"]), int(r["seed_index"])))
    atomic_write_text(csv_path, csv_text(columns, ([r[c] for c in columns] for r in rows)))
    summary = summarize(rows, sweep.cells, SUMMARY_METRICS)
    front, knee = pareto_rows(summary, sweep.pareto_x, sweep.pareto_y)
    write_rows_csv(Path(out_dir) / "sweep_summary.csv", summary)
    write_rows_csv(Path(out_dir) / "pareto.csv", front)
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    return SweepResult(rows, summary, front, knee, ran, statuses)
