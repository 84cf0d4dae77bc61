"""The controller as dependency-free C, and its check in the closed loop (`mpc-depth export`).

- `spec`: one variant of a scenario as numbers (`ControllerSpec`), the refusals (a back-end or a
  cost the C does not have), and `KernelController`, the same controller in Python;
- `bound`: the box QP's iteration bound (sampled over the scenario's closed loops; the worst case
  in exact arithmetic) and the default cap;
- `emit`: the C text (`<prefix>.h`, `<prefix>.c`, `main.c`, Makefile, CMakeLists.txt, README.md);
- `check`: the C compiled, loaded through ctypes and run in the closed loop against the Python
  controller; `replay`: the compiled kernel's per-step cost on the same inputs.

May import: output, analysis, loop, control, vehicle, config, kernel, errors (it writes files and
runs loops); studies and api may call it. It calls no study.

This module imports nothing of its own at first (`import mpc_depth` imports it, so that the
package's attribute `mpc_depth.export` stays the API's function: a subpackage imported later would
take its name). Import its modules with `from mpc_depth.export import check` or `from
mpc_depth.export.check import …`; `import mpc_depth.export.check as c` finds the function first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mpc_depth.export.bound import IterationBound
    from mpc_depth.export.spec import ControllerSpec

__all__ = ["Export", "build_export"]


@dataclass
class Export:
    """An exported controller: its numbers, the iteration bound (None for the closed form), its files."""

    spec: ControllerSpec
    mpc: object  # the variant's EnergyMPC, the Python controller
    bound: IterationBound | None
    files: dict[str, str]


def build_export(
    scenario,
    variant: str | None = None,
    *,
    precision: str = "double",
    prefix: str = "depth_mpc",
    on_cap: str | None = None,
    max_iter: int | None = None,
    bound_seeds: int | None = None,
) -> Export:
    """The variant's C: its spec (refused when the C cannot be it), the iteration bound sampled
    and the cap set from it (unless `max_iter` is given), and the files' text."""
    from mpc_depth.export.bound import sample_bound
    from mpc_depth.export.emit import files
    from mpc_depth.export.spec import check_names, controller_spec, finite_spec, with_cap

    spec, mpc = controller_spec(scenario, variant, precision=precision, prefix=prefix, on_cap=on_cap, max_iter=max_iter)
    finite_spec(spec)
    bound = None
    if spec.exact:
        bound = sample_bound(scenario, spec, mpc, bound_seeds)
        if max_iter is None:
            spec = with_cap(spec, bound.cap)
    note = bound.text() if bound is not None else ""
    if bound is not None and spec.max_iter != bound.cap:
        note += f" The cap was set at export to {spec.max_iter}."
    text = files(spec, note)
    check_names(spec.prefix, text)
    return Export(spec, mpc, bound, text)
