"""What a front end (the command line) needs beside the API's main functions: the grammars of the
options (grid values, ranges, YAML values), the names of the files each command writes, the
runaway bounds and the paper's α and β it prints, the QP back-ends, and a default output folder.

Part of the API of `mpc_depth.api`. Importing it loads no solver and no plotting library.

>>> from mpc_depth.api.support import parse_axis, parse_range
>>> parse_axis("0:1:3", "--grid controller.beta")
[0.0, 0.5, 1.0]
>>> parse_range("0,1e-4").tolist()
[0.0, 0.0001]
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mpc_depth.api.inputs import DEFAULT_WORKERS, NewFolder
from mpc_depth.config.grid import parse_axis, parse_range
from mpc_depth.config.sections import PAPER_ALPHA, PAPER_BETA
from mpc_depth.config.yamlio import parse_value
from mpc_depth.kernel import RUNAWAY_ERROR, RUNAWAY_SPEED
from mpc_depth.output.results import (
    PARETO_PNG,
    RUN_FILES,
    SOLVERS_CSV,
    STABILITY_CSV,
    STABILITY_PNG,
    SWEEP_CSV,
    SWEEP_FILES,
    SWEEP_SUMMARY_CSV,
    TABLES_CSV,
    TABLES_MD,
    TRAJECTORY_CSV,
)
from mpc_depth.plots import INSTALL_HINT

__all__ = [
    "parse_axis",
    "parse_range",
    "parse_value",
    "PAPER_ALPHA",
    "PAPER_BETA",
    "RUNAWAY_ERROR",
    "RUNAWAY_SPEED",
    "INSTALL_HINT",
    "PARETO_PNG",
    "RUN_FILES",
    "SOLVERS_CSV",
    "STABILITY_CSV",
    "STABILITY_PNG",
    "SWEEP_CSV",
    "SWEEP_FILES",
    "SWEEP_SUMMARY_CSV",
    "TABLES_CSV",
    "TABLES_MD",
    "TRAJECTORY_CSV",
    "PAPER_SCENARIOS",
    "NewFolder",
    "DEFAULT_WORKERS",
    "BackendRow",
    "backends",
    "backend_names",
    "default_out_dir",
    "matplotlib_available",
    "parse_solver_options",
    "frontier_families",
    "frontier_defaults",
    "table_metric_label",
    "format_table_value",
]

PAPER_SCENARIOS = ("step.yaml", "sine.yaml", "triangle.yaml")  # what a paper folder holds (reproduce)


def default_out_dir(name: str, suffix: str = "") -> Path:
    """``runs/<name>[-suffix]-<timestamp>``: the folder a command writes into when no --out is given
    (as an API function's `out`, give ``NewFolder(suffix)``, which creates it anew)."""
    return NewFolder(suffix)(name)


def matplotlib_available() -> bool:
    """True when matplotlib is installed (the figures can be drawn); it is not imported."""
    return importlib.util.find_spec("matplotlib") is not None


@dataclass
class BackendRow:
    """One QP back-end as `backends` lists it: its name, the installed version (None: not installed;
    "built in" for numpy's closed form), whether it solves the QP exactly, and a note (with the
    install hint of a back-end that is not installed)."""

    name: str
    version: str | None
    exact: bool
    note: str


def backends() -> list[BackendRow]:
    """Every QP back-end `controller.solver` takes, and `qpsolvers:NAME` last (as `mpc-depth solvers`
    lists them). Imports qpsolvers only when it is installed."""
    from mpc_depth.control.solvers import REGISTRY, is_installed, package_version

    rows = []
    for name, info in REGISTRY.items():
        version = "built in" if info.package == "numpy" else package_version(info.package)
        note = info.summary if is_installed(name) else f"{info.summary}; install: {info.install_hint}"
        rows.append(BackendRow(name, version, bool(info.exact), note))
    version = package_version("qpsolvers")
    if version:
        import qpsolvers

        note = (
            f"any solver qpsolvers knows; installed: {', '.join(sorted(qpsolvers.available_solvers))}; "
            "more: pip install 'qpsolvers[NAME]'"
        )
    else:
        note = "any solver qpsolvers knows; install: pip install qpsolvers"
    rows.append(BackendRow("qpsolvers:NAME", version, True, note))
    return rows


def backend_names() -> tuple[str, ...]:
    """The names of the registered back-ends (closed, osqp, clarabel, daqp, scs, …)."""
    from mpc_depth.control.solvers import SOLVERS

    return tuple(SOLVERS)


def parse_solver_options(specs: list[str] | None, option: str = "--option") -> dict[str, dict[str, Any]]:
    """``NAME.KEY=VALUE`` texts (VALUE read as YAML) -> ``{NAME: {KEY: VALUE}}``, for
    `compare_solvers`'s `options`. Raises ArgumentError naming `option` for a text of another form."""
    from mpc_depth.errors import ArgumentError

    out: dict[str, dict[str, Any]] = {}
    for spec in specs or []:
        key, sep, value = spec.partition("=")
        name, dot, key_name = key.rpartition(".")
        if not sep or not dot or not name or not key_name:
            raise ArgumentError(f"{option}: expected NAME.KEY=VALUE, e.g. osqp.eps_abs=1e-3; found {spec!r}")
        out.setdefault(name, {})[key_name] = parse_value(value, f"{option} {spec!r}")
    return out


def frontier_families() -> tuple[str, ...]:
    """The families `frontier` traces, in their order: alpha, beta, alpha_beta, electrical."""
    from mpc_depth.studies.frontier import FAMILIES

    return tuple(FAMILIES)


def frontier_defaults() -> dict:
    """`frontier`'s defaults the command line states: the refinement's gap_error (m), gap_joules_pct
    and refine_budget, and the electrical family's back-end (electrical_solver)."""
    from mpc_depth.studies import frontier as f

    return {
        "gap_error": f.GAP_ERROR,
        "gap_joules_pct": f.GAP_JOULES_PCT,
        "refine_budget": f.REFINE_BUDGET,
        "electrical_solver": f.ELECTRICAL_SOLVER,
    }


def table_metric_label(metric: str) -> str:
    """The label of a metric in the paper's tables as `reproduce` prints them (the metric if none)."""
    from mpc_depth.studies.reproduce import METRIC_LABELS

    return METRIC_LABELS.get(metric, metric)


def format_table_value(metric: str, value) -> str:
    """A value of a metric in the paper's tables, formatted as tables.md writes it."""
    from mpc_depth.studies.reproduce import fmt_cell

    return fmt_cell(metric, value)
