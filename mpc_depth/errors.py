"""The package's own error types: one base, a few one-liners that subclass builtins."""


class MpcDepthError(Exception):
    """Base class of every error raised on purpose by mpc-depth."""


class ScenarioError(MpcDepthError, ValueError):
    """A scenario or sweep file is missing, malformed or invalid; the message names file and field."""


class SolverNotInstalledError(MpcDepthError, ImportError):
    """A QP back-end was asked for whose package is not installed; the message gives the install hint."""


class SolverFailedError(MpcDepthError, RuntimeError):
    """A QP solve failed and the failure policy is `raise`; the message names the step and the status."""


class OutputExistsError(MpcDepthError, FileExistsError):
    """An output folder exists already and overwriting was not asked for."""


class SolverOptionError(MpcDepthError, ValueError):
    """A solver option is unknown to its back-end or has a value the back-end refuses."""
