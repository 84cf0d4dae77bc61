"""`mpc-depth init DIR`: copy the shipped configs (paper, sweeps, examples) into a folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mpc_depth import api
from mpc_depth.cli import app, err_console
from mpc_depth.cli.examples import epilog


@app.command(epilog=epilog("init"))
def init(
    directory: Annotated[
        Path, typer.Argument(metavar="DIR", help="Folder to copy the configs into (created if needed).")
    ],
    force: Annotated[bool, typer.Option("--force", help="Overwrite config files that exist already in DIR.")] = False,
) -> None:
    """Copy the shipped configs into DIR: DIR/paper (the paper's step, sine, triangle), DIR/sweeps and DIR/examples.

    Start your own scenario from a copy: mpc-depth init configs, then mpc-depth run configs/paper/step.yaml. Files that exist already are left alone (exit 2) unless --force is given.
    """
    written = api.init_configs(directory, force=force)
    groups = sorted({p.relative_to(directory).parts[0] for p in written})
    err_console.print(
        f"wrote {len(written)} files into {directory}/ ({', '.join(g + '/' for g in groups)}); "
        f"try: mpc-depth run {directory / 'paper' / 'step.yaml'}",
        highlight=False,
        markup=False,
        soft_wrap=True,
    )
