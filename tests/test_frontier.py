"""`frontier`: fronts, interpolation and the comparison on made-up points; the four families on a
short step through the sweep machinery (resume included); the command line; the paper step (slow)."""

from __future__ import annotations

import csv
import json
import math

import pytest

from conftest import PAPER
from mpc_depth.errors import ScenarioError
from mpc_depth.frontier import (FAMILIES, FrontPoint, compare_fronts, default_levels, energy_at, front,
                                least_evaluated, run_frontier, summary_rows, write_frontier)
from test_cli import cli

SHORT = ["duration=40.0", "reference.levels=[[0.0, 1.0], [20.0, 0.0]]", "metrics.error_window=[0.0, 40.0]",
         "metrics.steady_windows=[[5.0, 20.0], [25.0, 40.0]]"]


def pt(family, error, joules, sumsq=None, **kw):
    return FrontPoint(family, kw.get("alpha", 0.01), kw.get("beta", 0.0), kw.get("gamma", 0.0), 3, kw.get("ok", 3),
                      joules, 0.0, joules * 40 if sumsq is None else sumsq, 0.0, error, 0.0)


def test_front_interpolation_and_budget():
    pts = [pt("alpha", 0.06, 900), pt("alpha", 0.07, 700), pt("alpha", 0.065, 950),  # dominated
           pt("alpha", 0.05, 500, ok=2)]  # a point with a failed run is never on the front
    fr = front(pts)
    assert [(p.error_mean, p.energy_j_mean) for p in fr] == [(0.06, 900), (0.07, 700)]
    assert energy_at(fr, 0.065) == pytest.approx(800)
    assert math.isnan(energy_at(fr, 0.055)) and math.isnan(energy_at(fr, 0.075))
    assert least_evaluated(pts, 0.066) == 900 and math.isnan(least_evaluated(pts, 0.055))


def test_compare_fronts_and_levels():
    fronts = {"alpha": [pt("alpha", 0.05, 1000), pt("alpha", 0.07, 600)],
              "alpha_beta": [pt("alpha_beta", 0.05, 950), pt("alpha_beta", 0.07, 640)],
              "electrical": [pt("electrical", 0.05, 900), pt("electrical", 0.06, 790), pt("electrical", 0.07, 590)]}
    c = compare_fronts(fronts)["common"]
    # envelope at 0.05: 950 (α×β); at 0.06: min(800, 795) = 795; at 0.07: 600 (α)
    assert c["compared"] == 3 and c["never_worse"] is True
    assert c["max_saving_pct"] == pytest.approx(100 * 50 / 950)
    assert c["min_saving_pct"] == pytest.approx(100 * (795 - 790) / 795)
    fronts["electrical"][1] = pt("electrical", 0.06, 800)
    assert compare_fronts(fronts)["common"]["never_worse"] is False  # 800 > 795
    fronts["electrical"].append(pt("electrical", 0.08, 500))  # beyond the Σu² fronts: not compared
    assert compare_fronts(fronts)["pairwise"]["compared"] == 3
    assert default_levels(fronts, 3) == pytest.approx([0.055, 0.06, 0.065])
    rows = summary_rows([p for f in fronts.values() for p in f], [0.06])
    by = {r["family"]: r for r in rows}
    assert by["electrical"]["best_sumsq_family"] == "alpha_beta"
    assert by["electrical"]["saving_vs_best_sumsq_pct"] == pytest.approx(100 * (795 - 800) / 795)


@pytest.fixture(scope="module")
def short_frontier(tmp_path_factory):
    out = tmp_path_factory.mktemp("frontier")
    rows = []
    res = run_frontier(PAPER / "step.yaml", out, seeds=2, points=2, overrides=SHORT, gammas=[0.0, 0.01],
                       on_progress=rows.append)
    return out, res, sum(rows)


def test_families_run_on_the_sweep_machinery(short_frontier):
    out, res, n_rows = short_frontier
    counts = {f: len(res.family(f)) for f in FAMILIES}
    assert counts == {"alpha": 2, "beta": 3, "alpha_beta": 6, "electrical": 4}  # β: 0, 3e-3 and the scenario's 1e-4
    assert n_rows == 2 * sum(counts.values())
    for f in FAMILIES:
        assert (out / f / "sweep.csv").exists() and (out / f / "sweep_summary.csv").exists()
    assert all(p.runs_ok == 2 for p in res.points)
    assert res.qp_solver == "daqp" and res.conic_solver == "clarabel"
    # γ = 0 of the electrical family is the α family: the same loops to 1e-6 N, so the same metrics
    for a in res.family("alpha"):
        (e,) = [p for p in res.family("electrical") if p.alpha == a.alpha and p.gamma == 0.0]
        assert e.error_mean == pytest.approx(a.error_mean, rel=1e-6)
        assert e.energy_j_mean == pytest.approx(a.energy_j_mean, rel=1e-6)
    star = [p for p in res.points if p.scenario_point]
    assert len(star) == 1 and (star[0].family, star[0].alpha, star[0].beta) == ("beta", 0.01, 1e-4)


def test_files_and_resume(short_frontier, tmp_path):
    out, res, _ = short_frontier
    write_frontier(out, res, plot=True)
    rows = list(csv.DictReader(open(out / "frontier.csv")))
    assert {"family", "alpha", "beta", "gamma", "seeds", "energy_j_mean", "energy_mean", "mean_abs_error_mean",
            "on_front"} <= set(rows[0])
    assert len(rows) == len(res.points)
    summary = list(csv.DictReader(open(out / "frontier_summary.csv")))
    assert {r["family"] for r in summary} <= set(FAMILIES)
    assert json.load(open(out / "frontier.json"))["metric"] == "mean_abs_error"
    assert (out / "frontier.png").stat().st_size > 10_000
    again = []
    res2 = run_frontier(PAPER / "step.yaml", out, seeds=2, points=2, overrides=SHORT, gammas=[0.0, 0.01],
                        resume=True, on_progress=again.append)
    assert sum(again) == 0  # every sweep was complete
    assert [(p.family, p.energy_j_mean) for p in res2.points] == [(p.family, p.energy_j_mean) for p in res.points]


@pytest.mark.parametrize("kwargs, message", [
    ({"metric": "energy"}, "--error-metric: 'energy' is not an error metric"),
    ({"families": ["alpha", "gamma"]}, "--families: unknown 'gamma'"),
    ({"conic_solver": "daqp"}, "--conic-solver: 'daqp' poses no power cones"),
    ({"points": 1}, "--points: expected a whole number >= 2"),
    ({"gammas": [-1.0]}, "--gammas: expected numbers >= 0"),
])
def test_bad_input(tmp_path, kwargs, message):
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(").replace(")", r"\)")):
        run_frontier(PAPER / "step.yaml", tmp_path, overrides=SHORT, **kwargs)


def test_cli_end_to_end(tmp_path):
    out = tmp_path / "fr"
    args = ["frontier", PAPER / "step.yaml", "--seeds", "1", "--points", "2", "--families", "alpha,electrical",
            "--gammas", "0,0.01", "--workers", "1", "--out", out, "--no-plot"]
    for o in SHORT:
        args += ["--set", o]
    res = cli(*args)
    assert res.returncode == 0, res.stderr
    assert "joules needed" in res.stdout and (out / "frontier.csv").exists() and not (out / "frontier.png").exists()
    again = cli(*args)
    assert again.returncode == 2 and "exists already" in again.stderr
    bad = cli("frontier", PAPER / "step.yaml", "--families", "alpha,delta", "--out", tmp_path / "x")
    assert bad.returncode == 2 and "delta" in bad.stderr


@pytest.mark.slow
def test_paper_step_electrical_front_against_the_alpha_front(tmp_path):
    """The electrical family holds the α family (γ = 0), so at each of the α front's points the
    electrical front needs no more joules; the saving against the best Σu² family is reported."""
    res = run_frontier(PAPER / "step.yaml", tmp_path, seeds=3, workers=2)
    fr_e = front(res.family("electrical"))
    for p in front(res.family("alpha")):
        j = energy_at(fr_e, p.error_mean)
        if math.isfinite(j):
            assert j <= p.energy_j_mean * (1 + 1e-6)  # γ = 0 runs the same loops to 1e-6 N
    assert res.check["common"]["compared"] > 0


def test_frontier_files_match_the_column_reference(short_frontier):
    from mpc_depth.columns import expand

    out, res, _ = short_frontier
    write_frontier(out, res, plot=False)
    for name in ("frontier.csv", "frontier_summary.csv"):
        with open(out / name, newline="", encoding="utf-8") as fh:
            header = next(csv.reader(fh))
        assert set(header) == set(expand(name, metrics=["mean_abs_error"])), name
