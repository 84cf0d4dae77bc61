"""The paper's Tables 3-7 over many noise seeds, published beside reproduced.

Each table's scenario (configs/paper/*.yaml) is run over N seeds through the sweep runner: the
conventional and the energy-aware variant (Tables 6-7: the energy-aware one under each model
uncertainty x, its reduction taken against the conventional run at x = 0 on the same noise, as the
paper's single conventional column implies). A published value counts as reproduced when it lies
within mean ± 2 std of the seeds, widened by the rounding of the published figure.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from mpc_depth.output.results import SWEEP_CSV, SWEEP_JSON

# half a unit of the last digit the paper prints, per metric
PUBLISHED_ROUNDING = {
    "settling_time": 0.005,
    "mean_abs_error": 5e-6,
    "mean_abs_error_steady": 5e-6,
    "max_abs_error": 5e-6,
    "energy": 0.5,
    "reduction_pct": 0.005,
}
METRIC_LABELS = {
    "settling_time": "settling time (s)",
    "mean_abs_error": "mean |error| (m)",
    "mean_abs_error_steady": "mean |error|, steady windows (m)",
    "max_abs_error": "max |error| (m)",
    "energy": "energy Σu² (N²)",
    "reduction_pct": "energy reduction (%)",
}


def load_published() -> dict:
    """The published numbers of Tables 1-7 (mpc_depth/data/paper.yaml)."""
    text = resources.files("mpc_depth").joinpath("data/paper.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)


@dataclass(frozen=True)
class TableRow:
    table: str
    title: str
    metric: str
    column: str
    published: float | None
    mean: float
    std: float
    n: int

    @property
    def tolerance(self) -> float:
        return 2.0 * self.std + PUBLISHED_ROUNDING.get(self.metric, 0.0)

    @property
    def within(self) -> bool | None:
        if self.published is None or not math.isfinite(self.mean):
            return None
        return abs(self.published - self.mean) <= self.tolerance

    def as_dict(self) -> dict:
        return {
            "table": self.table,
            "title": self.title,
            "metric": self.metric,
            "column": self.column,
            "published": math.nan if self.published is None else float(self.published),
            "mean": self.mean,
            "std": self.std,
            "seeds": self.n,
            "tolerance": self.tolerance,
            "within_2std": "" if self.within is None else self.within,
        }


def planned_runs(seeds: int) -> int:
    """The rows `reproduce_tables` runs for `seeds` seeds (a progress bar's total)."""
    total = 0
    for spec in load_published()["tables"].values():
        total += seeds * (1 + len(set(spec.get("uncertainty", [0.0, 0.0])[1:])))
    return total


def _per_seed(rows: list[dict], metric: str) -> dict[tuple[int, int], float]:
    return {(int(r["cell"]), int(r["seed_index"])): float(r[metric]) if r[metric] != "" else math.nan for r in rows}


def reproduce_tables(
    paper_dir: Path,
    seeds: int,
    out_dir: Path,
    *,
    workers: int = 1,
    scheduler=None,
    on_progress: Callable[[int], None] | None = None,
    on_start=None,
) -> list[TableRow]:
    """Run every table over `seeds` seeds (rows in out_dir/<table>/...) and compare with the paper."""
    from mpc_depth.output.results import prepare_output_dir
    from mpc_depth.studies.sweep import make_sweep, run_sweep

    published = load_published()["tables"]
    results: list[TableRow] = []
    for table, spec in published.items():
        runs = {}
        for variant, grid in (
            ("conventional", [0.0]),
            ("energy", sorted(set(spec.get("uncertainty", [0.0, 0.0])[1:]))),
        ):
            sweep = make_sweep(
                Path(paper_dir) / spec["scenario"],
                {"plant.uncertainty": grid},
                seeds=seeds,
                variant=variant,
                name=f"{table}-{variant}",
            )
            folder = prepare_output_dir(Path(out_dir) / table / variant, True, (SWEEP_CSV, SWEEP_JSON))
            if on_start is not None:
                on_start(f"{table} {variant}", sweep.n_runs)
            runs[variant] = (
                sweep,
                run_sweep(sweep, folder, workers=workers, scheduler=scheduler, on_progress=on_progress).rows,
            )
        results += _table_rows(table, spec, runs)
    return results


def _table_rows(table: str, spec: dict, runs: dict) -> list[TableRow]:
    """One table's published numbers beside the means and stds over seeds of its two sweeps' rows."""
    conv_rows = runs["conventional"][1]
    energy_sweep, energy_rows = runs["energy"]
    cell_of = {x: i for i, x in enumerate(energy_sweep.axes["plant.uncertainty"])}
    results = []
    for metric, values in spec["rows"].items():
        for column, value, x in zip(spec["columns"], values, spec.get("uncertainty", [0.0, 0.0])):
            if column == "conventional" and metric == "reduction_pct":
                continue  # the baseline's own reduction is 0 by definition
            if column == "conventional":
                samples = _per_seed(conv_rows, metric)
            elif metric == "reduction_pct":
                base = _per_seed(conv_rows, "energy")
                en = _per_seed(energy_rows, "energy")
                c = cell_of[x]
                samples = {k: 100.0 * (base[(0, k[1])] - e) / base[(0, k[1])] for k, e in en.items() if k[0] == c}
            else:
                c = cell_of[x]
                samples = {k: v for k, v in _per_seed(energy_rows, metric).items() if k[0] == c}
            arr = np.array([v for v in samples.values() if math.isfinite(v)])
            results.append(
                TableRow(
                    table,
                    spec["title"],
                    metric,
                    column,
                    value,
                    float(arr.mean()) if arr.size else math.nan,
                    float(arr.std(ddof=1)) if arr.size > 1 else 0.0,
                    int(arr.size),
                )
            )
    return results


def fmt_cell(metric: str, value: float | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if metric == "energy":
        return f"{value:,.0f}"
    if metric in ("reduction_pct", "settling_time"):
        return f"{value:.2f}"
    return f"{value:.5f}"


def tables_markdown(rows: list[TableRow], seeds: int) -> str:
    """tables.md: one Markdown table per paper table."""
    lines = [
        f"# The paper's Tables 3-7, published beside reproduced ({seeds} noise seeds)",
        "",
        "Reproduced: mean ± std over the seeds. *within*: the published value lies within mean ± 2 std "
        "(widened by the published rounding).",
        "",
    ]
    tables: dict[str, list[TableRow]] = {}
    for r in rows:
        tables.setdefault(r.table, []).append(r)
    for table, group in tables.items():
        lines += [
            f"## {table.replace('_', ' ').capitalize()}: {group[0].title}",
            "",
            "| metric | controller | published | reproduced | within |",
            "|---|---|---|---|---|",
        ]
        for r in group:
            within = {True: "yes", False: "**no**", None: "—"}[r.within]
            label = METRIC_LABELS.get(r.metric, r.metric).replace("|", "\\|")
            lines.append(
                f"| {label} | {r.column} | {fmt_cell(r.metric, r.published)} | "
                f"{fmt_cell(r.metric, r.mean)} ± {fmt_cell(r.metric, r.std)} | {within} |"
            )
        lines.append("")
    n_yes = sum(r.within is True for r in rows)
    n_judged = sum(r.within is not None for r in rows)
    lines.append(f"{n_yes} of {n_judged} published values lie within the reproduced spread.")
    return "\n".join(lines) + "\n"
