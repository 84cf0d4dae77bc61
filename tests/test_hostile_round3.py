"""From a third hostile pass: each root cause, with a case that failed before its fix.

Grids over a variant's own inert field, a sweep file's name that leaves runs/, absurd Kalman or
power numbers, a Python plant that changes its number of states or names a depth state it does
not have, frontier sizes and levels, text where a list goes, logspaces past a float's range, an
electrical family with no γ > 0, a state-space entry that swamps the rank tests, and a sweep
summary whose cells were edited."""

from __future__ import annotations

import shutil

import pytest
from conftest import ROOT

import mpc_depth
from mpc_depth.errors import ArgumentError, RunFolderError, ScenarioError
from mpc_depth.studies.sweep import load_sweep, make_sweep, parse_axis

STEP = ROOT / "configs" / "paper" / "step.yaml"
SHORT = ["duration=20", "reference.levels=[[0,1]]", "metrics.error_window=[0,20]", "metrics.steady_windows=[]"]


def _sweep(grid: dict, overrides=(), **kw):
    axes = {k: parse_axis(v, "grid") for k, v in grid.items()}
    return make_sweep(STEP, axes, overrides=SHORT + list(overrides), label="grid", **kw)


@pytest.mark.parametrize(
    "grid, overrides, expect",
    [
        ({"compare.conventional.u_trim": "0,5"}, [], "the baseline 'conventional' has β = 0"),
        ({"compare.energy.kalman_process_std": "0.1,1"}, [], "the swept variant 'energy' has state true"),
        (
            {"controller.kalman_disturbance_std": "0.01,0.1"},
            ["controller.state=kalman"],
            "has kalman_disturbance false",
        ),
        ({"controller.cost": "quadratic,electrical"}, ["controller.solver=daqp"], "has gamma = 0"),
        ({"compare.energy.on_failure": "fallback,hold"}, [], "which never fails a solve"),
    ],
)
def test_a_variant_field_the_variant_leaves_inert_is_refused(grid, overrides, expect):
    with pytest.raises(ScenarioError, match="changes nothing in the rows") as caught:
        _sweep(grid, overrides)
    assert expect in str(caught.value)


def test_the_same_fields_run_once_they_act():
    assert len(_sweep({"compare.energy.u_trim": "0,5"}).cells) == 2  # the energy variant has β > 0
    sw = _sweep(
        {"controller.kalman_disturbance": "true", "controller.kalman_disturbance_std": "0.01,0.1"},
        ["controller.state=kalman"],
    )
    assert len(sw.cells) == 2


@pytest.mark.parametrize("name", ["../../escaped", "a/b", "", ".."])
def test_a_sweep_files_name_must_name_a_folder(name, tmp_path):
    shutil.copy(STEP, tmp_path / "s.yaml")
    (tmp_path / "sw.yaml").write_text(f"name: {name!r}\nbase: s.yaml\ngrid: {{controller.beta: [0, 1.0e-4]}}\n")
    with pytest.raises(ScenarioError, match="name: the name becomes a folder name"):
        load_sweep(tmp_path / "sw.yaml")


@pytest.mark.parametrize(
    "override, named",
    [
        ("controller.kalman_process_std=1e300", "controller.kalman_process_std = 1e+300"),
        ("controller.kalman_measurement_std=1e-300", "controller.kalman_measurement_std = 1e-300"),
        ("noise.dbw=2000", "kalman_measurement_std = 1e+97"),
    ],
)
def test_a_kalman_filter_without_a_finite_gain_is_refused_before_the_run(override, named):
    with pytest.raises(ScenarioError, match="the Kalman filter has no finite gain") as caught:
        mpc_depth.api.validate(STEP, SHORT + ["controller.state=kalman", override])
    assert named in str(caught.value)


def test_a_sweep_cell_whose_filter_has_no_gain_is_refused_before_any_row():
    sw = _sweep({"controller.kalman_process_std": "1,1e300"}, ["controller.state=kalman"])
    with pytest.raises(ScenarioError, match="grid cell 1: variant 'conventional': the Kalman filter"):
        mpc_depth.api.sweeps.checked_sweep(sw)


def test_a_power_model_that_overflows_is_refused():
    with pytest.raises(ScenarioError, match="power: the model gives an energy_j that is not a finite number"):
        mpc_depth.api.validate(STEP, SHORT + ["power.hotel_load_w=1e308"])


PLANT = """
import numpy as np
class P:
    {attrs}
    k = 0
    def initial_state(self, d, v): return (d, v)
    def step(self, x, u, dt, f):
        self.k += 1
        return {after} if self.k > 20 else (x[0] + dt * x[1], x[1] + dt * (u - x[1]) / 10)
    def depth(self, x): return x[0]
    def design_model(self, ts):
        return np.array([[1, ts], [0, 1 - ts / 10]]), np.array([[0], [ts / 10]]), np.array([[1, 0]])
def make(): return P()
"""


@pytest.mark.parametrize(
    "attrs, after, named",
    [
        ("pass", "(x[0],)", "the plant's step returned 1 states, where its initial state has 2"),
        ("depth_state = 'abc'", "x", "depth_state must be the index of the state that is the depth"),
        ("depth_state = 99", "x", "depth_state must be the index"),
        ("state_names = (s for s in 'zv')", "x", "state_names must be a list"),
    ],
)
def test_a_python_plants_states_are_checked(attrs, after, named, tmp_path):
    (tmp_path / "oddplant.py").write_text(PLANT.format(attrs=attrs, after=after))
    path = tmp_path / "s.yaml"
    path.write_text(
        "name: t\nduration: 5.0\nsample_time: 0.1\nplant: {kind: python, factory: 'oddplant:make'}\n"
        "reference: {kind: step, levels: [[0, 1]]}\ncontroller: {u_max: 50.0, state: model}\n"
    )
    with pytest.raises(ScenarioError, match="plant.factory: ") as caught:
        mpc_depth.run(path)
    assert named in str(caught.value)


def test_frontier_sizes_and_levels_are_checked_before_any_run():
    short = dict(seeds=1, overrides=SHORT)
    with pytest.raises(ArgumentError, match="--points: at most 10,000 values per knob"):
        mpc_depth.frontier(STEP, points=10**9, families=["alpha"], **short)
    with pytest.raises(ArgumentError, match="the alpha_beta family would run"):
        mpc_depth.frontier(STEP, points=5000, families=["alpha_beta"], **short)
    for levels in ([float("inf")], [-1.0], [], [float("nan")]):
        with pytest.raises(ArgumentError, match="--levels: expected error levels"):
            mpc_depth.frontier(STEP, points=2, families=["alpha"], levels=levels, **short)
    with pytest.raises(ArgumentError, match="--gammas: the electrical family needs a γ > 0"):
        mpc_depth.frontier(STEP, points=2, families=["electrical"], gammas=[0.0], **short)


def test_a_tune_grid_with_nothing_to_search_is_refused():
    with pytest.raises(ArgumentError, match="--betas: expected a β > 0 to search"):
        mpc_depth.tune(STEP, max_error=0.5, seeds=1, betas=[], overrides=SHORT)
    with pytest.raises(ArgumentError, match="--betas: expected a β > 0 to search"):
        mpc_depth.tune(STEP, max_error=0.5, seeds=1, betas=[0.0], overrides=SHORT)


def test_families_as_text_are_names_not_characters():
    res = mpc_depth.frontier(STEP, seeds=1, points=2, families="alpha", overrides=SHORT)
    assert {p.family for p in res.points} == {"alpha"}


@pytest.mark.parametrize("text", ["log:0:400:3", "log:-400:0:3"])
def test_a_logspace_past_a_floats_range_is_one_line(text, recwarn):
    with pytest.raises(ScenarioError, match=r"10\^-?400 is outside the numbers a float holds"):
        _sweep({"controller.beta": text})
    with pytest.raises(ArgumentError, match=r"10\^-?400 is outside"):
        mpc_depth.stability(STEP, alphas=text, betas=[0.0])
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize("entry, field", [("a", "plant.a"), ("b", "plant.b")])
def test_a_state_space_entry_past_a_physical_scale_is_named(entry, field, tmp_path):
    a = "[[0, 1e300], [0, -1.59]]" if entry == "a" else "[[0, 1], [0, -1.59]]"
    b = "[0, 1e300]" if entry == "b" else "[0, 0.0074]"
    path = tmp_path / "ss.yaml"
    path.write_text(
        "name: ss\nduration: 20.0\nsample_time: 0.1\n"
        f"plant: {{kind: state_space, a: {a}, b: {b}, c: [1, 0]}}\n"
        "reference: {kind: step, levels: [[0, 1]]}\nmetrics: {error_window: [0, 20], steady_windows: []}\n"
    )
    with pytest.raises(ScenarioError, match="is beyond ±1e\\+12") as caught:
        mpc_depth.api.validate(path)
    assert f"{field}: entry" in str(caught.value)


def test_a_sweep_summary_with_a_cell_twice_is_refused(tmp_path):
    out = tmp_path / "sw"
    mpc_depth.sweep(STEP, grid={"controller.beta": [0.0, 1e-4]}, overrides=SHORT, out=out)
    summary = out / "sweep_summary.csv"
    lines = summary.read_text().splitlines()
    summary.write_text("\n".join(lines + [lines[1]]) + "\n")  # cell 0's row again
    with pytest.raises(RunFolderError, match="column cell: cell 0 where cell 2 belongs"):
        mpc_depth.plot_sweep(out)


def test_plot_sweep_takes_one_metric_as_text(tmp_path):
    out = tmp_path / "sw"
    mpc_depth.sweep(STEP, grid={"controller.beta": [0.0, 1e-4]}, overrides=SHORT, out=out)
    assert [p.name for p in mpc_depth.plot_sweep(out, metrics="energy")] == ["lineplot.png"]
