"""compare-solvers: the gate passes on the paper's problem and fails when a back-end is loosened."""

import csv

import numpy as np
import pytest
from conftest import PAPER
from test_cli import cli

from mpc_depth.studies.compare import ShadowRecord, VariantComparison, summary_rows


def test_exact_backends_agree_on_the_step_scenario(tmp_path):
    res = cli("compare-solvers", PAPER / "step.yaml", "--out", tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    rows = list(csv.DictReader(open(tmp_path / "solvers.csv")))
    assert {(r["variant"], r["solver"]) for r in rows} == {
        (v, s) for v in ("conventional", "energy") for s in ("closed", "osqp", "clarabel", "daqp")
    }
    for r in rows:
        assert r["agrees"] == "true" and int(r["failed_steps"]) == 0
        assert float(r["max_diff_inactive"]) <= 1e-6
        if r["exact"] == "true":
            assert float(r["max_diff_active"]) <= 1e-6
        assert int(r["active_steps"]) > 50  # the bound is really exercised
        assert int(r["steps"]) == 2400


def test_loosened_osqp_fails_the_gate_and_names_the_steps(tmp_path):
    res = cli(
        "compare-solvers",
        PAPER / "step.yaml",
        "--solvers",
        "daqp,osqp",
        "-O",
        "osqp.eps_abs=1e-3",
        "-O",
        "osqp.eps_rel=1e-3",
        "--variant",
        "energy",
        "--out",
        tmp_path,
    )
    assert res.returncode == 1
    assert "energy/osqp" in res.stderr and "first steps k =" in res.stderr
    (osqp,) = [r for r in csv.DictReader(open(tmp_path / "solvers.csv")) if r["solver"] == "osqp"]
    assert osqp["agrees"] == "false" and int(osqp["steps_over_tol"]) > 0
    assert float(osqp["max_diff_inactive"]) > 1e-3


def test_scenario_solver_options_reach_their_backend(tmp_path):
    res = cli(
        "compare-solvers",
        PAPER / "step.yaml",
        "--solvers",
        "daqp,osqp",
        "--variant",
        "energy",
        "--set",
        "controller.solver=osqp",
        "--set",
        "controller.solver_options.eps_abs=1e-3",
        "--set",
        "controller.solver_options.eps_rel=1e-3",
        "--out",
        tmp_path,
    )
    assert res.returncode == 1


def test_bad_reference_is_refused(tmp_path):
    res = cli("compare-solvers", PAPER / "step.yaml", "--reference", "closed", "--out", tmp_path)
    assert res.returncode == 2 and "exact" in res.stderr


def test_closed_form_is_judged_on_free_steps_only():
    active = np.array([False, True, False])
    cmp = VariantComparison(
        variant="v",
        reference="daqp",
        active=active,
        t=np.arange(3.0),
        shadows={
            "daqp": ShadowRecord("daqp", True, [0.0] * 3, [1e-6] * 3, [True] * 3),
            "closed": ShadowRecord("closed", False, [0.0, 5.0, 1e-9], [1e-7] * 3, [True] * 3),
            "osqp": ShadowRecord("osqp", True, [0.0, 5e-6, 0.0], [1e-5] * 3, [True] * 3),
        },
        loop_rows={
            n: {"energy": 1.0, "mean_abs_error": 0.1, "max_abs_error": 0.2, "settling_time": 1.0, "solver_failures": 0}
            for n in ("daqp", "closed", "osqp")
        },
        loop_u_diff={"daqp": 0.0, "closed": 0.0, "osqp": 0.0},
    )
    rows = {r["solver"]: r for r in summary_rows(cmp, 1e-6)}
    assert rows["closed"]["agrees"] and rows["closed"]["max_diff_inactive"] == pytest.approx(1e-9)
    assert not rows["osqp"]["agrees"] and rows["osqp"]["first_bad_steps"] == "1"


def test_raise_policy_exits_3(tmp_path):
    res = cli(
        "run",
        PAPER / "step.yaml",
        "--set",
        "controller.solver=daqp",
        "--set",
        "controller.solver_options.iter_limit=1",
        "--set",
        "controller.on_failure=raise",
        "--out",
        tmp_path,
    )
    assert res.returncode == 3 and "step 0" in res.stderr
