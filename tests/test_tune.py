"""`tune`: β of least energy within an error budget, re-measured independently; the command line."""

import json

import numpy as np
import pytest
from conftest import PAPER
from test_cli import cli

from mpc_depth.config import load_scenario
from mpc_depth.errors import ArgumentError, ScenarioError
from mpc_depth.studies.experiment import run_scenario
from mpc_depth.studies.tune import tune


@pytest.fixture(scope="module")
def sine_tuned(tmp_path_factory):
    return tune(PAPER / "sine.yaml", 0.05, tmp_path_factory.mktemp("tune"), seeds=2)


def test_tune_on_the_sine_meets_the_budget(sine_tuned):
    """Acceptance (issue 7): E = 0.05 m on the sine; the chosen β's mean error, measured again by
    run_scenario on the same noise seeds, is <= 0.05 m and equals tune's figure to 1e-9 (the sweep
    may take the batch path, held equal to the one-run path to 1e-9)."""
    res = sine_tuned
    c = res.choice
    assert c is not None and c.feasible and c.beta > 0 and c.alpha == 0.01
    sc = load_scenario(PAPER / "sine.yaml", res.overrides)
    runs = [{r["controller"]: r for r in run_scenario(sc, seed=s).rows} for s in res.noise_seeds]
    rows = [run["energy"] for run in runs]
    measured = float(np.mean([r["mean_abs_error"] for r in rows]))
    assert measured <= 0.05
    assert measured == pytest.approx(c.error_mean, rel=1e-9)
    assert float(np.mean([r["energy"] for r in rows])) == pytest.approx(c.energy_mean, rel=1e-9)
    # bisection reached the boundary: the smallest β evaluated above the choice breaks the budget and is
    # within 2 % of it (6 halvings of a third of a decade: ratio 2.154^(1/64) = 1.012)
    above = [p for p in res.points if p.alpha == c.alpha and p.beta > c.beta]
    nearest = min(above, key=lambda p: p.beta)
    assert not nearest.feasible and nearest.beta / c.beta < 1.02
    # the paper's β = 1e-4 breaks this budget (0.0546 m); β = 0 is the reference
    assert res.reference.beta == 0.0 and res.reference.error_mean < 0.035
    # the saving against β = 0 (the sine's conventional variant: same α), measured again on the same seeds:
    # eq. 29 on the mean energies of the two re-measured loops
    e_choice = float(np.mean([run["energy"]["energy"] for run in runs]))
    e_reference = float(np.mean([run["conventional"]["energy"] for run in runs]))
    assert [run["conventional"]["beta"] for run in runs] == [0.0] * len(runs)
    assert res.reference.energy_mean == pytest.approx(e_reference, rel=1e-9)
    assert res.saved_pct == pytest.approx(100 * (e_reference - e_choice) / e_reference, rel=1e-8)
    assert 15.0 < res.saved_pct < 25.0


def test_the_choice_has_the_least_energy_of_the_points_in_budget(sine_tuned):
    feasible = [p for p in sine_tuned.points if p.feasible]
    assert min(p.energy_mean for p in feasible) == sine_tuned.choice.energy_mean
    # along the grid the error grows with β and the energy falls (what the bisection relies on)
    coarse = sorted((p for p in sine_tuned.points if p.stage == "coarse"), key=lambda p: p.beta)
    assert all(a.error_mean < b.error_mean and a.energy_mean > b.energy_mean for a, b in zip(coarse, coarse[1:]))


def test_tune_checks_its_input(tmp_path):
    with pytest.raises(ArgumentError, match="--metric: 'energy' is not an error metric; allowed: mean_abs_error"):
        tune(PAPER / "sine.yaml", 0.05, tmp_path, metric="energy")
    with pytest.raises(ArgumentError, match="--max-error: expected a positive number"):
        tune(PAPER / "sine.yaml", -1.0, tmp_path)
    with pytest.raises(
        ScenarioError, match="--variant: 'fast' is not a variant of sine.yaml; allowed: conventional, energy"
    ):
        tune(PAPER / "sine.yaml", 0.05, tmp_path, variant="fast")
    with pytest.raises(ArgumentError, match="--energy-metric"):
        tune(PAPER / "sine.yaml", 0.05, tmp_path, energy_metric="watts")


def test_tune_command_end_to_end(tmp_path):
    out = tmp_path / "t"
    res = cli(
        "tune",
        PAPER / "sine.yaml",
        "--max-error",
        "0.05",
        "--seeds",
        "1",
        "--bisections",
        "3",
        "--betas",
        "log:-5:-3:5",
        "--out",
        out,
    )
    assert res.returncode == 0, res.stderr
    assert "choice: α = 0.01, β = " in res.stdout and "energy saved against β = 0" in res.stdout
    meta = json.loads((out / "tune.json").read_text())
    assert meta["choice"]["error_mean"] <= 0.05 and meta["choice"]["beta"] > 0
    assert "out_dir" not in meta  # where the API wrote it is not part of the file
    assert (out / "tune.csv").exists() and (out / "coarse" / "sweep.csv").exists()
    assert "--set compare.energy.beta=" in res.stdout
    # an impossible budget: exit 1 and say so
    res = cli(
        "tune",
        PAPER / "sine.yaml",
        "--max-error",
        "0.001",
        "--seeds",
        "1",
        "--betas",
        "0,1e-4",
        "--out",
        tmp_path / "x",
    )
    assert res.returncode == 1 and "no β meets mean_abs_error <= 0.001" in res.stderr
    res = cli("tune", PAPER / "sine.yaml", "--max-error", "0.05", "--metric", "nope", "--out", tmp_path / "y")
    assert res.returncode == 2 and "not an error metric" in res.stderr and "Traceback" not in res.stderr
