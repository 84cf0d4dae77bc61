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
- `export(scenario)`: a controller variant as dependency-free C, checked in the closed loop (`mpc-depth export`)

and `load_scenario`, `paper_scenario`, `plot_run`, `plot_sweep`, `init_configs`. Importing the package
loads no solver and no plotting library (each is imported when first used), so it is quick.

>>> import mpc_depth
>>> result = mpc_depth.run(mpc_depth.paper_scenario("step"), overrides=["controller.beta=0.002"])
>>> [row["controller"] for row in result.rows]
['conventional', 'energy']

The package's layers, each a subpackage that imports only those below it (`make lint` checks this):
`cli` → `api` → `plots` → `studies` → `export` → `output` → `analysis` → `loop` → `control` → `vehicle` →
`config` → `kernel` and `errors`. The module paths of 0.1 (`mpc_depth.scenario`, `mpc_depth.qp`, …)
import for one more release, with a DeprecationWarning (see `mpc_depth.moved`).
"""

from importlib.metadata import PackageNotFoundError, version

import mpc_depth.export  # noqa: F401  # the subpackage first: `export` below is then the API's function, not it
from mpc_depth import moved
from mpc_depth.api import (
    compare_solvers,
    export,
    frontier,
    init_configs,
    load_scenario,
    paper_scenario,
    plot_run,
    plot_sweep,
    reproduce,
    run,
    run_scenario,
    stability,
    sweep,
    thruster,
    thrusters,
    tune,
    vehicle,
    vehicles,
)

try:
    __version__ = version("mpc-depth")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0+unknown"

moved.install()


def __getattr__(name: str):
    """`mpc_depth.qp` and the other 0.1 modules as attributes of the package: the module at its new
    path, with the DeprecationWarning of `mpc_depth.moved`."""
    new = moved.new_path(f"{__name__}.{name}")
    if new is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib
    import warnings

    moved.warn(f"{__name__}.{name}", new, stacklevel=2)
    with warnings.catch_warnings():  # the finder's own warning would name importlib as the caller
        warnings.simplefilter("ignore", DeprecationWarning)
        return importlib.import_module(f"{__name__}.{name}")


__all__ = [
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
    "run_scenario",
    "plot_run",
    "plot_sweep",
    "init_configs",
    "vehicles",
    "vehicle",
    "thrusters",
    "thruster",
    "__version__",
]
