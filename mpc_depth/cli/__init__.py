"""The `mpc-depth` command line: thin commands over the library, one module per command group.

Exit codes: 0 success; 1 a check failed (e.g. solvers disagree past --tol); 2 bad input (a scenario
or option that is missing, malformed or invalid, an output folder that exists); 3 a solver failed
with `on_failure: raise`; 130 interrupted (Ctrl-C). Messages go to stderr, tables to stdout.
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer
import typer.main
from rich.console import Console

from mpc_depth.api.support import DEFAULT_WORKERS, parse_axis
from mpc_depth.errors import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_INTERRUPTED, EXIT_SOLVER_FAILED, MpcDepthError

app = typer.Typer(
    name="mpc-depth",
    help="Energy-aware model predictive control of an AUV's depth (Yao et al., Sensors 2019): "
    "run YAML scenarios, compare conventional and energy-aware MPC, compare QP back-ends.",
    no_args_is_help=True,
    add_completion=False,
    context_settings={"help_option_names": ["-h", "--help"]},
    pretty_exceptions_enable=False,
)
out_console = Console()
err_console = Console(stderr=True)

__all__ = [
    "DEFAULT_WORKERS",
    "EXIT_BAD_INPUT",
    "EXIT_CHECK_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_SOLVER_FAILED",
    "app",
    "main",
]
INTERRUPT_REPORTED: list = []  # a command that said what an interruption left appends to it

WorkersOption = Annotated[int, typer.Option(help="Local worker processes (one per core by default).")]
SchedulerOption = Annotated[
    str | None, typer.Option(help="Dask scheduler address, e.g. tcp://HOST:8786 (needs mpc-depth\\[dask]).")
]
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        "-s",
        metavar="FIELD=VALUE",
        help="Override a scenario field, e.g. --set controller.beta=0.002 --set noise.std=0 "
        "(repeatable; VALUE is read as YAML).",
    ),
]


def number_values(text: str | None, option: str) -> list[float] | None:
    """An option's numbers in the grid grammar (config/grid.py), or None when it is not given."""
    if text is None:
        return None
    values = parse_axis(text, option)
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
        raise typer.BadParameter(f"expected numbers, found {values!r}", param_hint=option)
    return [float(v) for v in values]


def _version(value: bool) -> None:
    if value:
        from mpc_depth import __version__

        out_console.print(f"mpc-depth {__version__}", highlight=False)
        raise typer.Exit()


@app.callback()
def _options(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    """Energy-aware model predictive control of an AUV's depth (Yao et al., Sensors 2019): run YAML scenarios, compare conventional and energy-aware MPC, compare QP back-ends, sweep α and β."""


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM ends a command as Ctrl-C does: finished files kept, the same message


def plural(n: int, word: str, words: str | None = None) -> str:
    """'1 seed', '3 seeds', '1 cell', '0 rows' (words: the plural when it is not word + 's')."""
    return f"{n} {word if n == 1 else (words or word + 's')}"


# metavars of options that give none: by option name, else by the kind of value
_METAVARS = {
    "out": "DIR",
    "paper_dir": "DIR",
    "scheduler": "ADDRESS",
    "variant": "NAME",
    "reference": "NAME",
    "solvers": "NAMES",
    "metric": "COLUMN",
    "energy_metric": "COLUMN",
    "alpha": "VALUES",
    "beta": "VALUES",
    "betas": "VALUES",
    "alphas": "VALUES",
    "tol": "NEWTONS",
    "max_error": "METRES",
}
_TYPE_METAVARS = {"integer": "N", "float": "NUMBER", "path": "PATH", "file": "FILE", "directory": "DIR"}


def _kind(param) -> str:
    """integer, float, path, … of an option's value (click's type name; typer >= 0.20 has its own)."""
    descriptor = getattr(param, "type_descriptor", None)
    if descriptor is not None:
        if getattr(descriptor, "is_path", False):
            return "path"
        annotation = getattr(descriptor, "annotation", None)
        return "integer" if annotation is int else "float" if annotation is float else ""
    return getattr(getattr(param, "type", None), "name", "")


def _plain_usage(param, ctx) -> list[str]:
    """SCENARIO for a required argument, [SCENARIO] for an optional one, RUN_DIR... for many."""
    name = param.metavar or param.name.upper()
    name = name if param.required else f"[{name}]"
    return [name + ("..." if param.nargs != 1 else "")]


def _tidy(command) -> None:
    """Help text as a reader wants it, whatever the typer version: every option's metavar in
    capitals (none for a flag: no `<bool>`, `<int>` or `<list[str]>`), and arguments in the usage
    line without braces. Applied to the click commands built from `app`, so new commands get it too."""
    import types

    for param in getattr(command, "params", []):
        if param.param_type_name == "option":
            if getattr(param, "is_flag", False):
                param.metavar = ""
            elif param.metavar is None:
                param.metavar = _METAVARS.get(param.name) or _TYPE_METAVARS.get(_kind(param)) or param.name.upper()
        elif param.param_type_name == "argument":
            if param.metavar is None:
                param.metavar = param.name.upper()
            param.get_usage_pieces = types.MethodType(_plain_usage, param)
            if hasattr(param, "display_type_rich"):  # typer >= 0.20 shows `<path>` beside the name
                param.display_type_rich = lambda ctx=None: None
    command.get_help_option = types.MethodType(_flag_help_option(command.get_help_option), command)
    for sub in getattr(command, "commands", {}).values():
        _tidy(sub)


def _flag_help_option(get_help_option):
    """--help as a flag without a `<bool>` placeholder."""

    def wrapped(self, ctx):
        option = get_help_option(ctx)
        if option is not None:
            option.metavar = ""
        return option

    return wrapped


def _usage_error(exc) -> int:
    """A click usage error in the tool's own style: `error: …`, then the usage line and where the
    help is."""
    ctx = getattr(exc, "ctx", None)
    if type(exc).__name__ == "BadParameter":
        hint = exc.param_hint
        if hint is None and getattr(exc, "param", None) is not None:
            try:
                hint = exc.param.get_error_hint(ctx)
            except TypeError:  # typer's own parameters take no context
                hint = exc.param.get_error_hint()
        if isinstance(hint, (list, tuple)):
            hint = " / ".join(hint)
        text = exc.message[:1].lower() + exc.message[1:] if exc.message[:2].istitle() else exc.message
        message = f"{str(hint).strip(chr(39))}: {text}" if hint else text
    else:
        message = exc.format_message()
        message = message[:1].lower() + message[1:]
    if not message.strip():  # a bare `mpc-depth`: the help is shown already, and says it all
        return exc.exit_code
    sys.stderr.write(f"error: {message.rstrip('.')}\n")
    if ctx is not None:
        usage = ctx.get_usage().strip()
        usage = usage[:1].lower() + usage[1:] if usage.startswith("Usage") else usage
        sys.stderr.write(f"{usage}  (see {ctx.command_path} --help)\n")
    return exc.exit_code


def _empty_argument(args: list[str]) -> str | None:
    """The message for the first empty argument of `args`, or None. Click turns an empty path into
    `.`, so `--out ""` would write into the current folder: no option or argument takes ''."""
    for i, arg in enumerate(args):
        if arg.startswith("--") and arg.endswith("=") and len(arg) > 3:
            return f"an empty value for {arg[:-1]}: give one{_folder_hint(arg[:-1])}"
        if arg == "":
            after = args[i - 1] if i and args[i - 1].startswith("-") else None
            where = f"value for {after}" if after else f"argument (number {i + 1} after mpc-depth)"
            return f"an empty {where}: give one{_folder_hint(after)}"
    return None


PATH_OPTIONS = ("--out", "-o")  # the options that name a folder (the arguments name files and folders)


def _folder_hint(option: str | None) -> str:
    """The hint for an empty path (an argument, or an option of PATH_OPTIONS); none for another option."""
    return " ('.' names the current folder)" if option is None or option in PATH_OPTIONS else ""


def main(argv: list[str] | None = None) -> None:
    """Entry point: map the library's errors onto exit codes, never a traceback for bad input."""
    import signal

    signal.signal(signal.SIGTERM, _terminate)
    empty = _empty_argument(sys.argv[1:] if argv is None else list(argv))
    if empty:
        sys.stderr.write(f"error: {empty}\n")
        sys.exit(EXIT_BAD_INPUT)
    command = typer.main.get_command(app)
    _tidy(command)
    try:
        code = command.main(args=argv, prog_name="mpc-depth", standalone_mode=False)  # returns typer.Exit's code
        if code == EXIT_INTERRUPTED and not INTERRUPT_REPORTED:  # typer turns Ctrl-C (and our SIGTERM) into 130
            sys.stderr.write("interrupted; files already written are complete (any other was not written)\n")
        sys.exit(code or 0)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except KeyboardInterrupt:
        sys.stderr.write("interrupted; files already written are complete\n")
        sys.exit(EXIT_INTERRUPTED)
    except MpcDepthError as exc:  # each error's exit code is in mpc_depth/errors.py
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(exc.exit_code)
    except MemoryError:
        sys.stderr.write(
            "error: out of memory: the problem is too large for this machine (fewer cells, "
            "samples or a shorter horizon)\n"
        )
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
        if hasattr(exc, "format_message") and isinstance(getattr(exc, "exit_code", None), int):
            sys.exit(_usage_error(exc))
        raise


# the commands register themselves on `app`, in this order (the order of the help's list)
# isort: off
from mpc_depth.cli import run as _run  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import solvers as _solvers  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import plot as _plot  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import sweep as _sweep  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import stability as _stability  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import reproduce as _reproduce  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import tune as _tune  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import init as _init  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import frontier as _frontier  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import vehicles as _vehicles  # noqa: E402,F401  # registers its commands, after `app`
from mpc_depth.cli import export as _export  # noqa: E402,F401  # registers its commands, after `app`
# isort: on
