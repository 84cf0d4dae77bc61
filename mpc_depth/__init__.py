"""mpc-depth: energy-aware model predictive control of an AUV's depth.

The library in one import. Each command of the `mpc-depth` tool is a function here that returns its
results as data (the rows of the CSV files it writes, see docs/outputs.md):

- `run(scenario)`: every controller variant side by side (`mpc-depth run`)
- `sweep(file, grid=...)`: a grid over scenario fields × noise seeds (`mpc-depth sweep`)
- `tune(scenario, max_error)`: the least-energy β within an error budget (`mpc-depth tune`)
- `frontier(scenario)`: energy–error fronts of α, β, α × β and the electrical cost (`mpc-depth frontier`)
- `compare_solvers(scenario)`: QP back-ends on the same closed loop (`mpc-depth compare-solvers`)
- `stability(scenario)`: eq. 26 and full-loop spectral radii over α × β (`mpc-depth stability`)
- `reproduce(seeds)`: the paper's Tables 3-7 over noise seeds (`mpc-depth reproduce`)

and `load_scenario`, `paper_scenario`, `plot_run`, `plot_sweep`, `init_configs`. Importing the package
loads no solver and no plotting library (each is imported when first used), so it is quick.

>>> import mpc_depth
>>> result = mpc_depth.run(mpc_depth.paper_scenario("step"), overrides=["controller.beta=0.002"])
>>> [row["controller"] for row in result.rows]
['conventional', 'energy']

The names `sweep`, `tune`, `frontier`, `stability` and `reproduce` are these functions, also after the modules
of the same name have been imported: reach a module's contents with `from mpc_depth.sweep import …`.
"""

import sys
import types
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("mpc-depth")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0+unknown"

from .api import (compare_solvers, frontier, init_configs, load_scenario, paper_scenario, plot_run,  # noqa: E402
                  plot_sweep, reproduce, run, run_scenario, stability, sweep, tune)

_EXPORTS = ("run", "sweep", "tune", "frontier", "compare_solvers", "stability", "reproduce")


class _Package(types.ModuleType):
    """Keeps `mpc_depth.sweep` (and tune, frontier, stability, reproduce) the API functions: importing a
    submodule of the same name would otherwise set the package's attribute to that module."""

    def __setattr__(self, name, value):
        if name in _EXPORTS and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package

__all__ = ["run", "sweep", "tune", "frontier", "compare_solvers", "stability", "reproduce", "paper_scenario",
           "load_scenario", "run_scenario", "plot_run", "plot_sweep", "init_configs", "__version__"]
