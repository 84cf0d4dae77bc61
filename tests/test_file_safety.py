"""Issue 24, the files a command writes and reads: nothing written through a symbolic link or out of
the folder named (root cause 2), a folder's lock released when its call ends and tied to the folder's
identity (4), empty tables with their header (9), every malformed file `plot` reads named by file and
line, and a sweep with nothing to draw an error (11, 3), OS errors naming the destination (12, 13a)."""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil

import pytest
from conftest import PAPER
from test_cli import cli

from mpc_depth.errors import IncompleteResultError, MpcDepthError, OutputError, RunFolderError
from mpc_depth.output import results
from mpc_depth.output.results import LOCK_NAME, atomic_write_text, lock_output_dir, prepare_output_dir

# the functions this issue adds, looked up when called (so that each test fails on its own without them)
output_scope = lambda: results.output_scope()  # noqa: E731
release_output_dir = lambda path: results.release_output_dir(path)  # noqa: E731
write_rows_csv = lambda *a, **k: results.write_rows_csv(*a, **k)  # noqa: E731
read_trajectory_csv = lambda path: results.read_trajectory_csv(path)  # noqa: E731

# the paper's step, short: a run in a fraction of a second
SHORT = [
    "duration=20.0",
    "reference.levels=[[0.0, 1.0]]",
    "metrics.error_window=[0.0, 20.0]",
    "metrics.steady_windows=[]",
]


def locked_by_someone(folder) -> bool:
    """True when the folder's lock is held (by this process or another): flock locks of two opens
    of one file conflict, even in one process."""
    fd = os.open(os.path.join(folder, LOCK_NAME), os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


@pytest.fixture
def victim(tmp_path):
    """A file of the user's beside the output folder, which no write may touch."""
    path = tmp_path / "notes.txt"
    path.write_text("my notes\n")
    return path


# ---------------------------------------------------------------------------------------------------
# root cause 2: writes never follow a symbolic link


@pytest.mark.parametrize("kind", ["symlink", "dangling", "hardlink", "fifo"])
def test_the_lock_file_is_never_opened_through_a_link(tmp_path, victim, kind):
    out = tmp_path / "o"
    out.mkdir()
    lock = out / LOCK_NAME
    if kind == "symlink":
        lock.symlink_to("../notes.txt")
    elif kind == "dangling":
        lock.symlink_to("../made-by-the-lock.txt")
    elif kind == "hardlink":
        os.link(victim, lock)
    else:
        os.mkfifo(lock)
    with pytest.raises(OutputError, match=str(lock)):
        prepare_output_dir(out, force=True)
    assert victim.read_text() == "my notes\n"
    assert not (tmp_path / "made-by-the-lock.txt").exists()


def test_the_cli_refuses_a_linked_lock_naming_it(tmp_path, victim):
    out = tmp_path / "o"
    out.mkdir()
    (out / LOCK_NAME).symlink_to("../notes.txt")
    res = cli("run", PAPER / "step.yaml", "--out", out, "--force", *[a for o in SHORT for a in ("--set", o)])
    assert res.returncode == 2, res.stderr
    assert f"{out / LOCK_NAME} is a symbolic link" in res.stderr and "Traceback" not in res.stderr
    assert victim.read_text() == "my notes\n"


@pytest.mark.parametrize("target", ["../notes.txt", "../new.txt"])
def test_an_output_file_that_is_a_link_is_refused(tmp_path, victim, target):
    (tmp_path / "o").mkdir()
    path = tmp_path / "o" / "metrics.csv"
    path.symlink_to(target)
    with pytest.raises(OutputError, match=r"metrics\.csv is a symbolic link"):
        atomic_write_text(path, "a,b\n")
    assert victim.read_text() == "my notes\n" and not (tmp_path / "new.txt").exists()
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["metrics.csv"]  # no temporary file


def test_a_planted_temporary_file_is_replaced_not_followed(tmp_path, victim):
    path = tmp_path / "metrics.csv"
    (tmp_path / f".metrics.csv.tmp-{os.getpid()}").symlink_to("notes.txt")
    atomic_write_text(path, "a,b\n")
    assert path.read_text() == "a,b\n" and not path.is_symlink()
    assert victim.read_text() == "my notes\n"


def test_nothing_below_an_output_folder_leaves_it_through_a_link(tmp_path):
    out, elsewhere = tmp_path / "o", tmp_path / "elsewhere"
    elsewhere.mkdir()
    with output_scope():
        prepare_output_dir(out, force=False)
        (out / "table_3").symlink_to(elsewhere)
        (out / "alpha").symlink_to("../nowhere")
        for attempt in (
            lambda: prepare_output_dir(out / "table_3" / "energy", True),  # a study's folder per part
            lambda: lock_output_dir(out / "table_3"),
            lambda: atomic_write_text(out / "table_3" / "sweep.csv", "x\n"),
            lambda: results.open_append(out / "table_3" / "sweep.csv"),
            lambda: prepare_output_dir(out / "alpha" / "x", True),
        ):
            with pytest.raises(OutputError, match=r"is a symbolic link .*inside the output folder"):
                attempt()
    assert list(elsewhere.iterdir()) == [] and not (tmp_path / "nowhere").exists()


def test_a_user_named_link_to_a_folder_is_that_folder(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    with output_scope():
        prepare_output_dir(tmp_path / "link", force=False)
        atomic_write_text(tmp_path / "link" / "metrics.csv", "a\n")
    assert (real / "metrics.csv").read_text() == "a\n"


def test_init_force_does_not_write_through_a_linked_config(tmp_path):
    import mpc_depth

    dest = tmp_path / "c"
    mpc_depth.init_configs(dest)
    outside = tmp_path / "outside.yaml"
    outside.write_text("mine\n")
    (dest / "paper" / "step.yaml").unlink()
    (dest / "paper" / "step.yaml").symlink_to("../../outside.yaml")
    with pytest.raises(OutputError, match=r"paper/step\.yaml: a symbolic link .*Nothing was written"):
        mpc_depth.init_configs(dest, force=True)
    assert outside.read_text() == "mine\n"


@pytest.mark.parametrize("link", ["paper/step.yaml", "paper", "sweeps"])
def test_init_does_not_create_files_outside_through_a_dangling_link(tmp_path, link):
    import mpc_depth

    dest = tmp_path / "c"
    (dest / link).parent.mkdir(parents=True, exist_ok=True)
    (dest / link).symlink_to(tmp_path / "escaped")
    with pytest.raises(OutputError, match="a symbolic link where the configs go"):
        mpc_depth.init_configs(dest)
    assert not (tmp_path / "escaped").exists()
    assert [p for p in dest.rglob("*") if p.is_file() and not p.is_symlink()] == []


def test_init_into_a_link_to_a_folder_writes_there_and_a_dangling_one_is_named(tmp_path):
    import mpc_depth

    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    written = mpc_depth.init_configs(tmp_path / "link")
    files = [p for p in real.rglob("*") if p.is_file()]  # the scenarios and the tables beside them
    assert (real / "paper" / "step.yaml").is_file() and len(written) == len(files)
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    with pytest.raises(OutputError, match=r"dangling is a symbolic link to .*nowhere, which does not exist") as info:
        mpc_depth.init_configs(tmp_path / "dangling")
    assert "File exists" not in str(info.value) and not (tmp_path / "nowhere").exists()


# ---------------------------------------------------------------------------------------------------
# root cause 4: a folder's lock ends with its call, and is the folder's, not its path's


def test_a_lock_taken_in_a_scope_is_released_when_it_ends(tmp_path):
    out = tmp_path / "o"
    with output_scope():
        prepare_output_dir(out, force=False)
        assert locked_by_someone(out)
    assert not locked_by_someone(out)
    with output_scope():  # and the next call takes it again
        prepare_output_dir(out, force=True)
        assert locked_by_someone(out)
    assert not locked_by_someone(out)


def test_a_scope_that_raises_removes_the_folders_it_made_and_keeps_the_users(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    with pytest.raises(RuntimeError), output_scope():
        prepare_output_dir(tmp_path / "a" / "b" / "c", force=False)
        prepare_output_dir(mine, force=False)
        raise RuntimeError("the run failed")
    assert not (tmp_path / "a").exists()
    assert mine.is_dir() and not locked_by_someone(mine)
    with pytest.raises(RuntimeError), output_scope():  # a folder with a file written is kept
        prepare_output_dir(tmp_path / "kept", force=False)
        atomic_write_text(tmp_path / "kept" / "metrics.csv", "a\n")
        raise RuntimeError("later")
    assert (tmp_path / "kept" / "metrics.csv").is_file() and not locked_by_someone(tmp_path / "kept")


def test_the_lock_is_the_folders_not_its_paths(tmp_path):
    # a folder removed and made again is another folder: locking it locks it (before, the path was
    # remembered as held and the new folder was written into unlocked)
    out = tmp_path / "o"
    out.mkdir()
    try:
        lock_output_dir(out)
        shutil.rmtree(out)
        out.mkdir()
        lock_output_dir(out)
        assert locked_by_someone(out)
        os.rename(out, tmp_path / "moved")  # a folder moved keeps its lock
        lock_output_dir(tmp_path / "moved")
        assert locked_by_someone(tmp_path / "moved")
    finally:
        release_output_dir(tmp_path / "moved")
    assert not locked_by_someone(tmp_path / "moved")


def test_a_lock_removed_under_a_command_is_taken_anew(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    try:
        lock_output_dir(out)
        (out / LOCK_NAME).unlink()
        lock_output_dir(out)  # the old lock locks nothing any more: a new lock file, locked
        assert (out / LOCK_NAME).read_text() == f"pid {os.getpid()}\n" and locked_by_someone(out)
    finally:
        release_output_dir(out)


def test_the_library_releases_its_folder_when_run_returns(tmp_path):
    import mpc_depth

    out = tmp_path / "o"
    mpc_depth.run(PAPER / "step.yaml", overrides=SHORT, out=out)
    assert not locked_by_someone(out)


def test_a_library_run_that_raises_leaves_no_lock_and_no_empty_folder(tmp_path):
    import mpc_depth

    def fail(_name):
        raise RuntimeError("stop")

    with pytest.raises(RuntimeError):
        mpc_depth.run(PAPER / "step.yaml", overrides=SHORT, out=tmp_path / "o", progress=fail)
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------------------------------
# root cause 9: an empty table is its header


@pytest.mark.parametrize("file", ["frontier_summary.csv", "tune.csv", "stability.csv", "solvers.csv", "tables.csv"])
def test_a_table_without_rows_is_its_header(tmp_path, file):
    from mpc_depth.output.columns import FILES

    write_rows_csv(tmp_path / file, [])
    assert (tmp_path / file).read_text().splitlines() == [",".join(FILES[file].columns)]


def test_a_table_without_rows_takes_the_header_given_or_filled(tmp_path):
    write_rows_csv(tmp_path / "pareto.csv", [], header=["cell", "controller.beta", "knee"])
    assert (tmp_path / "pareto.csv").read_text() == "cell,controller.beta,knee\n"
    write_rows_csv(tmp_path / "frontier.csv", [], metrics=["mean_abs_error"])
    header = (tmp_path / "frontier.csv").read_text().strip().split(",")
    assert "mean_abs_error_mean" in header and not any("<" in h for h in header)
    with pytest.raises(ValueError, match="give its header"):
        write_rows_csv(tmp_path / "other.csv", [])


def test_pareto_csv_of_a_sweep_with_no_ok_row_has_its_header(tmp_path):
    import mpc_depth

    with contextlib.suppress(MpcDepthError):
        mpc_depth.sweep(
            PAPER / "step.yaml",
            grid={"controller.beta": [0.0, 1e-4]},
            overrides=[*SHORT, "initial.velocity=60"],
            out=tmp_path / "s",
        )
    summary = (tmp_path / "s" / "sweep_summary.csv").read_text().splitlines()[0]
    assert (tmp_path / "s" / "pareto.csv").read_text() == summary + ",knee\n"


# ---------------------------------------------------------------------------------------------------
# root causes 11 and 3: plot reads nothing it cannot trust, and an empty figure is an error


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """trajectory.csv and run.json of a short run (written by the library's writer, no lock)."""
    from mpc_depth.config import load_scenario
    from mpc_depth.studies.experiment import run_scenario

    result = run_scenario(load_scenario(PAPER / "step.yaml", SHORT))
    folder = tmp_path_factory.mktemp("run")
    results.write_trajectory_csv(folder / "trajectory.csv", result.trajectories)
    results.write_json(folder / "run.json", {"scenario": result.scenario.to_dict(), "seed": 0, "metrics": result.rows})
    return folder


def copy_run(run_folder, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    return folder


def edit_cell(path, line: int, column: str, text: str) -> None:
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[line - 1].split(",")
    cells[header.index(column)] = text
    lines[line - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda p: p.write_text(p.read_text().splitlines()[0] + "\n"), r"trajectory\.csv, line 2: no samples"),
        (lambda p: p.write_text(p.read_text()[:-5]), r"trajectory\.csv, line 121: cut short"),
        (lambda p: edit_cell(p, 5, "t", "nan"), r"line 5, column t: a time must be a finite number"),
        (lambda p: edit_cell(p, 5, "t", "0"), r"line 5, column t: the times must increase"),
        (lambda p: edit_cell(p, 7, "u_energy", "lots"), r"line 7, column u_energy: could not convert"),
        (lambda p: p.write_bytes(p.read_bytes() + b"\xff\n"), r"trajectory\.csv, line 122: not UTF-8"),
    ],
)
def test_a_malformed_trajectory_is_named_by_file_and_line(run_folder, tmp_path, damage, message):
    folder = copy_run(run_folder, tmp_path)
    damage(folder / "trajectory.csv")
    with pytest.raises(RunFolderError, match=message):
        read_trajectory_csv(folder / "trajectory.csv")


@pytest.mark.parametrize(
    "field, value, message",
    [
        (("scenario", "duration"), "long", "scenario.duration"),
        (("scenario", "metrics", "error_window"), [5.0, 1.0], "scenario.metrics.error_window"),
        (("scenario", "metrics", "steady_windows"), [[0, "x"]], r"scenario.metrics.steady_windows\[0\]"),
        (("scenario", "controller", "u_max"), "16 N", "scenario.controller.u_max"),
        (("scenario", "plant"), [1], "scenario.plant"),
        (("metrics",), 5, "metrics"),
        (("scenario",), "step", "scenario"),
    ],
)
def test_a_malformed_run_json_is_named_by_file_and_field(run_folder, tmp_path, field, value, message):
    pytest.importorskip("matplotlib")
    from mpc_depth.plots import plot_run

    folder = copy_run(run_folder, tmp_path)
    meta = json.loads((folder / "run.json").read_text())
    if field == ("scenario", "metrics", "error_window"):
        meta["scenario"]["metrics"] = {"error_window": None, "steady_windows": None}
    node = meta
    for key in field[:-1]:
        node = node[key]
    node[field[-1]] = value
    (folder / "run.json").write_text(json.dumps(meta))
    with pytest.raises(RunFolderError, match=rf"run\.json: {message}: expected"):
        plot_run(folder)
    assert not (folder / "trajectory.png").exists()


def test_a_run_with_no_finite_depth_is_nothing_to_plot(run_folder, tmp_path):
    pytest.importorskip("matplotlib")
    from mpc_depth.plots import plot_run

    folder = copy_run(run_folder, tmp_path)
    path = folder / "trajectory.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    blank = [i for i, h in enumerate(header) if h.startswith("z_")]
    rows = [[("" if i in blank else c) for i, c in enumerate(line.split(","))] for line in lines[1:]]
    path.write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n")
    with pytest.raises(IncompleteResultError, match="nothing to plot"):
        plot_run(folder)


SUMMARY_HEADER = (
    "cell,controller.alpha,controller.beta,runs,runs_ok,energy_mean,energy_std,mean_abs_error_mean,mean_abs_error_std"
)


def sweep_folder(tmp_path, rows: list[str], axes=None, name="s"):
    """A sweep folder by hand: sweep.json's axes and pareto metrics, sweep_summary.csv's rows."""
    folder = tmp_path / name
    folder.mkdir()
    axes = axes or {"controller.alpha": [0.01, 0.1], "controller.beta": [0.0, 0.0001]}
    meta = {"name": "hand", "axes": axes, "pareto": {"x": "energy", "y": "mean_abs_error"}}
    (folder / "sweep.json").write_text(json.dumps(meta))
    (folder / "sweep_summary.csv").write_text("\n".join([SUMMARY_HEADER, *rows]) + "\n")
    return folder


GOOD_ROWS = [
    "0,0.01,0.0,2,2,100.0,1.0,0.05,0.001",
    "1,0.1,0.0,2,2,90.0,1.0,0.06,0.001",
    "2,0.01,0.0001,2,2,80.0,1.0,0.07,0.001",
    "3,0.1,0.0001,2,2,70.0,1.0,0.08,0.001",
]
DIVERGED_ROWS = [
    f"{i},{a},{b},2,0,,,," for i, (a, b) in enumerate([(0.01, 0.0), (0.1, 0.0), (0.01, 0.0001), (0.1, 0.0001)])
]


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda p: p.write_text(p.read_text()[:-8]), r"sweep_summary\.csv, line 5: cut short"),
        (
            lambda p: p.write_text(p.read_text().replace("80.0", "eighty")),
            r"line 4, column energy_mean: expected a number",
        ),
        (
            lambda p: p.write_text(p.read_text().replace("3,0.1,0.0001,2,2", "3,0.1,0.0001,two,2")),
            r"line 5, column runs",
        ),
        (lambda p: p.write_text(p.read_text().replace(",0.08,", ",")), r"line 5: 8 cells, the header has 9"),
        (lambda p: p.write_text(SUMMARY_HEADER + "\n"), r"line 2: no cells"),
        (lambda p: p.write_bytes(b"\xfe" + p.read_bytes()), r"line 1: not UTF-8"),
    ],
)
def test_a_malformed_sweep_summary_is_named_by_file_and_line(tmp_path, damage, message):
    pytest.importorskip("matplotlib")
    from mpc_depth.plots import plot_sweep

    folder = sweep_folder(tmp_path, GOOD_ROWS)
    plot_sweep(folder)  # whole, it draws
    damage(folder / "sweep_summary.csv")
    with pytest.raises(RunFolderError, match=message):
        plot_sweep(folder)


@pytest.mark.parametrize("axes", [None, {"controller.beta": [0.0, 0.0001]}])
def test_a_sweep_whose_rows_all_diverged_is_nothing_to_plot(tmp_path, axes):
    pytest.importorskip("matplotlib")
    from mpc_depth.plots import plot_sweep

    rows = DIVERGED_ROWS if axes is None else [f"{i},0.01,{b},2,0,,,," for i, b in enumerate([0.0, 0.0001])]
    folder = sweep_folder(tmp_path, rows, axes)
    (folder / "pareto.csv").write_text("")  # as a sweep with no front wrote it
    with pytest.raises(IncompleteResultError, match=r"nothing to plot: .*sweep_summary\.csv: no run of its"):
        plot_sweep(folder)
    assert not (folder / "heatmap.png").exists()


def test_cli_plot_of_a_diverged_sweep_exits_1_and_draws_the_others(tmp_path, run_folder):
    pytest.importorskip("matplotlib")
    diverged = sweep_folder(tmp_path, DIVERGED_ROWS)
    run = copy_run(run_folder, tmp_path)
    res = cli("plot", diverged, run)
    assert res.returncode == 1, res.stderr
    assert "error: nothing to plot:" in res.stderr and "Traceback" not in res.stderr
    assert (run / "trajectory.png").is_file() and not (diverged / "heatmap.png").exists()


def test_a_frontier_with_no_front_is_nothing_to_plot(tmp_path):
    pytest.importorskip("matplotlib")
    import math

    from mpc_depth.plots import plot_frontier
    from mpc_depth.studies.frontier import FrontierResult, FrontPoint

    nan = math.nan
    points = [FrontPoint("beta", 0.01, b, 0.0, 1, 0, nan, nan, nan, nan, nan, nan, b == 1e-4) for b in (0.0, 1e-4)]
    result = FrontierResult("s", "energy", "mean_abs_error", 1, 0, "closed", "clarabel", 0.01, 1e-4, points, [], [], {})
    with pytest.raises(IncompleteResultError, match="nothing to plot"):  # it was matplotlib's ValueError
        plot_frontier(result, tmp_path / "frontier.png")


# ---------------------------------------------------------------------------------------------------
# root causes 12 and 13a: an OS error names the file asked for


def test_init_on_a_full_disk_names_the_destination_and_leaves_nothing(tmp_path, monkeypatch):
    import mpc_depth
    from mpc_depth.output.shipped import configs_dir

    dest = tmp_path / "c"
    calls = {"n": 0}
    real_write, real_copy = os.write, shutil.copyfile

    def full(fd, data):  # the disk fills after five writes
        calls["n"] += 1
        if calls["n"] > 5:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    def full_copy(src, dst, **kw):  # shutil's copy as a full disk leaves it: an empty file, then ENOSPC
        calls["n"] += 1
        if calls["n"] > 5:
            open(dst, "wb").close()
            raise OSError(errno.ENOSPC, "No space left on device", str(src))
        return real_copy(src, dst, **kw)

    monkeypatch.setattr(os, "write", full)
    monkeypatch.setattr(shutil, "copyfile", full_copy)
    with pytest.raises(OutputError, match="No space left on device") as info:
        mpc_depth.init_configs(dest)
    assert str(dest) in str(info.value) and str(configs_dir()) not in str(info.value)
    assert not dest.exists() or [p for p in dest.rglob("*") if p.is_file()] == []
    monkeypatch.undo()
    assert len(mpc_depth.init_configs(dest)) > 5  # not refused as "exist already"


def test_a_figure_on_a_read_only_file_system_is_named_by_its_destination(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from mpc_depth.plots import save_figure

    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    path = tmp_path / "trajectory.png"
    real_open, real_unlink = os.open, os.unlink

    def read_only_open(p, *args, **kwargs):
        if ".tmp-" in os.fspath(p):
            raise OSError(errno.EROFS, "Read-only file system", os.fspath(p))
        return real_open(p, *args, **kwargs)

    def read_only_unlink(p, *args, **kwargs):  # even removing a file that is not there fails there
        if ".tmp-" in os.fspath(p):
            raise OSError(errno.EROFS, "Read-only file system", os.fspath(p))
        return real_unlink(p, *args, **kwargs)

    def savefig(fname, **kw):  # matplotlib opens the file by its name itself
        raise OSError(errno.EROFS, "Read-only file system", os.fspath(fname))

    monkeypatch.setattr(os, "open", read_only_open)
    monkeypatch.setattr(os, "unlink", read_only_unlink)
    monkeypatch.setattr(fig, "savefig", savefig)
    with pytest.raises(OutputError) as info:
        save_figure(fig, path)
    assert str(info.value) == f"cannot write {path}: Read-only file system"
