"""The command line through the installed `mpc-depth` entry point, un-mocked."""

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import PAPER, timeout

ENTRY = shutil.which("mpc-depth", path=str(Path(sys.executable).parent)) or shutil.which("mpc-depth")


def cli(*args, cwd=None, env=None):
    """`mpc-depth ARGS` through the installed entry point; the timeout only stops a hung command."""
    assert ENTRY, "the mpc-depth entry point is not installed"
    return subprocess.run(
        [ENTRY, *map(str, args)], capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout(300)
    )


def test_run_end_to_end(tmp_path):
    out = tmp_path / "step"
    res = cli("run", PAPER / "step.yaml", "--out", out)
    assert res.returncode == 0, res.stderr
    assert "energy Σu² (N²)" in res.stdout and "conventional" in res.stdout
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    assert [r["controller"] for r in rows] == ["conventional", "energy"]
    energy = {r["controller"]: r for r in rows}
    assert 30 <= float(energy["energy"]["reduction_pct"]) <= 40
    assert float(energy["conventional"]["settling_time"]) == pytest.approx(12.67, abs=0.005)
    assert float(energy["energy"]["settling_time"]) == pytest.approx(12.83, abs=0.005)
    header = next(csv.reader(open(out / "trajectory.csv")))
    assert header[:2] == ["t", "r"] and {"z_energy", "y_energy", "u_energy", "u_conventional"} <= set(header)
    meta = json.load(open(out / "run.json"))
    assert meta["seed"] == 0 and meta["scenario"]["controller"]["prediction_horizon"] == 80
    assert meta["versions"]["numpy"] and meta["versions"]["osqp"]


def test_two_noise_free_runs_are_byte_identical(tmp_path):
    for name in ("a", "b"):
        res = cli("run", PAPER / "sine.yaml", "--set", "noise.std=0", "--out", tmp_path / name)
        assert res.returncode == 0, res.stderr
    for f in ("metrics.csv", "trajectory.csv"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()


def test_existing_output_folder_is_not_overwritten(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    res = cli("run", PAPER / "step.yaml", "--out", out)
    assert res.returncode == 2 and "--force" in res.stderr
    assert not (out / "metrics.csv").exists()
    assert cli("run", PAPER / "step.yaml", "--out", out, "--force").returncode == 0
    assert (out / "keep.txt").read_text() == "precious" and (out / "metrics.csv").exists()


def test_default_output_folder(tmp_path):
    res = cli("run", PAPER / "step.yaml", "--set", "compare={mpc: {}}", "--set", "baseline=mpc", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith("paper-step-") and (folder / "metrics.csv").exists()


@pytest.mark.parametrize(
    "args,message",
    [
        (["run", "missing.yaml"], "missing.yaml"),
        (["run", PAPER / "step.yaml", "--set", "controller.betaa=1"], "betaa"),
        (["run", PAPER / "step.yaml", "--set", "controller.control_horizon=100"], "control_horizon"),
        (["run", PAPER / "step.yaml", "--set", "controller.solver=nosuch"], "solver"),
        (["validate", PAPER / "step.yaml", "--set", "noise.std=-1"], "noise.std"),
    ],
)
def test_bad_input_exits_2_without_a_traceback(tmp_path, args, message):
    res = cli(*args, cwd=tmp_path)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert message in res.stderr
    assert "Traceback" not in res.stderr


def test_validate_and_solvers():
    res = cli("validate", PAPER / "triangle.yaml")
    assert res.returncode == 0 and "ok" in res.stdout
    res = cli("solvers")
    assert res.returncode == 0
    for name in ("closed", "osqp", "clarabel", "daqp", "qpsolvers:NAME"):
        assert name in res.stdout


def test_help_explains_every_command():
    res = cli("--help")
    assert res.returncode == 0
    for command in ("run", "validate", "solvers"):
        assert command in res.stdout
    assert "--set" in cli("run", "--help").stdout


def test_run_warns_when_a_variant_is_unstable(tmp_path):
    # p = 2, m = 1, α = 0.001: the conventional loop's full spectral radius is 1.04
    res = cli(
        "run",
        PAPER / "step.yaml",
        "--set",
        "controller.prediction_horizon=2",
        "--set",
        "controller.control_horizon=1",
        "--set",
        "controller.alpha=0.001",
        "--out",
        tmp_path,
    )
    assert res.returncode == 0
    assert "variant 'conventional'" in res.stderr and ">= 1" in res.stderr
    assert "warning" not in cli("run", PAPER / "step.yaml", "--out", tmp_path / "ok").stderr


def test_default_output_folders_never_collide(tmp_path):
    from mpc_depth.output.results import new_output_dir

    first = new_output_dir(tmp_path / "runs" / "x-20260101-000000")
    second = new_output_dir(tmp_path / "runs" / "x-20260101-000000")
    assert first != second and first.is_dir() and second.name == "x-20260101-000000-2"


def test_run_json_is_standard_json(tmp_path):
    res = cli("run", PAPER / "step.yaml", "--out", tmp_path)
    assert res.returncode == 0
    text = (tmp_path / "run.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))


@pytest.mark.parametrize(
    "args,message",
    [
        (["compare-solvers", PAPER / "step.yaml", "--tol", "nan"], "finite"),
        (["compare-solvers", PAPER / "step.yaml", "-O", "nosuch.eps=1"], "not compared"),
        (
            [
                "validate",
                PAPER / "step.yaml",
                "--set",
                "controller.solver=osqp",
                "--set",
                "controller.solver_options.epsabs=1",
            ],
            "epsabs",
        ),
        (["validate", PAPER / "step.yaml", "--set", "name=../../evil"], "folder name"),
        (["run", PAPER / "step.yaml", "--out", PAPER / "step.yaml"], "is a file"),
        (["sweep", PAPER / "step.yaml", "--grid", "controller.beta=0,1", "--grid", "controller.beta=2"], "twice"),
    ],
)
def test_more_bad_input_exits_2(tmp_path, args, message):
    res = cli(*args, cwd=tmp_path)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert message in res.stderr and "Traceback" not in res.stderr


def test_a_self_referencing_yaml_gives_a_short_message(tmp_path):
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("a: &a [*a, *a]\nb: &b [*a, *a, *a, *a]\nc: [*b, *b, *b, *b, *b, *b]\n")
    res = cli("validate", bomb, cwd=tmp_path)
    assert res.returncode == 2 and len(res.stderr) < 5000 and "unknown field 'a'" in res.stderr


def test_version():
    from mpc_depth import __version__

    res = cli("--version")
    assert res.returncode == 0 and res.stdout.strip() == f"mpc-depth {__version__}"


def test_a_bare_command_shows_the_help_and_no_empty_error():
    res = cli()
    assert res.returncode == 2 and "Usage" in res.stdout and "Commands" in res.stdout
    assert "error" not in res.stderr
