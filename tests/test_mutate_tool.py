"""tools/mutate.py cannot shrink unseen: a hand-written mutant whose snippet is gone from its module
(or occurs twice), an equivalence reason for no mutant, or a rule for generated mutants that names
no line of today's code is a failure of the tool, which then runs no mutant and exits 1."""

from __future__ import annotations

import importlib.util
import sys

import pytest
from conftest import ROOT


@pytest.fixture
def mutate(monkeypatch):
    spec = importlib.util.spec_from_file_location("mutate_tool", ROOT / "tools" / "mutate.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "mutate_tool", module)  # its dataclass looks its module up
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "run_tests", lambda *a: pytest.fail("a mutant ran"))
    monkeypatch.setattr(module, "apply", lambda *a: pytest.fail("a mutant was applied"))
    return module


def test_a_live_mutant_is_not_stale(mutate, monkeypatch):
    live = mutate.m(
        "qp", "return -_cho_solve(self._chol,", "return _cho_solve(self._chol,", "closed form without the minus"
    )
    monkeypatch.setattr(mutate, "MUTANTS", [live])
    monkeypatch.setattr(mutate, "EQUIVALENT", {})
    monkeypatch.setattr(mutate, "AUTO_EQUIVALENT_RULES", [("H = 0.5 * (H + H.T)", "+ -> -", "made up")])
    # the rule's line is gone from today's qp.py: that alone is reported
    assert mutate.stale() == [
        "stale: AUTO_EQUIVALENT_RULES: 'H = 0.5 * (H + H.T)' [+ -> -] is on no line of "
        + ", ".join(mutate.AUTO_MODULES)
    ]


@pytest.mark.parametrize(
    "old, verdict",
    [
        ("N_STATE = 9", "gone: mpc_depth/kernel.py: 'made up': snippet occurs 0 times"),
        ("return s + g[n] * ey", None),  # occurs once: applies
        ("    for j in range(n):\n", "ambiguous: mpc_depth/kernel.py: 'made up': snippet occurs"),
    ],
)
def test_gone_and_ambiguous_mutants_fail_the_tool(mutate, monkeypatch, capsys, old, verdict):
    monkeypatch.setattr(mutate, "MUTANTS", [mutate.m("loopcore", old, "pass", "made up")])
    monkeypatch.setattr(mutate, "EQUIVALENT", {"made up": "a reason", "no such mutant": "a reason"})
    monkeypatch.setattr(mutate, "AUTO_EQUIVALENT_RULES", [])
    found = mutate.stale()
    assert found[-1] == "stale: EQUIVALENT names no mutant: 'no such mutant'"
    if verdict is None:
        assert len(found) == 1
    else:
        assert len(found) == 2 and found[0].startswith(verdict), found
    for argv in (["mutate.py"], ["mutate.py", "--check"], ["mutate.py", "-k", "qp"], ["mutate.py", "--auto", "3"]):
        monkeypatch.setattr(sys, "argv", argv)
        assert mutate.main() == 1
        assert "no mutant was run" in capsys.readouterr().err


def test_every_mutant_has_tests_and_a_unique_description(mutate, monkeypatch):
    monkeypatch.setattr(mutate, "MUTANTS", [mutate.at_path("mpc_depth/errors.py", "class", "klass", "made up")] * 2)
    monkeypatch.setattr(mutate, "EQUIVALENT", {})
    monkeypatch.setattr(mutate, "AUTO_EQUIVALENT_RULES", [])
    found = mutate.stale()
    assert found[0] == "duplicate description 'made up'"
    assert "no tests: mpc_depth/errors.py: 'made up': add 'errors' to TESTS" in found
