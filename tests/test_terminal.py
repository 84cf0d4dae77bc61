"""Terminal text: every command's --help is clean, usage errors look like the tool's own, plurals."""

import os
import re
import subprocess

import pytest
from conftest import PAPER
from test_cli import ENTRY, cli


def commands() -> list[str]:
    import typer.main

    from mpc_depth.cli import app

    return sorted(typer.main.get_command(app).commands)


RENDER = """
import contextlib, io, json, sys
from mpc_depth.cli import main
out = {}
for name in json.loads(sys.argv[1]):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        try:
            main(([name] if name else []) + ["--help"])
        except SystemExit as exc:
            assert not exc.code, (name, exc.code)
    out[name] = buf.getvalue()
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def helps() -> dict[str, str]:
    """Every command's --help, rendered in one process at 100 columns, as the entry point renders it."""
    import json
    import sys

    env = {**os.environ, "COLUMNS": "100", "TERM": "dumb"}
    names = [""] + commands()
    res = subprocess.run(
        [sys.executable, "-c", RENDER, json.dumps(names)], capture_output=True, text=True, env=env, timeout=120
    )
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def emoji_in(text: str) -> list[str]:
    from rich._emoji_codes import EMOJI

    emoji = set(EMOJI.values())
    found = [ch for ch in text if ch in emoji or 0x1F000 <= ord(ch) <= 0x1FAFF or 0x2600 <= ord(ch) <= 0x27BF]
    return found


TYPE_PLACEHOLDER = re.compile(r"<(bool|int|float|str|text|path|file|dir|directory|integer|list\[[^>]*\]|[a-z]+ range)>")
BRACED_METAVAR = re.compile(r"\{[A-Z][A-Z_]*\}")


def test_every_command_is_listed(helps):
    names = commands()
    for expected in (
        "run",
        "sweep",
        "plot",
        "init",
        "reproduce",
        "stability",
        "tune",
        "compare-solvers",
        "validate",
        "solvers",
    ):
        assert expected in names
    assert all(name in helps[""] for name in names)


def test_help_through_the_entry_point_is_the_same(helps):
    env = {**os.environ, "COLUMNS": "100", "TERM": "dumb"}
    res = subprocess.run([ENTRY, "sweep", "--help"], capture_output=True, text=True, env=env, timeout=60)
    assert res.returncode == 0 and res.stdout == helps["sweep"]


@pytest.mark.parametrize("command", [""] + commands(), ids=lambda c: c or "mpc-depth")
def test_help_has_no_emoji_type_placeholders_or_braces(helps, command):
    text = helps[command]
    assert text.strip(), command
    assert not emoji_in(text), (emoji_in(text), text)
    assert not TYPE_PLACEHOLDER.findall(text), text
    assert not BRACED_METAVAR.findall(text), text


def test_metavars_are_capitals(helps):
    text = helps["sweep"]
    for option, metavar in (
        ("--out", "DIR"),
        ("--seeds", "N"),
        ("--workers", "N"),
        ("--grid", "FIELD=VALUES"),
        ("--scheduler", "ADDRESS"),
    ):
        assert re.search(rf"{option}\b.*\b{re.escape(metavar)}\b", text), option
    assert "log:START:STOP:COUNT" in text
    assert "Usage: mpc-depth sweep [OPTIONS] SWEEP" in text


@pytest.mark.parametrize(
    "args,message",
    [
        (["run"], "error: missing argument 'SCENARIO'"),
        (
            ["sweep", PAPER / "step.yaml", "--grid", "controller.beta=0,1", "--workers", "0"],
            "error: --workers: must be >= 1",
        ),
        (["run", PAPER / "step.yaml", "--seed", "-1"], "error: --seed: "),
        (["run", PAPER / "step.yaml", "--nosuch"], "error: no such option: --nosuch"),
        (["nosuchcommand"], "error: no such command 'nosuchcommand'"),
        (["run", "missing.yaml"], "error: missing.yaml"),
    ],
)
def test_one_error_style(tmp_path, args, message):
    res = cli(*args, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert res.stderr.startswith(message), res.stderr
    assert "Error:" not in res.stderr and "Traceback" not in res.stderr and "╭" not in res.stderr


def test_usage_errors_name_the_help(tmp_path):
    res = cli("run", cwd=tmp_path)
    assert "usage: mpc-depth run [OPTIONS] SCENARIO  (see mpc-depth run --help)" in res.stderr


def test_plurals_in_the_sweep_lines(tmp_path):
    res = cli(
        "sweep",
        PAPER / "step.yaml",
        "--grid",
        "controller.beta=0",
        "--out",
        tmp_path / "one",
        "--no-plot",
        "--workers",
        "1",
    )
    assert res.returncode == 0, res.stderr
    out, err = " ".join(res.stdout.split()), " ".join(res.stderr.split())  # as one line, whatever the width
    assert "1 cell × 1 seed = 1 run (1 worker)" in err
    assert "1 row (1 ok; path: 1 batch, 0 single)" in out and "(mean over 1 seed)" in out
    assert "(s)" not in err + out and " 1 seeds" not in out


def test_steady_eta_uses_the_mean_rate():
    from rich.progress import Progress

    from mpc_depth.cli.progress import SteadyETA

    progress = Progress()
    task_id = progress.add_task("x", total=100, resumed=20, completed=20)
    task = progress.tasks[0]
    assert str(SteadyETA().render(task)) == "ETA -:--:--"
    task.start_time = task.get_time() - 30.0  # 30 s in, 30 new rows done: 50 left at 1 row/s
    progress.update(task_id, completed=50)
    assert str(SteadyETA().render(task)) == "ETA 0:00:50"
