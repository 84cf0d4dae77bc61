"""From the fourth hostile pass's doubtful cases, each with a case that failed before its fix.

A thruster table whose power falls as its thrust rises (columns reversed, a typing slip) is refused
beyond the few tenths of a percent the bollard data's last points dip by; the library's `out` of a
type that is no folder (a number, a flag, a function giving one) is a TypeError naming `out` before
anything runs. (A "compiler" that writes no library is in test_export.py; a lag far longer than the
sample in test_thrusters.py.)"""

from __future__ import annotations

import pytest
from conftest import ROOT

import mpc_depth
from mpc_depth.config import load_scenario
from mpc_depth.config.thruster import POWER_FALL, preset_info, preset_names
from mpc_depth.errors import ScenarioError

STEP = ROOT / "configs" / "paper" / "step.yaml"
BOX = ["controller.u_max=3", "controller.u_min=-2"]  # within the tables below


def table(forward: str, reverse: str = "[[1, 5], [2, 20]]") -> list[str]:
    return [f"power.thruster={{model: table, forward: {forward}, reverse: {reverse}}}", *BOX]


@pytest.mark.parametrize(
    "forward, reverse, side, falls",
    [
        ("[[1, 50], [2, 30], [3, 10]]", "[[1, 5], [2, 20]]", "forward", "from 50 W at 1 N to 30 W at 2 N"),
        ("[[1, 5], [2, 20], [3, 30]]", "[[1, 40], [2, 2]]", "reverse", "from 40 W at 1 N to 2 W at 2 N"),
        # a slow fall: each step under the noise allowance, the whole fall past it
        ("[[1, 100], [2, 97], [3, 94]]", "[[1, 5], [2, 20]]", "forward", "from 100 W at 1 N to 94 W at 3 N"),
    ],
)
def test_a_table_whose_power_falls_as_thrust_rises_is_refused(forward, reverse, side, falls):
    with pytest.raises(ScenarioError) as caught:
        load_scenario(STEP, table(forward, reverse))
    text = str(caught.value)
    assert f"power.thruster.{side}" in text and f"power falls {falls}" in text, text
    assert "rises with its thrust" in text


def test_a_fall_within_measurement_noise_is_kept_as_measured():
    """A dip of 4 % of the side's largest power is kept (the bollard tables' last points dip by
    0.2 %); every shipped preset loads."""
    dip = 100 * (1 - 0.8 * POWER_FALL)
    sc = load_scenario(STEP, table(f"[[1, 50], [2, 100], [3, {dip}]]"))
    assert sc.power.thruster.forward[-1] == (3.0, dip)
    for name in preset_names():
        info = preset_info(name)
        assert load_scenario(STEP, [f"power.thruster={{preset: {name}}}", "controller.u_min=-16"]).power.thruster, info


@pytest.mark.parametrize(
    "out, named",
    [(5, "out: "), (True, "out: "), (3.5, "out: "), (lambda name: 7, "out('paper-step")],
)
@pytest.mark.parametrize("call", ["run", "sweep", "export"])
def test_an_out_that_is_no_folder_is_a_type_error_naming_out(tmp_path, monkeypatch, out, named, call):
    monkeypatch.chdir(tmp_path)
    kwargs = {"grid": {"controller.beta": [0.0, 1e-4]}} if call == "sweep" else {}
    with pytest.raises(TypeError) as caught:
        getattr(mpc_depth, call)(STEP, out=out, **kwargs)
    text = str(caught.value)
    assert text.startswith(named) and "expected a folder's path (str or os.PathLike)" in text, text
    assert type(out(None) if callable(out) else out).__name__ in text
    assert list(tmp_path.iterdir()) == []  # nothing written, no folder named "5" or "True"
