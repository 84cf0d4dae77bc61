"""The sweep's one check, per cell: a grid whose later cell alone carries a bad back-end option, an
unknown solver, or a value only that cell makes invalid is refused before any cell runs, naming
that cell (studies/check.py: every distinct back-end setting of the cells is set up, every distinct
cell's weights checked; make_sweep has validated each cell's fields).

Cells are numbered with the last grid axis fastest: a grid {solver: [osqp, daqp], alpha: [a, b]}
has cells (osqp, a), (osqp, b), (daqp, a), (daqp, b). The base scenario (what every cell shares)
is fine in each case, so only the named cell can be what is refused.
"""

from __future__ import annotations

import pytest
from conftest import PAPER

import mpc_depth
from mpc_depth.errors import ScenarioError, SolverNotInstalledError, SolverOptionError

STEP = PAPER / "step.yaml"
SHORT = [
    "duration=20.0",
    "reference.levels=[[0.0, 1.0]]",
    "metrics.error_window=[0.0, 20.0]",
    "metrics.steady_windows=[[5.0, 20.0]]",
]
OSQP = ["controller.solver=osqp", "controller.solver_options={eps_abs: 1.0e-6}"]

CASES = {  # id: (grid, overrides of the base, error class, the message's start after the label)
    # a grid over the solver, whose last values take the base's OSQP option that DAQP does not know
    "option-the-later-solver-lacks": (
        {"controller.solver": ["osqp", "daqp"], "controller.alpha": [0.01, 0.02]},
        OSQP,
        SolverOptionError,
        "grid: grid cell 2: variant 'conventional' (solver daqp): controller.solver_options: unknown daqp option",
    ),
    # a grid over one option, whose last value OSQP refuses
    "option-value-only-that-cell-has": (
        {"controller.solver_options.eps_abs": [1e-6, 1e-5, -1.0]},
        ["controller.solver=osqp"],
        SolverOptionError,
        "grid: grid cell 2: variant 'conventional' (solver osqp): controller.solver_options: osqp refused its "
        "options {'eps_abs': -1.0}",
    ),
    # a grid over one option, whose last value is of the wrong type
    "option-type-only-that-cell-has": (
        {"controller.solver_options.max_iter": [4000, "many"]},
        ["controller.solver=osqp"],
        SolverOptionError,
        "grid: grid cell 1: variant 'conventional' (solver osqp): controller.solver_options: osqp option "
        "max_iter='many' (str): expected a whole number",
    ),
    # a solver qpsolvers does not have (a valid name, so only setting it up finds it)
    "unknown-qpsolvers-solver": (
        {"controller.solver": ["daqp", "osqp", "qpsolvers:nosuch"]},
        [],
        SolverNotInstalledError,
        "grid: grid cell 2: variant 'conventional' (solver qpsolvers:nosuch): qpsolvers has no installed solver "
        "'nosuch'",
    ),
    # a name no back-end has: refused by the cell's validation
    "unknown-solver": (
        {"controller.solver": ["daqp", "osqp", "nosuch"]},
        [],
        ScenarioError,
        "grid: grid cell 2 (controller.solver='nosuch'):",
    ),
    # a horizon valid on its own that makes m > p in that cell
    "horizon-only-that-cell-makes-invalid": (
        {"controller.prediction_horizon": [80, 40, 4]},
        [],
        ScenarioError,
        "grid: grid cell 2 (controller.prediction_horizon=4):",
    ),
    # a weight no solver can run, beside a neutral axis (its cells share a back-end set-up)
    "weight-only-that-cell-has": (
        {"controller.alpha": [0.01, 1e10], "controller.beta": [0.0, 1e-4]},
        [],
        ScenarioError,
        "grid: grid cell 2: variant 'conventional': controller.alpha = 1e+10: its weight α² is more than",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_later_cell_is_refused_before_any_cell_runs(case, tmp_path, monkeypatch):
    import mpc_depth.studies.sweep as sweep_module

    grid, overrides, error, message = CASES[case]

    def no_run(*args, **kwargs):
        raise AssertionError("a cell ran: the check let the sweep through")

    monkeypatch.setattr(sweep_module, "run_sweep", no_run)
    with pytest.raises(error) as info:
        mpc_depth.sweep(STEP, grid=grid, overrides=SHORT + overrides, out=tmp_path / "out")
    assert str(info.value).startswith(message), str(info.value)
    assert not (tmp_path / "out").exists()


def test_the_same_grids_without_the_bad_value_run():
    """The control: the good cells alone pass the check (what is refused is that cell's value)."""
    from mpc_depth.studies.check import check_sweep
    from mpc_depth.studies.sweep import make_sweep

    for grid, overrides in [
        ({"controller.solver": ["osqp"], "controller.alpha": [0.01, 0.02]}, OSQP),
        ({"controller.solver_options.eps_abs": [1e-6, 1e-5]}, ["controller.solver=osqp"]),
        ({"controller.solver_options.max_iter": [4000, 8000]}, ["controller.solver=osqp"]),
        ({"controller.solver": ["daqp", "osqp", "qpsolvers:daqp"]}, []),
        ({"controller.prediction_horizon": [80, 40]}, []),
        ({"controller.alpha": [0.01, 0.02], "controller.beta": [0.0, 1e-4]}, []),
    ]:
        check_sweep(make_sweep(STEP, grid, seeds=1, overrides=SHORT + overrides))
