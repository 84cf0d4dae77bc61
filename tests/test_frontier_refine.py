"""`frontier`'s adaptive refinement: bisecting the knobs between neighbours of a single-controller
front that are further apart than the tolerances, on made-up families whose evaluation is injected
(no simulation): a known gap closed, the budget stopping it with the gap recorded, a gap no
bisection fills; the copies into the families that hold another's points; and once through the
sweep machinery on a short step."""

from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace

import pytest
from conftest import PAPER
from test_frontier import SHORT  # the same short step

from mpc_depth.studies.frontier import (
    GAP_ERROR,
    GAP_JOULES_PCT,
    FrontPoint,
    between,
    bisections,
    compare_fronts,
    gaps,
    refine_families,
    refine_family,
    refinement_record,
    run_frontier,
    single_front,
    write_frontier,
)

LO, HI = 0.01, 0.5


def u_of(alpha: float) -> float:
    return math.log(alpha / LO) / math.log(HI / LO)


def smooth(family: str, knobs) -> FrontPoint:
    """A family whose error rises 20 mm and whose joules fall by half as α goes 0.01 → 0.5 (log),
    steepest at the low end: every α is on its front."""
    a, b, g = knobs
    u = u_of(a)
    return FrontPoint(family, a, b, g, 3, 3, 1000.0 - 500.0 * math.sqrt(u), 1.0, 0.0, 0.0, 0.05 + 0.02 * u, 1e-4)


class Recorder:
    """An injected evaluation: records each round's knobs, returns `model(knobs)` for each."""

    def __init__(self, model, family="alpha"):
        self.model, self.family, self.calls = model, family, []

    def __call__(self, knobs, rnd):
        self.calls.append((rnd, list(knobs)))
        return [self.model(self.family, k) for k in knobs]


def test_bisection_is_in_log_space_and_leaves_equal_knobs_alone():
    a, b = (0.01, 0.0, 0.0), (0.04, 2e-4, 0.0)
    assert between(a, b, 0.5) == pytest.approx((0.02, 1e-4, 0.0))  # √(0.01·0.04); 0 → 2e-4 linearly
    assert between((0.01, 1e-6, 0.0), (0.01, 1e-2, 0.0), 0.5)[0] == 0.01  # bitwise the same α
    assert between((0.01, 1e-6, 0.0), (0.01, 1e-2, 0.0), 0.5)[1] == pytest.approx(1e-4)
    assert bisections(3) == [0.5, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875]


def test_a_known_gap_is_closed():
    start = [smooth("alpha", (LO, 0.0, 0.0)), smooth("alpha", (HI, 0.0, 0.0))]
    assert len(gaps(single_front(start))) == 1  # 20 mm and 50 %: both tolerances exceeded
    ev = Recorder(smooth)
    r = refine_family(start, ev, budget=200)
    assert r.stopped == "no gap" and r.gaps == [] and r.rounds == len(ev.calls) >= 5
    assert [rnd for rnd, _ in ev.calls] == list(range(1, r.rounds + 1))
    every = start + r.added
    assert gaps(single_front(every)) == []
    for a, b in zip(single_front(every), single_front(every)[1:]):  # each pair within one tolerance
        close_in_error = b.error_mean - a.error_mean <= GAP_ERROR
        close_in_joules = 100 * (a.energy_j_mean - b.energy_j_mean) / a.energy_j_mean <= GAP_JOULES_PCT
        assert close_in_error or close_in_joules, (a, b)
    assert all(LO < p.alpha < HI and p.beta == 0.0 and p.gamma == 0.0 for p in r.added)
    assert len({p.alpha for p in r.added}) == len(r.added)  # no point run twice
    # the first round bisects the one gap in log α: the geometric mean
    assert ev.calls[0][1] == [pytest.approx((math.sqrt(LO * HI), 0.0, 0.0))]
    assert len(r.added) < 64  # the flat end needs fewer points than the steep one: not a uniform grid
    assert start == [smooth("alpha", (LO, 0.0, 0.0)), smooth("alpha", (HI, 0.0, 0.0))]  # not changed


def test_the_budget_stops_it_and_the_gaps_left_are_recorded(tmp_path):
    start = [smooth("alpha", (LO, 0.0, 0.0)), smooth("alpha", (HI, 0.0, 0.0))]
    r = refine_family(start, Recorder(smooth), budget=5)
    assert len(r.added) == 5 and r.stopped == "budget" and r.gaps
    assert all(g["why"] == "the budget of new points is spent" for g in r.gaps)
    for g in r.gaps:
        assert g["error_gap_m"] > GAP_ERROR and g["joules_gap_pct"] > GAP_JOULES_PCT
        assert g["lower_error"]["error_mean"] < g["lower_joules"]["error_mean"]
    none = refine_family(start, Recorder(smooth), budget=0)  # no refinement: the grid's gaps, recorded
    assert none.added == [] and none.rounds == 0 and len(none.gaps) == 1 and none.stopped == "budget"
    record = refinement_record({"alpha": r}, GAP_ERROR, GAP_JOULES_PCT, 5, 4)
    assert record["gaps_remain"] is True and record["families"]["alpha"]["added"] == 5
    assert record["gap_error_m"] == GAP_ERROR and record["budget_per_family"] == 5
    json.dumps(record)  # frontier.json takes it as it is


def test_a_gap_no_bisection_fills_stays_and_says_so():
    """Every controller strictly between the two ends is far worse: after the 15 bisections of depth
    4 the gap is left, named as such."""

    def bump(family, knobs):
        p = smooth(family, knobs)
        if LO < knobs[0] < HI:
            p.error_mean += 1.0
        return p

    start = [smooth("alpha", (LO, 0.0, 0.0)), smooth("alpha", (HI, 0.0, 0.0))]
    r = refine_family(start, Recorder(bump), budget=100, depth=4)
    assert len(r.added) == 15 and r.stopped == "bisected" and len(r.gaps) == 1
    assert r.gaps[0]["stopped"] == "bisected" and "every candidate between them" in r.gaps[0]["why"]


def test_families_holding_anothers_points_get_its_new_points():
    """alpha's new points are points of alpha_beta and electrical, copied there before those are
    refined: the electrical front is never above a Σu² front after refinement either."""
    points = [smooth(f, (a, 0.0, 0.0)) for f in ("alpha", "alpha_beta", "electrical") for a in (LO, HI)]
    runs = []

    def evaluate(family, knobs, rnd):
        runs.append(family)
        return [smooth(family, k) for k in knobs]

    done = refine_families(points, ["electrical", "alpha", "alpha_beta"], evaluate, budget=200)
    assert set(done) == {"alpha", "alpha_beta", "electrical"}
    assert done["alpha"].added and done["alpha_beta"].copied == len(done["alpha"].added)
    assert done["electrical"].copied == len(done["alpha"].added)
    assert done["alpha_beta"].added == [] and done["electrical"].added == []  # nothing left to refine
    assert set(runs) == {"alpha"}
    fronts = {f: single_front([p for p in points if p.family == f]) for f in ("alpha", "alpha_beta", "electrical")}
    assert compare_fronts(fronts)["pairwise"]["never_worse"] is True
    assert all(not gaps(fr) for fr in fronts.values())


@pytest.fixture(scope="module")
def refined(tmp_path_factory):
    out = tmp_path_factory.mktemp("refined")
    res = run_frontier(
        PAPER / "step.yaml",
        out,
        seeds=2,
        points=2,
        families=["alpha", "electrical"],
        overrides=SHORT,
        gammas=[0.0, 0.01],
        refine_budget=3,
    )
    return out, res


def test_refinement_through_the_sweep_machinery(refined):
    out, res = refined
    new = [p for p in res.points if p.round > 0]
    alpha_new = [p for p in new if p.family == "alpha" and p.source.startswith("alpha/")]
    assert 0 < len(alpha_new) <= 3
    for p in alpha_new:
        assert (out / p.source / "sweep.csv").is_file() and p.source.startswith("alpha/refine-")
        assert p.runs_ok == p.seeds == 2 and p.beta == 0.0 and p.gamma == 0.0
        # copied into the electrical family (its γ = 0 slice holds alpha's points), the same numbers
        (copy,) = [q for q in res.family("electrical") if q.knobs == p.knobs]
        assert (copy.error_mean, copy.energy_j_mean, copy.source) == (p.error_mean, p.energy_j_mean, p.source)
    fam = res.refinement["families"]
    assert fam["alpha"]["added"] == len(alpha_new) and fam["electrical"]["copied"] == len(alpha_new)
    assert fam["electrical"]["added"] <= 3
    assert res.refinement["budget_per_family"] == 3 and res.refinement["gap_error_m"] == GAP_ERROR
    write_frontier(out, res)
    saved = json.load(open(out / "frontier.json"))
    assert saved["refinement"]["families"]["alpha"]["rounds"] == fam["alpha"]["rounds"]
    assert saved["electrical_solver"] == res.conic_solver
    assert res.check["pairwise"]["never_worse"] is True
    # the back-end that ran, not the default: a frontier on another one says so
    other = out / "other"
    other.mkdir()
    write_frontier(other, dataclasses.replace(res, conic_solver="clarabel"))
    assert json.load(open(other / "frontier.json"))["electrical_solver"] == "clarabel"


def test_a_refinement_cell_is_the_same_controller_as_the_grids(refined, tmp_path):
    """A refinement cell sets the whole variant (its fields, α, β, γ, the cost and the back-end): at
    a grid point's knobs it gives that point's numbers, on the same seeds."""
    from mpc_depth.studies.frontier import _points, _variant_cell, _variant_fields
    from mpc_depth.studies.sweep import make_sweep, run_sweep

    _, res = refined
    grid = [p for p in res.family("electrical") if p.round == 0]
    picks = [next(p for p in grid if p.gamma > 0), next(p for p in grid if p.gamma == 0 and p.beta > 0)]
    base = PAPER / "step.yaml"
    fields = _variant_fields(base, SHORT, "energy")
    cells = [_variant_cell(fields, p.knobs, res.qp_solver, res.conic_solver) for p in picks]
    sw = make_sweep(base, {"compare.energy": cells}, seeds=2, overrides=SHORT + ["baseline=energy"], variant="energy")
    own = SimpleNamespace(alpha=res.scenario_alpha, beta=res.scenario_beta)
    again = _points("electrical", sw, run_sweep(sw, tmp_path).summary, "mean_abs_error", "energy", own, "x", 1)
    for p, q in zip(picks, again):
        assert q.knobs == p.knobs
        assert q.error_mean == pytest.approx(p.error_mean, rel=1e-12)
        assert q.energy_j_mean == pytest.approx(p.energy_j_mean, rel=1e-12)


def test_a_gamma0_point_the_electrical_refinement_runs_is_copied_back():
    """With alpha_beta's budget spent, the electrical refinement runs γ = 0 controllers between γ = 0
    neighbours: they are α × β controllers, so alpha_beta gets them too, and the electrical family
    saves nothing over it (no γ > 0 point here)."""
    points = [smooth(f, (a, 0.0, 0.0)) for f in ("alpha_beta", "electrical") for a in (LO, HI)]
    done = refine_families(points, ["alpha_beta", "electrical"], lambda f, ks, r: [smooth(f, k) for k in ks], budget=3)
    assert len(done["alpha_beta"].added) == 3 and len(done["electrical"].added) == 3
    assert done["electrical"].copied == 3 and done["alpha_beta"].copied == 3
    fam = {f: [p for p in points if p.family == f] for f in ("alpha_beta", "electrical")}
    assert {p.knobs for p in fam["alpha_beta"]} == {p.knobs for p in fam["electrical"]}
    c = compare_fronts({f: single_front(v) for f, v in fam.items()})["pairwise"]
    assert c["max_saving_pct"] == 0.0 and c["min_saving_pct"] == 0.0
    assert done["alpha_beta"].stopped == done["electrical"].stopped == "budget"
    assert done["alpha_beta"].gaps and all("budget" in g["why"] for g in done["alpha_beta"].gaps)
