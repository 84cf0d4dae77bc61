"""The module paths of release 0.1, which moved into the layered subpackages: each still imports, for
one release, as the module at its new path, with a DeprecationWarning that names the new path.

`import mpc_depth` installs the finder (first on `sys.meta_path`), so `from mpc_depth.scenario import
load_scenario` gives `mpc_depth.config.load_scenario`: the same module object, not a copy. The old
modules `mpc_depth.sweep`, `.tune`, `.frontier`, `.stability` and `.reproduce` are not kept: those names
are the API's functions (`mpc_depth.sweep(...)`), and a name cannot be both; their modules are under
`mpc_depth.studies` (and `mpc_depth.analysis.stability`).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings

MOVED = {
    "mpc_depth.scenario": "mpc_depth.config",
    "mpc_depth.check": "mpc_depth.studies.check",
    "mpc_depth.model": "mpc_depth.vehicle.model",
    "mpc_depth.plant": "mpc_depth.vehicle.plant",
    "mpc_depth.disturbance": "mpc_depth.vehicle.disturbance",
    "mpc_depth.reference": "mpc_depth.vehicle.reference",
    "mpc_depth.energy": "mpc_depth.vehicle.energy",
    "mpc_depth.prediction": "mpc_depth.control.prediction",
    "mpc_depth.qp": "mpc_depth.control.qp",
    "mpc_depth.cost": "mpc_depth.control.cost",
    "mpc_depth.controller": "mpc_depth.control.controller",
    "mpc_depth.estimator": "mpc_depth.control.estimator",
    "mpc_depth.solvers": "mpc_depth.control.solvers",
    "mpc_depth.loopcore": "mpc_depth.kernel",
    "mpc_depth.simulate": "mpc_depth.loop.simulate",
    "mpc_depth.batch": "mpc_depth.loop.batch",
    "mpc_depth.metrics": "mpc_depth.analysis.metrics",
    "mpc_depth.pareto": "mpc_depth.analysis.pareto",
    "mpc_depth.experiment": "mpc_depth.studies.experiment",
    "mpc_depth.compare": "mpc_depth.studies.compare",
    "mpc_depth.results": "mpc_depth.output.results",
    "mpc_depth.columns": "mpc_depth.output.columns",
    "mpc_depth.shipped": "mpc_depth.output.shipped",
    "mpc_depth.plots_frontier": "mpc_depth.plots.frontier",
    "mpc_depth.plots_sweep": "mpc_depth.plots.sweep",
    "mpc_depth.plots_stability": "mpc_depth.plots.stability",
    "mpc_depth.api_sweeps": "mpc_depth.api.sweeps",
    "mpc_depth.api_checks": "mpc_depth.api.checks",
}


def new_path(old: str) -> str | None:
    """The new module path of an old one (a moved module or a module inside a moved package), or None."""
    for prefix, target in MOVED.items():
        if old == prefix or old.startswith(prefix + "."):
            return target + old[len(prefix) :]
    return None


def warn(old: str, new: str, stacklevel: int) -> None:
    """The DeprecationWarning of an old path, attributed `stacklevel` frames up from the caller."""
    warnings.warn(
        f"{old} moved to {new}; the old path goes in the next release", DeprecationWarning, stacklevel=stacklevel + 1
    )


class _Alias(importlib.abc.Loader):
    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec):
        module = importlib.import_module(self.target)
        self.spec = module.__spec__  # the import system sets the old path's next: put back in exec_module
        return module

    def exec_module(self, module) -> None:
        """The module is the one at its new path, run already: only its own `__spec__` is put back
        (so that importlib.reload reloads it)."""
        module.__spec__ = self.spec


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds the old paths in MOVED and loads each as its new module, with a DeprecationWarning."""

    def find_spec(self, fullname, path=None, target=None):
        new = new_path(fullname)
        if new is None:
            return None
        warn(fullname, new, stacklevel=2)
        return importlib.machinery.ModuleSpec(fullname, _Alias(new))


def install() -> None:
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, MovedFinder())
