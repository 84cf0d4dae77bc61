"""`reproduce`: the published numbers as data, and the comparison table."""

import csv
import math

import pytest
from conftest import PAPER
from test_cli import cli

from mpc_depth.studies.reproduce import PUBLISHED_ROUNDING, TableRow, load_published, reproduce_tables, tables_markdown


def test_every_table_is_present_and_consistent():
    data = load_published()
    tables = data["tables"]
    assert sorted(tables) == ["table_3", "table_4", "table_5", "table_6", "table_7"]
    for name, spec in tables.items():
        assert (PAPER / spec["scenario"]).is_file()
        for metric, values in spec["rows"].items():
            assert metric in PUBLISHED_ROUNDING
            assert len(values) == len(spec["columns"]), (name, metric)
        if "uncertainty" in spec:
            assert len(spec["uncertainty"]) == len(spec["columns"])
    # spot checks against the paper's text
    assert tables["table_3"]["rows"]["energy"] == [69813, 46141]
    assert tables["table_3"]["rows"]["reduction_pct"][1] == 33.91
    assert tables["table_6"]["rows"]["energy"][0] == 114460
    assert tables["table_7"]["rows"]["reduction_pct"][-1] == 26.22
    assert data["settings"]["table_2"]["beta"] == 1e-4 and data["settings"]["table_1"]["prediction_horizon"] == 80


def test_published_reductions_follow_eq_29_from_the_published_energies():
    for spec in load_published()["tables"].values():
        energy, reduction = spec["rows"]["energy"], spec["rows"]["reduction_pct"]
        for e, r in zip(energy[1:], reduction[1:]):
            assert 100 * (energy[0] - e) / energy[0] == pytest.approx(r, abs=0.006)


def test_within_uses_two_std_and_the_published_rounding():
    row = TableRow("t", "x", "settling_time", "c", 12.67, 12.6667, 0.0, 20)
    assert row.within  # 12.6667 rounds to the published 12.67
    assert not TableRow("t", "x", "energy", "c", 69813, 71000, 500, 20).within
    assert TableRow("t", "x", "energy", "c", 69813, 70500, 400, 20).within
    assert TableRow("t", "x", "reduction_pct", "c", None, 1.0, 0.1, 20).within is None


def test_reproduce_tables_with_few_seeds(tmp_path):
    rows = reproduce_tables(PAPER, 2, tmp_path, workers=1)
    assert {r.table for r in rows} == {"table_3", "table_4", "table_5", "table_6", "table_7"}
    assert all(r.n == 2 and math.isfinite(r.mean) for r in rows)
    by = {(r.table, r.metric, r.column): r for r in rows}
    assert 30 < by[("table_3", "reduction_pct", "energy")].mean < 40
    # the uncertain plant is slower: more energy for the same tracking (Table 6's trend)
    e = [by[("table_6", "energy", f"energy x={x}")].mean for x in ("0", "0.1", "0.3", "0.5")]
    assert e == sorted(e)
    text = tables_markdown(rows, 2)
    assert "## Table 3" in text and "| energy Σu² (N²) | conventional | 69,813 |" in text


def test_reproduce_command(tmp_path):
    res = cli("reproduce", "--seeds", "2", "--workers", "1", "--out", tmp_path / "rep", "--paper-dir", PAPER)
    assert res.returncode == 0, res.stderr
    assert "Table 3" in res.stdout and "published values lie within" in res.stdout
    rows = list(csv.DictReader(open(tmp_path / "rep" / "tables.csv")))
    assert len(rows) == 61 and {"published", "mean", "std", "within_2std"} <= set(rows[0])
    from test_plots import TWO_VARIANTS_POWER, assert_png

    for name in ("step", "sine", "triangle"):  # the run folders' figures, with the power panel
        assert_png(tmp_path / "rep" / "figures" / name / "trajectory.png", size=TWO_VARIANTS_POWER)
