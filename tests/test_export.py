"""mpc-depth export: the controller as C, checked against the Python controller.

The C repeats the kernel's arithmetic (the first move of eq. 23, the state increment, the box QP's
active-set method) statement for statement, so in double precision the closed loop with the C in
place of the Python controller gives the same input at every sample, to 1e-12 N (tighter than
LinearMPC.jl's 1e-9 over 100 steps): the whole run, 2,400 samples on the paper's scenarios.
Each export is compiled once per module (fixtures); the whole-loop checks of every shipped config
are marked slow.
"""

from __future__ import annotations

import ctypes
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mpc_depth
from mpc_depth.config import load_scenario
from mpc_depth.errors import ArgumentError, OptionalDependencyError, OutputExistsError
from mpc_depth.export import build_export
from mpc_depth.export.bound import default_cap
from mpc_depth.export.check import (
    C_FLAGS,
    DOUBLE_TOL,
    FLOAT_RTOL,
    check_export,
    compile_export,
    find_compiler,
    python_loop,
)
from mpc_depth.vehicle.build import plant_from_scenario

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper"
VEHICLES = ROOT / "configs" / "vehicles"
STEP = PAPER / "step.yaml"
ROV = VEHICLES / "bluerov2-heavy_step.yaml"
QP = ["controller.solver=daqp"]


def have_compiler() -> bool:
    try:
        find_compiler()
    except OptionalDependencyError:
        return False
    return True


needs_cc = pytest.mark.skipif(not have_compiler(), reason="no C compiler")


@pytest.fixture(scope="module")
def step_qp():
    """The paper's step, energy-aware variant, on the exact box QP (daqp): built once."""
    sc = load_scenario(STEP, QP)
    return sc, build_export(sc)


@pytest.fixture(scope="module")
def step_qp_lib(step_qp):
    if not have_compiler():
        pytest.skip("no C compiler")
    sc, ex = step_qp
    compiled = compile_export(ex.files, ex.spec)
    yield compiled
    compiled.folder.cleanup()


# ---------------------------------------------------------------------------------------------
# the generated code


def generated(ex) -> dict[str, str]:
    """The controller's own files (not the example)."""
    return {k: v for k, v in ex.files.items() if k.endswith((".c", ".h")) and k != "main.c"}


@pytest.mark.parametrize("sets", [[], QP, [*QP, "controller.state=kalman"], ["controller.reference_preview=true", *QP]])
def test_no_heap_no_io_no_mutable_globals(sets):
    """The controller's C uses no heap, no I/O and only <math.h>, <stddef.h>, <stdint.h> (and its
    own header); every file-scope variable is `static const`."""
    ex = build_export(load_scenario(STEP, sets), bound_seeds=1)
    forbidden = re.compile(
        r"\b(malloc|calloc|realloc|free|alloca|printf|fprintf|puts|putchar|fopen|fwrite|fread|FILE|exit)\b"
    )
    for name, text in generated(ex).items():
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)  # comments may name anything
        assert not forbidden.findall(code), name
        includes = set(re.findall(r"#include [<\"]([^>\"]+)[>\"]", code))
        assert includes <= {"math.h", "stddef.h", "stdint.h", f"{ex.spec.prefix}.h"}, (name, includes)
        for line in code.splitlines():
            if line.startswith("static ") and "(" not in line:
                assert line.startswith("static const "), (name, line)
    assert "printf" in ex.files["main.c"]  # the example prints; it is not the controller


def test_constant_data_are_the_controllers_numbers(step_qp):
    """The C's gains and plan form are the Python controller's doubles, printed to round trip."""
    _, ex = step_qp
    text = ex.files["depth_mpc.c"]
    gain = re.search(r"GAIN\[\d+\] = \{(.*?)\};", text, re.S).group(1)
    assert [float(v) for v in gain.replace("\n", " ").split(",")] == list(ex.spec.gains)
    G = re.search(r"PLAN_G\[\d+\] = \{(.*?)\};", text, re.S).group(1)
    assert np.array_equal(np.array([float(v) for v in G.split(",")]), ex.spec.plan_hessian.ravel())


@needs_cc
def test_example_clean_under_sanitizers(tmp_path, step_qp):
    """main.c and the controller compile with no warning under the strict flags and run clean under
    AddressSanitizer and UndefinedBehaviorSanitizer (a step that drives the box QP)."""
    cases = ((QP, "double"), ([*QP, "controller.state=kalman"], "float"), (["controller.state=measured"], "double"))
    for i, (sets, prec) in enumerate(cases):
        ex = build_export(load_scenario(STEP, sets), precision=prec, bound_seeds=1) if i else step_qp[1]
        folder = tmp_path / str(i)
        folder.mkdir()
        for name, text in ex.files.items():
            (folder / name).write_text(text)
        flags = [*C_FLAGS.split(), "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
        built = subprocess.run(
            [*shlex.split(find_compiler()), *flags, "-o", "example", "main.c", "depth_mpc.c", "-lm"],
            cwd=folder,
            capture_output=True,
            text=True,
        )
        assert built.returncode == 0 and not built.stderr, built.stderr
        run = subprocess.run(["./example"], cwd=folder, capture_output=True, text=True, timeout=60)
        assert run.returncode == 0, run.stderr
        assert "runtime error" not in run.stderr and "Sanitizer" not in run.stderr
        rows = [line.split(",") for line in run.stdout.splitlines()[1:]]
        assert len(rows) == 600
        if ex.spec.exact:
            assert max(int(r[5]) for r in rows) > 0  # the box QP ran


@needs_cc
def test_makefile_builds(tmp_path, step_qp):
    _, ex = step_qp
    for name, text in ex.files.items():
        (tmp_path / name).write_text(text)
    done = subprocess.run(["make", "-s", f"CC={find_compiler()}"], cwd=tmp_path, capture_output=True, text=True)
    if done.returncode != 0 and "make: not found" in done.stderr:
        pytest.skip("no make")
    assert done.returncode == 0 and (tmp_path / "example").exists(), done.stderr


@needs_cc
def test_cmake_builds(tmp_path, step_qp):
    import shutil

    if shutil.which("cmake") is None:
        pytest.skip("no cmake")
    _, ex = step_qp
    src = tmp_path / "src"
    src.mkdir()
    for name, text in ex.files.items():
        (src / name).write_text(text)
    env = {**os.environ, "CC": find_compiler()}
    for command in (
        ["cmake", "-S", str(src), "-B", str(tmp_path / "build")],
        ["cmake", "--build", str(tmp_path / "build")],
    ):
        done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=300)
        assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "build" / "depth_mpc_example").exists()


# ---------------------------------------------------------------------------------------------
# the closed loop: C against Python


def checked(path, sets=(), **kw):
    sc = load_scenario(path, list(sets))
    ex = build_export(sc, **{k: v for k, v in kw.items() if k in ("precision", "max_iter", "on_cap", "bound_seeds")})
    return ex, check_export(
        ex.spec,
        ex.mpc,
        sc,
        ex.files,
        timing=kw.get("timing", False),
        bound_max=ex.bound.sampled_max if ex.bound else None,
    )


@needs_cc
@pytest.mark.parametrize("sets", [[], QP], ids=["closed", "box-qp"])
def test_paper_step_whole_loop_double(sets):
    """2,400 samples of the paper's step: the same first moves from C as from Python to 1e-12 N,
    with the box active (the step saturates ±16 N)."""
    ex, r = checked(STEP, sets)
    assert r.samples == 2400 and not r.diverged
    assert r.max_abs_diff <= DOUBLE_TOL, r
    assert r.passed
    if ex.spec.exact:
        assert 0 < r.max_iterations <= ex.bound.sampled_max <= ex.spec.max_iter
        assert r.capped_steps == 0


@needs_cc
def test_vehicle_preset_box_active_u_trim():
    """A BlueROV2 Heavy preset (u_trim: auto holds its weight) on the box QP, the box active."""
    sc = load_scenario(ROV, QP)
    ex = build_export(sc)
    ref = python_loop(ex.spec, ex.mpc, plant_from_scenario(sc), _inputs(sc, ex.spec))
    assert ex.spec.u_trim != 0.0 and ref.active.sum() > 0 and ref.iterations.max() > 0
    r = check_export(ex.spec, ex.mpc, sc, ex.files, timing=False)
    assert r.max_abs_diff <= DOUBLE_TOL and r.passed
    assert r.backend_diff < 1e-6  # DAQP's own loop: its tolerance, as compare-solvers allows


def _inputs(sc, spec):
    from mpc_depth.loop.simulate import loop_inputs

    return loop_inputs(sc, spec.state, spec.prediction_horizon)


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize(
    "path",
    sorted(PAPER.glob("*.yaml")) + sorted(VEHICLES.glob("*.yaml")),
    ids=lambda p: p.stem,
)
@pytest.mark.parametrize("solver", ["closed", "daqp"])
def test_every_shipped_config_whole_loop(path, solver):
    ex, r = checked(path, [f"controller.solver={solver}"])
    assert r.max_abs_diff <= DOUBLE_TOL and r.passed, r


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize(
    "sets",
    [
        ["controller.state=model"],
        ["controller.state=measured"],
        ["controller.state=kalman"],
        ["controller.state=kalman", "controller.kalman_disturbance=true"],
        ["controller.reference_preview=true"],
        ["controller.on_failure=hold"],
    ],
    ids=lambda s: ",".join(s),
)
@pytest.mark.parametrize("solver", ["closed", "daqp"])
def test_every_state_source_whole_loop(sets, solver):
    """Every state source, preview and the hold policy, on the closed form and the box QP."""
    ex, r = checked(STEP, [*sets, f"controller.solver={solver}"])
    assert r.max_abs_diff <= DOUBLE_TOL and r.passed, r


@needs_cc
def test_kalman_and_state_space_box_qp():
    """The Kalman filter on the box QP, and a 4-state design model (DSRV, state: model)."""
    for path, sets in ((STEP, ["controller.state=kalman", *QP]), (VEHICLES / "dsrv_step.yaml", QP)):
        ex, r = checked(path, sets, bound_seeds=2)
        assert r.max_abs_diff <= DOUBLE_TOL and r.passed, (path, r)
    assert ex.spec.n == 4


@needs_cc
@pytest.mark.parametrize("on_cap", ["fallback", "hold"])
def test_cap_of_one_iteration(on_cap):
    """With a cap of 1 the box QP stops on the steps that need more, and the C applies the
    documented fallback as the Python controller does (the same moves), returning the cap status."""
    ex, r = checked(STEP, QP, max_iter=1, on_cap=on_cap)
    assert ex.spec.max_iter == 1
    assert r.capped_steps > 0 and r.max_iterations == 1
    assert r.max_abs_diff <= DOUBLE_TOL and r.passed
    assert f"{ex.spec.prefix.upper()}_MAX_ITER 1 " in ex.files["depth_mpc.h"]


@needs_cc
def test_float_effect_on_energy_and_error():
    """Single precision: the run's energy and mean error within 1e-3 relative of double's."""
    ex, r = checked(STEP, QP, precision="float")
    assert "typedef float depth_mpc_real;" in ex.files["depth_mpc.h"]
    assert r.energy_rel < FLOAT_RTOL and r.mean_error_rel < FLOAT_RTOL and r.passed
    assert 0 < r.max_abs_diff < 0.1  # N: float's rounding, not a different controller


@needs_cc
def test_speed_against_the_compiled_kernel():
    """The C step of the box QP costs at most 1.5 × the compiled batch kernel's per step on the same
    QPs (each the median of 3 replays of the loop's inputs; measured in one run)."""
    ex, r = checked(STEP, QP, timing=True)
    assert r.replay_diff == 0.0  # the kernel and the C replay give the loop's moves
    assert r.ratio <= 1.5, (r.c_per_step_us, r.kernel_per_step_us)
    assert r.step_median_us > 0 and r.step_p99_us >= r.step_median_us


@needs_cc
def test_non_finite_input_holds_and_leaves_the_workspace(step_qp, step_qp_lib):
    """A NaN measurement: status NONFINITE_INPUT, u = u(k−1), and the next sample as if it never came."""
    lib, real = step_qp_lib.lib, step_qp_lib.real
    spec = step_qp[1].spec
    size = spec.measured_size
    ws_a = (ctypes.c_double * 4096)()
    ws_b = (ctypes.c_double * 4096)()
    u, st, it = real(), ctypes.c_int32(), ctypes.c_int32()

    def step(ws, y0):
        y = (real * size)(*([y0] + list(spec.x0))[:size])
        r = (real * 1)(1.0)
        lib.check_step(ws, y, r, ctypes.byref(u), ctypes.byref(st), ctypes.byref(it))
        return u.value, st.value

    lib.check_init(ws_a)
    lib.check_init(ws_b)
    first = step(ws_a, 0.01)
    step(ws_b, 0.01)
    held = step(ws_a, float("nan"))
    assert held == (first[0], 2)
    assert step(ws_a, float("inf"))[1] == 2
    assert step(ws_a, 0.02) == step(ws_b, 0.02)


def test_kernel_controller_is_the_batch_kernel():
    """The reference for the box QP (the kernel's pieces one sample at a time) gives the compiled
    batch's moves: the C is checked against the tool's own box QP."""
    from mpc_depth.loop.batch import make_case, run_cases

    sc = load_scenario(STEP, QP)
    ex = build_export(sc, bound_seeds=1)
    ref = python_loop(ex.spec, ex.mpc, plant_from_scenario(sc), _inputs(sc, ex.spec))
    batch = run_cases([make_case(sc, sc.variant(ex.spec.variant))])[0]
    assert np.max(np.abs(ref.u - batch.u)) <= DOUBLE_TOL


# ---------------------------------------------------------------------------------------------
# the iteration bound


def test_iteration_bound(step_qp):
    _, ex = step_qp
    b = ex.bound
    m = ex.spec.plan_size
    assert b.worst_case == (m + 1) * 3**m and b.runs == 20 and b.samples == 20 * 2400
    assert 0 < b.sampled_max <= b.cap == default_cap(m, b.sampled_max) == ex.spec.max_iter
    assert "sampled, not certified" in b.text() and str(b.cap) in ex.files["README.md"]
    readme = ex.files["README.md"]
    assert ex.spec.fingerprint in readme and "ITERATION_LIMIT" in readme


# ---------------------------------------------------------------------------------------------
# refusals: (overrides or arguments, error type, words of the message); nothing is written


REFUSED = [
    ({"variant": "nope"}, ArgumentError, "not a variant"),
    ({"overrides": ["controller.solver=osqp"]}, ArgumentError, "OSQP answers to a tolerance"),
    (
        {"overrides": ["controller.solver=daqp", "controller.solver_options={primal_tol: 1e-6}"]},
        ArgumentError,
        "solver_options",
    ),
    ({"precision": "half"}, ArgumentError, "precision"),
    ({"prefix": "int"}, ArgumentError, "C identifier"),
    ({"prefix": "9lives"}, ArgumentError, "C identifier"),
    ({"prefix": "_reserved"}, ArgumentError, "C identifier"),
    ({"overrides": ["controller.solver=qpsolvers:proxqp"]}, ArgumentError, "qpsolvers back-end"),
    ({"on_cap": "raise"}, ArgumentError, "on_cap"),
    ({"max_iter": 0}, ArgumentError, "max_iter"),
    ({"force": "no"}, ArgumentError, "force"),
    ({"check": "yes"}, ArgumentError, "check"),
]


@pytest.mark.parametrize("kwargs, error, words", REFUSED, ids=[w for _, _, w in REFUSED])
def test_refused(tmp_path, kwargs, error, words):
    out = tmp_path / "out"
    with pytest.raises(error, match=re.escape(words)):
        mpc_depth.export(STEP, out=out, **kwargs)
    assert not out.exists()


def test_qpsolvers_and_electrical_refused(tmp_path):
    from mpc_depth.export.spec import check_exportable

    class Settings:
        cost, gamma, solver, solver_options = "quadratic", 0.0, "qpsolvers:proxqp", {}

    with pytest.raises(ArgumentError, match="qpsolvers back-end"):
        check_exportable("controller", Settings)
    out = tmp_path / "out"
    sets = ["controller.cost=electrical", "controller.gamma=0.001", "controller.solver=clarabel"]
    pytest.importorskip("clarabel")
    with pytest.raises(ArgumentError, match="electrical cannot be exported yet"):
        mpc_depth.export(ROV, overrides=sets, out=out)
    assert not out.exists()


def test_folder_in_the_way(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(OutputExistsError, match="--force"):
        mpc_depth.export(STEP, out=out)
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    done = mpc_depth.export(STEP, out=out, force=True)
    assert sorted(done.written) == sorted(
        p.name for p in out.iterdir() if p.name not in ("keep.txt", ".mpc-depth.lock")
    )


def test_no_compiler_for_check(tmp_path, monkeypatch):
    """--check without a C compiler says how to install one, before anything is written."""
    monkeypatch.setenv("CC", "no-such-cc")
    out = tmp_path / "out"
    with pytest.raises(OptionalDependencyError, match="apt-get install gcc"):
        mpc_depth.export(STEP, out=out, check=True)
    assert not out.exists()


@pytest.mark.parametrize("writes", ["nothing", "junk"])
def test_a_compiler_that_builds_no_library(tmp_path, step_qp, writes):
    """A "compiler" that exits 0 without writing the library (CC=true), or writes a file that is no
    library, is a failed check that says so and names the compiler, not the loader's message on a
    file in a folder that is gone."""
    sc, ex = step_qp
    cc = tmp_path / "fakecc"
    body = 'prev=; for a in "$@"; do [ "$prev" = -o ] && echo junk > "$a"; prev=$a; done' if writes == "junk" else ":"
    cc.write_text(f"#!/bin/sh\n{body}\nexit 0\n")
    cc.chmod(0o755)
    with pytest.raises(
        RuntimeError, match=r"exited 0 but wrote (no library|a library the loader refuses).*a C compiler"
    ):
        compile_export(ex.files, ex.spec, str(cc))
    result = check_export(ex.spec, ex.mpc, sc, ex.files, compiler=str(cc), timing=False)
    assert not result.passed and "could not be compiled and loaded" in result.problem
    assert ("no library" in result.problem) == (writes == "nothing")


# ---------------------------------------------------------------------------------------------
# the command line


@needs_cc
def test_cli_end_to_end(tmp_path):
    out = tmp_path / "c"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mpc_depth",
            "export",
            str(STEP),
            "--set",
            "controller.solver=daqp",
            "--out",
            str(out),
            "--check",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "COLUMNS": "200"},
    )
    assert done.returncode == 0, done.stderr
    assert "check passed" in done.stdout and "Iteration bound (sampled, not certified)" in done.stdout
    assert {p.name for p in out.iterdir()} >= {
        "depth_mpc.h",
        "depth_mpc.c",
        "main.c",
        "Makefile",
        "CMakeLists.txt",
        "README.md",
    }


def test_cli_bad_variant_exits_2(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "mpc_depth", "export", str(STEP), "--variant", "nope", "--out", str(tmp_path / "c")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and "not a variant" in done.stderr
    assert not (tmp_path / "c").exists()


@needs_cc
def test_cli_check_beyond_tolerance_exits_1(tmp_path, monkeypatch, capsys):
    from mpc_depth.cli import main
    from mpc_depth.export import check  # (`import mpc_depth.export.check as …` finds the API's function first)

    monkeypatch.setattr(check, "DOUBLE_TOL", -1.0)  # nothing is that close
    with pytest.raises(SystemExit) as exc:
        main(["export", str(STEP), "--out", str(tmp_path / "c"), "--check"])
    assert exc.value.code == 1
    assert "check failed" in capsys.readouterr().err


def test_docstring_example():
    import doctest
    import importlib

    module = importlib.import_module("mpc_depth.api.export")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.failed == 0 and result.attempted >= 2
