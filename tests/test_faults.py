"""Faults reported as what they are: a diverging loop is a result with its time (exit 1), never
a success, on every path and with every back-end, and no solver ever sees its NaN state."""

import csv
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, TIMEOUT_FACTOR

from mpc_depth.config import load_scenario
from mpc_depth.kernel import RUNAWAY_SPEED, state_ok
from mpc_depth.loop.batch import make_case, run_cases
from mpc_depth.loop.simulate import simulate_variant
from mpc_depth.studies.sweep import make_sweep, run_sweep

ENTRY = shutil.which("mpc-depth", path=str(Path(sys.executable).parent)) or shutil.which("mpc-depth")
BATCH_METHODS = ["numba"]  # the batch path is the compiled kernel (numba is a dependency)
# above 5.13 m/s the paper's damping d1 + d2|v| (214.9528 − 41.8985|v|) is negative: the vehicle runs away
RUNAWAY = ["initial.velocity=6"]


def test_state_ok_bounds():
    assert state_ok(0.0, 0.0, 1.0)
    assert not state_ok(float("nan"), 0.0, 1.0)
    assert not state_ok(0.0, float("inf"), 1.0)
    assert not state_ok(0.0, RUNAWAY_SPEED * 1.01, 0.0)
    assert not state_ok(2000.0, 0.0, 0.0)
    # on the bounds themselves (|z − r| = 1000 m, |v| = 100 m/s) the state has not left them yet
    assert state_ok(1001.0, 0.0, 1.0) and state_ok(-999.0, 0.0, 1.0) and not state_ok(1001.5, 0.0, 1.0)
    assert state_ok(0.0, 100.0, 0.0) and state_ok(0.0, -100.0, 0.0) and not state_ok(0.0, -100.5, 0.0)
    np.testing.assert_array_equal(state_ok(np.array([0.0, np.nan]), np.zeros(2), np.zeros(2)), [True, False])


@pytest.mark.parametrize("solver", ["closed", "daqp", "osqp", "clarabel"])
def test_divergence_stops_the_one_run_loop(solver):
    sc = load_scenario(PAPER / "step.yaml", RUNAWAY + [f"controller.solver={solver}"])
    calls = []
    traj = simulate_variant(sc, "energy", sc.variant("energy"), on_step=lambda k, *a: calls.append(k))
    assert traj.diverged_at is not None and 0.0 < traj.diverged_at < 10.0
    k = int(round(traj.diverged_at / sc.sample_time))
    assert calls == list(range(k))  # the controller (and its solver) never saw the runaway state
    assert np.isnan(traj.z[k:]).all() and np.isfinite(traj.z[:k]).all()
    assert traj.status[k:] == ["diverged"] * (len(traj.z) - k)
    assert not state_ok(*_state_after(sc, traj, k))


def _state_after(sc, traj, k):
    """The state at sample k, integrated afresh from sample k − 1 with the recorded input."""
    from mpc_depth.loop.simulate import plant_from_scenario

    z, v = plant_from_scenario(sc).step(float(traj.z[k - 1]), float(traj.v[k - 1]), float(traj.u[k - 1]))
    return z, v, traj.r[k]


@pytest.mark.parametrize("solver", ["closed", "daqp"])
@pytest.mark.parametrize("method", BATCH_METHODS)
def test_divergence_on_the_batch_paths_matches_the_one_run_path(method, solver):
    sc = load_scenario(PAPER / "step.yaml", RUNAWAY + [f"controller.solver={solver}"])
    s = sc.variant("energy")
    single = simulate_variant(sc, "energy", s)
    [batch] = run_cases([make_case(sc, s, sc.seed)], method=method)
    assert batch.diverged_at == single.diverged_at
    k = int(round(batch.diverged_at / sc.sample_time))
    np.testing.assert_allclose(batch.u[:k], single.u[:k], rtol=0, atol=1e-9)
    assert np.isnan(batch.u[k:]).all() and batch.status[k] == "diverged"


def test_a_diverging_row_beside_a_healthy_one(tmp_path):
    sw = make_sweep(
        PAPER / "step.yaml", {"initial.velocity": [0.0, 6.0]}, seeds=1, overrides=["controller.solver=daqp"]
    )
    result = run_sweep(sw, tmp_path, workers=1)
    assert [r["status"] for r in result.rows] == ["ok", "diverged"]
    assert [r["path"] for r in result.rows] == ["batch", "batch"]


@pytest.mark.parametrize("solver", ["closed", "osqp"])
def test_run_exits_1_naming_the_diverged_variant(tmp_path, solver):
    res = subprocess.run(
        [
            ENTRY,
            "run",
            str(PAPER / "step.yaml"),
            "--set",
            RUNAWAY[0],
            "--set",
            f"controller.solver={solver}",
            "--out",
            str(tmp_path / "r"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 1, res.stderr
    assert "variant 'energy' diverged at t = " in res.stderr and "Traceback" not in res.stderr
    assert (tmp_path / "r" / "metrics.csv").exists()  # the results are written, and said to be what they are


# ---------------------------------------------------------------------------------------------
# the command line under faults: every one a clear exit, nothing lost, nothing left running

TIMEOUT = 120 * TIMEOUT_FACTOR


def cli(*args, **kw):
    return subprocess.run([ENTRY, *map(str, args)], capture_output=True, text=True, timeout=TIMEOUT, **kw)


def small_sweep_args(out):
    return [
        "sweep",
        PAPER / "sine.yaml",
        "--grid",
        "controller.beta=0,1e-4,1e-3",
        "--out",
        out,
        "--workers",
        "1",
        "--no-plot",
    ]


def test_a_second_command_into_a_busy_folder_is_refused(tmp_path):
    from mpc_depth.output.results import lock_output_dir

    out = tmp_path / "busy"
    out.mkdir()
    lock_output_dir(out)  # this process is "another command" writing there
    for args in (["run", PAPER / "step.yaml", "--out", out, "--force"], small_sweep_args(out) + ["--force"]):
        res = cli(*args)
        assert res.returncode == 2, res.stderr
        assert "in use by another mpc-depth command" in res.stderr and f"pid {os.getpid()}" in res.stderr


def test_two_runs_started_into_one_new_folder_one_wins(tmp_path):
    out = tmp_path / "same"
    procs = [
        subprocess.Popen(
            [ENTRY, "run", str(PAPER / "step.yaml"), "--out", str(out)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    codes = sorted(p.wait(timeout=TIMEOUT) for p in procs)
    assert codes == [0, 2]  # the other is refused: the folder is busy or already holds a run


def test_concurrent_resume_is_refused(tmp_path):
    from mpc_depth.output.results import lock_output_dir

    out = tmp_path / "s"
    assert cli(*small_sweep_args(out)).returncode == 0
    lock_output_dir(out)
    res = cli(*small_sweep_args(out), "--resume")
    assert res.returncode == 2 and "in use" in res.stderr


def test_resume_without_sweep_json_still_refuses_a_changed_sweep(tmp_path):
    out = tmp_path / "s"
    assert cli(*small_sweep_args(out)).returncode == 0
    (out / "sweep.json").unlink()
    changed = [
        a if a != "controller.beta=0,1e-4,1e-3" else "controller.beta=0,2e-4,1e-3" for a in small_sweep_args(out)
    ]
    res = cli(*changed, "--resume")
    assert res.returncode == 2 and "belong to a different sweep" in res.stderr
    res = cli(*small_sweep_args(out), "--resume")  # the same sweep resumes (nothing left to run)
    assert res.returncode == 0, res.stderr


def test_corrupted_resume_files(tmp_path):
    out = tmp_path / "s"
    assert cli(*small_sweep_args(out)).returncode == 0
    (out / "sweep.json").write_text("{not json")
    res = cli(*small_sweep_args(out), "--resume")
    assert res.returncode == 2 and "not a sweep.json" in res.stderr and "Traceback" not in res.stderr
    (out / "sweep.json").unlink()
    lines = (out / "sweep.csv").read_text().splitlines()
    (out / "sweep.csv").write_text("\n".join([lines[0], "x,y" + lines[1][3:]] + lines[2:]) + "\n")
    res = cli(*small_sweep_args(out), "--resume")
    assert res.returncode == 2 and "damaged" in res.stderr and "Traceback" not in res.stderr
    (out / "sweep.csv").write_text("garbage,header\n1,2\n")
    res = cli(*small_sweep_args(out), "--resume")
    assert res.returncode == 2 and "columns do not match" in res.stderr


def test_a_grid_over_seed_is_refused(tmp_path):
    res = cli("sweep", PAPER / "sine.yaml", "--grid", "seed=0,1", "--out", tmp_path / "s")
    assert res.returncode == 2 and "seed cannot be a grid field" in res.stderr


def test_an_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    for out in (blocker / "below", "/proc/mpc-depth-cannot-write-here"):
        res = cli("run", PAPER / "step.yaml", "--out", out)
        assert res.returncode == 2, res.stderr
        assert "error:" in res.stderr and "Traceback" not in res.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["file"]  # no temporary file left behind


def test_control_characters_and_deep_nesting_are_errors(tmp_path):
    cases = {
        "ctrl.yaml": 'name: "a\x01b"\nduration: 10\n',
        "deep.yaml": "a: " + "[" * 5000 + "]" * 5000 + "\n",
        "deepmap.yaml": "a: " + "{b: " * 3000 + "1" + "}" * 3000 + "\n",
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        res = cli("validate", tmp_path / name)
        assert res.returncode == 2, (name, res.stderr)
        assert f"{tmp_path / name}:" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize(
    "args, words",
    [
        (
            ["run", PAPER / "step.yaml", "--set", "duration=1e12", "--set", "metrics.error_window=[0, 1e12]"],
            "far beyond",
        ),
        (
            [
                "run",
                PAPER / "step.yaml",
                "--set",
                "controller.prediction_horizon=200000",
                "--set",
                "controller.control_horizon=20000",
            ],
            "far beyond",
        ),
        (["sweep", PAPER / "sine.yaml", "--grid", "controller.beta=0:1:100000000"], "at most"),
        (
            [
                "sweep",
                PAPER / "sine.yaml",
                "--grid",
                "controller.beta=0:1:3000",
                "--grid",
                "controller.alpha=0.01:0.5:3000",
            ],
            "at most",
        ),
    ],
)
def test_oversized_problems_are_refused_with_the_estimate(tmp_path, args, words):
    res = cli(*args, "--out", tmp_path / "o")
    assert res.returncode == 2, res.stderr
    assert words in res.stderr and "Traceback" not in res.stderr and "MemoryError" not in res.stderr


def test_a_scheduler_that_is_not_dask_does_not_hang(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    from mpc_depth.errors import ArgumentError
    from mpc_depth.studies.sweep import executors as sweep_module

    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(8)
    accepted = []
    stop = threading.Event()

    def accept():  # accepts and never answers
        listener.settimeout(0.2)
        while not stop.is_set():
            try:
                accepted.append(listener.accept()[0])
            except OSError:
                pass

    threading.Thread(target=accept, daemon=True).start()
    monkeypatch.setattr(sweep_module, "SCHEDULER_TIMEOUT", 1.0)
    sw = make_sweep(PAPER / "sine.yaml", {"controller.beta": [0.0, 1e-4]}, seeds=1)
    t0 = time.monotonic()
    try:
        with pytest.raises(ArgumentError, match="cannot reach a Dask scheduler"):
            run_sweep(sw, tmp_path, scheduler=f"tcp://127.0.0.1:{listener.getsockname()[1]}")
    finally:
        stop.set()
        listener.close()
    assert time.monotonic() - t0 < 30 * TIMEOUT_FACTOR  # a hang guard, not a timing


def test_tune_stops_bisecting_once_beta_converges(tmp_path):
    from mpc_depth.studies.tune import tune

    result = tune(PAPER / "sine.yaml", 0.05, tmp_path, seeds=1, bisections=10_000)
    bisected = [p for p in result.points if p.stage == "bisect"]
    assert 0 < len(bisected) < 60
    assert any("converged" in n for n in result.notes)


def _children(pid):
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = open(f"/proc/{pid}/stat").read().split()[2] if os.path.exists(f"/proc/{pid}/stat") else "X"
    return stat not in ("Z", "X")


def _slow_sweep(out, **popen):
    """A sweep on the one-run path with two workers, long enough to be interrupted (`popen`: more
    arguments of subprocess.Popen)."""
    return subprocess.Popen(
        [
            ENTRY,
            "sweep",
            str(PAPER / "step.yaml"),
            "--grid",
            "controller.beta=0:0.01:400",
            "--set",
            "controller.solver=daqp",
            "--no-fast",
            "--workers",
            "2",
            "--out",
            str(out),
            "--no-plot",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **popen,
    )


def _communicate(proc):
    """proc.communicate within TIMEOUT; on a hang, the command and its workers are killed before
    the test fails, so that a hung sweep does not outlive its test."""
    try:
        return proc.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        for pid in _children(proc.pid):
            os.kill(pid, signal.SIGKILL)
        proc.kill()
        proc.communicate()
        raise


def _cmdline(pid):
    try:
        return open(f"/proc/{pid}/cmdline").read()
    except OSError:  # gone already
        return "resource_tracker"


def _workers_of(proc, n=2):
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline:
        kids = [k for k in _children(proc.pid) if "resource_tracker" not in _cmdline(k)]
        if len(kids) >= n and (Path(proc.args[proc.args.index("--out") + 1]) / "sweep.csv").exists():
            return kids
        time.sleep(0.1)
    raise AssertionError("the sweep's workers did not start")


@pytest.mark.slow  # a sweep of several seconds, killed: in make test-all and CI
def test_a_killed_worker_is_reported_with_the_resume_command(tmp_path):
    proc = _slow_sweep(tmp_path / "s")
    kids = _workers_of(proc)
    os.kill(kids[0], signal.SIGKILL)
    _, err = _communicate(proc)
    assert proc.returncode == 2, err
    assert "worker process died" in err and "--resume" in err and "Traceback" not in err


@pytest.mark.slow  # a sweep of several seconds, killed: in make test-all and CI
def test_workers_end_with_the_main_process(tmp_path):
    proc = _slow_sweep(tmp_path / "s")
    kids = _workers_of(proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.1)
    assert not any(_alive(k) for k in kids)


@pytest.mark.slow  # a sweep of several seconds, killed: in make test-all and CI
def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    proc = _slow_sweep(tmp_path / "s")
    _workers_of(proc)
    proc.send_signal(signal.SIGTERM)
    _, err = _communicate(proc)
    assert proc.returncode == 130, err
    assert "interrupted after" in err and "--resume" in err


@pytest.mark.slow  # a sweep of several seconds, interrupted: in make test-all and CI
def test_ctrl_c_to_the_process_group_stops_every_process_at_once(tmp_path):
    # a terminal's Ctrl-C reaches the main process and its workers together: the command ends with
    # 130 within a couple of seconds (the chunks in flight are dropped, not run out: one-run chunks
    # take seconds), keeps the finished rows, and leaves no worker behind
    out = tmp_path / "s"
    proc = _slow_sweep(out, start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    kids = _workers_of(proc)
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline and len((out / "sweep.csv").read_text().splitlines()) < 2:
        time.sleep(0.1)  # a chunk written
    os.killpg(proc.pid, signal.SIGINT)
    start = time.monotonic()
    _, err = _communicate(proc)
    assert proc.returncode == 130, err
    assert time.monotonic() - start < 2.0 * TIMEOUT_FACTOR  # about 0.1 s; running out the queued chunks takes 3 s
    assert "interrupted after" in err and "--resume" in err and "Traceback" not in err
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.1)
    assert not any(_alive(k) for k in kids)
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert rows and all(r["status"] == "ok" for r in rows)


@pytest.mark.parametrize(
    "bad, word",
    [("  solver: daqp\n  solver_options: {bogus_tol: 1}", "bogus_tol"), ("  solver: qpsolvers:proxqp", "proxqp")],
)
def test_one_bad_input_one_sentence_from_every_command(tmp_path, bad, word):
    """A misspelt solver option gives the same exit code and the same error line from every
    command that takes the scenario (check.check_scenario, before any work)."""
    step = tmp_path / "paper" / "step.yaml"
    step.parent.mkdir()
    for name in ("step.yaml", "sine.yaml", "triangle.yaml"):
        text = (PAPER / name).read_text()
        if name == "step.yaml":
            text = text.replace("  solver: closed", bad)
            assert word in text
        (tmp_path / "paper" / name).write_text(text)
    runs = {
        "run": cli("run", step, "--out", tmp_path / "r"),
        "validate": cli("validate", step),
        "sweep": cli("sweep", step, "--grid", "controller.beta=0,1e-4", "--out", tmp_path / "s"),
        "tune": cli("tune", step, "--max-error", "0.06", "--out", tmp_path / "t"),
        "compare-solvers": cli("compare-solvers", step, "--out", tmp_path / "c"),
        "stability": cli("stability", step, "--out", tmp_path / "st"),
        "reproduce": cli("reproduce", "--paper-dir", tmp_path / "paper", "--seeds", "1", "--out", tmp_path / "rp"),
    }
    lines = {}
    for command, res in runs.items():
        assert res.returncode == 2, (command, res.stderr)
        [line] = [x for x in res.stderr.splitlines() if x.startswith("error:")]
        lines[command] = line
    assert len(set(lines.values())) == 1, lines
    assert word in lines["run"] and str(step) in lines["run"] and "variant" in lines["run"]
    assert not any(p.exists() for p in (tmp_path / "r", tmp_path / "s", tmp_path / "t", tmp_path / "rp"))


# ---------------------------------------------------------------------------------------------
# a hostile pass's findings, each held


def test_compare_solvers_on_a_diverging_loop_never_agrees(tmp_path):
    res = cli(
        "compare-solvers",
        PAPER / "step.yaml",
        "--set",
        RUNAWAY[0],
        "--solvers",
        "closed,clarabel,daqp",
        "--out",
        tmp_path / "c",
    )
    assert res.returncode == 1, res.stderr
    assert "diverged at t = " in res.stderr and "no agreement" in res.stderr


@pytest.mark.parametrize(
    "extra, words",
    [
        ([], "no row is ok"),
        (
            [
                "--set",
                "controller.solver=osqp",
                "--set",
                "controller.solver_options={max_iter: 1}",
                "--set",
                "controller.on_failure=raise",
            ],
            "ended in an error",
        ),
    ],
)
def test_a_sweep_with_no_good_row_exits_1(tmp_path, extra, words):
    args = ["--set", RUNAWAY[0]] if not extra else extra
    res = cli(
        "sweep",
        PAPER / "step.yaml",
        "--grid",
        "controller.beta=0,1e-4",
        *args,
        "--out",
        tmp_path / "s",
        "--no-plot",
        "--workers",
        "1",
    )
    assert res.returncode == 1, res.stderr
    assert words in res.stderr


def test_resume_refuses_tampered_rows(tmp_path):
    out = tmp_path / "s"
    assert cli(*small_sweep_args(out)).returncode == 0
    text = (out / "sweep.csv").read_text()
    header, first, *rest = text.splitlines()
    cols = header.split(",")
    for col, value, words in (
        ("energy", "NOTANUMBER", "is not a number"),
        ("status", "weird", "not one this tool writes"),
    ):
        cells = first.split(",")
        cells[cols.index(col)] = value
        (out / "sweep.csv").write_text("\n".join([header, ",".join(cells), *rest]) + "\n")
        res = cli(*small_sweep_args(out), "--resume")
        assert res.returncode == 2 and words in res.stderr, res.stderr
    (out / "sweep.csv").write_bytes(b"\xff\xfe\x00binary")
    res = cli(*small_sweep_args(out), "--resume")
    assert res.returncode == 2 and "not UTF-8" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize(
    "sets",
    [
        ["controller.solver=osqp", "controller.solver_options={eps_abs: -1}"],
        ["controller.solver=osqp", "controller.solver_options={max_iter: 0}"],
        ["plant.mass=1e-300"],
        ["plant.linear_damping=1e300"],
    ],
)
def test_values_a_back_end_or_the_model_refuses_are_bad_input(sets):
    res = cli("validate", PAPER / "step.yaml", *[a for s in sets for a in ("--set", s)])
    assert res.returncode == 2 and res.stderr.startswith("error:") and "Traceback" not in res.stderr, res.stderr


def test_plot_on_damaged_folders(tmp_path):
    run = tmp_path / "r"
    assert cli("run", PAPER / "step.yaml", "--out", run).returncode == 0
    (run / "run.json").write_text("[1, 2]")
    res = cli("plot", run)
    assert res.returncode == 2 and "not a run.json" in res.stderr
    (run / "trajectory.csv").write_bytes(b"\xff\xfe\x00\x01")
    res = cli("plot", run)
    assert res.returncode == 2 and "Traceback" not in res.stderr


def test_a_failed_write_leaves_no_temporary_file_and_a_refused_folder_no_lock(tmp_path):
    out = tmp_path / "small"
    res = subprocess.run(
        ["bash", "-c", f"ulimit -f 200; exec {ENTRY} run {PAPER / 'step.yaml'} --out {out}"],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert res.returncode == 2 and "cannot write" in res.stderr, res.stderr
    assert not [p for p in out.iterdir() if ".tmp" in p.name]
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("x")
    assert cli("run", PAPER / "step.yaml", "--out", mine).returncode == 2
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]


@pytest.mark.slow  # a sweep of several seconds, killed: in make test-all and CI
def test_sigterm_on_run_says_what_is_left(tmp_path):
    proc = subprocess.Popen(
        [
            ENTRY,
            "run",
            str(PAPER / "step.yaml"),
            "--set",
            "controller.solver=clarabel",
            "--set",
            "duration=40000",
            "--set",
            "metrics.error_window=[0, 40000]",
            "--out",
            str(tmp_path / "r"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(4.0)
    proc.send_signal(signal.SIGTERM)
    _, err = _communicate(proc)
    assert proc.returncode == 130 and "interrupted" in err


def test_names_with_control_characters_and_pipes_as_files(tmp_path):
    res = cli("validate", PAPER / "step.yaml", "--set", 'name="a\\x1b[31mred"')
    assert res.returncode == 2 and "control" in res.stderr
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    res = cli("validate", fifo)
    assert res.returncode == 2 and "not a regular file" in res.stderr


def test_figures_are_written_whole(tmp_path, monkeypatch):
    """A figure whose writing fails (a full disk, say) leaves neither a truncated PNG under its name
    nor a temporary file; an earlier figure of that name is kept as it was."""
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from mpc_depth.plots import save_figure

    path = tmp_path / "f.png"
    path.write_bytes(b"the figure from before")
    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])

    def full_disk(fname, **kw):
        with open(fname, "wb") as fh:
            fh.write(b"\x89PNG half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(fig, "savefig", full_disk)
    with pytest.raises(OSError):
        save_figure(fig, path)
    assert path.read_bytes() == b"the figure from before"
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (a device that is always full)")
def test_a_row_append_on_a_full_disk_names_the_file():
    # sweep.csv's appends (RowWriter): a full disk is an OutputError that names the file, which the
    # command reports as `error: cannot write …` with exit 2 (it said only "No space left on device")
    from mpc_depth.errors import OutputError
    from mpc_depth.studies.sweep.files import RowWriter

    with pytest.raises(OutputError, match=r"cannot write /dev/full: No space left on device"):
        writer = RowWriter(Path("/dev/full"), ["cell", "seed_index"], timing=False)
        writer.close()
