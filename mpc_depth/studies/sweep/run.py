"""A whole sweep: resume checks, the run, the sorted file, the summaries and the row-count check."""

from __future__ import annotations

import csv
import json
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mpc_depth.errors import OutputExistsError, ScenarioError
from mpc_depth.output.results import PARETO_CSV, SWEEP_CSV, SWEEP_JSON, SWEEP_SUMMARY_CSV
from mpc_depth.studies.sweep.definition import SUMMARY_METRICS, Sweep
from mpc_depth.studies.sweep.executors import execute
from mpc_depth.studies.sweep.files import RowWriter, pending_tasks, read_rows, row_lines
from mpc_depth.studies.sweep.tasks import ROW_STATUSES, Digest, row_columns


@dataclass
class SweepResult:
    summary: list[dict]
    front: list[dict]
    knee: dict | None
    ran: int  # runs done by this call (the rest were resumed)
    statuses: dict[str, int]
    paths: dict[str, int] = field(default_factory=dict)  # rows by the closed loop that ran them (`path`)
    single_reasons: dict[str, int] = field(default_factory=dict)  # why this call's one-run rows took that path
    n_rows: int = 0  # rows in sweep.csv
    n_keys: int = 0  # distinct (cell, seed_index) among them
    _csv_path: Path | None = field(default=None, repr=False)
    _columns: list[str] = field(default_factory=list, repr=False)
    _rows: list[dict] | None = field(default=None, repr=False)
    _stamp: tuple | None = field(default=None, repr=False)  # sweep.csv's (size, mtime) when finished

    @property
    def rows(self) -> list[dict]:
        """The rows as read back from sweep.csv (text, as in the file), sorted by (cell, seed_index);
        read when first asked for (OutputError if the file has gone or changed since)."""
        if self._rows is None:
            from mpc_depth.errors import OutputError

            path = self._csv_path
            try:
                stat = path.stat() if path is not None else None
            except OSError:
                stat = None
            if path is None or stat is None or (stat.st_size, stat.st_mtime_ns) != self._stamp:
                raise OutputError(
                    f"{self._csv_path}: {'gone' if stat is None else 'changed'} since the sweep "
                    "finished; its rows are read from it when first asked for, so read "
                    "SweepResult.rows before moving or reusing the folder"
                )
            self._rows = read_rows(path, self._columns)
        return self._rows


def _previous_rows(sweep: Sweep, csv_path: Path, meta_path: Path, columns) -> list[dict]:
    """The rows already in sweep.csv of a sweep being resumed, checked to be this sweep's and whole
    (ScenarioError otherwise)."""
    if meta_path.exists():
        try:
            previous = json.loads(meta_path.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError) as exc:
            raise ScenarioError(
                f"{meta_path}: not a sweep.json this tool wrote ({exc}); the rows of sweep.csv "
                "carry the sweep's fingerprint, so delete sweep.json to resume from them"
            ) from None
        if not isinstance(previous, dict) or previous.get("fingerprint") != sweep.fingerprint():
            raise ScenarioError(
                f"{meta_path}: this folder holds a different sweep (the base, grid or seeds "
                "changed); resume it with the same sweep, or use another --out"
            )
    done = read_rows(csv_path, columns)
    other = {r["sweep_id"] for r in done} - {sweep.fingerprint()}
    if other:
        raise ScenarioError(
            f"{csv_path}: its rows belong to a different sweep (sweep_id {', '.join(sorted(other))}, "
            f"this one is {sweep.fingerprint()}); resume it with the same sweep, or use another --out"
        )
    for r in done:
        _check_row(sweep, csv_path, r)
    return done


def _check_row(sweep: Sweep, csv_path: Path, r: dict) -> None:
    """ScenarioError for a damaged row of sweep.csv, or one of another sweep."""
    try:
        cell, seed_index = int(r["cell"]), int(r["seed_index"])
    except ValueError:
        raise ScenarioError(
            f"{csv_path}: a row's cell or seed_index is not a number "
            f"({r['cell']!r}, {r['seed_index']!r}); the file is damaged"
        ) from None
    if not (0 <= cell < len(sweep.cells) and seed_index in sweep.seeds):
        raise ScenarioError(
            f"{csv_path}: a row names cell {cell}, seed {seed_index}, which this sweep does "
            "not have; the file is damaged or from another sweep"
        )
    if r["status"] not in ROW_STATUSES:
        raise ScenarioError(
            f"{csv_path}: cell {cell}, seed {seed_index}: status {r['status']!r} is not one "
            f"this tool writes ({', '.join(ROW_STATUSES)}); the file is damaged"
        )
    for metric in SUMMARY_METRICS:
        try:
            float(r[metric] or "nan")
        except ValueError:
            raise ScenarioError(
                f"{csv_path}: cell {cell}, seed {seed_index}: {metric} {r[metric]!r} is not a "
                "number; the file is damaged (delete the row to run it again)"
            ) from None


def _write_meta(sweep: Sweep, meta_path: Path) -> None:
    from mpc_depth.output.columns import reference
    from mpc_depth.output.results import provenance, write_json

    write_json(
        meta_path,
        {
            "name": sweep.name,
            "source": sweep.source,
            "base": str(sweep.base_path),
            "axes": sweep.axes,
            "seeds": sweep.seeds,
            "root_seed": sweep.root_seed,
            "noise_streams": sweep.noise_streams,
            "variant": sweep.variant,
            "baseline": sweep.baseline,
            "set": list(sweep.overrides),
            "pareto": {"x": sweep.pareto_x, "y": sweep.pareto_y},
            "fingerprint": sweep.fingerprint(),
            "columns": {f: reference(f) for f in (SWEEP_CSV, SWEEP_SUMMARY_CSV, PARETO_CSV)},
            **provenance(),
        },
    )


def _execute(sweep: Sweep, todo, csv_path: Path, columns, workers, scheduler, timing, on_progress):
    """Run the pending tasks, appending their rows to sweep.csv; returns (the one-run path's
    reasons with their counts, the rows' digests)."""
    writer = RowWriter(csv_path, columns, timing)
    reasons: dict[str, int] = {}
    digests: list[Digest] = []
    try:

        def record(text: str, n: int, single: dict[str, int], digest: Digest) -> None:
            writer.write_text(text)
            digests.append(digest)
            for reason, count in single.items():
                reasons[reason] = reasons.get(reason, 0) + count
            if on_progress is not None:
                on_progress(n)

        execute(sweep, todo, record, workers=workers, scheduler=scheduler, timing=timing)
    finally:
        writer.close()
    return reasons, digests


def run_sweep(
    sweep: Sweep,
    out_dir: Path,
    *,
    workers: int = 1,
    scheduler=None,
    resume: bool = False,
    timing: bool = False,
    on_start: Callable[[int, int], None] | None = None,
    on_progress: Callable[[int], None] | None = None,
) -> SweepResult:
    """Run every (cell, seed) not yet in `out_dir/sweep.csv`, then write the summaries.

    `out_dir` must exist. Without `resume`, sweep.csv must not exist yet. `on_start(todo, done)`
    is called once the pending work is known, `on_progress(n)` after each n new rows are written.
    """
    from mpc_depth.output.results import atomic_write_text, csv_text, lock_output_dir

    out_dir = Path(out_dir)
    csv_path = out_dir / SWEEP_CSV
    meta_path = out_dir / SWEEP_JSON
    columns = row_columns(sweep)
    lock_output_dir(out_dir)  # one command at a time in a sweep folder (a second --resume is refused)
    if not resume and csv_path.exists():
        raise OutputExistsError(f"{csv_path} exists; pass --resume to complete it, or --force to start again")
    done = _previous_rows(sweep, csv_path, meta_path, columns) if resume else []
    _write_meta(sweep, meta_path)
    if resume and csv_path.exists():
        # drop a torn last line (and any duplicate) for good before appending after it
        unique = {(r["cell"], r["seed_index"]): r for r in done}
        done = list(unique.values())
        atomic_write_text(csv_path, csv_text(columns, ([r[c] for c in columns] for r in done)))
    todo = pending_tasks(sweep, done)
    if on_start is not None:
        on_start(len(todo), len(done))
    reasons, digests = _execute(sweep, todo, csv_path, columns, workers, scheduler, timing, on_progress)
    result = finish_sweep(sweep, out_dir, ran=len(todo), digests=None if done else digests)
    result.single_reasons = reasons
    if result.n_rows != sweep.n_runs or result.n_keys != sweep.n_runs:
        from mpc_depth.errors import IncompleteResultError

        raise IncompleteResultError(
            f"{csv_path} holds {result.n_rows} rows ({result.n_keys} distinct) where the sweep "
            f"has {sweep.n_runs} (cells × seeds); the summaries are of what is there. Complete "
            "it with --resume"
        )
    return result


def _key(line: str) -> tuple[int, int]:
    """(cell, seed_index) of a sweep.csv line: its first two fields, whole numbers never quoted."""
    cell, seed_index, _ = line.split(",", 2)
    return int(cell), int(seed_index)


def finish_sweep(sweep: Sweep, out_dir: Path, ran: int = 0, digests: list[Digest] | None = None) -> SweepResult:
    """Sort sweep.csv by (cell, seed) and write sweep_summary.csv, pareto.csv (and pareto.png).

    `digests` are the chunks' (tasks.digest) when this call wrote every row of sweep.csv: the
    summaries then come from them, when they hold every cell once, and the rows are not read
    back (SweepResult.rows reads them when asked); otherwise from the rows read back."""
    from mpc_depth.analysis.pareto import pareto_rows, summarize
    from mpc_depth.output.results import atomic_write_text, csv_lines, csv_text

    columns = row_columns(sweep)
    csv_path = Path(out_dir) / SWEEP_CSV
    lines = row_lines(csv_path, columns)
    summary = None
    if digests is not None:
        try:
            keys = [_key(line) for line in lines]
        except ValueError:  # not a line this call wrote: read back as a whole below
            digests = None
    if digests is not None:
        order = sorted(range(len(lines)), key=keys.__getitem__)
        if order != list(range(len(lines))):
            lines = [lines[i] for i in order]
            keys = [keys[i] for i in order]
            atomic_write_text(csv_path, csv_text(columns, []) + "".join(lines))
        parts = [(s["cell"], s, line) for d in digests for s, line in zip(d.summary, d.lines)]
        partial = sorted((r for d in digests for r in d.partial), key=lambda r: (r["cell"], r["seed_index"]))
        if partial:  # cells whose seeds several chunks ran: summarised here, in sweep.csv's order
            more = summarize(partial, sweep.cells, SUMMARY_METRICS)
            parts += [(s["cell"], s, line) for s, line in zip(more, csv_lines(s.values() for s in more))]
        parts.sort(key=lambda part: part[0])
        if len(keys) == len(set(keys)) == sweep.n_runs and [c for c, _, _ in parts] == list(range(len(sweep.cells))):
            summary = [s for _, s, _ in parts]
            summary_lines = [line for _, _, line in parts]
            statuses = dict(sum((Counter(d.statuses) for d in digests), Counter()))
            paths = dict(sum((Counter(d.paths) for d in digests), Counter()))
            rows = None
            n_rows = n_keys = len(keys)
    if summary is None:
        parsed = [(r, line) for r, line in zip(csv.reader(lines), lines) if len(r) == len(columns)]
        order = sorted(range(len(parsed)), key=lambda i: (int(parsed[i][0][0]), int(parsed[i][0][1])))
        if order != list(range(len(parsed))) or len(parsed) != len(lines):  # rewritten only when needed
            parsed = [parsed[i] for i in order]
            atomic_write_text(csv_path, csv_text(columns, []) + "".join(line for _, line in parsed))
        rows = [dict(zip(columns, r)) for r, _ in parsed]
        summary = summarize(rows, sweep.cells, SUMMARY_METRICS)
        summary_lines = csv_lines(s.values() for s in summary)
        statuses = dict(Counter(r["status"] for r in rows))
        paths = dict(Counter(r["path"] for r in rows))
        n_rows, n_keys = len(rows), len({(int(r["cell"]), int(r["seed_index"])) for r in rows})
    front, knee = pareto_rows(summary, sweep.pareto_x, sweep.pareto_y, list(sweep.axes))
    _write_summaries(Path(out_dir), summary, summary_lines, front)
    stat = csv_path.stat() if csv_path.exists() else None
    return SweepResult(
        summary,
        front,
        knee,
        ran,
        statuses,
        paths,
        n_rows=n_rows,
        n_keys=n_keys,
        _csv_path=csv_path,
        _columns=columns,
        _rows=rows,
        _stamp=None if stat is None else (stat.st_size, stat.st_mtime_ns),
    )


def _write_summaries(out_dir: Path, summary: list[dict], lines: list[str], front: list[dict]) -> None:
    """sweep_summary.csv and pareto.csv from the summary rows' CSV lines: a front row is its cell's
    summary line and `knee` (no timing columns here), so each line is formatted once."""
    from mpc_depth.output.results import atomic_write_text, csv_text, write_rows_csv

    if not summary:
        write_rows_csv(out_dir / SWEEP_SUMMARY_CSV, summary)
        write_rows_csv(out_dir / PARETO_CSV, front)
        return
    header = list(summary[0])
    atomic_write_text(out_dir / SWEEP_SUMMARY_CSV, csv_text(header, []) + "".join(lines))
    line_of = {s["cell"]: line for s, line in zip(summary, lines)}
    knee = {True: ",true\n", False: ",false\n"}
    atomic_write_text(
        out_dir / PARETO_CSV,
        csv_text(header + ["knee"], []) + "".join(line_of[f["cell"]][:-1] + knee[f["knee"]] for f in front),
    )  # the header even when no row is on the front (no cell is ok): every CSV file has its header
