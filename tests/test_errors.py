"""One error hierarchy: every class in mpc_depth.errors, each with its exit code, each raised for what
its name says."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import PAPER

import mpc_depth.errors as errors

PACKAGE = Path(errors.__file__).parent
CLASSES = [c for c in vars(errors).values() if isinstance(c, type) and issubclass(c, errors.MpcDepthError)]


def test_every_exception_class_lives_in_errors():
    """No module but errors.py defines an exception class."""
    elsewhere = []
    for path in PACKAGE.rglob("*.py"):
        if path.name == "errors.py" and path.parent == PACKAGE:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef) and any(
                getattr(b, "id", getattr(b, "attr", "")).endswith(("Error", "Exception")) for b in node.bases
            ):
                elsewhere.append(f"{path.relative_to(PACKAGE)}:{node.name}")
    assert elsewhere == []


def test_each_class_has_one_exit_code_and_says_what_it_is():
    codes = {errors.EXIT_CHECK_FAILED, errors.EXIT_BAD_INPUT, errors.EXIT_SOLVER_FAILED}
    for cls in CLASSES:
        assert cls.exit_code in codes, cls
        assert cls.__doc__ and cls.__module__ == "mpc_depth.errors", cls
    assert errors.ScenarioError.exit_code == errors.EXIT_BAD_INPUT
    assert errors.DivergedError.exit_code == errors.IncompleteResultError.exit_code == errors.EXIT_CHECK_FAILED
    assert errors.SolverFailedError.exit_code == errors.EXIT_SOLVER_FAILED


def test_a_back_end_without_cones_is_a_capability_error_not_a_missing_package():
    from mpc_depth.control.solvers import make_conic_backend

    with pytest.raises(errors.BackendCapabilityError, match="cannot pose the electrical cost's power cones") as exc:
        make_conic_backend("daqp")
    assert not isinstance(exc.value, errors.SolverNotInstalledError)


def test_an_unknown_back_end_is_named_as_unknown():
    from mpc_depth.control.solvers import make_backend

    with pytest.raises(errors.UnknownBackendError, match="unknown back-end 'gurobi'; known: closed, osqp"):
        make_backend("gurobi")


def test_a_missing_dask_is_an_optional_dependency_error():
    code = (
        "import sys; sys.modules['dask'] = sys.modules['dask.distributed'] = None\n"
        "from mpc_depth.errors import OptionalDependencyError\n"
        "from mpc_depth.studies.sweep.executors import _execute_dask\n"
        "try:\n"
        "    _execute_dask(None, [], None, 'tcp://127.0.0.1:1', 1, False)\n"
        "except OptionalDependencyError as exc:\n"
        "    print(type(exc).__name__, exc.exit_code, exc)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.stdout.startswith("OptionalDependencyError 2 --scheduler needs dask.distributed"), res.stderr


def test_an_existing_sweep_csv_is_an_output_in_the_way(tmp_path):
    import mpc_depth

    grid = {"controller.beta": [0.0]}
    over = [
        "duration=2.0",
        "reference.levels=[[0.0, 1.0]]",
        "metrics.error_window=[0.0, 2.0]",
        "metrics.steady_windows=[]",
    ]
    mpc_depth.sweep(PAPER / "step.yaml", grid=grid, overrides=over, out=tmp_path / "s", plot=False)
    from mpc_depth.studies.sweep import make_sweep, run_sweep

    again = make_sweep(PAPER / "step.yaml", grid, overrides=over)
    with pytest.raises(errors.OutputExistsError, match="sweep.csv exists; pass --resume"):
        run_sweep(again, tmp_path / "s")


def test_a_broken_numba_is_one_error_line_not_a_traceback(tmp_path):
    """numba is a dependency: when it cannot be imported, the batch path says so (exit 2)."""
    stub = tmp_path / "stub" / "numba"
    stub.mkdir(parents=True)
    (stub / "__init__.py").write_text("raise ImportError('numba is broken here')\n")
    over = [
        "duration=2.0",
        "reference.levels=[[0.0, 1.0]]",
        "metrics.error_window=[0.0, 2.0]",
        "metrics.steady_windows=[]",
    ]
    args = [a for o in over for a in ("--set", o)]
    exe = Path(sys.executable).parent / "mpc-depth"
    res = subprocess.run(
        [
            str(exe),
            "sweep",
            str(PAPER / "step.yaml"),
            "--grid",
            "controller.beta=0,1e-4",
            *args,
            "--out",
            str(tmp_path / "s"),
            "--no-plot",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(tmp_path / "stub")},
    )
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    assert "error: the batch path needs numba, which cannot be imported (numba is broken here)" in res.stderr
