"""The closed loop's pieces, each written once: the plant steps, the state increment of each `state`
kind, the first-move law, the failure policy with the clipping, the box-constrained QP step and
the runaway check; and the compiled batch's loop (`block_loop`), which strings them together.

One sample, on either path: check for runaway (`state_ok`, `linear_state_ok`), measure, estimate
(`state_increment`), plan (`first_move`, and the QP), apply the failure policy and clip
(`applied_input`), record, step the plant (`plant_step`, `linear_step`). The one-run path
(`simulate.run_loop`: back-ends, records, disturbances, the Kalman filter, a user's Python plant)
calls the pieces as plain Python on floats and lists (the plan and the policy through
`EnergyMPC.step`), the compiled batch (`batch.py`) as numba functions on arrays. The QP step takes
numpy arrays.

The design model has n states (the paper's n = 2, [z, v]); the state x is a vector everywhere and
n a dimension of the arrays. The increment's state S (a list in Python, an array row in numba),
3n + 3 numbers:

    0 … n−1        x(k−1)             previous true state (`true`)
    n … 2n−1       x̂                  the internal model's state (`model`, and `measured`'s other
                                       states), or the Kalman estimate
    2n … 3n−1      x̂(k−1)             the previous estimate
    3n             y(k−1)             previous measurement (`measured`)
    3n + 1         v̂(k−1)             previous finite-difference depth rate (`measured`)
    3n + 2         d̂                  the Kalman filter's input-disturbance estimate

Parameters of the increment (a tuple, or an array row; n² + 3n + 5 numbers): A (n², by
rows) and B (n) of the design model, the sample time, the Kalman gains L (n) and l_d, 1.0 when the
filter estimates a disturbance, C (n), and for `measured` the index of the depth state and of its
rate (−1: none). For n = 2 the first 11 are the 0.1 layout (a00 a01 a10 a11 b0 b1 Tc l0 l1 l2 flag).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

STATE_TRUE, STATE_MODEL, STATE_MEASURED, STATE_KALMAN = 0, 1, 2, 3
STATE_CODES = {"true": STATE_TRUE, "model": STATE_MODEL, "measured": STATE_MEASURED, "kalman": STATE_KALMAN}
# the simulated plant's kinds the compiled loop steps: the nonlinear heave model (RK4), or a linear
# model stepped exactly by its zero-order-hold matrices
PLANT_HEAVE, PLANT_LINEAR = 0, 1
ACTIVE_MARGIN = 1e-7  # N: a planned input this close to u_min or u_max counts as at the bound
# a run has diverged once its state leaves these bounds (or is not finite): the loop stops there
RUNAWAY_ERROR = 1e3  # m, |z − r|
RUNAWAY_SPEED = 1e2  # m/s, |v| (the paper's damping d1 + d2|v| turns negative above 5.1 m/s)
RUNAWAY_STATE = 1e6  # any state of a linear plant, in its own units
# the box-QP step's exits (and the electrical cost's step's: power_qp); a negative exit is a failed step
QP_INTERIOR, QP_SOLVED, QP_ITERATION_LIMIT, QP_NON_FINITE = 0, 1, -1, -2
QP_STATUS = {
    QP_INTERIOR: "optimal",
    QP_SOLVED: "optimal",
    QP_ITERATION_LIMIT: "iteration_limit",
    QP_NON_FINITE: "non_finite",
}
POWER_TOL = 1e-10  # power_qp's KKT residual in its scaled problem
RESIDUAL_SIZE_CAP = 1e3  # the stopping test's input size: the box, at most this times the plan's (residual_size)
POWER_BLOCK = 8  # power_qp's factor and solves on blocks of this many rows (a constant: loops unroll)
# the failure policies (`on_failure`), as the compiled loop takes them
POLICY_FALLBACK, POLICY_HOLD, POLICY_RAISE = 0, 1, 2
POLICY_CODES = {"fallback": POLICY_FALLBACK, "hold": POLICY_HOLD, "raise": POLICY_RAISE}
BLOCK = 32  # runs per call of the compiled batch: their rows of every signal stay in the cache


def state_size(n):
    """The increment's state S for n design states (the module docstring)."""
    return 3 * n + 3


def initial_state(n, x0, depth_index, rate_index, S):
    """The increment's state before sample 0 into S (Δx(0) = 0; see the module docstring): x0 (n
    states) as the previous true state and the estimate, 0 as y(k−1) and d̂, x0's depth rate as
    v̂(k−1)."""
    for j in range(n):
        S[j] = x0[j]
        S[n + j] = x0[j]
        S[2 * n + j] = x0[j]
    zero = 0.0 * x0[depth_index]
    S[3 * n] = zero
    S[3 * n + 1] = x0[rate_index] if rate_index >= 0 else zero
    S[3 * n + 2] = zero


def state_ok(z, v, r):
    """Whether the heave state is within the runaway bounds (NaN compares false: a non-finite state
    is not)."""
    return (abs(z - r) <= RUNAWAY_ERROR) & (abs(v) <= RUNAWAY_SPEED)


def linear_state_ok(n, x, depth, r):
    """Whether a linear plant's state (n states) is within the runaway bounds: the depth error, and
    every state by RUNAWAY_STATE (NaN compares false)."""
    if not abs(depth - r) <= RUNAWAY_ERROR:
        return False
    for j in range(n):
        if not abs(x[j]) <= RUNAWAY_STATE:
            return False
    return True


def plant_step(z, v, u, inv_m, c1, c2, h, substeps, forced, forces, w):
    """The state one sample later: RK4 on M v' = u + f(t) − (d1 + d2 |v − w|)(v − w), z' = v,
    with u held over the sample (inv_m = 1/M, c1 = d1/M, c2 = d2/M, h = Tc/substeps).

    `forced`: `forces` holds the external force f (N) at the 2·substeps + 1 RK4 stage times
    t_k + j·h/2 (disturbance.py); otherwise f = 0 and `forces` is not read. `w` is the vertical
    current, held over the sample (0 for the paper's plant). The stages of z are the v stages, so
    z needs no evaluation of its own; |r| is `abs`, which floats, numba and numpy arrays all take.
    Without forcing, `substeps` steps equal as many calls with one sub-step each, number for
    number (the compiled batch steps its runs so, one sub-step of every run at a time)."""
    h2 = 0.5 * h
    h6 = h / 6.0
    f0 = fm = f1 = u * inv_m
    for i in range(substeps):
        if forced:
            f0, fm, f1 = (u + forces[2 * i]) * inv_m, (u + forces[2 * i + 1]) * inv_m, (u + forces[2 * i + 2]) * inv_m
        r = v - w
        a1 = f0 - (c1 + c2 * abs(r)) * r
        v2 = v + h2 * a1
        r = v2 - w
        a2 = fm - (c1 + c2 * abs(r)) * r
        v3 = v + h2 * a2
        r = v3 - w
        a3 = fm - (c1 + c2 * abs(r)) * r
        v4 = v + h * a3
        r = v4 - w
        a4 = f1 - (c1 + c2 * abs(r)) * r
        z = z + h6 * (v + 2.0 * (v2 + v3) + v4)
        v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
    return z, v


def linear_step(n, x, u, F, out):
    """x(k+1) = A_d x(k) + B_d u(k) of a linear plant of n states into `out` (not `x`): F holds A_d
    (n², by rows), B_d (n) and C (n), its zero-order-hold matrices (exact for u held over the sample)."""
    for j in range(n):
        s = F[j * n] * x[0]
        for col in range(1, n):
            s += F[j * n + col] * x[col]
        out[j] = s + F[n * n + j] * u


def output_of(C, start, x, base, n):
    """C·x with C = C[start : start + n] and x = x[base : base + n], over C's non-zero entries (so a
    C that picks a state gives that state exactly)."""
    s = 0.0
    first = True
    for j in range(n):
        c = C[start + j]
        if c != 0.0:
            t = c * x[base + j]
            s = t if first else s + t
            first = False
    return s


def model_predict(n, S, P, u, dx):
    """x̂ ← A x̂ + B u on the estimate S[n : 2n] (dx holds the new state on the way)."""
    for i in range(n):
        s = P[i * n] * S[n]
        for j in range(1, n):
            s += P[i * n + j] * S[n + j]
        dx[i] = s + P[n * n + i] * u
    for i in range(n):
        S[n + i] = dx[i]


def estimate_increment(n, S, dx):
    """Δx̂ = x̂ − x̂(k−1) into dx, and x̂ kept as the next sample's x̂(k−1)."""
    for j in range(n):
        dx[j] = S[n + j] - S[2 * n + j]
        S[2 * n + j] = S[n + j]


def state_increment(kind, k, n, x, y, u_prev, S, P, dx):
    """Δx(k) into dx (n entries, the design model's states) for the `state` kind, updating the state S in place; returns the
    y the controller sees, y_ctrl.

    true: Δx from the vehicle's state x; model: from the design model run on the applied inputs;
    measured: the depth and its rate (when a state is the depth's rate) by finite differences of
    the noisy depth, any other state from the design model as `model`; kalman: the steady-state
    filter (predict with u(k−1) and d̂, correct with y(k)), whose filtered depth C x̂(k|k) the
    controller sees in place of y(k).

    n is an argument, not len(dx), so that the compiled loop's n is a constant of its compilation
    (block_loop): its loops over the states unroll."""
    if kind == STATE_TRUE:
        for j in range(n):
            dx[j] = x[j] - S[j]
            S[j] = x[j]
        return y
    if kind == STATE_MODEL:
        if k > 0:
            model_predict(n, S, P, u_prev, dx)
        estimate_increment(n, S, dx)
        return y
    c0 = n * n + 2 * n + 3  # where C starts in P
    if kind == STATE_MEASURED:
        jz, jv = int(P[c0 + n]), int(P[c0 + n + 1])
        if n > 2 or jv < 0:  # states besides the depth and its rate: from the model
            if k > 0:
                model_predict(n, S, P, u_prev, dx)
            estimate_increment(n, S, dx)
        if k == 0:
            dz = dv = 0.0 * y
        else:
            vm = (y - S[3 * n]) / P[n * n + n]
            dz, dv = y - S[3 * n], vm - S[3 * n + 1]
            S[3 * n + 1] = vm
        S[3 * n] = y
        dx[jz] = dz
        if jv >= 0:
            dx[jv] = dv
        return y
    # kalman
    if k > 0:
        model_predict(n, S, P, u_prev + P[n * n + 2 * n + 2] * S[3 * n + 2], dx)
    innovation = y - output_of(P, c0, S, n, n)
    for j in range(n):
        S[n + j] = S[n + j] + P[n * n + n + 1 + j] * innovation
    S[3 * n + 2] = S[3 * n + 2] + P[n * n + 2 * n + 1] * innovation
    if k == 0:
        for j in range(n):
            S[2 * n + j] = S[n + j]
    estimate_increment(n, S, dx)
    return output_of(P, c0, S, n, n)


def move_increment(n, g, dx, ey, ref_term, u_prev, u_trim):
    """Δu(k) of the unconstrained closed form (eq. 23), the first row of −H⁻¹q, with the gains
    g = (g_x (n), g_y, g_u):

        Δu(k) = g_x·Δx(k) + g_y·ey + ref_term + g_u·(u(k−1) − u_trim)

    with ey = y(k) − r(k) and ref_term = 0 for a held set-point, or ey = y(k) and
    ref_term = g_R·R(k+1) with reference preview."""
    s = g[0] * dx[0]
    for j in range(1, n):
        s += g[j] * dx[j]
    return s + g[n] * ey + ref_term + g[n + 1] * (u_prev - u_trim)


def first_move(n, g, dx, ey, ref_term, u_prev, u_trim):
    """u(k) = u(k−1) + Δu(k) of the closed form, before clipping (`move_increment`)."""
    return u_prev + move_increment(n, g, dx, ey, ref_term, u_prev, u_trim)


def qp_max_iter(m):
    """The box-QP step's iteration limit for m variables (a few passes over the bounds)."""
    return 10 * m + 50


def clip_input(u, u_min, u_max):
    """(u clipped to the box [u_min, u_max], whether it was clipped). Written as arithmetic on the
    flags so that it takes arrays too; each term is exact (a product with 0 or 1), so the result is
    bitwise u, u_min or u_max. A NaN passes through unclipped. The box need not be symmetric
    (u_min ≠ −u_max: a thruster's reverse limit is not its forward one); with u_min = −u_max the
    numbers are those of the symmetric clip (x + (−y)·z is x − y·z, bit for bit)."""
    high = u > u_max
    low = u < u_min
    clipped = high | low
    return u * (1 - clipped) + u_max * high + u_min * low, clipped


def applied_input(ok, policy, u_plan, u_prev, u_closed, u_min, u_max):
    """(u(k), whether clipping changed it): the input the plant gets, the failure policy written
    once. A solved step applies its plan's first move u_plan; a failed one (ok false) applies, by
    `policy`, u(k−1) (POLICY_HOLD) or the closed form u_closed (POLICY_FALLBACK, and POLICY_RAISE,
    whose caller raises: EnergyMPC.step before it gets here, the batch once the run is done), and
    u(k−1) in place of a non-finite input, so that a NaN never reaches the plant. Then clipped to
    [u_min, u_max] (`clip_input`)."""
    if ok:
        u = u_plan
    else:
        u = u_prev if policy == POLICY_HOLD else u_closed
        if not math.isfinite(u):
            u = u_prev
    return clip_input(u, u_min, u_max)


def plan_active(d, u_prev, u_min, u_max) -> bool:
    """Whether a planned input U = u(k−1) + d touches u_min or u_max (within ACTIVE_MARGIN); d holds
    the plan's cumulative increments I_Δ ΔU (an array, or a list: Python loops over a list faster)."""
    high = (u_max - ACTIVE_MARGIN) - u_prev
    low = (u_min + ACTIVE_MARGIN) - u_prev
    for i in range(len(d)):
        if d[i] >= high or d[i] <= low:
            return True
    return False


def plan_feasible(d, lo, hi) -> bool:
    """Whether every planned increment satisfies lo ≤ d_i ≤ hi."""
    for i in range(d.shape[0]):
        if d[i] < lo or d[i] > hi:
            return False
    return True


def qp_work_size(m):
    """The floats of box_qp_step's `work` for m variables: the Cholesky factor, three vectors, the
    free set it factors and its flag, and max |G_ij|."""
    return m * (m + 4) + 2


def box_qp(G, g, lo, hi, W, x, work, free, max_iter):
    """min ½ dᵀG d + gᵀd subject to lo ≤ d_i ≤ hi, by a primal active-set method.

    The MPC's QP in the plan's cumulative increments d = I_Δ ΔU = U − u(k−1)·1, where the box on U
    bounds each d_i (G = I_Δ⁻ᵀ H I_Δ⁻¹ is positive definite: one minimiser). W, the working set
    (0 free, −1 at lo, +1 at hi), is warm-started and updated in place; x holds the start (clipped
    into the box) and receives the solution; `work` has qp_work_size(m) floats, `free` m integers.
    Returns (QP_SOLVED or QP_ITERATION_LIMIT, iterations). Each iteration minimises over the free
    variables (a Cholesky solve of G on them); a step that would leave the box stops at the first
    bound met, which joins W; at a minimiser over W the bound whose multiplier is most negative
    (G x + g pointing out of the box, beyond 1e-13 of the gradient's scale) leaves it.

    `work` keeps the last Cholesky factor and the free set it is of, and max |G_ij|, from one call
    to the next (for the same G: zero it for a new one), so a warm start on the same working set,
    the usual case from one sample to the next, solves without factorising: the factor is the
    same numbers."""
    m = g.shape[0]
    L = work[: m * m].reshape((m, m))
    rhs = work[m * m : m * m + m]
    xn = work[m * m + m : m * m + 2 * m]
    factored = work[m * m + 3 * m : m * m + 4 * m]  # 1.0 where the factor's variable is free
    valid = m * (m + 4)  # work[valid] is 1.0 once the factor is of the free set `factored`
    scale = 0.0  # max |g_i| and max |G_ij|·(|lo| + |hi|) (a product with one factor commutes with max)
    for i in range(m):
        if abs(g[i]) > scale:
            scale = abs(g[i])
    gmax = work[valid + 1]  # kept too (G is positive definite, so 0 means not yet)
    if gmax == 0.0:
        for i in range(m):
            for j in range(m):
                if abs(G[i, j]) > gmax:
                    gmax = abs(G[i, j])
        work[valid + 1] = gmax
    if gmax * (abs(lo) + abs(hi)) > scale:
        scale = gmax * (abs(lo) + abs(hi))
    tol = 1e-13 * scale
    for i in range(m):  # a feasible start on the warm working set
        if W[i] < 0:
            x[i] = lo
        elif W[i] > 0:
            x[i] = hi
        elif x[i] < lo:
            x[i] = lo
        elif x[i] > hi:
            x[i] = hi
    for it in range(max_iter):
        nf = 0
        same = work[valid] == 1.0
        for i in range(m):
            if W[i] == 0:
                free[nf] = i
                nf += 1
            if (W[i] == 0) != (factored[i] == 1.0):
                same = False
        # the minimiser over the free variables: G_FF x_F = −(g_F + G_FB x_B)
        for a in range(nf):
            i = free[a]
            s = -g[i]
            for j in range(m):
                if W[j] != 0:
                    s -= G[i, j] * x[j]
            rhs[a] = s
        if not same:  # G_FF = L Lᵀ, in place (lower triangle)
            for a in range(nf):
                for b in range(a + 1):
                    L[a, b] = G[free[a], free[b]]
            for a in range(nf):
                for b in range(a + 1):
                    s = L[a, b]
                    for c in range(b):
                        s -= L[a, c] * L[b, c]
                    if a == b:
                        L[a, a] = math.sqrt(s)
                    else:
                        L[a, b] = s / L[b, b]
            for i in range(m):
                factored[i] = 1.0 if W[i] == 0 else 0.0
            work[valid] = 1.0
        for a in range(nf):
            s = rhs[a]
            for c in range(a):
                s -= L[a, c] * rhs[c]
            rhs[a] = s / L[a, a]
        for a in range(nf - 1, -1, -1):
            s = rhs[a]
            for c in range(a + 1, nf):
                s -= L[c, a] * rhs[c]
            rhs[a] = s / L[a, a]
        for i in range(m):
            xn[i] = x[i]
        for a in range(nf):
            xn[free[a]] = rhs[a]
        # the longest feasible step towards it
        step = 1.0
        block = -1
        side = 0
        for a in range(nf):
            i = free[a]
            p = xn[i] - x[i]
            if xn[i] < lo and p < 0.0:
                t = (lo - x[i]) / p
                if t < step:
                    step, block, side = t, i, -1
            elif xn[i] > hi and p > 0.0:
                t = (hi - x[i]) / p
                if t < step:
                    step, block, side = t, i, 1
        if block >= 0:
            for a in range(nf):
                i = free[a]
                x[i] = x[i] + step * (xn[i] - x[i])
            x[block] = lo if side < 0 else hi
            W[block] = side
            continue
        for i in range(m):
            x[i] = xn[i]
        # multipliers of the bound variables: λ = ±(G x + g), positive when the bound holds x back
        worst = -tol
        leave = -1
        for i in range(m):
            if W[i] != 0:
                grad = g[i]
                for j in range(m):
                    grad += G[i, j] * x[j]
                lam = grad if W[i] < 0 else -grad
                if lam < worst:
                    worst, leave = lam, i
        if leave < 0:
            return QP_SOLVED, it + 1
        W[leave] = 0
    return QP_ITERATION_LIMIT, max_iter


def box_qp_step(G, dstar, lo, hi, W, x, work, free, max_iter):
    """The MPC's box-constrained QP step from its unconstrained plan d* (= I_Δ ΔU*): a convex QP's
    unconstrained minimiser is its solution whenever it satisfies the bounds, so the active-set
    solver runs only when d* leaves the box (then on g = −G d*, warm-started from W). Returns
    (exit, iterations) with the plan in x: QP_INTERIOR (x = d*, W emptied), QP_SOLVED or
    QP_ITERATION_LIMIT (box_qp's). `work` has qp_work_size(m) floats (box_qp's, whose factor it
    keeps from call to call)."""
    m = dstar.shape[0]
    for i in range(m):  # (element loops: numba's slice assignment costs more than the whole check)
        x[i] = dstar[i]
    if plan_feasible(dstar, lo, hi):
        for i in range(m):
            W[i] = 0
        return QP_INTERIOR, 0
    g = work[m * (m + 2) : m * (m + 3)]  # box_qp's layout leaves this slice to its caller
    for i in range(m):
        s = 0.0
        for j in range(m):
            s -= G[i, j] * dstar[j]
        g[i] = s
    return box_qp(G, g, lo, hi, W, x, work, free, max_iter)


# ---------------------------------------------------------------------------------------------
# the electrical cost's step (cost.py's ElectricalProblem) in the absolute inputs U


def power_qp_max_iter(m):
    """power_qp's iteration limit for m variables (its Newton steps and fallback sweeps together)."""
    return 10 * m + 50


def power_rows(m):
    """The rows of power_qp's factor and vectors in `work` for m variables: at least POWER_BLOCK."""
    return max(m, POWER_BLOCK)


def power_work_size(m):
    """The floats of power_qp_step's `work` for m variables: power_qp's (the Newton matrix's factor,
    thirteen vectors and a flag: q·(q + 13) + 1 for q = power_rows(m)), and g_U (m)."""
    q = power_rows(m)
    return q * (q + 13) + 1 + m


def power_root(t, e):
    """|t|^(e−1), the factor of φ, φ' and φ'' that power_qp keeps for each input (√|t| for e = 1.5:
    the one square root an input costs a J evaluation)."""
    a = abs(t)
    return math.sqrt(a) if e == 1.5 else a ** (e - 1.0)


def power_term(t, c_rev, e):
    """φ(t) = c(t)|t|^e with c = 1 for t ≥ 0 and c_rev for t < 0 (c_rev = 1/ρ)."""
    p = abs(t) * power_root(t, e)
    return p if t >= 0.0 else c_rev * p


def power_slope(t, c_rev, e, r):
    """φ'(t) from r = |t|^(e−1) (power_root): continuous, 0 at t = 0 (e > 1)."""
    d = e * r
    return d if t >= 0.0 else -c_rev * d


def power_change(a, b, c_rev, e):
    """φ(a) − φ(b) (power_change_roots)."""
    return power_change_roots(a, b, power_root(a, e), power_root(b, e), c_rev, e)


def power_change_roots(a, b, ra, rb, c_rev, e):
    """φ(a) − φ(b) from the roots ra = |a|^(e−1) and rb = |b|^(e−1) (power_root), without the
    cancellation of the difference of two near powers: for a and b of one sign, |a|^e − |b|^e =
    |b|^e·expm1(e·log1p((|a| − |b|)/|b|)) (for e = 1.5 the exact algebraic form (x³ − y³)/(x^1.5 +
    y^1.5) with x = |a|, y = |b|, as (x − y)(x² + xy + y²)/(x√x + y√y))."""
    x, y = abs(a), abs(b)
    if (a >= 0.0) != (b >= 0.0) or a == 0.0 or b == 0.0:
        pa, pb = x * ra, y * rb
        return (pa if a >= 0.0 else c_rev * pa) - (pb if b >= 0.0 else c_rev * pb)
    if e == 1.5:
        d = (x - y) * (x * x + x * y + y * y) / (x * ra + y * rb)
    else:
        d = y * rb * math.expm1(e * math.log1p((x - y) / y))
    return d if a > 0.0 else c_rev * d


def power_prox(v, lam, c_rev, e):
    """argmin over t of ½(t − v)² + lam·φ(t) (lam ≥ 0): the closed-form update of one coordinate
    (power_prox_root)."""
    return power_prox_root(v, lam, c_rev, e)[0]


def power_prox_root(v, lam, c_rev, e):
    """(t, |t|^(e−1)) for t = argmin ½(t − v)² + lam·φ(t) (lam ≥ 0).

    t has v's sign, and |t| solves |t| + e·c·lam·|t|^(e−1) = |v| (c of that side). For e = 1.5, with
    s = √|t|: s² + a·s − |v| = 0, a = 1.5·c·lam, so s = 2|v|/(a + √(a² + 4|v|)) (the root without
    cancellation), and s is the root returned: one square root. For another e > 1, a safeguarded
    Newton iteration on [0, |v|]."""
    if v == 0.0 or lam == 0.0:
        return v, power_root(v, e)
    x = abs(v)
    c = lam if v > 0.0 else lam * c_rev
    if e == 1.5:
        a = 1.5 * c
        s = 2.0 * x / (a + math.sqrt(a * a + 4.0 * x))
        return (s * s if v > 0.0 else -(s * s)), s
    lo, hi = 0.0, x
    t = min(x, (x / (e * c)) ** (1.0 / (e - 1.0)))
    for _ in range(200):
        f = t + e * c * t ** (e - 1.0) - x
        if f > 0.0:
            hi = t
        else:
            lo = t
        step = f / (1.0 + e * (e - 1.0) * c * t ** (e - 2.0)) if t > 0.0 else 0.0
        tn = t - step
        if not (lo < tn < hi):
            tn = 0.5 * (lo + hi)
        if abs(tn - t) <= 1e-16 * t or hi - lo <= 1e-16 * hi:
            t = tn
            break
        t = tn
    return (t if v > 0.0 else -t), t ** (e - 1.0)


def power_sweep(H, G, lo, hi, w, c_rev, e, x, rt):
    """One coordinate-descent sweep on ½xᵀHx + gᵀx + w·Σφ(x_i) over lo ≤ x_i ≤ hi: each x_i moves to
    its exact minimiser with the others held (power_prox, then the clip: the 1-D problem is convex).
    G = Hx + g and the roots rt = |x|^(e−1) are kept up to date. J never rises."""
    m = x.shape[0]
    for i in range(m):
        h = H[i, i]
        t = power_prox(x[i] - G[i] / h, w / h, c_rev, e)
        if t < lo:
            t = lo
        elif t > hi:
            t = hi
        delta = t - x[i]
        if delta != 0.0:
            x[i] = t
            rt[i] = power_root(t, e)
            for j in range(m):
                G[j] += H[j, i] * delta


def power_residual(G, hd, moved, lo, hi, w, c_rev, e, x, rt, scale, gr):
    """The KKT residual of x: the largest violation of stationarity with the bounds' multipliers,
    ∇J_i = μ_i (μ_i ≥ 0 at lo, ≤ 0 at hi, 0 inside), times `scale` (NaN propagates); rt holds
    |x_i|^(e−1) (power_root), the gradient is G + moved·hd (moved 1.0: at a trial point of
    power_search, whose H(xt − x) is hd; 0.0: G itself), and gr receives it."""
    worst = 0.0
    for i in range(x.shape[0]):
        grad = (G[i] + hd[i] if moved != 0.0 else G[i]) + w * power_slope(x[i], c_rev, e, rt[i])
        gr[i] = grad
        if x[i] <= lo:
            r = -grad if grad < 0.0 else 0.0
        elif x[i] >= hi:
            r = grad if grad > 0.0 else 0.0
        else:
            r = abs(grad)
        if not r <= worst:  # (a NaN is kept)
            worst = r
    return worst * scale


def power_factor(H, curv, free, nf, L, inv):
    """The factor L D Lᵀ of (H + diag curv)_II on the free list I (nf entries), in the flat L (nf²
    floats at least) by rows of `size` (power_block_size): L unit lower triangular in its lower
    triangle, L·D in its upper one (entry (b, a) = entry (a, b)·D[b] for a > b), 1/D in inv (no
    square root, one division a row). False when the matrix is not numerically positive definite
    (a pivot D ≤ 0)."""
    if power_block_size(nf, L, inv) == POWER_BLOCK:
        return power_factor_block(H, curv, free, nf, L, inv)
    return power_factor_rows(H, curv, free, nf, L, inv)


def power_block_size(nf, L, inv):
    """The rows of power_factor's and power_solve's block for nf free inputs: POWER_BLOCK when nf is at
    most that and L and inv have room for it (the matrix is padded with the identity: the loops,
    over a constant of the compilation, unroll: less than half the time of loops over nf), else
    nf."""
    return POWER_BLOCK if nf <= POWER_BLOCK and L.shape[0] >= POWER_BLOCK**2 and inv.shape[0] >= POWER_BLOCK else nf


def power_factor_rows(H, curv, free, nf, L, inv):
    """power_factor on nf rows: row by row, each entry from the rows before it ((b, a) = H_ab −
    Σ_c (a, c)·(c, b) for b < a, the products of L·D)."""
    for a in range(nf):
        fa = free[a]
        for b in range(a):
            acc = H[fa, free[b]]
            for c in range(b):
                acc -= L[a * nf + c] * L[c * nf + b]
            L[b * nf + a] = acc
            L[a * nf + b] = acc * inv[b]
        acc = H[fa, fa] + curv[fa]
        for c in range(a):
            acc -= L[a * nf + c] * L[c * nf + a]
        if not acc > 0.0:
            return False
        inv[a] = 1.0 / acc
    return True


def power_factor_block(H, curv, free, nf, L, inv):
    """power_factor_rows on POWER_BLOCK ≥ nf rows (the global itself in the loops: a constant the
    compiler unrolls them by, which an argument of that value is not), those past nf the identity's."""
    for a in range(POWER_BLOCK):
        real = a < nf
        fa = free[a] if real else 0
        for b in range(a):
            acc = H[fa, free[b]] if real else 0.0
            for c in range(b):
                acc -= L[a * POWER_BLOCK + c] * L[c * POWER_BLOCK + b]
            L[b * POWER_BLOCK + a] = acc
            L[a * POWER_BLOCK + b] = acc * inv[b]
        acc = H[fa, fa] + curv[fa] if real else 1.0
        for c in range(a):
            acc -= L[a * POWER_BLOCK + c] * L[c * POWER_BLOCK + a]
        if not acc > 0.0:
            return False
        inv[a] = 1.0 / acc
    return True


def power_solve(L, inv, nf, rhs):
    """(L D Lᵀ) y = rhs by the factor in hand (power_factor), in place in rhs's first nf entries (on
    power_factor's block of POWER_BLOCK rows rhs needs room for them: those past nf are zeroed); in
    each row's sum the entry solved last comes last (the chain is one product and one difference a
    row)."""
    if power_block_size(nf, L, inv) == POWER_BLOCK:
        for a in range(POWER_BLOCK):
            y = rhs[a] if a < nf else 0.0
            for c in range(a):
                y -= L[a * POWER_BLOCK + c] * rhs[c]
            rhs[a] = y
        for a in range(POWER_BLOCK - 1, -1, -1):
            acc = rhs[a] * inv[a]
            for c in range(POWER_BLOCK - 1, a, -1):
                acc -= L[c * POWER_BLOCK + a] * rhs[c]
            rhs[a] = acc
        return
    for a in range(nf):
        y = rhs[a]
        for c in range(a):
            y -= L[a * nf + c] * rhs[c]
        rhs[a] = y
    for a in range(nf - 1, -1, -1):
        acc = rhs[a] * inv[a]
        for c in range(nf - 1, a, -1):
            acc -= L[c * nf + a] * rhs[c]
        rhs[a] = acc


def power_classify(i, p, k, x, lo, hi, hmax, fset, d, rhs, curv, free, nf):
    """Input i of power_direction from its prox value p and the curvature k = wφ''(p): where P clips
    or returns 0 it moves straight to P's value (curv −1), else it joins the free list with its
    right-hand side. Returns (nf, whether fset had it so: 1.0 free, 0.0 fixed)."""
    if p <= lo or p >= hi or p == 0.0:  # P' = 0: straight to P's value
        d[i] = (lo if p <= lo else (hi if p >= hi else 0.0)) - x[i]
        curv[i] = -1.0
        return nf, fset[i] == 0.0
    d[i] = 0.0
    curv[i] = k
    rhs[nf] = -(hmax + k) * (x[i] - p)
    free[nf] = i
    return nf + 1, fset[i] == 1.0


def power_point(v, a1, a2, k1, k2):
    """(P, wφ''(P)) for e = 1.5 (power_prox_root's closed form): with a = 1.5·c·λw (a1 for v > 0, a2
    below), D = a + √(a² + 4|v|), √|P| = 2|v|/D and wφ''(P) = 0.75·c·w/√|P| = k·D/(2|v|) (k = k1, k2);
    both from the one division 1/(D·|v|) where |v|² and D·|v| stay normal."""
    pos = v > 0.0
    a = a1 if pos else a2
    k = k1 if pos else k2
    ax = abs(v)
    den = a + math.sqrt(a * a + 4.0 * ax)
    if 1e-150 < ax < 1e150:
        r = 1.0 / (den * ax)
        root = 2.0 * ax * ax * r
        k = 0.5 * k * den * den * r
    else:
        root = 2.0 * ax / den
        k = k / root
    p = root * root
    return (p if pos else -p), k


def power_newton_points(gr, lo, hi, w, c_rev, e, x, rt, hmax, fset, d, rhs, curv, free, coef):
    """power_direction where every input is well inside, its prox step λ|∇J_i| (gr: ∇J at x, λ =
    1/hmax) short of the limits and of 0 (P then moves each less than that, |P_i − x_i| ≤ λ|∇J_i|:
    every input is free): Newton's own system on J, curvatures wφ''(x) from the roots rt (no square
    root), right-hand side −∇J, and coef = ½(2 − e)·wφ''/x (power_correct's), both from one
    division. Returns (nf = m, every input free in fset too), or (−1, False) when an input is not
    so far inside (power_points then)."""
    m = x.shape[0]
    lam = 1.0 / hmax
    for i in range(m):
        t = x[i]
        reach = lam * abs(gr[i])
        if not (reach < abs(t) and reach < t - lo and reach < hi - t):
            return -1, False
    k1, k2 = 0.75 * w, 0.75 * w * c_rev
    same = True
    for i in range(m):
        t = x[i]
        if e == 1.5:  # 1/(√|t|·t): wφ'' = 0.75·c·w/√|t|, and that over t
            r = 1.0 / (rt[i] * t)
            k = k1 if t > 0.0 else k2
            curv[i] = k * (t * r)
            coef[i] = 0.25 * k * r
        else:
            r = 1.0 / t
            curv[i] = w * e * (e - 1.0) * (1.0 if t > 0.0 else c_rev) * rt[i] * abs(r)
            coef[i] = 0.5 * (2.0 - e) * curv[i] * r
        rhs[i] = -gr[i]
        free[i] = i
        d[i] = 0.0
        same = same and fset[i] == 1.0
    return m, same


def power_points(G, lo, hi, w, c_rev, e, x, hmax, fset, d, rhs, curv, free):
    """power_direction's prox values P(x − λG), λ = 1/hmax, with φ'' read at them, each input then
    classified (power_classify). For e = 1.5 the closed form of power_prox_root inline, with √|P|
    its one square root and φ''(P) = 0.75c/√|P|; else power_prox_root. Returns (nf, fixed: an input
    moves straight to P's value, same: every input as fset has it)."""
    m = x.shape[0]
    lam = 1.0 / hmax
    lw = lam * w
    nf = 0
    same = True
    if e == 1.5 and lw > 0.0:
        a1, a2 = 1.5 * lw, 1.5 * lw * c_rev
        k1, k2 = 0.75 * w, 0.75 * w * c_rev
        for i in range(m):
            p, k = power_point(x[i] - lam * G[i], a1, a2, k1, k2)
            nf, kept = power_classify(i, p, k, x, lo, hi, hmax, fset, d, rhs, curv, free, nf)
            same = same and kept
    else:
        for i in range(m):
            p, r = power_prox_root(x[i] - lam * G[i], lw, c_rev, e)
            c = 1.0 if p > 0.0 else c_rev
            k = w * (e * (e - 1.0) * c * r / abs(p)) if p != 0.0 else 0.0
            nf, kept = power_classify(i, p, k, x, lo, hi, hmax, fset, d, rhs, curv, free, nf)
            same = same and kept
    return nf, nf < m, same


def power_direction(
    H, G, lo, hi, w, c_rev, e, x, rt, gr, hmax, L, inv, fset, d, rhs, curv, free, reuse, hd, fcurv, scratch
):
    """power_qp's semismooth Newton direction d from x (G = Hx + g), λ = 1/hmax: where the prox P
    (power_points) clips or returns 0 the variable moves straight to P's value, on the others
    (H + w·diag φ''(P))_II d_I = −(1/λ + wφ''(P))(x − P)_I − H_IA d_A, φ'' read at P's value (from
    its root, no square root of its own).

    With `reuse`, and the free set I that of the factor in hand (fset: 1.0 on the inputs it is of),
    the matrix is that factor's (of an earlier iterate's curvatures fcurv: a simplified Newton step,
    where they have hardly moved); else it is factorised (power_factor). When every input is free,
    hd receives Hd from the system solved, Hd = rhs − diag(fcurv)·d, without a product by H.
    Returns (2: the factor in hand, 1: factorised, or 0: the factorisation failed, power_qp sweeps
    instead; and whether hd holds Hd)."""
    m = x.shape[0]
    nf, same = power_newton_points(gr, lo, hi, w, c_rev, e, x, rt, hmax, fset, d, rhs, curv, free, scratch)
    newton = nf >= 0
    fixed = False
    if not newton:
        nf, fixed, same = power_points(G, lo, hi, w, c_rev, e, x, hmax, fset, d, rhs, curv, free)
    same = same and reuse
    if fixed:
        for a in range(nf):
            i = free[a]
            acc = rhs[a]
            for j in range(m):
                if curv[j] < 0.0:
                    acc -= H[i, j] * d[j]
            rhs[a] = acc
    if not same:
        for i in range(m):
            fset[i] = 1.0 if curv[i] >= 0.0 else 0.0
            fcurv[i] = curv[i]
        if not power_factor(H, curv, free, nf, L, inv):
            fset[0] = -1.0  # no factor in hand
            return 0, False
    if not fixed:
        for i in range(m):
            hd[i] = rhs[i]
    power_solve(L, inv, nf, rhs)
    for a in range(nf):
        d[free[a]] = rhs[a]
    if newton:
        power_correct(L, inv, d[:m], rhs, hd, scratch)
        if e < 2.0 and power_stop_at_zero(x, d):
            return (2 if same else 1), False
    if not fixed:
        for i in range(m):
            hd[i] -= fcurv[i] * d[i]
    return (2 if same else 1), not fixed


def power_stop_at_zero(x, d):
    """A Newton step on J (power_newton_points) that takes an input across 0 stops that input at
    0 (for e < 2, the caller's test: from e = 2 on φ'' is finite at 0, and a step across it is
    Newton's own): there φ'' is infinite, and Newton's model of c|t|^e past it sends t to about −t (for
    |t|^1.5 exactly −t), so that an input whose optimum is near 0 swung from side to side and the
    residual fell by a percent an iteration (the sine at α 0.01, β 1e-4, γ 0.005: 130 iterations
    at the cap; stopped at 0, the prox-point step from there ends in 9). True when an input was
    stopped (d then no longer solves the system: its Hd is not known)."""
    stopped = False
    for i in range(x.shape[0]):
        t = x[i]
        if t != 0.0 and (t > 0.0) != (t + d[i] > 0.0):
            d[i] = -t
            stopped = True
    return stopped


def power_correct(L, inv, d, rhs, hd, coef):
    """Chebyshev's correction of power_newton_points' Newton step d (every input free): the step to
    second order, d + δ with M δ = −½·wφ‴(x)·d² (M the matrix of d's system, by the factor in hand;
    −½wφ‴ = ½(2 − e)·wφ''/x = coef): the error after the step of order three in the distance to
    the optimum, not two (from the last solution's neighbourhood the residual then falls ~1e-2 →
    ~1e-6 → ~1e-15 in two steps, not three). Taken when |δ_i| ≤ |d_i|/2, and then hd (the
    right-hand side of d's system: power_direction) takes the correction's."""
    m = d.shape[0]
    for i in range(m):
        rhs[i] = coef[i] * d[i] * d[i]
    power_solve(L, inv, m, rhs)
    for i in range(m):
        if not abs(rhs[i]) <= 0.5 * abs(d[i]):
            return
    for i in range(m):
        t = coef[i] * d[i] * d[i]
        d[i] += rhs[i]
        hd[i] += t


def power_search(H, G, lo, hi, w, c_rev, e, x, rt, d, xt, rtt, hd, bound, scale, known, gr):
    """The point xt = clip(x + α d) for α = 1, ½, … ⅟16 with its roots rtt and hd = H(xt − x), and
    its KKT residual (power_residual): the whole step when its residual is at most `bound` (power_qp
    gives half the least residual so far, so that such steps drive the residual to 0), else the
    first at which J does not rise. With `known`, hd holds Hd (power_direction), which serves for
    the whole step when no input clips. J's change is computed from the step, not as a difference
    of two J: (xt − x)·(G + ½hd) + w·Σ(φ(xt) − φ(x)). Returns (1, residual) with xt, (0, 0) when
    none, (−1, 0) on a non-finite change."""
    m = x.shape[0]
    alpha = 1.0
    for k in range(5):  # the whole step, then halved up to four times, while J rises
        inside = known and k == 0
        for i in range(m):
            t = x[i] + alpha * d[i]
            inside = inside and lo <= t <= hi
            t = lo if t < lo else (hi if t > hi else t)
            xt[i] = t
            rtt[i] = rt[i] if t == x[i] else power_root(t, e)
        if not inside:
            power_moved(H, x, xt, hd)
        res = power_residual(G, hd, 1.0, lo, hi, w, c_rev, e, xt, rtt, scale, gr) if k == 0 else 0.0
        if k == 0 and res <= bound:
            return 1, res
        change = 0.0
        for i in range(m):
            di = xt[i] - x[i]
            if di != 0.0:
                change += di * (G[i] + 0.5 * hd[i]) + w * power_change_roots(xt[i], x[i], rtt[i], rt[i], c_rev, e)
        if not math.isfinite(change):
            return -1, 0.0
        if change <= 0.0:
            return 1, (res if k == 0 else power_residual(G, hd, 1.0, lo, hi, w, c_rev, e, xt, rtt, scale, gr))
        alpha *= 0.5
    return 0, 0.0


def power_moved(H, x, xt, hd):
    """hd = H(xt − x), by H's rows (H is symmetric): the sums of the m rows side by side."""
    m = x.shape[0]
    for i in range(m):
        hd[i] = 0.0
    for j in range(m):
        dj = xt[j] - x[j]
        if dj != 0.0:
            for i in range(m):
                hd[i] += H[j, i] * dj


def power_start(H, g, lo, hi, e, x, last, warm, rt, G, centred, fset):
    """power_qp's start: x from the last solution (`warm`: its roots are those rt holds, its factor
    the one in hand; else none is: fset[0] = −1) or as given, in the box (a non-finite entry at 0),
    with its roots rt = |x|^(e−1) and G = Hx + g, or with `centred` G = H(x − g) (g then the
    minimiser of the quadratic part: one product by H, not two)."""
    m = x.shape[0]
    if not warm:
        fset[0] = -1.0
    for i in range(m):
        t = last[i] if warm else x[i]
        if warm and lo <= t <= hi:
            x[i] = t
            continue
        if not math.isfinite(t):
            t = 0.0
        t = lo if t < lo else (hi if t > hi else t)
        x[i] = t
        rt[i] = power_root(t, e)
    if centred:
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += H[i, j] * (x[j] - g[j])
            G[i] = acc
    else:
        for i in range(m):
            acc = g[i]
            for j in range(m):
                acc += H[i, j] * x[j]
            G[i] = acc


def residual_size(H, g, centred, x, s, hmax):
    """The size of the inputs the electrical cost's stopping test reads (power_qp, envelope_qp): the
    box's half-width s, but at most RESIDUAL_SIZE_CAP times the problem's own size, the larger of
    1 (in the input's unit), the plan's |g_i|/max H_ii (the size of H⁻¹g; with `centred` g is the
    quadratic part's minimiser y and the linear term −Hy, formed only when the box is that wide)
    and the start's |x_i|. On a box of sane width (within the cap of the plan) that is s, as it
    always was; on a box far wider than any input it would reach (±1e14 N around inputs of tens of
    newtons) a residual scaled by s alone passed at U = 0, and every step returned 0."""
    m = x.shape[0]
    size = 1.0
    for i in range(m):
        if abs(x[i]) > size:
            size = abs(x[i])
    if s <= RESIDUAL_SIZE_CAP * size:
        return s
    for i in range(m):
        gi = g[i]
        if centred:
            gi = 0.0
            for j in range(m):
                gi -= H[i, j] * g[j]
        gi = abs(gi) / hmax
        if gi > size:
            size = gi
    size *= RESIDUAL_SIZE_CAP
    return s if s < size else size


def power_qp(H, g, lo, hi, w, c_rev, e, x, work, free, max_iter, tol):
    """min ½xᵀHx + gᵀx + w·Σ φ(x_i) subject to lo ≤ x_i ≤ hi, φ(t) = t^e for t ≥ 0 and c_rev·|t|^e
    below (w ≥ 0, e > 1, c_rev = 1/ρ > 0; H positive definite): the electrical cost's step in the
    absolute inputs U. x holds the start (clipped into the box; a non-finite entry starts at 0) and
    receives the solution; `work` has q·(q + 13) + 1 floats (q = power_rows(m)) and keeps the last
    solution and the Newton matrix's factor from call to call (for the same H: with another the
    answer is still this problem's, from a poorer start; zero it), `free` m integers. When `work`
    holds a last solution, that is the start and x's is not read: the first step from it takes
    the factor in hand, the Newton matrix at the last solution (a free Newton step, from the last
    problem's optimum to first order at this one's).

    Semismooth Newton on the prox-gradient residual F(x) = x − P(x − λ(Hx + g)), P the prox of λwφ
    followed by the clip, λ = 1/max H_ii (power_direction). A step is taken whole if J does not
    rise, else halved up to four times (power_search), else one coordinate-descent sweep
    (power_sweep), which never raises J, is taken instead: the iteration converges from anywhere,
    superlinearly near the optimum. The roots |x_i|^(e−1) of the iterate are kept (rt), so that an
    iteration takes one square root per input for the prox and one per input and J evaluation.

    It stops one step after the KKT residual (power_residual) of the problem scaled to x ∈ [−1, 1]-sized
    inputs (x/s, s = max(|lo|, |hi|), at most 1e3 times the plan's size: residual_size) and a unit
    largest curvature (J/(s²·max H_ii)) is at most
    `tol` (the residual bounds the distance to the optimum only through H's condition number,
    ~6e3 here: a residual of 1e-10 alone left first moves up to 7e-8 N off; the step after it,
    superlinear, leaves them at rounding), or at once below tol/1000 (a start that meets it
    takes no step). Returns (QP_SOLVED, iterations), (QP_ITERATION_LIMIT, max_iter) or
    (QP_NON_FINITE, iterations) when the data or an iterate is not finite."""
    return power_qp_from(H, g, False, lo, hi, w, c_rev, e, x, work, free, max_iter, tol)


def power_qp_from(H, g, centred, lo, hi, w, c_rev, e, x, work, free, max_iter, tol):
    """power_qp, with `centred` on G = H(x − g) for g the quadratic part's minimiser (power_start)."""
    m = x.shape[0]
    q = power_rows(m)
    L, G = work[: q * q], work[q * q : q * (q + 1)]
    d = work[q * (q + 1) : q * (q + 2)]
    xt = work[q * (q + 2) : q * (q + 3)]
    rhs = work[q * (q + 3) : q * (q + 4)]
    curv = work[q * (q + 4) : q * (q + 5)]
    rt = work[q * (q + 5) : q * (q + 6)]
    rtt = work[q * (q + 6) : q * (q + 7)]
    hd = work[q * (q + 7) : q * (q + 8)]
    inv = work[q * (q + 8) : q * (q + 9)]
    fset = work[q * (q + 9) : q * (q + 10)]
    last = work[q * (q + 10) : q * (q + 11)]
    fcurv = work[q * (q + 11) : q * (q + 12)]
    gr = work[q * (q + 12) : q * (q + 13)]
    flag = q * (q + 13)  # 1.0: `last` holds the last solution, and L its Newton matrix's factor (fset)
    hmax, s = power_scale(H, lo, hi, w)
    if s < 0.0:
        return QP_NON_FINITE, 0
    warm = work[flag] == 1.0
    power_start(H, g, lo, hi, e, x, last, warm, rt, G, centred, fset)
    work[flag] = 0.0
    scale = 1.0 / (residual_size(H, g, centred, x, s, hmax) * hmax)
    done = False
    stale = False  # the last step was on the factor in hand
    own = False  # a factor made in this call in hand (Hd from its system: the last call's may be another H's)
    res = power_residual(G, G, 0.0, lo, hi, w, c_rev, e, x, rt, scale, gr)
    least = res
    for it in range(max_iter):
        if not math.isfinite(res):
            return QP_NON_FINITE, it
        if done or res <= 1e-3 * tol:
            power_keep(x, last, work, flag)
            return QP_SOLVED, it
        near = res <= tol
        reuse = (near and not stale) or (warm and it == 0)
        kind, known = power_direction(
            H, G, lo, hi, w, c_rev, e, x, rt, gr, hmax, L, inv, fset, d, rhs, curv, free, reuse, hd, fcurv, xt
        )
        stale = kind == 2
        own = own or kind == 1
        taken, moved = (
            power_search(H, G, lo, hi, w, c_rev, e, x, rt, d, xt, rtt, hd, 0.5 * least, scale, known and own, gr)
            if kind > 0
            else (0, 0.0)
        )
        if taken < 0:
            return QP_NON_FINITE, it + 1
        # then stop: a Newton step taken from within the tolerance is far closer than it (a failed line
        # search, and the coordinate sweep in its place, leave the point at the tolerance: go on)
        done = near and kind == 1 and taken > 0
        if taken > 0:
            power_take(x, rt, G, xt, rtt, hd)
            res = moved
        else:
            power_sweep(H, G, lo, hi, w, c_rev, e, x, rt)
            res = power_residual(G, G, 0.0, lo, hi, w, c_rev, e, x, rt, scale, gr)
        least = res if res < least else least
    power_keep(x, last, work, flag)
    return (QP_SOLVED if done else QP_ITERATION_LIMIT), max_iter


def power_scale(H, lo, hi, w):
    """(max H_ii, the box's half-width s = max(|lo|, |hi|)); s −1 when the data are not finite (or
    max H_ii ≤ 0). power_qp's scale is 1/(size·max H_ii), size = residual_size's (s on a sane box)."""
    hmax = 0.0
    for i in range(H.shape[0]):
        if H[i, i] > hmax:
            hmax = H[i, i]
    s = max(abs(lo), abs(hi))
    if not (math.isfinite(hmax) and hmax > 0.0 and math.isfinite(w) and math.isfinite(s)):
        return hmax, -1.0
    return hmax, s


def power_take(x, rt, G, xt, rtt, hd):
    """power_qp's step taken: x = xt with its roots, G += H(xt − x)."""
    for i in range(x.shape[0]):
        x[i] = xt[i]
        rt[i] = rtt[i]
        G[i] += hd[i]


def power_keep(x, last, work, flag):
    """power_qp's solution (or last iterate) kept in `last` as the next call's start (work[flag] = 1)."""
    for i in range(x.shape[0]):
        last[i] = x[i]
    work[flag] = 1.0


# ---------------------------------------------------------------------------------------------
# the electrical cost's step of a table map (cost.py's EnvelopeProblem): w·Σ P_env(U_i), P_env the
# lower convex envelope of the measured points, max_j (a_j u + b_j): piecewise linear, with its
# vertices V[0] < … < V[K] and slopes A[0] < … < A[K−1] (segment j on [V[j], V[j+1]])


def envelope_prox(v, c, V, A, K):
    """(t, where) for t = argmin ½(t − v)² + c·P_env(t) (c ≥ 0): soft thresholding by the slopes.
    t = v − c·A[j] when that lies in segment j (where = j); the vertex V[j] when the slope jump
    covers it, v − c·A[j] < V[j] < v − c·A[j−1] (where = −1 − j, a kink). Beyond the end vertices
    the end segments continue (the box lies within them)."""
    for j in range(K - 1):
        t = v - c * A[j]
        if t <= V[j + 1]:
            if j > 0 and t < V[j]:
                return V[j], -1 - j
            return t, j
    t = v - c * A[K - 1]
    if K > 1 and t < V[K - 1]:
        return V[K - 1], -K
    return t, K - 1


def envelope_slopes(t, V, A, K):
    """(left, right): P_env's one-sided slopes at t, equal inside a segment, A[j−1] and A[j] at an
    interior vertex V[j]."""
    for j in range(1, K):
        if t < V[j]:
            return A[j - 1], A[j - 1]
        if t == V[j]:
            return A[j - 1], A[j]
    return A[K - 1], A[K - 1]


def envelope_change(a, b, V, A, K):
    """P_env(a) − P_env(b) as the integral of its slope from b to a, segment by segment (no
    cancellation of two near values of P_env)."""
    left_end, right_end = (b, a) if a >= b else (a, b)
    s = 0.0
    for j in range(K):
        left = left_end if j == 0 else max(left_end, V[j])
        right = right_end if j == K - 1 else min(right_end, V[j + 1])
        if right > left:
            s += A[j] * (right - left)
    return s if a >= b else -s


def envelope_residual(G, lo, hi, w, V, A, K, x, scale):
    """The KKT residual of x with P_env's subgradient: where x_i can rise, J's right derivative
    G_i + w·right slope must be ≥ 0; where it can fall, its left derivative ≤ 0; the largest
    violation, times `scale` (NaN when x or G is not finite)."""
    worst = 0.0
    for i in range(x.shape[0]):
        if not (math.isfinite(x[i]) and math.isfinite(G[i])):
            return math.nan
        left, right = envelope_slopes(x[i], V, A, K)
        r = 0.0
        up = G[i] + w * right
        down = G[i] + w * left
        if x[i] < hi and up < 0.0:
            r = -up
        if x[i] > lo and down > r:
            r = down
        if r > worst:
            worst = r
    return worst * scale


def envelope_direction(H, G, lo, hi, w, V, A, K, x, hmax, L, inv, fset, d, rhs, curv, target, free):
    """envelope_qp's semismooth Newton direction d from x (G = Hx + g), λ = 1/hmax: an input whose
    prox P(x − λG) (envelope_prox, then the clip) is at a kink or a limit moves straight there
    (target, exact); the others, in a segment j where w·P_env is linear, solve H_II d_I =
    −(G + w·A[j])_I − H_IA d_A: the step to the minimiser of that assignment of pieces. The matrix
    is H's block on the free inputs alone, so the factor in hand (fset: 1.0 on its inputs, fset[0]
    < 0 for none) serves whenever the free set is the same, exactly. Returns 1, or 0 when the
    factorisation fails (envelope_qp sweeps instead)."""
    m = x.shape[0]
    nf = 0
    lam = 1.0 / hmax
    fixed = False
    same = fset[0] >= 0.0
    for i in range(m):
        p, where = envelope_prox(x[i] - lam * G[i], lam * w, V, A, K)
        if p <= lo or p >= hi or where < 0:  # P' = 0: straight to P's value
            t = lo if p <= lo else (hi if p >= hi else p)
            target[i] = t
            d[i] = t - x[i]
            curv[i] = -1.0
            fixed = True
            same = same and fset[i] == 0.0
        else:
            target[i] = math.nan
            d[i] = 0.0
            curv[i] = 0.0
            rhs[nf] = -(G[i] + w * A[where])
            free[nf] = i
            nf += 1
            same = same and fset[i] == 1.0
    if fixed:
        for a in range(nf):
            i = free[a]
            acc = rhs[a]
            for j in range(m):
                if curv[j] < 0.0:
                    acc -= H[i, j] * d[j]
            rhs[a] = acc
    if not same:
        for i in range(m):
            fset[i] = 1.0 if curv[i] >= 0.0 else 0.0
        if not power_factor(H, curv, free, nf, L, inv):
            fset[0] = -1.0  # no factor in hand
            return 0
    power_solve(L, inv, nf, rhs)
    for a in range(nf):
        d[free[a]] = rhs[a]
    return 1


def envelope_search(H, G, lo, hi, w, V, A, K, x, d, target, xt, hd):
    """The point xt = clip(x + α d) for α = 1, ½, … ⅟16 (at α = 1 the fixed inputs exactly at their
    target), the first at which J does not rise, with hd = H(xt − x); J's change from the step,
    (xt − x)·(G + ½hd) + w·Σ(P_env(xt) − P_env(x)) (envelope_change). Returns 1 with xt, 0 when none,
    −1 on a non-finite change."""
    m = x.shape[0]
    alpha = 1.0
    for _ in range(5):
        for i in range(m):
            if alpha == 1.0 and target[i] == target[i]:
                xt[i] = target[i]
            else:
                t = x[i] + alpha * d[i]
                xt[i] = lo if t < lo else (hi if t > hi else t)
        for i in range(m):
            hd[i] = 0.0
        for j in range(m):
            dj = xt[j] - x[j]
            if dj != 0.0:
                for i in range(m):
                    hd[i] += H[j, i] * dj
        change = 0.0
        for i in range(m):
            di = xt[i] - x[i]
            if di != 0.0:
                change += di * (G[i] + 0.5 * hd[i]) + w * envelope_change(xt[i], x[i], V, A, K)
        if not math.isfinite(change):
            return -1
        if change <= 0.0:
            return 1
        alpha *= 0.5
    return 0


def envelope_sweep(H, G, lo, hi, w, V, A, K, x):
    """One coordinate-descent sweep (each x_i to its exact minimiser with the others held:
    envelope_prox, then the clip), G = Hx + g kept up to date. J never rises."""
    m = x.shape[0]
    for i in range(m):
        h = H[i, i]
        t = envelope_prox(x[i] - G[i] / h, w / h, V, A, K)[0]
        t = lo if t < lo else (hi if t > hi else t)
        delta = t - x[i]
        if delta != 0.0:
            x[i] = t
            for j in range(m):
                G[j] += H[j, i] * delta


def envelope_qp(H, g, lo, hi, w, V, A, K, x, work, free, max_iter, tol):
    """min ½xᵀHx + gᵀx + w·Σ P_env(x_i) subject to lo ≤ x_i ≤ hi (w ≥ 0, P_env convex piecewise
    linear: K segments, vertices V, slopes A; H positive definite): a table map's electrical step
    in the absolute inputs U, as power_qp's for the power law. x holds the start (clipped into the
    box; a non-finite entry starts at 0) and receives the solution; `work` has q·(q + 9) floats (q = power_rows(m)) and
    keeps the factor of H's free block from call to call (for the same H: zero it for a new one),
    `free` m integers.

    Semismooth Newton on the prox-gradient residual (envelope_direction): each step solves the
    stationarity of one assignment of the inputs to segments, kinks and limits, so the iteration
    ends exactly, at the KKT point, once the assignment is right; a line search on J
    (envelope_search), else a coordinate-descent sweep (envelope_sweep), makes it converge from
    anywhere. It stops as power_qp does, on the KKT residual with P_env's subgradient
    (envelope_residual) in the same scaling: one step after it is at most `tol`, or at once below
    tol/1000. Returns (QP_SOLVED, iterations), (QP_ITERATION_LIMIT, max_iter) or (QP_NON_FINITE,
    iterations)."""
    m = x.shape[0]
    q = power_rows(m)
    L = work[: q * q]
    G = work[q * q : q * (q + 1)]
    d = work[q * (q + 1) : q * (q + 2)]
    xt = work[q * (q + 2) : q * (q + 3)]
    rhs = work[q * (q + 3) : q * (q + 4)]
    curv = work[q * (q + 4) : q * (q + 5)]
    target = work[q * (q + 5) : q * (q + 6)]
    hd = work[q * (q + 6) : q * (q + 7)]
    inv = work[q * (q + 7) : q * (q + 8)]
    fset = work[q * (q + 8) : q * (q + 9)]
    hmax, s = power_scale(H, lo, hi, w)
    finite = K > 0 and s >= 0.0
    for j in range(K):
        finite = finite and math.isfinite(A[j]) and math.isfinite(V[j]) and math.isfinite(V[j + 1])
    if not finite:
        return QP_NON_FINITE, 0
    for i in range(m):  # the start, in the box
        if not math.isfinite(x[i]):
            x[i] = 0.0
        x[i] = lo if x[i] < lo else (hi if x[i] > hi else x[i])
    scale = 1.0 / (residual_size(H, g, False, x, s, hmax) * hmax)
    for i in range(m):
        acc = g[i]
        for j in range(m):
            acc += H[i, j] * x[j]
        G[i] = acc
    done = False
    for it in range(max_iter):
        res = envelope_residual(G, lo, hi, w, V, A, K, x, scale)
        if not math.isfinite(res):
            return QP_NON_FINITE, it
        if done or res <= 1e-3 * tol:
            return QP_SOLVED, it
        taken = 0
        if envelope_direction(H, G, lo, hi, w, V, A, K, x, hmax, L, inv, fset, d, rhs, curv, target, free):
            taken = envelope_search(H, G, lo, hi, w, V, A, K, x, d, target, xt, hd)
        if taken < 0:
            return QP_NON_FINITE, it + 1
        done = res <= tol and taken > 0  # a Newton step taken from within the tolerance (as power_qp)
        if taken > 0:
            for i in range(m):
                x[i] = xt[i]
                G[i] += hd[i]
        else:
            envelope_sweep(H, G, lo, hi, w, V, A, K, x)
    return (QP_SOLVED if done else QP_ITERATION_LIMIT), max_iter


def power_qp_step(G, dstar, u_prev, lo, hi, w, c_rev, e, V, A, K, x, work, free, max_iter, tol):
    """The electrical cost's step from the MPC's unconstrained plan d* (= I_Δ ΔU*, kernel's plan
    form, with G = I_Δ⁻ᵀ H I_Δ⁻¹): in the inputs U = u(k−1) + d, the quadratic part is
    ½UᵀGU + g_Uᵀ U with g_U = −G (d* + u(k−1)·1), and the box lo ≤ U_i ≤ hi (u_min, u_max). x holds
    the warm start in U (the last sample's plan, shifted: `power_shift`) and receives the plan.
    K = 0: the power law (power_qp: w, c_rev, e); K > 0: a table map's envelope of K segments
    (envelope_qp: w, vertices V, slopes A; c_rev and e not read). Returns their (exit, iterations);
    `work` has power_work_size(m) floats (theirs, and g_U in its last m)."""
    m = dstar.shape[0]
    q = power_rows(m)
    g = work[q * (q + 13) + 1 : q * (q + 13) + 1 + m]
    if K > 0:
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc -= G[i, j] * (dstar[j] + u_prev)
            g[i] = acc
        return envelope_qp(G, g, lo, hi, w, V, A, K, x, work, free, max_iter, tol)
    for i in range(m):  # the quadratic part's minimiser u(k−1) + d*: G = H(U − that) at the start
        g[i] = dstar[i] + u_prev
    return power_qp_from(G, g, True, lo, hi, w, c_rev, e, x, work, free, max_iter, tol)


def power_shift(x):
    """The last sample's plan U as this sample's start: moved one place forward, the last input held."""
    m = x.shape[0]
    for i in range(m - 1):
        x[i] = x[i + 1]


def plan_target(n, m, D, DR, dx, ey, ut, preview, R, start, out):
    """The unconstrained plan d* = D (Δx, e_y, u(k−1) − u_trim) + D_R R(k+1) into out[:m] (D is
    m × (n + 2), D_R m × p, R(k+1) = R[start : start + p] with preview, else not read)."""
    for r in range(m):
        s = D[r, 0] * dx[0]
        for j in range(1, n):
            s += D[r, j] * dx[j]
        s = s + D[r, n] * ey + D[r, n + 1] * ut
        if preview:
            for j in range(DR.shape[1]):
                s += DR[r, j] * R[start + j]
        out[r] = s


def native_step(
    n, G, D, DR, dx, ey, ut, preview, R, up, lo, hi, w, c_rev, e, V, A, K, x, dstar, work, free, max_iter, tol
):
    """The `native` back-end's sample on the one-run path, as the compiled batch takes it: the plan
    d* (plan_target, R = R(k+1)), the warm start shifted (power_shift), the electrical step
    (power_qp_step: the power law for K = 0, a table map's envelope else); x receives the plan U.
    Returns (exit, iterations)."""
    m = dstar.shape[0]
    plan_target(n, m, D, DR, dx, ey, ut, preview, R, 0, dstar)
    power_shift(x)
    return power_qp_step(G, dstar, up, lo, hi, w, c_rev, e, V, A, K, x, work, free, max_iter, tol)


# ---------------------------------------------------------------------------------------------
# the compiled batch driver's loop (batch.py compiles it): here, since numba's cache follows the
# file of the function it compiles, so that it is renewed whenever any piece of the loop changes


class RunParams(NamedTuple):
    """The compiled loop's per-run parameters: row i of each array is run i (N runs; n the design
    model's states, M the largest control horizon, p the largest prediction horizon, K the
    increment's parameters, n² + 3n + 5). Every run of a call has the same n and plant kind."""

    gains: np.ndarray  # N × (n + 2): the first-move gains g_x (n), g_y, g_u of eq. 23
    preview_gains: np.ndarray  # N × p: g_R, on R(k+1) with reference preview
    preview: np.ndarray  # N bool: reference preview
    u_min: np.ndarray  # N: the input box's lower limit (−u_max for a symmetric box)
    u_max: np.ndarray  # N: its upper limit
    u_trim: np.ndarray  # N: the trim input
    exact: np.ndarray  # N bool: the run solves the box QP (else the clipped closed form)
    policy: np.ndarray  # N int: its failure policy (POLICY_CODES; the caller raises on POLICY_RAISE)
    plan_size: np.ndarray  # N int: m, the rows of its plan form used (the control horizon)
    plan_state: np.ndarray  # N × M × (n + 2): D of the plan form d* = D (Δx, e_y, u(k−1) − u_trim) + D_R R
    plan_preview: np.ndarray  # N × M × p (or × 1 without preview): D_R
    plan_hessian: np.ndarray  # N × M × M: G, the Hessian of the QP in d = I_Δ ΔU
    max_iter: np.ndarray  # N int: the box-QP (or electrical) step's iteration limit (qp_max_iter(m))
    electrical: np.ndarray  # N bool: an exact run with the electrical cost (power_qp_step, plan in U)
    power_weight: np.ndarray  # N: w = γ·Tc·k
    power_reverse: np.ndarray  # N: the reverse coefficient 1/ρ
    power_exponent: np.ndarray  # N: the power law's exponent e (1.5: momentum theory)
    power_tol: np.ndarray  # N: power_qp's KKT tolerance (POWER_TOL)
    power_segments: np.ndarray  # N int: K, a table map's envelope segments (0: the power law)
    power_vertices: np.ndarray  # N × (K_max + 1): the envelope's vertices V (N), the first K + 1 used
    power_slopes: np.ndarray  # N × K_max: its slopes A (W/N), the first K used
    increment: np.ndarray  # N × K: the state increment's parameters (the module docstring)
    plant_kind: np.ndarray  # N int: PLANT_HEAVE or PLANT_LINEAR (all runs the same)
    plant: np.ndarray  # N × 6 (heave): mass (with uncertainty), d1, d2, sample time, sub-steps, force
    plant_matrix: np.ndarray  # N × (n² + 2n) (linear): A_d (by rows), B_d, C
    x0: np.ndarray  # N × n: the initial state


class Signals(NamedTuple):
    """The runs' input signals, [i, k], a contiguous row per run."""

    reference: np.ndarray  # N × (n + p + 1): r(k), extended past the end for preview
    noise: np.ndarray  # N × n: the depth sensor's noise


class Outputs(NamedTuple):
    """The compiled loop's outputs, [i, k]: a diverged run's samples from `diverged` on are NaN."""

    z: np.ndarray  # the depth
    v: np.ndarray  # the depth's rate state (NaN when no state is)
    y: np.ndarray
    u: np.ndarray
    active: np.ndarray  # bool
    ok: np.ndarray  # bool
    iterations: np.ndarray  # int
    exits: np.ndarray  # int: the QP step's exit (QP_STATUS), QP_INTERIOR where none ran
    diverged: np.ndarray  # N int: the sample a run diverged at, −1 for none
    states: np.ndarray  # N × samples × n of a linear plant (N × samples × 0 for heave: z and v are its states)


class Scratch(NamedTuple):
    """The compiled loop's working arrays (`scratch`): the loop allocates nothing, so that numba
    compiles it without reference counting (counting the arrays handed to the QP step cost more
    than the step)."""

    z: np.ndarray  # N: the plant's depth
    v: np.ndarray  # N: the plant's heave velocity
    c1: np.ndarray  # N: d1/M
    c2: np.ndarray  # N: d2/M
    h: np.ndarray  # N: the RK4 sub-step
    inv_m: np.ndarray  # N: 1/M
    force: np.ndarray  # N: the heave plant's constant force (N, positive down)
    u_net: np.ndarray  # N: u(k) + the constant force, as the heave plant's step takes it
    u_prev: np.ndarray  # N: u(k−1)
    state: np.ndarray  # N × state_size(n): the increment's state
    working_set: np.ndarray  # N × M int: the QP's working set W
    plan: np.ndarray  # N × M: the QP's plan x
    unconstrained: np.ndarray  # N × M: the unconstrained plan d*
    free: np.ndarray  # N × M int: box_qp's free list
    work: np.ndarray  # N × max(qp_work_size(M), power_work_size(M)): box_qp's or power_qp_step's `work`
    state_row: np.ndarray  # state_size(n): one run's increment state
    plant_state: np.ndarray  # N × n: a linear plant's state
    x_row: np.ndarray  # n: one run's true state
    dx_row: np.ndarray  # n: one run's Δx
    next_row: np.ndarray  # n: a linear plant's next state


# compiled into each entry point, where its `kind` and the state count n are constants (so the
# loops over the states unroll); and the electrical step's per-iteration pieces (inlined, the step
# took 9 % less time than with them called)
INLINED = (
    "block_loop",
    "unpacked",
    "initial_state",
    "linear_state_ok",
    "linear_step",
    "output_of",
    "model_predict",
    "estimate_increment",
    "state_increment",
    "move_increment",
    "first_move",
    "plan_target",
    "power_root",
    "power_slope",
    "power_change_roots",
    "power_prox_root",
    "power_factor",
    "power_block_size",
    "power_factor_block",
    "power_factor_rows",
    "power_solve",
    "power_classify",
    "power_newton_points",
    "power_correct",
    "power_stop_at_zero",
    "power_point",
    "power_points",
    "power_direction",
    "power_search",
    "power_residual",
    "residual_size",
    "power_moved",
    "power_start",
    "power_scale",
    "power_take",
    "power_keep",
)
# every piece the compiled loop calls: the inlined ones and the rest (each name once)
JITTED = INLINED + (
    "state_ok",
    "plant_step",
    "qp_max_iter",
    "qp_work_size",
    "clip_input",
    "applied_input",
    "plan_active",
    "plan_feasible",
    "box_qp",
    "box_qp_step",
    "power_qp_max_iter",
    "power_rows",
    "power_work_size",
    "power_term",
    "power_change",
    "power_prox",
    "power_sweep",
    "power_qp",
    "power_qp_from",
    "power_qp_step",
    "power_shift",
    "envelope_prox",
    "envelope_slopes",
    "envelope_change",
    "envelope_residual",
    "envelope_direction",
    "envelope_search",
    "envelope_sweep",
    "envelope_qp",
)
# compiled on their own too (`compiled`): the one-run path's calls into the kernel
STANDALONE = ("native_step", "power_qp", "envelope_qp")

# The compiled batch's entry points, one per state kind the batch runs: the kind is a constant in
# each, so that its loop holds only that kind's increment (behind a run-time branch on the kind the
# loop runs at half the speed). Each is its own function for numba's cache.


def unpacked(kind, dims, P, sig, out, s):
    """block_loop on the records' fields."""
    block_loop(
        kind,
        dims,
        P.gains,
        P.preview_gains,
        P.preview,
        P.u_min,
        P.u_max,
        P.u_trim,
        P.exact,
        P.policy,
        P.plan_size,
        P.plan_state,
        P.plan_preview,
        P.plan_hessian,
        P.max_iter,
        P.electrical,
        P.power_weight,
        P.power_reverse,
        P.power_exponent,
        P.power_tol,
        (P.power_segments, P.power_vertices, P.power_slopes),
        P.increment,
        P.plant_kind,
        P.plant,
        P.plant_matrix,
        P.x0,
        sig.reference,
        sig.noise,
        out.z,
        out.v,
        out.y,
        out.u,
        out.active,
        out.ok,
        out.iterations,
        out.exits,
        out.diverged,
        out.states,
        s.z,
        s.v,
        s.c1,
        s.c2,
        s.h,
        s.inv_m,
        s.force,
        s.u_net,
        s.u_prev,
        s.state,
        s.working_set,
        s.plan,
        s.unconstrained,
        s.free,
        s.work,
        s.state_row,
        s.plant_state,
        s.x_row,
        s.dx_row,
        s.next_row,
    )


def kernel_true(params, signals, out, work, dims):
    unpacked(STATE_TRUE, dims, params, signals, out, work)


def kernel_model(params, signals, out, work, dims):
    unpacked(STATE_MODEL, dims, params, signals, out, work)


def kernel_measured(params, signals, out, work, dims):
    unpacked(STATE_MEASURED, dims, params, signals, out, work)


KERNELS = {STATE_TRUE: "kernel_true", STATE_MODEL: "kernel_model", STATE_MEASURED: "kernel_measured"}


@functools.lru_cache(maxsize=1)
def jit_options() -> dict:
    """numba's options for the kernel, with every piece of JITTED registered as jitable (once, here,
    for the batch's kernels and the one-run path's calls alike). numba is imported here, not with
    the package (an ImportError is the caller's to report).

    The loop allocates nothing, so it is compiled without numba's reference counting (`_nrt`),
    which otherwise counts every array handed to a function at every step; a numba that does not
    know the option compiles the same loop with counting (slower, the same numbers). numba's numpy
    error model: a division by zero gives inf or NaN, as in numpy, without a check before every
    division (the non-finite result is then a status: QP_NON_FINITE)."""
    from numba.core import options as numba_options
    from numba.extending import register_jitable

    options: dict = {"error_model": "numpy"}
    if hasattr(getattr(numba_options, "DefaultOptions", None), "_nrt"):
        options["_nrt"] = False
    for name in JITTED:  # the loop inlined into each kernel, where its state kind is a constant
        register_jitable(forceinline=name in INLINED, **options)(globals()[name])
    return options


@functools.cache
def compiled(name: str):
    """The kernel's function `name` (a KERNELS entry point or a STANDALONE one) compiled by numba,
    cached on disk beside this file."""
    import numba

    return numba.njit(cache=True, nogil=True, **jit_options())(globals()[name])


def scratch(N, n, M) -> Scratch:
    """block_loop's working arrays for N runs of n design states, M the largest control horizon
    (`Scratch`)."""
    runs = tuple(np.zeros(N) for _ in range(9))
    return Scratch._make(
        (
            *runs,
            np.zeros((N, state_size(n))),
            np.zeros((N, M), dtype=np.int64),
            np.zeros((N, M)),
            np.zeros((N, M)),
            np.zeros((N, M), dtype=np.int64),
            np.zeros((N, max(qp_work_size(M), power_work_size(M)))),
            np.zeros(state_size(n)),
            np.zeros((N, n)),
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
        )
    )


def block_loop(
    kind,
    dims,
    G4,
    GR,
    PRE,
    UMIN,
    UMAX,
    UTRIM,
    EXACT,
    POLICY,
    MM,
    D,
    DR,
    GD,
    MAXIT,
    POWER,
    PW,
    PC,
    PE,
    PTOL,
    TABLE,
    PARAMS,
    PKIND,
    PLANT,
    PMAT,
    X0,
    REF,
    NOISE,
    Z,
    V,
    Y,
    U,
    ACT,
    OK,
    ITERS,
    EXIT,
    DIVK,
    XS,
    z,
    v,
    c1,
    c2,
    h,
    inv_m,
    force,
    u_net,
    u_prev,
    S,
    W,
    X,
    DS,
    FREE,
    WORK,
    srow,
    XP,
    xrow,
    dx,
    xnext,
):
    """N runs of the state kind `kind` stepped together: the sample loop outside, the runs inside.
    Each sample first sets every run's input (the branches: preview, exact QP, divergence), then
    steps every run's plant: a heave plant one RK4 sub-step at a time in a loop over the runs that
    has no branch, which the compiler turns into vector instructions (the plant's serial RK4 chain
    would otherwise be most of a run's time), a linear plant by its matrices.

    Row i of a parameter array is run i: first-move gains G4 (g_x of the n states, g_y, g_u) and GR
    (on R(k+1), with preview PRE[i]), the input box [UMIN[i], UMAX[i]], trim, whether the run
    solves the box QP (EXACT[i], with its plan form in the first MM[i] rows of D, DR, GD, iteration
    limit MAXIT[i]) or, with POWER[i], the electrical cost's step (power_qp_step: weight PW[i],
    reverse coefficient PC[i], exponent PE[i], tolerance PTOL[i]; or a table map's envelope (TABLE: PK[i] > 0
    segments, vertices PV[i] and slopes PA[i]); its plan X[i] is in the inputs U,
    warm-started from the last sample's) and its failure policy (POLICY_CODES, which `applied_input` applies; the caller
    raises on POLICY_RAISE). Every
    run has the plant kind PKIND[0] and (heave) the sub-step count PLANT[0, 4]: the caller groups
    them so. Signals are [i, k] (REF, NOISE, outputs), a contiguous row per run. A run whose state
    leaves the runaway bounds stops: DIVK[i] is that sample (−1 for none), its samples from there
    on NaN. The arguments after XS are working arrays (`scratch`).

    The entry points (kernel_true, ...) take the records RunParams, Signals, Outputs and Scratch and
    hand their fields on here, one array an argument. A split of this loop into per-sample functions
    taking the records timed 25–50 % slower on the closed form (on a loaded machine, not confirmed),
    so it stays one function with plain array arguments (the 60-line rule's exception)."""
    N, n_samples = NOISE.shape
    PK, PV, PA = TABLE  # the table maps' envelopes: segments, vertices, slopes
    n = len(dims)  # a tuple of n zeros: n is a constant of the compilation (one per state count)
    p = GR.shape[1]
    K = PARAMS.shape[1]
    linear = N > 0 and PKIND[0] == PLANT_LINEAR
    substeps = int(PLANT[0, 4]) if N > 0 and not linear else 1
    for i in range(N):
        jz, jv = int(PARAMS[i, K - 2]), int(PARAMS[i, K - 1])  # the depth state and its rate (−1: none)
        for j in range(n):
            XP[i, j] = X0[i, j]
            xrow[j] = X0[i, j]
        initial_state(n, xrow, jz, jv, srow)
        for j in range(srow.shape[0]):
            S[i, j] = srow[j]
        z[i] = X0[i, jz]
        v[i] = X0[i, jv] if jv >= 0 else np.nan
        if not linear:  # the plant's numbers, as plant_step takes them
            inv_m[i] = 1.0 / PLANT[i, 0]
            c1[i] = PLANT[i, 1] * inv_m[i]
            c2[i] = PLANT[i, 2] * inv_m[i]
            h[i] = PLANT[i, 3] / substeps
            force[i] = PLANT[i, 5]
        DIVK[i] = -1
    for k in range(n_samples):
        for i in range(N):
            jv = int(PARAMS[i, K - 1])
            if linear:
                for j in range(n):
                    xrow[j] = XP[i, j]
                zi = output_of(PMAT[i], n * n + n, xrow, 0, n)
                within = linear_state_ok(n, xrow, zi, REF[i, k])
            else:
                zi = z[i]
                xrow[0] = zi
                xrow[1] = v[i]
                within = state_ok(zi, v[i], REF[i, k])
            if DIVK[i] < 0 and not within:
                DIVK[i] = k
            if DIVK[i] >= 0:
                Z[i, k] = V[i, k] = Y[i, k] = U[i, k] = np.nan
                for j in range(XS.shape[2]):
                    XS[i, k, j] = np.nan
                ACT[i, k], OK[i, k], ITERS[i, k], EXIT[i, k] = False, True, 0, QP_INTERIOR
                u_prev[i] = 0.0
                continue
            up = u_prev[i]
            y = zi + NOISE[i, k]
            yc = state_increment(kind, k, n, xrow, y, up, S[i], PARAMS[i], dx)
            acc = 0.0
            if PRE[i]:
                for j in range(p):
                    acc += GR[i, j] * REF[i, k + 1 + j]
                ey = yc
            else:
                ey = yc - REF[i, k]
            ul, um = UMIN[i], UMAX[i]
            u_closed = first_move(n, G4[i], dx, ey, acc, up, UTRIM[i])
            u = u_closed
            ok = True
            iters = 0
            active = False
            exit_ = QP_INTERIOR
            if EXACT[i]:
                m = MM[i]
                plan_target(n, m, D[i], DR[i], dx, ey, up - UTRIM[i], PRE[i], REF[i], k + 1, DS[i])
                if POWER[i]:  # the electrical cost (the `native` back-end): the plan in U
                    power_shift(X[i, :m])
                    exit_, iters = power_qp_step(
                        GD[i, :m, :m],
                        DS[i, :m],
                        up,
                        ul,
                        um,
                        PW[i],
                        PC[i],
                        PE[i],
                        PV[i],
                        PA[i],
                        PK[i],
                        X[i, :m],
                        WORK[i],
                        FREE[i, :m],
                        MAXIT[i],
                        PTOL[i],
                    )
                    if exit_ >= 0:
                        u = X[i, 0]
                        active = plan_active(X[i, :m], 0.0, ul, um)
                else:
                    exit_, iters = box_qp_step(
                        GD[i, :m, :m], DS[i, :m], ul - up, um - up, W[i, :m], X[i, :m], WORK[i], FREE[i, :m], MAXIT[i]
                    )
                    if exit_ == QP_SOLVED:
                        u = up + X[i, 0]
                    if exit_ >= 0:
                        active = plan_active(X[i, :m], up, ul, um)
                ok = exit_ >= 0
            u, clipped = applied_input(ok, POLICY[i], u, up, u_closed, ul, um)  # the failure policy, and clipping
            if not (EXACT[i] and ok):
                active = clipped
            Z[i, k] = zi
            V[i, k] = xrow[jv] if jv >= 0 else np.nan
            for j in range(XS.shape[2]):
                XS[i, k, j] = xrow[j]
            Y[i, k] = y
            U[i, k] = u
            ACT[i, k] = active
            OK[i, k] = ok
            ITERS[i, k] = iters
            EXIT[i, k] = exit_
            u_prev[i] = u
            if linear:  # a linear plant steps here, from the state it has in hand
                linear_step(n, xrow, u, PMAT[i], xnext)
                for j in range(n):
                    XP[i, j] = xnext[j]
        if not linear:
            for i in range(N):  # the thrust with the plant's constant force (its own loop: the plant's
                u_net[i] = u_prev[i] + force[i]  # loop below reads as few arrays as it did without it)
            for _ in range(substeps):  # one sub-step of every run at a time: a loop with no branch
                for i in range(N):
                    z[i], v[i] = plant_step(z[i], v[i], u_net[i], inv_m[i], c1[i], c2[i], h[i], 1, False, h, 0.0)
