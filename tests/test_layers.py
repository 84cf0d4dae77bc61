"""The layers as a contract (pyproject.toml's [tool.importlinter]): the tree keeps it, and a copy of the
package with one upward import, or one import cycle, breaks it, so the contract can fail."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).parent / "lint-imports"

pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is in the dev extra")


def lint(root: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(LINT), "--no-cache"],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=120,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
    )


def copy_with(tmp_path: Path, module: str, line: str) -> Path:
    shutil.copytree(
        ROOT / "mpc_depth",
        tmp_path / "mpc_depth",
        symlinks=True,
        ignore=shutil.ignore_patterns("__pycache__", "configs"),
    )
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    path = tmp_path / "mpc_depth" / module
    path.write_text(path.read_text() + f"\n{line}\n")
    return tmp_path


CYCLES_BROKEN = "No import cycles, between the layers or inside any package BROKEN"


def test_the_tree_keeps_every_contract():
    res = lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "BROKEN" not in res.stdout and res.stdout.count("KEPT") == 3


def test_an_upward_import_breaks_the_layers(tmp_path):
    res = lint(copy_with(tmp_path, "vehicle/model.py", "from mpc_depth.studies import experiment"))
    assert res.returncode == 1
    assert "mpc_depth.vehicle.model -> mpc_depth.studies.experiment" in res.stdout
    assert CYCLES_BROKEN in res.stdout  # studies imports vehicle: also a cycle


def test_a_cycle_inside_a_package_breaks_the_acyclic_contract(tmp_path):
    res = lint(copy_with(tmp_path, "config/messages.py", "from mpc_depth.config import yamlio"))
    assert res.returncode == 1
    assert CYCLES_BROKEN in res.stdout
    assert ".messages -> .yamlio" in res.stdout


# the compiled loop and its active-set solver stay whole for now: numba compiles them into one loop
# without reference counting, where a step costs about a microsecond; block_loop split into
# per-sample functions timed 25-50 % slower on the closed form (on a loaded machine, to be measured
# quiet), and box_qp's split is not measured yet
LONG_ALLOWED = {"kernel.py:block_loop", "kernel.py:box_qp"}
MAX_BODY_LINES = 60


def function_bodies():
    """(lines of the body after the docstring, 'path:name') of every function of the package."""
    package = ROOT / "mpc_depth"
    for path in package.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                body = node.body
                if len(body) > 1 and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                    body = body[1:]
                yield node.end_lineno - body[0].lineno + 1, f"{path.relative_to(package).as_posix()}:{node.name}"


def test_functions_of_one_job():
    """No function's body (its statements after the docstring) is over 60 lines, but the kernel's two."""
    long = sorted((n, name) for n, name in function_bodies() if n > MAX_BODY_LINES and name not in LONG_ALLOWED)
    assert long == []
    assert {name for _, name in function_bodies()} >= LONG_ALLOWED  # the exceptions still exist
