"""Sweep figures (pareto.png with every grid field, heatmap.png of `mpc-depth plot SWEEP_DIR`) and the
stability map's axis scales."""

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
