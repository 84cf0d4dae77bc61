"""frontier.png read back from matplotlib's objects: each family's single-controller front is a step
line whose markers sit on its evaluated controllers only (none on a hull-only or interpolated
position); the hulls are dotted lines without markers, labelled once as a mix of controllers."""

from __future__ import annotations

import numpy as np

from mpc_depth.plots.frontier import HULL_LABEL, plot_frontier
from mpc_depth.studies.frontier import FAMILY_LABELS, FrontierResult, FrontPoint, single_front


def point(family, alpha, error, joules, gamma=0.0, ok=1):
    return FrontPoint(family, alpha, 0.0, gamma, 1, ok, joules, 0.0, 10 * joules, 0.0, error, 0.0)


def made_up() -> FrontierResult:
    # alpha: (0.06, 850) is below the chord (0.05, 1000)–(0.08, 600) (866.7 there): a hull vertex;
    # (0.07, 760) is above the chord (0.06, 850)–(0.08, 600) (725 there): on the single front, not a
    # hull vertex; (0.065, 900) is dominated; (0.075, 500) failed a run
    alpha = [(0.05, 1000.0), (0.06, 850.0), (0.065, 900.0), (0.07, 760.0), (0.08, 600.0)]
    points = [point("alpha", 0.01 * (i + 1), e, j) for i, (e, j) in enumerate(alpha)]
    points.append(point("alpha", 0.09, 0.075, 500.0, ok=0))
    elec = [(0.05, 950.0), (0.058, 800.0), (0.07, 700.0), (0.09, 550.0)]
    points += [point("electrical", 0.02 * (i + 1), e, j, gamma=1e-3) for i, (e, j) in enumerate(elec)]
    return FrontierResult("s", "energy", "mean_abs_error", 1, 0, "daqp", "clarabel", 0.01, 1e-4, points, [], [], {})


def test_single_controller_fronts_have_markers_on_evaluated_points_only(tmp_path, figures):
    result = made_up()
    plot_frontier(result, tmp_path / "f.png")
    (fig,) = figures
    ax_j = fig.axes[0]
    lines = {line.get_label(): line for line in ax_j.get_lines()}
    for family in ("alpha", "electrical"):
        line = lines[FAMILY_LABELS[family]]
        assert line.get_drawstyle() == "steps-post" and line.get_marker() not in ("None", "", None)
        drawn = [tuple(xy) for xy in line.get_xydata()]  # the markers' positions: the data, not the steps
        fr = single_front(result.family(family))
        assert drawn == [(p.error_mean, p.energy_j_mean) for p in fr]
        evaluated = {(p.error_mean, p.energy_j_mean) for p in result.family(family) if p.ok}
        assert set(drawn) <= evaluated
    alpha_drawn = [tuple(xy) for xy in lines[FAMILY_LABELS["alpha"]].get_xydata()]
    assert (0.07, 760.0) in alpha_drawn  # on the single front though above the hull
    assert (0.065, 900.0) not in alpha_drawn and (0.075, 500.0) not in alpha_drawn  # dominated; a failed run
    # the hulls: dotted, no markers, one legend entry
    hulls = [
        line for line in ax_j.get_lines() if line.get_label() == HULL_LABEL or line.get_label().startswith("_hull")
    ]
    assert all(line.get_linestyle() == ":" for line in hulls)
    assert len(hulls) == 2 and all(line.get_marker() in ("None", "", None) for line in hulls)
    assert [line.get_label() for line in hulls].count(HULL_LABEL) == 1
    alpha_hull = next(h for h in hulls if h.get_color() == lines[FAMILY_LABELS["alpha"]].get_color())
    np.testing.assert_array_equal(alpha_hull.get_xydata(), [[0.05, 1000.0], [0.06, 850.0], [0.08, 600.0]])
    # the Σu² panel draws the same kind of fronts
    ax_e = fig.axes[1]
    el = next(line for line in ax_e.get_lines() if line.get_label() == FAMILY_LABELS["electrical"])
    assert el.get_drawstyle() == "steps-post"
    assert [tuple(xy) for xy in el.get_xydata()] == [
        (p.error_mean, p.energy_mean) for p in single_front(result.family("electrical"), "energy")
    ]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert HULL_LABEL in legend and FAMILY_LABELS["alpha"] in legend
