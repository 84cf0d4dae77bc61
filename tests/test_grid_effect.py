"""A grid that cannot change a sweep's rows is refused before anything runs (a sweep of identical
rows would report a knee of one controller): a controller field the swept variant overrides in
`compare`, a field of a variant the sweep does not run, gamma under the quadratic cost, a Kalman
setting without the filter. The field to sweep instead is named, and it does change the rows."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import ROOT

from mpc_depth.errors import ScenarioError
from mpc_depth.studies.sweep import make_sweep, parse_axis, run_sweep

ELECTRICAL = ROOT / "configs" / "examples" / "electrical.yaml"
STEP = ROOT / "configs" / "paper" / "step.yaml"
CURRENT = ROOT / "configs" / "examples" / "current.yaml"
SHORT = ["duration=20", "reference.levels=[[0,1]]", "metrics.error_window=[0,20]", "metrics.steady_windows=[]"]


def _sweep(path, grid: dict, **kw):
    return make_sweep(path, {k: parse_axis(v, "grid") for k, v in grid.items()}, label="grid", **kw)


@pytest.mark.parametrize(
    "path, grid, kw, expect",
    [
        (ELECTRICAL, {"controller.alpha": "0.01,0.1"}, {}, "compare.electrical.alpha = 0.0535"),
        (STEP, {"controller.gamma": "0,0.1"}, {}, "has cost quadratic"),
        (STEP, {"controller.kalman_process_std": "0.1,1"}, {}, "has state true"),
        (ELECTRICAL, {"compare.energy.beta": "0,1e-4"}, {}, "variant 'energy' is not run"),
        (STEP, {"controller.beta": "0,1e-4"}, {"variant": "conventional"}, "compare.conventional.beta = 0.0"),
        (STEP, {"controller.u_trim": "0,1"}, {"variant": "conventional"}, "has β = 0"),
        (STEP, {"description": "a,b"}, {}, "only labels the runs"),
        (STEP, {"baseline": "conventional,energy"}, {}, "the reductions are measured against"),
        (STEP, {"controller.on_failure": "hold,fallback"}, {}, "(solver closed), which never fails a solve"),
    ],
)
def test_a_grid_that_changes_nothing_is_refused(path, grid, kw, expect):
    with pytest.raises(ScenarioError) as caught:
        _sweep(path, grid, overrides=SHORT, **kw)
    message = str(caught.value)
    assert message.startswith(f"--grid {next(iter(grid))}: changes nothing in the rows") and expect in message


def test_a_time_constant_of_a_current_without_a_random_part_is_refused():
    still = SHORT + ["disturbance.current.std=0"]
    with pytest.raises(ScenarioError, match="time_constant: changes nothing in the rows: .*current.std is 0"):
        _sweep(CURRENT, {"disturbance.current.time_constant": "10,60"}, overrides=still)
    assert len(_sweep(CURRENT, {"disturbance.current.time_constant": "10,60"}, overrides=SHORT).cells) == 2


def test_seeds_that_draw_nothing_are_refused():
    """Without measurement noise or a random current every seed of a cell is the same run: their
    spread would be a false zero."""
    quiet = SHORT + ["noise={std: 0.0}"]
    with pytest.raises(ScenarioError, match="seeds: 3 seeds, but the seeds draw only"):
        _sweep(STEP, {"controller.beta": "0,1e-4"}, overrides=quiet, seeds=3)
    assert len(_sweep(STEP, {"controller.beta": "0,1e-4"}, overrides=quiet, seeds=1).cells) == 2
    # one noisy cell is enough for the seeds to mean something
    noisy = _sweep(STEP, {"noise.std": "0,0.01"}, overrides=quiet, seeds=3)
    assert len(noisy.cells) == 2 and len(noisy.seeds) == 3


def test_the_field_it_names_instead_changes_the_rows(tmp_path: Path):
    sw = _sweep(ELECTRICAL, {"compare.electrical.alpha": "0.01,0.1"}, overrides=SHORT)
    rows = run_sweep(sw, tmp_path, workers=1).rows
    assert len(rows) == 2 and rows[0]["energy"] != rows[1]["energy"]


def test_a_grid_the_variant_takes_is_run(tmp_path: Path):
    """The swept variant takes the controller's field (no override): the grid reaches it; and a grid
    over a Kalman setting runs once the grid also sets the state."""
    assert len(_sweep(STEP, {"controller.alpha": "0.01,0.1"}, overrides=SHORT).cells) == 2
    sw = _sweep(STEP, {"controller.state": "kalman", "controller.kalman_process_std": "0.1,1"}, overrides=SHORT)
    assert len(sw.cells) == 2


def test_a_grid_of_one_value_is_not_refused():
    """One value changes nothing by design (a fixed setting written as a grid field): not refused."""
    assert len(_sweep(ELECTRICAL, {"controller.alpha": "0.01"}, overrides=SHORT).cells) == 1


@pytest.mark.parametrize("values", ["0,0.0", "1e-4,0.0001", "16,16.0"])
def test_a_value_given_twice_is_refused(values):
    """Two grid values that are the same setting would run the same cells twice."""
    with pytest.raises(ScenarioError, match="are the same: their cells would be the same runs"):
        _sweep(
            STEP,
            {"controller.beta" if values[0] != "1" or "16" not in values else "controller.u_max": values},
            overrides=SHORT,
        )
