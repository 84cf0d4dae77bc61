"""From the fourth hostile pass's doubtful cases and a fifth pass, each with a case that failed
before its fix.

Fourth pass: a thruster table whose power falls as its thrust rises (columns reversed, a typing
slip) is refused beyond the few tenths of a percent the bollard data's last points dip by; the
library's `out` of a type that is no folder (a number, a flag, a function giving one) is a TypeError
naming `out` before anything runs. (A "compiler" that writes no library is in test_export.py; a lag
far longer than the sample in test_thrusters.py.)

Fifth pass: run.json's margins of a variant fed an estimate (they were the true-state loop's); the
Pareto front across sample times (Σu² halves with the samples); `sweep --timing` on the batch path
(silently blank); an error window that holds no sample; the disturbance force's documented sign;
the heatmap's key of marks it did not draw; `reproduce --paper-dir` without the paper's variants;
`compare-solvers` with native beside a quadratic variant; the stability caption's unit for a fin."""

from __future__ import annotations

import csv
import json
import random
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

import mpc_depth
from mpc_depth.analysis.margins import scenario_margins
from mpc_depth.analysis.metrics import window_mask
from mpc_depth.api.checks import comparison_plan
from mpc_depth.config import load_scenario
from mpc_depth.config.sections import window_has_sample
from mpc_depth.config.thruster import POWER_FALL, preset_info, preset_names
from mpc_depth.errors import ArgumentError, BackendCapabilityError, ScenarioError
from mpc_depth.plots.sweep import _heatmap_key

STEP = ROOT / "configs" / "paper" / "step.yaml"
BOX = ["controller.u_max=3", "controller.u_min=-2"]  # within the tables below


def table(forward: str, reverse: str = "[[1, 5], [2, 20]]") -> list[str]:
    return [f"power.thruster={{model: table, forward: {forward}, reverse: {reverse}}}", *BOX]


@pytest.mark.parametrize(
    "forward, reverse, side, falls",
    [
        ("[[1, 50], [2, 30], [3, 10]]", "[[1, 5], [2, 20]]", "forward", "from 50 W at 1 N to 30 W at 2 N"),
        ("[[1, 5], [2, 20], [3, 30]]", "[[1, 40], [2, 2]]", "reverse", "from 40 W at 1 N to 2 W at 2 N"),
        # a slow fall: each step under the noise allowance, the whole fall past it
        ("[[1, 100], [2, 97], [3, 94]]", "[[1, 5], [2, 20]]", "forward", "from 100 W at 1 N to 94 W at 3 N"),
    ],
)
def test_a_table_whose_power_falls_as_thrust_rises_is_refused(forward, reverse, side, falls):
    with pytest.raises(ScenarioError) as caught:
        load_scenario(STEP, table(forward, reverse))
    text = str(caught.value)
    assert f"power.thruster.{side}" in text and f"power falls {falls}" in text, text
    assert "rises with its thrust" in text


def test_a_fall_within_measurement_noise_is_kept_as_measured():
    """A dip of 4 % of the side's largest power is kept (the bollard tables' last points dip by
    0.2 %); every shipped preset loads."""
    dip = 100 * (1 - 0.8 * POWER_FALL)
    sc = load_scenario(STEP, table(f"[[1, 50], [2, 100], [3, {dip}]]"))
    assert sc.power.thruster.forward[-1] == (3.0, dip)
    for name in preset_names():
        info = preset_info(name)
        assert load_scenario(STEP, [f"power.thruster={{preset: {name}}}", "controller.u_min=-16"]).power.thruster, info


@pytest.mark.parametrize(
    "out, named",
    [(5, "out: "), (True, "out: "), (3.5, "out: "), (lambda name: 7, "out('paper-step")],
)
@pytest.mark.parametrize("call", ["run", "sweep", "export"])
def test_an_out_that_is_no_folder_is_a_type_error_naming_out(tmp_path, monkeypatch, out, named, call):
    monkeypatch.chdir(tmp_path)
    kwargs = {"grid": {"controller.beta": [0.0, 1e-4]}} if call == "sweep" else {}
    with pytest.raises(TypeError) as caught:
        getattr(mpc_depth, call)(STEP, out=out, **kwargs)
    text = str(caught.value)
    assert text.startswith(named) and "expected a folder's path (str or os.PathLike)" in text, text
    assert type(out(None) if callable(out) else out).__name__ in text
    assert list(tmp_path.iterdir()) == []  # nothing written, no folder named "5" or "True"


# ---------------------------------------------------------------------------------------------
# the fifth pass

KALMAN = ROOT / "configs" / "examples" / "kalman.yaml"
SHORT_STEP = ["duration=20", "reference.levels=[[0,1]]", "metrics.error_window=[0,20]", "metrics.steady_windows=[]"]


def test_margins_are_given_only_for_the_loop_they_are_of():
    """A variant fed the true state gets numbers; one fed a Kalman or finite-difference estimate a
    note (its estimator is in its loop: the true-state loop's gain margin 5.2 is not the Kalman
    loop's, which a plant gain of 40 does not destabilise)."""
    margins = scenario_margins(load_scenario(KALMAN))
    assert margins["true_state"]["gain_margin"] > 1 and "note" not in margins["true_state"]
    for name, state in (("kalman", "kalman"), ("finite_difference", "measured")):
        assert set(margins[name]) == {"note"} and f"{state!r} state" in margins[name]["note"], margins[name]


def test_a_sample_time_grid_compares_joules_not_the_sum_of_squares(tmp_path):
    """Σu² halves with the samples at the same thrust: across sample times the front's x is the
    joules (Tc 0.1 s: fewer joules at the same error, on the front; it was dropped), and an explicit
    x of Σu² is refused."""
    res = mpc_depth.sweep(STEP, grid={"sample_time": [0.1, 0.2]}, overrides=SHORT_STEP, workers=1, out=tmp_path / "s")
    assert json.loads((tmp_path / "s" / "sweep.json").read_text())["pareto"]["x"] == "energy_j"
    by = {float(r["sample_time"]): r for r in res.summary}
    assert by[0.2]["energy_mean"] < by[0.1]["energy_mean"] and by[0.1]["energy_j_mean"] < by[0.2]["energy_j_mean"]
    assert 0.1 in [float(r["sample_time"]) for r in res.front]  # Σu² had dropped it for Tc 0.2 s
    from mpc_depth.studies.sweep import make_sweep

    with pytest.raises(ScenarioError, match="pareto: x energy .*sum over the samples.*energy_j"):
        make_sweep(STEP, {"sample_time": [0.1, 0.2]}, overrides=SHORT_STEP, pareto_x="energy")
    with pytest.raises(ScenarioError, match="pareto: y energy .*sum over the samples"):
        make_sweep(
            STEP, {"sample_time": [0.1, 0.2]}, overrides=SHORT_STEP, pareto_x="mean_abs_error", pareto_y="energy"
        )
    assert make_sweep(STEP, {"controller.beta": [0.0, 1e-4]}, overrides=SHORT_STEP).pareto_x == "energy"
    one = {"sample_time": [0.1], "controller.beta": [0.0, 1e-4]}  # one sample time: Σu² compares
    assert make_sweep(STEP, one, overrides=SHORT_STEP, pareto_x="energy").pareto_x == "energy"


def test_sweep_timing_on_the_batch_path_is_refused(tmp_path):
    grid = {"controller.beta": [0.0, 1e-4]}
    with pytest.raises(ArgumentError, match=r"timing.*--no-fast"):
        mpc_depth.sweep(STEP, grid=grid, overrides=SHORT_STEP, workers=1, timing=True)
    rows = mpc_depth.sweep(STEP, grid=grid, overrides=SHORT_STEP, workers=1, timing=True, fast=False).rows
    assert all(r["solve_time_median_us"] > 0 for r in rows)
    lag = [*SHORT_STEP, "power.thruster.time_constant=0.05"]  # a thruster lag: every cell on the one-run path
    rows = mpc_depth.sweep(STEP, grid=grid, overrides=lag, workers=1, timing=True).rows
    assert {r["path"] for r in rows} == {"single"} and all(r["solve_time_median_us"] > 0 for r in rows)
    with pytest.raises(ArgumentError, match=r"timing \(--timing\): 2 of 2 cells take the batch path"):
        mpc_depth.sweep(STEP, grid=grid, overrides=SHORT_STEP, workers=1, timing=True)
    done = subprocess.run(
        [sys.executable, "-m", "mpc_depth", "sweep", str(STEP), "--grid", "controller.beta=0,1e-4", "--timing"]
        + [f"--set={o}" for o in SHORT_STEP]
        + ["--out", str(tmp_path / "t")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2 and "--no-fast" in done.stderr and not (tmp_path / "t").exists()


def test_an_error_window_that_holds_no_sample_is_refused():
    """The step's samples fall every 1/6 s up to 399.833 s: [399.9, 400] holds none (every error
    metric was empty), [399.8, 400] holds one."""
    with pytest.raises(ScenarioError, match=r"metrics.error_window: holds no sample.*399.833 s"):
        load_scenario(STEP, ["metrics.error_window=[399.9,400]"])
    with pytest.raises(ScenarioError, match=r"metrics.steady_windows\[1\]: holds no sample"):
        load_scenario(STEP, ["metrics.steady_windows=[[0,100],[100.01,100.1]]"])
    assert load_scenario(STEP, ["metrics.error_window=[399.8,400]"]).error_window == (399.8, 400.0)


def test_the_window_check_reads_windows_as_the_metrics_do():
    """window_has_sample against window_mask on the times themselves, on random windows (many with an
    end on or a hair from a sample)."""
    rng = random.Random(5)
    for _ in range(3000):
        n, tc = rng.randint(1, 60), rng.choice([0.1, 1 / 6, 0.25, 0.05, 1.0])
        t = np.arange(n) * tc
        a = rng.choice([rng.uniform(-0.1, n * tc), rng.randrange(n) * tc + rng.choice([-1e-10, 0.0, 1e-10])])
        b = a + rng.choice(
            [rng.uniform(0, 3 * tc), tc, 1e-9, rng.randint(1, 3) * tc + rng.choice([-1e-10, 0.0, 1e-10])]
        )
        if b > a:
            assert window_has_sample(a, b, n, tc) == bool(window_mask(t, [(a, b)]).any()), (a, b, n, tc)


def test_the_disturbance_force_column_is_positive_down(tmp_path):
    """A buoyancy of +5 N (the vehicle floats up) is a force of −5 N, positive down as the thrust: so
    trajectory.csv holds and its column reference says (it said positive up)."""
    mpc_depth.run(STEP, overrides=[*SHORT_STEP, "disturbance.buoyancy=5"], out=tmp_path / "r")
    rows = list(csv.DictReader(open(tmp_path / "r" / "trajectory.csv")))
    assert {float(r["force_energy"]) for r in rows} == {-5.0}
    columns = json.loads((tmp_path / "r" / "run.json").read_text())["columns"]["trajectory.csv"]
    assert "positive down" in columns["force_<variant>"]["description"]


def test_the_heatmap_key_names_only_the_marks_it_draws():
    ab = ["controller.alpha", "controller.beta"]
    on_grid = [[0.005, 0.01], [0.0, 1e-4]]
    knee = {"controller.alpha": "0.005", "controller.beta": "0.0"}
    assert _heatmap_key(ab, on_grid, knee) == "◇ knee of the Pareto front, ★ the paper's weights α = 0.01, β = 1e-4"
    assert _heatmap_key(ab, [[0.005, 0.02], [0.0, 1e-4]], None) == ""  # the paper's α is off the grid
    other = ["compare.energy.alpha", "compare.energy.beta"]  # tune's grid: no star is drawn there
    assert _heatmap_key(other, on_grid, {"compare.energy.alpha": "0.005", "compare.energy.beta": "0.0"}) == (
        "◇ knee of the Pareto front"
    )
    assert _heatmap_key(["controller.beta"], [[0.0, 1e-4]], None) == ""


def test_reproduce_names_the_paper_file_without_the_papers_variants(tmp_path):
    folder = tmp_path / "paper"
    folder.mkdir()
    for name in ("sine.yaml", "triangle.yaml"):
        (folder / name).write_text((ROOT / "configs" / "paper" / name).read_text())
    (folder / "step.yaml").write_text(STEP.read_text().replace("conventional", "base"))
    with pytest.raises(ScenarioError, match=r"step.yaml: compare: reproduce runs .* lacks conventional"):
        mpc_depth.reproduce(seeds=2, paper_dir=folder, out=tmp_path / "out", plot=False)
    assert not (tmp_path / "out").exists()


def test_compare_solvers_leaves_native_out_of_a_quadratic_variant():
    sc = load_scenario(STEP)
    settings = dict(sc.variants())["energy"]
    names, ref, _, skipped = comparison_plan("energy", settings, ["native", "daqp"], None, 1e-6, 1e-5)
    assert names == ["daqp"] and ref == "daqp" and list(skipped) == ["native"]
    with pytest.raises(BackendCapabilityError, match=r"variant 'energy' has the quadratic cost.*--solvers"):
        comparison_plan("energy", settings, ["native"], None, 1e-6, 1e-5)
    with pytest.raises(BackendCapabilityError, match=r"variant 'energy' has the quadratic cost.*--reference"):
        comparison_plan("energy", settings, ["closed", "daqp"], "native", 1e-6, 1e-5)
    help_text = subprocess.run(
        [sys.executable, "-m", "mpc_depth", "compare-solvers", "--help"], capture_output=True, text=True
    ).stdout
    assert "clarabel, native, scs" in " ".join(help_text.replace("│", " ").split())


def test_the_stability_caption_gives_a_fins_unit():
    result = mpc_depth.stability(ROOT / "configs" / "vehicles" / "dsrv_step.yaml", alphas=[0.46], betas=[0.0])
    assert result.input_unit == "rad"
    from mpc_depth.cli.stability import _margins_table

    caption = str(_margins_table(result).caption)
    assert "fin angle per metre" in caption and "(rad/m)" in caption


def test_a_preset_name_that_is_no_text_is_a_type_error():
    with pytest.raises(TypeError, match=r"name: expected a vehicle preset's name \(text\); found NoneType"):
        mpc_depth.vehicle(None)
    with pytest.raises(TypeError, match=r"name: expected a thruster preset's name \(text\); found int"):
        mpc_depth.thruster(3)


@pytest.mark.parametrize("name", ["sine.yaml", "triangle.yaml"])
def test_a_periodic_reference_shorter_than_two_samples_is_refused(name):
    """The paper's sample time is 1/6 s: a period under 1/3 s is sampled as another, slower wave."""
    path = ROOT / "configs" / "paper" / name
    with pytest.raises(ScenarioError, match=r"reference.period: (at most|shorter than) two samples.*aliased"):
        load_scenario(path, ["reference.period=0.3"])
    assert load_scenario(path, ["reference.period=0.34"]).reference.period == 0.34
    two = "reference.period=0.3333333333333333"  # two samples a period: a sine is flat there, a triangle alternates
    if name == "sine.yaml":
        with pytest.raises(ScenarioError, match=r"reference.period: at most two samples"):
            load_scenario(path, [two])
    else:
        assert load_scenario(path, [two]).reference.period == pytest.approx(1 / 3)


def test_plot_of_a_sweep_that_stopped_says_to_resume_it(tmp_path):
    mpc_depth.sweep(STEP, grid={"controller.beta": [0.0, 1e-4]}, overrides=SHORT_STEP, workers=1, out=tmp_path / "s")
    (tmp_path / "s" / "sweep_summary.csv").unlink()  # as a sweep stopped before its end leaves it
    from mpc_depth.api.runs import plot_kind  # `mpc-depth plot FOLDER`'s reading of the folder

    with pytest.raises(ArgumentError, match=r"holds sweep.csv but no sweep_summary.csv.*--resume"):
        plot_kind(tmp_path / "s")
