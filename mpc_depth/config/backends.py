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
    conic_cls: str | None = None  # the adapter for the electrical cost's power term, if it has one
    quadratic: bool = True  # it solves the quadratic cost's QP (native: the electrical cost only)

    @property
    def cones(self) -> bool:
        """It solves the electrical cost's power term (by power cones, or natively)."""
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
    "native": BackendInfo(
        "native",
        ".native",
        "NativeBackend",
        "numba",
        True,
        "compiled semismooth Newton for the electrical cost (momentum theory, power law, table map), as the batch path runs it",
        "NativeBackend",
        quadratic=False,
    ),
}
CONIC_MODULES = {"clarabel": ".clarabel_conic", "scs": ".scs_", "native": ".native"}


def cone_backends() -> list[str]:
    """The back-ends that can solve the electrical cost's power term: clarabel and scs by power cones,
    native by its own compiled solver."""
    return [n for n, info in REGISTRY.items() if info.cones]


SOLVERS = tuple(REGISTRY)  # the built-in back-ends (and qpsolvers:NAME)
QUADRATIC_SOLVERS = tuple(name for name, info in REGISTRY.items() if info.quadratic)  # they take the quadratic cost
EXACT_SOLVERS = tuple(name for name, info in REGISTRY.items() if info.exact)  # they solve the box QP exactly


def package_version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None
