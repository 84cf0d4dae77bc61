"""The rows of a sweep: each (cell, seed) on the batch path or the one-run path, and why."""

from __future__ import annotations

import csv
import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

from mpc_depth.analysis.metrics import COLUMNS, EXTRA_COLUMNS
from mpc_depth.studies.sweep.definition import Sweep


def row_columns(sweep: Sweep) -> list[str]:
    return (
        ["cell", "seed_index"]
        + list(sweep.axes)
        + ["status", "error", "variant", "set", "path", "sweep_id"]
        + [c for c in COLUMNS + EXTRA_COLUMNS if c != "controller"]
    )


ROW_STATUSES = ("ok", "diverged", "solver_failures", "error")  # the `status` column
PATHS = ("batch", "single")  # the `path` column: which closed loop ran the row


def _simulate_each(scenario, names, settings, seed):
    from mpc_depth.loop.simulate import simulate_variant

    return {n: simulate_variant(scenario, n, settings[n], seed) for n in names}


def _row_status(traj, metrics) -> str:
    if traj.diverged_at is not None:
        return "diverged"
    return "solver_failures" if metrics["solver_failures"] else "ok"


def _row(sweep: Sweep, cell: int, seed_index: int, path: str) -> dict[str, Any]:
    return {
        "cell": cell,
        "seed_index": seed_index,
        **sweep.cells[cell],
        "status": "ok",
        "error": "",
        "variant": sweep.variant,
        "set": sweep.set_options(cell),
        "path": path,
        "sweep_id": sweep.fingerprint(),
    }


def _fill_row(row: dict, sweep: Sweep, scenario, trajectories, seed, computed=None, settings=None) -> dict:
    from mpc_depth.studies.experiment import metric_rows

    metrics = {r["controller"]: r for r in metric_rows(scenario, trajectories, seed, computed, settings)}[sweep.variant]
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
    from mpc_depth.loop.batch import unsupported_reason

    if not sweep.fast:
        return "--no-fast"
    scenario, settings = sweep.cell_settings(cell)
    for name in sweep.run_names:
        reason = unsupported_reason(scenario, settings[name])
        if reason:
            return f"{name}: {reason}"
    return None


@dataclass(frozen=True)
class _Outcome:
    """What a row needs of a batch run besides its metrics."""

    diverged_at: float | None
    failure: str | None  # batch.failure_message


def _batch_rows(sweep: Sweep, tasks: list[tuple[int, int]]) -> list[dict]:
    """Rows of tasks the batch path runs, all in one batch. Identical runs (a baseline shared by
    cells that differ only in the swept variant's settings, on common noise) run once, and the
    metrics of runs with the same metric settings are computed on the batch's blocks of stacked
    runs as they come (batch.run_blocks), so that no trajectory outlives its block."""
    cases, owners, plans = _plan_runs(sweep, tasks)
    computed, outcomes = _run_cases(cases, owners)
    rows = []
    for cell, seed_index, scenario, seed, plan, settings in plans:
        row = _row(sweep, cell, seed_index, "batch")
        runs = {name: outcomes[i] for name, i in plan.items()}
        _fill_row(row, sweep, scenario, runs, seed, {name: computed[i] for name, i in plan.items()}, settings)
        failed = [o.failure for o in runs.values() if o is not None and o.failure]
        if failed:
            row["status"] = "error"
            row["error"] = "SolverFailedError: " + failed[0]
        rows.append(row)
    return rows


def _sections(scenario) -> tuple:
    """What a run reads of its scenario besides the controller, by identity (cells of a controller
    grid share these objects)."""
    return (
        id(scenario.plant),
        id(scenario.reference),
        id(scenario.noise),
        id(scenario.initial),
        id(scenario.disturbance),
        id(scenario.metrics),
        id(scenario.power),
        scenario.duration,
        scenario.sample_time,
    )


def _plan_runs(sweep: Sweep, tasks: list[tuple[int, int]]) -> tuple[list, list, list]:
    """The distinct closed loops of `tasks` (batch cases), each with its (scenario, u_max), and per
    task the plan {run name: index of its case}."""
    from mpc_depth.loop.batch import make_case, prepare_numbers
    from mpc_depth.loop.simulate import reference_text
    from mpc_depth.studies.experiment import metrics_key

    # a run and its metrics once for cells that ask for the same: the same closed loop (case.key)
    # under the same metric settings (metrics_key; a grid over metrics.* gives each cell its own)
    unique: dict[tuple, int] = {}
    # the runs of one settings object in cells that share the scenario's other sections (the cells
    # of a controller grid share them, and a variant no grid field touches keeps its object): one
    # case, found without building it again; every object in the key lives as long as `plans`
    shared: dict[tuple, int] = {}
    measured: dict[tuple, tuple] = {}  # metrics_key by the sections it reads
    cases: list = []
    owners: list = []
    plans: list = []
    cells = [sweep.cell_settings(cell) for cell, _ in tasks]
    prepare_numbers(
        {
            (id(settings[name]), id(scenario)): (scenario, settings[name])
            for scenario, settings in cells
            for name in sweep.run_names
        }.values()
    )
    for (cell, seed_index), (scenario, settings) in zip(tasks, cells):
        seed = sweep.seed_for(cell, seed_index)
        sections = _sections(scenario)
        if sections not in measured:
            measured[sections] = metrics_key(scenario)
        plan = {}
        for name in sweep.run_names:
            same = (id(settings[name]), seed) + sections
            if same in shared:
                plan[name] = shared[same]
                continue
            case = make_case(scenario, settings[name], seed)
            key = (case.key(reference_text(scenario.reference), scenario.noise.sigma, seed), measured[sections])
            if key not in unique:
                unique[key] = len(cases)
                cases.append(case)
                owners.append((scenario, settings[name].u_max, settings[name].lower))
            plan[name] = shared[same] = unique[key]
        plans.append((cell, seed_index, scenario, seed, plan, settings))
    return cases, owners, plans


def _run_cases(cases: list, owners: list) -> tuple[list[dict | None], list[_Outcome | None]]:
    """Each case's metrics and outcome, the cases of one metric setting run in stacked blocks."""
    from mpc_depth.loop.batch import diverged_at, failure_message, run_blocks
    from mpc_depth.studies.experiment import metrics_key, stacked_metrics

    groups: dict[tuple, list[int]] = {}
    for i, (scenario, *_) in enumerate(owners):
        groups.setdefault(metrics_key(scenario), []).append(i)
    computed: list[dict | None] = [None] * len(cases)
    outcomes: list[_Outcome | None] = [None] * len(cases)
    for idx in groups.values():
        scenario = owners[idx[0]][0]
        for members, block in run_blocks([cases[i] for i in idx]):
            members = [idx[j] for j in members]
            for i, m in zip(
                members,
                stacked_metrics(
                    scenario, block["t"], block, [owners[i][1] for i in members], [owners[i][2] for i in members]
                ),
            ):
                computed[i] = m
            for i, ok, divk, exits in zip(members, block["ok"], block["divk"], block["exits"]):
                outcomes[i] = _Outcome(diverged_at(cases[i], divk), failure_message(cases[i], ok, exits))
    return computed, outcomes


def run_chunk(sweep: Sweep, tasks: list[tuple[int, int]]) -> tuple[list[dict], dict[str, int]]:
    """Rows of several tasks, and why tasks took the one-run path ({reason: count}): the tasks the
    batch path implements run there together (unless `sweep.fast` is off), the rest one at a time."""
    from mpc_depth.loop.batch import NEUTRAL_FIELDS
    from mpc_depth.studies.sweep.definition import alike_key

    batch: list = []
    single: list = []
    reasons: dict[str, int] = {}
    known: dict[tuple, str | None] = {}  # cells equal but in neutral fields have one reason
    for task in tasks:
        key = alike_key(sweep.cells[task[0]], NEUTRAL_FIELDS.__contains__)
        if key not in known:
            known[key] = batch_reason(sweep, task[0])
        reason = known[key]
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

    from mpc_depth.output.results import TIMING_COLUMNS, cells

    keys = [k for k in columns if timing or k not in TIMING_COLUMNS]
    blank = [i for i, k in enumerate(columns) if not timing and k in TIMING_COLUMNS]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in rows:
        line = cells([row.get(k, math.nan) for k in keys])
        for i in blank:
            line.insert(i, "")
        writer.writerow(line)
    return buf.getvalue()


@dataclass(frozen=True)
class Digest:
    """What the main process needs of a chunk's rows to finish a sweep without reading them back:
    the summary of each cell whose every seed is in the chunk (pareto.summarize of those rows, in
    the order sweep.csv is sorted in, so the same numbers it gives on the rows read back) with its
    formatted line, the summarised columns of the rows of the other cells (whose seeds other chunks
    hold too), and the rows' statuses and paths."""

    summary: list[dict]
    lines: list[str]  # each summary row as its sweep_summary.csv line (results.csv_lines)
    partial: list[dict]  # cell, seed_index, status and the summarised metrics of the other rows
    statuses: dict[str, int]
    paths: dict[str, int]


def digest(sweep: Sweep, rows: list[dict]) -> Digest:
    from mpc_depth.analysis.pareto import summarize
    from mpc_depth.output.results import csv_lines
    from mpc_depth.studies.sweep.definition import SUMMARY_METRICS

    count = Counter(r["cell"] for r in rows)
    rows = sorted(rows, key=lambda r: (r["cell"], r["seed_index"]))  # summed in sweep.csv's order
    whole = {c for c, n in count.items() if n == len(sweep.seeds)}
    summary = summarize([r for r in rows if r["cell"] in whole], sweep.cells, SUMMARY_METRICS)
    keys = ("cell", "seed_index", "status", *SUMMARY_METRICS)
    partial = [{k: r.get(k) for k in keys} for r in rows if r["cell"] not in whole]
    return Digest(
        summary,
        csv_lines(s.values() for s in summary),
        partial,
        dict(Counter(r["status"] for r in rows)),
        dict(Counter(r["path"] for r in rows)),
    )


def chunk_output(sweep: Sweep, tasks: list[tuple[int, int]], timing: bool) -> tuple[str, int, dict[str, int], Digest]:
    """What a worker sends back for a chunk: its rows as CSV lines, their count, the one-run
    reasons and the rows' digest (formatting and summarising in the worker keeps the main
    process's share of the work small)."""
    rows, reasons = run_chunk(sweep, tasks)
    return format_rows(row_columns(sweep), rows, timing), len(rows), reasons, digest(sweep, rows)
