"""The scenario's `plant:` section: which vehicle the loop simulates and the controller designs for.

Three kinds:

- `heave` (the default): the paper's nonlinear heave model, eq. 27, with an added mass and a net
  buoyancy, (mass + added_mass) z'' + (linear_damping + quadratic_damping |z'|) z' = u − buoyancy,
  depth z positive down; the design model is its linearisation at rest (state [z, v]).
- `state_space`: a linear model x' = a x + b u, depth = c x (continuous time; `discrete: true` for
  matrices at the scenario's sample time), with its states named; the plant is the same model
  stepped exactly by its zero-order hold. `input` says what u is: `thrust` (N) or `fin` (rad).
- `python`: a user's own plant, `factory: "package.module:function"` (called with `options`),
  whose object has step, depth, design_model and initial_state (`config/factory.py` checks it).

`preset: NAME` fills the fields from a shipped vehicle (`config/presets.py`); a field given beside
it overrides the preset's.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, Field, SerializerFunctionWrapHandler, model_serializer, model_validator
from pydantic_core import InitErrorDetails

from mpc_depth.config.messages import did_you_mean, make_problem, raise_problems
from mpc_depth.config.types import Bool, Float, Frozen, Int, Text

PLANT_KINDS = ("heave", "state_space", "python")
HEAVE_FIELDS = ("mass", "added_mass", "linear_damping", "quadratic_damping", "buoyancy", "substeps")
STATE_SPACE_FIELDS = ("a", "b", "c", "discrete", "states")
PYTHON_FIELDS = ("factory", "options")
MAX_STATES = 12  # a depth model of more states than this is a typing error more often than a model
# the fields each kind takes (kind, preset, uncertainty and input are common)
KIND_FIELDS = {"heave": HEAVE_FIELDS, "state_space": STATE_SPACE_FIELDS, "python": PYTHON_FIELDS}
COMMON_FIELDS = {"heave": ("uncertainty",), "state_space": ("input", "uncertainty"), "python": ()}
Matrix = list[list[Float]]
# names a state may not have: they are the trajectory's own columns (z and v only as the depth and
# its rate state), or would collide with the Kalman filter's <state>hat series
RESERVED_STATES = {
    "t",
    "r",
    "y",
    "u",
    "active",
    "ok",
    "iterations",
    "status",
    "solve_time_us",
    "force",
    "current",
    "d",
    "produced",
}


def _column(value: Any) -> Any:
    """b as rows: a flat list of numbers is the column of one input."""
    if isinstance(value, list) and value and all(not isinstance(x, list) for x in value):
        return [[x] for x in value]
    return value


def _row(value: Any) -> Any:
    """c as rows: a flat list of numbers is the one output's row."""
    if isinstance(value, list) and value and all(not isinstance(x, list) for x in value):
        return [value]
    return value


Column = Annotated[Matrix, BeforeValidator(_column)]
Row = Annotated[Matrix, BeforeValidator(_row)]


def _flat_non_finite(data: dict) -> None:
    """NaN or infinity in b or c written as a flat list, named by its index there (the list becomes
    a column or a row before pydantic sees it, which would name b[i][0])."""
    problems = [
        make_problem((name, i), "must be a finite number, not NaN or infinity", x)
        for name in ("b", "c")
        if isinstance(data.get(name), list)
        for i, x in enumerate(data[name])
        if isinstance(x, float) and not np.isfinite(x)
    ]
    raise_problems(problems)


def _preset_fields(data: Any) -> Any:
    """The preset's fields under the ones given (mode="before": the preset fills, the file overrides)."""
    if isinstance(data, dict):
        _flat_non_finite(data)
    if not isinstance(data, dict) or data.get("preset") is None:
        return data
    from mpc_depth.config import presets

    name = data["preset"]
    if not isinstance(name, str) or name not in presets.names():
        raise_problems(
            [
                make_problem(
                    ("preset",),
                    f"unknown vehicle preset {name!r}; presets: {', '.join(presets.names())}"
                    f"{did_you_mean(name, presets.names())} (mpc-depth vehicles lists them)",
                    name,
                )
            ]
        )
    filled = presets.get(name).plant
    if "kind" in data and data["kind"] != filled["kind"]:
        raise_problems(
            [
                make_problem(
                    ("kind",),
                    f"preset {name} is a plant of kind {filled['kind']}; a plant of kind {data['kind']!r} is "
                    "written without a preset",
                    data["kind"],
                )
            ]
        )
    return {**filled, **data}


class PlantSpec(Frozen):
    """The simulated vehicle and the controller's design model (the module docstring)."""

    kind: Literal["heave", "state_space", "python"] = "heave"
    preset: Text | None = None
    # heave
    mass: Float = Field(135.0727, gt=0, description="kg (rigid body; the paper's includes added mass)")
    added_mass: Float = Field(0.0, ge=0, description="kg, heave added mass")
    linear_damping: Float = Field(214.9528, gt=0, description="N s/m")
    quadratic_damping: Float = Field(-41.8985, description="N s^2/m^2 (the paper's sign)")
    buoyancy: Float = Field(0.0, description="N, net buoyancy minus weight (positive: buoyant, pushes up)")
    uncertainty: Float = Field(0.0, lt=1, gt=-1, description="x: plant A_c = (1 - x) design A_c")
    substeps: Int = Field(
        4, ge=1, le=10000, description="RK4 sub-steps per sample (4: within 3e-9 m of 40 on the paper step)"
    )
    # state_space
    a: Matrix | None = Field(None, description="n x n, continuous time unless discrete")
    b: Column | None = Field(None, description="n x 1 (or a list of n)")
    c: Row | None = Field(None, description="1 x n (or a list of n): the depth, m, positive down")
    discrete: Bool = False
    states: list[Text] | None = None
    input: Literal["thrust", "fin"] = "thrust"
    # python
    factory: Text | None = Field(None, description='"package.module:function"')
    options: dict[Text, Any] = Field(default_factory=dict)

    _fill = model_validator(mode="before")(_preset_fields)

    @model_validator(mode="after")
    def _kind_fields(self) -> PlantSpec:
        problems = _foreign_fields(self)
        if not problems and self.kind == "state_space":
            problems = _state_space_problems(self)
        if not problems and self.kind == "python":
            problems = _python_problems(self)
        raise_problems(problems)
        return self

    @model_serializer(mode="wrap")
    def _own_fields(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """The fields of its kind (and the preset it came from, if any): a heave plant's dump does not
        list null matrices, a state-space plant's no heave numbers."""
        data = handler(self)
        foreign = {f for kind, fields in KIND_FIELDS.items() if kind != self.kind for f in fields}
        foreign -= set(KIND_FIELDS[self.kind])
        if self.preset is None:
            foreign.add("preset")
        if self.kind != "state_space":
            foreign.add("input")
        return {k: v for k, v in data.items() if k not in foreign}

    # -- derived -------------------------------------------------------------------------------

    @property
    def effective_mass(self) -> float:
        """kg: the heave model's mass with its added mass."""
        return self.mass + self.added_mass if self.added_mass else self.mass

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, b, c) of a state_space plant as arrays n × n, n × 1, 1 × n."""
        if self.a is None or self.b is None or self.c is None:
            raise ValueError(f"plant kind {self.kind!r} has no matrices")
        n = len(self.a)
        return np.array(self.a, float), np.array(self.b, float).reshape(n, 1), np.array(self.c, float).reshape(1, n)

    def depth_and_rate(self) -> tuple[int, int]:
        """(the state that is the depth, the state that is its rate), −1 for none: (0, 1) for heave;
        a python plant's are known only once it is built (−1, −1 here)."""
        if self.kind == "heave":
            return 0, 1
        if self.kind == "python":
            return -1, -1
        a, b, c = self.matrices()
        return depth_state(c), (-1 if self.discrete else rate_state(a, b, c))

    def state_names(self) -> tuple[str, ...]:
        """The design model's state names: z, v for heave; `states` (or x1 … xn) for state_space."""
        if self.kind == "heave":
            return ("z", "v")
        if self.states is not None:
            return tuple(self.states)
        n = len(self.a) if self.a is not None else 0
        return tuple(f"x{i + 1}" for i in range(n))


def depth_state(c) -> int:
    """The state a depth row c picks (c = e_j), or −1 when c combines states."""
    c = np.asarray(c, dtype=float).ravel()
    nonzero = np.flatnonzero(c)
    return int(nonzero[0]) if len(nonzero) == 1 and c[nonzero[0]] == 1.0 else -1


def rate_state(a_c, b_c, c) -> int:
    """The state that is the depth's rate in continuous time (ż = x_j: c picks one state whose row
    of a_c is e_j and whose entry of b_c is 0), or −1."""
    j = depth_state(c)
    if j < 0:
        return -1
    row, b = np.asarray(a_c, dtype=float)[j], float(np.asarray(b_c, dtype=float).ravel()[j])
    ones = np.flatnonzero(row)
    if b == 0.0 and len(ones) == 1 and row[ones[0]] == 1.0:
        return int(ones[0])
    return -1


def _foreign_fields(spec: PlantSpec) -> list[InitErrorDetails]:
    """Fields given that another kind takes (a preset's own fields are its kind's)."""
    given = spec.model_fields_set
    problems = []
    for other, fields in KIND_FIELDS.items():
        if other == spec.kind:
            continue
        for name in fields:
            if name in given and name not in KIND_FIELDS[spec.kind]:
                problems.append(
                    make_problem(
                        (name,),
                        f"is a field of plant kind {other}, not of kind {spec.kind} (kind {spec.kind} takes "
                        f"{', '.join(KIND_FIELDS[spec.kind] + COMMON_FIELDS[spec.kind])})",
                        getattr(spec, name),
                    )
                )
    if spec.input == "fin" and spec.kind == "heave":
        problems.append(
            make_problem(("input",), "a heave plant's input is its thrust (N): fin needs kind state_space", "fin")
        )
    if spec.kind == "python":
        for name in ("input", "uncertainty"):
            if name in given:
                problems.append(
                    make_problem(
                        (name,),
                        f"a python plant says this itself: its object's `{name}` attribute"
                        if name == "input"
                        else "a python plant takes its own uncertainty (through options)",
                        getattr(spec, name),
                    )
                )
    problems += _non_finite(spec.options, ("options",))
    return problems


def _non_finite(value: Any, loc: tuple) -> list[InitErrorDetails]:
    if isinstance(value, float) and not np.isfinite(value):
        return [make_problem(loc, "must be a finite number, not NaN or infinity", value)]
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _non_finite(v, loc + (k,))]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _non_finite(v, loc + (i,))]
    return []


def _shape_problems(spec: PlantSpec) -> tuple[list[InitErrorDetails], int]:
    problems = []
    for name in ("a", "b", "c"):
        if getattr(spec, name) is None:
            problems.append(make_problem((name,), "plant kind state_space needs a, b and c", None))
    if problems:
        return problems, 0
    a, b, c = spec.a, spec.b, spec.c
    n = len(a)  # type: ignore[arg-type]
    if not 1 <= n <= MAX_STATES or any(len(row) != n for row in a):  # type: ignore[union-attr]
        shape = f"{n} rows of lengths {sorted({len(row) for row in a})}" if n else "empty"  # type: ignore[union-attr]
        return [make_problem(("a",), f"must be a square n x n matrix, 1 <= n <= {MAX_STATES}; found {shape}", a)], 0
    if len(b) != n or any(len(row) != 1 for row in b):  # type: ignore[arg-type, union-attr]
        problems.append(make_problem(("b",), f"must be {n} x 1 (one input), or a list of {n}, to match a", _flat(b)))
    if len(c) != 1 or len(c[0]) != n:  # type: ignore[arg-type, index]
        problems.append(
            make_problem(("c",), f"must be 1 x {n} (depth is one output), or a list of {n}, to match a", _flat(c))
        )
    if spec.states is not None:
        problems += _name_problems(spec.states, n)
    return problems, n


def _flat(m: Any) -> Any:
    """A column or a row as the flat list it was most likely written as (for messages)."""
    if all(len(row) == 1 for row in m):
        return [row[0] for row in m]
    return m[0] if len(m) == 1 else m


def _name_problems(states: list[str], n: int) -> list[InitErrorDetails]:
    if len(states) != n:
        found = f"{len(states)} name" + ("" if len(states) == 1 else "s")
        return [make_problem(("states",), f"must name the {n} states of a, found {found}", states)]
    if len(set(states)) != n or not all(s.isidentifier() for s in states):
        return [
            make_problem(
                ("states",), "names must be distinct identifiers (letters, digits, _), e.g. [w, q, theta, z]", states
            )
        ]
    taken = sorted(s for s in states if s in RESERVED_STATES or s.endswith("hat"))
    if taken:
        return [
            make_problem(
                ("states",),
                f"{', '.join(taken)}: taken by the trajectory's own columns (t, r, y, u, force, current, ...) or "
                "the Kalman filter's <state>hat series; z and v may name the depth and its rate",
                states,
            )
        ]
    return []


def _state_space_problems(spec: PlantSpec) -> list[InitErrorDetails]:
    problems, n = _shape_problems(spec)
    if problems:
        return problems
    a, b, c = spec.matrices()
    scale = _scale_problems(spec, a, b, c)
    if scale:
        return scale
    if not np.any(c):
        return [make_problem(("c",), "is all zero: the depth must be a combination of the states", spec.c)]
    return pbh_problems(a, b, c, spec.discrete, spec.b, spec.c) + _zv_problems(spec)


MATRIX_LIMIT = 1e12  # |entry| of a, b, c: past it the rank tests (relative to the largest) see nothing else


def _scale_problems(spec: PlantSpec, a, b, c) -> list[InitErrorDetails]:
    """An entry of a, b or c beyond ±MATRIX_LIMIT, named: one such entry swamps the rest in every
    rank and Riccati computation (a fine b would be called not stabilisable)."""
    problems = []
    for name, m, given in (("a", a, spec.a), ("b", b, spec.b), ("c", c, spec.c)):
        big = np.argwhere(np.abs(m) > MATRIX_LIMIT)
        if big.size:
            where = ", ".join(f"[{i}][{j}]" for i, j in big[:3])
            problems.append(
                make_problem(
                    (name,),
                    f"entry {where} is beyond ±{MATRIX_LIMIT:.0e}: give the model in units where its entries are "
                    "of physical size (s, m, N)",
                    given,
                )
            )
    return problems


def _zv_problems(spec: PlantSpec) -> list[InitErrorDetails]:
    """z and v name only the depth state and its rate (they are the trajectory's columns)."""
    names = spec.state_names()
    depth, rate = spec.depth_and_rate()
    wrong = [s for j, s in enumerate(names) if (s == "z" and j != depth) or (s == "v" and j != rate)]
    if not wrong:
        return []
    return [
        make_problem(
            ("states",),
            f"{', '.join(wrong)}: z names only the state c picks as the depth, v only the depth's rate "
            "(z' = v); they are the trajectory's z and v columns",
            spec.states,
        )
    ]


def pbh_problems(a, b, c, discrete: bool, b_given: Any = None, c_given: Any = None) -> list[InitErrorDetails]:
    """The Popov-Belevitch-Hautus tests on each distinct mode that is not stable: stabilisable from
    the input (rank [a − λI, b] = n) and detectable from depth (rank [a − λI; c] = n)."""
    n = a.shape[0]
    unstable = (lambda lam: abs(lam) >= 1.0 - 1e-9) if discrete else (lambda lam: lam.real >= -1e-9)
    time = "discrete" if discrete else "continuous"
    problems = []
    for lam in _distinct(np.linalg.eigvals(a)):
        if not unstable(lam):
            continue
        if _rank(np.hstack([a - lam * np.eye(n), b])) < n:
            problems.append(
                make_problem(
                    ("b",),
                    f"the model is not stabilisable: the mode at eigenvalue {_fmt(lam)} of a ({time} time) "
                    "cannot be moved by the input (no controller can hold it)",
                    b_given,
                )
            )
        if _rank(np.vstack([a - lam * np.eye(n), c])) < n:
            problems.append(
                make_problem(
                    ("c",),
                    f"the model is not detectable from depth: the mode at eigenvalue {_fmt(lam)} of a ({time} time) "
                    "does not show in c x (no estimator can see it)",
                    c_given,
                )
            )
    return problems


def _distinct(values: np.ndarray) -> list[complex]:
    out: list[complex] = []
    for v in values:
        if all(abs(v - w) > 1e-9 * max(1.0, abs(w)) for w in out):
            out.append(complex(v))
    return out


def _rank(m: np.ndarray) -> int:
    s = np.linalg.svd(m, compute_uv=False)
    return int(np.sum(s > 1e-9 * max(1.0, float(s.max()))))


def _fmt(lam: complex) -> str:
    return f"{lam.real:.4g}" if abs(lam.imag) < 1e-12 else f"{lam.real:.4g}{lam.imag:+.4g}j"


def _python_problems(spec: PlantSpec) -> list[InitErrorDetails]:
    f = spec.factory
    if f is None:
        return [make_problem(("factory",), 'plant kind python needs factory: "package.module:function"', None)]
    module, sep, func = f.partition(":")
    if not sep or not all(p.isidentifier() for p in module.split(".")) or not func.isidentifier():
        return [make_problem(("factory",), 'must be "package.module:function" (a module path, a colon, a name)', f)]
    return []
