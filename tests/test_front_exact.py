"""A family's front, exactly: the lower convex hull of its points (mean energy against mean error),
on points whose coordinates are binary fractions, so that every product and difference the hull
test takes is exact in floats and "on the chord" means on it, not 1e-15 beside it; duplicates; and
both front flags of frontier.csv, the joules front (`on_front`) and the Σu² front
(`on_front_energy`), on points where the two fronts differ.

The hull (Andrew's monotone chain): a point b between a and c (errors e_a < e_b < e_c) is a vertex
when it lies strictly below the chord a–c, (J_b − J_a)(e_c − e_a) < (J_c − J_a)(e_b − e_a); a point on
the chord is a mix of a and c's controllers (time-sharing them gives its error and energy), so it
is on the front but not a vertex.
"""

from __future__ import annotations

import csv

import pytest

from mpc_depth.studies.frontier import FrontierResult, FrontPoint, _mark_fronts, energy_at, front, write_frontier


def pt(error: float, joules: float, sumsq: float | None = None, family: str = "alpha", ok: bool = True, tag=None):
    """A point of `family` with mean error, joules and Σu² (the joules when not given); `tag`, kept
    in alpha, tells otherwise equal points apart."""
    return FrontPoint(
        family=family,
        alpha=0.01 if tag is None else float(tag),
        beta=0.0,
        gamma=0.0,
        seeds=2,
        runs_ok=2 if ok else 1,
        energy_j_mean=joules,
        energy_j_std=0.0,
        energy_mean=joules if sumsq is None else sumsq,
        energy_std=0.0,
        error_mean=error,
        error_std=0.0,
    )


def values(points, energy="energy_j"):
    return [(p.error_mean, getattr(p, f"{energy}_mean")) for p in points]


# A (0.5, 8), B (0.625, 6.5), D (0.875, 4.5), F (1, 4) are the vertices, none dominated by another.
# E (0.75, 5.5) lies exactly on the chord B–D: (5.5 − 6.5)(0.875 − 0.625) = −0.25 = (4.5 − 6.5)(0.75 −
# 0.625). G (0.75, 5.625) lies 1/8 above that chord, K (0.8125, 5.5) 1/2 above it (5 there), and
# H (0.9375, 4.4375) 3/16 above the chord D–F (4.25 there).
A, B, D, F = (0.5, 8.0), (0.625, 6.5), (0.875, 4.5), (1.0, 4.0)
E, G, H, K = (0.75, 5.5), (0.75, 5.625), (0.9375, 4.4375), (0.8125, 5.5)


def test_the_chord_test_is_exact_on_these_points():
    """The premise: the differences and products of these binary fractions are exact in floats."""
    assert (E[1] - B[1]) * (D[0] - B[0]) == (D[1] - B[1]) * (E[0] - B[0]) == -0.25
    assert (G[1] - B[1]) * (D[0] - B[0]) > (D[1] - B[1]) * (G[0] - B[0])
    assert (H[1] - D[1]) * (F[0] - D[0]) > (F[1] - D[1]) * (H[0] - D[0])


@pytest.mark.parametrize("order", ["sorted", "reversed", "shuffled"])
def test_a_point_exactly_on_a_chord_is_no_vertex(order):
    pts = [pt(*A), pt(*B), pt(*E), pt(*D), pt(*F)]
    pts = {"sorted": pts, "reversed": pts[::-1], "shuffled": [pts[i] for i in (2, 4, 0, 3, 1)]}[order]
    assert values(front(pts)) == [A, B, D, F]
    assert energy_at(front(pts), E[0]) == E[1]  # and the front passes through it, exactly


def test_points_above_a_chord_or_dominated_are_no_vertices_and_one_below_is():
    assert values(front([pt(*p) for p in (A, B, G, D, H, K, F)])) == [A, B, D, F]
    # 1/16 below the chord B–D: a vertex, with B below the chord A–below (6.71875 at 0.625) and D
    # below the chord below–F (4.71875 at 0.875), so both stay
    below = (0.75, 5.4375)
    assert values(front([pt(*p) for p in (A, B, below, D, F)])) == [A, B, below, D, F]


def test_duplicates_count_once_wherever_they_are():
    """Copies of the first vertex, of a middle vertex, of the last vertex and of a point on a chord:
    each vertex appears once on the front (the first copy met), the point on the chord never."""
    pts = [pt(*A, tag=1), pt(*A, tag=2), pt(*B), pt(*E, tag=1), pt(*E, tag=2), pt(*D, tag=1), pt(*D, tag=2)]
    pts += [pt(*F, tag=1), pt(*F, tag=2)]
    fr = front(pts)
    assert values(fr) == [A, B, D, F]
    assert len({id(p) for p in fr}) == 4
    assert values(front([pt(*A, tag=1), pt(*A, tag=2)])) == [A]  # a front of one point and its copy


def test_a_point_with_a_failed_run_is_never_on_the_front():
    """Below every chord, so a vertex if it counted, but one of its seeds failed."""
    assert values(front([pt(*A), pt(0.75, 1.0, ok=False), pt(*F)])) == [A, F]


# Two families whose joules front and Σu² front differ. alpha: P1, P3 are on both; P2 (0.75) is below
# the joules chord P1–P3 (6 at 0.75) but above the Σu² chord (6 < 7); P4 (0.625) is above the joules
# chord P1–P2 (6.5 at 0.625) but below the Σu² chord P1–P3 (7 at 0.625), and dominates P2 in Σu².
# beta: the same points with the two energies swapped, so its flags are alpha's the other way round.
ALPHA = {"P1": (0.5, 8.0, 8.0), "P2": (0.75, 5.0, 7.0), "P3": (1.0, 4.0, 4.0), "P4": (0.625, 7.5, 6.5)}
JOULES_FRONT = {"P1", "P2", "P3"}
SUMSQ_FRONT = {"P1", "P4", "P3"}


def family_points() -> list[FrontPoint]:
    out = []
    for i, (e, j, s) in enumerate(ALPHA.values()):
        out.append(pt(e, j, s, family="alpha", tag=i))
        out.append(pt(e, s, j, family="beta", tag=i))
    out.append(pt(0.75, 1.0, 1.0, family="alpha", ok=False, tag=9))  # below everything, but a run failed
    return out


def result_of(points) -> FrontierResult:
    return FrontierResult(
        scenario="made-up",
        variant="energy",
        metric="mean_abs_error",
        seeds=2,
        root_seed=0,
        qp_solver="daqp",
        conic_solver="clarabel",
        scenario_alpha=0.01,
        scenario_beta=1e-4,
        points=points,
        levels=[],
        summary=[],
        check={},
    )


def test_both_front_flags_of_frontier_csv(tmp_path):
    points = family_points()
    _mark_fronts(points)
    write_frontier(tmp_path, result_of(points))
    with open(tmp_path / "frontier.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(points)
    names = {i: name for i, name in enumerate(ALPHA)}
    flags = {"alpha": {}, "beta": {}}
    for r in rows:
        tag = int(float(r["alpha"]))
        if tag == 9:  # the point with a failed run: on neither front
            assert (r["on_front"], r["on_front_energy"]) == ("false", "false")
            continue
        flags[r["family"]][names[tag]] = (r["on_front"] == "true", r["on_front_energy"] == "true")
    for name in ALPHA:
        assert flags["alpha"][name] == (name in JOULES_FRONT, name in SUMSQ_FRONT), name
        assert flags["beta"][name] == (name in SUMSQ_FRONT, name in JOULES_FRONT), name
    # the flags are what front() gives on each energy (the fronts differ, so neither stands for the other)
    alpha = [p for p in points if p.family == "alpha"]
    assert {p.alpha for p in front(alpha, "energy_j")} != {p.alpha for p in front(alpha, "energy")}
