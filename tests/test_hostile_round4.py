"""From a fourth hostile pass: each root cause, with a case that failed before its fix.

Export prefixes whose files or names collide with the C's own (a standard header, a CMake target, a
static function or macro of the generated C), an iteration cap past the C's int32_t, float constants
past float's range or below its least magnitude, a bound sampled over absurdly many noise streams;
a thruster preset beside another model, a dead band no thrust passes; the frontier's grids and flags
from the library, its cells' weights checked as a sweep's; a table map's γ checked as a power law's."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

import mpc_depth
from mpc_depth.errors import ArgumentError, ScenarioError

STEP = ROOT / "configs" / "paper" / "step.yaml"
T200 = ROOT / "configs" / "vehicles" / "bluerov2-heavy_t200_step.yaml"
SHORT = ["duration=20", "reference.levels=[[0,1]]", "metrics.error_window=[0,20]", "metrics.steady_windows=[]"]
T200_SHORT = ["duration=10", "reference.levels=[[0,1]]", "metrics.error_window=[0,10]", "metrics.steady_windows=[]"]


@pytest.mark.parametrize(
    "prefix, solver, named",
    [
        ("math", "closed", "standard C header"),
        ("stdio", "closed", "standard C header"),
        ("all", "closed", "CMake reserves"),
        ("help", "closed", "CMake reserves"),
        ("QP", "daqp", "QP_ITERATION_LIMIT"),  # the C's own macro: the status on the cap would be -1
        ("box_qp", "daqp", "box_qp_step"),  # the C's own static function
    ],
)
def test_an_export_prefix_that_collides_with_the_cs_names_is_refused(prefix, solver, named):
    with pytest.raises(ArgumentError, match="prefix") as caught:
        mpc_depth.export(STEP, overrides=SHORT + [f"controller.solver={solver}"], prefix=prefix, bound_seeds=2)
    assert named in str(caught.value)


def test_prefixes_that_collide_with_nothing_still_export():
    for prefix in ("U", "N", "kalman", "plan"):
        result = mpc_depth.export(STEP, overrides=SHORT + ["controller.solver=daqp"], prefix=prefix, bound_seeds=2)
        assert f"{prefix}.h" in result.files


def test_an_iteration_cap_past_the_cs_counter_is_refused():
    with pytest.raises(ArgumentError, match="int32_t"):
        mpc_depth.export(STEP, overrides=SHORT + ["controller.solver=daqp"], max_iter=2**31, bound_seeds=2)
    assert mpc_depth.export(STEP, overrides=SHORT + ["controller.solver=daqp"], max_iter=2**31 - 1, bound_seeds=2)


def test_an_iteration_cap_on_the_closed_form_is_refused(tmp_path):
    # the closed form does not iterate: a cap there would change nothing, and nothing is written
    out = tmp_path / "c"
    with pytest.raises(ArgumentError, match="closed form, which has no iterations"):
        mpc_depth.export(STEP, overrides=SHORT + ["controller.solver=closed"], max_iter=5, out=out)
    assert not out.exists()
    assert mpc_depth.export(STEP, overrides=SHORT + ["controller.solver=closed"], bound_seeds=2)


def test_float_constants_are_within_floats_range():
    from mpc_depth.export.emit import number

    with pytest.raises(ArgumentError, match="beyond float's range"):
        mpc_depth.export(STEP, overrides=SHORT + ["controller.u_max=1e39"], precision="float")
    assert number(1e-50, "float") == "0.0f"  # what float holds, not a constant the compiler truncates
    assert number(0.1, "float") == "0.100000001f"


def test_a_bound_over_absurdly_many_noise_streams_is_refused_before_sampling(monkeypatch):
    from mpc_depth.export import bound

    def sampled(*args, **kwargs):
        raise AssertionError("the bound was sampled")

    monkeypatch.setattr(bound, "sample_bound", sampled)
    with pytest.raises(ArgumentError, match="bound_seeds: at most"):
        mpc_depth.export(STEP, overrides=SHORT + ["controller.solver=daqp"], bound_seeds=10**12)


@pytest.mark.parametrize(
    "thruster, named",
    [
        ("{preset: t200-16v, count: 4, model: momentum}", "would discard the table"),
        ("{preset: t200-16v, count: 4, model: power_law, c_forward: 1.0, c_reverse: 1.5}", "would discard the table"),
        ("{preset: t200-16v, count: 4, deadband: 60}", "no thrust would ever be produced"),
        ("{model: table, forward: [[10, 25], [20, 90]], reverse: [[10, 30], [20, 100]], deadband: 20}", "no thrust"),
    ],
)
def test_a_thruster_that_would_be_silently_another_is_refused(thruster, named):
    with pytest.raises(ScenarioError, match="power.thruster") as caught:
        mpc_depth.load_scenario(T200, T200_SHORT + [f"power.thruster={thruster}"])
    assert named in str(caught.value)


def test_a_preset_with_its_own_model_and_a_narrower_dead_band_still_load():
    sc = mpc_depth.load_scenario(T200, T200_SHORT + ["power.thruster={preset: t200-16v, model: table, deadband: 5}"])
    assert sc.power.thruster.deadband == 5


def _frontier(**kw):
    return mpc_depth.frontier(
        STEP, overrides=SHORT, families=["alpha", "beta"], points=2, seeds=1, refine_budget=0, workers=1, **kw
    )


@pytest.mark.parametrize(
    "kw, named",
    [
        ({"alphas": [True, 0.1]}, "--alphas: expected finite numbers"),
        ({"alphas": [None, 0.1]}, "--alphas: expected finite numbers"),
        ({"betas": ["0.001"]}, "--betas: expected finite numbers"),
        ({"alphas": "-1,0.1"}, "--alphas: every value must be >= 0"),
        ({"levels": [True]}, "--levels: expected error levels"),
        ({"levels": "0.4,-1"}, "--levels: every value must be > 0"),
        ({"electrical_with_beta": "no"}, "electrical_with_beta: expected True or False"),
        ({"alphas": [0.01, 1e154]}, "lost in rounding"),  # a sweep refuses the same cell
        ({"betas": [0, 1e300]}, "lost in rounding"),
    ],
)
def test_the_frontiers_grids_and_flags_are_checked_before_any_run(kw, named):
    with pytest.raises((ArgumentError, ScenarioError)) as caught:
        _frontier(**kw)
    assert named in str(caught.value)


def test_the_frontiers_grids_and_levels_take_the_range_grammar_as_text():
    res = _frontier(alphas="0.02,0.1", levels="0.4,0.41")
    assert res.levels == [0.4, 0.41]
    assert {0.02, 0.1} <= {p.alpha for p in res.points}


def test_a_table_maps_gamma_is_checked_as_a_power_laws():
    over = T200_SHORT + ["controller.cost=electrical", "controller.solver=native"]
    with pytest.raises(ScenarioError, match="the table's envelope"):
        mpc_depth.run(T200, overrides=over + ["controller.gamma=1e300"])
    assert mpc_depth.run(T200, overrides=over + ["controller.gamma=0.001"]).rows


@pytest.mark.parametrize("args", [["--prefix", ""], ["--on-cap="], ["--precision", ""]])
def test_an_empty_option_that_is_not_a_folder_is_not_told_about_folders(args, tmp_path):
    entry = str(Path(sys.executable).parent / "mpc-depth")
    res = subprocess.run([entry, "export", str(STEP), *args], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert res.returncode == 2 and "an empty value for --" in res.stderr
    assert "current folder" not in res.stderr
    out = subprocess.run(
        [entry, "export", str(STEP), "--out", ""], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert out.returncode == 2 and "('.' names the current folder)" in out.stderr


@pytest.mark.parametrize("table", [False, True])
def test_native_on_a_box_far_wider_than_its_inputs_still_solves(table):
    """The native solver's stopping test is scaled by the problem's own size, not by the box alone: a
    box of ±1e14 N, where the inputs stay within tens of newtons, gives the inputs of a box of ±1e4 N
    (neither binds). Scaled by the box, the first sample's residual at U = 0 was already "solved":
    every step returned u = 0, with no failure and exit 0."""
    from mpc_depth.loop.batch import make_case, run_cases
    from mpc_depth.loop.simulate import simulate_variant

    power = ["power.thruster={model: power_law, c_forward: 1.0, c_reverse: 1.45}"]
    if table:
        # T^1.5 W sampled up to 100 N, and one point at 1e15 N (a table's last point sets its range)
        points = "[[0, 0], [10, 31.6], [100, 1000], [1e15, 3.16e22]]"
        power = [f"power.thruster={{model: table, forward: {points}, reverse: {points}}}"]
    u = {}
    for limit in (1e4, 1e14):
        sc = mpc_depth.load_scenario(
            STEP,
            SHORT
            + power
            + [
                f"controller.u_max={limit}",
                f"controller.u_min={-limit}",
                "compare={e: {cost: electrical, solver: native, gamma: 0.0017, alpha: 0.0535, beta: 0}}",
                "baseline=e",
            ],
        )
        traj = simulate_variant(sc, "e", dict(sc.variants())["e"])
        assert traj.ok.all()
        u[limit] = traj.u
        (batch,) = run_cases([make_case(sc, dict(sc.variants())["e"])])  # the batch path's own stopping test
        assert batch.ok.all()
        np.testing.assert_allclose(batch.u, traj.u, rtol=0, atol=1e-9 * max(1.0, np.abs(traj.u).max()))
    assert np.abs(u[1e4]).max() > 1.0  # the loop moves
    np.testing.assert_allclose(u[1e14], u[1e4], rtol=0, atol=1e-6)
