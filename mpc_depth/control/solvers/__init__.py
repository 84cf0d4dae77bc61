"""QP back-ends behind one interface (`base.Backend`), and the registry that makes them by name.

Back-ends that can pose power cones (clarabel, scs) also have a conic adapter for the electrical
cost (cost.py), and `native` solves it with the kernel's compiled solver: `make_conic_backend`
makes them; their `solve` takes u(k−1) as well.

Each back-end lives in its own module and imports its library only when it is set up, so
`import mpc_depth` imports no solver.
"""

from __future__ import annotations

import importlib

from mpc_depth.config.backends import (
    CONIC_MODULES,
    EXACT_SOLVERS,
    QUADRATIC_SOLVERS,
    REGISTRY,
    SOLVERS,
    BackendInfo,
    cone_backends,
    package_version,
)
from mpc_depth.control.solvers.base import Backend, Solution
from mpc_depth.errors import BackendCapabilityError, SolverNotInstalledError, UnknownBackendError


def is_installed(name: str) -> bool:
    if name.startswith("qpsolvers:"):
        return package_version("qpsolvers") is not None
    return package_version(REGISTRY[name].package) is not None


def make_backend(name: str, options: dict | None = None) -> Backend:
    """A fresh back-end by name: `closed`, `osqp`, `clarabel`, `daqp` or `qpsolvers:NAME`."""
    if name.startswith("qpsolvers:"):
        if package_version("qpsolvers") is None:
            raise SolverNotInstalledError("back-end 'qpsolvers:...' needs qpsolvers: pip install qpsolvers")
        from mpc_depth.control.solvers.qpsolvers_ import QpsolversBackend

        return QpsolversBackend(name.split(":", 1)[1], options)
    if name not in REGISTRY:
        raise UnknownBackendError(f"unknown back-end {name!r}; known: {', '.join(REGISTRY)} or qpsolvers:NAME")
    info = REGISTRY[name]
    if package_version(info.package) is None:
        installed = [n for n in REGISTRY if is_installed(n)]
        raise SolverNotInstalledError(
            f"back-end {name!r} needs the package {info.package!r}, which is not installed "
            f"(install it with: {info.install_hint}); installed back-ends: {', '.join(installed)}"
        )
    module = importlib.import_module(info.module, __name__)
    return getattr(module, info.cls)(options)


def make_conic_backend(name: str, options: dict | None = None):
    """A fresh back-end for the electrical cost's power term: `clarabel` or `scs` (power cones), or
    `native` (the kernel's compiled solver)."""
    info = REGISTRY.get(name)
    if info is None or info.conic_cls is None:  # qpsolvers:NAME and unknown names have no entry
        raise BackendCapabilityError(
            f"back-end {name!r} cannot pose the electrical cost's power cones; use one of: {', '.join(cone_backends())}"
        )
    if package_version(info.package) is None:
        raise SolverNotInstalledError(
            f"back-end {name!r} needs the package {info.package!r}, which is not installed "
            f"(install it with: {'pip install ' + repr('mpc-depth[scs]') if name == 'scs' else info.install_hint}); "
            f"installed cone back-ends: {', '.join(n for n in cone_backends() if is_installed(n)) or 'none'}"
        )
    module = importlib.import_module(CONIC_MODULES[name], __name__)
    return getattr(module, info.conic_cls)(options)


__all__ = [
    "Backend",
    "Solution",
    "REGISTRY",
    "BackendInfo",
    "CONIC_MODULES",
    "EXACT_SOLVERS",
    "QUADRATIC_SOLVERS",
    "SOLVERS",
    "make_backend",
    "make_conic_backend",
    "cone_backends",
    "is_installed",
    "package_version",
]
