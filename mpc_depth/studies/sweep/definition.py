"""A sweep's definition: the base scenario, the grid, the seeds, and each cell's validated scenario."""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mpc_depth.config.grid import MAX_ROWS, parse_axis
from mpc_depth.errors import ScenarioError

SWEEP_FIELDS = {
    "name",
    "description",
    "base",
    "set",
    "grid",
    "seeds",
    "root_seed",
    "variant",
    "noise_streams",
    "pareto",
}
PARETO_FIELDS = {"x", "y"}
SUMMARY_METRICS = [
    "energy",
    "reduction_pct",
    "energy_j",
    "reduction_j_pct",
    "mean_power_w",
    "mean_abs_error",
    "max_abs_error",
    "mean_abs_error_steady",
    "mean_abs_error_true",
    "max_abs_error_true",
    "mean_abs_error_steady_true",
    "settling_time",
    "saturated_fraction",
    "solver_failures",
    # the classical metrics (analysis.metrics), summarised after the paper's: a pareto axis can be one
    "overshoot_pct",
    "rise_time",
    "settling_time_2pct",
    "steady_state_bias",
    "iae",
    "iae_true",
    "ise_true",
    "itae_true",
    "u_rms",
    "du_rms",
]


@functools.lru_cache(maxsize=4096)  # every cell of a sweep on common noise asks for the same few
def noise_seed(root_seed: int, seed_index: int, cell: int | None = None) -> int:
    """Seed `seed_index` of the SeedSequence rooted at `root_seed` (and spawned from `cell` when
    given), as a 63-bit integer a scenario's `seed:` accepts."""
    key = (seed_index,) if cell is None else (cell, seed_index)
    return int(np.random.SeedSequence(root_seed, spawn_key=key).generate_state(1, np.uint64)[0] >> np.uint64(1))


def alike_key(values: dict[str, Any], neutral: Callable[[str], bool]) -> tuple:
    """A key equal for cells whose grid values differ only in `neutral` fields: the other fields
    and their values' repr (grid values may be lists or mappings, which do not hash)."""
    return tuple((f, repr(v)) for f, v in values.items() if not neutral(f))


def controller_variants(base, values: dict[str, Any], cache: dict):
    """The base scenario's controller with controller fields set, and its variants' resolved
    settings [(name, settings)], validated as the whole scenario would be; or None when a value is
    refused (the caller then validates the whole scenario for its message).

    Only the controller and the variants merged into it depend on controller fields, so
    validating the new controller and each variant's merged settings is the scenario's whole
    check; this is what lets a sweep over controller fields skip re-reading the rest per cell."""
    from pydantic import ValidationError

    from mpc_depth.config import ControllerSettings

    # `cache` (one per base scenario) keeps its controller's dump and the variants cells share
    if "dump" not in cache:
        cache["dump"] = base.controller.model_dump()
    try:
        controller = ControllerSettings.model_validate({**cache["dump"], **values})
        variants = []
        for name, override in base.compare.items():
            if not override:  # the variant is the controller itself
                variants.append((name, base._resolved(controller)))
                continue
            free = tuple(sorted((k, repr(v)) for k, v in values.items() if k not in override))
            key = (name, free)
            if key not in cache:  # the same merged settings in every cell that differs only in `override`'s fields
                if len(cache) > 4096:
                    cache.clear()
                    cache["dump"] = base.controller.model_dump()
                cache[key] = base._resolved(ControllerSettings.model_validate({**cache["dump"], **values, **override}))
            variants.append((name, cache[key]))
    except ValidationError:
        return None
    from mpc_depth.config.sections import cost_solver_problem

    if any(cost_solver_problem(s, base.power.thruster.model) for _, s in variants):
        return None  # a back-end that cannot solve the variant's electrical cost (the scenario's rule)
    return controller, variants


def controller_cell(base, values: dict[str, Any], cache: dict):
    """The base scenario with controller fields set (controller_variants), as a scenario; None
    when a value is refused."""
    parts = controller_variants(base, values, cache)
    if parts is None:
        return None
    controller, variants = parts
    scenario = base.model_copy(update={"controller": controller})
    scenario._variants = variants
    scenario._source, scenario._base_dir = base._source, base._base_dir
    return scenario


CELL_SETTINGS_KEPT = 32_768  # cells whose variants' settings a Sweep keeps (about 1.5 kB each)


@dataclass(frozen=True)
class Sweep:
    name: str
    base_path: Path
    base: dict  # the base scenario as read (overrides in `set` applied), not yet validated
    axes: dict[str, list]  # dotted field -> values, in grid order
    seeds: list[int]  # seed indices
    root_seed: int
    variant: str
    baseline: str
    noise_streams: str
    pareto_x: str = "energy"
    pareto_y: str = "mean_abs_error"
    source: str = "<sweep>"
    description: str = ""
    fast: bool = True  # cells through the batch path (batch.py) where it can run them; rows equal to 1e-9
    overrides: tuple[str, ...] = ()  # the sweep's own `set` (FIELD=VALUE texts), applied to `base` already
    _cells: list = field(default_factory=list, compare=False, repr=False)
    _scenarios: dict = field(default_factory=dict, compare=False, repr=False)
    _sets: dict = field(default_factory=dict, compare=False, repr=False)
    parsed_base: Any = field(default=None, compare=False, repr=False)
    _cell_cache: dict = field(default_factory=dict, compare=False, repr=False)
    _settings: dict = field(default_factory=dict, compare=False, repr=False)

    def __getstate__(self):  # ship the definition to workers, not the caches
        state = dict(self.__dict__)
        state["_scenarios"] = {}
        state["_sets"] = {}
        state["parsed_base"] = None
        state["_cell_cache"] = {}
        state["_settings"] = {}
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)

    @property
    def cells(self) -> list[dict[str, Any]]:
        """Every grid cell as {field: value}, the first axis varying slowest."""
        if not self._cells:
            names = list(self.axes)
            self._cells.extend(dict(zip(names, combo)) for combo in itertools.product(*self.axes.values()))
        return self._cells

    def seed_for(self, cell: int, seed_index: int) -> int:
        """The noise seed of (cell, seed): a 63-bit integer from SeedSequence, usable as `seed:`."""
        return noise_seed(self.root_seed, seed_index, cell if self.noise_streams == "per_cell" else None)

    def cell_scenario(self, cell: int):
        """The validated scenario of one cell: the base with the cell's grid values set (kept for
        the other seeds of the cell; a frozen Scenario is safe to share)."""
        cache = self._scenarios
        if cell not in cache:
            if len(cache) > 4096:
                cache.clear()
            cache[cell] = self._resolve(cell)
        return cache[cell]

    def cell_settings(self, cell: int):
        """(a scenario, {variant: settings}): the cell's validated variants' settings, and a
        scenario with the cell's other sections. For a grid over controller fields alone, that
        is the base scenario, whose sections every cell shares: only the settings are worked out
        per cell, and kept (for CELL_SETTINGS_KEPT cells). Raises ScenarioError for a bad cell."""
        if self._controller_fields is None:
            scenario = self.cell_scenario(cell)
            return scenario, dict(scenario.variants())
        kept = self._settings
        if cell not in kept:
            parts = controller_variants(
                self._base(), dict(zip(self._controller_fields, self.cells[cell].values())), self._cell_cache
            )
            if parts is None:  # refused: the whole scenario validated, whose error names the file and field
                scenario = self._validated(cell)
                return scenario, dict(scenario.variants())
            if len(kept) >= CELL_SETTINGS_KEPT:
                kept.clear()
            kept[cell] = dict(parts[1])
        return self._base(), kept[cell]

    @property
    def _controller_fields(self) -> list[str] | None:
        """The controller fields of a grid over controller fields alone (`controller.X`), else None."""
        names = self.__dict__.get("_controller_names", False)
        if names is False:
            names = [f.split(".", 1)[1] for f in self.axes if f.startswith("controller.") and f.count(".") == 1]
            names = names if len(names) == len(self.axes) else None
            object.__setattr__(self, "_controller_names", names)
        return names

    def _base(self):
        if self.parsed_base is None:
            from mpc_depth.config import scenario_from_dict

            object.__setattr__(self, "parsed_base", scenario_from_dict(self.base, str(self.base_path)))
        return self.parsed_base

    def _validated(self, cell: int):
        """The cell's whole scenario validated (its error names the file and the field)."""
        from mpc_depth.config import scenario_from_dict

        return scenario_from_dict(self.base, str(self.base_path), list(self.cells[cell].items()))

    def _resolve(self, cell: int):
        values = self.cells[cell]
        if self._controller_fields is not None:
            quick = controller_cell(self._base(), dict(zip(self._controller_fields, values.values())), self._cell_cache)
            if quick is not None:
                return quick
        # any other field, or a value the quick check refuses: the whole scenario validated
        return self._validated(cell)

    def set_options(self, cell: int) -> str:
        """The `--set` options that make `cell` from the base scenario file, shell-quoted:
        `mpc-depth run BASE <these> --seed SEED` repeats a row of the cell."""
        import shlex

        cache = self._sets
        if cell not in cache:
            texts = list(self.overrides) + [override_text(k, v) for k, v in self.cells[cell].items()]
            cache[cell] = " ".join(f"--set {shlex.quote(t)}" for t in texts)
        return cache[cell]

    def fingerprint(self) -> str:
        """A hash of everything that determines the rows (each row carries it as `sweep_id`): a
        resumed sweep must match it."""
        cached = self.__dict__.get("_fingerprint")
        if cached is not None:
            return cached
        blob = json.dumps(
            {
                "base": self.base,
                "axes": self.axes,
                "seeds": self.seeds,
                "root": self.root_seed,
                "variant": self.variant,
                "baseline": self.baseline,
                "noise": self.noise_streams,
            },
            sort_keys=True,
            default=str,
        )
        value = hashlib.sha256(blob.encode()).hexdigest()[:16]
        object.__setattr__(self, "_fingerprint", value)
        return value

    @property
    def run_names(self) -> list[str]:
        """The variants each (cell, seed) runs: the baseline and the swept variant."""
        return [self.baseline] if self.baseline == self.variant else [self.baseline, self.variant]

    @property
    def n_runs(self) -> int:
        return len(self.cells) * len(self.seeds)


def override_text(fieldname: str, value: Any) -> str:
    """`FIELD=VALUE` whose VALUE reads back (as YAML) to `value`: floats at full precision."""
    from mpc_depth.config import parse_value

    if isinstance(value, str):
        try:
            plain = parse_value(value) == value
        except ScenarioError:
            plain = False
        return f"{fieldname}={value if plain else json.dumps(value)}"
    if isinstance(value, float):
        return f"{fieldname}={value!r}"
    return f"{fieldname}={json.dumps(value, default=str)}"


def _override_texts(overrides: Iterable[Any]) -> tuple[str, ...]:
    from mpc_depth.config.overrides import as_list

    return tuple(o if isinstance(o, str) else override_text(str(o[0]), o[1]) for o in as_list(overrides))


def swept_variant(scenario, variant: str | None, where: str, file_name: str) -> str:
    """The variant whose metrics fill a sweep's rows (and that tune and frontier vary): the one
    named, else the last variant that is not the baseline (the baseline itself when it is alone)."""
    names = [n for n, _ in scenario.variants()]
    if variant is None:
        others = [n for n in names if n != scenario.baseline_name]
        variant = others[-1] if others else scenario.baseline_name
    if variant not in names:
        raise ScenarioError(f"{where}: {variant!r} is not a variant of {file_name}; allowed: {', '.join(names)}")
    return variant


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; every cell's scenario is validated before anything runs."""
    from mpc_depth.config import load_scenario_dict

    path = Path(path)
    data = load_scenario_dict(path)  # the same safe YAML reading as a scenario
    label = str(path)
    unknown = sorted(set(data) - SWEEP_FIELDS)
    if unknown:
        raise ScenarioError(
            f"{label}: unknown field(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(sorted(SWEEP_FIELDS))}"
        )
    for required in ("base", "grid"):
        if required not in data:
            raise ScenarioError(f"{label}: {required}: missing; a sweep needs a base scenario and a grid")
    if not isinstance(data["base"], str):
        raise ScenarioError(f"{label}: base: expected the path of a scenario file; found {data['base']!r}")
    base_path = (path.parent / data["base"]).resolve()
    if not base_path.is_file():
        raise ScenarioError(f"{label}: base: no scenario file {data['base']!r} (looked for {base_path})")
    grid = data["grid"]
    if not isinstance(grid, dict) or not grid:
        raise ScenarioError(
            f"{label}: grid: expected a mapping of dotted fields to values, e.g. controller.beta: [0, 1.0e-4]"
        )
    axes = {str(k): parse_axis(v, f"{label}: grid.{k}") for k, v in grid.items()}
    overrides = data.get("set") or []
    if isinstance(overrides, str):  # one override written as text, not a list of one
        overrides = [overrides]
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise ScenarioError(
            f"{label}: set: expected a list of FIELD=VALUE texts, e.g. set: [controller.u_max=20]; found {overrides!r}"
        )
    pareto = data.get("pareto") or {}
    if not isinstance(pareto, dict) or set(pareto) - PARETO_FIELDS:
        raise ScenarioError(f"{label}: pareto: allowed fields: x, y (metric columns); found {pareto!r}")
    return make_sweep(
        base_path,
        axes,
        seeds=data.get("seeds", 1),
        root_seed=data.get("root_seed", 0),
        overrides=overrides,
        variant=data.get("variant"),
        noise_streams=data.get("noise_streams", "common"),
        name=data.get("name"),
        pareto_x=pareto.get("x"),
        pareto_y=pareto.get("y", "mean_abs_error"),
        label=label,
        description=str(data.get("description", "")),
    )


def make_sweep(
    base_path: str | Path,
    axes: dict[str, list],
    *,
    seeds: int | list[int] = 1,
    root_seed: int = 0,
    overrides: Iterable[str] = (),
    variant: str | None = None,
    noise_streams: str = "common",
    name: str | None = None,
    pareto_x: str | None = None,
    pareto_y: str = "mean_abs_error",
    label: str = "<command line>",
    description: str = "",
) -> Sweep:
    """A checked Sweep from its parts (the sweep file's fields, or the command line's). The Pareto
    front's x is Σu² (`energy`) by default, or the joules (`energy_j`) when the grid's sample_time
    varies (pareto_x_for)."""
    from mpc_depth.config import apply_overrides, load_scenario_dict, scenario_from_dict

    base_path = Path(base_path)
    base = apply_overrides(load_scenario_dict(base_path), list(overrides))
    scenario = scenario_from_dict(base, str(base_path))  # the base itself must be valid
    seeds = _seed_indices(seeds, label)
    _check_settings(root_seed, noise_streams, label)
    baseline = scenario.baseline_name
    variant = swept_variant(scenario, variant, f"{label}: variant", base_path.name)
    pareto_x, pareto_y = pareto_x_for(axes, pareto_x, label), pareto_axis_for(axes, pareto_y, "y", label)
    _check_grid(axes, len(seeds), (pareto_x, pareto_y), label)
    _check_name(name, label)
    _check_effective(axes, scenario, variant, baseline, label)
    sweep = Sweep(
        name=name or f"{scenario.name}-sweep",
        base_path=base_path,
        base=base,
        axes=axes,
        seeds=list(seeds),
        root_seed=root_seed,
        variant=variant,
        baseline=baseline,
        noise_streams=noise_streams,
        pareto_x=pareto_x,
        pareto_y=pareto_y,
        source=label,
        description=description,
        overrides=_override_texts(overrides),
    )
    _check_cells(sweep, label)
    _check_seeds(sweep, label)
    return sweep


def pareto_x_for(axes: dict[str, list], pareto_x: str | None, label: str) -> str:
    """The front's x metric: `pareto_x`, or by default Σu² (`energy`) but the joules (`energy_j`) on a
    grid whose sample_time varies. Σu² is a sum over the samples, so it halves with their number at
    the same thrust (the paper step at Tc 0.2 s: 38,867 N² against 69,685 at 0.1 s, for more joules):
    across sample times it is refused as either axis (pareto_axis_for)."""
    if pareto_x is None:
        return "energy_j" if _varying_sample_time(axes) else "energy"
    return pareto_axis_for(axes, pareto_x, "x", label)


def pareto_axis_for(axes: dict[str, list], metric: str, axis: str, label: str) -> str:
    """`metric` as the front's `axis`, refused when it is Σu² and the grid's sample_time varies."""
    if metric == "energy" and _varying_sample_time(axes):
        raise ScenarioError(
            f"{label}: pareto: {axis} energy (Σu²) is a sum over the samples, so cells of different "
            "sample_time cannot be compared in it; use energy_j (joules, the default x here) or mean_power_w"
        )
    return metric


def _varying_sample_time(axes: dict[str, list]) -> bool:
    return len({float(v) for v in axes.get("sample_time", [])}) > 1


def _seed_indices(seeds, label: str) -> list[int]:
    """`seeds` (a count, or a list of distinct indices) as the list of seed indices."""
    if isinstance(seeds, bool) or not (isinstance(seeds, int) or (isinstance(seeds, list) and seeds)):
        raise ScenarioError(
            f"{label}: seeds: expected a number of seeds >= 1 or a non-empty list of seed indices; found {seeds!r}"
        )
    if isinstance(seeds, int):
        if seeds < 1:
            raise ScenarioError(f"{label}: seeds: must be >= 1 (zero seeds runs nothing); found {seeds}")
        if seeds > MAX_ROWS:
            from mpc_depth.errors import ProblemTooLargeError

            raise ProblemTooLargeError(f"{label}: seeds: {seeds:,}; a sweep holds at most {MAX_ROWS:,} rows")
        seeds = list(range(seeds))
    if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ScenarioError(f"{label}: seeds: seed indices must be distinct whole numbers >= 0; found {seeds!r}")
    return list(seeds)


def _check_settings(root_seed, noise_streams, label: str) -> None:
    """The root seed and the noise streams."""
    if isinstance(root_seed, bool) or not isinstance(root_seed, int) or root_seed < 0:
        raise ScenarioError(f"{label}: root_seed: expected a whole number >= 0; found {root_seed!r}")
    if noise_streams not in ("common", "per_cell"):
        raise ScenarioError(f"{label}: noise_streams: allowed: common, per_cell; found {noise_streams!r}")


def _check_grid(axes: dict[str, list], n_seeds: int, pareto: tuple[str, str], label: str) -> None:
    """The Pareto axes' metrics; at least one field, not the seed, and no more rows than a sweep holds."""
    for metric in pareto:
        if metric not in SUMMARY_METRICS:
            raise ScenarioError(
                f"{label}: pareto: {metric!r} is not a metric column; allowed: {', '.join(SUMMARY_METRICS)}"
            )
    if not axes:
        raise ScenarioError(f"{label}: grid: give at least one field to sweep")
    n_rows = math.prod(len(v) for v in axes.values()) * n_seeds
    if n_rows > MAX_ROWS:
        from mpc_depth.errors import ProblemTooLargeError

        raise ProblemTooLargeError(
            f"{label}: {' × '.join(f'{len(v):,}' for v in axes.values())} cells × {n_seeds:,} "
            f"seeds = {n_rows:,} rows; a sweep holds at most {MAX_ROWS:,} (its rows and "
            "summaries are kept in memory): split it, or use fewer values"
        )
    if "seed" in axes:
        raise ScenarioError(
            f"{label}: grid: seed cannot be a grid field: a sweep's noise seeds come from its seeds "
            "and root_seed (every row's seed column holds the one it ran); sweep seeds with "
            "seeds: N (--seeds N) or seeds: [indices]"
        )


def _check_effective(axes: dict[str, list], scenario, variant: str, baseline: str, label: str) -> None:
    """Refuse a grid field that cannot change the swept variant's rows: a controller field the
    variant overrides in `compare` (every cell would run the variant's own value), a field of a
    variant the sweep does not run, and a controller field, as `controller.X` or as the swept or
    baseline variant's `compare.V.X`, that the variant's other settings leave inert (`_inert`: the
    electrical cost's weight under the quadratic cost, a Kalman setting without the filter, ...).
    (Each cell would run the same controller, and the sweep would report a knee of identical rows.)"""
    own = dict(scenario.compare.get(variant) or {})
    settings = scenario.variant(variant)
    touched = {f.split(".")[-1] for f in axes}
    varied = [f for f, values in axes.items() if len({repr(v) for v in values}) > 1]
    variants = ", ".join(n for n, _ in scenario.variants())
    for name, values in axes.items():
        same = _repeated(values)
        if same is not None:
            where = "--grid" if label == "grid" else f"{label}: grid:"
            raise ScenarioError(
                f"{where} {name}: the values {same[0]!r} and {same[1]!r} are the same: their cells would be the same "
                "runs (give each value once)"
            )
    for name in varied:
        section, _, rest = name.partition(".")
        why = None
        if name in ("name", "description"):
            why = f"{name} only labels the runs"
        elif name == "baseline":
            why = (
                "baseline names the variant the reductions are measured against; every cell runs the same "
                "controllers (sweep a field of the variants, or compare the variants with `mpc-depth run`)"
            )
        elif name == "disturbance.current.time_constant" and _still_current(scenario, axes):
            why = "the current's time constant shapes its random part, and disturbance.current.std is 0"
        elif section == "controller" and "." not in rest:
            if rest in own and f"compare.{variant}.{rest}" not in axes:
                why = (
                    f"the swept variant {variant!r} sets its own {rest} (compare.{variant}.{rest} = {own[rest]!r}), "
                    f"which overrides the controller's in every cell; grid compare.{variant}.{rest} instead, or "
                    f"sweep another variant with --variant (variants: {variants})"
                )
            else:
                why = _inert(rest, settings, touched, f"the swept variant {variant!r}")
        elif section == "compare":
            other, _, key = rest.partition(".")
            if other not in (variant, baseline):
                why = (
                    f"the sweep's rows are the swept variant {variant!r} against the baseline {baseline!r}; "
                    f"variant {other!r} is not run (sweep it with --variant {other})"
                )
            elif "." not in key:
                role = "the swept variant" if other == variant else "the baseline"
                why = _inert(key, scenario.variant(other), touched, f"{role} {other!r}")
        if why is not None:
            where = "--grid" if label == "grid" else f"{label}: grid:"  # the command line's grid, or a file's
            raise ScenarioError(f"{where} {name}: changes nothing in the rows: {why}")


def _inert(key: str, s, touched: set[str], who: str) -> str | None:
    """Why the controller field `key` cannot change the runs of a variant with settings `s` (`who`
    names it), or None; `touched` holds the last part of every grid field, which may switch the
    field on in some cells (a grid over state and kalman_process_std together runs)."""
    if key == "gamma" and s.cost != "electrical" and "cost" not in touched:
        return f"gamma weighs the electrical cost, and {who} has cost {s.cost}: set cost: electrical (or sweep a variant that has it)"
    if key == "cost" and s.gamma == 0.0 and "gamma" not in touched:
        return f"{who} has gamma = 0, where the electrical cost is the quadratic one: set gamma > 0"
    if key.startswith("kalman_") and s.state != "kalman" and "state" not in touched:
        return f"{key} sets the Kalman filter, and {who} has state {s.state}"
    if key == "kalman_disturbance_std" and not s.kalman_disturbance and "kalman_disturbance" not in touched:
        return f"kalman_disturbance_std is the filter's disturbance state's, and {who} has kalman_disturbance false"
    if key == "u_trim" and s.beta == 0.0 and "beta" not in touched:
        return f"u_trim is where the energy term β‖U − u_trim‖² pulls, and {who} has β = 0"
    if key == "on_failure" and s.solver == "closed" and "solver" not in touched:
        return f"{who} has the closed form (solver closed), which never fails a solve"
    return None


def _check_name(name, label: str) -> None:
    """A sweep's own name names its folder (runs/<name>-<timestamp>): the scenario name's rule."""
    from mpc_depth.config.schema import folder_name_problem

    if name is None:
        return
    problem = folder_name_problem(name) if isinstance(name, str) else "expected a text"
    if problem:
        raise ScenarioError(f"{label}: name: {problem} (got {name!r})")


def _still_current(scenario, axes: dict) -> bool:
    """Whether the scenario's current has no random part in any cell (std 0, not swept)."""
    current = scenario.disturbance.current
    return getattr(current, "std", 0.0) == 0.0 and "disturbance.current.std" not in axes


def _check_seeds(sweep: Sweep, label: str) -> None:
    """Refuse several seeds when no cell draws anything from them: with no measurement noise and no
    random current, each cell's seeds would be the same run, and their spread a false zero."""
    if len(sweep.seeds) < 2:
        return
    for i in range(len(sweep.cells)):
        sc = sweep.cell_scenario(i)
        if sc.noise.sigma > 0 or getattr(sc.disturbance.current, "std", 0.0) > 0:
            return
    raise ScenarioError(
        f"{label}: seeds: {len(sweep.seeds)} seeds, but the seeds draw only the measurement noise and a random "
        "current, and no cell has either (noise.std is 0, no gauss_markov current with std > 0): every seed "
        "of a cell would be the same run; give seeds: 1"
    )


def _repeated(values: list) -> tuple | None:
    """Two values of a grid axis that are the same setting (0 and 0.0, 1e-4 and 0.0001), or None."""
    seen: dict = {}
    for v in values:
        key = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else repr(v)
        if key in seen:
            return seen[key], v
        seen[key] = v
    return None


def _check_cells(sweep: Sweep, label: str) -> None:
    """Validate every cell; report the first few bad ones with the grid values that made them."""
    problems = []
    for i, cell in enumerate(sweep.cells):
        try:
            sweep.cell_settings(i)  # kept: the runs (and forked workers) use them
        except ScenarioError as exc:
            values = ", ".join(f"{k}={v!r}" for k, v in cell.items())
            problems.append(f"{label}: grid cell {i} ({values}):\n  " + str(exc).replace("\n", "\n  "))
            if len(problems) >= 3:
                problems.append(f"{label}: (stopped after 3 bad cells of {len(sweep.cells)})")
                break
    if problems:
        raise ScenarioError("\n".join(problems))
