"""One front door: a bad input gives the same error class and the same message from the library
(`mpc_depth.api`) as from the command line (`error: MESSAGE` on stderr, exit 2)."""

from __future__ import annotations

import pytest
from conftest import PAPER
from test_cli import cli

STEP = PAPER / "step.yaml"
SWEEP = PAPER.parent / "sweeps" / "alpha_beta.yaml"
HUGE = ["duration=1.0e9"]  # far beyond any machine: ProblemTooLargeError from the one check
BAD_OPTION = ["controller.solver=osqp", "controller.solver_options={epsabs: 1.0e-3}"]  # osqp has no such option


def api_call(name: str, **kwargs):
    import mpc_depth.api

    return lambda: getattr(mpc_depth.api, name)(**kwargs)


CASES = {  # id: (command line arguments, API function, its arguments, the error class)
    "run-solver-option": (
        ["run", STEP, *[a for o in BAD_OPTION for a in ("--set", o)]],
        "run",
        {"scenario": STEP, "overrides": BAD_OPTION},
        "SolverOptionError",
    ),
    "run-bad-set": (
        ["run", STEP, "--set", "controller.betaa=0.1"],
        "run",
        {"scenario": STEP, "overrides": ["controller.betaa=0.1"]},
        "ScenarioError",
    ),
    "validate-too-large": (
        ["validate", STEP, "--set", HUGE[0]],
        "validate",
        {"path": STEP, "overrides": HUGE},
        "ProblemTooLargeError",
    ),
    "sweep-bad-grid-field": (
        ["sweep", STEP, "--grid", "controller.betaa=0,1"],
        "sweep",
        {"file": STEP, "grid": {"controller.betaa": "0,1"}},
        "ScenarioError",
    ),
    "sweep-too-large": (
        ["sweep", STEP, "--grid", "controller.beta=0,1", "--set", HUGE[0]],
        "sweep",
        {"file": STEP, "grid": {"controller.beta": "0,1"}, "overrides": HUGE},
        "ProblemTooLargeError",
    ),
    "tune-solver-option": (
        ["tune", STEP, "--max-error", "0.1", *[a for o in BAD_OPTION for a in ("--set", o)]],
        "tune",
        {"scenario": STEP, "max_error": 0.1, "overrides": BAD_OPTION},
        "SolverOptionError",
    ),
    "frontier-too-large": (
        ["frontier", STEP, "--set", HUGE[0]],
        "frontier",
        {"scenario": STEP, "overrides": HUGE},
        "ProblemTooLargeError",
    ),
    "compare-bad-backend": (
        ["compare-solvers", STEP, "--solvers", "daqp,nosuch"],
        "compare_solvers",
        {"scenario": STEP, "solvers": ["daqp", "nosuch"]},
        "UnknownBackendError",
    ),
    "stability-bad-set": (
        ["stability", STEP, "--set", "controller.betaa=0.1"],
        "stability",
        {"scenario": STEP, "overrides": ["controller.betaa=0.1"]},
        "ScenarioError",
    ),
    "reproduce-too-large": (
        ["reproduce", "--seeds", "1000000000000"],
        "reproduce",
        {"seeds": 10**12},
        "ProblemTooLargeError",
    ),
}
WITHOUT_OUT = {"validate"}


@pytest.mark.parametrize("case", sorted(CASES))
def test_one_bad_input_one_error_from_both_doors(tmp_path, case):
    import mpc_depth.errors

    args, name, kwargs, error = CASES[case]
    out = [] if args[0] in WITHOUT_OUT else ["--out", tmp_path / "cli"]
    res = cli(*args, *out, cwd=tmp_path)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert res.stderr.startswith("error: "), res.stderr
    assert "Traceback" not in res.stderr
    api_kwargs = kwargs if name in WITHOUT_OUT else {**kwargs, "out": tmp_path / "api"}
    with pytest.raises(getattr(mpc_depth.errors, error)) as info:
        api_call(name, **api_kwargs)()
    assert type(info.value).__name__ == error and info.value.exit_code == 2
    assert res.stderr == f"error: {info.value}\n"
    assert not (tmp_path / "api").exists() and not (tmp_path / "cli").exists()  # refused before any work


def test_init_into_used_configs_is_one_error_from_both_doors(tmp_path):
    import mpc_depth
    from mpc_depth.errors import OutputExistsError

    mpc_depth.init_configs(tmp_path / "configs")
    res = cli("init", tmp_path / "configs", cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    with pytest.raises(OutputExistsError) as info:
        mpc_depth.init_configs(tmp_path / "configs")
    assert res.stderr == f"error: {info.value}\n"


def test_plot_of_a_folder_that_is_neither_is_one_error_from_both_doors(tmp_path):
    import mpc_depth.api
    from mpc_depth.errors import ArgumentError

    (tmp_path / "empty").mkdir()
    res = cli("plot", tmp_path / "empty", cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    with pytest.raises(ArgumentError) as info:
        mpc_depth.api.plot_folder(tmp_path / "empty")
    assert res.stderr == f"error: {info.value}\n"
