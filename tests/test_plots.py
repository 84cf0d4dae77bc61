"""Figures of a run: reading trajectory.csv back, the PNG, `mpc-depth plot`, matplotlib kept optional."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, timeout
from test_cli import cli

pytest.importorskip("matplotlib")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# matplotlib's tab:blue and tab:orange: the first two variants' colours
VARIANT_RGB = [(0x1F / 255, 0x77 / 255, 0xB4 / 255), (0xFF / 255, 0x7F / 255, 0x0E / 255)]


# a run's figure of two variants, 150 dpi: 9 in wide, 8.5 in high plus 0.9 in for the second input panel
# (each variant has its own), plus 2.2 in for the power panel when trajectory.csv has power_w columns
TWO_VARIANTS = (1410, 1350)
TWO_VARIANTS_POWER = (1740, 1350)


def assert_png(path: Path, size=TWO_VARIANTS, colours=VARIANT_RGB, ink=(0.03, 0.6)):
    """A PNG of `size` pixels (rows, columns) that shows a figure: the fraction of its pixels that are
    not white lies within `ink` (a blank canvas has none, a flooded one most), and each of `colours`
    (a plotted line's) covers at least 200 pixels."""
    import matplotlib.image as mpimg

    assert path.is_file() and path.read_bytes()[:8] == PNG_MAGIC
    img = mpimg.imread(path)[..., :3]
    assert img.shape[:2] == size
    inked = np.any(img < 0.95, axis=-1).mean()
    assert ink[0] < inked < ink[1], inked
    for rgb in colours:
        near = np.all(np.abs(img - np.array(rgb)) < 0.06, axis=-1).sum()
        assert near >= 200, (rgb, near)


def line_data(ax):
    return [(np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)) for line in ax.lines]


def spans(ax):
    return sorted((round(p.get_x(), 9), round(p.get_x() + p.get_width(), 9)) for p in ax.patches)


@pytest.fixture(scope="module")
def step_result():
    from mpc_depth.config import load_scenario
    from mpc_depth.studies.experiment import run_scenario

    return run_scenario(load_scenario(PAPER / "step.yaml", []))


def write_run(folder: Path, result, timing=False, meta=True) -> Path:
    from mpc_depth.output.results import write_json, write_trajectory_csv

    folder.mkdir(parents=True, exist_ok=True)
    write_trajectory_csv(folder / "trajectory.csv", result.trajectories, timing=timing)
    if meta:
        write_json(
            folder / "run.json", {"scenario": result.scenario.to_dict(), "seed": result.seed, "metrics": result.rows}
        )
    return folder


@pytest.fixture
def run_dir(tmp_path, step_result):
    return write_run(tmp_path / "run", step_result)


@pytest.mark.parametrize("timing", [False, True])
def test_read_trajectory_csv_round_trips(tmp_path, step_result, timing):
    from mpc_depth.output.results import read_trajectory_csv

    folder = write_run(tmp_path / "run", step_result, timing=timing, meta=False)
    t, r, variants = read_trajectory_csv(folder / "trajectory.csv")
    assert list(variants) == list(step_result.trajectories) == ["conventional", "energy"]
    for name, tr in step_result.trajectories.items():
        np.testing.assert_allclose(t, tr.t, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r, tr.r, rtol=0, atol=1e-12)
        got = variants[name]
        for key in ("z", "v", "y", "u"):
            np.testing.assert_allclose(got[key], getattr(tr, key), rtol=0, atol=1e-12, err_msg=f"{key}_{name}")
        assert got["active"].dtype == bool and np.array_equal(got["active"], tr.active)
        assert np.array_equal(got["ok"], tr.ok) and np.array_equal(got["iterations"], tr.iterations)
        assert list(got["status"]) == list(tr.status)
        assert ("solve_time_us" in got) is timing
        if timing:
            np.testing.assert_allclose(got["solve_time_us"], tr.solve_time * 1e6, rtol=1e-12)


@pytest.mark.parametrize(
    "text",
    [
        "",
        "scenario,controller,energy\npaper-step,energy,1.0\n",
        "t,r\n0.0,1.0\n",
        "t,r,z_a,y_a,u_a\n0.0,1.0,0.0,0.0,0.0\n",  # not every per-variant column
    ],
)
def test_read_trajectory_csv_rejects_other_files(tmp_path, text):
    from mpc_depth.errors import MpcDepthError
    from mpc_depth.output.results import read_trajectory_csv

    path = tmp_path / "metrics.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match="metrics.csv") as info:
        read_trajectory_csv(path)
    assert isinstance(info.value, MpcDepthError)


def test_read_trajectory_csv_names_a_bad_cell(tmp_path, step_result):
    from mpc_depth.output.results import read_trajectory_csv

    path = write_run(tmp_path / "run", step_result, meta=False) / "trajectory.csv"
    lines = path.read_text().splitlines()
    cells = lines[3].split(",")
    cells[2] = "deep"
    path.write_text("\n".join(lines[:3] + [",".join(cells)] + lines[4:]) + "\n")
    with pytest.raises(ValueError, match=r"trajectory.csv, line 4, column z_conventional"):
        read_trajectory_csv(path)


def test_plot_run_draws_the_run(run_dir, step_result, figures):
    """The figure of the paper's step through matplotlib's objects: (a) each variant's true depth and the
    dashed reference, drawn downward, (b) r − y and r − z with the steady windows of Table 3 shaded and the axis zoomed
    onto their errors, (c) each u with dashed lines at ±16 N; titles and legend from run.json."""
    from mpc_depth.plots import plot_run

    written = plot_run(run_dir)
    assert written == [run_dir / "trajectory.png"]
    (fig,) = figures
    ax_z, ax_e, *ax_us = fig.axes
    assert len(ax_us) == 2  # one input panel per variant, and no power panel without power_w columns
    assert [ax.get_ylabel() for ax in fig.axes] == ["depth (m, down)", "error (m)", "u (N)", "u (N)"]
    assert ax_z.yaxis_inverted()  # depth grows downward
    assert ax_us[-1].get_xlabel() == "time (s)"
    trs = list(step_result.trajectories.values())
    t, r = trs[0].t, trs[0].r
    depth = line_data(ax_z)
    assert len(depth) == 3
    for (x, y), tr in zip(depth, trs):
        np.testing.assert_allclose(x, t, atol=1e-12)
        np.testing.assert_allclose(y, tr.z, atol=1e-12)
    np.testing.assert_allclose(depth[2][1], r, atol=1e-12)
    assert ax_z.lines[2].get_linestyle() == "--" and ax_z.lines[2].get_color() == "black"
    # the variants are told apart by line style as well as colour
    assert [line.get_linestyle() for line in ax_z.lines[:2]] == ["-", "--"]
    assert [line.get_color() for line in ax_z.lines[:2]] == ["tab:blue", "tab:orange"]
    errors = line_data(ax_e)
    for i, tr in enumerate(trs):
        np.testing.assert_allclose(errors[i][1], r - tr.y, atol=1e-12)
        np.testing.assert_allclose(errors[2 + i][1], r - tr.z, atol=1e-12)
    assert [ax_e.lines[2 + i].get_linestyle() for i in range(2)] == ["-", "--"]
    assert spans(ax_e) == [(20.0, 200.0), (220.0, 400.0)]  # the error window [0, 400) is the whole run
    # the transients (1 m) would flatten the steady errors: the axis holds the largest steady |error| with
    # 15 % room, rounded up on the 1-1.5-2-2.5-3-4-5-6-8 ladder (at most a factor 1.5 more)
    steady = ((t >= 20) & (t < 200)) | ((t >= 220) & (t < 400))
    level = max(np.abs(r - getattr(tr, k))[steady].max() for tr in trs for k in ("y", "z"))
    low, high = ax_e.get_ylim()
    assert low == -high and 1.15 * level <= high <= 1.5 * 1.15 * level
    for ax_u, tr in zip(ax_us, trs):  # each variant's input alone in its panel, with the ±16 N lines
        (_, u), *bounds = line_data(ax_u)
        np.testing.assert_allclose(u, tr.u, atol=1e-12)
        assert sorted(float(y[0]) for _, y in bounds) == [-16.0, 16.0]
        assert ax_u.get_ylim() == pytest.approx((-18.4, 18.4))  # 1.15 u_max
        assert ax_u.get_xlim() == pytest.approx((t[0], t[-1]))
    assert [a.get_text() for ax in ax_us for a in ax.texts] == ["conventional", "energy"]
    assert fig._suptitle.get_text().startswith("paper-step\n") and "(seed 0)" in fig._suptitle.get_text()
    legend = [x.get_text() for x in fig.legends[0].get_texts()]
    rows = {row["controller"]: row for row in step_result.rows}
    assert legend[:3] == [
        "reference r",
        f"conventional (Σu² {rows['conventional']['energy']:,.0f} N²)",
        f"energy (Σu² {rows['energy']['energy']:,.0f} N², −{rows['energy']['reduction_pct']:.1f} %)",
    ]
    assert "±u_max = 16 N" in legend and "steady window" in legend
    assert_png(written[0])


def test_plot_run_without_run_json(tmp_path, step_result, figures):
    from mpc_depth.plots import plot_run

    folder = write_run(tmp_path / "bare", step_result, timing=True, meta=False)
    (png,) = plot_run(folder)
    assert_png(png)
    (fig,) = figures
    ax_e = fig.axes[1]
    assert spans(ax_e) == [] and [len(ax.lines) for ax in fig.axes[2:]] == [1, 1]  # no windows, no limit lines
    assert fig._suptitle.get_text() == "bare"


def test_a_figure_that_cannot_be_written_is_named_by_its_own_path(tmp_path, step_result):
    # a folder where trajectory.png goes: the error names trajectory.png (not the temporary file
    # the figure is first written to), and no temporary file is left
    from mpc_depth.errors import OutputError
    from mpc_depth.plots import plot_run

    pytest.importorskip("matplotlib")
    folder = write_run(tmp_path / "run", step_result, timing=False, meta=False)
    (folder / "trajectory.png").mkdir()
    with pytest.raises(OutputError, match=r"cannot write .*/trajectory\.png: Is a directory"):
        plot_run(folder)
    assert sorted(p.name for p in folder.iterdir() if p.name.startswith(".") and "tmp" in p.name) == []


def test_plot_run_missing_pieces(tmp_path):
    from mpc_depth.plots import plot_run

    with pytest.raises(FileNotFoundError, match="nosuch"):
        plot_run(tmp_path / "nosuch")
    with pytest.raises(FileNotFoundError, match="trajectory.csv"):
        plot_run(tmp_path)


def test_plot_trajectories_with_per_variant_limits(tmp_path, figures):
    from mpc_depth.plots import plot_trajectories

    t = np.linspace(0.0, 10.0, 61)
    r = np.where(t < 5.0, 1.0, 0.0)
    variants = {
        "a": {"z": r * 0.9, "y": r * 0.9 + 0.01, "u": np.sin(t)},
        "b": {"z": r * 0.8, "y": r * 0.8 - 0.01, "u": 2 * np.cos(t)},
    }
    out = plot_trajectories(
        t,
        r,
        variants,
        title="synthetic",
        u_max={"a": 1.0, "b": 2.0},
        error_window=(2.0, 10.0),
        steady_windows=[(2.0, 5.0)],
        path=tmp_path / "f.png",
    )
    assert out == tmp_path / "f.png"
    assert_png(out)
    (fig,) = figures
    ax_z, ax_e, ax_a, ax_b = fig.axes
    np.testing.assert_allclose(ax_z.lines[0].get_ydata(), r * 0.9)
    np.testing.assert_allclose(ax_z.lines[1].get_ydata(), r * 0.8)
    # each variant's panel has its own pair of limit lines, in its colour; both panels span the larger
    # limit with 15 % room, so that their sizes compare
    for ax, (value, colour) in ((ax_a, (1.0, "tab:blue")), (ax_b, (2.0, "tab:orange"))):
        limits = sorted((float(line.get_ydata()[0]), line.get_color()) for line in ax.lines[1:])
        assert limits == [(-value, colour), (value, colour)]
        assert ax.get_ylim() == pytest.approx((-2.3, 2.3))
    assert spans(ax_e) == [(2.0, 5.0), (2.0, 10.0)]
    assert fig._suptitle.get_text() == "synthetic"


def test_power_panel_draws_the_power_and_the_watt_hours_of_each_variant(tmp_path, step_result, figures):
    """With trajectory.csv's power_w columns (written by `run`): panel (d) holds each variant's power as
    a 5 s running mean (30 samples of 1/6 s) and, on its right axis, the cumulative Wh, whose last value
    is the variant's energy_wh in metrics.csv."""
    from mpc_depth.output.results import sample_power, write_json, write_trajectory_csv
    from mpc_depth.plots import plot_run

    folder = tmp_path / "power"
    folder.mkdir()
    power = sample_power(step_result)
    write_trajectory_csv(folder / "trajectory.csv", step_result.trajectories, power=power)
    write_json(
        folder / "run.json", {"scenario": step_result.scenario.to_dict(), "seed": 0, "metrics": step_result.rows}
    )
    (png,) = plot_run(folder)
    assert_png(png, size=TWO_VARIANTS_POWER)
    (fig,) = figures
    ax_p, twin = fig.axes[4], fig.axes[5]
    assert ax_p.get_title(loc="left").startswith("(d) electrical power")
    assert twin.get_ylabel() == "cumulative energy (Wh)" and ax_p.get_xlabel() == "time (s)"
    rows = {row["controller"]: row for row in step_result.rows}
    for i, (name, p) in enumerate(power.items()):
        mean = ax_p.lines[i].get_ydata()
        np.testing.assert_allclose(mean[29:], np.convolve(p, np.ones(30) / 30, mode="valid"), rtol=1e-9)
        np.testing.assert_allclose(mean[:29], np.cumsum(p[:29]) / np.arange(1, 30), rtol=1e-12)
        wh = twin.lines[i].get_ydata()
        assert wh[-1] == pytest.approx(rows[name]["energy_wh"], rel=1e-9)
        assert np.all(np.diff(wh) >= 0)
        assert twin.lines[i].get_linestyle() == ("-", "--")[i]
    labels = [t.get_text() for t in twin.texts]
    assert labels == [f"{rows[n]['energy_wh']:.3g} Wh" for n in power]


def test_cli_plot(run_dir):
    res = cli("plot", run_dir)
    assert res.returncode == 0, res.stderr
    assert_png(run_dir / "trajectory.png")
    assert "trajectory.png" in res.stderr


def test_cli_run_then_plot(tmp_path):
    out = tmp_path / "sine"
    assert cli("run", PAPER / "sine.yaml", "--out", out).returncode == 0
    res = cli("plot", out)
    assert res.returncode == 0, res.stderr
    assert_png(out / "trajectory.png", size=TWO_VARIANTS_POWER)  # run writes the power columns


def test_cli_plot_bad_folders_exit_2(tmp_path):
    empty = tmp_path / "empty-run"
    empty.mkdir()
    res = cli("plot", empty)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "empty-run" in res.stderr and "trajectory.csv" in res.stderr and "Traceback" not in res.stderr

    res = cli("plot", tmp_path / "missing-run")
    assert res.returncode == 2 and "missing-run" in res.stderr and "Traceback" not in res.stderr

    bad = tmp_path / "bad-run"
    bad.mkdir()
    (bad / "trajectory.csv").write_text("a,b\n1,2\n")
    res = cli("plot", bad)
    assert res.returncode == 2 and "not a trajectory file" in res.stderr and "Traceback" not in res.stderr


def test_importing_plots_does_not_import_matplotlib():
    code = (
        "import sys, mpc_depth.plots.common, mpc_depth.cli\n"
        "loaded = [m for m in sys.modules if m == 'matplotlib' or m.startswith('matplotlib.')]\n"
        "assert not loaded, loaded\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout(60))
    assert res.returncode == 0, res.stderr


def test_missing_matplotlib_gives_the_install_hint(run_dir):
    code = (
        "import sys\n"
        "sys.modules['matplotlib'] = None  # as if it were not installed\n"
        "from mpc_depth.errors import MpcDepthError\n"
        "from mpc_depth.errors import PlotUnavailableError\nfrom mpc_depth.plots import plot_run\n"
        "try:\n"
        f"    plot_run({str(run_dir)!r})\n"
        "except PlotUnavailableError as exc:\n"
        "    assert isinstance(exc, ImportError) and isinstance(exc, MpcDepthError)\n"
        "    print(exc)\n"
        "else:\n"
        "    raise SystemExit('no error')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout(60))
    assert res.returncode == 0, res.stderr
    assert "pip install 'mpc-depth[plot]'" in res.stdout
    assert not (run_dir / "trajectory.png").exists()


def test_cli_plot_without_matplotlib_exits_2_with_the_hint(tmp_path, run_dir):
    fake = tmp_path / "no-matplotlib" / "matplotlib"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('No module named matplotlib')\n")
    import os

    env = {**os.environ, "PYTHONPATH": str(fake.parent)}
    res = cli("plot", run_dir, env=env)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "pip install 'mpc-depth[plot]'" in res.stderr and "Traceback" not in res.stderr


def test_pareto_figure_plots_every_cell_and_the_front(tmp_path, figures):
    """pareto.png: every cell's means in one panel per swept field, coloured by that field; the front
    joined and ringed, the knee and the paper's point (α = 0.01, β = 1e-4, a cell here) marked."""
    from mpc_depth.plots.sweep import plot_pareto

    cells = [(0.01, 0.0, 100.0, 0.02), (0.01, 1e-4, 70.0, 0.03), (0.01, 1e-3, 40.0, 0.06), (0.1, 1e-4, 80.0, 0.05)]
    summary = [
        {
            "cell": i,
            "controller.alpha": a,
            "controller.beta": b,
            "energy_mean": e,
            "mean_abs_error_mean": err,
            "runs": 3,
        }
        for i, (a, b, e, err) in enumerate(cells)
    ]
    front = [summary[2], summary[1], summary[0]]
    out = plot_pareto(
        summary,
        front,
        summary[1],
        x="energy",
        y="mean_abs_error",
        axes=["controller.alpha", "controller.beta"],
        title="t",
        path=tmp_path / "p.png",
    )
    assert out == tmp_path / "p.png"
    (fig,) = figures
    panels = [ax for ax in fig.axes if ax.get_xlabel() == "energy Σu² (N²)"]
    assert len(panels) == 2
    for ax, column in zip(panels, (0, 1)):  # coloured by α, then by β
        (scatter,) = ax.collections
        np.testing.assert_allclose(scatter.get_offsets(), [(e, err) for *_, e, err in cells])
        np.testing.assert_allclose(scatter.get_array(), [c[column] for c in cells])
        line, rings, knee, paper = ax.lines
        for front_line in (line, rings):
            np.testing.assert_allclose(front_line.get_xdata(), [40.0, 70.0, 100.0])
            np.testing.assert_allclose(front_line.get_ydata(), [0.06, 0.03, 0.02])
        assert (knee.get_xdata()[0], knee.get_ydata()[0], knee.get_marker()) == (70.0, 0.03, "D")
        assert (paper.get_xdata()[0], paper.get_ydata()[0], paper.get_marker()) == (70.0, 0.03, "*")
    assert panels[0].get_ylabel() == "mean |error|, measured depth (m)"
    assert "mean over 3 seeds" in fig._suptitle.get_text()
    labels = [x.get_text() for x in panels[0].get_legend().get_texts()]
    assert labels[:3] == [
        "grid cells (4)",
        "Pareto front (3 cells: none beats them in both)",
        "knee: α = 0.01, β = 0.0001",
    ]
    assert_png(out, size=(840, 2010), colours=[(1.0, 0.84, 0.0)])  # 13.4 × 5.6 in at 150 dpi; the gold star


def test_sweep_heatmap_holds_the_summary_means(tmp_path, figures):
    """heatmap.png of an α × β sweep: one colour mesh per metric whose cell (β index, α index) holds that
    cell's mean from sweep_summary.csv, the knee of pareto.csv and the paper's point marked."""
    import csv

    from mpc_depth.plots.sweep import plot_sweep
    from mpc_depth.studies.sweep import make_sweep, run_sweep

    alphas, betas = [0.01, 0.1], [0.0, 1e-4, 1e-3]
    sw = make_sweep(PAPER / "sine.yaml", {"controller.alpha": alphas, "controller.beta": betas}, seeds=1)
    run_sweep(sw, tmp_path, workers=1)
    summary = list(csv.DictReader(open(tmp_path / "sweep_summary.csv")))
    (knee,) = [r for r in csv.DictReader(open(tmp_path / "pareto.csv")) if r["knee"] == "true"]
    figures.clear()
    (png,) = plot_sweep(tmp_path)
    (fig,) = figures
    panels = [ax for ax in fig.axes if ax.get_title() in ("energy Σu² (N²)", "mean |error|, measured depth (m)")]
    assert [ax.get_title() for ax in panels] == ["energy Σu² (N²)", "mean |error|, measured depth (m)"]
    for ax, metric in zip(panels, ("energy", "mean_abs_error")):
        expected = np.full((3, 2), np.nan)
        for r in summary:
            expected[betas.index(float(r["controller.beta"])), alphas.index(float(r["controller.alpha"]))] = float(
                r[f"{metric}_mean"]
            )
        np.testing.assert_allclose(np.asarray(ax.collections[0].get_array()).reshape(3, 2), expected, rtol=1e-12)
        knee_marker, paper = ax.lines
        i, j = alphas.index(float(knee["controller.alpha"])), betas.index(float(knee["controller.beta"]))
        assert (knee_marker.get_xdata()[0], knee_marker.get_ydata()[0]) == (i, j)
        assert (paper.get_xdata()[0], paper.get_ydata()[0]) == (0, 1)  # α = 0.01, β = 1e-4
    assert_png(png, size=(810, 1860), colours=[], ink=(0.2, 0.9))


def test_stability_figure_maps_both_radii(tmp_path, paper_model, figures):
    """stability.png: the eq. 26 radius and the full loop's over α × β as colour meshes whose cells hold
    the margin 1 − ρ of the grid's values, with the paper's point starred."""
    from mpc_depth.analysis.stability import stability_grid
    from mpc_depth.plots.stability import plot_stability

    alphas, betas = np.linspace(0.01, 0.5, 4), np.linspace(0.0, 0.05, 3)
    grid = stability_grid(paper_model, 80, 8, alphas, betas)
    plot_stability(tmp_path / "s.png", grid, title="map")
    (fig,) = figures
    panels = [ax for ax in fig.axes if ax.collections and ax.get_xlabel()]
    assert len(panels) == 2
    for ax, key in zip(panels, ("eq26_radius", "full_loop_radius")):
        mesh = ax.collections[0]
        np.testing.assert_allclose(np.asarray(mesh.get_array()).reshape(3, 4), 1.0 - grid[key].T, rtol=1e-15)
        assert ax.get_xlim() == pytest.approx((0.0, 0.5 + 0.5 * (0.5 - 0.01) / 3))
        star = ax.lines[0]
        assert (star.get_xdata()[0], star.get_ydata()[0]) == (0.01, 1e-4) and star.get_marker() == "*"
    assert fig._suptitle.get_text() == "map"
    assert_png(tmp_path / "s.png", size=(810, 1950), colours=[], ink=(0.3, 0.9))  # two filled maps
