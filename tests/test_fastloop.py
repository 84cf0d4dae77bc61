"""The closed-form batch path against the one-run path: the same closed loop to 1e-9."""

import numpy as np
import pytest

from conftest import PAPER
from mpc_depth.fastloop import compiled_kernel, make_case, run_cases, unsupported_reason
from mpc_depth.scenario import load_scenario
from mpc_depth.simulate import simulate_variant
from mpc_depth.sweep import make_sweep, run_sweep

CASES = [
    ("step.yaml", []),
    ("sine.yaml", ["controller.reference_preview=true"]),
    ("step.yaml", ["controller.state=model", "plant.uncertainty=0.3"]),
    ("triangle.yaml", ["controller.state=measured"]),
    ("sine.yaml", ["plant.substeps=7", "controller.u_max=4", "controller.prediction_horizon=20", "controller.control_horizon=3"]),
    ("step.yaml", ["noise.std=0", "initial.velocity=0.1", "duration=50", "metrics.error_window=[0, 50]",
                   "metrics.steady_windows=[[20, 50]]", "reference.levels=[[0, 1]]"]),
]
METHODS = ["numpy"] + (["numba"] if compiled_kernel() is not None else [])


@pytest.mark.parametrize("method", METHODS)
def test_batch_equals_the_one_run_path(method):
    scenarios, settings, expected = [], [], []
    for name, overrides in CASES:
        sc = load_scenario(PAPER / name, overrides)
        for variant, s in sc.variants():
            assert unsupported_reason(sc, s) is None
            scenarios.append(sc)
            settings.append(s)
            expected.append(simulate_variant(sc, variant, s, seed=3))
    # one batch holding runs of different lengths, states, previews and plants
    got = run_cases([make_case(sc, s, seed=3) for sc, s in zip(scenarios, settings)], method=method)
    assert len(got) == len(expected)
    for g, e in zip(got, expected):
        for field in ("z", "v", "y", "u"):
            np.testing.assert_allclose(getattr(g, field), getattr(e, field), rtol=0, atol=1e-9)
        np.testing.assert_array_equal(g.active, e.active)
        np.testing.assert_array_equal(g.r, e.r)


def test_unsupported_variants_are_named():
    sc = load_scenario(PAPER / "step.yaml", ["controller.solver=daqp"])
    assert "daqp" in unsupported_reason(sc, sc.controller)
    sc = load_scenario(PAPER / "step.yaml")
    assert unsupported_reason(sc, sc.controller) is None


def test_a_sweep_gives_the_same_rows_with_and_without_the_batch_path(tmp_path):
    from dataclasses import replace

    sw = make_sweep(PAPER / "sine.yaml", {"controller.alpha": [0.01, 0.2], "controller.beta": [0.0, 1e-4, 1e-3],
                                          "controller.reference_preview": [False, True]}, seeds=2)
    fast, slow = tmp_path / "fast", tmp_path / "slow"
    fast.mkdir()
    slow.mkdir()
    run_sweep(sw, fast, workers=1)
    run_sweep(replace(sw, fast=False), slow, workers=1)
    a, b = (fast / "sweep.csv").read_text(), (slow / "sweep.csv").read_text()
    assert a.count("\n") == 25
    rows_a = [line.split(",") for line in a.splitlines()[1:]]
    rows_b = [line.split(",") for line in b.splitlines()[1:]]
    header = a.splitlines()[0].split(",")
    for ra, rb in zip(rows_a, rows_b):
        for col, x, y in zip(header, ra, rb):
            if x != y:  # identical text, or numbers equal to 1e-9
                assert float(x) == pytest.approx(float(y), rel=1e-9, abs=1e-12), col


def test_a_mixed_sweep_takes_both_paths(tmp_path):
    sw = make_sweep(PAPER / "step.yaml", {"controller.solver": ["closed", "daqp"]}, seeds=1)
    result = run_sweep(sw, tmp_path, workers=1)
    closed, daqp = result.rows
    assert closed["status"] == daqp["status"] == "ok"
    assert closed["solve_time_median_us"] == "" and float(closed["energy"]) > 0
    assert float(daqp["energy"]) == pytest.approx(float(closed["energy"]), rel=0.05)  # a different controller when clipping
