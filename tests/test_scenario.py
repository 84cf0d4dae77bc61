"""YAML scenario -> validated Scenario: the paper's files, overrides, and one message per problem."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
try:
    import mpc_depth  # noqa: F401  # installed: take it as it is
except ImportError:  # not installed: run from the source tree
    sys.path.insert(0, str(ROOT))

from mpc_depth.config import (  # noqa: E402  # after the path is set
    ControllerSettings,
    Scenario,
    StepReference,
    apply_overrides,
    load_scenario,
    load_scenario_dict,
    scenario_from_dict,
)
from mpc_depth.errors import ScenarioError  # noqa: E402  # after the path is set

PAPER = ROOT / "configs" / "paper"

MINIMAL = """\
name: t
duration: 10.0
sample_time: 0.5
reference: {kind: step, levels: [[0.0, 1.0], [5.0, 0.0]]}
noise: {dbw: 28}
controller: {alpha: 0.01, beta: 1.0e-4, prediction_horizon: 10, control_horizon: 2, u_max: 16.0}
compare:
  conventional: {beta: 0.0}
  energy: {}
baseline: conventional
metrics: {error_window: [0.0, 10.0], steady_windows: [[1.0, 5.0]]}
"""


def write(tmp_path: Path, text: str, name: str = "scenario.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# --- the paper's scenarios -------------------------------------------------------------------


@pytest.mark.parametrize("name, kind", [("step", "step"), ("sine", "sine"), ("triangle", "triangle")])
def test_paper_files_have_the_design_values(name, kind):
    s = load_scenario(PAPER / f"{name}.yaml")
    assert s.reference.kind == kind
    assert s.duration == 400.0 and s.n_samples == 2400
    c = s.controller
    assert (c.prediction_horizon, c.control_horizon, c.u_max) == (80, 8, 16.0)
    assert (c.alpha, c.beta, c.solver, c.state) == (0.01, 1.0e-4, "closed", "true")
    assert s.noise.dbw == 28 and s.noise.sigma == pytest.approx(0.02512, abs=1e-5)
    variants = dict(s.variants())
    assert list(variants) == ["conventional", "energy"]
    assert all(isinstance(v, ControllerSettings) for v in variants.values())
    assert variants["conventional"].beta == 0.0 and variants["energy"].beta == 1.0e-4
    assert variants["conventional"].prediction_horizon == 80
    assert s.baseline_name == "conventional"
    assert s.source == str(PAPER / f"{name}.yaml") and s.base_dir == PAPER.resolve()


def test_step_levels_and_windows():
    s = load_scenario(PAPER / "step.yaml")
    assert s.reference == StepReference(kind="step", levels=[(0.0, 1.0), (200.0, 0.0)])
    assert s.error_window == (0.0, 400.0)
    assert s.metrics.steady_windows == [(20.0, 200.0), (220.0, 400.0)]


def test_to_dict_is_json_and_round_trips():
    s = load_scenario(PAPER / "step.yaml")
    d = s.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert "source" not in d
    again = scenario_from_dict(d)
    assert again.to_dict() == d and again.source is None
    assert scenario_from_dict(d, source=str(PAPER / "step.yaml")) == s


def test_source_is_not_a_field_and_paths_are_relative_to_the_file(tmp_path):
    s = load_scenario(write(tmp_path, MINIMAL))
    assert s.resolve_path("points.csv") == tmp_path.resolve() / "points.csv"
    assert s.model_copy(update={"seed": 3}).source == s.source
    with pytest.raises(ScenarioError, match="unknown field 'source'"):
        load_scenario(write(tmp_path, MINIMAL + "source: x.yaml\n"))


def test_ints_for_floats_and_unquoted_true_state(tmp_path):
    text = MINIMAL.replace("duration: 10.0", "duration: 10").replace("u_max: 16.0", "u_max: 16, state: true")
    s = load_scenario(write(tmp_path, text))
    assert s.duration == 10.0 and isinstance(s.duration, float)
    assert s.controller.state == "true" and s.controller.u_max == 16.0


# --- overrides -------------------------------------------------------------------------------


def test_overrides_types_and_nesting():
    s = load_scenario(
        PAPER / "step.yaml",
        [
            "controller.beta=0.002",
            "controller.reference_preview=true",
            "controller.solver=osqp",
            "controller.solver_options.eps_abs=1e-3",
            "compare.energy.beta=1e-3",
            "reference.levels=[[0,1],[100,2]]",
            "seed=7",
        ],
    )
    c = s.controller
    assert c.beta == 0.002 and c.reference_preview is True and c.solver == "osqp"
    assert c.solver_options == {"eps_abs": 1e-3}
    assert dict(s.variants())["energy"].beta == 1e-3
    assert dict(s.variants())["conventional"].beta == 0.0
    assert s.reference.levels == [(0.0, 1.0), (100.0, 2.0)] and s.seed == 7


def test_override_switches_noise_kind(tmp_path):
    s = load_scenario(PAPER / "step.yaml", ["noise.std=0"])
    assert s.noise.dbw is None and s.noise.std == 0.0 and s.noise.sigma == 0.0
    s = load_scenario(write(tmp_path, MINIMAL.replace("{dbw: 28}", "{std: 0.1}")), ["noise.dbw=28"])
    assert s.noise.std is None and s.noise.sigma == pytest.approx(0.02512, abs=1e-5)


def test_apply_overrides_copies_and_accepts_pairs():
    data = load_scenario_dict(PAPER / "step.yaml")
    out = apply_overrides(data, [("controller.alpha", 0.5), "compare.new.beta=0"])
    assert out["controller"]["alpha"] == 0.5 and out["compare"]["new"] == {"beta": 0}
    assert data["controller"]["alpha"] == 0.01 and "new" not in data["compare"]
    assert scenario_from_dict(data, overrides={"controller.alpha": 0.5}).controller.alpha == 0.5


@settings(max_examples=25, deadline=None)
@given(alpha=st.floats(0, 10), beta=st.floats(0, 1), m=st.integers(1, 20), extra=st.integers(0, 20))
def test_override_round_trip(alpha, beta, m, extra):
    data = load_scenario_dict(PAPER / "step.yaml")
    s = scenario_from_dict(
        data,
        overrides=[
            f"controller.alpha={alpha!r}",
            f"controller.beta={beta!r}",
            f"controller.control_horizon={m}",
            f"controller.prediction_horizon={m + extra}",
        ],
    )
    assert (s.controller.alpha, s.controller.beta) == (alpha, beta)
    assert scenario_from_dict(s.to_dict()).to_dict() == s.to_dict()


# --- one message per problem -----------------------------------------------------------------

INVALID = [
    # (yaml text, or "--set OVERRIDE" on MINIMAL, error type, message substrings)
    (MINIMAL + "colour: red\n", ScenarioError, ["colour: unknown field 'colour'; allowed: name,"]),
    (
        MINIMAL.replace("beta: 1.0e-4", "betaa: 1.0e-4"),
        ScenarioError,
        ["controller.betaa: unknown field 'betaa'; allowed: alpha, beta, prediction_horizon", "did you mean 'beta'"],
    ),
    (
        MINIMAL.replace("prediction_horizon: 10", "prediction_horizon: ten"),
        ScenarioError,
        ["controller.prediction_horizon: expected a whole number (got 'ten')"],
    ),
    (MINIMAL.replace("alpha: 0.01", "alpha: true"), ScenarioError, ["controller.alpha: expected a number (got true)"]),
    (MINIMAL.replace("alpha: 0.01", "alpha: -0.1"), ScenarioError, ["controller.alpha: must be >= 0 (got -0.1)"]),
    ("--set controller.beta=-1", ScenarioError, ["controller.beta: must be >= 0 (got -1)", "override"]),
    (
        MINIMAL.replace("control_horizon: 2", "control_horizon: 20"),
        ScenarioError,
        ["controller.control_horizon: control_horizon (m) must not exceed prediction_horizon (p = 10) (got 20)"],
    ),
    (
        MINIMAL.replace("control_horizon: 2", "control_horizon: 0"),
        ScenarioError,
        ["controller.control_horizon: must be >= 1 (got 0)"],
    ),
    (MINIMAL.replace("sample_time: 0.5", "sample_time: 0"), ScenarioError, ["sample_time: must be > 0 (got 0)"]),
    (
        MINIMAL.replace("sample_time: 0.5", "sample_time: 0.3"),
        ScenarioError,
        ["sample_time: duration / sample_time must be a whole number of samples"],
    ),
    (MINIMAL.replace("u_max: 16.0", "u_max: 0"), ScenarioError, ["controller.u_max: must be > 0 (got 0)"]),
    (
        MINIMAL.replace("u_max: 16.0", "u_max: .nan"),
        ScenarioError,
        ["controller.u_max: must be a finite number, not NaN or infinity (got .nan)"],
    ),
    (MINIMAL.replace("duration: 10.0", "duration: .inf"), ScenarioError, ["duration: must be a finite number"]),
    (
        MINIMAL.replace("[5.0, 0.0]", "[12.0, 0.0]"),
        ScenarioError,
        ["reference.levels[1][0]: step time must be within the run [0, 10) (got 12.0)"],
    ),
    (
        MINIMAL.replace("kind: step", "kind: stair"),
        ScenarioError,
        ["reference.kind: unknown kind; allowed: step, sine, triangle, waypoints (got 'stair')"],
    ),
    (
        "--set reference.amplitude=2",
        ScenarioError,
        ["reference.amplitude: unknown field 'amplitude' for reference kind 'step'; allowed: kind, levels"],
    ),
    (
        MINIMAL.replace("baseline: conventional", "baseline: classic"),
        ScenarioError,
        ["baseline: must name a variant of compare; allowed: conventional, energy (got 'classic')"],
    ),
    (
        MINIMAL.replace("{beta: 0.0}", "{bta: 0.0}"),
        ScenarioError,
        ["compare.conventional.bta: unknown field 'bta'; allowed: alpha, beta,"],
    ),
    (
        "--set compare.energy.control_horizon=11",
        ScenarioError,
        ["compare.energy.control_horizon: control_horizon (m) must not exceed prediction_horizon (p = 10)"],
    ),
    (
        "--set compare.energy.state=exact",
        ScenarioError,
        ["compare.energy.state: must be one of: true, model, measured, kalman (got 'exact')"],
    ),
    (MINIMAL.replace("{dbw: 28}", "{dbw: 28, std: 0.1}"), ScenarioError, ["noise: give exactly one of dbw"]),
    (
        MINIMAL.replace("u_max: 16.0", "u_max: 16.0, solver: gurobi"),
        ScenarioError,
        [
            "controller.solver: unknown solver 'gurobi'; allowed: closed, osqp, clarabel, daqp, scs, native or qpsolvers:NAME"
        ],
    ),
    (
        MINIMAL.replace("[[1.0, 5.0]]", "[[5.0, 11.0]]"),
        ScenarioError,
        ["metrics.steady_windows[0]: window must lie within the run [0, 10] (got [5.0, 11.0])"],
    ),
    (
        MINIMAL.replace("noise: {dbw: 28}", "noise: !!python/object/apply:os.system ['echo hacked']"),
        ScenarioError,
        ["noise: YAML tag '!!python/object/apply:os.system' is not allowed", "line 5"],
    ),
    (MINIMAL.replace("alpha: 0.01,", "alpha: 0.01: x,"), ScenarioError, ["YAML syntax error at line 6, column"]),
    (MINIMAL + "seed: 1\nseed: 2\n", ScenarioError, ["seed: duplicate key (line 13, column 1; first at line 12"]),
    ("- name: t\n- duration: 10\n", ScenarioError, ["the top level must be a mapping", "found a list"]),
    ("", ScenarioError, ["the file is empty"]),
    (None, ScenarioError, ["missing.yaml: no such file"]),
    ("--set controller.beta", ScenarioError, ["override 'controller.beta': expected FIELD=VALUE"]),
    ("--set =3", ScenarioError, ["override '=3': the field before '=' is empty"]),
]


@pytest.mark.parametrize("source, error, parts", INVALID, ids=range(len(INVALID)))
def test_invalid_input_is_one_clear_error(tmp_path, source, error, parts):
    overrides = []
    if source is None:
        path = tmp_path / "missing.yaml"
    elif source.startswith("--set "):
        path, overrides = write(tmp_path, MINIMAL), [source[len("--set ") :]]
    else:
        path = write(tmp_path, source)
    with pytest.raises(error) as info:
        load_scenario(path, overrides)
    message = str(info.value)
    for part in parts:
        assert part in message, message
    if not message.startswith("override '"):
        assert all(line.startswith(f"{path}: ") for line in message.splitlines()), message
    assert "pydantic" not in message and "errors.pydantic.dev" not in message and "Traceback" not in message


def test_every_problem_is_listed_one_per_line(tmp_path):
    text = (
        MINIMAL.replace("alpha: 0.01", "alpha: -1")
        .replace("u_max: 16.0", "u_max: .inf")
        .replace("[5.0, 0.0]", "[50.0, 0.0]")
        + "colour: red\n"
    )
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text))
    lines = str(info.value).splitlines()
    assert lines == info.value.problems
    assert {line.split(": ")[1] for line in lines} == {
        "controller.alpha",
        "controller.u_max",
        "reference.levels[1][0]",
        "colour",
    }


def test_tags_are_never_constructed(tmp_path):
    marker = tmp_path / "constructed"
    text = MINIMAL + f"description: !!python/object/apply:os.system ['touch {marker}']\n"
    with pytest.raises(ScenarioError, match="is not allowed"):
        load_scenario(write(tmp_path, text))
    with pytest.raises(ScenarioError, match="is not allowed"):
        load_scenario(write(tmp_path, MINIMAL), [f"description=!!python/object/apply:os.system ['touch {marker}']"])
    assert not marker.exists()


def test_scenario_from_dict_names_its_source():
    with pytest.raises(ScenarioError, match=r"^sweep\.yaml: the top level must be a mapping"):
        scenario_from_dict([1, 2], source="sweep.yaml")
    with pytest.raises(ScenarioError, match=r"^<dict>: name: required field missing"):
        scenario_from_dict({"duration": 1.0, "sample_time": 0.5, "reference": {"kind": "sine"}})


def test_models_validate_without_the_loader():
    with pytest.raises(ValueError):
        ControllerSettings(prediction_horizon=4, control_horizon=8)
    assert (
        Scenario.model_validate(
            {"name": "x", "duration": 1, "sample_time": 0.5, "reference": {"kind": "sine"}}
        ).baseline_name
        == "mpc"
    )


def test_copies_resolve_their_own_variants():
    from mpc_depth.config import load_scenario

    sc = load_scenario(PAPER / "step.yaml")
    assert [n for n, _ in sc.variants()] == ["conventional", "energy"]  # resolved and kept
    copy = sc.model_copy(update={"compare": {"x": {"beta": 0.5}}, "baseline": "x"})
    assert [(n, s.beta) for n, s in copy.variants()] == [("x", 0.5)]
    assert [n for n, _ in sc.variants()] == ["conventional", "energy"]
