"""A small mutation pass over the numerical core: plausible single-line bugs, one at a time.

Each mutant replaces one exact snippet of one line of a module (the snippet must occur exactly once),
runs the tests that cover that module, and counts the mutant caught when they fail. The module is
restored from git after every mutant (`git checkout -- FILE`), and its compiled bytecode removed so
that no stale .pyc is imported. Mutants the suite cannot tell from the original (same behaviour) are
listed in EQUIVALENT with the reason; they are reported apart and not counted against the score.

    nice -n 19 .venv/bin/python tools/mutate.py              # all mutants, a table and the score
    .venv/bin/python tools/mutate.py --check                 # only check that every mutant applies
    nice -n 19 .venv/bin/python tools/mutate.py -k qp -k plant --json out.json
    nice -n 19 .venv/bin/python tools/mutate.py --auto 150 --seed 0   # a random sample of operator swaps

Besides the hand-written list (MUTANTS), `--auto N` draws N mutants at random from every operator,
comparison, boolean and small-number token of the same modules (only noise_seed and seed_for in
sweep.py), one token each: + ↔ −, * ↔ /, < ↔ <=, == ↔ !=, and ↔ or, min ↔ max, True ↔ False, n → n + 1,
... Nobody picked those, so they check the suite against bugs its author did not think of.

It refuses to run when a target module has uncommitted changes (it restores modules from git).
Not part of CI: it takes about half an hour on two cores.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from mpc_depth.moved import MOVED

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable


@dataclass(frozen=True)
class Mutant:
    path: str  # relative to the repository root
    old: str  # an exact snippet, occurring once in the file (or the token at `at`)
    new: str
    what: str  # the bug it stands for
    at: tuple[int, int] | None = None  # (line, column) of the token, for the generated mutants


# where each module the mutants name (by its 0.1 name, the keys of TESTS) lives in the layered package:
# the package's own map of moved modules, and the sweep package and the frontier module (whose 0.1 names are
# the API's functions)
HOME = {old.split(".", 1)[1]: new.split(".", 1)[1].replace(".", "/") for old, new in MOVED.items()} | {
    "sweep": "studies/sweep",
    "frontier": "studies/frontier",
}


def path_of(module: str) -> str:
    """`qp` -> mpc_depth/control/qp.py; `solvers/base.py` -> mpc_depth/control/solvers/base.py."""
    head, _, rest = module.partition("/")
    home = HOME.get(head, head)
    return f"mpc_depth/{home}/{rest}" if rest else f"mpc_depth/{home}.py"


def m(module: str, old: str, new: str, what: str) -> Mutant:
    return Mutant(path_of(module), old, new, what)


def at_path(path: str, old: str, new: str, what: str) -> Mutant:
    """A mutant of a module by its path (one without a 0.1 name, as config/backends.py)."""
    return Mutant(path, old, new, what)


MUTANTS: list[Mutant] = [
    # --- model.py: eq. 27 linearised, exact ZOH --------------------------------------------------------
    m(
        "model",
        "self.linear_damping + 2.0 * self.quadratic_damping",
        "self.linear_damping + self.quadratic_damping",
        "linearisation at speed without the factor 2 of d/dv (d2 |v| v)",
    ),
    m("model", "[0.0, -damping / self.mass]]", "[0.0, damping / self.mass]]", "damping with the wrong sign"),
    m(
        "model",
        "b_c = np.array([[0.0], [1.0 / self.mass]])",
        "b_c = np.array([[1.0 / self.mass], [0.0]])",
        "the input drives the depth, not the velocity",
    ),
    m("model", "block[:n, n:] = b_c", "block[n:, :n] = b_c.T", "B placed below A in the ZOH block"),
    m("model", "phi = expm(block * sample_time)", "phi = expm(block) * sample_time", "sample time outside expm"),
    m("model", "return phi[:n, :n], phi[:n, n:]", "return phi[:n, :n], b_c * sample_time", "Euler B instead of ZOH"),
    m("model", "C=np.array([[1.0, 0.0]])", "C=np.array([[0.0, 1.0]])", "velocity measured instead of depth"),
    m(
        "model",
        "zoh(*vehicle.continuous(velocity), sample_time)",
        "zoh(*vehicle.continuous(), sample_time)",
        "linearisation point ignored",
    ),
    # --- prediction.py: S_u, S_x, I_c, I_Δ (eqs. 6, 15-17) --------------------------------------------
    m("prediction", "if not (1 <= m <= p):", "if not (1 <= m < p):", "m = p refused"),
    m("prediction", "powers[i] = (C @ a_pow).ravel()", "powers[i] = (C @ a_pow @ A).ravel()", "S_x one power too high"),
    m(
        "prediction",
        "markov[i] = (C @ a_pow @ B).item()",
        "markov[i] = (C @ a_pow @ A @ B).item()",
        "Markov parameters one power too high",
    ),
    m("prediction", "step_resp = np.cumsum(markov)", "step_resp = markov", "S_u from impulse instead of step response"),
    m("prediction", "S_x = np.cumsum(powers, axis=0)", "S_x = powers", "S_x without the running sum"),
    m("prediction", "S_u[j:, j] = step_resp[: p - j]", "S_u[j:, j] = step_resp[j:]", "S_u columns shifted wrongly"),
    m("prediction", "I_c=np.ones((p, 1))", "I_c=np.zeros((p, 1))", "I_c forgotten"),
    m(
        "prediction",
        "I_delta=np.tril(np.ones((m, m)))",
        "I_delta=np.triu(np.ones((m, m)))",
        "I_Δ upper instead of lower",
    ),
    # --- qp.py: H, q, bounds, closed form (eqs. 19-23) ----------------------------------------------------
    m("qp", "u_trim=float(u_trim),", "u_trim=0.0,", "build_qp drops the trim"),
    m(
        "qp",
        "a**2 * np.eye(SuSu.shape[0])",
        "a * np.eye(SuSu.shape[0])",
        "ΔU weighted by α instead of α²",
    ),
    m(
        "qp",
        "            I_d.T @ I_d,\n",
        "            I_d @ I_d.T,\n",
        "energy term of H transposed",
    ),
    m(
        "qp",
        "return 0.5 * (H + np.swapaxes(H, -1, -2)), 2.0",
        "return 0.5 * (H + H), 2.0",
        "symmetrisation dropped",
    ),
    m(
        "qp",
        "            2.0 * S_u.T @ pred.S_x,",
        "            -2.0 * S_u.T @ pred.S_x,",
        "sign of the Δx term of q",
    ),
    m(
        "qp",
        "2.0 * S_u.T @ pred.I_c.ravel(),",
        "S_u.T @ pred.I_c.ravel(),",
        "factor 2 lost in the y term",
    ),
    m(
        "qp",
        "            -2.0 * S_u.T,\n",
        "            2.0 * S_u.T,\n",
        "sign of the reference term",
    ),
    m(
        "qp",
        "I_d.T @ np.ones(I_d.shape[0]),",
        "I_d @ np.ones(I_d.shape[0]),",
        "I_Δ instead of I_Δᵀ in F (eq. 21)",
    ),
    m(
        "qp",
        "2.0 * b[..., 0] * Id_1",
        "2.0 * a[..., 0] * Id_1",
        "α instead of β in F",
    ),
    m(
        "qp",
        "self.q_u * (u_prev - self.u_trim)\n        if",
        "self.q_u * (u_prev + self.u_trim)\n        if",
        "trim with the wrong sign in linear_term",
    ),
    m(
        "qp",
        "return q - self.q_y * float(reference)",
        "return q + self.q_y * float(reference)",
        "held reference with the wrong sign",
    ),
    m(
        "qp",
        "np.array((*dx, y - r, u_prev - self.u_trim))",
        "np.array((*dx, r - y, u_prev - self.u_trim))",
        "held error with the wrong sign on the per-step path",
    ),
    m(
        "qp",
        "np.array((*dx, y - r, u_prev - self.u_trim))",
        "np.array((*dx[::-1], y - r, u_prev - self.u_trim))",
        "Δz and Δv swapped on the per-step path",
    ),
    m("qp", "ones * (self.lower - u_prev)", "ones * (self.lower + u_prev)", "lower bound shifted the wrong way"),
    m("qp", "ones * (self.u_max - u_prev)", "ones * (self.u_max + u_prev)", "upper bound shifted the wrong way"),
    m(
        "qp",
        "return -_cho_solve(self._chol,",
        "return _cho_solve(self._chol,",
        "closed form without the minus",
    ),
    m(
        "qp",
        "return float(0.5 * dU @ self.H @ dU + q @ dU)",
        "return float(dU @ self.H @ dU + q @ dU)",
        "cost without the ½",
    ),
    m(
        "qp",
        "e1[..., 0, 0] = 1.0",
        "e1[..., 1, 0] = 1.0",
        "second move taken as the first",
    ),
    m(
        "qp",
        'np.einsum("ij,ij->i", row, q_u),',
        'np.einsum("ij,j->i", row, q_y),',
        "u(k−1) gain from the y column",
    ),
    m(
        "qp",
        '        np.einsum("ij,jk->ik", row, Q_r),',
        '        -np.einsum("ij,jk->ik", row, Q_r),',
        "preview gain with the wrong sign",
    ),
    m(
        "qp",
        "stationarity = np.abs(grad + self.A.T @ lam).max()",
        "stationarity = np.abs(grad - self.A.T @ lam).max()",
        "KKT stationarity with the multipliers' sign flipped",
    ),
    m("qp", "at_lower = Ax <= lower + tol", "at_lower = Ax <= lower - tol", "lower bound never seen active"),
    m("qp", "float((Ax - upper).max())", "float((upper - Ax).max())", "primal residual of the upper bound inverted"),
    # --- solvers/ ------------------------------------------------------------------------------------------
    at_path(
        "mpc_depth/config/backends.py",
        '"daqp", ".daqp_", "DAQPBackend", "daqp"',
        '"daqp", ".osqp_", "OSQPBackend", "daqp"',
        "the registry builds OSQP for daqp",
    ),
    at_path(
        "mpc_depth/config/backends.py",
        '"closed", ".closed", "ClosedForm", "numpy", False,',
        '"closed", ".closed", "ClosedForm", "numpy", True,',
        "the closed form listed as exact",
    ),
    m(
        "solvers/__init__.py",
        "    info = REGISTRY[name]\n    if package_version(info.package) is None:",
        "    info = REGISTRY[name]\n    if package_version(info.package) is not None:",
        "installed back-ends refused",
    ),
    m("solvers/osqp_.py", '"eps_abs": 1e-12,', '"eps_abs": 1e-3,', "OSQP at its loose default tolerance"),
    m(
        "solvers/osqp_.py",
        "sp.csc_matrix(np.triu(qp.H)), np.zeros(m)",
        "sp.csc_matrix(np.tril(qp.H)), np.zeros(m)",
        "OSQP handed the lower triangle (it reads the upper)",
    ),
    m("solvers/osqp_.py", "s.update(q=q, l=lower, u=upper)", "s.update(q=q, l=upper, u=lower)", "OSQP bounds swapped"),
    m("solvers/osqp_.py", "x=np.array(res.x) if ok else None,", "x=np.array(res.x),", "a failed OSQP solve hands on x"),
    m(
        "solvers/clarabel_.py",
        "b=np.concatenate([upper, -lower]))",
        "b=np.concatenate([upper, lower]))",
        "Clarabel's lower bound without its sign",
    ),
    m("solvers/clarabel_.py", "G = np.vstack([qp.A, -qp.A])", "G = np.vstack([qp.A, qp.A])", "Clarabel's cone rows"),
    m(
        "solvers/daqp_.py",
        "model.update(f=q, bupper=upper, blower=lower)",
        "model.update(f=q, bupper=lower, blower=upper)",
        "DAQP bounds swapped",
    ),
    m("solvers/daqp_.py", "ok = exitflag == 1 and", "ok = exitflag != 0 and", "DAQP failures counted as solved"),
    m("solvers/closed.py", "x = self._qp.unconstrained(q)", "x = -self._qp.unconstrained(q)", "closed form negated"),
    m(
        "solvers/base.py",
        "return {**defaults, **options}",
        "return {**options, **defaults}",
        "defaults override the user's solver options",
    ),
    m(
        "solvers/base.py",
        "unknown = sorted(set(options) - allowed)",
        "unknown = sorted(allowed - set(options))",
        "unknown options computed backwards",
    ),
    # --- controller.py ------------------------------------------------------------------------------------
    m(
        "kernel",
        "u = u_prev if policy == POLICY_HOLD else u_closed",
        "u = 0.0 if policy == POLICY_HOLD else u_closed",
        "hold applies 0 instead of u(k−1)",
    ),
    m(
        "kernel",
        "    return u_prev + move_increment(n, g, dx, ey, ref_term, u_prev, u_trim)",
        "    return move_increment(n, g, dx, ey, ref_term, u_prev, u_trim)",
        "fallback applies Δu instead of u",
    ),
    m(
        "kernel",
        "g[n + 1] * (u_prev - u_trim)",
        "g[n + 1] * u_prev",
        "the hot path ignores u_trim",
    ),
    m(
        "kernel",
        "u_max * high + u_min * low, clipped",
        "u_max * high + u_max * low, clipped",
        "clipping a negative input to +u_max",
    ),
    m(
        "kernel",
        "clipped = high | low",
        "clipped = high",
        "negative saturation not clipped",
    ),
    m(
        "kernel",
        "        if not math.isfinite(u):\n            u = u_prev",
        "        if not math.isfinite(u):\n            u = 0.0",
        "a non-finite fallback applies 0 instead of u(k−1)",
    ),
    m(
        "controller",
        "applied_input(True, self._policy, u_prev + float(x[0]),",
        "applied_input(True, self._policy, float(x[0]),",
        "QP path applies Δu instead of u",
    ),
    m(
        "kernel",
        "high = (u_max - ACTIVE_MARGIN) - u_prev",
        "high = (u_max + ACTIVE_MARGIN) - u_prev",
        "the plan is never seen on the box",
    ),
    m(
        "controller",
        "list(accumulate(x.tolist())), u_prev, self.u_min",
        "x.tolist(), u_prev, self.u_min",
        "the plan's inputs without the running sum",
    ),
    m("controller", "float(self._gR @ reference)", "float(self._gR @ reference[::-1])", "preview reversed"),
    m(
        "controller",
        "return y - reference, 0.0",
        "return reference - y, 0.0",
        "closed_form_move error with the wrong sign",
    ),
    m("controller", "lower, upper = qp.bounds(u_prev)", "lower, upper = qp.bounds(0.0)", "QP bounds as if u(k−1) = 0"),
    m(
        "controller",
        'if self.on_failure == "raise":\n            raise SolverFailedError(f"{self.solver} failed',
        'if self.on_failure == "hold":\n            raise SolverFailedError(f"{self.solver} failed',
        "hold raises, raise holds",
    ),
    m(
        "controller",
        'if self.on_failure == "raise":\n            raise SolverFailedError(f"native failed',
        'if self.on_failure == "hold":\n            raise SolverFailedError(f"native failed',
        "native: hold raises, raise holds",
    ),
    m("controller", 'u_trim=getattr(settings, "u_trim", 0.0)', "u_trim=0.0", "the scenario's u_trim dropped"),
    m(
        "controller",
        "        return first_move(self._n, self._g, dx, ey, ref_term, u_prev, self.u_trim)",
        "        return move_increment(self._n, self._g, dx, ey, ref_term, u_prev, self.u_trim)",
        "preview path applies Δu instead of u",
    ),
    m(
        "kernel",
        "    s = g[0] * dx[0]\n    for j in range(1, n):\n        s += g[j] * dx[j]\n    return s + g[n]",
        "    s = g[0] * dx[1]\n    for j in range(1, n):\n        s += g[j] * dx[j - 1]\n    return s + g[n]",
        "hot path swaps Δz and Δv",
    ),
    # --- plant.py: RK4 on eq. 27, noise ----------------------------------------------------------------------
    m(
        "plant",
        "self.mass = float(mass) / (1.0 - float(uncertainty))",
        "self.mass = float(mass) * (1.0 - float(uncertainty))",
        "uncertainty makes the plant lighter",
    ),
    m("plant", "if not uncertainty < 1.0:", "if not uncertainty <= 1.0:", "x = 1 accepted (infinite mass)"),
    m(
        "kernel",
        "    h2 = 0.5 * h\n    h6 = h / 6.0",
        "    h2 = h\n    h6 = h / 6.0",
        "RK4 half step as a full step",
    ),
    m(
        "kernel",
        "    h6 = h / 6.0\n",
        "    h6 = h / 3.0\n",
        "RK4 weights over 3 instead of 6",
    ),
    m(
        "kernel",
        "a2 = fm - (c1 + c2 * abs(r)) * r",
        "a2 = fm - (c1 + c2 * r) * r",
        "|v| lost in one RK4 stage",
    ),
    m(
        "kernel",
        "v4 = v + h * a3",
        "v4 = v + h2 * a3",
        "last RK4 stage at h/2",
    ),
    m(
        "kernel",
        "z = z + h6 * (v + 2.0 * (v2 + v3) + v4)",
        "z = z + h6 * (v + 2.0 * (v2 + v3) + v3)",
        "RK4 depth update with a stage repeated",
    ),
    m(
        "kernel",
        "v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)",
        "v = v + h6 * (a1 + 2.0 * (a2 + a3) + a3)",
        "RK4 velocity update with a stage repeated",
    ),
    m(
        "plant",
        "            self.quadratic_damping * inv_m,\n",
        "            self.quadratic_damping,\n",
        "quadratic damping not divided by the mass",
    ),
    m("plant", "self.substeps = int(substeps)", "self.substeps = 4", "sub-steps fixed at 4"),
    m(
        "kernel",
        "f0 = fm = f1 = u * inv_m",
        "f0 = fm = f1 = u",
        "thrust not divided by the mass",
    ),
    m(
        "kernel",
        "    for i in range(substeps):\n        if forced:",
        "    for i in range(substeps - 1):\n        if forced:",
        "one RK4 sub-step short",
    ),
    m(
        "kernel",
        "(u + forces[2 * i + 1]) * inv_m",
        "(u + forces[2 * i]) * inv_m",
        "mid-step force from the start",
    ),
    m(
        "kernel",
        "        r = v2 - w\n",
        "        r = v2 + w\n",
        "current with the wrong sign in a stage",
    ),
    m(
        "kernel",
        "a4 = f1 - (c1",
        "a4 = fm - (c1",
        "end-of-step force from the middle",
    ),
    m(
        "plant",
        "return math.sqrt(10.0 ** (dbw / 10.0)) * 1e-3",
        "return 10.0 ** (dbw / 10.0) * 1e-3",
        "noise variance used as its standard deviation",
    ),
    m(
        "plant",
        "return rng.normal(0.0, 1.0, n_samples) * float(sigma)",
        "return rng.normal(0.0, float(sigma), n_samples)",
        "σ passed to the generator instead of scaling",
    ),
    m(
        "plant",
        "return rng.normal(0.0, 1.0, n_samples) * float(sigma)",
        "return rng.uniform(-1.0, 1.0, n_samples) * float(sigma)",
        "uniform noise instead of Gaussian",
    ),
    # --- metrics.py ------------------------------------------------------------------------------------------
    m("metrics", "total = (u * u).sum(axis=-1)", "total = np.abs(u).sum(axis=-1)", "Σ|u| instead of Σu² (eq. 28)"),
    m(
        "metrics",
        "100.0 * (baseline_energy - energy_value) / baseline_energy",
        "100.0 * (baseline_energy - energy_value) / energy_value",
        "reduction over the variant's energy (eq. 29)",
    ),
    m("metrics", "(t < b - eps)", "(t <= b - eps)", "windows closed at their end"),
    m("metrics", "(t < b - eps)", "(t < b + eps)", "windows include their end"),
    m("metrics", "mask |= (t >= a - eps)", "mask &= (t >= a - eps)", "windows intersected instead of joined"),
    m("metrics", "return np.abs(out, out=out)", "return out", "signed errors averaged"),
    m("metrics", "tol = band * abs(after - before)", "tol = band * abs(after)", "settling band of the target depth"),
    m("metrics", "t[first] - t_step, math.nan)", "t[first], math.nan)", "settling time from t = 0"),
    m(
        "metrics",
        "limit = np.asarray(u_max, dtype=float)[..., None] * (1.0 - rtol)",
        "limit = np.asarray(u_max, dtype=float)[..., None]",
        "saturation missed a hair inside",
    ),
    m(
        "metrics",
        "(u <= np.asarray(u_min, dtype=float)[..., None] * (1.0 - rtol))",
        "(u <= np.asarray(u_min, dtype=float)[..., None])",
        "saturation missed a hair inside the lower limit",
    ),
    m(
        "metrics",
        "abs_true = _abs_difference(r, z)",
        "abs_true = _abs_difference(r, y)",
        "true errors on the measured depth",
    ),
    m(
        "metrics",
        "mean_s = _abs_stats(abs_meas, steady)[0]",
        "mean_s = _abs_stats(abs_true, steady)[0]",
        "steady error on the true depth",
    ),
    m("metrics", '"max_abs_error": max_m,', '"max_abs_error": mean_m,', "max error column holds the mean"),
    m(
        "metrics",
        "np.count_nonzero(active, axis=-1) / n",
        "np.count_nonzero(ok, axis=-1) / n",
        "active fraction from the solved flags",
    ),
    m("metrics", "np.nanmedian(st_us, axis=-1)", "np.nanmean(st_us, axis=-1)", "median solve time as the mean"),
    m("metrics", "np.nanpercentile(st_us, 95, axis=-1)", "np.nanpercentile(st_us, 5, axis=-1)", "p95 as p5"),
    # --- energy.py ---------------------------------------------------------------------------------------------
    m(
        "energy",
        "1.0 / (efficiency * math.sqrt(2.0 * density * disc_area * count))",
        "1.0 / (efficiency * math.sqrt(density * disc_area * count))",
        "momentum theory without the 2",
    ),
    m(
        "energy",
        "1.0 / (efficiency * math.sqrt(2.0 * density * disc_area * count))",
        "1.0 / (efficiency * math.sqrt(2.0 * density * disc_area) * count)",
        "thrusters sharing T: n instead of √n",
    ),
    m("energy", "    p = np.abs(u)\n    root", "    p = u.copy()\n    root", "negative thrust without |·|"),
    m("energy", "root = np.sqrt(p)", "root = p.copy()", "power as T² instead of |T|^1.5"),
    m(
        "energy",
        "duration = u.shape[-1] * float(sample_time)",
        "duration = (u.shape[-1] - 1) * float(sample_time)",
        "duration one sample short",
    ),
    m(
        "energy",
        "total_j = thrust_j + float(hotel_load_w) * duration",
        "total_j = thrust_j + float(hotel_load_w)",
        "hotel load as joules, not watts",
    ),
    m(
        "energy",
        "float(battery_wh) / np.where(mean_w > 0, mean_w, 1.0)",
        "float(battery_wh) * J_PER_WH / np.where(mean_w > 0, mean_w, 1.0)",
        "endurance in seconds",
    ),
    m("energy", '"energy_wh": total_j / J_PER_WH', '"energy_wh": total_j / 1000.0', "Wh as kJ"),
    m("energy", ".sum(axis=-1) * sample_time", ".sum(axis=-1)", "power summed without the sample time"),
    m("energy", "if e < e0 and j > j0:", "if e < e0 or j > j0:", "warning on either change"),
    # --- estimator.py --------------------------------------------------------------------------------------------
    m(
        "estimator",
        "np.outer(self.L, self.C)) @ self.P",
        "np.outer(self.C, self.L)) @ self.P",
        "posterior with the outer product transposed",
    ),
    m("estimator", "x[: len(x0)] = x0", "x[: len(x0)] = 0.0", "initial estimate ignored"),
    m(
        "estimator",
        "            if k:\n                x = self.A",
        "            if True:\n                x = self.A",
        "a prediction before the first measurement",
    ),
    m("estimator", "x = self.A @ x + self.B * u[k - 1]", "x = self.A @ x + self.B * u[k]", "predicted with u(k)"),
    m("estimator", "x = x + self.L * (y[k] - self.C @ x)", "x = x + self.L * (self.C @ x - y[k])", "innovation sign"),
    m("estimator", "h_next = h + a.T @ h @ wa", "h_next = h + a @ h @ wa", "doubling step transposed"),
    m("estimator", "g = g + a @ wg @ a.T", "g = g + a.T @ wg @ a", "doubling G update transposed"),
    m("estimator", "w = eye + g @ h", "w = eye + h @ g", "W = I + H G"),
    m(
        "estimator",
        "        Q = process_std**2 * np.outer(B, B)\n    R",
        "        Q = process_std * np.outer(B, B)\n    R",
        "process noise std as variance",
    ),
    m("estimator", "R = float(measurement_std) ** 2", "R = float(measurement_std)", "measurement std as variance"),
    m("estimator", "L = P @ C / (C @ P @ C + R)", "L = P @ C / (C @ P @ C)", "gain without R"),
    m("estimator", "Aa[:n, n] = B", "Aa[n, :n] = B", "disturbance enters the wrong row"),
    m("estimator", "Q[n, n] = disturbance_std**2", "Q[n, n] = disturbance_std", "disturbance std as variance"),
    m(
        "estimator",
        "P = doubling_dare(A.T, C[:, None], Q, np.array([[R]]))",
        "P = doubling_dare(A, C[:, None], Q, np.array([[R]]))",
        "control Riccati equation for the filter",
    ),
    m(
        "estimator",
        "        settings.kalman_process_std,\n        settings.kalman_measurement_std,\n",
        "        settings.kalman_measurement_std,\n        settings.kalman_process_std,\n",
        "process and measurement std swapped",
    ),
    m("estimator", "tol: float = 1e-13", "tol: float = 1e-3", "Riccati iteration stopped early"),
    # --- pareto.py -------------------------------------------------------------------------------------------------
    m(
        "pareto",
        '"runs": int(n), "runs_ok": int(k)',
        '"runs": int(k), "runs_ok": int(k)',
        "runs counts only the ok seeds",
    ),
    m(
        "pareto",
        "minlength=len(present)) / (count - 1)",
        "minlength=len(present)) / count",
        "population std over seeds",
    ),
    m("pareto", "use = ok & np.isfinite(values)", "use = np.isfinite(values)", "failed seeds in the means"),
    m("pareto", "use = ok & np.isfinite(values)", "use = ok", "NaN seeds in the means"),
    m(
        "pareto",
        "np.where(count == 1, 0.0, math.nan)",
        "np.where(count == 1, math.nan, math.nan)",
        "std of one seed NaN",
    ),
    m("pareto", "if y[i] < best_y:", "if y[i] <= best_y:", "equal-error points with more energy kept"),
    m("pareto", "np.lexsort((y[idx], x[idx]))", "np.lexsort((x[idx], y[idx]))", "front swept in the wrong order"),
    m(
        "pareto",
        "dist = np.abs(d[0] * (ys - a[1]) - d[1] * (xs - a[0])) / norm",
        "dist = (d[0] * (ys - a[1]) - d[1] * (xs - a[0])) / norm",
        "signed chord distance",
    ),
    m(
        "pareto",
        "xs = (x - x.min()) / (np.ptp(x) or 1.0)",
        "xs = x / (np.ptp(x) or 1.0)",
        "energy axis not shifted to 0",
    ),
    m(
        "pareto",
        "ys = (y - y.min()) / (np.ptp(y) or 1.0)",
        "ys = (y - y.min()) / (np.ptp(x) or 1.0)",
        "error axis scaled by the energy span",
    ),
    m(
        "pareto",
        "return int(np.lexsort((y, x))[0])",
        "return int(np.lexsort((y, x))[-1])",
        "two-point knee at the far end",
    ),
    m(
        "pareto",
        "return int(np.lexsort((y, x))[0])",
        "return int(np.lexsort((x, y))[0])",
        "two-point knee of least error",
    ),
    m("pareto", '"knee": j == k}', '"knee": j != k}', "knee flag inverted"),
    m("pareto", "on = on[np.lexsort((y[on], x[on]))]", "on = on[np.lexsort((x[on], y[on]))]", "front sorted by error"),
    # --- sweep/: the seed derivation, resume, and the summaries from the chunks --------------------------------------
    m(
        "sweep/definition.py",
        "key = (seed_index,) if cell is None else (cell, seed_index)",
        "key = (seed_index,) if cell is None else (seed_index, cell)",
        "per-cell spawn key reversed",
    ),
    m(
        "sweep/definition.py",
        "key = (seed_index,) if cell is None else (cell, seed_index)",
        "key = (seed_index,) if cell is None else (cell + seed_index,)",
        "per-cell streams collide",
    ),
    m("sweep/definition.py", ">> np.uint64(1))", ">> np.uint64(2))", "62-bit seeds"),
    m("sweep/definition.py", "generate_state(1, np.uint64)[0]", "generate_state(1, np.uint32)[0]", "32-bit words"),
    m(
        "sweep/definition.py",
        'cell if self.noise_streams == "per_cell" else None',
        'cell if self.noise_streams == "common" else None',
        "common and per_cell swapped",
    ),
    m(
        "sweep/files.py",
        'if not text.endswith("\\n"):  # a row cut short',
        'if text.endswith("\\n"):  # a row cut short',
        "resume drops its last complete row",
    ),
    m(
        "sweep/files.py",
        'text = text[: text.rfind("\\n") + 1]',
        'text = text[: text.rfind("\\n")]',
        "torn line cut one character early",
    ),
    m(
        "sweep/files.py",
        'if not text.endswith("\\n"):  # a row cut short',
        "if False:  # a row cut short",
        "a torn last line kept",
    ),
    m(
        "sweep/files.py",
        "row_lines(path, columns)) if len(r) == len(columns)]",
        "row_lines(path, columns)) if r]",
        "short rows kept",
    ),
    m("sweep/files.py", "if (c, s) not in finished]", "if (c, s) in finished]", "resume reruns the finished rows"),
    m(
        "sweep/run.py",
        "    done = read_rows(csv_path, columns)\n    other",
        "    done = read_rows(csv_path, columns)[:-1]\n    other",
        "resume forgets the last row it read",
    ),
    m(
        "sweep/tasks.py",
        'rows = sorted(rows, key=lambda r: (r["cell"], r["seed_index"]))',
        "rows = list(rows)",
        "a chunk's seeds summed in task order, not the file's",
    ),
    m("sweep/tasks.py", "if n == len(sweep.seeds)}", "if n >= 1}", "a cell split across chunks summarised as whole"),
    m(
        "sweep/run.py",
        "if partial:  # cells whose seeds",
        "if False:  # cells whose seeds",
        "the cells split across chunks left out of the summary",
    ),
    m(
        "sweep/run.py",
        "!= self._stamp:",
        "!= self._stamp and False:",
        "rows read back from a changed or missing sweep.csv",
    ),
    # --- the failure policies on the compiled batch (kernel.block_loop, batch.py) ------------------------------------
    m(
        "loopcore",
        "u, clipped = applied_input(ok, POLICY[i], u, up, u_closed, ul, um)",
        "u, clipped = applied_input(ok, POLICY[i], u, 0.0, u_closed, ul, um)",
        "the batch's hold keeps 0, not u(k−1)",
    ),
    m(
        "loopcore",
        "u, clipped = applied_input(ok, POLICY[i], u, up, u_closed, ul, um)",
        "u, clipped = applied_input(ok, POLICY_FALLBACK, u, up, u_closed, ul, um)",
        "the batch falls back whatever the run's policy",
    ),
    m(
        "loopcore",
        "ok = exit_ >= 0",
        "ok = True",
        "the batch never sees a failed box-QP step",
    ),
    m(
        "loopcore",
        "            if not (EXACT[i] and ok):\n                active = clipped",
        "            if not EXACT[i]:\n                active = clipped",
        "a failed step of the batch never marked active by its clipping",
    ),
    m(
        "loopcore",
        "u = u_prev if policy == POLICY_HOLD else u_closed",
        "u = u_closed",
        "hold applies the closed form (the one-run path hands it u(k−1) as that)",
    ),
    m(
        "batch",
        'self.on_failure if self.exact else "",',
        '"",',
        "two cases that differ only in on_failure share one closed loop",
    ),
    m(
        "batch",
        "policy=np.array([POLICY_CODES[c.on_failure] for c in cases], dtype=np.int64),",
        'policy=np.array([POLICY_CODES["fallback"] for c in cases], dtype=np.int64),',
        "every batch case handed the fallback policy",
    ),
    m(
        "batch",
        "k = int(np.flatnonzero(~ok)[0])",
        "k = int(np.flatnonzero(~ok)[-1])",
        "raise names the last failed step",
    ),
    m(
        "batch",
        'if case.on_failure != "raise" or ok.all():',
        "if ok.all():",
        "every policy raises on the batch path",
    ),
    # --- the front (studies/frontier.py) ------------------------------------------------------------------------------
    m(
        "frontier",
        "return (jb - ja) * (c.error_mean - a.error_mean) >= (jc - ja) * (b.error_mean - a.error_mean)",
        "return (jb - ja) * (c.error_mean - a.error_mean) > (jc - ja) * (b.error_mean - a.error_mean)",
        "a point exactly on a chord kept as a vertex",
    ),
    m(
        "frontier",
        "        if out and out[-1].error_mean == p.error_mean:\n            continue",
        "        if False:\n            continue",
        "a duplicate of the first vertex kept twice",
    ),
    m(
        "frontier",
        "x = np.where(np.array([p.ok for p in points], dtype=bool), x, np.nan)",
        "x = np.where(np.array([p.runs_ok > 0 for p in points], dtype=bool), x, np.nan)",
        "a point with a failed run on the front",
    ),
    m(
        "frontier",
        '        for p in front(fam, "energy"):\n            p.on_front_energy = True',
        '        for p in front(fam, "energy_j"):\n            p.on_front_energy = True',
        "the Σu² flag set from the joules front",
    ),
    m(
        "frontier",
        '"on_front_energy": p.on_front_energy,',
        '"on_front_energy": p.on_front,',
        "frontier.csv's Σu² flag written from the joules flag",
    ),
    # --- the sweep's check per cell (studies/check.py) ----------------------------------------------------------------
    m(
        "check",
        'return field.startswith("controller.") and field.count(".") == 1 and field[11:] not in BACKEND_FIELDS',
        'return field.startswith("controller.")',
        "every controller field taken as back-end-neutral",
    ),
    m(
        "check",
        'return field.startswith("controller.") and field.count(".") == 1 and field[11:] not in BACKEND_FIELDS',
        'return field.startswith("controller.") and field[11:] not in BACKEND_FIELDS',
        "a controller field's sub-field (solver_options.X) taken as back-end-neutral",
    ),
    m(
        "check",
        "key = alike_key(sweep.cells[cell], _weight_free)",
        "key = alike_key(sweep.cells[cell], lambda field: True)",
        "one cell's weights checked for the whole grid",
    ),
    m(
        "check",
        "json.dumps(s.solver_options, sort_keys=True, default=str),",
        '"",',
        "back-end settings that differ only in their options set up once",
    ),
    m(
        "check",
        'grid cell {cell}", name, sc.power)',
        'grid cell 0", name, sc.power)',
        "a cell's refused set-up named as the first cell's",
    ),
]

# --- generated mutants (--auto) -----------------------------------------------------------------------

AUTO_MODULES = [
    "model",
    "prediction",
    "qp",
    "solvers/__init__.py",
    "solvers/base.py",
    "solvers/closed.py",
    "solvers/osqp_.py",
    "solvers/clarabel_.py",
    "solvers/daqp_.py",
    "solvers/qpsolvers_.py",
    "controller",
    "loopcore",
    "plant",
    "metrics",
    "energy",
    "estimator",
    "pareto",
    "sweep/definition.py",
]
# only these functions of these files (the seed derivation of the sweep; loopcore's batch kernel is
# the batch path's, which tests/test_batch.py holds to the one-run path)
AUTO_FUNCTIONS = {path_of("sweep/definition.py"): {"noise_seed", "seed_for"}}
AUTO_SKIP_FUNCTIONS = {path_of("loopcore"): {"block_loop", "box_qp", "box_qp_step", "qp_max_iter", "plan_feasible"}}
OP_SWAPS = {
    "+": "-",
    "-": "+",
    "*": "/",
    "/": "*",
    "**": "*",
    "//": "/",
    "<": "<=",
    "<=": "<",
    ">": ">=",
    ">=": ">",
    "==": "!=",
    "!=": "==",
    "+=": "-=",
    "-=": "+=",
    "*=": "/=",
    "|=": "&=",
    "&=": "|=",
}
NAME_SWAPS = {"and": "or", "or": "and", "True": "False", "False": "True", "min": "max", "max": "min"}


def _number_mutant(text: str) -> str | None:
    if "e" in text.lower() or "j" in text.lower() or "_" in text or text.startswith("0x"):
        return None  # tolerances and sizes: mostly no behaviour to see
    if "." in text:
        value = float(text)
        return "1.0" if value == 0.0 else repr(value * 2)
    return str(int(text) + 1)


def _function_lines(tree, names: set[str]) -> set[int]:
    import ast

    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name in names:
            lines.update(range(node.lineno, node.end_lineno + 1))
    return lines


def generated_mutants() -> list[Mutant]:
    """One mutant per swappable token of the modules (annotations and strings left alone)."""
    import ast
    import io
    import tokenize

    out = []
    for module in AUTO_MODULES:
        path = path_of(module)
        text = (ROOT / path).read_text()
        tree = ast.parse(text)
        allowed = _function_lines(tree, AUTO_FUNCTIONS[path]) if path in AUTO_FUNCTIONS else None
        skipped = _function_lines(tree, AUTO_SKIP_FUNCTIONS[path]) if path in AUTO_SKIP_FUNCTIONS else set()
        annotations = set()
        for node in ast.walk(tree):  # positions inside annotations: `float | None` etc. never run
            for ann in ([node.annotation] if isinstance(node, (ast.arg, ast.AnnAssign)) and node.annotation else []) + (
                [node.returns] if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.returns else []
            ):
                for sub in ast.walk(ann):
                    if hasattr(sub, "lineno"):
                        annotations.add((sub.lineno, sub.col_offset))
        lines = text.splitlines()
        seen: dict[tuple, int] = {}
        for tok in tokenize.generate_tokens(io.StringIO(text).readline):
            (row, col), _ = tok.start, tok.end
            if (allowed is not None and row not in allowed) or row in skipped:
                continue
            if tok.type == tokenize.OP:
                new = OP_SWAPS.get(tok.string)
            elif tok.type == tokenize.NAME:
                new = NAME_SWAPS.get(tok.string)
            elif tok.type == tokenize.NUMBER:
                new = _number_mutant(tok.string)
            else:
                new = None
            if new is None or (row, col) in annotations:
                continue
            mutated = lines[:]
            mutated[row - 1] = lines[row - 1][:col] + new + lines[row - 1][col + len(tok.string) :]
            try:  # a swap that is not Python (** of a dict unpacking, ...) is no mutant
                compile("\n".join(mutated), path, "exec")
            except SyntaxError:
                continue
            line = lines[row - 1].strip()
            key = (path, line, tok.string, new)
            seen[key] = seen.get(key, 0) + 1
            what = f"{line}  [{tok.string} -> {new} #{seen[key]}]"
            out.append(Mutant(path, tok.string, new, what, at=(row, col)))
    return out


# Mutants that cannot change what any caller sees, with the reason; reported, not scored.
EQUIVALENT = {
    "symmetrisation dropped": "S_uᵀS_u + α²I + βI_ΔᵀI_Δ is symmetric to the last bit already (each entry is the same "
    "sum in the same order), so ½(H + H) == ½(H + Hᵀ) exactly",
    "σ passed to the generator instead of scaling": "Generator.normal(0, σ) computes 0 + σ·g for the same standard "
    "normal g, which equals g·σ to the last bit",
    "energy axis not shifted to 0": "the distance from the chord is translation invariant: the chord's ends are "
    "shifted with the points",
    "error axis scaled by the energy span": "the farthest point from the chord through the front's ends does not "
    "depend on how either axis is scaled: scaling y by c scales every "
    "point's signed distance by the same factor",
    "windows closed at their end": "with the end at b − eps (eps = 1e-9 max|t|), t < b − eps and t <= b − eps differ "
    "only for a sample at exactly b − eps",
    "torn line cut one character early": "the text is split into lines afterwards; dropping the final newline leaves "
    "the same lines",
}

# generated mutants that cannot change what any caller sees: (a piece of the line, the swap, the reason).
# Only mutants that survived and were read are listed; the swap is "old -> new" as in the description.
AUTO_EQUIVALENT_RULES = [
    ("mask |= (t >= a - eps) & (t < b - eps)", ">= -> >", "differs only for a sample at exactly a − eps"),
    (
        "eps = 1e-9 * max(1.0,",
        "* -> /",
        "eps only has to absorb the rounding of k·Tc (about 1e-14 s here), far below 1e-9·max|t| and 1e-9/max|t| alike",
    ),
    (
        "if np.max(np.abs(h_next - h)) <= tol * max(1.0, np.max(np.abs(h_next))):",
        "max -> min #3",
        "the doubling iteration converges quadratically: a stopping test a factor tighter stops one iterate later, where successive iterates agree to rounding",
    ),
    (
        "if np.max(np.abs(h_next - h)) <= tol * max(1.0, np.max(np.abs(h_next))):",
        "<= -> <",
        "as above: the stopping test's equality case",
    ),
    (
        "if np.max(np.abs(h_next - h)) <= tol * max(1.0, np.max(np.abs(h_next))):",
        "* -> /",
        "as above: a tighter stopping test (tol / max(1, |X|)) stops an iterate later, at the same X",
    ),
    ("at_lower = Ax <= lower + tol", "<= -> <", "differs only for a solution at exactly lower + tol"),
    ("if d[i] >= high or d[i] <= low:", "<= -> <", "differs only for a plan at exactly 1e-7 N inside the lower limit"),
    ("np.concatenate([upper, -lower]),", "- -> +", "the set-up's right-hand side is replaced by every solve's update"),
    (
        '"presolve_enable": False,',
        "False -> True",
        "presolve changes how Clarabel reaches the optimum, not the optimum (the tests hold it to 1e-6 N)",
    ),
    (
        "_chol: np.ndarray | None = field(repr=False, compare=False, default=None)",
        "False -> True #1",
        "only the repr of the QP changes",
    ),
    ("norm = np.hypot(*d) or 1.0", "1.0 -> 2.0", "used only when the front's ends coincide, where every distance is 0"),
    (
        "dist = np.abs(d[0] * (ys - a[1]) - d[1] * (xs - a[0])) / norm",
        "/ -> *",
        "a common positive factor does not move the farthest point",
    ),
    (
        "dist = np.abs(d[0] * (ys - a[1]) - d[1] * (xs - a[0])) / norm",
        "- -> + #3",
        "a is the lowest-energy point and xs is shifted to start at 0, so a[0] = 0",
    ),
    ("ys = (y - y.min()) / (np.ptp(y) or 1.0)", "- -> +", "the distance from the chord is translation invariant"),
    ("xs = (x - x.min()) / (np.ptp(x) or 1.0)", "- -> +", "the distance from the chord is translation invariant"),
    (
        "ys = (y - y.min()) / (np.ptp(y) or 1.0)",
        "/ -> *",
        "the farthest point from the chord through the front's ends does not depend on the scale of either axis",
    ),
    ("ys = (y - y.min()) / (np.ptp(y) or 1.0)", "1.0 -> 2.0", "as above: a scale of the error axis"),
    ("xs = (x - x.min()) / (np.ptp(x) or 1.0)", "/ -> *", "as above: a scale of the energy axis"),
    ("xs = (x - x.min()) / (np.ptp(x) or 1.0)", "1.0 -> 2.0", "as above: a scale of the energy axis"),
    ("mask |= (t >= a - eps) & (t < b - eps)", "< -> <=", "differs only for a sample at exactly b − eps"),
    (
        "eps = 1e-9 * max(1.0,",
        "max -> min",
        "eps only has to absorb the rounding of k·Tc (about 1e-14 s here); 1e-9 does that as well as 1e-9·max|t|",
    ),
    ("n = A.shape[0]", "0 -> 1", "A is square"),
    ("return self.H.shape[0]", "0 -> 1", "H is square"),
    ("return self.A.shape[0]", "0 -> 1", "A is square"),
    (
        '"polish_refine_iter": 10,',
        "10 -> 11",
        "one more refinement pass of an already polished solution: the answer stays within the 1e-6 N the tests hold OSQP to",
    ),
    ('"max_iter": 200000,', "200000 -> 200001", "an iteration limit the tight problems here never reach"),
    ("tol: float = 1e-13, max_iter: int = 200", "200 -> 201", "the doubling iteration converges in about 10 steps"),
    ("lower, upper = qp.bounds(0.0)", "0.0 -> 1.0", "the set-up's bounds are replaced by every solve's update"),
    (
        'if r["controller"] == r["baseline"] or any(',
        "or -> and",
        "the skip is redundant: the baseline has e == e0 and a NaN compares false, so neither warns",
    ),
    (
        "_chol: np.ndarray | None = field(repr=False, compare=False, default=None)",
        "False -> True #2",
        "the QP's equality compares its arrays, which is ambiguous with or without the factor",
    ),
    (
        '1: "optimal",',
        "1 -> 2",
        "exit flag 1 is named before the table is read; the duplicate key 2 keeps the later 'soft_optimal'",
    ),
    ("I_d.T @ np.ones(I_d.shape[0]),", "0 -> 1", "I_Δ is square"),
    ("H = 2.0 * (SuSu + a**2 * np.eye(SuSu.shape[0]) + b * IdId)", "0 -> 1", "S_uᵀS_u is square"),
    (
        "if np.max(np.abs(h_next - h)) <= tol * max(1.0, np.max(np.abs(h_next))):",
        "max -> min #2",
        "a tighter stopping test (tol · min(1, |X|)) stops the quadratically converging doubling an iterate later, where successive iterates agree to rounding",
    ),
    (
        "norm = np.hypot(*d) or 1.0",
        "or -> and",
        "a chord of positive length gets norm 1, a common positive factor that does not move the farthest point; a chord of length 0 gives NaN distances, whose argmax is 0 as the zero distances' is",
    ),
    (
        'if value is None or value == "":',
        "or -> and",
        'None and "" then reach float(), whose TypeError and ValueError give NaN, as the early return does',
    ),
    ("if d[i] >= high or d[i] <= low:", ">= -> >", "differs only for a plan at exactly 1e-7 N inside the upper limit"),
    ("xs = (x - x.min()) / (np.ptp(x) or 1.0)", "min -> max", "the distance from the chord is translation invariant"),
    ("ys = (y - y.min()) / (np.ptp(y) or 1.0)", "min -> max", "the distance from the chord is translation invariant"),
    (
        "STATE_TRUE, STATE_MODEL, STATE_MEASURED, STATE_KALMAN = 0, 1, 2, 3",
        "3 -> 4",
        "kalman is state_increment's fall-through (any code but the other three's), and the codes are only compared with each other",
    ),
    (
        "inside = (t >= t_step - 1e-9) & (np.abs(z - after) <= tol)",
        ">= -> >",
        "differs only for a sample at exactly t_step − 1e-9",
    ),
    (
        "mean_w = total_j / duration if duration > 0 else np.full(np.shape(total_j), math.nan)",
        "> -> >=",
        "at duration 0 the division gives NaN (0 J over 0 s, warnings ignored under np.errstate), as the else branch does",
    ),
    (
        "QP_INTERIOR, QP_SOLVED, QP_ITERATION_LIMIT, QP_NON_FINITE = 0, 1, -1, -2",
        "1 -> 2",
        "the box-QP step's exits are only compared with each other's names, and 0, 2, −1 or 0, 1, −2 stay distinct",
    ),
    ("p = np.where(u < 0, p / reverse_efficiency_ratio, p)", "< -> <=", "at u = 0 the power is 0, divided or not"),
    ("n = F.shape[0]", "0 -> 1", "F (A or Aᵀ) is square"),
    (
        "eps = 1e-9 * max(1.0, float(np.abs(t).max()) if t.size else 1.0)",
        "1.0 -> 2.0 #1",
        "eps only has to absorb the rounding of k·Tc (about 1e-14 s here), far below 1e-9 and 2e-9 alike",
    ),
    (
        "ys = (y - y.min()) / (np.ptp(y) or 1.0)",
        "or -> and",
        "a positive span gives the scale 1 (the knee does not depend on an axis's scale); a zero span on a front of three or more points means identical points, whose distances (0, or NaN) give argmax 0 alike",
    ),
    ("xs = (x - x.min()) / (np.ptp(x) or 1.0)", "or -> and", "as for the error axis: a scale, or identical points"),
    ("at_upper = Ax >= upper - tol", ">= -> >", "differs only for a solution at exactly upper − tol"),
    (
        'return QpsolversBackend(name.split(":", 1)[1], options)',
        "1 -> 2 #1",
        "one split or two differ only for a name with a second colon, which no qpsolvers solver has",
    ),
    (
        "QP_INTERIOR, QP_SOLVED, QP_ITERATION_LIMIT, QP_NON_FINITE = 0, 1, -1, -2",
        "0 -> 1",
        "an interior exit leaves the unconstrained plan d* in x, so taking it for a solved one applies u(k−1) + d*[0], the closed-form move the input already holds (tests/test_batch.py too cannot tell)",
    ),
    (
        "mean = np.where(count > 0, mean, math.nan)",
        "> -> >=",
        "a cell with no ok seed already has the mean 0/0 = NaN (warnings ignored under np.errstate)",
    ),
    (
        "if np.max(np.abs(h_next - h)) <= tol * max(1.0, np.max(np.abs(h_next))):",
        "1.0 -> 2.0",
        "a stopping test a factor looser on small iterates: the quadratically converging doubling stops at the same iterate, or one earlier that already agrees to about 1e-13",
    ),
    (
        "eps = 1e-9 * max(1.0, float(np.abs(t).max()) if t.size else 1.0)",
        "1.0 -> 2.0 #2",
        "the fallback is used only without samples, where no window holds any",
    ),
    (
        "generate_state(1, np.uint64)[0] >> np.uint64(1))",
        "1 -> 2 #1",
        "the first word of SeedSequence.generate_state(n) does not depend on n",
    ),
    (
        "wrong_sign = np.where(at_upper, np.minimum(lam, 0.0), 0.0) + np.where(",
        "+ -> - #1",
        "the two terms are non-zero on disjoint entries (upper, or lower and not upper), and only |·| is read",
    ),
    (
        '"warm_starting": True,',
        "True -> False",
        "warm starting changes where OSQP starts, not the optimum it reaches at eps 1e-12 (the tests hold it to 1e-6 N)",
    ),
    (
        "problem = qpsolvers.Problem(self._H, np.zeros(qp.n_vars), self._G, np.concatenate([upper, -lower]))",
        "- -> +",
        "the set-up solves this problem only to see whether the solver takes the options; its answer is discarded, and every step hands over its own bounds",
    ),
]


def auto_equivalence(what: str) -> str | None:
    """The reason a generated mutant is equivalent, if a rule above names it."""
    line, _, swap = what.rpartition("  [")
    swap = swap.rstrip("]")
    for piece, rule_swap, reason in AUTO_EQUIVALENT_RULES:
        if piece in line and (swap == rule_swap or swap.startswith(rule_swap + " #") and "#" not in rule_swap):
            return reason
    return None


# the tests that cover each module (stability's CLI tests and sweep's command-line tests left out: slow)
STABILITY = ["tests/test_stability.py", "-k", "not test_cli_ and not test_import_does"]
TESTS = {
    "model": ["tests/test_model.py", "tests/test_prediction.py", "tests/test_simulate.py"],
    "prediction": ["tests/test_prediction.py", "tests/test_qp.py", *STABILITY],
    "qp": [
        "tests/test_qp.py",
        "tests/test_controller.py",
        "tests/test_solvers.py",
        "tests/test_disturbance.py",
        "tests/test_simulate.py",
        *STABILITY,
    ],
    "solvers": [
        "tests/test_solvers.py",
        "tests/test_qp.py",
        "tests/test_controller.py",
        "tests/test_disturbance.py",
        "tests/test_simulate.py",
    ],
    "controller": [
        "tests/test_controller.py",
        "tests/test_solvers.py",
        "tests/test_disturbance.py",
        "tests/test_estimator.py",
        "tests/test_simulate.py",
        "tests/test_electrical.py",
        "tests/test_stability.py",
        "tests/test_native.py",
        "tests/test_failure_policies.py",
        "-k",
        "not test_cli_ and not test_import_does and not compare_solvers",
    ],
    "plant": ["tests/test_model.py", "tests/test_disturbance.py", "tests/test_simulate.py"],
    "metrics": [
        "tests/test_metrics.py",
        "tests/test_energy.py",
        "tests/test_simulate.py",
        "tests/test_asymmetric_box.py",
    ],
    "energy": [
        "tests/test_energy.py",
        "tests/test_examples.py",
        "tests/test_electrical.py",
        "-k",
        "not validates and not compare_solvers",
    ],
    "estimator": ["tests/test_estimator.py"],
    "pareto": [
        "tests/test_pareto.py",
        "tests/test_front_exact.py",
        "tests/test_sweep.py",
        "-k",
        "not bad_sweep and not killed",
    ],
    "frontier": ["tests/test_front_exact.py", "tests/test_frontier.py", "-k", "not cli_end_to_end"],
    "check": ["tests/test_check_cells.py", "tests/test_absurd_inputs.py", "tests/test_grid_effect.py"],
    "batch": ["tests/test_failure_policies.py", "tests/test_batch.py"],
    "sweep": ["tests/test_sweep.py", "-k", "not bad_sweep and not killed"],
    "loopcore": [
        "tests/test_controller.py",
        "tests/test_model.py",
        "tests/test_solvers.py",
        "tests/test_disturbance.py",
        "tests/test_simulate.py",
        "tests/test_estimator.py",
        "tests/test_faults.py::test_state_ok_bounds",
        "tests/test_batch.py",
        "tests/test_failure_policies.py",
        *STABILITY,
    ],
}


# modules whose tests are another module's (config/backends.py holds the back-ends' registry)
TESTS_OF = {"mpc_depth/config/backends.py": "solvers"}


def module_of(path: str) -> str:
    """The short name (a key of TESTS) of the module at `path`."""
    if path in TESTS_OF:
        return TESTS_OF[path]
    rel = Path(path).relative_to("mpc_depth").as_posix()
    for short, home in HOME.items():
        if rel == f"{home}.py" or rel.startswith(f"{home}/"):
            return short
    return Path(rel).stem


def stale() -> list[str]:
    """What no longer fits today's code, each a line: a hand-written mutant whose snippet is gone
    (or occurs more than once, or whose file is gone), an EQUIVALENT reason or a test selection
    for no mutant's module, and an AUTO_EQUIVALENT_RULES piece found on no line of the generated
    mutants' modules. Any of these is a failure of the tool: its list would shrink unseen."""
    out = []
    whats = [mu.what for mu in MUTANTS]
    out += [f"duplicate description {w!r}" for w in sorted({w for w in whats if whats.count(w) > 1})]
    for mu in MUTANTS:
        path = ROOT / mu.path
        if not path.exists():
            out.append(f"gone: {mu.path}: no such file ({mu.what!r})")
            continue
        count = path.read_text().count(mu.old)
        if count != 1:
            out.append(f"{'gone' if count == 0 else 'ambiguous'}: {mu.path}: {mu.what!r}: snippet occurs {count} times")
        if module_of(mu.path) not in TESTS:
            out.append(f"no tests: {mu.path}: {mu.what!r}: add {module_of(mu.path)!r} to TESTS")
    out += [f"stale: EQUIVALENT names no mutant: {w!r}" for w in EQUIVALENT if w not in whats]
    lines = [line.strip() for mod in AUTO_MODULES for line in (ROOT / path_of(mod)).read_text().splitlines()]
    for piece, swap, _ in AUTO_EQUIVALENT_RULES:
        if not any(piece in line for line in lines):
            out.append(f"stale: AUTO_EQUIVALENT_RULES: {piece!r} [{swap}] is on no line of {', '.join(AUTO_MODULES)}")
    return out


def apply(mutant: Mutant) -> str:
    """Write the mutant; returns the original text. The snippet must occur exactly once."""
    path = ROOT / mutant.path
    text = path.read_text()
    if mutant.at is not None:
        lines = text.splitlines(keepends=True)
        row, col = mutant.at
        line = lines[row - 1]
        assert line[col : col + len(mutant.old)] == mutant.old, (mutant.what, line)
        lines[row - 1] = line[:col] + mutant.new + line[col + len(mutant.old) :]
        path.write_text("".join(lines))
        drop_bytecode(path)
        return text
    count = text.count(mutant.old)
    if count != 1:
        raise SystemExit(f"{mutant.path}: the snippet for {mutant.what!r} occurs {count} times, expected once")
    path.write_text(text.replace(mutant.old, mutant.new))
    drop_bytecode(path)
    return text


def drop_bytecode(path: Path) -> None:
    for pyc in (path.parent / "__pycache__").glob(f"{path.stem}.*.pyc"):
        pyc.unlink()


def restore(mutant: Mutant) -> None:
    subprocess.run(["git", "checkout", "--", mutant.path], cwd=ROOT, check=True)
    drop_bytecode(ROOT / mutant.path)


def run_tests(args: list[str], timeout: float) -> tuple[bool, float]:
    """(caught, seconds): caught when the tests fail, error or hang."""
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    t0 = time.monotonic()
    try:
        res = subprocess.run(
            [PY, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *args],
            cwd=ROOT,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=timeout,
        )
        caught = res.returncode != 0
    except subprocess.TimeoutExpired:
        caught = True
    return caught, time.monotonic() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-k", action="append", default=[], help="only mutants whose module or description contains this")
    ap.add_argument("--check", action="store_true", help="only check that every mutant applies; run no tests")
    ap.add_argument("--json", type=Path, help="write the results here")
    ap.add_argument(
        "--timeout", type=float, default=600.0, help="seconds per mutant before it counts as caught (a hang)"
    )
    ap.add_argument("--auto", type=int, metavar="N", help="N generated mutants drawn at random instead of the list")
    ap.add_argument("--seed", type=int, default=0, help="the draw of --auto")
    ap.add_argument(
        "--skip-equivalent", action="store_true", help="do not run the mutants EQUIVALENT lists (they are not scored)"
    )
    opts = ap.parse_args()

    broken = stale()
    if broken:  # the list is what the score is of: it may not shrink as the code moves on
        print("\n".join(broken), file=sys.stderr)
        print(
            f"{len(broken)} gone or stale entries: re-aim each at today's code (or drop its rule); no mutant was run",
            file=sys.stderr,
        )
        return 1
    if opts.auto:
        import random

        pool = generated_mutants()
        chosen = random.Random(opts.seed).sample(pool, min(opts.auto, len(pool)))
        print(f"{len(chosen)} of {len(pool)} generated mutants (seed {opts.seed})", flush=True)
    else:
        chosen = MUTANTS
    mutants = [mu for mu in chosen if not opts.k or any(k in module_of(mu.path) or k in mu.what for k in opts.k)]
    if opts.skip_equivalent:
        mutants = [mu for mu in mutants if mu.what not in EQUIVALENT]
    if opts.check:
        print(
            f"{len(MUTANTS)} hand-written mutants apply, each once; {len(AUTO_EQUIVALENT_RULES)} rules name live lines"
        )
        return 0
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--", *sorted({mu.path for mu in mutants})],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    if dirty:
        raise SystemExit(f"uncommitted changes in target modules (they are restored from git):\n{dirty}")

    results = []
    for i, mu in enumerate(mutants, 1):
        apply(mu)
        try:
            caught, seconds = run_tests(TESTS[module_of(mu.path)], opts.timeout)
        finally:
            restore(mu)
        reason = EQUIVALENT.get(mu.what) or (auto_equivalence(mu.what) if mu.at else None)
        verdict = "caught" if caught else ("equivalent" if reason else "SURVIVED")
        results.append(
            {
                "path": mu.path,
                "what": mu.what,
                "verdict": verdict,
                "seconds": round(seconds, 1),
                "reason": reason if verdict == "equivalent" else "",
            }
        )
        print(f"{i:3d}/{len(mutants)} {verdict:10s} {seconds:6.1f} s  {mu.path}: {mu.what}", flush=True)

    scored = [r for r in results if r["verdict"] != "equivalent"]
    caught = sum(r["verdict"] == "caught" for r in scored)
    print(
        f"\n{len(results)} mutants (0 gone): {caught} caught, {len(scored) - caught} survived, "
        f"{len(results) - len(scored)} equivalent; score {100 * caught / max(1, len(scored)):.1f} % of the "
        f"non-equivalent ones"
    )
    for r in results:
        if r["verdict"] == "SURVIVED":
            print(f"  survived: {r['path']}: {r['what']}")
        elif r["verdict"] == "equivalent":
            print(f"  equivalent: {r['path']}: {r['what']} ({r['reason']})")
    if opts.json:
        opts.json.write_text(json.dumps({"results": results, "caught": caught, "scored": len(scored)}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
