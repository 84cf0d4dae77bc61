"""The catalogue of QP back-ends by name: the package each needs, whether it solves the box QP
exactly, whether it can pose the electrical cost's power cones. Data only (no solver is imported here);
`mpc_depth.control.solvers` makes them."""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass


@dataclass(frozen=True)
class BackendInfo:
    name: str
    module: str  # our adapter module
    cls: str
    package: str  # the distribution it needs
    exact: bool
    summary: str
    conic_cls: str | None = None  # the adapter for the electrical cost's power cones, if it has one

    @property
    def cones(self) -> bool:
        return self.conic_cls is not None

    @property
    def install_hint(self) -> str:
        return f"pip install {self.package}"


REGISTRY: dict[str, BackendInfo] = {
    "closed": BackendInfo(
        "closed", ".closed", "ClosedForm", "numpy", False, "unconstrained closed form (eq. 22), u clipped"
    ),
    "osqp": BackendInfo(
        "osqp", ".osqp_", "OSQPBackend", "osqp", True, "operator splitting (ADMM), tight tolerances, polished"
    ),
    "clarabel": BackendInfo(
        "clarabel",
        ".clarabel_",
        "ClarabelBackend",
        "clarabel",
        True,
        "interior point; power cones for the electrical cost",
        "ClarabelConicBackend",
    ),
    "daqp": BackendInfo(
        "daqp", ".daqp_", "DAQPBackend", "daqp", True, "dual active set, the fastest exact back-end here"
    ),
    "scs": BackendInfo(
        "scs",
        ".scs_",
        "SCSBackend",
        "scs",
        True,
        "splitting conic solver (slow, tight tolerances): cross-checks the electrical cost",
        "SCSConicBackend",
    ),
}
CONIC_MODULES = {"clarabel": ".clarabel_conic", "scs": ".scs_"}


def cone_backends() -> list[str]:
    """The back-ends that can pose the electrical cost's power cones."""
    return [n for n, info in REGISTRY.items() if info.cones]


SOLVERS = tuple(REGISTRY)  # the built-in back-ends (and qpsolvers:NAME)
EXACT_SOLVERS = tuple(name for name, info in REGISTRY.items() if info.exact)  # they solve the box QP exactly


def package_version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None
