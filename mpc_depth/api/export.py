"""The Python API's export: a controller variant as dependency-free C, and its check in the closed
loop (`mpc-depth export`). Part of the API of `mpc_depth.api` (and `mpc_depth`)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from mpc_depth.api.inputs import OutLike, as_scenario, entry_point, flag, prepared_out, whole_number
from mpc_depth.errors import ArgumentError
from mpc_depth.output.results import atomic_write_files

if TYPE_CHECKING:
    from mpc_depth.export import ControllerSpec, IterationBound
    from mpc_depth.export.check import CheckResult

__all__ = ["export", "ExportResult"]


@dataclass
class ExportResult:
    """What `export` returns.

    Attributes
    ----------
    files : dict of str to str
        Every file of the export folder, by name: ``<prefix>.h``, ``<prefix>.c``, ``main.c``,
        ``Makefile``, ``CMakeLists.txt``, ``README.md``.
    spec : ControllerSpec
        The exported controller's numbers (gains, plan form, box, cap, state source).
    bound : IterationBound or None
        The box QP's iteration bound (sampled over the scenario's closed loops) and the default cap;
        None for the closed form.
    check : CheckResult or None
        With `check`: the C against the Python controller over the whole closed loop
        (``max_abs_diff`` N, ``passed``, step times, iterations, the kernel's per-step cost).
    out_dir : pathlib.Path or None
        The folder written, when `out` was given; ``written``: what was written there.
    """

    files: dict[str, str]
    spec: ControllerSpec
    bound: IterationBound | None
    check: CheckResult | None = None
    out_dir: Path | None = None
    written: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """True without a check, else whether the check passed."""
        return self.check is None or bool(self.check.passed)


@entry_point  # flags and folders checked; the output folder's lock ends with the call
def export(
    scenario,
    *,
    variant: str | None = None,
    overrides: Iterable[str] = (),
    out: OutLike | None = None,
    force: bool = False,
    precision: str = "double",
    prefix: str = "depth_mpc",
    on_cap: str | None = None,
    max_iter: int | None = None,
    check: bool = False,
    bound_seeds: int | None = None,
) -> ExportResult:
    """A controller variant as C99 with no dynamic memory, as `mpc-depth export` writes it.

    Parameters
    ----------
    scenario : str, pathlib.Path or Scenario
    variant : str, optional
        The variant to export (default: the last that is not the baseline).
    overrides : iterable of str
        ``FIELD=VALUE`` texts applied to the scenario.
    out : str, pathlib.Path or callable, optional
        Write the folder there (a new or empty folder; `force` writes into a used one); a function
        of the scenario's name: a new folder where it says. Without it nothing is written.
    precision : {"double", "float"}
    prefix : str
        The C names' prefix and the files' name (a C identifier).
    on_cap : {"fallback", "hold"}, optional
        What the C applies when the box QP reaches its cap: the clipped closed form, or u(k−1)
        (default: the variant's on_failure; raise is fallback, the status saying so).
    max_iter : int, optional
        The box QP's iteration cap (default: from the sampled bound).
    check : bool
        Compile the C with the system compiler and run the scenario's closed loop with it in place
        of the Python controller (needs a C compiler: refused before anything is written).
    bound_seeds : int, optional
        Noise streams the iteration bound samples (default 20, 4 on the one-run path).

    Returns
    -------
    ExportResult

    Raises
    ------
    ArgumentError
        An unknown variant, precision, prefix or on_cap; a back-end or cost the C does not have.
    OptionalDependencyError
        `check` without a C compiler (the message says how to install one).
    OutputExistsError
        `out` holds files and `force` is off.

    Examples
    --------
    >>> import mpc_depth
    >>> result = mpc_depth.export(mpc_depth.paper_scenario("step"), prefix="depth")
    >>> sorted(result.files)
    ['CMakeLists.txt', 'Makefile', 'README.md', 'depth.c', 'depth.h', 'main.c']
    """
    from mpc_depth.export import build_export
    from mpc_depth.export.check import check_export, find_compiler

    if max_iter is not None:
        max_iter = whole_number(max_iter, "max_iter")
    if bound_seeds is not None:
        bound_seeds = whole_number(bound_seeds, "bound_seeds")
        from mpc_depth.export.bound import MAX_SEEDS

        if bound_seeds > MAX_SEEDS:
            raise ArgumentError(f"bound_seeds: at most {MAX_SEEDS:,} noise streams; found {bound_seeds:,}")
    check, force = flag(check, "check"), flag(force, "force")
    from mpc_depth.api.inputs import check_scenario
    from mpc_depth.export.spec import check_request

    sc = as_scenario(scenario, overrides)
    check_request(sc, variant, precision, prefix, on_cap)  # what the C cannot be, before the scenario's full check
    check_scenario(sc, str(scenario) if isinstance(scenario, (str, Path)) else None)
    built = build_export(
        sc, variant, precision=precision, prefix=prefix, on_cap=on_cap, max_iter=max_iter, bound_seeds=bound_seeds
    )
    compiler = find_compiler() if check else None  # refused before anything is written
    folder = prepared_out(out, force, tuple(built.files), sc.name)
    result = ExportResult(built.files, built.spec, built.bound, out_dir=folder)
    if folder is not None:
        atomic_write_files([(folder / name, text.encode("utf-8")) for name, text in built.files.items()])
        result.written = list(built.files)
    if check:
        bound_max = (
            built.bound.sampled_max
            if built.bound is not None and built.spec.max_iter >= built.bound.sampled_max
            else None
        )
        result.check = check_export(built.spec, built.mpc, sc, built.files, compiler, bound_max=bound_max)
    return result
