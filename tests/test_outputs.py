"""The column reference (mpc_depth/columns.py, docs/outputs.md) and the files the writers produce
name the same columns; run.json and sweep.json carry the map; a sweep row repeats with `run`."""

import csv
import dataclasses
import json

import pytest
from conftest import PAPER, ROOT

from mpc_depth.output.columns import FILES, expand, outputs_markdown, reference


def header(path) -> list[str]:
    with open(path, newline="", encoding="utf-8") as fh:
        return next(csv.reader(fh))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run with every optional trajectory column: Kalman filters, a disturbance, a thruster lag, --timing."""
    import mpc_depth

    out = tmp_path_factory.mktemp("run") / "current"
    result = mpc_depth.run(
        ROOT / "configs" / "examples" / "current.yaml",
        out=out,
        timing=True,
        overrides=["power.thruster.time_constant=0.08"],
    )
    return out, list(result.trajectories)


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    import mpc_depth

    out = tmp_path_factory.mktemp("sweep") / "sw"
    res = mpc_depth.sweep(
        PAPER / "step.yaml",
        grid={"controller.alpha": [0.01, 0.05], "controller.beta": [0.0, 1e-4]},
        seeds=2,
        overrides=["noise.dbw=30"],
        out=out,
    )
    return out, res


def test_docs_outputs_md_is_generated_from_the_reference():
    assert (ROOT / "docs" / "outputs.md").read_text(encoding="utf-8") == outputs_markdown(), (
        "docs/outputs.md is stale: run `make docs` (or python -m mpc_depth.output.columns > docs/outputs.md)"
    )


def test_every_column_has_a_unit_and_a_description():
    for file, ref in FILES.items():
        for name, col in ref.columns.items():
            assert col.description and isinstance(col.unit, str), (file, name)


def test_metrics_csv(run_dir):
    out, _ = run_dir
    assert set(header(out / "metrics.csv")) == set(FILES["metrics.csv"].columns)


def test_trajectory_csv(run_dir):
    """Every column written is in the reference, and every reference column is written for some
    variant of this run (the Kalman columns only for the variants with a filter)."""
    out, variants = run_dir
    got = set(header(out / "trajectory.csv"))
    assert got <= set(expand("trajectory.csv", variants=variants))
    for name in FILES["trajectory.csv"].columns:
        assert any(name.replace("<variant>", v) in got for v in variants), name


def test_trajectory_csv_without_the_optional_columns(tmp_path):
    import mpc_depth

    result = mpc_depth.run(PAPER / "step.yaml", out=tmp_path / "step")
    got = set(header(tmp_path / "step" / "trajectory.csv"))
    ref = expand("trajectory.csv", variants=list(result.trajectories))
    assert got <= set(ref) and {name for name, col in ref.items() if not col.when} <= got


def test_run_json_carries_the_map(run_dir):
    out, _ = run_dir
    meta = json.loads((out / "run.json").read_text())
    assert meta["columns"] == {"metrics.csv": reference("metrics.csv"), "trajectory.csv": reference("trajectory.csv")}
    assert meta["columns"]["metrics.csv"]["energy"] == {
        "unit": "N²",
        "description": FILES["metrics.csv"].columns["energy"].description,
    }


def test_sweep_files(sweep_dir):
    from mpc_depth.studies.sweep import SUMMARY_METRICS

    out, res = sweep_dir
    fields = list(res.definition.axes)
    assert set(header(out / "sweep.csv")) == set(expand("sweep.csv", fields=fields))
    assert set(header(out / "sweep_summary.csv")) == set(
        expand("sweep_summary.csv", fields=fields, metrics=SUMMARY_METRICS)
    )
    assert set(header(out / "pareto.csv")) == set(expand("pareto.csv", fields=fields, metrics=SUMMARY_METRICS))
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["columns"]["sweep.csv"] == reference("sweep.csv") and meta["set"] == ["noise.dbw=30"]


def test_stability_csv(tmp_path):
    import mpc_depth

    grid = mpc_depth.stability(alphas=[0.01], betas=[0.0, 1e-4], out=tmp_path / "s")
    assert set(header(tmp_path / "s" / "stability.csv")) == set(FILES["stability.csv"].columns)
    assert set(header(tmp_path / "s" / "margins.csv")) == set(FILES["margins.csv"].columns)
    assert [row["point"] for row in grid.margins] == ["conventional", "energy"]  # the paper's point is `energy`
    assert "margins.csv" in grid.written


def test_run_json_carries_the_margins_of_each_variant(run_dir):
    out, _ = run_dir
    meta = json.loads((out / "run.json").read_text())
    keys = set(FILES["margins.csv"].columns) - {"point", "alpha", "beta"}
    assert set(meta["margins"]) == {row["controller"] for row in meta["metrics"]}
    states = {row["controller"]: row["state"] for row in meta["metrics"]}
    assert "true" in states.values() and set(states.values()) != {"true"}  # both kinds below
    for name, margins in meta["margins"].items():
        if states[name] != "true":  # an estimate in the loop: its margins are not the true-state loop's
            assert set(margins) == {"note"} and f"{states[name]!r} state" in margins["note"]
            continue
        assert set(margins) == keys
        assert margins["closed_loop_radius"] < 1.0 and margins["gain_margin"] > 1.0


def test_solvers_csv(tmp_path):
    import mpc_depth

    mpc_depth.compare_solvers(
        PAPER / "step.yaml",
        ["closed", "daqp"],
        overrides=["compare={energy: {}}", "baseline=energy"],
        out=tmp_path / "c",
    )
    assert set(header(tmp_path / "c" / "solvers.csv")) == set(FILES["solvers.csv"].columns)


def test_tables_and_tune_columns():
    from mpc_depth.studies.reproduce import TableRow
    from mpc_depth.studies.tune import TunePoint

    row = TableRow("table_3", "step", "energy", "energy", 1.0, 1.0, 0.0, 1)
    assert set(row.as_dict()) == set(FILES["tables.csv"].columns)
    assert {f.name for f in dataclasses.fields(TunePoint)} == set(FILES["tune.csv"].columns)


def test_a_sweep_row_repeats_with_run(sweep_dir, tmp_path):
    """`mpc-depth run BASE <set> --seed <seed>` gives the row's metrics (the variant's row)."""
    import shlex

    from test_cli import cli

    out, res = sweep_dir
    row = next(
        r for r in res.rows if r["controller.alpha"] == 0.05 and r["controller.beta"] == 1e-4 and r["seed_index"] == 1
    )
    args = [
        "run",
        str(PAPER / "step.yaml"),
        *shlex.split(row["set"]),
        "--seed",
        str(row["seed"]),
        "--out",
        tmp_path / "again",
    ]
    done = cli(*args)
    assert done.returncode == 0, done.stderr
    again = {r["controller"]: r for r in csv.DictReader(open(tmp_path / "again" / "metrics.csv"))}[row["variant"]]
    for key in ("energy", "mean_abs_error", "max_abs_error", "settling_time", "seed"):
        assert float(again[key]) == pytest.approx(float(row[key]), rel=1e-9), key
