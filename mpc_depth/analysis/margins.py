"""Classical margins of the unconstrained loop: gain, phase and delay margins and sensitivity peaks.

The loop is eq. 26's: the linear design model x(k+1) = A x(k) + B u(k), y = C x, in closed loop with
the MPC's unconstrained first move (eqs. 20-24, the gains of `EnergyQP.first_move_gain()`),

    u(k) = u(k−1) + g_x (x(k) − x(k−1)) + g_y (y(k) − r) + g_u u(k−1),

the controller fed the model's own state, no input limit (`analysis.stability.full_loop_matrix` is
the same loop as one matrix). In z, with P(z) = (zI − A)⁻¹B the plant from u to x,

    C_x(z) = g_x (z − 1) / (z − 1 − g_u)        (from x)
    C_y(z) = g_y z / (z − 1 − g_u)              (from y: the error, and the sensor's noise)

and the loop broken at the plant's input (where the thrust goes in, the usual place for a state
feedback) has the loop transfer function

    L(z) = −(C_x(z) + C_y(z) C) P(z),           closed loop 1 + L = 0 (negative feedback).

On the unit circle z = e^{jωTc}, 0 < ω ≤ π/Tc:

* gain margin: 1/|L| where L crosses the negative real axis (phase −180°), the one closest to 1 on a
  log scale (so a lower margin of a conditionally stable loop is not hidden), ∞ without a crossing;
* phase margin: 180° + ∠L where |L| = 1 (the smallest in size over the crossings);
* delay margin: the smallest PM / ω_c over the crossings with PM > 0, in seconds: the extra input
  delay the loop stands before it loses stability (a delay of d samples is e^{−jωdTc} exactly);
* sensitivity peaks: M_s = max |S|, S = 1/(1 + L); M_t = max |T|, T = L/(1 + L) = 1 − S;
* noise to thrust: N(z) = C_y(z) S(z), the thrust per metre of depth-sensor noise: its peak max |N|
  (N/m) and its RMS gain ‖N‖₂ (the thrust's standard deviation per metre of white-noise standard
  deviation, from the closed loop's discrete Lyapunov equation).

Crossings are bracketed on a grid of frequencies and refined by Brent's method; the peaks are the
grid's largest values refined by a golden-section search. Pure numerics: numbers and arrays in,
numbers out. tests/test_margins.py checks every number against python-control and against the
loop's eigenvalues.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from mpc_depth.vehicle.model import DiscreteModel

__all__ = ["LoopGains", "LoopMargins", "loop_gains", "loop_margins", "margins_from_gains", "scenario_margins"]

GRID_POINTS = 4000  # frequencies on the log grid of ω·Tc in [1e-6, π], plus π itself
GRID_LOW = 1e-6  # the grid's lowest ω·Tc (rad per sample)


@dataclass(frozen=True)
class LoopGains:
    """The linear law's gains: Δu(k) = g_x Δx(k) + g_y (y(k) − r) + g_u u(k−1)."""

    g_x: np.ndarray  # (n,)
    g_y: float
    g_u: float


@dataclass(frozen=True)
class LoopMargins:
    """Margins of the unconstrained loop at the plant's input (see the module's docstring)."""

    gain_margin: float  # ratio; inf without a phase crossover
    gain_margin_db: float  # 20 log10(gain_margin)
    phase_crossover: float  # rad/s, where the gain margin is read; NaN without one
    phase_margin_deg: float  # degrees; inf without a gain crossover
    gain_crossover: float  # rad/s, where the phase margin is read; NaN without one
    delay_margin_s: float  # s; inf without a gain crossover of positive phase margin
    delay_margin_samples: float  # delay_margin_s / Tc
    sensitivity_peak: float  # M_s = max |S|
    sensitivity_peak_frequency: float  # rad/s
    complementary_peak: float  # M_t = max |T|
    noise_to_thrust_peak: float  # max |C_y S|, N per m of sensor noise (rad/m for a fin)
    noise_to_thrust_rms: float  # ‖C_y S‖₂: std of u per std of white sensor noise
    closed_loop_radius: float  # max |eig| of the closed loop; < 1 is stable

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


FIELDS = tuple(LoopMargins.__dataclass_fields__)


def loop_gains(model: DiscreteModel, p: int, m: int, alpha: float, beta: float) -> LoopGains:
    """The gains of the library's own QP (`build_qp(...).first_move_gain()`) at (α, β)."""
    from mpc_depth.control.prediction import prediction_matrices
    from mpc_depth.control.qp import build_qp

    gain = build_qp(prediction_matrices(model, int(p), int(m)), float(alpha), float(beta), math.inf).first_move_gain()
    return LoopGains(np.asarray(gain.state_gain, dtype=float).ravel(), float(gain.error_gain), float(gain.input_gain))


class _Loop:
    """L, S, T and N of one loop as functions of θ = ωTc (rad per sample)."""

    def __init__(self, model: DiscreteModel, gains: LoopGains):
        self.A = np.asarray(model.A, dtype=float)
        self.B = np.asarray(model.B, dtype=float).reshape(-1)
        self.C = np.asarray(model.C, dtype=float).reshape(-1)
        n = self.A.shape[0]
        if self.A.shape != (n, n) or self.B.shape != (n,) or self.C.shape != (n,):
            raise ValueError(
                f"expected a single-input single-output model (A n×n, B n×1, C 1×n), found "
                f"A {np.shape(model.A)}, B {np.shape(model.B)}, C {np.shape(model.C)}"
            )
        self.gains = gains
        self.n = n

    def parts(self, theta) -> tuple[np.ndarray, np.ndarray]:
        """(L, C_y) at z = e^{jθ}."""
        theta = np.atleast_1d(np.asarray(theta, dtype=float))
        z = np.exp(1j * theta)
        eye = np.eye(self.n)
        resolvent = z[:, None, None] * eye - self.A  # (N, n, n)
        P = np.linalg.solve(resolvent, np.broadcast_to(self.B.astype(complex), (theta.size, self.n))[..., None])[..., 0]
        g = self.gains
        denom = z - 1.0 - g.g_u
        c_y = g.g_y * z / denom
        L = -((z - 1.0) / denom * (P @ g.g_x) + c_y * (P @ self.C))
        return L, c_y

    def L(self, theta) -> np.ndarray:
        return self.parts(theta)[0]

    def closed_loop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(Φ, b, c, d) of the closed loop from sensor noise n(k) to u(k), state [x(k), x(k−1), u(k−1)]."""
        n, A, B, C, g = self.n, self.A, self.B, self.C, self.gains
        u_row = np.concatenate([g.g_x + g.g_y * C, -g.g_x, [1.0 + g.g_u]])  # u(k) = u_row ξ + g_y n(k)
        phi = np.zeros((2 * n + 1, 2 * n + 1))
        phi[:n, :n] = A
        phi[:n] += np.outer(B, u_row)
        phi[n : 2 * n, :n] = np.eye(n)
        phi[2 * n] = u_row
        b = np.concatenate([B * g.g_y, np.zeros(n), [g.g_y]])
        return phi, b, u_row, g.g_y


def _grid() -> np.ndarray:
    return np.concatenate([np.geomspace(GRID_LOW, math.pi, GRID_POINTS)[:-1], [math.pi]])


def _roots(f, theta: np.ndarray, values: np.ndarray) -> list[float]:
    """The θ where f changes sign between neighbours of the grid (exact zeros included), by Brent's
    method (_brent_root)."""
    out = []
    sign = np.sign(values)
    for i in np.flatnonzero(sign[:-1] * sign[1:] < 0):
        a, b = float(theta[i]), float(theta[i + 1])
        out.append(_brent_root(f, a, b, f(a), f(b)))
    out += [float(theta[i]) for i in np.flatnonzero(values == 0.0)]
    return sorted(out)


ROOT_XTOL, ROOT_RTOL, ROOT_MAX_ITER = 1e-15, 4 * np.finfo(float).eps, 200


def _brent_root(f, a: float, b: float, fa: float, fb: float) -> float:
    """A root of f in [a, b] (f(a)·f(b) < 0) to ROOT_XTOL + ROOT_RTOL·|x|, by Brent's method
    (inverse quadratic interpolation and the secant, bisection when they do not shrink the bracket
    fast enough), step for step scipy.optimize.brentq's (its brentq.c): the same root, without
    importing scipy.optimize (about 0.3 s a process, a third of `mpc-depth run`'s time). When the
    ends do not differ in sign (a grid's sign change that rounding undoes at the ends), the end
    nearer a zero."""
    if not fa * fb < 0.0:
        return a if abs(fa) <= abs(fb) else b
    xpre, xcur, fpre, fcur = a, b, fa, fb
    xblk = fblk = spre = scur = 0.0
    for _ in range(ROOT_MAX_ITER):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (ROOT_XTOL + ROOT_RTOL * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # the secant
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # inverse quadratic interpolation
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0.0 else -delta)
        fcur = f(xcur)
    return xcur


PEAK_XTOL = 1e-12
GOLDEN = (3.0 - math.sqrt(5.0)) / 2.0  # the golden section's inner point, 0.382 of the interval


def _peak(f, theta: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """(max f, its θ): the grid's largest value, refined by a golden-section search between its
    neighbours to PEAK_XTOL in θ (the grid's largest value kept when the search finds no larger)."""
    i = int(np.nanargmax(values))
    lo, hi = float(theta[max(i - 1, 0)]), float(theta[min(i + 1, theta.size - 1)])
    best_theta, best = float(theta[i]), float(values[i])
    if hi > lo:
        s, fs = _golden_max(f, lo, hi)
        if fs > best:
            best_theta, best = s, fs
    return best, best_theta


def _golden_max(f, lo: float, hi: float) -> tuple[float, float]:
    """(θ, f(θ)) at a maximum of f on [lo, hi] by golden-section search, to PEAK_XTOL: each step
    keeps the part of the interval that holds the larger of two inner points (f unimodal there: the
    grid's peak and its two neighbours bracket it). At a smooth peak f is flat to second order, so
    its value is exact far below the θ tolerance."""
    x1, x2 = lo + GOLDEN * (hi - lo), hi - GOLDEN * (hi - lo)
    f1, f2 = f(x1), f(x2)
    while hi - lo > PEAK_XTOL:
        if f1 >= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = lo + GOLDEN * (hi - lo)
            f1 = f(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = hi - GOLDEN * (hi - lo)
            f2 = f(x2)
    return (x1, f1) if f1 >= f2 else (x2, f2)


def _gain_margin(loop: _Loop, theta: np.ndarray, L: np.ndarray) -> tuple[float, float]:
    """(GM, θ of its crossing): L real and negative (θ = π, where L is real, counted when L(−1) < 0);
    the crossing whose margin is closest to 1 on a log scale; (∞, NaN) without one."""

    def imag(s):
        return float(loop.L(s)[0].imag)

    crossings = [s for s in _roots(imag, theta, L.imag) if loop.L(s)[0].real < 0]
    if L[-1].real < 0 and all(abs(s - math.pi) > 1e-12 for s in crossings):
        crossings.append(math.pi)
    if not crossings:
        return math.inf, math.nan
    gms = np.array([1.0 / abs(loop.L(s)[0]) for s in crossings])
    k = int(np.argmin(np.abs(np.log(gms))))
    return float(gms[k]), crossings[k]


def _phase_margin(loop: _Loop, theta: np.ndarray, L: np.ndarray, tc: float) -> tuple[float, float, float]:
    """(PM in degrees, θ of its crossing, delay margin in s) over the crossings of |L| = 1; (∞, NaN, ∞)
    without one; the delay margin is 0 when no crossing has a positive phase margin."""

    def mag(s):
        return float(np.abs(loop.L(s))[0]) - 1.0

    at = _roots(mag, theta, np.abs(L) - 1.0)
    if not at:
        return math.inf, math.nan, math.inf
    pms = np.array([math.degrees(float(np.angle(loop.L(s)[0]))) % 360.0 - 180.0 for s in at])
    k = int(np.argmin(np.abs(pms)))
    delays = [math.radians(p) / (s / tc) for p, s in zip(pms, at) if p > 0]
    return float(pms[k]), at[k], min(delays) if delays else 0.0


def _peaks(loop: _Loop, theta: np.ndarray, L: np.ndarray, c_y: np.ndarray) -> tuple[float, float, float, float]:
    """(M_s, its θ, M_t, the noise-to-thrust peak)."""

    def s_mag(s):
        return float(np.abs(1.0 / (1.0 + loop.L(s)))[0])

    def t_mag(s):
        Ls = loop.L(s)
        return float(np.abs(Ls / (1.0 + Ls))[0])

    def n_mag(s):
        Ls, cy = loop.parts(s)
        return float(np.abs(cy / (1.0 + Ls))[0])

    ms, ms_theta = _peak(s_mag, theta, np.abs(1.0 / (1.0 + L)))
    mt, _ = _peak(t_mag, theta, np.abs(L / (1.0 + L)))
    mn, _ = _peak(n_mag, theta, np.abs(c_y / (1.0 + L)))
    return ms, ms_theta, mt, mn


def _noise_rms(loop: _Loop) -> tuple[float, float]:
    """(‖C_y S‖₂ from the closed loop's discrete Lyapunov equation, the closed loop's radius); the
    norm is ∞ for an unstable loop."""
    from scipy.linalg import solve_discrete_lyapunov

    phi, b, c, d = loop.closed_loop()
    radius = float(np.abs(np.linalg.eigvals(phi)).max())
    if radius >= 1.0:
        return math.inf, radius
    gram = solve_discrete_lyapunov(phi, np.outer(b, b))
    return math.sqrt(d * d + float(c @ gram @ c)), radius


def margins_from_gains(model: DiscreteModel, gains: LoopGains, sample_time: float) -> LoopMargins:
    """The margins of the loop of `model` with the linear law `gains`, sampled every `sample_time` s."""
    tc = float(sample_time)
    loop = _Loop(model, gains)
    theta = _grid()
    L, c_y = loop.parts(theta)
    gm, pc = _gain_margin(loop, theta, L)
    pm, gc, dm = _phase_margin(loop, theta, L, tc)
    ms, ms_theta, mt, mn = _peaks(loop, theta, L, c_y)
    rms, radius = _noise_rms(loop)
    return LoopMargins(
        gain_margin=gm,
        gain_margin_db=20.0 * math.log10(gm) if gm > 0 else -math.inf,
        phase_crossover=pc / tc,
        phase_margin_deg=pm,
        gain_crossover=gc / tc,
        delay_margin_s=dm,
        delay_margin_samples=dm / tc,
        sensitivity_peak=ms,
        sensitivity_peak_frequency=ms_theta / tc,
        complementary_peak=mt,
        noise_to_thrust_peak=mn,
        noise_to_thrust_rms=rms,
        closed_loop_radius=radius,
    )


def loop_margins(model: DiscreteModel, p: int, m: int, alpha: float, beta: float, sample_time: float) -> LoopMargins:
    """The margins of eq. 26's loop at (p, m, α, β) for `model` sampled every `sample_time` s."""
    return margins_from_gains(model, loop_gains(model, p, m, alpha, beta), sample_time)


def scenario_margins(scenario) -> dict[str, dict]:
    """{variant: margins as a dict} for each variant of a scenario with the quadratic cost whose
    controller is fed the true state, the loop these margins are of (the electrical cost's law is
    not linear, and an estimate (model, measured, kalman) puts its own dynamics in the loop, with
    other margins: LQG's can be far smaller than its state feedback's; those variants map to a note
    instead)."""
    from mpc_depth.vehicle.build import design_from_scenario

    model = design_from_scenario(scenario)
    out: dict[str, dict] = {}
    for name, s in scenario.variants():
        if getattr(s, "cost", "quadratic") != "quadratic":
            out[name] = {"note": "no linear law: the electrical cost's first move is a conic program's"}
            continue
        if s.state != "true":
            out[name] = {
                "note": f"not computed: the margins are those of the loop fed the true state (eq. 26); this "
                f"variant's controller is fed its {s.state!r} state, whose dynamics are in its loop"
            }
            continue
        margins = loop_margins(model, s.prediction_horizon, s.control_horizon, s.alpha, s.beta, scenario.sample_time)
        out[name] = margins.as_dict()
    return out
