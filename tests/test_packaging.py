"""Packaging: the configs ship inside the package, `mpc-depth init` copies them, `python -m mpc_depth`
runs; and (slow) a wheel installed into a fresh venv outside the repository runs the README's first
commands in an empty folder."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import ROOT
from test_cli import cli


def repo_configs() -> dict[str, bytes]:
    root = ROOT / "configs"
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_shipped_configs_are_the_repository_configs():
    from mpc_depth.output.shipped import configs_dir, shipped_files

    shipped = {str(f): (configs_dir() / f).read_bytes() for f in shipped_files()}
    assert shipped == repo_configs()
    assert "paper/step.yaml" in shipped and "sweeps/alpha_beta.yaml" in shipped


def test_init_copies_the_configs_and_they_run_there(tmp_path):
    res = cli("init", tmp_path / "D", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    copied = {
        str(p.relative_to(tmp_path / "D")): p.read_bytes() for p in sorted((tmp_path / "D").rglob("*")) if p.is_file()
    }
    assert copied == repo_configs()
    again = cli("init", tmp_path / "D", cwd=tmp_path)
    assert again.returncode == 2 and "--force" in again.stderr
    assert cli("init", tmp_path / "D", "--force", cwd=tmp_path).returncode == 0
    assert cli("validate", "D/sweeps/../paper/sine.yaml", cwd=tmp_path).returncode == 0


@pytest.mark.parametrize("in_the_way", ["paper/step.yaml/", "sweeps"])
def test_init_refuses_a_tree_in_the_way_before_writing_anything(tmp_path, in_the_way):
    # a folder where a config file goes, or a file where a config folder goes: even with --force,
    # init names it and writes nothing (it used to copy part of the tree, then fail)
    dest = tmp_path / "D"
    if in_the_way.endswith("/"):
        (dest / in_the_way).mkdir(parents=True)
    else:
        dest.mkdir()
        (dest / in_the_way).write_text("")
    res = cli("init", dest, "--force", cwd=tmp_path)
    assert res.returncode == 2 and "in the way" in res.stderr and str(dest / in_the_way.rstrip("/")) in res.stderr
    assert not [p for p in dest.rglob("*") if p.is_file() and p.name != "sweeps"]


def test_python_dash_m():
    from mpc_depth import __version__

    res = subprocess.run([sys.executable, "-m", "mpc_depth", "--version"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and res.stdout.strip() == f"mpc-depth {__version__}"


def test_license_and_changelog():
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert "## [Unreleased]" in (ROOT / "CHANGELOG.md").read_text()


@pytest.mark.slow
def test_wheel_in_a_fresh_venv_outside_the_repository(tmp_path):
    """pip wheel . ; a new venv in a temporary folder; the acceptance commands in an empty folder."""
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(ROOT)],
        check=True,
        timeout=600,
        capture_output=True,
    )
    (wheel,) = dist.glob("mpc_depth-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "mpc_depth/configs/paper/step.yaml" in names and "mpc_depth/data/paper.yaml" in names
    assert any(n.endswith("licenses/LICENSE") for n in names)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "-q", str(wheel)], check=True, timeout=1200, capture_output=True
    )
    work = tmp_path / "work"
    work.mkdir()
    tool = str(venv / "bin" / "mpc-depth")

    def run(*args):
        res = subprocess.run([*args], capture_output=True, text=True, cwd=work, timeout=900)
        assert res.returncode == 0, (args, res.stdout, res.stderr)
        return res

    run(tool, "init", "D")
    run(tool, "run", "D/paper/step.yaml", "--out", "R")
    assert (work / "R" / "metrics.csv").is_file()
    run(tool, "reproduce", "--seeds", "1", "--out", "R2")
    assert (work / "R2" / "tables.md").is_file()
    assert run(str(python), "-m", "mpc_depth", "--version").stdout.startswith("mpc-depth ")
    code = "import mpc_depth; print(mpc_depth.run(mpc_depth.paper_scenario('step')).rows[1]['controller'])"
    assert run(str(python), "-c", code).stdout.strip() == "energy"
    assert not Path(python).resolve().is_relative_to(ROOT)


def test_importing_the_package_and_its_command_line_loads_no_solver_nor_scipy():
    # the package's docstring promises a quick import: `mpc-depth --help` should not pay for the QP
    # back-ends, numba, matplotlib or scipy.linalg (each is imported when first used)
    code = (
        "import sys, mpc_depth, mpc_depth.cli; heavy = ('scipy', 'osqp', 'clarabel', 'daqp', 'qpsolvers', "
        "'numba', 'matplotlib', 'scs', 'cvxpy'); print(sorted(m for m in heavy if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stdout
