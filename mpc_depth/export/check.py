"""`--check`: the exported C compiled with the system C compiler, loaded through ctypes, and run in
the scenario's closed loop in place of the Python controller, on the Python plant with the same
noise, against the Python controller's own closed loop.

The C loop (`c_loop`) is simulate.run_loop's sample with the C in the controller's place: runaway
check, measure (the same noise sample), the C step on the measured depth (and the state, for
`state: true`) and the reference, plant step. The Python loop is simulate.run_loop itself, with
EnergyMPC for the closed form and spec.KernelController (the kernel's box_qp) for the box QP.

Timing: a check harness (`HARNESS`, compiled with the export but not part of it) times each C step
with clock_gettime, and replays the loop's recorded inputs through the C step in one call; the
compiled batch kernel's pieces replay the same inputs (replay.py), so that the ratio of the two
per-step costs compares the same QPs on the same machine in the same run.
"""

from __future__ import annotations

import ctypes
import os
import shlex
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mpc_depth.errors import OptionalDependencyError
from mpc_depth.export.emit import C_FLAGS
from mpc_depth.export.spec import ControllerSpec, KernelController

COMPILER_HINT = (
    "install one (Debian/Ubuntu: sudo apt-get install gcc; Fedora: sudo dnf install gcc; macOS: "
    "xcode-select --install), or name it with CC=/path/to/cc; or export without --check"
)
DOUBLE_TOL = 1e-12  # N: the largest |u_C - u_Python| the double-precision check accepts
FLOAT_RTOL = 1e-3  # the largest relative change of the run's energy and mean error in float
TIMING_REPEATS = 3  # replays of the recorded loop per implementation: the median is reported


def find_compiler() -> str:
    """The C compiler: $CC, else cc, gcc or clang on PATH; OptionalDependencyError (exit 2) with how
    to install one when there is none."""
    named = os.environ.get("CC", "").strip()
    if named:  # CC may carry options ("gcc -m32"): the program is its first word
        words = shlex.split(named)
        path = shutil.which(words[0]) if words else None
        if path:
            return shlex.join([path, *words[1:]])
    else:
        for name in ("cc", "gcc", "clang"):
            path = shutil.which(name)
            if path:
                return shlex.join([path])
    where = f"CC={named!r} is not a program on PATH" if named else "none of cc, gcc, clang is on PATH"
    raise OptionalDependencyError(f"--check needs a C compiler, and {where}: {COMPILER_HINT}")


def harness(spec: ControllerSpec) -> str:
    """check.c: per-step timing and a replay of recorded inputs, around the exported step."""
    p = spec.prefix
    P = p.upper()
    return f"""#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <time.h>

#include "{p}.h"

static int64_t now_ns(void)
{{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}}

size_t check_workspace_size(void) {{ return sizeof({p}_workspace); }}
void check_init(void *ws) {{ {p}_init(({p}_workspace *)ws); }}

int64_t check_step(void *ws, const {p}_real *y, const {p}_real *r, {p}_real *u, int32_t *status, int32_t *iterations)
{{
    int64_t t0 = now_ns();
    *status = (int32_t){p}_step(({p}_workspace *)ws, y, r, u);
    t0 = now_ns() - t0;
    *iterations = (({p}_workspace *)ws)->iterations;
    return t0;
}}

int64_t check_replay(void *ws, int32_t n, const {p}_real *y, const {p}_real *r, {p}_real *u)
{{
    int32_t k;
    int64_t t0;
    {p}_init(({p}_workspace *)ws);
    t0 = now_ns();
    for (k = 0; k < n; ++k) {{
        {p}_step(({p}_workspace *)ws, y + (size_t)k * {P}_N_MEASURED, r + (size_t)k * {P}_N_REFERENCE, u + k);
    }}
    return now_ns() - t0;
}}
"""


@dataclass
class Compiled:
    """The exported C as a loaded library, with its folder (kept while it is loaded)."""

    lib: ctypes.CDLL
    real: Any  # ctypes.c_double or ctypes.c_float
    folder: tempfile.TemporaryDirectory
    workspace: ctypes.Array = field(init=False)

    def __post_init__(self) -> None:
        lib = self.lib
        lib.check_workspace_size.restype = ctypes.c_size_t
        size = lib.check_workspace_size()
        self.workspace = (ctypes.c_double * (size // 8 + 2))()  # 8-byte aligned
        R: Any = ctypes.POINTER(self.real)
        I32 = ctypes.POINTER(ctypes.c_int32)
        lib.check_init.argtypes = [ctypes.c_void_p]
        lib.check_step.argtypes = [ctypes.c_void_p, R, R, R, I32, I32]
        lib.check_step.restype = ctypes.c_int64
        lib.check_replay.argtypes = [ctypes.c_void_p, ctypes.c_int32, R, R, R]
        lib.check_replay.restype = ctypes.c_int64


def compile_export(sources: dict[str, str], spec: ControllerSpec, compiler: str | None = None, flags: str = C_FLAGS):
    """The export's files and the check harness compiled into a shared library in a temporary
    folder, loaded: `Compiled`. A compiler error is a RuntimeError holding its output."""
    compiler = compiler or find_compiler()
    folder = tempfile.TemporaryDirectory(prefix="mpc-depth-export-")
    root = Path(folder.name)
    for name, text in sources.items():
        (root / name).write_text(text, encoding="utf-8")
    (root / "check.c").write_text(harness(spec), encoding="utf-8")
    lib_path = root / f"lib{spec.prefix}_check.so"
    command = [
        *shlex.split(compiler),
        *flags.split(),
        "-fPIC",
        "-shared",
        "-o",
        str(lib_path),
        "check.c",
        f"{spec.prefix}.c",
        "-lm",
    ]
    done = subprocess.run(command, cwd=root, capture_output=True, text=True)
    if done.returncode != 0 or done.stderr.strip():
        folder.cleanup()
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stdout}{done.stderr}")
    try:  # a "compiler" that exits 0 without writing the library (CC=true), or writes something else
        lib = ctypes.CDLL(str(lib_path))
    except OSError as exc:
        made = "wrote no library" if not lib_path.exists() else f"wrote a library the loader refuses ({exc})"
        folder.cleanup()
        raise RuntimeError(f"{' '.join(command)} exited 0 but {made}: is {compiler!r} a C compiler?") from None
    real = ctypes.c_double if spec.precision == "double" else ctypes.c_float
    return Compiled(lib, real, folder)


@dataclass
class LoopRun:
    """One closed loop with the C controller: its inputs (to replay), its inputs and their timing."""

    u: np.ndarray
    z: np.ndarray
    status: np.ndarray  # the C step's status per sample
    iterations: np.ndarray
    step_ns: np.ndarray  # each step's time, ns
    measured: np.ndarray  # samples × N_MEASURED: what the C step got
    reference: np.ndarray  # samples × N_REFERENCE
    diverged: int  # the sample the loop stopped at, −1 for none


def c_loop(compiled: Compiled, spec: ControllerSpec, plant, inputs) -> LoopRun:
    """The closed loop with the C step in the controller's place (the module docstring)."""
    lib, real = compiled.lib, compiled.real
    n = len(inputs.t)
    p = spec.prediction_horizon
    ref = inputs.reference
    noise = inputs.noise
    nm, nr = spec.measured_size, spec.reference_size
    y_buf, r_buf, u_buf = (real * nm)(), (real * nr)(), real()
    status, iters = ctypes.c_int32(), ctypes.c_int32()
    out_u, out_z = np.full(n, np.nan), np.full(n, np.nan)
    out_s, out_i, out_t = np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.int64)
    meas, refs = np.zeros((n, nm)), np.zeros((n, nr))
    dist = inputs.disturbance
    ws = compiled.workspace
    lib.check_init(ws)
    x = plant.initial(inputs.z0, inputs.v0)
    true_state = spec.state == "true"
    diverged = -1
    for k in range(n):
        z = plant.depth(x)
        if not plant.within(x, z, float(ref[k])):
            diverged = k
            break
        y = z + float(noise[k])
        y_buf[0] = y
        if true_state:
            for j in range(spec.n):
                y_buf[1 + j] = x[j]
        if spec.preview:
            for j in range(p):
                r_buf[j] = ref[k + 1 + j]
        else:
            r_buf[0] = ref[k]
        out_t[k] = lib.check_step(ws, y_buf, r_buf, ctypes.byref(u_buf), ctypes.byref(status), ctypes.byref(iters))
        u = float(u_buf.value)
        meas[k] = y_buf[:]
        refs[k] = r_buf[:]
        out_u[k], out_z[k], out_s[k], out_i[k] = u, z, status.value, iters.value
        x = (
            plant.advance(x, u)
            if dist is None
            else plant.advance_forced(x, u, dist.forces[k].tolist(), float(dist.current[k]))
        )
    return LoopRun(out_u, out_z, out_s, out_i, out_t, meas, refs, diverged)


def python_loop(spec: ControllerSpec, mpc, plant, inputs):
    """The Python controller's closed loop (simulate.run_loop): EnergyMPC for the closed form, the
    kernel's box QP (KernelController) for the box QP."""
    from mpc_depth.loop.simulate import run_loop

    controller = KernelController(spec, mpc) if spec.exact else mpc
    return run_loop(controller, plant, inputs, spec.variant)  # type: ignore[arg-type]  # EnergyMPC's step interface


def c_replay_seconds(compiled: Compiled, run: LoopRun) -> tuple[float, np.ndarray]:
    """The C's time per step over the recorded inputs (the median of TIMING_REPEATS replays), and
    the inputs replayed (the same moves, or the C is not deterministic)."""
    real = compiled.real
    n = int(np.count_nonzero(~np.isnan(run.u)))
    dtype = np.float64 if real is ctypes.c_double else np.float32
    Y = np.ascontiguousarray(run.measured[:n], dtype=dtype)
    R = np.ascontiguousarray(run.reference[:n], dtype=dtype)
    U = np.zeros(n, dtype=dtype)
    ptr: Any = ctypes.POINTER(real)
    times = []
    for _ in range(TIMING_REPEATS):
        ns = compiled.lib.check_replay(
            compiled.workspace, n, Y.ctypes.data_as(ptr), R.ctypes.data_as(ptr), U.ctypes.data_as(ptr)
        )
        times.append(ns * 1e-9 / max(n, 1))
    compiled.lib.check_init(compiled.workspace)
    return float(np.median(times)), U.astype(float)


@dataclass
class CheckResult:
    """What `--check` measured: the C against the Python controller over the whole closed loop."""

    precision: str
    samples: int
    max_abs_diff: float  # N: max |u_C − u_Python| over every sample
    tolerance: float  # N (double), or the relative tolerance on energy and mean error (float)
    passed: bool
    step_median_us: float  # the C step, timed in the loop (clock_gettime around each call)
    step_p99_us: float
    max_iterations: int  # the most box-QP iterations any step used
    capped_steps: int  # steps that reached the cap
    c_per_step_us: float  # the C's replay of the recorded loop, per step (median of 3)
    kernel_per_step_us: float  # the compiled batch kernel's pieces on the same inputs, per step
    replay_diff: float  # max |u_C − u_kernel| on the replay
    backend_diff: float  # box QP: max |u_C − u| of the closed loop on the variant's back-end (daqp, …), reported
    energy_rel: float  # |ΔΣu²| / Σu², C against Python
    mean_error_rel: float  # |Δ mean |r − z|| / mean |r − z|
    diverged: bool
    problem: str = ""

    @property
    def ratio(self) -> float:
        """The C step's cost over the compiled kernel's, per step."""
        return self.c_per_step_us / self.kernel_per_step_us if self.kernel_per_step_us > 0 else float("nan")


def relative(a: float, b: float) -> float:
    return abs(a - b) / abs(b) if b != 0 else abs(a - b)


def failed(spec: ControllerSpec, problem: str) -> CheckResult:
    """A check that could not run (the C did not compile): every figure NaN."""
    nan = float("nan")
    tol = DOUBLE_TOL if spec.precision == "double" else FLOAT_RTOL
    return CheckResult(spec.precision, 0, nan, tol, False, nan, nan, 0, 0, nan, nan, nan, nan, nan, nan, False, problem)


def check_export(
    spec: ControllerSpec,
    mpc,
    scenario,
    sources: dict[str, str],
    compiler: str | None = None,
    timing: bool = True,
    bound_max: int | None = None,
) -> CheckResult:
    """Compile, load, run both closed loops and compare (the module docstring). `bound_max`, the
    sampled iteration bound, must hold on every step of the C loop."""
    from mpc_depth.loop.simulate import loop_inputs
    from mpc_depth.vehicle.build import plant_from_scenario

    try:
        compiled = compile_export(sources, spec, compiler)
    except RuntimeError as exc:
        return failed(spec, f"the generated C could not be compiled and loaded: {exc}")
    try:
        inputs = loop_inputs(scenario, spec.state, spec.prediction_horizon)
        run = c_loop(compiled, spec, plant_from_scenario(scenario), inputs)
        ref = python_loop(spec, mpc, plant_from_scenario(scenario), inputs)
        figures = compared(spec, scenario, inputs, run, ref)
        backend_diff = float("nan")
        if spec.exact:  # the back-end `run` solves the QP with (the library's answer, not the kernel's)
            from mpc_depth.loop.simulate import run_loop

            own = run_loop(mpc, plant_from_scenario(scenario), inputs, spec.variant)
            backend_diff = float(np.nanmax(np.abs(run.u - own.u))) if len(own.u) else 0.0
        n = len(inputs.t)
        done = run.step_ns[: run.diverged if run.diverged >= 0 else n]
        nan = float("nan")
        c_step = kernel_step = replay_diff = nan
        if timing and done.size:
            from mpc_depth.export.replay import kernel_replay_seconds

            c_step, u_replay = c_replay_seconds(compiled, run)
            kernel_step, u_kernel = kernel_replay_seconds(spec, run)
            if spec.precision == "double":  # the replays give the loop's moves, or the timing is of other QPs
                replay_diff = max(float(np.max(np.abs(u - run.u[: len(u)]))) for u in (u_replay, u_kernel))
        most = int(run.iterations.max()) if n else 0
        problems = [figures.pop("problem")] if figures["problem"] else []
        if bound_max is not None and most > bound_max:
            problems.append(f"a step used {most} iterations, past the sampled bound {bound_max}")
        return CheckResult(
            precision=spec.precision,
            samples=n,
            passed=not problems,
            step_median_us=float(np.median(done)) * 1e-3 if done.size else nan,
            step_p99_us=float(np.percentile(done, 99)) * 1e-3 if done.size else nan,
            max_iterations=most,
            capped_steps=int(np.count_nonzero(run.status == 1)),
            c_per_step_us=c_step * 1e6,
            kernel_per_step_us=kernel_step * 1e6,
            replay_diff=replay_diff,
            backend_diff=backend_diff,
            problem="; ".join(problems),
            **{k: v for k, v in figures.items() if k != "problem"},
        )
    finally:
        compiled.folder.cleanup()


def compared(spec: ControllerSpec, scenario, inputs, run: LoopRun, ref) -> dict:
    """The C loop against the Python loop: max |Δu|, the relative change of the energy (Σu², eq. 28)
    and of the mean |r − z| over the error window, the tolerance, and what failed ('' for nothing)."""
    from mpc_depth.analysis.metrics import abs_error_stats, energy, window_mask

    n = len(inputs.t)
    diff = np.abs(run.u - ref.u)
    diff[np.isnan(run.u) & np.isnan(ref.u)] = 0.0
    max_diff = float(np.max(diff)) if n else 0.0  # NaN when one loop diverged and the other did not
    mask = window_mask(inputs.t, [scenario.error_window])
    e_c = float(abs_error_stats(inputs.reference[:n] - run.z, mask)[0])
    e_py = float(abs_error_stats(inputs.reference[:n] - ref.z, mask)[0])
    energy_rel = relative(float(energy(run.u)), float(energy(ref.u)))
    error_rel = relative(e_c, e_py)
    diverged = run.diverged >= 0 or ref.diverged_at is not None
    problems = []
    if spec.precision == "double":
        tol = DOUBLE_TOL
        if not max_diff <= tol:
            problems.append(f"max |u_C − u_Python| = {max_diff:.3g} N > {tol:g} N")
    else:
        tol = FLOAT_RTOL
        if not (energy_rel < tol and error_rel < tol):
            problems.append(
                f"energy changes by {energy_rel:.3g}, mean error by {error_rel:.3g} (relative; at most {tol:g})"
            )
    if diverged:
        problems.append("a closed loop diverged")
    return {
        "max_abs_diff": max_diff,
        "tolerance": tol,
        "energy_rel": energy_rel,
        "mean_error_rel": error_rel,
        "diverged": diverged,
        "problem": "; ".join(problems),
    }
