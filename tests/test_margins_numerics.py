"""The margins' root finder and peak search (analysis/margins.py) against scipy.optimize, which they
replace on the run path (importing scipy.optimize took about 0.3 s of every `mpc-depth run`).

_brent_root is Brent's method step for step as scipy.optimize.brentq implements it (brentq.c), so on
the same bracket it returns the same root, bit for bit; _golden_max is a golden-section search,
against minimize_scalar's bounded Brent search: the same peak value to rounding (a smooth peak is
flat to second order) and θ within the square root of the tolerances.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from mpc_depth.analysis.margins import (
    PEAK_XTOL,
    ROOT_MAX_ITER,
    ROOT_RTOL,
    ROOT_XTOL,
    _brent_root,
    _golden_max,
    _roots,
)

FUNCTIONS = [  # (f, a, b): a sign change in [a, b]
    (lambda x: math.cos(x) - x, 0.0, 1.0),
    (lambda x: x**3 - 2 * x - 5, 2.0, 3.0),
    (lambda x: (x - 1.0) ** 5, 0.3, 2.1),  # a fifth-order root: bisection does the work
    (lambda x: math.tan(x) - 100.0, 1.0, 1.5705),  # steep near the right end
    (lambda x: math.exp(x) - 1e-3, -12.0, 3.0),
    (lambda x: x - 1e-300, -1.0, 1.0),  # a root at a subnormal scale
    (lambda x: math.atan(1e6 * (x - 0.3)), 0.0, 1.0),  # nearly a step
    (lambda x: math.sin(1.0 / x), 0.2, 0.4),  # 1/x = 3π at 0.106 ... one change in here: 1/π = 0.318
]


@pytest.mark.parametrize("k", range(len(FUNCTIONS)))
def test_brent_root_is_scipys_brentq_bit_for_bit(k):
    f, a, b = FUNCTIONS[k]
    ours = _brent_root(f, a, b, f(a), f(b))
    theirs = brentq(f, a, b, xtol=ROOT_XTOL, rtol=ROOT_RTOL, maxiter=ROOT_MAX_ITER)
    assert ours == theirs
    tol = ROOT_XTOL + ROOT_RTOL * abs(ours)  # and a sign change within the tolerance of it
    assert f(ours) == 0.0 or f(ours - 2 * tol) * f(ours + 2 * tol) <= 0.0


def test_brent_root_without_a_sign_change_returns_the_end_nearer_zero():
    # a grid may see a sign change that rounding undoes at the ends: no exception, the better end
    assert _brent_root(lambda x: x + 1.0, 0.0, 2.0, 1.0, 3.0) == 0.0
    assert _brent_root(lambda x: 3.0 - x, 0.0, 2.0, 3.0, 1.0) == 2.0
    assert _brent_root(lambda x: x, 0.0, 2.0, 0.0, 2.0) == 0.0  # an exact zero at an end


def test_roots_finds_every_sign_change_of_the_grid():
    theta = np.linspace(0.05, math.pi, 400)
    values = np.sin(4.0 * theta)
    roots = _roots(lambda s: float(np.sin(4.0 * s)), theta, values)
    assert roots == pytest.approx([math.pi / 4, math.pi / 2, 3 * math.pi / 4], abs=1e-14)


PEAKS = [  # (f, lo, hi): one maximum inside
    (lambda x: -((x - 0.3) ** 2), 0.0, 1.0),
    (lambda x: math.sin(x), 1.0, 2.0),
    (lambda x: 1.0 / abs(1.0 + 0.9 * complex(math.cos(x), math.sin(x)) ** 3), 0.9, 1.2),  # a resonance
    (lambda x: x * math.exp(-x), 0.5, 1.7),
]


@pytest.mark.parametrize("k", range(len(PEAKS)))
def test_golden_max_is_minimize_scalars_peak(k):
    f, lo, hi = PEAKS[k]
    theta, value = _golden_max(f, lo, hi)
    res = minimize_scalar(lambda s: -f(s), bounds=(lo, hi), method="bounded", options={"xatol": PEAK_XTOL})
    scale = max(1.0, abs(res.fun))
    assert abs(value - (-res.fun)) <= 1e-14 * scale
    assert value >= -res.fun - 1e-15 * scale  # never a lower peak than scipy's
    assert abs(theta - res.x) <= 1e-6
    assert value == f(theta)
    dense = max(f(s) for s in np.linspace(lo, hi, 20001))
    assert dense <= value + 1e-12 * scale
