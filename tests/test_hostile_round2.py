"""From a hostile pass: options that would be ignored are refused, a joules study of a fin vehicle is
refused, reproduce with nothing to judge exits 1, a Python plant's state that stops being numbers in
the loop is one error naming plant.factory."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, timeout

import mpc_depth
from mpc_depth.errors import ArgumentError, ScenarioError

STEP = ROOT / "configs" / "paper" / "step.yaml"
DSRV = ROOT / "configs" / "vehicles" / "dsrv_step.yaml"
SHORT = ["duration=20", "reference.levels=[[0,1]]", "metrics.error_window=[0,20]", "metrics.steady_windows=[]"]


def test_tune_refuses_an_alpha_grid_without_alpha():
    with pytest.raises(ArgumentError, match="--alphas: the α grid is searched with --alpha only"):
        mpc_depth.tune(STEP, max_error=0.06, alphas=[0.01, 0.02], overrides=SHORT)


@pytest.mark.parametrize("families, grid", [(["beta"], {"gammas": [0.0, 1.0]}), (["alpha"], {"betas": [0.0, 1.0]})])
def test_frontier_refuses_a_grid_no_family_takes(families, grid):
    with pytest.raises(ArgumentError, match="no family of --families"):
        mpc_depth.frontier(STEP, seeds=1, points=3, families=families, overrides=SHORT, **grid)


def test_a_joules_study_of_a_fin_vehicle_is_refused():
    with pytest.raises(ArgumentError, match="fin angle"):
        mpc_depth.frontier(DSRV, seeds=1, points=3, families=["beta"])
    with pytest.raises(ArgumentError, match="--energy-metric energy_j: joules price a thrust"):
        mpc_depth.tune(DSRV, max_error=2.0, energy_metric="energy_j")


def test_a_python_plant_whose_state_stops_being_numbers_is_named(tmp_path):
    (tmp_path / "textplant.py").write_text(
        "class P:\n"
        "    k = 0\n"
        "    def initial_state(self, d, v): return (d, v)\n"
        "    def step(self, x, u, dt, f):\n"
        "        self.k += 1\n"
        "        return ('a', 'b') if self.k > 20 else (x[0] + dt * x[1], x[1] + dt * (u - x[1]) / 10)\n"
        "    def depth(self, x): return x[0]\n"
        "    def design_model(self, ts):\n"
        "        import numpy as np\n"
        "        return np.array([[1, ts], [0, 1 - ts / 10]]), np.array([[0], [ts / 10]]), np.array([[1, 0]])\n"
        "def make(): return P()\n"
    )
    path = tmp_path / "s.yaml"
    path.write_text(
        "name: t\nduration: 5.0\nsample_time: 0.1\nplant: {kind: python, factory: 'textplant:make'}\n"
        "reference: {kind: step, levels: [[0, 1]]}\ncontroller: {u_max: 50.0, state: model}\n"
    )
    with pytest.raises(ScenarioError, match="plant.factory: the plant's step raised ValueError"):
        mpc_depth.run(path)


def run_cli(args: list[str]) -> tuple[int, str, str]:
    entry = shutil.which("mpc-depth", path=str(Path(sys.executable).parent)) or "mpc-depth"
    res = subprocess.run([entry, *args], capture_output=True, text=True, timeout=timeout(300))
    return res.returncode, res.stdout, res.stderr


ALL_FAIL = ["controller.solver=osqp", "controller.solver_options={max_iter: 1, polishing: false}"]


@pytest.mark.parametrize("policy", ["hold", "fallback"])
def test_a_variant_with_no_successful_solve_is_a_failed_run(policy, tmp_path):
    """Every solve failing leaves the failure policy's inputs in the variant's rows: the run is
    written (it is evidence) but `unsolved` names the variant and the command exits 1."""
    overrides = SHORT + ALL_FAIL + [f"controller.on_failure={policy}"]
    result = mpc_depth.run(STEP, overrides=overrides)
    assert [name for name, _ in mpc_depth.api.unsolved(result)] == ["conventional", "energy"]
    samples = len(result.trajectories["energy"].ok)
    assert all(n == samples for _, n in mpc_depth.api.unsolved(result))
    code, out, err = run_cli(
        ["run", str(STEP), "--out", str(tmp_path / "o"), *[a for o in overrides for a in ("--set", o)]]
    )
    assert code == 1
    assert f"every one of its {samples} solves failed" in err and f"on_failure: {policy}" in err
    assert (tmp_path / "o" / "metrics.csv").exists()


def test_a_variant_with_some_successful_solves_is_not_unsolved():
    result = mpc_depth.run(
        STEP, overrides=SHORT + ["controller.solver=osqp", "controller.solver_options={max_iter: 50}"]
    )
    assert all(0 < row["solver_failures"] < len(result.trajectories["energy"].ok) for row in result.rows)
    assert mpc_depth.api.unsolved(result) == []


@pytest.mark.parametrize(
    "args, named",
    [
        (["init", ""], "an empty argument (number 2 after mpc-depth)"),
        (["run", str(STEP), "--out", ""], "an empty value for --out"),
        (["run", str(STEP), "--out="], "an empty value for --out"),
    ],
)
def test_an_empty_path_is_refused_not_the_current_folder(args, named, tmp_path, monkeypatch):
    """Click reads '' as '.', so `--out ""` would write into the current folder."""
    entry = shutil.which("mpc-depth", path=str(Path(sys.executable).parent)) or "mpc-depth"
    res = subprocess.run([entry, *args], capture_output=True, text=True, cwd=tmp_path, timeout=timeout(120))
    assert res.returncode == 2 and named in res.stderr
    assert list(tmp_path.iterdir()) == []


SINE = ROOT / "configs" / "paper" / "sine.yaml"
SINE_SHORT = ["duration=20", "metrics.error_window=[0,20]", "metrics.steady_windows=[]"]


@pytest.mark.parametrize(
    "call, named",
    [
        (lambda out: mpc_depth.run(STEP, overrides=SHORT, out=out, force="no"), "force: expected True or False"),
        (lambda out: mpc_depth.run(STEP, overrides=SHORT, out=out, plot=1), "plot: expected True or False"),
        (
            lambda out: mpc_depth.sweep(SINE, grid={"controller.beta": [0, 1e-4]}, out=out, resume="yes"),
            "resume: expected True or False",
        ),
        (lambda out: mpc_depth.run(STEP, overrides=SHORT, out=""), "out: an empty folder name"),
        (lambda out: mpc_depth.init_configs(""), "dest: an empty folder name"),
        (
            lambda out: mpc_depth.sweep(SINE, grid=[("controller.beta", [0, 1e-4])], overrides=SINE_SHORT),
            "grid: expected a mapping of dotted fields",
        ),
    ],
)
def test_the_librarys_flags_and_folders_are_checked_before_any_work(call, named, tmp_path, monkeypatch):
    """force="no" would count as true and overwrite a folder; '' would be the current folder."""
    monkeypatch.chdir(tmp_path)
    kept = tmp_path / "used"
    kept.mkdir()
    (kept / "notes.txt").write_text("mine")
    with pytest.raises(ArgumentError, match=named):
        call(kept)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["used"]
    assert [p.name for p in kept.iterdir()] == ["notes.txt"]


def test_numpy_counts_are_the_numbers_they_hold():
    import numpy as np

    grid = {"controller.beta": np.array([0.0, 1e-4])}
    plain = mpc_depth.sweep(SINE, grid=grid, seeds=2, root_seed=1, overrides=SINE_SHORT)
    numpy = mpc_depth.sweep(SINE, grid=grid, seeds=np.int64(2), root_seed=np.int32(1), overrides=SINE_SHORT)
    assert [r["energy"] for r in numpy.rows] == [r["energy"] for r in plain.rows]
    listed = mpc_depth.sweep(SINE, grid=grid, seeds=[np.int64(0), np.int64(1)], root_seed=1, overrides=SINE_SHORT)
    assert [r["energy"] for r in listed.rows] == [r["energy"] for r in plain.rows]


def test_run_with_a_plot_and_no_matplotlib_is_refused_before_it_simulates(tmp_path):
    """The run is not simulated and written only to fail at its figure (a rerun would then need
    --force): exit 2 with the hint, the folder not created."""
    import os

    fake = tmp_path / "no-matplotlib" / "matplotlib"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('No module named matplotlib')\n")
    env = {**os.environ, "PYTHONPATH": str(fake.parent)}
    out = tmp_path / "run"
    entry = shutil.which("mpc-depth", path=str(Path(sys.executable).parent)) or "mpc-depth"
    res = subprocess.run(
        [entry, "run", str(STEP), "--plot", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout(120),
    )
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "plot: the figure needs matplotlib" in res.stderr and "pip install 'mpc-depth[plot]'" in res.stderr
    assert not out.exists()
