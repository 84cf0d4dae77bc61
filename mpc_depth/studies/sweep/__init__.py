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

from mpc_depth.config.grid import MAX_ROWS, parse_axis
from mpc_depth.studies.sweep.definition import (
    PARETO_FIELDS,
    SUMMARY_METRICS,
    SWEEP_FIELDS,
    Sweep,
    controller_cell,
    load_sweep,
    make_sweep,
    noise_seed,
)
from mpc_depth.studies.sweep.executors import SCHEDULER_TIMEOUT, execute, useful_workers
from mpc_depth.studies.sweep.files import RowWriter, pending_tasks, read_rows
from mpc_depth.studies.sweep.run import SweepResult, finish_sweep, run_sweep
from mpc_depth.studies.sweep.tasks import (
    PATHS,
    batch_reason,
    chunk_output,
    format_rows,
    row_columns,
    run_chunk,
    run_task,
)

__all__ = [
    "MAX_ROWS",
    "PARETO_FIELDS",
    "PATHS",
    "SCHEDULER_TIMEOUT",
    "SUMMARY_METRICS",
    "SWEEP_FIELDS",
    "RowWriter",
    "Sweep",
    "SweepResult",
    "batch_reason",
    "chunk_output",
    "controller_cell",
    "execute",
    "finish_sweep",
    "format_rows",
    "load_sweep",
    "make_sweep",
    "noise_seed",
    "parse_axis",
    "pending_tasks",
    "read_rows",
    "row_columns",
    "run_chunk",
    "run_sweep",
    "run_task",
    "useful_workers",
]
