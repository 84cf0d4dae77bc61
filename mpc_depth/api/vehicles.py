"""The vehicle and thruster presets as data: what `mpc-depth vehicles` lists and shows.

>>> import mpc_depth
>>> [row["name"] for row in mpc_depth.vehicles()]
['bluerov2-heavy', 'dsrv', 'paper-auv']
>>> mpc_depth.vehicle("bluerov2-heavy")["plant"]["added_mass"]
18.68
>>> [row["name"] for row in mpc_depth.thrusters()]
['t200-12v', 't200-16v', 't200-20v']
>>> round(mpc_depth.thruster("t200-16v")["max_forward"], 2)
51.48
"""

from __future__ import annotations

from typing import Any


def vehicles() -> list[dict[str, Any]]:
    """One row per shipped vehicle preset: name, title, kind, input, key numbers, the suggested
    u_max and sample_time, operating point and citation (use one as `plant: {preset: NAME}`)."""
    from mpc_depth.config import presets

    return presets.table()


def preset_name(name: object, what: str) -> str:
    """`name` as a preset's name; a TypeError naming the argument for anything but text (None was
    looked up as the preset 'None')."""
    if not isinstance(name, str):
        raise TypeError(f"name: expected a {what} preset's name (text); found {type(name).__name__} {name!r}")
    return name


def vehicle(name: str) -> dict[str, Any]:
    """One preset in full: its `plant:` fields, the published figures it reproduces, the suggested
    controller settings, its notes and citation, and its design model at the suggested sample
    time (A, B, C, the state names and the eigenvalues of A). An unknown name raises
    UnknownPresetError (exit 2) with a did-you-mean."""
    import numpy as np

    from mpc_depth.config import presets, scenario_from_dict
    from mpc_depth.vehicle.build import design_from_scenario

    preset = presets.get(preset_name(name, "vehicle"))
    ts = float(preset.suggested["sample_time"])
    scenario = scenario_from_dict(
        {
            "name": name,
            "duration": 10 * ts,
            "sample_time": ts,
            "plant": {"preset": name},
            "reference": {"kind": "step", "levels": [[0.0, 0.0]]},
        },
        source=f"<preset {name}>",
    )
    model = design_from_scenario(scenario)
    return {
        "name": preset.name,
        "title": preset.title,
        "plant": scenario.plant.model_dump(mode="json"),
        "figures": dict(preset.figures),
        "suggested": dict(preset.suggested),
        "operating_point": preset.operating_point,
        "notes": list(preset.notes),
        "citation": preset.citation,
        "design_model": {
            "sample_time": ts,
            "states": list(model.states),
            "A": model.A.tolist(),
            "B": model.B.ravel().tolist(),
            "C": model.C.ravel().tolist(),
            "eigenvalues": [complex(v) for v in np.linalg.eigvals(model.A)],
        },
    }


def thrusters() -> list[dict[str, Any]]:
    """One row per shipped thruster preset (`power: {thruster: {preset: NAME, count: N}}`), per
    thruster: name, title, the largest forward and reverse thrust (N) and the power there (W), the
    dead band (N), the power at 10 N each way (W), the least-squares power law through the table
    (`power_law_fit`: c_forward, c_reverse in W/N^1.5, with their RMS residual shares), the convex
    envelope's largest gap (what the electrical cost prices under the data) and the citation."""
    from mpc_depth.config import thruster as spec

    return [_thruster_row(name, spec.preset_info(name), spec.citation()) for name in spec.preset_names()]


def thruster(name: str) -> dict[str, Any]:
    """One thruster preset in full: `thrusters()`'s row and the table's points (`forward`, `reverse`:
    [thrust N, power W] per thruster, as the table lists them; (0, 0) is implied). An unknown name
    raises UnknownPresetError (exit 2) with the names and a did-you-mean."""
    from mpc_depth.config import thruster as spec

    if preset_name(name, "thruster") not in spec.preset_names():
        from mpc_depth.config.messages import did_you_mean
        from mpc_depth.errors import UnknownPresetError

        names = spec.preset_names()
        raise UnknownPresetError(
            f"unknown thruster preset {name!r}; the thruster presets are: {', '.join(names)}{did_you_mean(name, names)}"
        )
    info = spec.preset_info(name)
    return {**_thruster_row(name, info, spec.citation()), "forward": info["forward"], "reverse": info["reverse"]}


def _thruster_row(name: str, info: dict, citation: str) -> dict[str, Any]:
    import numpy as np

    from mpc_depth.vehicle.thruster import ThrusterMap, with_origin

    forward, reverse = with_origin(info["forward"]), with_origin(info["reverse"])
    tmap = ThrusterMap(model="table", forward=forward, reverse=reverse, deadband=float(info["deadband"]))
    top_f, top_r = int(np.argmax(forward[:, 0])), int(np.argmax(reverse[:, 0]))
    return {
        "name": name,
        "title": info["title"],
        "max_forward": float(forward[top_f, 0]),
        "power_max_forward_w": float(forward[top_f, 1]),
        "max_reverse": float(reverse[top_r, 0]),
        "power_max_reverse_w": float(reverse[top_r, 1]),
        "deadband": float(info["deadband"]),
        "power_10n_forward_w": float(tmap.power(10.0)),
        "power_10n_reverse_w": float(tmap.power(-10.0)),
        "points": int(len(info["forward"]) + len(info["reverse"])),
        "power_law_fit": tmap.power_law_fit(),
        **tmap.envelope_gap(),
        "citation": citation,
    }
