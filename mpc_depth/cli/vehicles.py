"""`mpc-depth vehicles [NAME]`: the shipped vehicle and thruster presets, their numbers and their sources."""

from __future__ import annotations

import difflib
import json
from typing import Annotated

import typer
from rich.table import Table

from mpc_depth import api
from mpc_depth.cli import app, out_console
from mpc_depth.cli.examples import epilog
from mpc_depth.errors import UnknownPresetError


@app.command(epilog=epilog("vehicles"))
def vehicles(
    name: Annotated[
        str | None, typer.Argument(metavar="[NAME]", help="One preset to show in full: a vehicle or a thruster.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the data as JSON instead of a table.")] = False,
    thrusters: Annotated[
        bool, typer.Option("--thrusters", help="List only the thruster presets (with --json: their rows).")
    ] = False,
) -> None:
    """List the vehicle presets (plant: {preset: NAME} in a scenario) and the thruster presets (power: {thruster: {preset: NAME, count: N}}), or show one in full.

    A vehicle in full: its plant fields, the published figures it reproduces, suggested settings, notes, source and design model. A thruster in full: its limits, dead band, power at 10 N each way, the power law that fits its table, the convex envelope's largest gap (what the electrical cost prices under the data) and its points. Each preset cites where its numbers come from; configs/vehicles/ (mpc-depth init) runs the paper's step and sine on each. --json without NAME prints the vehicle rows (with --thrusters, the thruster rows).
    """
    if name is None:
        if as_json:
            out_console.print_json(json.dumps(api.thrusters() if thrusters else api.vehicles()))
            return
        if not thrusters:
            table = Table(title="vehicle presets (plant: {preset: NAME}; mpc-depth vehicles NAME for one in full)")
            for col in ("name", "kind", "input", "numbers", "source"):
                table.add_column(col, overflow="fold")
            for r in api.vehicles():
                table.add_row(r["name"], r["kind"], r["input"], r["key_numbers"], r["citation"].split(",")[0] + " …")
            out_console.print(table)
        _thruster_table(api.thrusters())
        return
    if name in {r["name"] for r in api.thrusters()}:
        thruster = api.thruster(name)
        if as_json:
            out_console.print_json(json.dumps(thruster))
        else:
            _show_thruster(thruster)
        return
    try:
        data = api.vehicle(name)
    except UnknownPresetError as error:  # say the thruster presets too: NAME may be either
        names = [r["name"] for r in api.thrusters()]
        close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise UnknownPresetError(f"{error.args[0]}; the thruster presets are: {', '.join(names)}{hint}") from None
    if as_json:
        data["design_model"]["eigenvalues"] = [[v.real, v.imag] for v in data["design_model"]["eigenvalues"]]
        out_console.print_json(json.dumps(data))
        return
    _show(data)


def _thruster_table(rows: list[dict]) -> None:
    table = Table(
        title="thruster presets, per thruster (power: {thruster: {preset: NAME, count: N}}; mpc-depth vehicles NAME)"
    )
    for col in ("name", "max fwd / rev (N)", "at 10 N fwd / rev (W)", "fit c fwd / rev (W/N^1.5)", "dead band (N)"):
        table.add_column(col, overflow="fold")
    for r in rows:
        fit = r["power_law_fit"]
        table.add_row(
            r["name"],
            f"{r['max_forward']:.2f} / {r['max_reverse']:.2f}",
            f"{r['power_10n_forward_w']:.1f} / {r['power_10n_reverse_w']:.1f}",
            f"{fit['c_forward']:.3f} / {fit['c_reverse']:.3f}",
            f"{r['deadband']:.3g}",
        )
    out_console.print(table)


def _show_thruster(d: dict) -> None:
    p = out_console.print
    fit = d["power_law_fit"]
    p(
        f"[bold]{d['name']}[/bold]: {d['title']} (thruster preset; power: {{thruster: {{preset: {d['name']}, count: N}}}})",
        highlight=False,
    )
    p(f"source: {d['citation']}", highlight=False, soft_wrap=True)
    p("per thruster (a scenario's count shares the heave thrust equally):", highlight=False)
    p(f"  forward: up to {d['max_forward']:.2f} N at {d['power_max_forward_w']:.1f} W", highlight=False)
    p(f"  reverse: up to {d['max_reverse']:.2f} N at {d['power_max_reverse_w']:.1f} W", highlight=False)
    p(f"  at 10 N: {d['power_10n_forward_w']:.2f} W forward, {d['power_10n_reverse_w']:.2f} W reverse", highlight=False)
    p(f"  dead band: {d['deadband']:.4g} N (no thrust below it)", highlight=False)
    p(
        f"  power law through the table (least squares, P = c·|T|^{fit['exponent']:g}): c_forward {fit['c_forward']:.4f}, "
        f"c_reverse {fit['c_reverse']:.4f} W/N^{fit['exponent']:g} (RMS residual {100 * fit['rms_share_forward']:.1f} % "
        f"and {100 * fit['rms_share_reverse']:.1f} % of the RMS power)",
        highlight=False,
        soft_wrap=True,
    )
    p(
        f"  convex envelope (the electrical cost): {d['envelope_segments']} segments, largest gap "
        f"{d['envelope_gap_w']:.3g} W ({100 * d['envelope_gap_share']:.2f} % of the largest power) at {d['envelope_gap_at_n']:.3g} N",
        highlight=False,
    )
    p(f"  {d['points']} points in the table (forward and reverse; (0, 0) implied); --json prints them", highlight=False)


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
