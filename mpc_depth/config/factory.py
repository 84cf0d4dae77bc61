"""A user's own plant (`plant: {kind: python, factory: "package.module:function"}`): import the
factory, call it, and check that what it returns keeps the protocol the closed loop steps.

The protocol (examples/lagged_heave.py is a worked example):

    plant = function(**options)                 # the `options:` mapping of the plant section
    plant.initial_state(depth, velocity) -> x   # a sequence of floats, the plant's own state
    plant.step(x, u, dt, forcing) -> x          # the state one sample (dt s) later, u held over it;
                                                #   forcing is None (undisturbed) or has .force (N,
                                                #   positive down) and .current (m/s) at the sample
    plant.depth(x) -> float                     # m, positive down
    plant.design_model(sample_time) -> (A, B, C)  # the controller's discrete model: n × n, n × 1, 1 × n

and, optionally, `state_names` (one name per state of x), `rate_index` (the state of x that is the
depth's rate, for `state: measured`; −1 for none) and `input` ("thrust", the default, or "fin").

A module beside the scenario file (FOLDER/module.py, or FOLDER/package/module.py) is that file,
loaded under a name of its own, so two scenarios with a plantmod.py each get their own and a
random.py beside a scenario is not the standard library's; any other module is imported from
sys.path. Every failure, an exception or a SystemExit of the user's code included, is a
ScenarioError naming the file, `plant.factory` and what went wrong: the plant is built and stepped
once when the file is read, so that a broken plant is refused before anything runs.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType, SimpleNamespace
from typing import Any

import numpy as np

from mpc_depth.errors import ScenarioError

PROTOCOL = ("initial_state", "step", "depth", "design_model")
USER_ERRORS = (Exception, SystemExit)  # what the user's code may raise: reported, never passed on
MAX_STATES = 12  # as a state_space plant's (config/plant.py)


def _fail(label: str, message: str) -> ScenarioError:
    return ScenarioError(f"{label}: plant.factory: {message}")


def _raised(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


def _beside(module: str, base_dir: Path | None) -> Path | None:
    """The file of `module` in the scenario's folder, if it is there."""
    if base_dir is None:
        return None
    parts = module.split(".")
    for candidate in (base_dir.joinpath(*parts).with_suffix(".py"), base_dir.joinpath(*parts, "__init__.py")):
        if candidate.is_file():
            return candidate.resolve()
    return None


def _load_file(module: str, path: Path, base_dir: Path, label: str) -> ModuleType:
    """`path` as a module of its own name (kept while the file is unchanged)."""
    digest = hashlib.sha1(str(path).encode()).hexdigest()[:12]
    name = f"_mpc_depth_plant_{digest}_{module.replace('.', '_')}"
    stamp = path.stat().st_mtime_ns
    cached = sys.modules.get(name)
    if cached is not None and getattr(cached, "__mpc_depth_stamp__", None) == stamp:
        return cached
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise _fail(label, f"cannot load {path} as a module")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    added = str(base_dir) not in sys.path
    if added:  # the module may import its neighbours
        sys.path.insert(0, str(base_dir))
    try:
        spec.loader.exec_module(mod)
    except USER_ERRORS as exc:
        del sys.modules[name]
        raise _fail(label, f"cannot import module {module!r} ({path}): {_raised(exc)}") from None
    finally:
        if added:
            sys.path.remove(str(base_dir))
    mod.__mpc_depth_stamp__ = stamp  # type: ignore[attr-defined]
    return mod


def _import(module: str, base_dir: Path | None, label: str) -> ModuleType:
    path = _beside(module, base_dir)
    if path is not None:
        return _load_file(module, path, base_dir, label)  # type: ignore[arg-type]
    try:
        return importlib.import_module(module)
    except USER_ERRORS as exc:
        where = f" (looked in {base_dir}, beside the scenario, and on sys.path)" if base_dir is not None else ""
        raise _fail(label, f"cannot import module {module!r}{where}: {_raised(exc)}") from None


def make_plant(spec, base_dir: Path | None, label: str = "scenario") -> Any:
    """The user's plant object from the factory of a `kind: python` plant section."""
    module, _, name = str(spec.factory).partition(":")
    mod = _import(module, base_dir, label)
    func = getattr(mod, name, None)
    if not callable(func):
        found = sorted(n for n in dir(mod) if not n.startswith("_") and callable(getattr(mod, n)))
        where = getattr(mod, "__file__", None) or module
        raise _fail(label, f"{where} has no function {name!r}; it has: {', '.join(found) or 'none'}")
    try:
        plant = func(**dict(spec.options))
    except USER_ERRORS as exc:
        raise _fail(label, f"{spec.factory}(**options) raised {_raised(exc)}") from None
    missing = [m for m in PROTOCOL if not callable(getattr(plant, m, None))]
    if missing:
        raise _fail(
            label,
            f"{spec.factory} returned {type(plant).__name__}, which lacks {', '.join(missing)}; a plant has "
            "initial_state(depth, velocity), step(x, u, dt, forcing), depth(x) and design_model(sample_time)",
        )
    return plant


def design_matrices(plant: Any, sample_time: float, label: str = "scenario") -> tuple[np.ndarray, ...]:
    """(A, B, C) of the plant's design_model, checked as a state_space plant's are: one input, one
    output, at most MAX_STATES states, finite, stabilisable and detectable from depth (discrete time)."""
    try:
        A, B, C = (np.array(m, dtype=float) for m in plant.design_model(sample_time))
    except USER_ERRORS as exc:
        raise _fail(label, f"design_model({sample_time:g}) did not give (A, B, C): {_raised(exc)}") from None
    n = A.shape[0] if A.ndim == 2 else 0
    column = B.shape in ((n, 1), (n,))
    row = C.shape in ((1, n), (n,))
    if A.shape != (n, n) or n == 0 or not column or not row:
        raise _fail(
            label,
            f"design_model gave A {A.shape}, B {B.shape}, C {C.shape}: expected A n × n, B n × 1 and C 1 × n "
            "(one input, the depth as the one output)",
        )
    if n > MAX_STATES:
        raise _fail(label, f"design_model has {n} states; at most {MAX_STATES} (as a state_space plant)")
    if not (np.isfinite(A).all() and np.isfinite(B).all() and np.isfinite(C).all()):
        raise _fail(label, "design_model's matrices hold NaN or infinity")
    B, C = B.reshape(n, 1), C.reshape(1, n)
    if not np.any(C):
        raise _fail(label, "design_model's C is all zero: the depth must be a combination of the states")
    from mpc_depth.config.plant import pbh_problems

    problems = pbh_problems(A, B, C, discrete=True)
    if problems:
        kind = problems[0]["type"]
        raise _fail(label, "design_model: " + (kind if isinstance(kind, str) else kind.message()))
    return A, B, C


def check_scenario_plant(scenario, label: str) -> None:
    """`check_plant` for a scenario whose plant is `kind: python` (nothing to do otherwise)."""
    if scenario.plant.kind != "python":
        return
    true_state = any(s.state == "true" for _, s in scenario.variants())
    init = scenario.initial
    plant = check_plant(
        scenario.plant,
        scenario.base_dir,
        scenario.sample_time,
        init.depth,
        init.velocity,
        label,
        true_state,
        forced=scenario.disturbance.active,
    )
    if getattr(plant, "input", "thrust") == "fin":
        from mpc_depth.config.schema import thrust_only_problems

        problems = thrust_only_problems(scenario, "the plant object's input attribute is fin")
        lines = [f"{label}: {'.'.join(map(str, loc))}: {message}" for loc, message in problems]
        if lines:
            raise ScenarioError("\n".join(lines))


def _floats(x: Any, what: str, label: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in x)
    except USER_ERRORS as exc:
        raise _fail(
            label, f"stepping the plant once raised {_raised(exc)} ({what} must give the state as numbers)"
        ) from None


def _attributes(plant: Any, n_plant: int, n_design: int, label: str) -> None:
    """The optional attributes: state_names, rate_index, depth_state and input, checked."""
    names = getattr(plant, "state_names", None)
    if names is not None and (
        not isinstance(names, (list, tuple)) or len(names) != n_plant or not all(isinstance(s, str) for s in names)
    ):
        raise _fail(label, f"state_names must be a list naming the plant's {n_plant} states as text, found {names!r}")
    rate = getattr(plant, "rate_index", -1)
    if isinstance(rate, bool) or not isinstance(rate, int) or not -1 <= rate < min(n_plant, n_design):
        raise _fail(
            label,
            f"rate_index must be the index of the state that is the depth's rate, 0 to {min(n_plant, n_design) - 1}, "
            f"or -1 for none; found {rate!r}",
        )
    depth = getattr(plant, "depth_state", -1)
    if isinstance(depth, bool) or not isinstance(depth, int) or not -1 <= depth < n_plant:
        raise _fail(
            label,
            f"depth_state must be the index of the state that is the depth, 0 to {n_plant - 1}, or -1 for none; "
            f"found {depth!r}",
        )
    if getattr(plant, "input", "thrust") not in ("thrust", "fin"):
        raise _fail(label, f"input must be 'thrust' or 'fin', found {plant.input!r}")


def check_plant(
    spec,
    base_dir: Path | None,
    sample_time: float,
    depth: float,
    velocity: float,
    label: str,
    true_state: bool = False,
    forced: bool = False,
) -> Any:
    """Build the plant once as the loop will, and step it once (with a forcing too when the scenario
    is disturbed): a clear error now, not in the loop. With `true_state` (a variant of `state:
    true`), its state must be the design model's. Returns the plant."""
    plant = make_plant(spec, base_dir, label)
    A, _, _ = design_matrices(plant, sample_time, label)
    try:
        x = _floats(plant.initial_state(depth, velocity), "initial_state(depth, velocity)", label)
        if true_state and len(x) != A.shape[0]:
            raise _fail(
                label,
                f"controller.state true feeds the plant's state to the controller, but the plant has {len(x)} "
                f"states and its design model {A.shape[0]}; use state model, measured or kalman",
            )
        _attributes(plant, len(x), A.shape[0], label)
        z = float(plant.depth(x))
        forcings = [None] + ([SimpleNamespace(force=0.0, current=0.0)] if forced else [])
        for forcing in forcings:
            x1 = _floats(plant.step(x, 0.0, sample_time, forcing), "step(x, u, dt, forcing)", label)
            if len(x1) != len(x):
                raise _fail(
                    label,
                    f"step(x, u, dt, forcing) gave a state of {len(x1)} from one of {len(x)} states "
                    "(it must keep the state's size)",
                )
            z1 = float(plant.depth(x1))
    except ScenarioError:
        raise
    except USER_ERRORS as exc:
        raise _fail(label, f"stepping the plant once raised {_raised(exc)}") from None
    if not (math.isfinite(z) and math.isfinite(z1)):
        raise _fail(label, f"the plant's depth is not finite (depth(x0) = {z}, after one step {z1})")
    return plant
