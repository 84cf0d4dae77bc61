"""Writers for run outputs: CSV (deterministic float text) and JSON with provenance; the output
folders and their locks; the readers of a run folder.

Every file is written to a temporary name beside it and renamed into place (`atomic_write`), so a
crash, a Ctrl-C or a full disk never leaves a half-written file behind; nothing is written through a
symbolic link (the temporary file is created with O_EXCL | O_NOFOLLOW, a link at the name is
refused, and below an output folder no part of a path may be a link: `check_output_path`). An
output folder is locked while a command writes into it (`lock_output_dir`), by the folder's identity,
until the command ends (the library's calls: `output_scope`). Floats are written as Python's
shortest round-trip text, so the same numbers always give the same bytes.
"""

from __future__ import annotations

import contextlib
import contextvars
import csv
import dataclasses
import functools
import io
import json
import math
import os
import platform
import stat
import sys
import typing
from collections.abc import Iterable, Iterator, Sequence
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
LINEPLOT_PNG = "lineplot.png"  # `plot` of a sweep over one field: its metrics against the field
SOLVERS_CSV = "solvers.csv"
STABILITY_CSV = "stability.csv"
STABILITY_PNG = "stability.png"
MARGINS_CSV = "margins.csv"  # stability: the loop margins at each variant's (α, β)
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


# ---------------------------------------------------------------------------------------------------
# writing files: whole (a temporary file renamed into place), and never through a symbolic link

# a file the tool creates: new (O_EXCL), never opened through a link (O_NOFOLLOW), not inherited
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_NEW_FILE = os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC


def _identity(st: os.stat_result) -> tuple[int, int]:
    """(device, inode): what a file or folder is, whatever path names it."""
    return st.st_dev, st.st_ino


def link_refusal(path, where: str = "") -> OutputError:
    """The OutputError for a symbolic link where mpc-depth would write (`where`: ' inside FOLDER')."""
    try:
        target = f" (to {os.readlink(path)})"
    except OSError:
        target = ""
    return OutputError(
        f"{path} is a symbolic link{target}{where}; mpc-depth does not write through links: "
        "remove the link, or choose another folder"
    )


def check_no_links(root, path, shown=None) -> None:
    """OutputError when a part of `path` below `root` (the folder the user named) is a symbolic link,
    so that nothing written at `path` can land outside `root`; `root` itself may be one (the user
    named it). The parts that do not exist yet are fine (they are created as folders). `shown`: the
    root as messages name it (default: `root`)."""
    root_abs, path_abs = os.path.abspath(root), os.path.abspath(path)
    shown = Path(root if shown is None else shown)
    rel = os.path.relpath(path_abs, root_abs)
    if rel == os.curdir:
        return
    parts = Path(rel).parts
    if parts[0] == os.pardir:
        raise OutputError(f"{path} is outside the folder {shown}; mpc-depth writes only inside it")
    current, where = root_abs, shown
    for part in parts:
        current, where = os.path.join(current, part), where / part
        try:
            st = os.lstat(current)
        except OSError:  # not there yet (or not a folder): nothing to follow
            return
        if stat.S_ISLNK(st.st_mode):
            raise link_refusal(where, f" inside the output folder {shown}")


def check_output_path(path) -> None:
    """`check_no_links` against each output folder this process holds (`lock_output_dir`) that holds
    `path`: a file or folder written below one never leaves it through a link."""
    path_abs = os.path.abspath(path)
    for lock in list(_HELD.values()):
        if path_abs == lock.folder or path_abs.startswith(lock.folder.rstrip(os.sep) + os.sep):
            check_no_links(lock.folder, path_abs, lock.shown)


def make_dirs(path) -> list[Path]:
    """Create the folder `path` and its missing parents (as mkdir -p); returns those created,
    outermost first. A dangling symbolic link on the way is an OutputError naming it (not "File
    exists"); another file in the way is an OutputExistsError."""
    path = Path(path)
    missing: list[Path] = []
    p = path
    while not os.path.lexists(p):
        missing.append(p)
        if p.parent == p:
            break
        p = p.parent
    if os.path.lexists(p) and not p.is_dir():
        if p.is_symlink() and not p.exists():
            raise OutputError(f"{p} is a symbolic link to {os.readlink(p)}, which does not exist; give a folder")
        raise OutputExistsError(f"{p} is a file, where a folder goes")
    made = []
    for q in reversed(missing):
        try:
            q.mkdir()
        except FileExistsError:  # made meanwhile (a command started beside this one): not ours
            if not q.is_dir():
                raise OutputExistsError(f"{q} is a file, where a folder goes") from None
            continue
        made.append(q)
        _note_made(q)
    return made


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


def _create(tmp: Path) -> int:
    """A new file at `tmp`; one left there (by a killed process of this pid, or planted: a link, say)
    is removed first, never opened (unlink does not follow links)."""
    try:
        return os.open(tmp, _NEW_FILE, 0o666)
    except FileExistsError:
        os.unlink(tmp)
        return os.open(tmp, _NEW_FILE, 0o666)


def _discard(tmp: Path) -> None:
    """Remove a temporary file, if it is there (a read-only file system refuses even that: nothing to do)."""
    try:
        os.unlink(tmp)
    except OSError:
        pass


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def stage_file(path, write: typing.Callable[[int, Path], None]) -> Path:
    """The first half of an atomic write: `write(fd, tmp)` fills a new temporary file beside `path`
    (created, never opened through a link; `fd` is open on it), which is then synced to disk; returns
    it, for `commit_file`. Any OSError is an OutputError naming `path` (not the temporary file), and
    leaves no temporary file behind; so does a link at `path`, or on the way below an output folder."""
    path = Path(path)
    check_output_path(path)
    if os.path.islink(path):
        raise link_refusal(path)
    tmp = _tmp_name(path)
    try:
        fd = _create(tmp)
    except OSError as exc:
        raise OutputError.cannot_write(path, exc) from None
    try:
        try:
            write(fd, tmp)
            if _identity(os.lstat(tmp)) != _identity(os.fstat(fd)):  # replaced while written (a writer that reopens it)
                raise OutputError(f"cannot write {path}: its temporary file {tmp} was replaced while it was written")
            os.fsync(fd)
        finally:
            os.close(fd)
    except MpcDepthError:
        _discard(tmp)
        raise
    except OSError as exc:  # a full disk, a file-size limit, a folder gone
        _discard(tmp)
        raise OutputError.cannot_write(path, exc) from None
    except BaseException:
        _discard(tmp)
        raise
    return tmp


def commit_file(tmp: Path, path) -> None:
    """The second half: the temporary file renamed onto `path` (a rename replaces a name, it never
    writes through one; a link put there meanwhile is refused all the same)."""
    try:
        if os.path.islink(path):
            raise link_refusal(path)
        os.replace(tmp, path)
    except MpcDepthError:
        _discard(tmp)
        raise
    except OSError as exc:
        _discard(tmp)
        raise OutputError.cannot_write(path, exc) from None
    except BaseException:
        _discard(tmp)
        raise


def atomic_write(path, write: typing.Callable[[int, Path], None]) -> None:
    """`path` written whole or not at all (`stage_file`, then `commit_file`): a crash, a Ctrl-C or a
    full disk never leaves a half-written file under its name, nor a temporary file beside it."""
    commit_file(stage_file(path, write), path)


def _bytes_writer(data: bytes) -> typing.Callable[[int, Path], None]:
    return lambda fd, _tmp: _write_all(fd, data)


def atomic_write_bytes(path, data: bytes) -> None:
    atomic_write(path, _bytes_writer(data))


def atomic_write_text(path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_files(files: Sequence[tuple[Path, bytes]]) -> list[Path]:
    """Several files written all or none: each to its temporary file first, and only when every one
    is written, each renamed into place (a full disk half way leaves none and no temporary file)."""
    staged: list[tuple[Path, Path]] = []
    try:
        for path, data in files:
            staged.append((stage_file(path, _bytes_writer(data)), Path(path)))
        for i, (tmp, path) in enumerate(staged):
            commit_file(tmp, path)
            staged[i] = (path, path)  # renamed: nothing left to remove
    except BaseException:
        for tmp, path in staged:
            if tmp != path:
                _discard(tmp)
        raise
    return [path for _, path in staged]


def open_append(path) -> typing.TextIO:
    """`path` opened to append text (created when missing), never through a link (O_NOFOLLOW) nor
    out of an output folder through one; OutputError naming it otherwise."""
    path = Path(path)
    check_output_path(path)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | _NOFOLLOW | _CLOEXEC, 0o666)
    except OSError as exc:
        if os.path.islink(path):
            raise link_refusal(path) from None
        raise OutputError.cannot_write(path, exc) from None
    return open(fd, "a", newline="", encoding="utf-8")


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


def write_rows_csv(
    path: Path,
    rows: list[dict],
    timing: bool = False,
    header: Sequence[str] | None = None,
    **fill: Iterable[str],
) -> None:
    """Rows of dicts with one header; timing columns blank unless `timing`.

    No rows is a file of the header alone (docs/outputs.md: every CSV file has its header row):
    `header` when given, else the file's columns from the reference (output/columns.py) with its
    placeholders filled from `fill` (``fields=``, ``metrics=``, ``variants=``; a placeholder left
    unfilled is left out)."""
    if not rows:
        atomic_write_text(path, csv_text(reference_header(Path(path).name, **fill) if header is None else header, []))
        return
    header = list(rows[0])
    blank = set() if timing else set(TIMING_COLUMNS)
    atomic_write_text(path, csv_text(header, ([math.nan if k in blank else r[k] for k in header] for r in rows)))


def reference_header(file: str, **fill: Iterable[str]) -> list[str]:
    """The columns of a file mpc-depth writes, from the reference, in its order (placeholders
    filled from `fill`, or left out); ValueError for a file the reference does not list."""
    from mpc_depth.output.columns import FILES, expand

    if file not in FILES:
        raise ValueError(f"{file}: not a file of the column reference (output/columns.py); give its header")
    return [name for name in expand(file, **fill) if "<" not in name]


def write_trajectory_csv(path: Path, trajectories: dict, timing: bool = False, power: dict | None = None) -> None:
    """t, r, then z, y, u (and v, active, ok, iterations, status) for each variant, a row per sample;
    then the variants' extra series (zhat, vhat, dhat of a Kalman filter; force, current of a
    disturbed plant) as `<series>_<variant>`, when a run has them; then `power_w_<variant>`, the
    electrical power per sample, for the variants `power` maps (`sample_power`)."""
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
    for name, series in (power or {}).items():
        header.append(f"power_w_{name}")
        columns.append(np.asarray(series, dtype=float).tolist())
    atomic_write_text(path, csv_text(header, zip(*columns)))


def sample_power(result) -> dict[str, np.ndarray]:
    """{variant: electrical power (W) over each sample}, thrusters plus hotel load, with the scenario's
    `power:` model (the one behind energy_j: each sample priced as a run of one sample); empty for a
    fin input (no thrust to price)."""
    from mpc_depth.vehicle.energy import scenario_power_metrics

    scenario = result.scenario
    if scenario.plant.input != "thrust":
        return {}
    out = {}
    for name, tr in result.trajectories.items():
        per_sample = scenario_power_metrics(np.asarray(tr.u, dtype=float)[:, None], scenario)
        out[name] = np.asarray(per_sample["energy_j"], dtype=float) / scenario.sample_time
    return out


# ---------------------------------------------------------------------------------------------------
# reading a run folder back (trajectory.csv, run.json)

# per-variant columns of trajectory.csv (write_trajectory_csv); solve_time_us is optional
PER_VARIANT = ("z", "v", "y", "u", "active", "ok", "iterations", "status")
OPTIONAL_PER_VARIANT = ("solve_time_us", "power_w")
_FLOAT = ("z", "v", "y", "u", "solve_time_us", "power_w")
_BOOL = ("active", "ok")


def _parse_float(text: str) -> float:
    return math.nan if text == "" else float(text)


def _parse_bool(text: str) -> bool:
    if text == "true":
        return True
    if text == "false":
        return False
    raise ValueError(f"not true/false: {text!r}")


def read_csv_table(path, what: str, expected: str = "") -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header and the rows (each with its line number) of a CSV file this tool wrote, read whole.

    A file that is not what the tool writes is a RunFolderError naming the file and the line: not
    UTF-8 text, not CSV, empty (`expected` says what its header would be), a last line cut short
    (the tool ends every line, so a file that does not end with one was torn: copied or written part
    way), or a row whose cells are not as many as the header's. `what` names the file's kind."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RunFolderError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise RunFolderError(f"{path}, line {line}: not UTF-8 text, so not a {what} this tool wrote") from None
    if not text:
        raise RunFolderError(
            f"{path}: empty file, not a {what}{f' (expected a header {expected})' if expected else ''}"
        )
    if not text.endswith("\n"):
        raise RunFolderError(
            f"{path}, line {text.count(chr(10)) + 1}: cut short (the file ends inside the line): not a whole "
            f"{what}; write it again"
        )
    reader = csv.reader(io.StringIO(text, newline=""))
    rows: list[tuple[int, list[str]]] = []
    try:
        for row in reader:
            rows.append((reader.line_num, row))
    except csv.Error as exc:
        raise RunFolderError(f"{path}, line {reader.line_num}: not a {what} this tool wrote ({exc})") from None
    (_, header), body = rows[0], rows[1:]
    for lineno, row in body:
        if len(row) != len(header):
            raise RunFolderError(f"{path}, line {lineno}: {len(row)} cells, the header has {len(header)}")
    return header, body


def read_trajectory_csv(path) -> tuple[np.ndarray, np.ndarray, dict[str, dict[str, np.ndarray]]]:
    """Read a trajectory.csv written by `mpc-depth run`.

    Returns (t, r, variants) with variants {name: {"z", "v", "y", "u": float arrays, "active", "ok": bool
    arrays, "iterations": int array, "status": str array, and "solve_time_us" when the file has it}},
    in the file's column order. A file that is not a trajectory file (`read_csv_table`), one without
    samples, a cell that does not parse or times that are not finite and increasing raise
    RunFolderError (a ValueError) naming the file and the line.
    """
    path = Path(path)
    header, numbered = read_csv_table(path, "trajectory file", "t,r,z_NAME,...")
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
    if not numbered:
        raise RunFolderError(f"{path}, line 2: no samples: the file ends after its header")
    body = [row for _, row in numbered]
    lines = [lineno for lineno, _ in numbered]

    def column(name: str, parse) -> list:
        i = index[name]
        out = []
        for lineno, row in zip(lines, body):
            try:
                out.append(parse(row[i]))
            except ValueError as exc:
                raise RunFolderError(f"{path}, line {lineno}, column {name}: {exc}") from None
        return out

    def time(text: str) -> float:
        value = float(text)
        if not math.isfinite(value):
            raise ValueError(f"a time must be a finite number, not {text!r}")
        return value

    t = np.array(column("t", time), dtype=float)
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        k = int(back[0]) + 1
        raise RunFolderError(
            f"{path}, line {lines[k]}, column t: the times must increase; {float(t[k])!r} follows {float(t[k - 1])!r}"
        )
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
    from mpc_depth.analysis.margins import scenario_margins
    from mpc_depth.output.columns import reference
    from mpc_depth.vehicle.thruster import thruster_metadata

    out_dir = Path(out_dir)
    write_rows_csv(out_dir / METRICS_CSV, result.rows, timing=timing)
    write_trajectory_csv(out_dir / TRAJECTORY_CSV, result.trajectories, timing=timing, power=sample_power(result))
    write_json(
        out_dir / RUN_JSON,
        {
            "scenario": result.scenario.to_dict(),
            "source": source,
            "overrides": list(overrides),
            "seed": result.seed,
            "metrics": result.rows,
            # the unconstrained loop's margins per variant (analysis.margins; units in columns margins.csv)
            "margins": scenario_margins(result.scenario),
            "columns": {f: reference(f) for f in (METRICS_CSV, TRAJECTORY_CSV)},
            **thruster_metadata(result.scenario),  # a table map's convex envelope and its largest gap
            **provenance(),
        },
    )


# ---------------------------------------------------------------------------------------------------
# output folders and their locks

LOCK_NAME = ".mpc-depth.lock"  # in every output folder: held (flock) by the command writing into it


@dataclasses.dataclass
class _Lock:
    fd: int  # open on the folder's lock file, flock'ed
    folder: str  # the folder's absolute path when locked
    shown: str  # the folder as the caller named it, for messages
    lock_file: tuple[int, int]  # (device, inode) of the lock file


# this process's locks, by the folder's (device, inode): not its path, so a folder removed and made
# again is another folder; released by `release_output_dir`, at the end of an `output_scope`, or
# when the process exits (or is killed)
_HELD: dict[tuple[int, int], _Lock] = {}


class _Scope:
    """The locks taken and the folders made inside one `output_scope`."""

    def __init__(self) -> None:
        self.locks: list[tuple[int, int]] = []
        self.made: list[Path] = []

    def close(self, failed: bool) -> None:
        if failed:  # a folder this call made and left empty is removed again (parents too)
            for folder in reversed(self.made):
                _remove_if_empty(folder)
        for key in self.locks:
            _drop(key)


_SCOPE: contextvars.ContextVar[_Scope | None] = contextvars.ContextVar("mpc_depth_output_scope", default=None)


@contextlib.contextmanager
def output_scope() -> Iterator[None]:
    """Every output folder locked inside the block (`prepare_output_dir`, `new_output_dir`,
    `lock_output_dir`) is released when the block ends; when it ends in an exception, a folder
    created inside it that holds nothing (but its lock file) is removed again. Scopes nest: each
    releases what it locked (a lock held already when a scope begins stays with its holder).
    Outside any scope a lock lasts as long as the process: a command's."""
    scope = _Scope()
    token = _SCOPE.set(scope)
    failed = True
    try:
        yield
        failed = False
    finally:
        _SCOPE.reset(token)
        scope.close(failed)


_P = typing.ParamSpec("_P")
_R = typing.TypeVar("_R")


def releases_outputs(func: typing.Callable[_P, _R]) -> typing.Callable[_P, _R]:
    """`func` run inside an `output_scope`: the output folders it locks are released when it returns
    or raises (the decorator of the library's entry points)."""

    @functools.wraps(func)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with output_scope():
            return func(*args, **kwargs)

    return wrapper


def _note_made(folder: Path) -> None:
    scope = _SCOPE.get()
    if scope is not None:
        scope.made.append(folder)


def _drop(key: tuple[int, int]) -> None:
    lock = _HELD.pop(key, None)
    if lock is not None:
        try:
            os.close(lock.fd)  # closing the file releases its flock
        except OSError:
            pass


def _forget_gone() -> None:
    """Drop the locks whose lock file is gone (its folder removed, say): they lock nothing any more."""
    for key, lock in list(_HELD.items()):
        try:
            gone = os.fstat(lock.fd).st_nlink == 0
        except OSError:
            gone = True
        if gone:
            _drop(key)


def _remove_if_empty(folder: Path) -> None:
    """Remove a folder that holds nothing, or nothing but the lock file this process holds."""
    try:
        names = os.listdir(folder)
        if names == [LOCK_NAME]:
            key = _identity(os.stat(folder))
            lock = _HELD.get(key)
            if lock is None or _identity(os.lstat(folder / LOCK_NAME)) != lock.lock_file:
                return  # another command's lock
            os.unlink(folder / LOCK_NAME)
            _drop(key)
        elif names:
            return
        os.rmdir(folder)
    except OSError:
        pass


def release_output_dir(path) -> None:
    """Give up this process's lock on the folder `path`, if it holds it (the lock file stays, as a
    command leaves it; the next command takes it)."""
    try:
        _drop(_identity(os.stat(path)))
    except OSError:  # the folder is gone: so is what its lock locked
        pass
    _forget_gone()


def _open_lock(folder: Path) -> int:
    """The folder's lock file opened for reading and writing (created when missing): never through a
    link, and only a regular file of one name (it is truncated)."""
    path = folder / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NONBLOCK | _NOFOLLOW | _CLOEXEC, 0o666)
    except OSError as exc:
        if os.path.islink(path):
            raise link_refusal(path) from None
        raise OutputError(f"cannot write into the output folder {folder}: {exc.strerror or exc}") from None
    st = os.fstat(fd)
    problem = (
        "is not a regular file"
        if not stat.S_ISREG(st.st_mode)
        else "has other names (hard links), so it is not the folder's own"
        if st.st_nlink > 1
        else None
    )
    if problem:
        os.close(fd)
        raise OutputError(f"{path} {problem}; mpc-depth does not overwrite it: remove it, or choose another folder")
    return fd


def lock_output_dir(path: Path) -> None:
    """Hold the folder's lock, so that no second command writes into it at the same time (a second
    one is refused, naming the first): until `release_output_dir`, the end of the `output_scope`
    it is taken in, or the end of the process. Re-entrant in one process (by the folder's identity:
    a folder removed and made again is locked anew)."""
    import fcntl

    path = Path(path)
    _forget_gone()
    check_output_path(path)
    try:
        key = _identity(os.stat(path))
    except OSError as exc:
        raise OutputError(f"cannot write into the output folder {path}: {exc.strerror or exc}") from None
    held = _HELD.get(key)
    if held is not None:
        try:
            same = _identity(os.lstat(path / LOCK_NAME)) == held.lock_file
        except OSError:
            same = False
        if same:
            return
        _drop(key)  # its lock file was replaced: that lock locks nothing any more
    for _ in range(100):
        fd = _open_lock(path)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            who = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "another process"
            os.close(fd)
            raise OutputBusyError(
                f"output folder {path} is in use by another mpc-depth command ({who}); wait for it "
                "to finish, or give another --out"
            ) from None
        except OSError as exc:
            os.close(fd)
            raise OutputError(f"cannot lock the output folder {path}: {exc.strerror or exc}") from None
        mine = _identity(os.fstat(fd))
        try:
            current = _identity(os.lstat(path / LOCK_NAME))
        except OSError:
            current = None
        if current == mine:  # else the file was removed (a folder cleaned up) between open and lock: again
            break
        os.close(fd)
    else:
        raise OutputError(f"cannot lock the output folder {path}: its lock file keeps changing")
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()}\n".encode(), 0)
    except OSError as exc:
        os.close(fd)
        raise OutputError(f"cannot write into the output folder {path}: {exc.strerror or exc}") from None
    _HELD[key] = _Lock(fd, os.path.abspath(path), str(path), mine)
    scope = _SCOPE.get()
    if scope is not None:
        scope.locks.append(key)


def _contents(path: Path) -> list[Path]:
    return [p for p in path.iterdir() if p.name != LOCK_NAME]


def prepare_output_dir(path: Path, force: bool, stale: Sequence[str] = ()) -> Path:
    """Create the output folder and hold its lock; refuse an existing non-empty one unless `force`
    (then the files named in `stale`, which this command writes, are removed first, so none is
    left from before: a link among them is removed, never followed). Below a folder this process
    holds already (a study's folder per part), no part of the path may be a symbolic link."""
    path = Path(path)
    try:
        check_output_path(path)
        if os.path.lexists(path) and not path.is_dir():
            if path.is_symlink() and not path.exists():
                raise OutputError(
                    f"output folder {path} is a symbolic link to {os.readlink(path)}, which does not exist; "
                    "give --out a folder"
                )
            raise OutputExistsError(f"output folder {path} is a file; give --out a folder")
        had_lock = os.path.lexists(path / LOCK_NAME)
        make_dirs(path)
        lock_output_dir(path)
        if _contents(path) and not force:
            if not had_lock:  # leave the user's folder as it was
                os.unlink(path / LOCK_NAME)
                release_output_dir(path)
            raise OutputExistsError(
                f"output folder {path} exists already; pass --force to write into it, or --out another"
            )
        for name in stale:
            try:
                os.unlink(path / name)
            except FileNotFoundError:
                pass
            except OSError:
                if (path / name).is_dir() and not (path / name).is_symlink():
                    raise OutputExistsError(
                        f"{path / name} is a folder, where this command writes a file; move it, or --out another"
                    ) from None
                raise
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
            make_dirs(path.parent)
            path.mkdir()
        except OSError as exc:
            if isinstance(exc, MpcDepthError):
                raise
            if isinstance(exc, FileExistsError):
                continue
            raise OutputError(f"cannot create the output folder {path}: {exc.strerror or exc}") from None
        _note_made(path)
        lock_output_dir(path)
        return path
    raise OutputError(f"no free output folder beside {base}")


def output_dir(out: Path | None, default: Path, force: bool, stale: Sequence[str] = ()) -> Path:
    """--out if given (checked as prepare_output_dir does), else a new folder at `default`."""
    return prepare_output_dir(out, force, stale) if out is not None else new_output_dir(default)
