"""The `mpc-depth` command line: thin commands over the library, one module per command group.

Exit codes: 0 success; 1 a check failed (e.g. solvers disagree past --tol); 2 bad input (a scenario
or option that is missing, malformed or invalid, an output folder that exists); 3 a solver failed
with `on_failure: raise`; 130 interrupted (Ctrl-C). Messages go to stderr, tables to stdout.
"""

from __future__ import annotations

import sys
from datetime import datetime
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console

from ..errors import (DivergedError, IncompleteResultError, MpcDepthError, OutputError, ProblemTooLargeError,
                      ScenarioError, SolverFailedError, SolverNotInstalledError, SolverOptionError, WorkerLostError)
from ..plots import PlotUnavailableError

app = typer.Typer(
    name="mpc-depth",
    help="Energy-aware model predictive control of an AUV's depth (Yao et al., Sensors 2019): "
    "run YAML scenarios, compare conventional and energy-aware MPC, compare QP back-ends.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
out_console = Console()
err_console = Console(stderr=True)

EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_SOLVER_FAILED = 3
EXIT_INTERRUPTED = 130

SetOption = Annotated[
    Optional[list[str]],
    typer.Option("--set", "-s", metavar="FIELD=VALUE",
                 help="Override a scenario field, e.g. --set controller.beta=0.002 --set noise.std=0 "
                 "(repeatable; VALUE is read as YAML)."),
]


def default_out_dir(name: str, suffix: str = "") -> Path:
    """runs/<name>[-suffix]-<timestamp>"""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{name}{'-' + suffix if suffix else ''}-{stamp}"


def load_scenario_file(path: Path, overrides: list[str] | None, runs: int = 1):
    """The validated and fully checked scenario (check.check_scenario: every variant's back-end set
    up with its options, the size estimated), so that every command reports a bad input the same way."""
    from ..check import check_scenario
    from ..scenario import load_scenario

    sc = load_scenario(path, overrides or [])
    check_scenario(sc, str(path), runs=runs)
    return sc


def _version(value: bool) -> None:
    if value:
        from .. import __version__

        out_console.print(f"mpc-depth {__version__}", highlight=False)
        raise typer.Exit()


@app.callback()
def _options(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Energy-aware model predictive control of an AUV's depth (Yao et al., Sensors 2019): run YAML scenarios, compare conventional and energy-aware MPC, compare QP back-ends, sweep α and β."""


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM ends a command as Ctrl-C does: finished files kept, the same message


def main(argv: list[str] | None = None) -> None:
    """Entry point: map the library's errors onto exit codes, never a traceback for bad input."""
    import signal

    signal.signal(signal.SIGTERM, _terminate)
    try:
        code = app(args=argv, standalone_mode=False)  # click returns typer.Exit's code here
        sys.exit(code or 0)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except (ScenarioError, SolverNotInstalledError, SolverOptionError, OutputError, PlotUnavailableError,
            ProblemTooLargeError, WorkerLostError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(EXIT_BAD_INPUT)
    except (DivergedError, IncompleteResultError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(EXIT_CHECK_FAILED)
    except SolverFailedError as exc:
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(EXIT_SOLVER_FAILED)
    except KeyboardInterrupt:
        sys.stderr.write("interrupted; files already written are complete\n")
        sys.exit(EXIT_INTERRUPTED)
    except MpcDepthError as exc:
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(1)
    except MemoryError:
        sys.stderr.write("error: out of memory: the problem is too large for this machine (fewer cells, "
                         "samples or a shorter horizon)\n")
        sys.exit(EXIT_BAD_INPUT)
    except OSError as exc:  # a full disk, a folder that cannot be written, a broken worker pool
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        sys.stderr.write(f"error: {exc.strerror or exc}{where}\n")
        sys.exit(EXIT_BAD_INPUT)
    except typer.Abort:
        sys.stderr.write("aborted\n")
        sys.exit(EXIT_INTERRUPTED)
    except Exception as exc:
        # click's usage errors (typer re-exports or vendors click, so match the interface, not the class)
        if hasattr(exc, "show") and isinstance(getattr(exc, "exit_code", None), int):
            exc.show()
            sys.exit(exc.exit_code)
        raise

# the commands register themselves on `app`
from . import run as _run  # noqa: E402,F401
from . import solvers as _solvers  # noqa: E402,F401
from . import plot as _plot  # noqa: E402,F401
from . import sweep as _sweep  # noqa: E402,F401
from . import stability as _stability  # noqa: E402,F401
from . import reproduce as _reproduce  # noqa: E402,F401
from . import tune as _tune  # noqa: E402,F401
from . import frontier as _frontier  # noqa: E402,F401
