"""YAML scenario file -> validated, frozen `Scenario`.

The file format is known only to the `config` package (config/sections.py and config/schema.py:
the models; config/yamlio.py: the safe loader; config/overrides.py: `--set`; config/messages.py:
the field-path error lines); this module is its public face. Everything downstream takes the frozen
objects defined here (plain numbers inside), never dicts.

Public entry points:

* `load_scenario(path, overrides=())`     read a file (safe YAML), apply overrides, validate
* `load_scenario_dict(path)`              read a file into its raw dict (no validation)
* `apply_overrides(data, overrides)`      a copy of `data` with `FIELD=VALUE` overrides applied
* `scenario_from_dict(data, source)`      validate a raw dict (sweeps, tests)

Every problem is raised as one `ScenarioError` whose message has one line per problem,
``FILE: field.path: what was expected (got VALUE)``; the lines are also in its `problems`.
"""

from .config.overrides import apply_overrides
from .config.schema import Scenario
from .config.sections import (
    KALMAN_DISTURBANCE_STD,
    KALMAN_MIN_MEASUREMENT_STD,
    KALMAN_PROCESS_STD,
    CONE_SOLVERS,
    SOLVERS,
    ControllerSettings,
    DisturbanceSpec,
    InitialState,
    MetricsSpec,
    NoiseSpec,
    PlantSpec,
    PowerSpec,
    SineReference,
    StepReference,
    ThrusterSpec,
    TriangleReference,
    WaypointsReference,
)
from .config.yamlio import load_scenario, load_scenario_dict, parse_value, scenario_from_dict

__all__ = ["CONE_SOLVERS", "KALMAN_DISTURBANCE_STD", "KALMAN_MIN_MEASUREMENT_STD", "KALMAN_PROCESS_STD", "SOLVERS", "ControllerSettings",
           "DisturbanceSpec", "InitialState", "MetricsSpec", "NoiseSpec", "PlantSpec", "PowerSpec", "Scenario",
           "SineReference", "StepReference", "ThrusterSpec", "TriangleReference", "WaypointsReference",
           "apply_overrides", "load_scenario", "load_scenario_dict", "parse_value", "scenario_from_dict"]
