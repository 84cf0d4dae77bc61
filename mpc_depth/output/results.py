"""Writers for run outputs: CSV (deterministic float text) and JSON with provenance.

Every file is written to a temporary name beside it and renamed into place, so a crash or Ctrl-C
never leaves a half-written file behind. Floats are written as Python's shortest round-trip text,
so the same numbers always give the same bytes.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import platform
import sys
import typing
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from mpc_depth.errors import MpcDepthError, OutputBusyError, OutputError, OutputExistsError, RunFolderError

# the files the commands write, named once
METRICS_CSV = "metrics.csv"
TRAJECTORY_CSV = "trajectory.csv"
RUN_JSON = "run.json"
TRAJECTORY_PNG = "trajectory.png"
SWEEP_CSV = "sweep.csv"
SWEEP_JSON = "sweep.json"
SWEEP_SUMMARY_CSV = "sweep_summary.csv"
PARETO_CSV = "pareto.csv"
PARETO_PNG = "pareto.png"
HEATMAP_PNG = "heatmap.png"
SOLVERS_CSV = "solvers.csv"
STABILITY_CSV = "stability.csv"
STABILITY_PNG = "stability.png"
TABLES_MD = "tables.md"
TABLES_CSV = "tables.csv"
TUNE_CSV = "tune.csv"
TUNE_JSON = "tune.json"
RUN_FILES = (METRICS_CSV, TRAJECTORY_CSV, RUN_JSON, TRAJECTORY_PNG)
SWEEP_FILES = (SWEEP_CSV, SWEEP_JSON, SWEEP_SUMMARY_CSV, PARETO_CSV, PARETO_PNG)

# columns holding wall-clock measurements: they differ from run to run, so they are written only
# when asked for (`--timing`) and the files stay byte-identical otherwise
TIMING_COLUMNS = ("solve_time_median_us", "solve_time_p95_us", "solve_time_max_us")

VERSIONED_PACKAGES = ("mpc-depth", "numpy", "scipy", "osqp", "clarabel", "daqp", "qpsolvers", "pydantic", "pyyaml")


def cell(value) -> str:
    kind = type(value)  # the common kinds first, by identity (a sweep formats millions of cells)
    if kind is float:
        return repr(value) if value == value else ""
    if kind is str:
        return value
    if kind is int:
        return str(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):  # numpy's float64 too: repr of a plain float, never 'np.float64(...)'
        if math.isnan(value):
            return ""
        return repr(float(value))
    if hasattr(value, "item"):  # numpy scalar
        return cell(value.item())
    return str(value)


def atomic_write_text(path: Path, text: str) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:  # a full disk, a file-size limit, a folder gone: no temporary file left behind
        tmp.unlink(missing_ok=True)
        raise OutputError.cannot_write(path, exc) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def cells(values: Iterable) -> list[str]:
    """`cell` of each value; a finite float, the common case, without the call."""
    return [repr(v) if type(v) is float and v == v else cell(v) for v in values]


def csv_text(header: Sequence[str], rows: Iterable[Sequence], formatted: bool = False) -> str:
    """A CSV file's text: the header, then each row's `cells` (or the rows as they are, when
    they are `formatted` already)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows if formatted else (cells(row) for row in rows))
    return buf.getvalue()


def csv_lines(rows: Iterable[Iterable]) -> list[str]:
    """Each row's `cells` as its own CSV line (newline included): lines to join into a file as
    they are, or to extend (a Pareto row is its summary line and one more field)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    ends = []
    for row in rows:
        writer.writerow(cells(row))
        ends.append(buf.tell())
    text = buf.getvalue()
    return [text[a:b] for a, b in zip([0] + ends[:-1], ends)]


def write_rows_csv(path: Path, rows: list[dict], timing: bool = False) -> None:
    """Rows of dicts with one header; timing columns blank unless `timing`."""
    if not rows:
        atomic_write_text(path, "")
        return
    header = list(rows[0])
    blank = set() if timing else set(TIMING_COLUMNS)
    atomic_write_text(path, csv_text(header, ([math.nan if k in blank else r[k] for k in header] for r in rows)))


def write_trajectory_csv(path: Path, trajectories: dict, timing: bool = False) -> None:
    """t, r, then z, y, u (and v, active, ok, iterations, status) for each variant, a row per sample;
    then the variants' extra series (zhat, vhat, dhat of a Kalman filter; force, current of a
    disturbed plant) as `<series>_<variant>`, when a run has them."""
    names = list(trajectories)
    first = trajectories[names[0]]
    per = ["z", "v", "y", "u", "active", "ok", "iterations", "status"] + (["solve_time_us"] if timing else [])
    header = ["t", "r"] + [f"{col}_{name}" for name in names for col in per]
    columns = [first.t.tolist(), first.r.tolist()]
    for name in names:
        tr = trajectories[name]
        columns += [
            tr.z.tolist(),
            tr.v.tolist(),
            tr.y.tolist(),
            tr.u.tolist(),
            tr.active.tolist(),
            tr.ok.tolist(),
            tr.iterations.tolist(),
            list(tr.status),
        ]
        if timing:
            columns.append((tr.solve_time * 1e6).tolist())
    for name in names:  # the extended loop's series (Kalman estimates, disturbances), when there are any
        for key, series in getattr(trajectories[name], "extras", {}).items():
            header.append(f"{key}_{name}")
            columns.append(series.tolist())
    atomic_write_text(path, csv_text(header, zip(*columns)))


# ---------------------------------------------------------------------------------------------------
# reading a run folder back (trajectory.csv, run.json)

# per-variant columns of trajectory.csv (write_trajectory_csv); solve_time_us is optional
PER_VARIANT = ("z", "v", "y", "u", "active", "ok", "iterations", "status")
OPTIONAL_PER_VARIANT = ("solve_time_us",)
_FLOAT = ("z", "v", "y", "u", "solve_time_us")
_BOOL = ("active", "ok")


def _parse_float(text: str) -> float:
    return math.nan if text == "" else float(text)


def _parse_bool(text: str) -> bool:
    if text == "true":
        return True
    if text == "false":
        return False
    raise ValueError(f"not true/false: {text!r}")


def read_trajectory_csv(path) -> tuple[np.ndarray, np.ndarray, dict[str, dict[str, np.ndarray]]]:
    """Read a trajectory.csv written by `mpc-depth run`.

    Returns (t, r, variants) with variants {name: {"z", "v", "y", "u": float arrays, "active", "ok": bool
    arrays, "iterations": int array, "status": str array, and "solve_time_us" when the file has it}},
    in the file's column order. A header that is not a trajectory file, or a cell that does not parse,
    raises RunFolderError (a ValueError) naming the file.
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise RunFolderError(f"{path}: not a trajectory file this tool wrote ({exc})") from None
    if not rows:
        raise RunFolderError(f"{path}: empty file, not a trajectory file (expected a header t,r,z_NAME,...)")
    header, body = rows[0], rows[1:]
    index = {name: i for i, name in enumerate(header)}
    names = [col[2:] for col in header if col.startswith("z_") and len(col) > 2]
    if header[:2] != ["t", "r"] or not names:
        raise RunFolderError(
            f"{path}: not a trajectory file: the header must start t,r and hold z_NAME, y_NAME, "
            f"u_NAME, ... per variant; it starts {','.join(header[:4])!r}"
        )
    missing = [f"{col}_{name}" for name in names for col in PER_VARIANT if f"{col}_{name}" not in index]
    if missing:
        raise RunFolderError(f"{path}: not a trajectory file: missing column(s) {', '.join(missing)}")
    for lineno, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise RunFolderError(f"{path}, line {lineno}: {len(row)} cells, the header has {len(header)}")

    def column(name: str, parse) -> list:
        i = index[name]
        out = []
        for lineno, row in enumerate(body, start=2):
            try:
                out.append(parse(row[i]))
            except ValueError as exc:
                raise RunFolderError(f"{path}, line {lineno}, column {name}: {exc}") from None
        return out

    t = np.array(column("t", float), dtype=float)
    r = np.array(column("r", _parse_float), dtype=float)
    variants: dict[str, dict[str, np.ndarray]] = {}
    for name in names:
        data: dict[str, np.ndarray] = {}
        for col in PER_VARIANT + OPTIONAL_PER_VARIANT:
            key = f"{col}_{name}"
            if key not in index:
                continue
            if col in _FLOAT:
                data[col] = np.array(column(key, _parse_float), dtype=float)
            elif col in _BOOL:
                data[col] = np.array(column(key, _parse_bool), dtype=bool)
            elif col == "iterations":
                data[col] = np.array(column(key, int), dtype=int)
            else:
                data[col] = np.array(column(key, str), dtype=str)
        variants[name] = data
    return t, r, variants


def read_run_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RunFolderError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise RunFolderError(
            f"{path}: not a run.json this tool wrote (expected a mapping, found {type(data).__name__})"
        )
    return data


def versions() -> dict[str, str | None]:
    from mpc_depth.config.backends import package_version

    out = {name: package_version(name) for name in VERSIONED_PACKAGES}
    out["python"] = platform.python_version()
    return out


def write_json(path: Path, data: dict) -> None:
    """Standard JSON: NaN and infinities become null."""
    atomic_write_text(
        path, json.dumps(json_safe(data), indent=2, sort_keys=False, default=_json_default, allow_nan=False) + "\n"
    )


def json_safe(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        return json_safe(obj.tolist())
    return obj


def _json_default(obj):
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def provenance(command: Sequence[str] | None = None) -> dict:
    return {
        "versions": versions(),
        "platform": platform.platform(),
        "command": list(command) if command is not None else list(sys.argv),
    }


def write_run(
    out_dir: Path, result, *, source: str | None = None, overrides: Sequence[str] = (), timing: bool = False
) -> None:
    """The files of one scenario run (an experiment.RunResult): metrics.csv, trajectory.csv, run.json."""
    from mpc_depth.output.columns import reference

    out_dir = Path(out_dir)
    write_rows_csv(out_dir / METRICS_CSV, result.rows, timing=timing)
    write_trajectory_csv(out_dir / TRAJECTORY_CSV, result.trajectories, timing=timing)
    write_json(
        out_dir / RUN_JSON,
        {
            "scenario": result.scenario.to_dict(),
            "source": source,
            "overrides": list(overrides),
            "seed": result.seed,
            "metrics": result.rows,
            "columns": {f: reference(f) for f in (METRICS_CSV, TRAJECTORY_CSV)},
            **provenance(),
        },
    )


LOCK_NAME = ".mpc-depth.lock"  # in every output folder: held (flock) by the command writing into it
_HELD: dict[str, typing.IO] = {}  # this process's locks, released when it exits (or is killed)


def lock_output_dir(path: Path) -> None:
    """Hold the folder's lock for the rest of this process, so that no second command writes into
    it at the same time (a second one is refused, naming the first). Re-entrant in one process."""
    import fcntl

    key = str(Path(path).resolve())
    if key in _HELD:
        return
    try:
        fh = open(Path(path) / LOCK_NAME, "a+", encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"cannot write into the output folder {path}: {exc.strerror or exc}") from None
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        who = fh.read().strip() or "another process"
        fh.close()
        raise OutputBusyError(
            f"output folder {path} is in use by another mpc-depth command ({who}); wait for it "
            "to finish, or give another --out"
        ) from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"pid {os.getpid()}\n")
    fh.flush()
    _HELD[key] = fh


def _contents(path: Path) -> list[Path]:
    return [p for p in path.iterdir() if p.name != LOCK_NAME]


def prepare_output_dir(path: Path, force: bool, stale: Sequence[str] = ()) -> Path:
    """Create the output folder and hold its lock; refuse an existing non-empty one unless `force`
    (then the files named in `stale`, which this command writes, are removed first, so none is
    left from before)."""
    path = Path(path)
    try:
        if path.exists() and not path.is_dir():
            raise OutputExistsError(f"output folder {path} is a file; give --out a folder")
        had_lock = (path / LOCK_NAME).exists()
        path.mkdir(parents=True, exist_ok=True)
        lock_output_dir(path)
        if _contents(path) and not force:
            if not had_lock:  # leave the user's folder as it was
                _HELD.pop(str(path.resolve())).close()
                (path / LOCK_NAME).unlink(missing_ok=True)
            raise OutputExistsError(
                f"output folder {path} exists already; pass --force to write into it, or --out another"
            )
        for name in stale:
            (path / name).unlink(missing_ok=True)
    except OSError as exc:
        if isinstance(exc, MpcDepthError):
            raise
        raise OutputError(f"cannot use {path} as the output folder: {exc.strerror or exc}") from None
    return path


def new_output_dir(base: Path) -> Path:
    """A folder that did not exist: `base`, else base-2, base-3, … (made atomically, so runs started
    in the same second, or in parallel, never share one), its lock held."""
    base = Path(base)
    for i in range(1, 10_000):
        path = base if i == 1 else base.with_name(f"{base.name}-{i}")
        try:
            path.mkdir(parents=True)
            lock_output_dir(path)
            return path
        except FileExistsError:
            continue
        except OSError as exc:
            if isinstance(exc, MpcDepthError):
                raise
            raise OutputError(f"cannot create the output folder {path}: {exc.strerror or exc}") from None
    raise OutputError(f"no free output folder beside {base}")


def output_dir(out: Path | None, default: Path, force: bool, stale: Sequence[str] = ()) -> Path:
    """--out if given (checked as prepare_output_dir does), else a new folder at `default`."""
    return prepare_output_dir(out, force, stale) if out is not None else new_output_dir(default)
