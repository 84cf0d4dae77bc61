"""The package's own error types: one base, a few one-liners that subclass builtins."""


class MpcDepthError(Exception):
    """Base class of every error raised on purpose by mpc-depth."""


class ScenarioError(MpcDepthError, ValueError):
    """A scenario or sweep file is missing, malformed or invalid; the message names file and field."""


class SolverNotInstalledError(MpcDepthError, ImportError):
    """A QP back-end was asked for whose package is not installed; the message gives the install hint."""


class SolverFailedError(MpcDepthError, RuntimeError):
    """A QP solve failed and the failure policy is `raise`; the message names the step and the status."""


class OutputError(MpcDepthError, OSError):
    """An output folder or file cannot be written (permissions, a full disk, a path that is a file);
    the message names the path."""

    @classmethod
    def cannot_write(cls, path, exc: OSError) -> "OutputError":
        """`cannot write PATH: why`, from the OSError that stopped the write (raise it `from None`)."""
        return cls(f"cannot write {path}: {exc.strerror or exc}")


class OutputExistsError(OutputError, FileExistsError):
    """An output folder exists already and overwriting was not asked for."""


class OutputBusyError(OutputError):
    """Another mpc-depth command is writing into the same output folder."""


class DivergedError(MpcDepthError, ArithmeticError):
    """A closed loop left the runaway bounds or reached a non-finite state."""


class IncompleteResultError(MpcDepthError, RuntimeError):
    """A result is missing part of what it should hold (a sweep with fewer rows than cells × seeds)."""


class SolverOptionError(MpcDepthError, ValueError):
    """A solver option is unknown to its back-end or has a value the back-end refuses."""


class WorkerLostError(MpcDepthError, RuntimeError):
    """A sweep worker process died (killed, or out of memory); finished rows are kept for --resume."""


class ProblemTooLargeError(MpcDepthError, ValueError):
    """A problem (samples, horizons, grid cells) far beyond this machine; the message gives the estimate."""


class OptionalDependencyError(SolverNotInstalledError):
    """An optional package a feature needs is not installed; the message gives the install line."""


class RunFolderError(MpcDepthError, ValueError):
    """A file of a run folder (trajectory.csv, run.json) is not what mpc-depth writes; the message names it."""


class PlotUnavailableError(MpcDepthError, ImportError):
    """Plotting was asked for but matplotlib is not installed; the message gives the install hint."""
