"""Every command's --help ends with Examples a user can paste: each one parses against the
command's own options (an example naming a retired option fails here), and -h is --help."""

from __future__ import annotations

import shlex

import pytest
import typer.main

from mpc_depth.cli import app
from mpc_depth.cli.examples import EXAMPLES

COMMAND = typer.main.get_command(app)


def test_every_command_has_examples():
    assert set(COMMAND.commands) == set(EXAMPLES)


@pytest.mark.parametrize("name, line", [(n, line) for n, lines in EXAMPLES.items() for line, _ in lines])
def test_an_example_parses_against_its_command(name, line):
    words = shlex.split(line)
    assert words[:2] == ["mpc-depth", name]
    command = COMMAND.commands[name]
    with command.make_context(name, words[2:]) as ctx:  # raises a UsageError for an unknown option
        assert ctx.params is not None


@pytest.mark.parametrize("args", [["-h"], ["run", "-h"], ["sweep", "-h"]])
def test_dash_h_is_help(args, capsys):
    with pytest.raises(SystemExit) as done:
        from mpc_depth.cli import main

        main(args)
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert "Usage" in out and ("Examples" in out or args == ["-h"])
