"""Sweep figures (pareto.png with every grid field and its error bars, heatmap.png and lineplot.png of
`mpc-depth plot SWEEP_DIR`, the knee only across design fields), the stability map (the margin 1 − ρ on a
log scale, its axis scales) and the frontier's error bars and title, read from matplotlib's objects."""

import json

import numpy as np
import pytest
from conftest import PAPER
from test_cli import cli

pytest.importorskip("matplotlib")
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def ab_sweep(tmp_path_factory):
    import mpc_depth

    out = tmp_path_factory.mktemp("ab") / "sweep"
    mpc_depth.sweep(
        PAPER / "sine.yaml",
        grid={"controller.alpha": [0.01, 0.05, 0.2], "controller.beta": [0.0, 1e-4, 1e-3]},
        out=out,
        plot=True,
    )
    return out


def test_pareto_png_and_sweep_json(ab_sweep):
    assert (ab_sweep / "pareto.png").read_bytes()[:8] == PNG
    meta = json.loads((ab_sweep / "sweep.json").read_text())
    assert meta["pareto"] == {"x": "energy", "y": "mean_abs_error"}
    assert set(meta["columns"]) == {"sweep.csv", "sweep_summary.csv", "pareto.csv"}


def test_plot_sweep_dir_draws_the_heatmaps(ab_sweep):
    res = cli("plot", ab_sweep)
    assert res.returncode == 0, res.stderr
    assert (ab_sweep / "heatmap.png").read_bytes()[:8] == PNG and "heatmap.png" in res.stderr


def test_plot_sweep_one_field_and_too_many(tmp_path):
    import mpc_depth
    from mpc_depth.errors import RunFolderError

    one = tmp_path / "one"
    mpc_depth.sweep(PAPER / "step.yaml", grid={"controller.beta": "0,1e-5,1e-4,1e-3"}, out=one)
    (png,) = mpc_depth.plot_sweep(one)
    assert png.read_bytes()[:8] == PNG
    three = tmp_path / "three"
    mpc_depth.sweep(
        PAPER / "step.yaml",
        grid={"controller.beta": [0.0, 1e-4], "controller.alpha": [0.01], "plant.uncertainty": [0.0]},
        out=three,
    )
    with pytest.raises(RunFolderError, match="one or two fields"):
        mpc_depth.plot_sweep(three)


def test_stability_axis_is_log_when_beta_spans_decades():
    from mpc_depth.plots.stability import _axis_scale, _edges

    assert _axis_scale(np.linspace(0, 0.05, 51))[0] == "linear"
    assert _axis_scale(np.logspace(-5, -2, 10))[0] == "log"
    scale, transform, _ = _axis_scale(np.r_[0.0, np.logspace(-5, -1.3, 20)])
    assert scale == "symlog"
    edges = _edges(np.r_[0.0, np.logspace(-5, -1.3, 20)], transform)
    assert np.all(np.diff(edges) > 0) and edges[0] == 0.0 < edges[1] < 1e-5


def test_stability_command_default_grid_spans_decades(tmp_path):
    res = cli("stability", "--alpha", "0.01,0.1", "--out", tmp_path / "s")
    assert res.returncode == 0, res.stderr
    betas = sorted(
        {float(line.split(",")[1]) for line in (tmp_path / "s" / "stability.csv").read_text().splitlines()[1:]}
    )
    assert betas[0] == 0.0 and betas[1] == pytest.approx(1e-5) and betas[-1] == pytest.approx(0.05)


# ---------------------------------------------------------------------------------------------------
# what each figure shows, read from matplotlib's objects


def _bars(ax):
    """(x half-widths, y half-heights) of the error bars of each ErrorbarContainer of `ax`."""
    from matplotlib.container import ErrorbarContainer

    out = []
    for c in ax.containers:
        if isinstance(c, ErrorbarContainer):
            widths = {}
            for lines in c.lines[2]:
                segs = np.asarray(lines.get_segments())
                horizontal = np.allclose(segs[:, 0, 1], segs[:, 1, 1])
                widths["x" if horizontal else "y"] = (
                    0.5 * np.abs(segs[:, 1, 0] - segs[:, 0, 0])
                    if horizontal
                    else 0.5 * np.abs(segs[:, 1, 1] - segs[:, 0, 1])
                )
            out.append(widths)
    return out


def test_pareto_points_carry_error_bars_of_one_std_over_seeds(tmp_path, figures):
    from mpc_depth.plots.sweep import plot_pareto

    summary = [
        {"cell": 0, "controller.beta": 0.0, "energy_mean": 100.0, "energy_std": 4.0, "mean_abs_error_mean": 0.02,
         "mean_abs_error_std": 0.001, "runs": 5},
        {"cell": 1, "controller.beta": 1e-4, "energy_mean": 70.0, "energy_std": 2.0, "mean_abs_error_mean": 0.03,
         "mean_abs_error_std": 0.002, "runs": 5},
    ]  # fmt: skip
    plot_pareto(
        summary, summary[::-1], summary[1], x="energy", y="mean_abs_error", axes=["controller.beta"], title="t",
        path=tmp_path / "p.png",
    )  # fmt: skip
    (fig,) = figures
    (ax,) = [a for a in fig.axes if a.get_xlabel() == "energy Σu² (N²)"]
    (bars,) = _bars(ax)
    np.testing.assert_allclose(bars["x"], [4.0, 2.0])
    np.testing.assert_allclose(bars["y"], [0.001, 0.002])
    assert "± 1 std over seeds" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert "mean ± 1 std (bars) over 5 seeds" in fig._suptitle.get_text()


def test_no_knee_across_a_field_that_is_not_a_design_choice(tmp_path, figures):
    """A grid over plant.uncertainty × β: the front runs across plants, so no cell is the knee (in
    pareto.csv, the sweep's result and the figure, which says why); a grid over β alone keeps its knee."""
    import csv

    import mpc_depth
    from mpc_depth.analysis.pareto import is_design_field, non_design_fields

    assert [is_design_field(f) for f in ("controller.beta", "compare.energy.beta", "sample_time")] == [True] * 3
    assert non_design_fields(["controller.alpha", "plant.uncertainty", "noise.std"]) == [
        "plant.uncertainty",
        "noise.std",
    ]
    out = tmp_path / "u"
    res = mpc_depth.sweep(
        PAPER / "step.yaml",
        grid={"plant.uncertainty": [0.0, 0.2], "controller.beta": [0.0, 1e-3]},
        seeds=1,
        out=out,
        plot=True,
    )
    assert res.front and res.knee is None
    assert {r["knee"] for r in csv.DictReader(open(out / "pareto.csv"))} == {"false"}
    (fig,) = figures
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "no knee: plant.uncertainty is not a design choice" in legend
    assert not any(line.get_marker() == "D" for ax in fig.axes for line in ax.lines)
    kept = mpc_depth.sweep(PAPER / "step.yaml", grid={"controller.beta": [0.0, 1e-4, 1e-3]}, seeds=1)
    assert kept.knee is not None


def test_one_grid_field_gives_a_line_plot_named_lineplot(tmp_path, figures):
    import csv

    import mpc_depth

    one = tmp_path / "one"
    mpc_depth.sweep(PAPER / "step.yaml", grid={"controller.beta": "0,1e-4,1e-3"}, seeds=2, out=one)
    figures.clear()
    (png,) = mpc_depth.plot_sweep(one)
    assert png == one / "lineplot.png" and not (one / "heatmap.png").exists()
    (fig,) = figures
    summary = list(csv.DictReader(open(one / "sweep_summary.csv")))
    for ax, metric in zip(fig.axes, ("energy", "mean_abs_error")):
        (line,) = [ln for ln in ax.lines if ln.get_label() == "mean over seeds"]
        np.testing.assert_allclose(line.get_xdata(), [float(r["controller.beta"]) for r in summary])
        np.testing.assert_allclose(line.get_ydata(), [float(r[f"{metric}_mean"]) for r in summary], rtol=1e-12)


def test_stability_map_is_the_margin_on_a_log_scale(tmp_path, figures):
    """Colours are 1 − ρ on a log norm (the radii crowd under 1, where linear colours saturate); a
    cell with ρ ≥ 1 has no margin and is masked (drawn in crimson), the colour bar says so."""
    from matplotlib.colors import LogNorm

    from mpc_depth.plots.stability import plot_stability

    alphas, betas = np.array([0.01, 0.1, 0.5]), np.array([0.0, 1e-3])
    radius = np.array([[0.5, 0.99], [0.9, 0.999], [0.95, 1.02]])
    grid = {"alpha": alphas, "beta": betas, "eq26_radius": radius, "full_loop_radius": radius}
    plot_stability(tmp_path / "s.png", grid, title="map")
    (fig,) = figures
    panels = [ax for ax in fig.axes if ax.collections and ax.get_xlabel()]
    assert len(panels) == 2
    for ax in panels:
        mesh = ax.collections[0]
        values = np.ma.asarray(mesh.get_array()).reshape(2, 3)
        np.testing.assert_allclose(values.data[~values.mask], (1 - radius.T)[~values.mask], rtol=1e-12)
        assert values.mask.tolist() == [[False, False, False], [False, False, True]]  # ρ = 1.02
        assert isinstance(mesh.norm, LogNorm)
        assert (mesh.norm.vmin, mesh.norm.vmax) == pytest.approx((1e-3, 0.5))
    labels = [ax.get_ylabel() for ax in fig.axes if not ax.get_xlabel()]
    assert labels == ["1 − max |eig $K_{\\Delta x}$| (log)", "1 − max |eig Φ| (log)"]


def test_frontier_fronts_have_error_bars_and_the_title_never_says_zero_to_zero():
    from mpc_depth.plots.frontier import saving_text

    best = "the best Σu² front"
    assert saving_text(0.01, 0.04, best) == "the same joules as the best Σu² front (within 0.05 %)"
    assert saving_text(-0.04, 0.02, best) == "the same joules as the best Σu² front (within 0.05 %)"
    assert saving_text(3.01, 2.98, best) == "3.0 % fewer joules than the best Σu² front"
    assert saving_text(1.23, 45.6, best) == "1.2–45.6 % fewer joules than the best Σu² front"
    assert saving_text(-1.23, 3.4, best) == "from 1.2 % more to 3.4 % fewer joules than the best Σu² front"
    assert saving_text(-3.0, -1.0, best) == "1.0–3.0 % more joules than the best Σu² front"


def test_frontier_figure_draws_one_std_bars_on_each_front(tmp_path, figures):
    from mpc_depth.plots.frontier import plot_frontier
    from mpc_depth.studies.frontier import FrontierResult, FrontPoint

    def point(family, alpha, beta, error, joules, sumsq, std):
        return FrontPoint(family, alpha, beta, 0.0, 3, 3, joules, 0.1 * std, sumsq, 10 * std, error, 1e-4 * std)

    points = [
        point("beta", 0.01, b, e, j, s, k)
        for b, e, j, s, k in (
            (0.0, 0.020, 50.0, 700.0, 1.0),
            (1e-4, 0.021, 40.0, 460.0, 2.0),
            (1e-3, 0.03, 30.0, 300.0, 3.0),
        )
    ]
    check = {"pairwise": {"compared": 3, "error_range": [0.02, 0.03], "min_saving_pct": 0.01, "max_saving_pct": 0.03}}
    result = FrontierResult(
        "s", "energy", "mean_abs_error", 3, 0, "daqp", "clarabel", 0.01, 1e-4, points, [0.025], [], check
    )
    plot_frontier(result, tmp_path / "f.png")
    (fig,) = figures
    ax_j, ax_e = fig.axes[:2]
    (bars_j,) = _bars(ax_j)
    np.testing.assert_allclose(sorted(bars_j["y"]), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(sorted(bars_j["x"]), [1e-4, 2e-4, 3e-4])
    (bars_e,) = _bars(ax_e)
    np.testing.assert_allclose(sorted(bars_e["y"]), [10.0, 20.0, 30.0])
    title = fig._suptitle.get_text()
    assert "0.0–0.0" not in title and "the same joules as the best Σu² controller (within 0.05 %)" in title
    assert "mean ± 1 std (bars) over 3 seeds per point" in title


def test_frontier_draws_the_electrical_front_dashed_over_a_wide_alpha_beta_front(tmp_path, figures):
    """The electrical family holds the α × β points, so where no γ > 0 point wins its front is the α × β
    front: drawn dashed and thin on top of a wider solid α × β line, both stay visible."""
    from mpc_depth.plots.frontier import plot_frontier
    from mpc_depth.studies.frontier import FrontierResult, FrontPoint

    def point(family, beta, error, joules):
        return FrontPoint(family, 0.01, beta, 0.0, 1, 1, joules, 0.0, 10 * joules, 0.0, error, 0.0)

    shared = [(0.0, 0.020, 50.0), (1e-4, 0.021, 40.0), (1e-3, 0.03, 30.0)]
    points = [point(f, *p) for f in ("alpha_beta", "electrical") for p in shared]
    result = FrontierResult("s", "energy", "mean_abs_error", 1, 0, "daqp", "clarabel", 0.01, 1e-4, points, [], [], {})
    plot_frontier(result, tmp_path / "f.png")
    ax_j = figures[0].axes[0]
    lines = {line.get_label(): line for line in ax_j.get_lines() if not line.get_label().startswith("_")}
    ab = next(v for k, v in lines.items() if "α × β" in k or "alpha_beta" in k)
    el = next(v for k, v in lines.items() if "electrical" in k.lower() or "γ" in k)
    np.testing.assert_array_equal(ab.get_xydata(), el.get_xydata())  # the same front
    assert el.get_linestyle() == "--" and ab.get_linestyle() == "-"
    assert ab.get_linewidth() > 2 * el.get_linewidth() and el.get_zorder() > ab.get_zorder()


def test_stability_contour_labels_sit_on_their_lines_inside_the_frame(tmp_path, figures):
    """Each labelled level is labelled once, on its own line, inside the frame (LABEL_INSET of the
    axes from every edge); a level whose line only grazes a corner is left unlabelled rather than
    cut by the frame. The margin here is 1 − ρ = 0.3·(1 − y) in the panel's height share y, so the
    level v lies on the horizontal line y = 1 − v/0.3, and 0.001 (y = 0.9967) is in the inset."""
    from mpc_depth.plots.stability import LABEL_INSET, plot_stability

    alphas, betas = np.linspace(0.01, 0.5, 12), np.linspace(0.0, 1e-3, 31)
    share = (betas - betas[0]) / (betas[-1] - betas[0])
    radius = np.tile(1.0 - 0.3 * (1.0 - share), (alphas.size, 1))
    grid = {"alpha": alphas, "beta": betas, "eq26_radius": radius, "full_loop_radius": radius}
    plot_stability(tmp_path / "s.png", grid, title="map")
    (fig,) = figures
    for ax in [ax for ax in fig.axes if ax.collections and ax.get_xlabel()]:
        texts = [t for t in ax.texts if t.get_text().replace(".", "", 1).isdigit()]
        labelled = sorted(float(t.get_text()) for t in texts)
        to_axes = ax.transData + ax.transAxes.inverted()
        # where each level's line lies in the frame (the limits are the cells' outer edges)
        height = {
            v: to_axes.transform((0.1, betas[-1] * (1.0 - v / 0.3)))[1]
            for v in (0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001)
        }
        inside = sorted(v for v, y in height.items() if LABEL_INSET < y < 1.0 - LABEL_INSET)
        assert labelled == inside and len(inside) >= 5 and 0.001 not in inside  # 0.001 grazes the top edge
        for t in texts:
            x, y = to_axes.transform(t.get_position())
            assert LABEL_INSET <= x <= 1 - LABEL_INSET and LABEL_INSET <= y <= 1 - LABEL_INSET
            assert y == pytest.approx(1.0 - float(t.get_text()) / 0.3, abs=0.02)  # on its own line
