"""`osqp`: OSQP, set up once, q and bounds updated per step, warm-started.

OSQP's default tolerance (1e-3) is far too loose on this ill-conditioned Hessian (condition
number 3e3-1.6e4): its first move can be 1.4 N off. The defaults below make it agree with the
exact back-ends to 1e-6 N; solution polishing recovers the exact active set.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import time
from typing import Any

import numpy as np

from mpc_depth.control.qp import EnergyQP
from mpc_depth.control.solvers.base import Solution, merge_options

DEFAULTS = {
    # 1e-9 still leaves the first move up to 2.6e-6 N off on the conventional (β = 0) problem
    "eps_abs": 1e-12,
    "eps_rel": 1e-12,
    "max_iter": 200000,
    "polishing": True,
    "polish_refine_iter": 10,
    "verbose": False,
    "warm_starting": True,
}


class _Discard:
    """A stand-in for sys.stdout during a solve: OSQP 1.x prints "Polishing not needed ..." through
    Python's stdout on every solve without an active set, whatever `verbose` says (osqp issue #785)."""

    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        pass


DISCARD = _Discard()


@contextlib.contextmanager
def _c_output(into: list[str]):
    """What the solver prints inside the block, appended to `into` (not shown): OSQP's C code
    prints through Python's sys.stdout or, in some builds, on file descriptor 1."""
    import io

    text, stdout = io.StringIO(), sys.stdout
    try:
        stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):  # no fd 1 to redirect: only sys.stdout captured
        saved = -1
    with tempfile.TemporaryFile() as tmp:
        if saved >= 0:
            os.dup2(tmp.fileno(), 1)
        sys.stdout = text
        try:
            yield
        finally:
            sys.stdout = stdout
            _flush_c_stdio()  # printf's buffer, when fd 1 is not a terminal
            if saved >= 0:
                os.dup2(saved, 1)
                os.close(saved)
            tmp.seek(0)
            into.append(text.getvalue() + tmp.read().decode("utf-8", "replace"))


def _flush_c_stdio() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # no C library to ask (not on this platform)
        pass


def _check_types(ext, options: dict[str, Any]) -> None:
    """Each option set alone on a fresh OSQPSettings: a value of the wrong type is one line naming
    the option, the value and the type the setting takes (pybind's TypeError prints the binding's
    signature instead)."""
    from mpc_depth.errors import SolverOptionError

    settings = ext.OSQPSettings()
    ext.osqp_set_default_settings(settings)
    for key, value in options.items():
        try:
            setattr(settings, key, value)
        except (TypeError, ValueError, OverflowError):
            default = getattr(settings, key, None)
            if isinstance(default, bool) or (isinstance(default, int) and key in _FLAGS):
                expected = "true or false"
            elif isinstance(default, int):
                expected = "a whole number" + (f" of at most {_INT_MAX:,} (a C int)" if isinstance(value, int) else "")
            elif isinstance(default, float):
                expected = "a number"
            else:
                expected = f"a {type(default).__name__}"
            raise SolverOptionError(
                f"controller.solver_options: osqp option {key}={value!r} ({type(value).__name__}): expected {expected}"
            ) from None


_INT_MAX = 2**31 - 1  # OSQPInt: 4 bytes in the builtin algebra
# the OSQP settings that are on/off switches (C ints)
_FLAGS = {
    "adaptive_rho",
    "check_dualgap",
    "check_termination",
    "polishing",
    "rho_is_vec",
    "scaled_termination",
    "verbose",
    "warm_starting",
}


class OSQPBackend:
    name = "osqp"
    exact = True

    def __init__(self, options: dict | None = None) -> None:
        self._options = dict(options or {})  # the user's, named when OSQP refuses them
        self._settings = merge_options(self.name, DEFAULTS, self._options, allowed=None)
        self._solver: Any = None  # the library's solver object, made by setup()

    def setup(self, qp: EnergyQP) -> None:
        import osqp
        import scipy.sparse as sp

        from mpc_depth.errors import SolverOptionError

        settings_cls = getattr(getattr(osqp, "ext_builtin", None), "OSQPSettings", None)
        if settings_cls is not None:
            allowed = {k for k in vars(settings_cls) if not k.startswith("_")}
            unknown = sorted(set(self._settings) - allowed)
            if unknown:
                raise SolverOptionError(
                    f"controller.solver_options: unknown osqp option(s) {', '.join(map(repr, unknown))}; "
                    f"allowed: {', '.join(sorted(allowed))}"
                )
            _check_types(osqp.ext_builtin, self._settings)
        m = qp.n_vars
        lower, upper = qp.bounds(0.0)
        self._solver = osqp.OSQP()
        printed: list[str] = []
        try:
            with _c_output(printed):  # OSQP's C code prints why it refuses a setting, on fd 1
                self._solver.setup(
                    sp.csc_matrix(np.triu(qp.H)), np.zeros(m), sp.csc_matrix(qp.A), lower, upper, **self._settings
                )
        except Exception as exc:  # osqp raises its own OSQPException (a data or settings error code)
            first = " ".join(str(exc).split("Invoked with")[0].split())  # pybind's argument dump left out
            why = [line.split(":", 1)[-1].strip() for line in "".join(printed).splitlines() if "ERROR" in line]
            raise SolverOptionError(
                f"controller.solver_options: osqp refused its options {self._options or self._settings} "
                f"({type(exc).__name__}: {first or 'no detail'}{': ' + why[0] if why else ''}); see the osqp settings"
            ) from None
        if printed and printed[0]:  # verbose: the set-up's banner, as OSQP would have printed it
            sys.stdout.write(printed[0])
        self._solved = {osqp.SolverStatus.OSQP_SOLVED}
        self._sigint = osqp.SolverStatus.OSQP_SIGINT

    def solve(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Solution:
        s = self._solver
        stdout = sys.stdout
        sys.stdout = DISCARD
        try:
            t0 = time.perf_counter()
            s.update(q=q, l=lower, u=upper)
            res = s.solve(raise_error=False)
            dt = time.perf_counter() - t0
        finally:
            sys.stdout = stdout
        info = res.info
        if info.status_val == int(self._sigint):  # OSQP caught Ctrl-C itself: pass it on, not a failed solve
            raise KeyboardInterrupt
        ok = info.status_val in {int(v) for v in self._solved} and np.all(np.isfinite(res.x))
        return Solution(
            x=np.array(res.x) if ok else None,
            ok=bool(ok),
            status=str(info.status),
            iterations=int(info.iter),
            solve_time=dt,
        )
