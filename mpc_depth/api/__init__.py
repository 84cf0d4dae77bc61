"""The Python API: what each command does, as a function that returns its results as data.

Each function takes a scenario (a path, or a `Scenario` from `load_scenario`) and returns a result
object holding what the command writes: rows as lists of dicts with the columns of the CSV files
(docs/outputs.md), numbers as numbers. Give `out` to also write the command's files there (a new or
empty folder; `force=True` writes into a used one); without it nothing is written, except the
temporary files a sweep needs while it runs.

- `runs`: `run`, `validate`, `run_scenario`, `run_warnings`, `diverged`, `unsolved`, `load_scenario`, `paper_scenario`,
  `plot_run`, `plot_sweep`, `plot_folder`, `plot_kind`, `init_configs`
- `sweeps`: `sweep`, `tune`, `frontier`
- `checks`: `compare_solvers`, `stability`, `reproduce`
- `vehicles`: `vehicles`, `vehicle`, `thrusters`, `thruster` (the shipped vehicle and thruster presets)
- `export`: `export` (a controller variant as C, with its check in the closed loop)
- `support`: what a front end parses and prints with (option grammars, file names, the runaway
  bounds, the paper's α and β, the back-ends, `NewFolder`)
- `inputs`: what every function does to its arguments first (a leaf of this package)

Every function that runs something checks its scenario first as the command line does
(studies/check.py: back-ends set up with their options, the size estimated), so a bad input gives
the same error, with the same message, from both.

May import: every layer below it (plots, studies, export, output, analysis, loop, control, vehicle, config,
kernel, errors); the command line (`mpc_depth.cli`) imports only this package.

>>> import mpc_depth
>>> result = mpc_depth.run(mpc_depth.paper_scenario("step"))
>>> [row["controller"] for row in result.rows]
['conventional', 'energy']
"""

from mpc_depth.api.checks import Reproduction, SolverComparison, StabilityMap, compare_solvers, reproduce, stability
from mpc_depth.api.export import ExportResult, export
from mpc_depth.api.runs import (
    diverged,
    init_configs,
    load_scenario,
    paper_scenario,
    plot_folder,
    plot_kind,
    plot_run,
    plot_sweep,
    run,
    run_scenario,
    run_warnings,
    unsolved,
    validate,
)
from mpc_depth.api.sweeps import SweepOutput, frontier, sweep, tune
from mpc_depth.api.vehicles import thruster, thrusters, vehicle, vehicles

__all__ = [
    "vehicles",
    "vehicle",
    "thrusters",
    "thruster",
    "run",
    "sweep",
    "tune",
    "frontier",
    "compare_solvers",
    "stability",
    "reproduce",
    "export",
    "paper_scenario",
    "load_scenario",
    "validate",
    "run_scenario",
    "run_warnings",
    "diverged",
    "unsolved",
    "plot_run",
    "plot_sweep",
    "plot_folder",
    "plot_kind",
    "init_configs",
    "SweepOutput",
    "SolverComparison",
    "StabilityMap",
    "Reproduction",
    "ExportResult",
]
