"""Figures of a run: reading trajectory.csv back, the PNG, `mpc-depth plot`, matplotlib kept optional."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import PAPER, timeout
from test_cli import cli

pytest.importorskip("matplotlib")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def step_result():
    from mpc_depth.experiment import run_scenario
    from mpc_depth.scenario import load_scenario

    return run_scenario(load_scenario(PAPER / "step.yaml", []))


def write_run(folder: Path, result, timing=False, meta=True) -> Path:
    from mpc_depth.results import write_json, write_trajectory_csv

    folder.mkdir(parents=True, exist_ok=True)
    write_trajectory_csv(folder / "trajectory.csv", result.trajectories, timing=timing)
    if meta:
        write_json(folder / "run.json", {"scenario": result.scenario.to_dict(), "seed": result.seed,
                                         "metrics": result.rows})
    return folder


@pytest.fixture
def run_dir(tmp_path, step_result):
    return write_run(tmp_path / "run", step_result)


@pytest.mark.parametrize("timing", [False, True])
def test_read_trajectory_csv_round_trips(tmp_path, step_result, timing):
    from mpc_depth.plots import read_trajectory_csv

    folder = write_run(tmp_path / "run", step_result, timing=timing, meta=False)
    t, r, variants = read_trajectory_csv(folder / "trajectory.csv")
    assert list(variants) == list(step_result.trajectories) == ["conventional", "energy"]
    for name, tr in step_result.trajectories.items():
        np.testing.assert_allclose(t, tr.t, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r, tr.r, rtol=0, atol=1e-12)
        got = variants[name]
        for key in ("z", "v", "y", "u"):
            np.testing.assert_allclose(got[key], getattr(tr, key), rtol=0, atol=1e-12, err_msg=f"{key}_{name}")
        assert got["active"].dtype == bool and np.array_equal(got["active"], tr.active)
        assert np.array_equal(got["ok"], tr.ok) and np.array_equal(got["iterations"], tr.iterations)
        assert list(got["status"]) == list(tr.status)
        assert ("solve_time_us" in got) is timing
        if timing:
            np.testing.assert_allclose(got["solve_time_us"], tr.solve_time * 1e6, rtol=1e-12)


@pytest.mark.parametrize("text", [
    "",
    "scenario,controller,energy\npaper-step,energy,1.0\n",
    "t,r\n0.0,1.0\n",
    "t,r,z_a,y_a,u_a\n0.0,1.0,0.0,0.0,0.0\n",  # not every per-variant column
])
def test_read_trajectory_csv_rejects_other_files(tmp_path, text):
    from mpc_depth.errors import MpcDepthError
    from mpc_depth.plots import read_trajectory_csv

    path = tmp_path / "metrics.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match="metrics.csv") as info:
        read_trajectory_csv(path)
    assert isinstance(info.value, MpcDepthError)


def test_read_trajectory_csv_names_a_bad_cell(tmp_path, step_result):
    from mpc_depth.plots import read_trajectory_csv

    path = write_run(tmp_path / "run", step_result, meta=False) / "trajectory.csv"
    lines = path.read_text().splitlines()
    cells = lines[3].split(",")
    cells[2] = "deep"
    path.write_text("\n".join(lines[:3] + [",".join(cells)] + lines[4:]) + "\n")
    with pytest.raises(ValueError, match=r"trajectory.csv, line 4, column z_conventional"):
        read_trajectory_csv(path)


def assert_png(path: Path):
    assert path.is_file() and path.stat().st_size > 20_000
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_plot_run_writes_the_figure(run_dir):
    from mpc_depth.plots import plot_run

    written = plot_run(run_dir)
    assert written == [run_dir / "trajectory.png"]
    assert_png(written[0])


def test_plot_run_without_run_json(tmp_path, step_result):
    from mpc_depth.plots import plot_run

    folder = write_run(tmp_path / "bare", step_result, timing=True, meta=False)
    (png,) = plot_run(folder)
    assert_png(png)


def test_plot_run_missing_pieces(tmp_path):
    from mpc_depth.plots import plot_run

    with pytest.raises(FileNotFoundError, match="nosuch"):
        plot_run(tmp_path / "nosuch")
    with pytest.raises(FileNotFoundError, match="trajectory.csv"):
        plot_run(tmp_path)


def test_plot_trajectories_with_per_variant_limits(tmp_path):
    from mpc_depth.plots import plot_trajectories

    t = np.linspace(0.0, 10.0, 61)
    r = np.where(t < 5.0, 1.0, 0.0)
    variants = {"a": {"z": r * 0.9, "y": r * 0.9 + 0.01, "u": np.sin(t)},
                "b": {"z": r * 0.8, "y": r * 0.8 - 0.01, "u": 2 * np.cos(t)}}
    out = plot_trajectories(t, r, variants, title="synthetic", u_max={"a": 1.0, "b": 2.0},
                            error_window=(2.0, 10.0), steady_windows=[(2.0, 5.0)], path=tmp_path / "f.png")
    assert out == tmp_path / "f.png"
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_cli_plot(run_dir):
    res = cli("plot", run_dir)
    assert res.returncode == 0, res.stderr
    assert_png(run_dir / "trajectory.png")
    assert "trajectory.png" in res.stderr


def test_cli_run_then_plot(tmp_path):
    out = tmp_path / "sine"
    assert cli("run", PAPER / "sine.yaml", "--out", out).returncode == 0
    res = cli("plot", out)
    assert res.returncode == 0, res.stderr
    assert_png(out / "trajectory.png")


def test_cli_plot_bad_folders_exit_2(tmp_path):
    empty = tmp_path / "empty-run"
    empty.mkdir()
    res = cli("plot", empty)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "empty-run" in res.stderr and "trajectory.csv" in res.stderr and "Traceback" not in res.stderr

    res = cli("plot", tmp_path / "missing-run")
    assert res.returncode == 2 and "missing-run" in res.stderr and "Traceback" not in res.stderr

    bad = tmp_path / "bad-run"
    bad.mkdir()
    (bad / "trajectory.csv").write_text("a,b\n1,2\n")
    res = cli("plot", bad)
    assert res.returncode == 2 and "not a trajectory file" in res.stderr and "Traceback" not in res.stderr


def test_importing_plots_does_not_import_matplotlib():
    code = ("import sys, mpc_depth.plots, mpc_depth.cli\n"
            "loaded = [m for m in sys.modules if m == 'matplotlib' or m.startswith('matplotlib.')]\n"
            "assert not loaded, loaded\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout(60))
    assert res.returncode == 0, res.stderr


def test_missing_matplotlib_gives_the_install_hint(run_dir):
    code = ("import sys\n"
            "sys.modules['matplotlib'] = None  # as if it were not installed\n"
            "from mpc_depth.errors import MpcDepthError\n"
            "from mpc_depth.plots import PlotUnavailableError, plot_run\n"
            "try:\n"
            f"    plot_run({str(run_dir)!r})\n"
            "except PlotUnavailableError as exc:\n"
            "    assert isinstance(exc, ImportError) and isinstance(exc, MpcDepthError)\n"
            "    print(exc)\n"
            "else:\n"
            "    raise SystemExit('no error')\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout(60))
    assert res.returncode == 0, res.stderr
    assert "pip install 'mpc-depth[plot]'" in res.stdout
    assert not (run_dir / "trajectory.png").exists()


def test_cli_plot_without_matplotlib_exits_2_with_the_hint(tmp_path, run_dir):
    fake = tmp_path / "no-matplotlib" / "matplotlib"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('No module named matplotlib')\n")
    import os

    env = {**os.environ, "PYTHONPATH": str(fake.parent)}
    res = cli("plot", run_dir, env=env)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "pip install 'mpc-depth[plot]'" in res.stderr and "Traceback" not in res.stderr
