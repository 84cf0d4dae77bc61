"""The closed-form closed loop for many runs at once: a compiled loop (numba, optional) or the
cells stepped in lockstep with numpy arrays, each run with its own gains, limits and plant.

This is the same controller and plant as `simulate.run_loop` with the `closed` back-end (the
precomputed first-move gain of eq. 22, u clipped to ±u_max, RK4 sub-steps with u held); the tests
hold the two to 1e-9 on every sample. Features the fast path does not implement make
`unsupported_reason` name them, and callers then take the one-run path.

numba is an optional extra (`pip install 'mpc-depth[fast]'`); without it the numpy lockstep is used.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np

from .simulate import LoopInputs, Trajectory, loop_inputs

STATE_CODES = {"true": 0, "model": 1, "measured": 2}
# the fields the fast path implements; any other field of the plant or controller that is not at its
# default (e.g. one added later) sends the run to the one-run path
PLANT_FIELDS = {"mass", "linear_damping", "quadratic_damping", "uncertainty", "substeps"}
# (the Kalman filter's settings matter only with state: kalman, which the state check refuses; the
# power model only feeds the metrics, computed afterwards from u)
CONTROLLER_FIELDS = {"alpha", "beta", "prediction_horizon", "control_horizon", "u_max", "solver", "solver_options",
                     "state", "reference_preview", "on_failure", "kalman_process_std", "kalman_measurement_std",
                     "kalman_disturbance", "kalman_disturbance_std"}
SCENARIO_FIELDS = {"name", "description", "duration", "sample_time", "plant", "initial", "reference", "noise", "seed",
                   "controller", "compare", "baseline", "metrics", "power"}


@functools.lru_cache(maxsize=32)
def _defaults(model_class, known: frozenset) -> tuple:
    return tuple((name, info.get_default(call_default_factory=True))
                 for name, info in model_class.model_fields.items() if name not in known)


def _non_default(model, known: set[str]) -> list[str]:
    return [name for name, default in _defaults(type(model), frozenset(known)) if getattr(model, name) != default]


def unsupported_reason(scenario, settings) -> str | None:
    """Why the fast path cannot run this variant, or None when it can."""
    if settings.solver != "closed":
        return f"solver {settings.solver!r} (the fast path is the closed form)"
    if settings.state not in STATE_CODES:
        return f"controller.state {settings.state!r}"
    extra = ([f"controller.{n}" for n in _non_default(settings, CONTROLLER_FIELDS)]
             + [f"plant.{n}" for n in _non_default(scenario.plant, PLANT_FIELDS)]
             + _non_default(scenario, SCENARIO_FIELDS))
    if extra:
        return "fields the fast path does not implement: " + ", ".join(extra)
    return None


@dataclass(frozen=True)
class Case:
    """One closed-form run as numbers: gains, limit, plant, model, and its inputs."""

    gains: tuple[float, float, float, float]  # (x0, x1, y, u)
    gain_R: np.ndarray  # p, for reference preview
    u_max: float
    preview: bool
    model: tuple[float, float, float, float, float, float]  # a00 a01 a10 a11 b0 b1
    plant: tuple[float, float, float, float, int]  # mass (with uncertainty), d1, d2, sample time, substeps
    inputs: LoopInputs

    def key(self, reference: str, sigma: float, seed) -> tuple:
        """Equal keys: the same closed loop (given the reference spec, noise sigma and seed)."""
        i = self.inputs
        return (self.gains, self.gain_R.tobytes() if self.preview else b"", self.u_max, self.preview, self.model,
                self.plant, i.state, i.z0, i.v0, len(i.noise), reference, sigma, str(seed))


@functools.lru_cache(maxsize=256)
def _prediction(mass, d1, d2, ts, p, m):
    from .model import Vehicle, design_model
    from .prediction import prediction_matrices

    model = design_model(Vehicle(mass, d1, d2), ts)
    return model, prediction_matrices(model, p, m)


@functools.lru_cache(maxsize=4096)
def _gains(mass, d1, d2, ts, p, m, alpha, beta, u_max):
    from .qp import build_qp

    model, pred = _prediction(mass, d1, d2, ts, p, m)
    g = build_qp(pred, alpha, beta, u_max).first_move_gain()
    A, B = model.A.ravel(), model.B.ravel()
    return ((float(g.x[0]), float(g.x[1]), float(g.y), float(g.u)), g.R.copy(),
            tuple(float(a) for a in A) + (float(B[0]), float(B[1])))


def make_case(scenario, settings, seed=None) -> Case:
    pl = scenario.plant
    gains, gain_R, model = _gains(pl.mass, pl.linear_damping, pl.quadratic_damping, scenario.sample_time,
                                  settings.prediction_horizon, settings.control_horizon, settings.alpha,
                                  settings.beta, settings.u_max)
    return Case(gains=gains, gain_R=gain_R, u_max=float(settings.u_max), preview=bool(settings.reference_preview),
                model=model, plant=(pl.mass / (1.0 - pl.uncertainty), pl.linear_damping, pl.quadratic_damping,
                                    scenario.sample_time, int(pl.substeps)),
                inputs=loop_inputs(scenario, settings.state, settings.prediction_horizon, seed))


# ---------------------------------------------------------------------------------------------
# the compiled kernel (numba, when installed)


def _batch_kernel(G, GR, PRE, UMAX, MODEL, PLANT, STATE, Z0, V0, REF, NOISE, Z, V, Y, U, ACT):
    """The kernel for N runs stepped together (sample loop outside, runs inside), which lets the
    compiler overlap the runs' serial RK4 chains. Parameters: row i is run i; PRE[i] says whether run
    i previews the reference (then GR[i] holds its gains on R(k+1)). Signals are time-major, [k, i]
    (REF, NOISE and the outputs Z, V, Y, U, ACT), so the inner loop walks contiguous memory."""
    n, N = NOISE.shape
    p = GR.shape[1]
    z = Z0.copy()
    v = V0.copy()
    z_prev = z.copy()
    v_prev = v.copy()
    xm0 = z.copy()
    xm1 = v.copy()
    xm0_prev = z.copy()
    xm1_prev = v.copy()
    y_prev = np.zeros(N)
    vm_prev = V0.copy()
    u_prev = np.zeros(N)
    inv_m = 1.0 / PLANT[:, 0]
    c1 = PLANT[:, 1] * inv_m
    c2 = PLANT[:, 2] * inv_m
    for k in range(n):
        for i in range(N):
            zi = z[i]
            vi = v[i]
            y = zi + NOISE[k, i]
            st = STATE[i]
            if st == 0:
                dx0 = zi - z_prev[i]
                dx1 = vi - v_prev[i]
            elif st == 1:
                if k > 0:
                    t0 = MODEL[i, 0] * xm0[i] + MODEL[i, 1] * xm1[i] + MODEL[i, 4] * u_prev[i]
                    xm1[i] = MODEL[i, 2] * xm0[i] + MODEL[i, 3] * xm1[i] + MODEL[i, 5] * u_prev[i]
                    xm0[i] = t0
                dx0 = xm0[i] - xm0_prev[i]
                dx1 = xm1[i] - xm1_prev[i]
                xm0_prev[i] = xm0[i]
                xm1_prev[i] = xm1[i]
            else:
                if k == 0:
                    dx0 = 0.0
                    dx1 = 0.0
                else:
                    vm = (y - y_prev[i]) / PLANT[i, 3]
                    dx0 = y - y_prev[i]
                    dx1 = vm - vm_prev[i]
                    vm_prev[i] = vm
                y_prev[i] = y
            up = u_prev[i]
            if PRE[i]:
                acc = 0.0
                for j in range(p):
                    acc += GR[i, j] * REF[k + 1 + j, i]
                u = up + (G[i, 0] * dx0 + G[i, 1] * dx1 + G[i, 2] * y + acc + G[i, 3] * up)
            else:
                u = up + G[i, 0] * dx0 + G[i, 1] * dx1 + G[i, 2] * (y - REF[k, i]) + G[i, 3] * up
            um = UMAX[i]
            clipped = u > um or u < -um
            if clipped:
                u = um if u > 0 else -um
            Z[k, i] = zi
            V[k, i] = vi
            Y[k, i] = y
            U[k, i] = u
            ACT[k, i] = clipped
            z_prev[i] = zi
            v_prev[i] = vi
            substeps = int(PLANT[i, 4])
            h = PLANT[i, 3] / substeps
            h2 = 0.5 * h
            h6 = h / 6.0
            f = u * inv_m[i]
            a = c1[i]
            b = c2[i]
            for _ in range(substeps):
                a1 = f - (a + b * abs(vi)) * vi
                v2 = vi + h2 * a1
                a2 = f - (a + b * abs(v2)) * v2
                v3 = vi + h2 * a2
                a3 = f - (a + b * abs(v3)) * v3
                v4 = vi + h * a3
                a4 = f - (a + b * abs(v4)) * v4
                zi += h6 * (vi + 2.0 * (v2 + v3) + v4)
                vi += h6 * (a1 + 2.0 * (a2 + a3) + a4)
            z[i] = zi
            v[i] = vi
            u_prev[i] = u


def _numba_kernel():
    if os.environ.get("MPC_DEPTH_NO_NUMBA"):
        return None
    try:
        import numba
    except ImportError:
        return None
    return numba.njit(cache=True, nogil=True)(_batch_kernel)


_COMPILED = None
_COMPILED_READY = False


def compiled_kernel():
    """The numba-compiled kernel, or None without numba (or with MPC_DEPTH_NO_NUMBA set)."""
    global _COMPILED, _COMPILED_READY
    if not _COMPILED_READY:
        _COMPILED = _numba_kernel()
        _COMPILED_READY = True
    return _COMPILED


# ---------------------------------------------------------------------------------------------
# the numpy lockstep: every run of a batch one element of the arrays


def _lockstep(cases: list[Case]):
    n = len(cases[0].inputs.noise)
    N = len(cases)
    g = np.array([c.gains for c in cases]).T  # 4 × N
    u_max = np.array([c.u_max for c in cases])
    model = np.array([c.model for c in cases]).T
    plant = np.array([c.plant for c in cases]).T
    states = np.array([STATE_CODES[c.inputs.state] for c in cases])
    preview = np.array([c.preview for c in cases])
    noise = np.array([c.inputs.noise for c in cases])
    ref = np.array([c.inputs.reference[: n] for c in cases])
    substeps = plant[4].astype(int)
    inv_m = 1.0 / plant[0]
    c1, c2 = plant[1] * inv_m, plant[2] * inv_m
    h = plant[3] / substeps
    h2, h6 = 0.5 * h, h / 6.0
    ts = plant[3]
    # preview: the whole term gR·R(k+1) for every k, computed up front
    pre_term = np.zeros((N, n))
    for i in np.flatnonzero(preview):
        c = cases[i]
        p = len(c.gain_R)
        R = np.lib.stride_tricks.sliding_window_view(c.inputs.reference[1:n + p], p)[:n]
        pre_term[i] = R @ c.gain_R
    z = np.array([c.inputs.z0 for c in cases])
    v = np.array([c.inputs.v0 for c in cases])
    z_prev, v_prev = z.copy(), v.copy()
    xm0, xm1 = z.copy(), v.copy()
    xm0_prev, xm1_prev = z.copy(), v.copy()
    y_prev = np.zeros(N)
    vm_prev = v.copy()
    u_prev = np.zeros(N)
    Z, V, Y, U = (np.empty((N, n)) for _ in range(4))
    ACT = np.empty((N, n), dtype=bool)
    is_true, is_model, is_meas = states == 0, states == 1, states == 2
    max_sub = int(substeps.max())
    for k in range(n):
        y = z + noise[:, k]
        dx0 = z - z_prev
        dx1 = v - v_prev
        if is_model.any():
            if k > 0:
                t0 = model[0] * xm0 + model[1] * xm1 + model[4] * u_prev
                xm1 = model[2] * xm0 + model[3] * xm1 + model[5] * u_prev
                xm0 = t0
            dx0 = np.where(is_model, xm0 - xm0_prev, dx0)
            dx1 = np.where(is_model, xm1 - xm1_prev, dx1)
            xm0_prev, xm1_prev = xm0, xm1
        if is_meas.any():
            if k == 0:
                m0 = np.zeros(N)
                m1 = np.zeros(N)
            else:
                vm = (y - y_prev) / ts
                m0, m1 = y - y_prev, vm - vm_prev
                vm_prev = np.where(is_meas, vm, vm_prev)
            dx0 = np.where(is_meas, m0, dx0)
            dx1 = np.where(is_meas, m1, dx1)
            y_prev = y
        held = g[2] * (y - ref[:, k])
        if preview.any():
            held = np.where(preview, g[2] * y + pre_term[:, k], held)
        u = u_prev + g[0] * dx0 + g[1] * dx1 + held + g[3] * u_prev
        act = (u > u_max) | (u < -u_max)
        u = np.clip(u, -u_max, u_max)
        Z[:, k], V[:, k], Y[:, k], U[:, k], ACT[:, k] = z, v, y, u, act
        z_prev, v_prev = z, v
        f = u * inv_m
        z = z.copy()
        v = v.copy()
        for s in range(max_sub):
            live = s < substeps
            a1 = f - (c1 + c2 * np.abs(v)) * v
            v2 = v + h2 * a1
            a2 = f - (c1 + c2 * np.abs(v2)) * v2
            v3 = v + h2 * a2
            a3 = f - (c1 + c2 * np.abs(v3)) * v3
            v4 = v + h * a3
            a4 = f - (c1 + c2 * np.abs(v4)) * v4
            dz = h6 * (v + 2.0 * (v2 + v3) + v4)
            dv = h6 * (a1 + 2.0 * (a2 + a3) + a4)
            if live.all():
                z += dz
                v += dv
            else:
                z += np.where(live, dz, 0.0)
                v += np.where(live, dv, 0.0)
        u_prev = u
    return Z, V, Y, U, ACT


def run_cases(cases: list[Case], names: list[str] | None = None, method: str = "auto") -> list[Trajectory]:
    """Every case through the closed loop; `method` is auto (numba if installed), numba or numpy."""
    if not cases:
        return []
    names = names or ["mpc"] * len(cases)
    kernel = compiled_kernel() if method in ("auto", "numba") else None
    if method == "numba" and kernel is None:
        raise ImportError("the numba kernel needs numba: pip install 'mpc-depth[fast]'")
    by_length: dict[int, list[int]] = {}
    for i, c in enumerate(cases):
        by_length.setdefault(len(c.inputs.noise), []).append(i)
    result: list[Trajectory | None] = [None] * len(cases)
    for idx in by_length.values():
        group = [cases[i] for i in idx]
        Z, V, Y, U, ACT = _compiled_batch(kernel, group) if kernel is not None else _lockstep(group)
        for row, i in enumerate(idx):
            result[i] = _trajectory(names[i], cases[i], Z[row], V[row], Y[row], U[row], ACT[row])
    return result  # type: ignore[return-value]


def _compiled_batch(kernel, cases: list[Case]):
    N, n = len(cases), len(cases[0].inputs.noise)
    p = max(len(c.gain_R) for c in cases)
    GR = np.zeros((N, p))
    REF = np.zeros((n + p + 1, N))
    for i, c in enumerate(cases):
        GR[i, : len(c.gain_R)] = c.gain_R
        m = min(len(c.inputs.reference), n + p + 1)
        REF[:m, i] = c.inputs.reference[:m]
    out = [np.empty((n, N)) for _ in range(4)]
    ACT = np.empty((n, N), dtype=np.bool_)
    kernel(np.array([c.gains for c in cases]), GR, np.array([c.preview for c in cases]), np.array([c.u_max for c in cases]),
           np.array([c.model for c in cases]), np.array([c.plant for c in cases], dtype=float),
           np.array([STATE_CODES[c.inputs.state] for c in cases]), np.array([c.inputs.z0 for c in cases]),
           np.array([c.inputs.v0 for c in cases]), REF, np.ascontiguousarray(np.array([c.inputs.noise for c in cases]).T),
           *out, ACT)
    return tuple(a.T for a in (*out, ACT))


def _trajectory(name, case, Z, V, Y, U, A) -> Trajectory:
    # contiguous copies: numpy's reductions (u @ u) sum a strided row in another order, and the
    # metrics must not depend on how many runs shared the batch
    Z, V, Y, U = (np.ascontiguousarray(a) for a in (Z, V, Y, U))
    n = len(Z)
    return Trajectory(name=name, t=case.inputs.t.copy(), r=case.inputs.reference[:n].copy(), z=Z, v=V, y=Y, u=U,
                      solve_time=np.full(n, np.nan), ok=np.ones(n, dtype=bool), iterations=np.zeros(n, dtype=int),
                      active=np.asarray(A, dtype=bool), status=["solved"] * n)
