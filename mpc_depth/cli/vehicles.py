"""`mpc-depth vehicles [NAME]`: the shipped vehicle presets, their numbers and their sources."""

from __future__ import annotations

import json
from typing import Annotated

import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.cli import app, out_console
from mpc_depth.cli.examples import epilog


@app.command(epilog=epilog("vehicles"))
def vehicles(
    name: Annotated[str | None, typer.Argument(metavar="[NAME]", help="One preset to show in full.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the data as JSON instead of a table.")] = False,
) -> None:
    """List the vehicle presets (plant: {preset: NAME} in a scenario), or show one in full: its plant fields, the published figures it reproduces, suggested settings, notes, source and design model.

    Each preset cites where its numbers come from; configs/vehicles/ (mpc-depth init) runs the paper's step and sine on each.
    """
    if name is None:
        rows = api.vehicles()
        if as_json:
            out_console.print_json(json.dumps(rows))
            return
        table = Table(title="vehicle presets (plant: {preset: NAME}; mpc-depth vehicles NAME for one in full)")
        for col in ("name", "kind", "input", "numbers", "source"):
            table.add_column(col, overflow="fold")
        for r in rows:
            table.add_row(r["name"], r["kind"], r["input"], r["key_numbers"], r["citation"].split(",")[0] + " …")
        out_console.print(table)
        return
    data = api.vehicle(name)
    if as_json:
        data["design_model"]["eigenvalues"] = [[v.real, v.imag] for v in data["design_model"]["eigenvalues"]]
        out_console.print_json(json.dumps(data))
        return
    _show(data)


def _show(d: dict) -> None:
    p = out_console.print
    p(f"[bold]{d['name']}[/bold]: {d['title']}", highlight=False)
    p(f"source: {d['citation']}", highlight=False, soft_wrap=True)
    p(f"operating point: {d['operating_point']}", highlight=False)
    p("plant: " + ", ".join(f"{k}: {v}" for k, v in d["plant"].items() if k not in ("a", "b", "c")), highlight=False)
    m = d["design_model"]
    p(f"design model at Tc = {m['sample_time']:g} s, states {', '.join(m['states'])}:", highlight=False)
    for row, b in zip(m["A"], m["B"]):
        p("  A " + " ".join(f"{v:11.6f}" for v in row) + f"   B {b:11.6g}", highlight=False)
    p("  C " + " ".join(f"{v:11.6f}" for v in m["C"]), highlight=False)
    p("  eigenvalues of A: " + ", ".join(f"{v:.6g}" for v in m["eigenvalues"]), highlight=False)
    p("published figures: " + ", ".join(f"{k} {v}" for k, v in d["figures"].items()), highlight=False)
    p("suggested: " + ", ".join(f"{k} {v:g}" for k, v in d["suggested"].items()), highlight=False)
    for note in d["notes"]:
        p(f"  - {note}", highlight=False, soft_wrap=True)
