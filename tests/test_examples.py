"""configs/examples/: each file validates through the command line and shows what it says it shows."""

import math

import numpy as np
import pytest
from conftest import ROOT
from test_cli import cli

from mpc_depth.config import load_scenario
from mpc_depth.studies.experiment import run_scenario

EXAMPLES = ROOT / "configs" / "examples"


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.yaml")), ids=lambda p: p.name)
def test_example_validates_and_runs(path):
    res = cli("validate", path)
    assert res.returncode == 0 and "ok" in res.stdout, res.stderr
    rows = run_scenario(load_scenario(path)).rows
    assert all(r["solver_failures"] == 0 for r in rows)


def rows_of(name, seeds=(0, 1)):
    sc = load_scenario(EXAMPLES / name)
    out = {}
    for seed in seeds:
        for r in run_scenario(sc, seed=seed).rows:
            out.setdefault(r["controller"], []).append(r)
    return {
        k: {
            key: float(np.mean([r[key] for r in v]))
            for key in (
                "energy",
                "energy_j",
                "mean_power_w",
                "endurance_h",
                "reduction_j_pct",
                "mean_abs_error_steady_true",
            )
        }
        for k, v in out.items()
    }


def test_power_example_endurance():
    """power.yaml's joules and endurance worked out from each run's thrust by momentum theory: two 76 mm
    propellers (A = 0.004536 m² each) in sea water (ρ = 1025) at η = 0.4 share T, so
    P(T) = |T|^1.5 / (η sqrt(2 ρ A · 2)) = 0.57971 |T|^1.5 W; with the 12 W hotel load over the 400 s
    run and the 500 Wh battery, endurance = 500 Wh / (E / 400 s)."""
    k = 1.0 / (0.4 * math.sqrt(2 * 1025.0 * 0.004536 * 2))
    assert k == pytest.approx(0.57971, rel=1e-4)  # 1 / (0.4 · sqrt(18.5976)) = 1 / 1.72499
    res = run_scenario(load_scenario(EXAMPLES / "power.yaml"))
    for r in res.rows:
        u = res.trajectories[r["controller"]].u
        thruster_j = k * float(np.sum(np.abs(u) ** 1.5)) / 6.0  # each u held Tc = 1/6 s
        total_j = thruster_j + 12.0 * 400.0
        assert r["thruster_energy_j"] == pytest.approx(thruster_j, rel=1e-12)
        assert r["energy_j"] == pytest.approx(total_j, rel=1e-12)
        assert r["energy_wh"] == pytest.approx(total_j / 3600.0, rel=1e-12)
        assert r["mean_power_w"] == pytest.approx(total_j / 400.0, rel=1e-12)
        assert r["endurance_h"] == pytest.approx(500.0 / (total_j / 400.0), rel=1e-12)
    m = rows_of("power.yaml")
    assert m["energy"]["reduction_j_pct"] > 5.0 and m["energy"]["endurance_h"] > m["conventional"]["endurance_h"]


def test_buoyancy_example_offset_and_trim():
    m = rows_of("buoyancy_trim.yaml")
    e, t, c = (m[k]["mean_abs_error_steady_true"] for k in ("energy", "energy_trimmed", "conventional"))
    assert e > 4 * t and t < 1.5 * c


def test_current_example_needs_the_disturbance_state():
    m = rows_of("current.yaml")
    assert m["kalman"]["mean_abs_error_steady_true"] > 5 * m["kalman_disturbance"]["mean_abs_error_steady_true"]
    assert m["kalman_disturbance"]["mean_abs_error_steady_true"] < 2 * m["true_state"]["mean_abs_error_steady_true"]


def test_waves_example_energy_aware_lets_waves_through_for_less_energy():
    m = rows_of("waves.yaml")
    assert m["energy"]["energy"] < 0.8 * m["conventional"]["energy"]
    assert m["energy"]["energy_j"] < m["conventional"]["energy_j"]
