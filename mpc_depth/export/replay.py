"""The compiled batch kernel's pieces on a recorded loop's inputs: the per-step cost the C step is
compared with.

`replay_loop` is block_loop's controller part for one run (kernel.py: state_increment, first_move,
the plan d*, box_qp_step, applied_input), over the measured depths (and states) and references the
C step got in the closed loop, in order: the same QPs, warm-started the same way. It is compiled by
numba with the kernel's pieces registered as the batch registers them (batch.compiled_kernel), one
entry point per state kind so that the kind is a constant, as in the batch's own entry points.
"""

from __future__ import annotations

import functools
import time

import numpy as np

from mpc_depth import kernel as core
from mpc_depth.kernel import (
    QP_ITERATION_LIMIT,
    QP_SOLVED,
    applied_input,
    box_qp_step,
    first_move,
    initial_state,
    state_increment,
)


def replay_loop(
    kind,
    dims,
    G4,
    GR,
    preview,
    u_trim,
    ul,
    um,
    exact,
    policy,
    D,
    DR,
    GD,
    max_iter,
    P,
    x0,
    X,
    Y,
    REF,
    U,
    S,
    W,
    XQ,
    DS,
    FREE,
    WORK,
    dx,
    xrow,
):
    """The controller's side of block_loop for one run over recorded inputs: X (samples × n, the
    state for `true`), Y (samples), REF (samples × p or × 1); the moves into U."""
    n = len(dims)
    K = P.shape[0]
    jz, jv = int(P[K - 2]), int(P[K - 1])
    m = DS.shape[0]
    p = GR.shape[0]
    for j in range(n):
        xrow[j] = x0[j]
    initial_state(n, xrow, jz, jv, S)
    up = 0.0
    for k in range(Y.shape[0]):
        for j in range(n):
            xrow[j] = X[k, j]
        yc = state_increment(kind, k, n, xrow, Y[k], up, S, P, dx)
        acc = 0.0
        if preview:
            for j in range(p):
                acc += GR[j] * REF[k, j]
            ey = yc
        else:
            ey = yc - REF[k, 0]
        u_closed = first_move(n, G4, dx, ey, acc, up, u_trim)
        u = u_closed
        ok = True
        if exact:
            ut = up - u_trim
            for r in range(m):
                s = D[r, 0] * dx[0]
                for j in range(1, n):
                    s += D[r, j] * dx[j]
                s = s + D[r, n] * ey + D[r, n + 1] * ut
                if preview:
                    for j in range(p):
                        s += DR[r, j] * REF[k, j]
                DS[r] = s
            exit_, iters = box_qp_step(GD, DS, ul - up, um - up, W, XQ, WORK, FREE, max_iter)
            if exit_ == QP_SOLVED:
                u = up + XQ[0]
            ok = exit_ != QP_ITERATION_LIMIT
        u, clipped = applied_input(ok, policy, u, up, u_closed, ul, um)
        U[k] = u
        up = u


def replay_true(*args):
    replay_loop(core.STATE_TRUE, *args)


def replay_model(*args):
    replay_loop(core.STATE_MODEL, *args)


def replay_measured(*args):
    replay_loop(core.STATE_MEASURED, *args)


def replay_kalman(*args):
    replay_loop(core.STATE_KALMAN, *args)


ENTRIES = {"true": "replay_true", "model": "replay_model", "measured": "replay_measured", "kalman": "replay_kalman"}


@functools.lru_cache(maxsize=1)
def compiled_replays() -> dict:
    """The replay's entry points compiled by numba (the kernel's pieces registered first)."""
    import numba
    from numba.extending import register_jitable

    from mpc_depth.loop.batch import compiled_kernel

    compiled_kernel()  # registers the kernel's pieces as jitable
    module = globals()
    register_jitable(forceinline=True)(replay_loop)
    return {kind: numba.njit(cache=True, nogil=True)(module[name]) for kind, name in ENTRIES.items()}


def kernel_replay_seconds(spec, run, repeats: int = 3) -> tuple[float, np.ndarray]:
    """The compiled kernel's time per step on the C loop's recorded inputs (median of `repeats`,
    after one call that compiles), and its moves."""
    n_samples = int(np.count_nonzero(~np.isnan(run.u)))
    n = spec.n
    m = max(spec.plan_size, 1)
    meas = run.measured[:n_samples]
    X = np.ascontiguousarray(meas[:, 1:] if spec.state == "true" else np.zeros((n_samples, n)))
    Y = np.ascontiguousarray(meas[:, 0])
    REF = np.ascontiguousarray(run.reference[:n_samples])
    GR = np.array(spec.preview_gains if spec.preview else [0.0])
    GD = np.ascontiguousarray(spec.plan_hessian if spec.exact else np.eye(1))
    D = np.ascontiguousarray(spec.plan_state if spec.exact else np.zeros((1, n + 2)))
    DR = np.ascontiguousarray(spec.plan_preview if (spec.exact and spec.preview) else np.zeros((m, 1)))
    entry = compiled_replays()[spec.state]
    U = np.zeros(n_samples)

    def call() -> float:
        args = (
            (0.0,) * n,
            np.array(spec.gains),
            GR,
            spec.preview,
            spec.u_trim,
            spec.u_min,
            spec.u_max,
            spec.exact,
            spec.policy,
            D,
            DR,
            GD,
            max(spec.max_iter, 1),
            np.array(spec.increment),
            np.array(spec.x0),
            X,
            Y,
            REF,
            U,
            np.zeros(core.state_size(n)),
            np.zeros(m, dtype=np.int64),
            np.zeros(m),
            np.zeros(m),
            np.zeros(m, dtype=np.int64),
            np.zeros(core.qp_work_size(m)),
            np.zeros(n),
            np.zeros(n),
        )
        t0 = time.perf_counter()
        entry(*args)
        return time.perf_counter() - t0

    call()  # compiles (or loads numba's cache)
    times = [call() for _ in range(repeats)]
    return float(np.median(times)) / max(n_samples, 1), U.copy()
