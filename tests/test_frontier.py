"""`frontier`: fronts, interpolation and the comparison on made-up points; the four families on a
short step through the sweep machinery (resume included); the command line; the paper step (slow)."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from conftest import PAPER
from test_cli import cli

from mpc_depth.errors import ArgumentError
from mpc_depth.studies.frontier import (
    FAMILIES,
    SUMSQ_FAMILIES,
    FrontPoint,
    compare_fronts,
    default_levels,
    energy_at,
    front,
    least_evaluated,
    run_frontier,
    single_front,
    summary_rows,
    write_frontier,
)

SHORT = [
    "duration=40.0",
    "reference.levels=[[0.0, 1.0], [20.0, 0.0]]",
    "metrics.error_window=[0.0, 40.0]",
    "metrics.steady_windows=[[5.0, 20.0], [25.0, 40.0]]",
]


def pt(family, error, joules, sumsq=None, **kw):
    return FrontPoint(
        family,
        kw.get("alpha", 0.01),
        kw.get("beta", 0.0),
        kw.get("gamma", 0.0),
        3,
        kw.get("ok", 3),
        joules,
        0.0,
        joules * 40 if sumsq is None else sumsq,
        0.0,
        error,
        0.0,
    )


def test_front_interpolation_and_budget():
    pts = [
        pt("alpha", 0.06, 900),
        pt("alpha", 0.07, 700),
        pt("alpha", 0.065, 950),  # dominated
        pt("alpha", 0.05, 500, ok=2),
    ]  # a point with a failed run is never on the front
    fr = front(pts)
    assert [(p.error_mean, p.energy_j_mean) for p in fr] == [(0.06, 900), (0.07, 700)]
    assert energy_at(fr, 0.065) == pytest.approx(800)
    assert math.isnan(energy_at(fr, 0.055)) and math.isnan(energy_at(fr, 0.075))
    assert least_evaluated(pts, 0.066) == 900 and math.isnan(least_evaluated(pts, 0.055))


def test_front_is_the_lower_convex_hull():
    # none of these points is dominated. (0.06, 850) lies below the chord (0.05, 1000)–(0.08, 600),
    # 866.7 at 0.06, so it is a vertex; (0.07, 760) and (0.075, 725) lie above the chord
    # (0.06, 850)–(0.08, 600), 725 and 662.5 there, so mixes of those two controllers beat them;
    # (0.07, 725) is on that chord (not a vertex); a duplicate point counts once
    pts = [
        pt("alpha", 0.05, 1000),
        pt("alpha", 0.06, 850),
        pt("alpha", 0.07, 760),
        pt("alpha", 0.075, 725),
        pt("alpha", 0.08, 600),
        pt("alpha", 0.08, 600),
    ]
    fr = front(pts)
    assert [(p.error_mean, p.energy_j_mean) for p in fr] == [(0.05, 1000), (0.06, 850), (0.08, 600)]
    assert energy_at(fr, 0.07) == pytest.approx(725) and energy_at(fr, 0.075) == pytest.approx(662.5)
    assert [(p.error_mean, p.energy_j_mean) for p in front(pts + [pt("alpha", 0.07, 725)])] == [
        (0.05, 1000),
        (0.06, 850),
        (0.08, 600),
    ]


def test_a_family_holding_anothers_points_never_needs_more_joules():
    """The hull of more points is nowhere higher: the electrical family, which holds the α × β
    points at γ = 0, can need no more joules than α × β wherever both fronts are defined. Straight
    lines between the non-dominated points would not keep this order."""
    rng = np.random.default_rng(12)
    for _ in range(200):
        e = np.sort(rng.uniform(0.05, 0.15, 12))
        j = np.sort(rng.uniform(300, 1500, 12))[::-1] * rng.uniform(0.9, 1.1, 12)
        small = [pt("alpha_beta", a, b) for a, b in zip(e, j)]
        # more points anywhere above the least joules (a point below them would end the larger
        # family's front, at its least joules, before the smaller one's: nothing to compare there)
        extra = [pt("electrical", a, b) for a, b in zip(rng.uniform(0.04, 0.16, 6), rng.uniform(j.min(), 1500, 6))]
        big = [pt("electrical", p.error_mean, p.energy_j_mean) for p in small] + extra
        c = compare_fronts({"alpha_beta": front(small), "electrical": front(big)}, reading="hull")["pairwise"]
        assert c["compared"] > 0 and c["never_worse"] is True, c
        s = compare_fronts({"alpha_beta": single_front(small), "electrical": single_front(big)})["pairwise"]
        assert s["compared"] > 0 and s["never_worse"] is True, s
    # the counterexample for straight lines between non-dominated points: (0.06, 820) is not
    # dominated by (0.05, 1000) or (0.07, 600), but lies above their chord (800 at 0.06)
    small = [pt("alpha_beta", 0.05, 1000), pt("alpha_beta", 0.07, 600)]
    big = [pt("electrical", p.error_mean, p.energy_j_mean) for p in small] + [pt("electrical", 0.06, 820)]
    assert energy_at(front(big), 0.06) == pytest.approx(800) == energy_at(front(small), 0.06)


def test_compare_fronts_and_levels():
    fronts = {
        "alpha": [pt("alpha", 0.05, 1000), pt("alpha", 0.07, 600)],
        "alpha_beta": [pt("alpha_beta", 0.05, 950), pt("alpha_beta", 0.07, 640)],
        "electrical": [pt("electrical", 0.05, 900), pt("electrical", 0.06, 790), pt("electrical", 0.07, 590)],
    }
    c = compare_fronts(fronts, reading="hull")["common"]
    # envelope at 0.05: 950 (α×β); at 0.06: min(800, 795) = 795; at 0.07: 600 (α)
    assert c["compared"] == 3 and c["never_worse"] is True
    assert c["max_saving_pct"] == pytest.approx(100 * 50 / 950)
    assert c["min_saving_pct"] == pytest.approx(100 * (795 - 790) / 795)
    fronts["electrical"][1] = pt("electrical", 0.06, 800)
    assert compare_fronts(fronts, reading="hull")["common"]["never_worse"] is False  # 800 > 795
    fronts["electrical"].append(pt("electrical", 0.08, 500))  # beyond the Σu² hulls: not compared
    assert compare_fronts(fronts, reading="hull")["pairwise"]["compared"] == 3
    assert default_levels(fronts, 3) == pytest.approx([0.055, 0.06, 0.065])
    rows = summary_rows([p for f in fronts.values() for p in f], [0.06])
    by = {r["family"]: r for r in rows}
    assert by["electrical"]["best_sumsq_family"] == "alpha_beta"
    # summary_rows takes each family's hull itself: (0.06, 800) lies above the electrical chord
    # (0.05, 900)–(0.07, 590), 745 at 0.06, so the hull reads 745 there, a mix of two controllers
    assert by["electrical"]["energy_j_hull"] == pytest.approx(745)
    assert by["electrical"]["saving_vs_best_sumsq_hull_pct"] == pytest.approx(100 * (795 - 745) / 795)
    assert by["electrical"]["best_sumsq_family_hull"] == "alpha_beta"
    # the single-controller reading: the best evaluated controller within 0.06, named
    e = by["electrical"]
    assert e["energy_j"] == e["energy_j_evaluated"] == 800 and e["controller_error"] == 0.06
    assert (e["controller_alpha"], e["controller_beta"], e["controller_gamma"]) == (0.01, 0.0, 0.0)
    # within 0.06 the Σu² families' best single controllers are α's 1000 and α × β's 950
    assert by["alpha_beta"]["energy_j"] == 950 and e["best_sumsq_family"] == "alpha_beta"
    assert e["saving_vs_best_sumsq_pct"] == pytest.approx(100 * (950 - 800) / 950)
    # and on single fronts the comparison names the controllers at its largest saving
    single = {f: single_front(v) for f, v in fronts.items()}
    s = compare_fronts(single)["pairwise"]
    assert s["never_worse"] is True and s["max_saving_controller"]["family"] == "electrical"
    assert s["max_saving_against"]["family"] in SUMSQ_FAMILIES


# the short frontier of the module's fixture (and its resume): 2 seeds, 2 points a family, no refinement
SHORT_FRONTIER = dict(seeds=2, points=2, overrides=SHORT, gammas=[0.0, 0.01], refine_budget=0)


@pytest.fixture(scope="module")
def short_frontier(tmp_path_factory):
    out = tmp_path_factory.mktemp("frontier")
    rows = []
    res = run_frontier(PAPER / "step.yaml", out, **SHORT_FRONTIER, on_progress=rows.append)
    return out, res, sum(rows)


def test_families_run_on_the_sweep_machinery(short_frontier):
    out, res, n_rows = short_frontier
    counts = {f: len(res.family(f)) for f in FAMILIES}
    # β: 0, 3e-3 and the scenario's 1e-4; electrical: α × β × γ for γ = 0.01 (ELECTRICAL_WITH_BETA), and
    # α × β at γ = 0
    assert counts == {"alpha": 2, "beta": 3, "alpha_beta": 6, "electrical": 6 + 6}
    assert n_rows == 2 * sum(counts.values())
    for folder in (*FAMILIES, "electrical_gamma0"):
        assert (out / folder / "sweep.csv").exists() and (out / folder / "sweep_summary.csv").exists()
    assert all(p.runs_ok == 2 for p in res.points)
    assert res.qp_solver == "daqp" and res.conic_solver == "native"
    betas = {p.beta for p in res.family("electrical") if p.gamma > 0}
    assert 0.0 in betas and len(betas) == 3  # γ > 0 with β > 0 too
    # the γ > 0 points ran on the batch path (the compiled native solver), as the γ = 0 slice
    rows = list(csv.DictReader(open(out / "electrical" / "sweep.csv")))
    assert rows and {r["path"] for r in rows} == {"batch"} and {r["solver"] for r in rows} == {"native"}
    star = [p for p in res.points if p.scenario_point]
    assert len(star) == 1 and (star[0].family, star[0].alpha, star[0].beta) == ("beta", 0.01, 1e-4)


def test_the_electrical_family_holds_every_sumsq_familys_points(short_frontier):
    """Its γ = 0 slice is α × β, which holds the alpha and beta families' points: the same loops on
    the same seeds, so the same metrics; hence its front needs no more joules than any Σu² front
    wherever both are defined (the comparison the paper step's slow test makes on the full grid)."""
    _, res, _ = short_frontier
    at_zero = {(p.alpha, p.beta): p for p in res.family("electrical") if p.gamma == 0.0}
    for f in ("alpha", "beta", "alpha_beta"):
        for p in res.family(f):
            e = at_zero[(p.alpha, p.beta)]
            assert (e.error_mean, e.energy_j_mean, e.energy_mean) == (p.error_mean, p.energy_j_mean, p.energy_mean)
    for energy in ("energy_j", "energy"):
        for reading, of in (("hull", front), ("single", single_front)):
            fronts = {f: of(res.family(f), energy) for f in FAMILIES}
            c = compare_fronts(fronts, energy, reading)["pairwise"]
            assert c["compared"] > 0 and c["never_worse"] is True, (energy, reading, c)
    assert res.check["pairwise"]["never_worse"] is True and res.check_hull["pairwise"]["never_worse"] is True


def test_files_and_resume(short_frontier, tmp_path):
    out, res, _ = short_frontier
    write_frontier(out, res)
    from mpc_depth.plots import plot_frontier

    plot_frontier(res, out / "frontier.png")
    rows = list(csv.DictReader(open(out / "frontier.csv")))
    assert {
        "family",
        "alpha",
        "beta",
        "gamma",
        "seeds",
        "energy_j_mean",
        "energy_mean",
        "mean_abs_error_mean",
        "on_front",
    } <= set(rows[0])
    assert len(rows) == len(res.points)
    summary = list(csv.DictReader(open(out / "frontier_summary.csv")))
    assert {r["family"] for r in summary} <= set(FAMILIES)
    assert json.load(open(out / "frontier.json"))["metric"] == "mean_abs_error"
    assert (out / "frontier.png").stat().st_size > 10_000
    again = []
    res2 = run_frontier(PAPER / "step.yaml", out, **SHORT_FRONTIER, resume=True, on_progress=again.append)
    assert sum(again) == 0  # every sweep was complete
    assert [(p.family, p.energy_j_mean) for p in res2.points] == [(p.family, p.energy_j_mean) for p in res.points]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"metric": "energy"}, "--error-metric: 'energy' is not an error metric"),
        ({"families": ["alpha", "gamma"]}, "--families: unknown 'gamma'"),
        ({"conic_solver": "daqp"}, "--conic-solver: 'daqp' poses no power cones"),
        ({"points": 1}, "--points: expected a whole number >= 2"),
        ({"gammas": [-1.0]}, "--gammas: expected numbers >= 0"),
        ({"gap_error": 0.0}, "--gap-error: expected a finite number > 0"),
        ({"gap_joules_pct": math.inf}, "--gap-joules: expected a finite number > 0"),
        ({"refine_budget": -1}, "--refine-budget: expected a whole number from 0"),
    ],
)
def test_bad_input(tmp_path, kwargs, message):
    with pytest.raises(ArgumentError, match=message.replace("(", r"\(").replace(")", r"\)")):
        run_frontier(PAPER / "step.yaml", tmp_path, overrides=SHORT, **kwargs)


def test_cli_end_to_end(tmp_path):
    out = tmp_path / "fr"
    args = [
        "frontier",
        PAPER / "step.yaml",
        "--seeds",
        "1",
        "--points",
        "2",
        "--families",
        "alpha,electrical",
        "--gammas",
        "0,0.01",
        "--workers",
        "1",
        "--out",
        out,
        "--no-plot",
    ]
    for o in SHORT:
        args += ["--set", o]
    res = cli(*args)
    assert res.returncode == 0, res.stderr
    assert "joules of the best single controller" in res.stdout and "no gaps remain" in res.stdout
    assert (out / "frontier.csv").exists() and not (out / "frontier.png").exists()
    again = cli(*args)
    assert again.returncode == 2 and "exists already" in again.stderr
    bad = cli("frontier", PAPER / "step.yaml", "--families", "alpha,delta", "--out", tmp_path / "x")
    assert bad.returncode == 2 and "delta" in bad.stderr
    # a budget of one point: the gaps left are said, and recorded with the tolerances
    short = [a for a in args if a not in (out,)]
    short[short.index("--out") + 1] = tmp_path / "budget"
    res = cli(*short, "--refine-budget", "1", "--gap-error", "0.0001", "--gap-joules", "0.5")
    assert res.returncode == 0, res.stderr
    assert "gaps remain" in res.stdout and "0.1 mm of error or 0.5 % of joules" in res.stdout
    record = json.load(open(tmp_path / "budget" / "frontier.json"))["refinement"]
    assert record["budget_per_family"] == 1 and record["gaps_remain"] is True
    assert (record["gap_error_m"], record["gap_joules_pct"]) == (0.0001, 0.5)
    assert all(r["added"] <= 1 for r in record["families"].values())


@pytest.mark.slow
def test_paper_step_electrical_front_never_needs_more_joules(tmp_path):
    """Acceptance, on the paper step with 3 seeds, the default grids and the default refinement: no
    gap is left on any family's single-controller front (neighbours within 0.5 mm of error or 2 % of
    joules); wherever the electrical front and a Σu² front are both defined, the best electrical
    controller needs no more joules than the best Σu² one within the same error, and the electrical
    hull none more than the best Σu² hull, at every point of either."""
    from mpc_depth.studies.frontier import GAP_ERROR, GAP_JOULES_PCT, gaps

    res = run_frontier(PAPER / "step.yaml", tmp_path, seeds=3, workers=2)
    assert res.refinement["gaps_remain"] is False, res.refinement
    for f in FAMILIES:
        fr = single_front(res.family(f))
        assert gaps(fr, GAP_ERROR, GAP_JOULES_PCT) == [], f
        for a, b in zip(fr, fr[1:]):
            near = b.error_mean - a.error_mean <= GAP_ERROR
            assert near or 100 * (a.energy_j_mean - b.energy_j_mean) / a.energy_j_mean <= GAP_JOULES_PCT, (f, a, b)
    for check in (res.check, res.check_hull):
        assert check["pairwise"]["compared"] > 0 and check["pairwise"]["never_worse"] is True, check
        assert check["common"]["never_worse"] is True
    fronts = {f: single_front(res.family(f)) for f in FAMILIES}
    for f in SUMSQ_FAMILIES:
        for p in fronts[f]:
            assert least_evaluated(res.family("electrical"), p.error_mean) <= p.energy_j_mean, (f, p)
    fr_e = fronts["electrical"]
    # it starts at an error no higher than any Σu² front's and ends at joules no higher than theirs
    assert fr_e[0].error_mean <= min(fronts[f][0].error_mean for f in SUMSQ_FAMILIES)
    assert fr_e[-1].energy_j_mean <= min(fronts[f][-1].energy_j_mean for f in SUMSQ_FAMILIES)
    # the saving at the paper's error is a named single controller with γ > 0
    best = res.check["pairwise"]["max_saving_controller"]
    assert best["family"] == "electrical" and best["gamma"] > 0


def test_frontier_files_match_the_column_reference(short_frontier):
    from mpc_depth.output.columns import expand

    out, res, _ = short_frontier
    write_frontier(out, res)
    for name in ("frontier.csv", "frontier_summary.csv"):
        with open(out / name, newline="", encoding="utf-8") as fh:
            header = next(csv.reader(fh))
        assert set(header) == set(expand(name, metrics=["mean_abs_error"])), name
