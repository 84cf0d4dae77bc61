"""Sweeps: grid parsing, bad sweep files, determinism across executors, kill and resume, the front."""

import csv
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, ROOT, timeout
from test_cli import ENTRY, cli

from mpc_depth.errors import ScenarioError
from mpc_depth.studies.sweep import load_sweep, make_sweep, noise_seed, parse_axis, run_sweep


@pytest.mark.parametrize(
    "spec,expected",
    [
        ([0, 1e-4, 1e-3], [0, 1e-4, 1e-3]),
        ({"linspace": [0, 1, 3]}, [0.0, 0.5, 1.0]),
        ({"logspace": [-2, 0, 3]}, [0.01, 0.1, 1.0]),
        ([0, {"logspace": [-1, 0, 2]}], [0, 0.1, 1.0]),
        ("0:0.01:3", [0.0, 0.005, 0.01]),
        ("log:-2:0:3", [0.01, 0.1, 1.0]),
        ("1,2,osqp", [1, 2, "osqp"]),
        (0.5, [0.5]),
    ],
)
def test_parse_axis(spec, expected):
    got = parse_axis(spec, "grid.x")
    assert len(got) == len(expected)
    for g, e in zip(got, expected):
        assert g == pytest.approx(e) if isinstance(e, float) else g == e


@pytest.mark.parametrize(
    "spec,message",
    [
        ([], "empty list"),
        ({"linspace": [0, 1, 0]}, "count must be"),
        ("0:1", "START:STOP:COUNT"),
        ({"range": [0, 1]}, "linspace"),
        ({"linspace": [0, ".nan", 2]}, "finite"),
    ],
)
def test_parse_axis_errors(spec, message):
    with pytest.raises(ScenarioError, match=message):
        parse_axis(spec, "grid.x")


def test_the_shipped_sweep_file():
    sw = load_sweep(ROOT / "configs" / "sweeps" / "alpha_beta.yaml")
    assert len(sw.cells) == 400 and sw.seeds == [0, 1, 2] and sw.variant == "energy" and sw.baseline == "conventional"
    alphas, betas = sw.axes["controller.alpha"], sw.axes["controller.beta"]
    assert alphas[0] == pytest.approx(0.01) and alphas[-1] == pytest.approx(0.5, rel=1e-5)
    assert betas[0] == 0.0 and any(b == pytest.approx(1e-4, rel=1e-9) for b in betas)


def write(tmp_path, text, name="sweep.yaml"):
    path = tmp_path / name
    path.write_text(text.replace("BASE", str(PAPER / "sine.yaml")))
    return path


@pytest.mark.parametrize(
    "body,message",
    [
        ("base: BASE\ngrid: {controller.beta: [0, 1]}\nseedz: 2\n", "unknown field(s) 'seedz'"),
        ("base: BASE\ngrid: {controller.betaa: [0, 1]}\n", "betaa"),
        ("base: BASE\ngrid: {controller.beta: []}\n", "empty list"),
        ("base: BASE\ngrid: {controller.beta: {linspace: [0, 1, 0]}}\n", "count must be"),
        ("base: BASE\ngrid: {controller.beta: [0, 1]}\nseeds: 0\n", "zero seeds"),
        ("base: nope.yaml\ngrid: {controller.beta: [0]}\n", "no scenario file"),
        ("base: BASE\ngrid: {controller.beta: [-1]}\n", "controller.beta"),
        ("base: BASE\ngrid: {}\n", "grid"),
        ("base: BASE\ngrid: {controller.beta: [0]}\nvariant: nope\n", "allowed: conventional, energy"),
    ],
)
def test_bad_sweep_files(tmp_path, body, message):
    path = write(tmp_path, body)
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_sweep(path)
    res = cli("sweep", path, "--out", tmp_path / "out", "--no-plot")
    assert res.returncode == 2 and str(path.name) in res.stderr and "Traceback" not in res.stderr


def small_sweep(**kw):
    return make_sweep(
        PAPER / "sine.yaml", {"controller.alpha": [0.01, 0.1], "controller.beta": [0.0, 1e-4, 1e-3]}, seeds=2, **kw
    )


def sweep_text(out):
    return (Path(out) / "sweep.csv").read_text()


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    result = run_sweep(small_sweep(), out, workers=1)
    return out, result


def test_rows_do_not_depend_on_workers_or_executor(serial_run, tmp_path):
    from dataclasses import replace

    from mpc_depth.studies.sweep import useful_workers

    out1, result = serial_run
    assert len(result.rows) == 12 and result.statuses == {"ok": 12}
    # the one-run path in a pool of 2 processes, against itself in one process
    slow = replace(small_sweep(), fast=False)
    assert useful_workers(slow, 12, 2) == 2
    ref, two = tmp_path / "slow1", tmp_path / "slow2"
    ref.mkdir()
    two.mkdir()
    run_sweep(slow, ref, workers=1)
    run_sweep(slow, two, workers=2)
    assert sweep_text(two) == sweep_text(ref)
    # the batch path: a small sweep stays in one process, a large one would use both
    assert useful_workers(small_sweep(), 12, 2) == 1 and useful_workers(small_sweep(), 10_000, 2) == 2
    out2 = tmp_path / "two"
    out2.mkdir()
    run_sweep(small_sweep(), out2, workers=2)
    assert sweep_text(out2) == sweep_text(out1)

    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        out3 = tmp_path / "dask"
        out3.mkdir()
        run_sweep(small_sweep(), out3, scheduler=cluster.scheduler_address)
    assert sweep_text(out3) == sweep_text(out1)


def test_rows_match_single_runs(serial_run):
    """A sweep row is the same closed loop as `run` with the cell's values and the row's seed."""
    from mpc_depth.config import load_scenario
    from mpc_depth.studies.experiment import run_scenario

    _, result = serial_run
    row = result.rows[4]  # cell 2 (alpha 0.01, beta 1e-3), seed index 0
    sc = load_scenario(
        PAPER / "sine.yaml",
        [f"controller.alpha={row['controller.alpha']}", f"controller.beta={row['controller.beta']}"],
    )
    single = {r["controller"]: r for r in run_scenario(sc, seed=int(row["seed"])).rows}
    assert float(row["energy"]) == single["energy"]["energy"]
    assert float(row["baseline_energy"]) == single["conventional"]["energy"]
    assert float(row["reduction_pct"]) == pytest.approx(single["energy"]["reduction_pct"], rel=1e-12)


def spawned_seed(root_seed, *key):
    """The documented derivation worked through numpy's own spawning: child key[0] of
    SeedSequence(root_seed), then its child key[1], ..., its first 64-bit word shifted to 63 bits."""
    seq = np.random.SeedSequence(root_seed)
    for k in key:
        seq = seq.spawn(k + 1)[k]
    word = int(seq.generate_state(1, np.uint64)[0])
    return word >> 1


@pytest.mark.parametrize("root_seed", [0, 7, 2**40 + 3])
def test_noise_seed_is_the_documented_seed_sequence_value(root_seed):
    for j in (0, 1, 5):
        expected = spawned_seed(root_seed, j)
        assert noise_seed(root_seed, j) == expected and 0 <= expected < 2**63
        for cell in (0, 3):
            assert noise_seed(root_seed, j, cell) == spawned_seed(root_seed, cell, j)


def test_common_and_per_cell_streams_give_the_rows_their_seeds(serial_run):
    """noise_streams: common gives seed j of SeedSequence(0) to every cell; per_cell spawns (cell, j)."""
    _, result = serial_run
    for r in result.rows:
        assert int(r["seed"]) == spawned_seed(0, int(r["seed_index"])), r["cell"]
    per_cell = small_sweep(noise_streams="per_cell")
    for cell in range(len(per_cell.cells)):
        for j in per_cell.seeds:
            assert per_cell.seed_for(cell, j) == spawned_seed(0, cell, j)
    assert small_sweep(root_seed=9).seed_for(4, 1) == spawned_seed(9, 1)


def test_a_sweep_row_draws_its_noise_from_its_seed(serial_run):
    """The row's seed seeds numpy's default generator: the measured-depth noise is σ · standard normals
    (σ = 28 dB in mm²: 10^(28/20) mm), so the one-run path fed that noise gives the row's energy."""
    from mpc_depth.config import load_scenario
    from mpc_depth.loop.simulate import simulate_variant

    _, result = serial_run
    row = result.rows[3]  # cell 1 (alpha 0.01, beta 1e-4), seed index 1
    assert (row["controller.alpha"], row["controller.beta"], row["seed_index"]) == ("0.01", "0.0001", "1")
    sc = load_scenario(PAPER / "sine.yaml", ["controller.alpha=0.01", "controller.beta=1e-4"])
    noise = np.random.default_rng(int(row["seed"])).standard_normal(sc.n_samples) * 10 ** (28 / 20) * 1e-3
    tr = simulate_variant(sc, "energy", sc.variant("energy"), seed=int(row["seed"]))
    np.testing.assert_allclose(tr.y - tr.z, noise, rtol=0, atol=1e-15)
    assert float(row["energy"]) == pytest.approx(float(tr.u @ tr.u), rel=1e-9)  # the batch path: equal to 1e-9


SWEEP_FILE = "base: BASE\ngrid:\n  controller.alpha: [0.01, 0.1]\n  controller.beta: [0.0, 1.0e-4, 1.0e-3]\nseeds: 2\n"


@pytest.mark.parametrize(
    "kept, torn", [(0, ""), (0, "first"), (1, ""), (5, "last"), (6, "first"), (11, "last"), (12, ""), (3, "ended")]
)
def test_resume_after_any_partial_file_gives_the_same_rows(serial_run, tmp_path, kept, torn):
    """An interrupted sweep leaves its header, the first `kept` rows (in the order the one-worker run
    writes them: (cell, seed) order) and perhaps a torn line: cut early, cut in its last value (the
    fields after it, empty here, lost), or cut early and then ended by a newline (a short row).
    Resuming runs exactly the missing rows and gives the bytes of the uninterrupted run."""
    out1, _ = serial_run
    lines = sweep_text(out1).splitlines(keepends=True)
    header, rows = lines[0], lines[1:]
    assert len(rows) == 12
    out = tmp_path / "partial"
    out.mkdir()
    (out / "sweep.json").write_text((out1 / "sweep.json").read_text())
    text = header + "".join(rows[:kept])
    if torn == "first":
        text += rows[kept][:20]
    elif torn == "ended":
        text += rows[kept][:20] + "\n"
    elif torn == "last":
        text += rows[kept].rstrip("\n").rstrip(",")[:-1]  # ",false," -> ",fals": the last value cut short
    (out / "sweep.csv").write_text(text)
    started = []
    result = run_sweep(
        small_sweep(), out, workers=1, resume=True, on_start=lambda todo, done: started.append((todo, done))
    )
    assert started == [(12 - kept, kept)]
    assert result.ran == 12 - kept
    assert sweep_text(out) == sweep_text(out1)


def test_a_torn_row_with_every_field_is_run_again(tmp_path):
    """A row that ran ends in a value (its du_peak), so a kill can leave a last line with every field
    and that value cut short: it is no row, and resuming runs it again (here the ok row, written after
    the diverged one, as a worker may finish them)."""
    sw = make_sweep(
        PAPER / "step.yaml", {"plant.quadratic_damping": [-41.8985, -1e4]}, seeds=1, overrides=["controller.u_max=1e5"]
    )
    whole = tmp_path / "whole"
    whole.mkdir()
    assert run_sweep(sw, whole, workers=1).statuses == {"ok": 1, "diverged": 1}
    header, first, last = sweep_text(whole).splitlines(keepends=True)
    torn = first.rstrip("\n")[:-1]
    assert torn.count(",") == header.count(",") and not first.rstrip("\n").endswith(",")
    out = tmp_path / "torn"
    out.mkdir()
    (out / "sweep.json").write_text((whole / "sweep.json").read_text())
    (out / "sweep.csv").write_text(header + last + torn)
    result = run_sweep(sw, out, workers=1, resume=True)
    assert result.ran == 1 and sweep_text(out) == sweep_text(whole)


def test_killed_and_resumed_sweep_gives_the_same_rows(serial_run, tmp_path):
    """SIGKILL the command line wherever it has got to (after its first rows, or after it finished on a
    fast machine), then --resume with two workers: the bytes of the uninterrupted run. Where the kill
    lands is not asserted; test_resume_after_any_partial_file_gives_the_same_rows covers every count."""
    out1, _ = serial_run
    sweep_file = write(tmp_path, SWEEP_FILE)
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [ENTRY, "sweep", str(sweep_file), "--out", str(out), "--workers", "1", "--no-plot"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    csv_path = out / "sweep.csv"
    try:
        deadline = time.monotonic() + timeout(120)
        while proc.poll() is None and time.monotonic() < deadline:
            if csv_path.exists() and csv_path.read_text().count("\n") >= 2:  # the header and a row
                break
            time.sleep(0.01)
        assert proc.poll() is not None or time.monotonic() < deadline, "the sweep wrote no row in time"
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    partial = csv_path.read_text().count("\n") - 1
    assert 1 <= partial <= 12, partial
    with open(csv_path, "a") as fh:  # a row torn by the kill
        fh.write("7,1,0.1,ok,,energy,paper-si")
    res = cli("sweep", sweep_file, "--out", out, "--resume", "--workers", "2", "--no-plot")
    assert res.returncode == 0, res.stderr
    assert f"resuming: {partial} rows already in sweep.csv, {12 - partial} to run" in res.stderr
    assert sweep_text(out) == sweep_text(out1)


def test_resume_refuses_another_sweep(serial_run, tmp_path):
    out1, _ = serial_run
    other = make_sweep(PAPER / "sine.yaml", {"controller.beta": [0.0, 2e-3]}, seeds=2)
    with pytest.raises(ScenarioError, match="different sweep"):
        run_sweep(other, out1, resume=True)


def test_pareto_csv_holds_exactly_the_non_dominated_cells(serial_run):
    out, result = serial_run
    summary = list(csv.DictReader(open(out / "sweep_summary.csv")))
    front = {int(r["cell"]) for r in csv.DictReader(open(out / "pareto.csv"))}
    pts = {int(r["cell"]): (float(r["energy_mean"]), float(r["mean_abs_error_mean"])) for r in summary}
    for c, (e, err) in pts.items():
        dominated = any(e2 <= e and r2 <= err and (e2 < e or r2 < err) for c2, (e2, r2) in pts.items() if c2 != c)
        assert (c in front) == (not dominated), c
    assert sum(r["knee"] == "true" for r in csv.DictReader(open(out / "pareto.csv"))) == 1


def test_a_failing_cell_is_a_row_not_a_crash(tmp_path):
    sw = make_sweep(
        PAPER / "step.yaml",
        {"controller.solver_options.iter_limit": [1, 10000]},
        seeds=1,
        overrides=["controller.solver=daqp", "controller.on_failure=raise"],
    )
    result = run_sweep(sw, tmp_path, workers=1)
    statuses = [r["status"] for r in result.rows]
    assert statuses == ["error", "ok"]
    assert "SolverFailedError" in result.rows[0]["error"] and "step 0" in result.rows[0]["error"]
    assert result.summary[0]["runs_ok"] == 0 and np.isnan(result.summary[0]["energy_mean"])


def _fresh_and_read_back(sw, tmp_path, workers):
    """A fresh sweep (summarised from its chunks' digests, rows not read back) and finish_sweep
    on a copy of its sweep.csv (the rows read back and summarised): the files must be the same
    bytes, and the results the same."""
    import math
    import shutil

    from mpc_depth.studies.sweep import finish_sweep

    fresh, again = tmp_path / "fresh", tmp_path / "again"
    fresh.mkdir()
    result = run_sweep(sw, fresh, workers=workers)
    assert result._rows is None  # summarised from the digests: nothing read back
    shutil.copytree(fresh, again)
    for name in ("sweep_summary.csv", "pareto.csv"):
        (again / name).unlink()
    reread = finish_sweep(sw, again)
    assert reread._rows is not None
    for name in ("sweep.csv", "sweep_summary.csv", "pareto.csv"):
        assert (fresh / name).read_bytes() == (again / name).read_bytes(), name
    assert (result.statuses, result.paths, result.n_rows, result.n_keys) == (
        reread.statuses,
        reread.paths,
        reread.n_rows,
        reread.n_keys,
    )
    same = lambda a, b: a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))  # noqa: E731  # a one-line helper reads best as a lambda
    for a, b in zip(result.summary, reread.summary, strict=True):
        assert a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    assert [r["cell"] for r in result.front] == [r["cell"] for r in reread.front]
    assert result.rows == reread.rows and len(result.rows) == sw.n_runs
    return result, fresh


def test_the_summaries_from_the_chunks_equal_those_of_the_rows_read_back(tmp_path):
    # failed, diverged and ok rows, two seeds, two workers
    sw = make_sweep(
        PAPER / "step.yaml",
        {"controller.solver_options.iter_limit": [1, 10000], "plant.quadratic_damping": [-41.8985, -1e4]},
        seeds=2,
        overrides=["controller.solver=daqp", "controller.on_failure=raise", "controller.u_max=1e5"],
    )
    result, _ = _fresh_and_read_back(sw, tmp_path, workers=2)
    assert set(result.statuses) == {"ok", "error", "diverged"}


def test_the_chunks_summaries_sum_seeds_in_the_files_order(tmp_path):
    # seed indices given out of order: a cell's seeds are summed in sweep.csv's order (by seed_index),
    # else the means differ in the last bits from the rows read back
    sw = make_sweep(
        PAPER / "sine.yaml",
        {
            "controller.alpha": parse_axis({"logspace": [-2, -0.30103, 6]}, "a"),
            "controller.beta": [0.0, 1e-5, 1e-4, 1e-3],
        },
        seeds=[4, 0, 2, 1, 3],
    )
    _fresh_and_read_back(sw, tmp_path, workers=1)


def test_a_cell_with_more_seeds_than_a_chunk_is_summarised_whole(tmp_path):
    # one cell's 40 seeds in chunks of 5 on two workers (both busy): the cell's rows from every
    # chunk, summed together in the file's order
    sw = make_sweep(
        PAPER / "step.yaml",
        {"controller.beta": [1e-4]},
        seeds=40,
        overrides=["controller.solver=daqp", "controller.solver_options.iter_limit=1000"],
    )
    result, _ = _fresh_and_read_back(sw, tmp_path, workers=2)
    assert result.summary[0]["runs"] == 40 and result.paths == {"single": 40}


def test_rows_read_after_the_folder_is_gone_say_so(tmp_path):
    import shutil

    from mpc_depth.errors import OutputError

    sw = make_sweep(PAPER / "sine.yaml", {"controller.beta": [0.0, 1e-4]}, seeds=1)
    result = run_sweep(sw, tmp_path / "s" if (tmp_path / "s").mkdir() is None else None, workers=1)
    shutil.rmtree(tmp_path / "s")
    with pytest.raises(OutputError, match="sweep.csv: gone since the sweep finished"):
        result.rows
    assert result.n_rows == 2 and len(result.summary) == 2
    # a folder reused by another sweep (--force): its rows are not this result's
    (tmp_path / "t").mkdir()
    result = run_sweep(sw, tmp_path / "t", workers=1)
    other = make_sweep(PAPER / "sine.yaml", {"controller.beta": [0.0, 1e-3, 1e-2]}, seeds=1)
    (tmp_path / "t" / "sweep.csv").unlink()
    run_sweep(other, tmp_path / "t", workers=1)
    with pytest.raises(OutputError, match="sweep.csv: changed since the sweep finished"):
        result.rows


def test_a_diverging_cell_is_flagged(tmp_path):
    # negative quadratic damping beyond what the thrust limit can hold: the plant runs away, and the
    # row says when the loop stopped
    sw = make_sweep(
        PAPER / "step.yaml", {"plant.quadratic_damping": [-41.8985, -1e4]}, seeds=1, overrides=["controller.u_max=1e5"]
    )
    result = run_sweep(sw, tmp_path, workers=1)
    assert [r["status"] for r in result.rows] == ["ok", "diverged"]
    assert result.rows[0]["diverged_at"] == "" and 0.0 < float(result.rows[1]["diverged_at"]) < 400.0
    assert result.summary[1]["runs_ok"] == 0


def test_pareto_on_electrical_energy(tmp_path):
    sw = make_sweep(PAPER / "sine.yaml", {"controller.beta": [0.0, 1e-4, 1e-3]}, seeds=1, pareto_x="energy_j")
    result = run_sweep(sw, tmp_path, workers=1)
    joules = [s["energy_j_mean"] for s in result.summary]
    assert joules == sorted(joules, reverse=True)  # more β, fewer joules on the sine
    assert len(result.front) == 3
    with pytest.raises(ScenarioError, match="not a metric column"):
        make_sweep(PAPER / "sine.yaml", {"controller.beta": [0.0]}, pareto_x="joules")


def test_a_grid_larger_than_the_kept_settings_gives_the_same_rows(tmp_path, monkeypatch):
    # a controller grid keeps its cells' settings for CELL_SETTINGS_KEPT cells; past that they are
    # worked out again when a run needs them: the rows must not change
    from mpc_depth.studies.sweep import definition

    axes = {"controller.beta": [0.0, 1e-4, 1e-3, 3e-3, 1e-2], "controller.alpha": [0.01, 0.05]}
    kept, small = tmp_path / "kept", tmp_path / "small"
    kept.mkdir()
    small.mkdir()
    run_sweep(make_sweep(PAPER / "step.yaml", axes, seeds=1), kept, workers=1)
    monkeypatch.setattr(definition, "CELL_SETTINGS_KEPT", 3)
    sw = make_sweep(PAPER / "step.yaml", axes, seeds=1)
    assert len(sw._settings) <= 3
    run_sweep(sw, small, workers=1)
    for name in ("sweep.csv", "sweep_summary.csv", "pareto.csv"):
        assert (kept / name).read_bytes() == (small / name).read_bytes(), name


def test_spawned_workers_give_the_forked_workers_rows(tmp_path, monkeypatch):
    # where the platform cannot fork, workers are spawned and get the sweep pickled with each chunk
    # (no inherited caches, settings or compiled loop): the same files
    from dataclasses import replace

    from mpc_depth.studies.sweep import executors

    sw = replace(make_sweep(PAPER / "step.yaml", {"controller.beta": [0.0, 1e-4, 1e-3]}, seeds=2), fast=False)
    forked, spawned = tmp_path / "forked", tmp_path / "spawned"
    forked.mkdir()
    spawned.mkdir()
    run_sweep(sw, forked, workers=2)
    monkeypatch.setattr(executors, "START_METHOD", "spawn")
    run_sweep(replace(sw), spawned, workers=2)
    for name in ("sweep.csv", "sweep_summary.csv", "pareto.csv"):
        assert (forked / name).read_bytes() == (spawned / name).read_bytes(), name
