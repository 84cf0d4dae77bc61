"""The C text of an exported controller: `<prefix>.h`, `<prefix>.c`, an example `main.c`, a
Makefile, a CMakeLists.txt and a README.md (`files`), from one `ControllerSpec`.

The C is the kernel's arithmetic written out once more, statement for statement, so that double
precision gives the Python controller's numbers (kernel.py: state_increment and its helpers,
move_increment / first_move, box_qp_step / box_qp, applied_input / clip_input): the same sums in
the same order, the same comparisons, no fused multiply-add (the Makefile and CMakeLists pass
-ffp-contract=off; C99 compilers in strict mode do not contract by default either). Constant data
are `static const` arrays printed from the spec's doubles as their shortest round-trip text (float:
nine significant digits). C99, no dynamic memory, no global mutable state, only <math.h>,
<stddef.h> and <stdint.h>; the caller owns the workspace.
"""

from __future__ import annotations

import numpy as np

from mpc_depth import kernel as core
from mpc_depth.export.spec import ControllerSpec

C_FLAGS = "-std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -ffp-contract=off"
# box_qp's multiplier tolerance, relative to the gradient's scale: the kernel's 1e-13 in double; in
# float the same multiple of the unit round-off (1e-13 is about 450 ε of double; 450 ε of float)
QP_TOLERANCE = {"double": 1e-13, "float": 5e-5}


def number(value: float, precision: str) -> str:
    """A C constant of the value: its shortest round-trip text (double), or 9 digits with f (float)."""
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"not a finite number: {v!r}")
    text = repr(v) if precision == "double" else f"{v:.9g}"
    if not any(c in text for c in ".en"):
        text += ".0"
    return text + ("f" if precision == "float" else "")


def array(name: str, values, precision: str, per_line: int = 4) -> str:
    items = [number(v, precision) for v in np.asarray(values, dtype=float).ravel()]
    lines = [", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)]
    body = ",\n    ".join(lines)
    return f"static const real {name}[{len(items)}] = {{\n    {body}\n}};\n"


def files(spec: ControllerSpec, bound_text: str = "") -> dict[str, str]:
    """Every file of the export folder, by name."""
    p = spec.prefix
    return {
        f"{p}.h": header(spec),
        f"{p}.c": source(spec),
        "main.c": example(spec),
        "Makefile": makefile(spec),
        "CMakeLists.txt": cmake(spec),
        "README.md": readme(spec, bound_text),
    }


def _upper(spec: ControllerSpec) -> str:
    return spec.prefix.upper()


def header(spec: ControllerSpec) -> str:
    p, P = spec.prefix, _upper(spec)
    n, m = spec.n, spec.plan_size
    real = "double" if spec.precision == "double" else "float"
    qp_members = (
        f"""    /* the box QP's warm start and scratch (kernel.box_qp's layout) */
    int32_t working_set[{m}];               /* 0 free, -1 at the lower bound, +1 at the upper */
    int32_t free_list[{m}];
    {p}_real plan[{m}];                     /* the plan's cumulative increments d = U - u(k-1) */
    {p}_real unconstrained[{m}];            /* d*, the unconstrained plan */
    {p}_real qp_work[{m * (m + 4) + 2}];    /* its Cholesky factor (kept), vectors, flags */
"""
        if spec.exact
        else ""
    )
    return f"""/* {p}.h: depth MPC of {spec.scenario} (variant {spec.variant}), exported by mpc-depth.
 * Scenario fingerprint {spec.fingerprint}. See README.md for the interface and units. */
#ifndef {P}_H
#define {P}_H

#include <stddef.h>
#include <stdint.h>

#define {P}_N_STATES {n}          /* the design model's states: {", ".join(spec.states)} */
#define {P}_N_MEASURED {spec.measured_size}        /* numbers in y: the measured depth (m){", then the vehicle's state" if spec.state == "true" else ""} */
#define {P}_N_REFERENCE {spec.reference_size}       /* numbers in r: {"R(k+1) ... R(k+p), the depth set-points (m)" if spec.preview else "r(k), the depth set-point (m)"} */
#define {P}_PLAN {m}              /* moves of the box QP's plan (0: the clipped closed form) */
#define {P}_MAX_ITER {spec.max_iter}          /* the box QP's iteration cap */
#define {P}_SAMPLE_TIME {number(spec.sample_time, "double")} /* s: call {p}_step once per sample */
#define {P}_U_MIN {number(spec.u_min, "double")}   /* {_unit(spec)}: the input box */
#define {P}_U_MAX {number(spec.u_max, "double")}

typedef {real} {p}_real;

typedef enum {{
    {P}_OK = 0,              /* u is the controller's move */
    {P}_ITERATION_LIMIT = 1, /* the box QP reached {P}_MAX_ITER: u is the {_fallback(spec)} */
    {P}_NONFINITE_INPUT = 2  /* y or r held a NaN or an infinity: u is u(k-1), the workspace unchanged */
}} {p}_status;

/* The caller-owned workspace: everything the controller remembers from one sample to the next. */
typedef struct {{
    {p}_real increment_state[{core.state_size(n)}]; /* x(k-1), the estimate, its previous value, y(k-1), v(k-1), d */
    {p}_real u_prev;                /* u(k-1), the input applied last */
    int32_t k;                      /* samples since the last reset */
    int32_t iterations;             /* the box QP's iterations at the last step (0: not needed) */
{qp_members}}} {p}_workspace;

/* Reset to the scenario's initial state (u(-1) = 0); call once before the first step. */
void {p}_init({p}_workspace *ws);

/* Reset to the design-model state x0 ({P}_N_STATES numbers) and u(-1) = u_prev. */
void {p}_reset({p}_workspace *ws, const {p}_real x0[{P}_N_STATES], {p}_real u_prev);

/* One sample: from y ({P}_N_MEASURED) and r ({P}_N_REFERENCE), the input u(k) ({_unit(spec)}),
 * clipped to [{P}_U_MIN, {P}_U_MAX]. Returns {P}_OK, {P}_ITERATION_LIMIT or {P}_NONFINITE_INPUT. */
{p}_status {p}_step({p}_workspace *ws, const {p}_real y[{P}_N_MEASURED], const {p}_real r[{P}_N_REFERENCE],
                      {p}_real *u);

#endif /* {P}_H */
"""


def _unit(spec: ControllerSpec) -> str:
    return "N" if spec.input == "thrust" else "rad"


def _fallback(spec: ControllerSpec) -> str:
    return "last input held, u(k-1)" if spec.on_cap == "hold" else "closed form's move, clipped"


def model_data(spec: ControllerSpec) -> tuple[str, ...]:
    """The design-model arrays the state source reads (an unused `static const` is a warning)."""
    jv = int(spec.increment[-1])
    if spec.state == "kalman":
        return ("MODEL_A", "MODEL_B", "MODEL_C", "KALMAN_L", "KALMAN_D")
    if spec.state == "model" or (spec.state == "measured" and (spec.n > 2 or jv < 0)):
        return ("MODEL_A", "MODEL_B")
    return ()


def _data(spec: ControllerSpec) -> str:
    """The constant data: the gains, the plan form, the state increment's parameters."""
    pr = spec.precision
    n = spec.n
    P = spec.increment
    nn = n * n
    out = [
        "/* eq. 23's first-move gains: g_x (n states), g_y, g_u */\n",
        array("GAIN", spec.gains, pr),
    ]
    if spec.preview:
        out += ["/* g_R, on the set-points R(k+1) ... R(k+p) */\n", array("PREVIEW_GAIN", spec.preview_gains, pr)]
    parts = {
        "MODEL_A": ("the design model: x(k+1) = A x(k) + B u(k), depth = C x", P[:nn]),
        "MODEL_B": ("", P[nn : nn + n]),
        "MODEL_C": ("", P[nn + 2 * n + 3 : nn + 3 * n + 3]),
        "KALMAN_L": (
            "the steady-state Kalman gains L (n); then l_d, and 1 when it estimates a disturbance",
            P[nn + n + 1 : nn + 2 * n + 1],
        ),
        "KALMAN_D": ("", P[nn + 2 * n + 1 : nn + 2 * n + 3]),
    }
    for name in model_data(spec):
        note, values = parts[name]
        out += ([f"/* {note} */\n"] if note else []) + [array(name, values, pr)]
    out += ["/* the state before sample 0 */\n", array("X0", spec.x0, pr)]
    if spec.exact:
        out += [
            "/* the box QP in d = U - u(k-1): min 1/2 d'G d - (G d*)'d, u_min - u(k-1) <= d_i <= u_max - u(k-1),\n"
            " * d* = D (dx, e_y, u(k-1) - u_trim) + D_R R (by rows) */\n",
            array("PLAN_G", spec.plan_hessian, pr),
            array("PLAN_D", spec.plan_state, pr),
        ]
        if spec.preview:
            out.append(array("PLAN_DR", spec.plan_preview, pr))
    return "".join(out)


def source(spec: ControllerSpec) -> str:
    p, P = spec.prefix, _upper(spec)
    pr = spec.precision
    n, m = spec.n, spec.plan_size
    c = lambda v: number(v, pr)  # noqa: E731
    sqrt = "sqrt" if pr == "double" else "sqrtf"
    Pm = spec.increment
    nn = n * n
    jz, jv = int(Pm[-2]), int(Pm[-1])
    return f"""/* {p}.c: depth MPC of {spec.scenario} (variant {spec.variant}), exported by mpc-depth.
 * Scenario fingerprint {spec.fingerprint}. The arithmetic is mpc_depth/kernel.py's, statement for
 * statement; compile without fused multiply-add (-ffp-contract=off) to get its numbers. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "{p}.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

typedef {p}_real real;

#define N {n}
#define SAMPLE_TIME {c(spec.sample_time)}
#define U_MIN {c(spec.u_min)}
#define U_MAX {c(spec.u_max)}
#define U_TRIM {c(spec.u_trim)}

{_data(spec)}
static real clip(real u)
{{
    if (u > U_MAX) {{
        return U_MAX;
    }}
    if (u < U_MIN) {{
        return U_MIN;
    }}
    return u; /* a NaN passes, as kernel.clip_input; the step never hands one on */
}}

{_increment_code(spec, c, nn, jz, jv)}
{_qp_code(spec, c, sqrt) if spec.exact else ""}
void {p}_reset({p}_workspace *ws, const real x0[N], real u_prev)
{{
    int j;
    for (j = 0; j < N; ++j) {{
        ws->increment_state[j] = x0[j];
        ws->increment_state[N + j] = x0[j];
        ws->increment_state[2 * N + j] = x0[j];
    }}
    ws->increment_state[3 * N] = {c(0)} * x0[{max(jz, 0)}];
    ws->increment_state[3 * N + 1] = {f"x0[{jv}]" if jv >= 0 else f"{c(0)} * x0[{max(jz, 0)}]"};
    ws->increment_state[3 * N + 2] = {c(0)} * x0[{max(jz, 0)}];
    ws->u_prev = u_prev;
    ws->k = 0;
    ws->iterations = 0;
{_reset_qp(m) if spec.exact else ""}}}

void {p}_init({p}_workspace *ws)
{{
    {p}_reset(ws, X0, {c(0)});
}}

{p}_status {p}_step({p}_workspace *ws, const real y[{P}_N_MEASURED], const real r[{P}_N_REFERENCE], real *u)
{{
    real dx[N];
    real yc, ey, acc, up, u_closed, un;
    int j, ok = 1;
    for (j = 0; j < {P}_N_MEASURED; ++j) {{
        if (!isfinite(y[j])) {{
            *u = ws->u_prev;
            return {P}_NONFINITE_INPUT;
        }}
    }}
    for (j = 0; j < {P}_N_REFERENCE; ++j) {{
        if (!isfinite(r[j])) {{
            *u = ws->u_prev;
            return {P}_NONFINITE_INPUT;
        }}
    }}
    up = ws->u_prev;
    yc = state_increment(ws->k, y, up, ws->increment_state, dx);
{_reference_code(spec)}    u_closed = first_move(dx, ey, acc, up);
    un = u_closed;
    ws->iterations = 0;
{_exact_step(spec) if spec.exact else ""}    un = applied_input(ok, un, up, u_closed);
    ws->u_prev = un;
    if (ws->k < INT32_MAX) {{
        ws->k += 1;
    }}
    *u = un;
    return ok ? {P}_OK : {P}_ITERATION_LIMIT;
}}
"""


def _reference_code(spec: ControllerSpec) -> str:
    if spec.preview:
        return f"""    acc = {number(0, spec.precision)};
    for (j = 0; j < {spec.prediction_horizon}; ++j) {{
        acc += PREVIEW_GAIN[j] * r[j];
    }}
    ey = yc;
"""
    return f"""    acc = {number(0, spec.precision)};
    ey = yc - r[0];
"""


def _exact_step(spec: ControllerSpec) -> str:
    n, m = spec.n, spec.plan_size
    preview = (
        f"""        for (j = 0; j < {spec.prediction_horizon}; ++j) {{
            s += PLAN_DR[row * {spec.prediction_horizon} + j] * r[j];
        }}
"""
        if spec.preview
        else ""
    )
    return f"""    {{
        int row, exit_;
        real s, ut = up - U_TRIM;
        for (row = 0; row < {m}; ++row) {{
            s = PLAN_D[row * {n + 2}] * dx[0];
            for (j = 1; j < N; ++j) {{
                s += PLAN_D[row * {n + 2} + j] * dx[j];
            }}
            s = s + PLAN_D[row * {n + 2} + {n}] * ey + PLAN_D[row * {n + 2} + {n + 1}] * ut;
{preview}            ws->unconstrained[row] = s;
        }}
        exit_ = box_qp_step(ws->unconstrained, U_MIN - up, U_MAX - up, ws->working_set, ws->plan, ws->qp_work,
                            ws->free_list, &ws->iterations);
        if (exit_ == QP_SOLVED) {{
            un = up + ws->plan[0];
        }}
        ok = exit_ != QP_ITERATION_LIMIT;
    }}
"""


def _reset_qp(m: int) -> str:
    return f"""    for (j = 0; j < {m}; ++j) {{
        ws->working_set[j] = 0;
        ws->free_list[j] = 0;
        ws->plan[j] = 0;
        ws->unconstrained[j] = 0;
    }}
    for (j = 0; j < {m * (m + 4) + 2}; ++j) {{
        ws->qp_work[j] = 0; /* no factor yet, max |G_ij| not yet known */
    }}
"""


def _increment_code(spec: ControllerSpec, c, nn: int, jz: int, jv: int) -> str:
    """state_increment of the spec's kind (kernel.state_increment), with its helpers, and
    first_move and applied_input."""
    n = spec.n
    kind = spec.state
    predict = """static void model_predict(real *S, real u, real *dx)
{
    int i, j;
    real s;
    for (i = 0; i < N; ++i) {
        s = MODEL_A[i * N] * S[N];
        for (j = 1; j < N; ++j) {
            s += MODEL_A[i * N + j] * S[N + j];
        }
        dx[i] = s + MODEL_B[i] * u;
    }
    for (i = 0; i < N; ++i) {
        S[N + i] = dx[i];
    }
}

static void estimate_increment(real *S, real *dx)
{
    int j;
    for (j = 0; j < N; ++j) {
        dx[j] = S[N + j] - S[2 * N + j];
        S[2 * N + j] = S[N + j];
    }
}
"""
    output_of = f"""static real output_of(const real *S)
{{
    /* C x over C's non-zero entries (kernel.output_of) */
    real s = {c(0)}, t;
    int j, first = 1;
    for (j = 0; j < N; ++j) {{
        if (MODEL_C[j] != {c(0)}) {{
            t = MODEL_C[j] * S[N + j];
            s = first ? t : s + t;
            first = 0;
        }}
    }}
    return s;
}}
"""
    if kind == "true":
        body = """    int j;
    (void)k;
    (void)u_prev;
    for (j = 0; j < N; ++j) {
        dx[j] = y[1 + j] - S[j];
        S[j] = y[1 + j];
    }
    return y[0];
"""
        helpers = ""
    elif kind == "model":
        body = """    if (k > 0) {
        model_predict(S, u_prev, dx);
    }
    estimate_increment(S, dx);
    return y[0];
"""
        helpers = predict
    elif kind == "measured":
        from_model = n > 2 or jv < 0
        body = (
            """    if (k > 0) {
        model_predict(S, u_prev, dx);
    }
    estimate_increment(S, dx);
"""
            if from_model
            else "    (void)u_prev;\n"
        )
        body += f"""    real dz, dv, vm;
    if (k == 0) {{
        dz = dv = {c(0)} * y[0];
    }} else {{
        vm = (y[0] - S[3 * N]) / SAMPLE_TIME;
        dz = y[0] - S[3 * N];
        dv = vm - S[3 * N + 1];
        S[3 * N + 1] = vm;
    }}
    S[3 * N] = y[0];
    dx[{jz}] = dz;
"""
        body += f"    dx[{jv}] = dv;\n" if jv >= 0 else "    (void)dv;\n"
        body += "    return y[0];\n"
        helpers = predict if from_model else ""
        if from_model:  # C99: declarations first
            body = "    real dz, dv, vm;\n" + body.replace("    real dz, dv, vm;\n", "")
    else:  # kalman
        body = """    int j;
    real innovation;
    if (k > 0) {
        model_predict(S, u_prev + KALMAN_D[1] * S[3 * N + 2], dx);
    }
    innovation = y[0] - output_of(S);
    for (j = 0; j < N; ++j) {
        S[N + j] = S[N + j] + KALMAN_L[j] * innovation;
    }
    S[3 * N + 2] = S[3 * N + 2] + KALMAN_D[0] * innovation;
    if (k == 0) {
        for (j = 0; j < N; ++j) {
            S[2 * N + j] = S[N + j];
        }
    }
    estimate_increment(S, dx);
    return output_of(S);
"""
        helpers = predict + "\n" + output_of
    return f"""{helpers}
/* Δx(k) into dx, the increment state S updated; returns the depth the controller sees */
static real state_increment(int32_t k, const real *y, real u_prev, real *S, real *dx)
{{
{body}}}

static real first_move(const real *dx, real ey, real ref_term, real u_prev)
{{
    /* u(k-1) + Δu(k) of eq. 23: g_x dx + g_y e_y + ref_term + g_u (u(k-1) - u_trim) */
    int j;
    real s = GAIN[0] * dx[0];
    for (j = 1; j < N; ++j) {{
        s += GAIN[j] * dx[j];
    }}
    return u_prev + (s + GAIN[N] * ey + ref_term + GAIN[N + 1] * (u_prev - U_TRIM));
}}

static real applied_input(int ok, real u_plan, real u_prev, real u_closed)
{{
    /* kernel.applied_input: the plan when solved, else the {_fallback(spec)}; never a NaN */
    real u;
    if (ok) {{
        u = u_plan;
    }} else {{
        u = {"u_prev" if spec.on_cap == "hold" else "u_closed"};
        (void)u_{"closed" if spec.on_cap == "hold" else "prev"};
        if (!isfinite(u)) {{
            u = u_prev;
        }}
    }}
    return clip(u);
}}
"""


def _qp_code(spec: ControllerSpec, c, sqrt: str) -> str:
    m = spec.plan_size
    tol = number(QP_TOLERANCE[spec.precision], spec.precision)
    return f"""#define M {m}
#define QP_INTERIOR {core.QP_INTERIOR}
#define QP_SOLVED {core.QP_SOLVED}
#define QP_ITERATION_LIMIT ({core.QP_ITERATION_LIMIT})

static real absval(real v)
{{
    return v < 0 ? -v : v;
}}

/* kernel.box_qp: min 1/2 d'G d + g'd, lo <= d_i <= hi, by a primal active-set method warm-started
 * from W; x holds the start and receives the solution; returns QP_SOLVED or QP_ITERATION_LIMIT. */
static int box_qp(const real *g, real lo, real hi, int32_t *W, real *x, real *work, int32_t *free_, int32_t *iters)
{{
    real *L = work;
    real *rhs = work + M * M;
    real *xn = work + M * M + M;
    real *factored = work + M * M + 3 * M;
    const int valid = M * (M + 4);
    real scale = {c(0)}, gmax, tol, s, step, t, p, worst, grad, lam;
    int i, j, a, b, cc, nf, same, it, block, side, leave;
    for (i = 0; i < M; ++i) {{
        if (absval(g[i]) > scale) {{
            scale = absval(g[i]);
        }}
    }}
    gmax = work[valid + 1];
    if (gmax == {c(0)}) {{
        for (i = 0; i < M; ++i) {{
            for (j = 0; j < M; ++j) {{
                if (absval(PLAN_G[i * M + j]) > gmax) {{
                    gmax = absval(PLAN_G[i * M + j]);
                }}
            }}
        }}
        work[valid + 1] = gmax;
    }}
    if (gmax * (absval(lo) + absval(hi)) > scale) {{
        scale = gmax * (absval(lo) + absval(hi));
    }}
    tol = {tol} * scale;
    for (i = 0; i < M; ++i) {{
        if (W[i] < 0) {{
            x[i] = lo;
        }} else if (W[i] > 0) {{
            x[i] = hi;
        }} else if (x[i] < lo) {{
            x[i] = lo;
        }} else if (x[i] > hi) {{
            x[i] = hi;
        }}
    }}
    for (it = 0; it < {spec.prefix.upper()}_MAX_ITER; ++it) {{
        nf = 0;
        same = work[valid] == {c(1)};
        for (i = 0; i < M; ++i) {{
            if (W[i] == 0) {{
                free_[nf] = i;
                nf += 1;
            }}
            if ((W[i] == 0) != (factored[i] == {c(1)})) {{
                same = 0;
            }}
        }}
        /* the minimiser over the free variables: G_FF x_F = -(g_F + G_FB x_B) */
        for (a = 0; a < nf; ++a) {{
            i = free_[a];
            s = -g[i];
            for (j = 0; j < M; ++j) {{
                if (W[j] != 0) {{
                    s -= PLAN_G[i * M + j] * x[j];
                }}
            }}
            rhs[a] = s;
        }}
        if (!same) {{ /* G_FF = L L', in place (lower triangle) */
            for (a = 0; a < nf; ++a) {{
                for (b = 0; b <= a; ++b) {{
                    L[a * M + b] = PLAN_G[free_[a] * M + free_[b]];
                }}
            }}
            for (a = 0; a < nf; ++a) {{
                for (b = 0; b <= a; ++b) {{
                    s = L[a * M + b];
                    for (cc = 0; cc < b; ++cc) {{
                        s -= L[a * M + cc] * L[b * M + cc];
                    }}
                    if (a == b) {{
                        L[a * M + a] = {sqrt}(s);
                    }} else {{
                        L[a * M + b] = s / L[b * M + b];
                    }}
                }}
            }}
            for (i = 0; i < M; ++i) {{
                factored[i] = W[i] == 0 ? {c(1)} : {c(0)};
            }}
            work[valid] = {c(1)};
        }}
        for (a = 0; a < nf; ++a) {{
            s = rhs[a];
            for (cc = 0; cc < a; ++cc) {{
                s -= L[a * M + cc] * rhs[cc];
            }}
            rhs[a] = s / L[a * M + a];
        }}
        for (a = nf - 1; a >= 0; --a) {{
            s = rhs[a];
            for (cc = a + 1; cc < nf; ++cc) {{
                s -= L[cc * M + a] * rhs[cc];
            }}
            rhs[a] = s / L[a * M + a];
        }}
        for (i = 0; i < M; ++i) {{
            xn[i] = x[i];
        }}
        for (a = 0; a < nf; ++a) {{
            xn[free_[a]] = rhs[a];
        }}
        /* the longest feasible step towards it */
        step = {c(1)};
        block = -1;
        side = 0;
        for (a = 0; a < nf; ++a) {{
            i = free_[a];
            p = xn[i] - x[i];
            if (xn[i] < lo && p < {c(0)}) {{
                t = (lo - x[i]) / p;
                if (t < step) {{
                    step = t;
                    block = i;
                    side = -1;
                }}
            }} else if (xn[i] > hi && p > {c(0)}) {{
                t = (hi - x[i]) / p;
                if (t < step) {{
                    step = t;
                    block = i;
                    side = 1;
                }}
            }}
        }}
        if (block >= 0) {{
            for (a = 0; a < nf; ++a) {{
                i = free_[a];
                x[i] = x[i] + step * (xn[i] - x[i]);
            }}
            x[block] = side < 0 ? lo : hi;
            W[block] = side;
            continue;
        }}
        for (i = 0; i < M; ++i) {{
            x[i] = xn[i];
        }}
        /* multipliers of the bound variables: lambda = +-(G x + g), positive when the bound holds x back */
        worst = -tol;
        leave = -1;
        for (i = 0; i < M; ++i) {{
            if (W[i] != 0) {{
                grad = g[i];
                for (j = 0; j < M; ++j) {{
                    grad += PLAN_G[i * M + j] * x[j];
                }}
                lam = W[i] < 0 ? grad : -grad;
                if (lam < worst) {{
                    worst = lam;
                    leave = i;
                }}
            }}
        }}
        if (leave < 0) {{
            *iters = it + 1;
            return QP_SOLVED;
        }}
        W[leave] = 0;
    }}
    *iters = {spec.prefix.upper()}_MAX_ITER;
    return QP_ITERATION_LIMIT;
}}

/* kernel.box_qp_step: the active-set solve only when the unconstrained plan d* leaves the box */
static int box_qp_step(const real *dstar, real lo, real hi, int32_t *W, real *x, real *work, int32_t *free_,
                       int32_t *iters)
{{
    real *g = work + M * (M + 2);
    real s;
    int i, j, feasible = 1;
    for (i = 0; i < M; ++i) {{
        x[i] = dstar[i];
    }}
    for (i = 0; i < M; ++i) {{
        if (dstar[i] < lo || dstar[i] > hi) {{
            feasible = 0;
            break;
        }}
    }}
    if (feasible) {{
        for (i = 0; i < M; ++i) {{
            W[i] = 0;
        }}
        *iters = 0;
        return QP_INTERIOR;
    }}
    for (i = 0; i < M; ++i) {{
        s = {c(0)};
        for (j = 0; j < M; ++j) {{
            s -= PLAN_G[i * M + j] * dstar[j];
        }}
        g[i] = s;
    }}
    return box_qp(g, lo, hi, W, x, work, free_, iters);
}}
"""


def example(spec: ControllerSpec) -> str:
    """main.c: a step response on the design model (the only file that prints)."""
    p, P = spec.prefix, _upper(spec)
    A, B, C = spec.design
    n = spec.n
    pr = spec.precision
    depth0 = float(np.dot(C, spec.x0))
    target = depth0 + 1.0
    measured = "    y[0] = depth + noise;\n"
    if spec.state == "true":
        measured += f"    for (j = 0; j < {n}; ++j) {{\n        y[1 + j] = x[j];\n    }}\n"
    reference = f"    for (j = 0; j < {P}_N_REFERENCE; ++j) {{\n        r[j] = {number(target, pr)};\n    }}\n"
    return f"""/* main.c: a step response of the exported controller, {number(depth0, "double")} m to
 * {number(target, "double")} m, on its own design model (a linear plant), printed as CSV. The only file
 * of the folder that prints; the controller itself ({p}.c) has no I/O. */
#include <stdio.h>

#include "{p}.h"

#define SAMPLES 600

static const {p}_real A[{n * n}] = {{{", ".join(number(v, pr) for v in np.ravel(A))}}};
static const {p}_real B[{n}] = {{{", ".join(number(v, pr) for v in B)}}};
static const {p}_real C[{n}] = {{{", ".join(number(v, pr) for v in C)}}};
static const {p}_real X0[{n}] = {{{", ".join(number(v, pr) for v in spec.x0)}}};

int main(void)
{{
    {p}_workspace ws;
    {p}_real x[{n}], next[{n}], y[{P}_N_MEASURED], r[{P}_N_REFERENCE], u = 0, depth, noise = 0;
    int i, j, k, capped = 0;
    {p}_status status;
    for (j = 0; j < {n}; ++j) {{
        x[j] = X0[j];
    }}
    {p}_init(&ws);
    printf("t,r,depth,u,status,iterations\\n");
    for (k = 0; k < SAMPLES; ++k) {{
        depth = 0;
        for (j = 0; j < {n}; ++j) {{
            depth += C[j] * x[j];
        }}
{measured}{reference}        status = {p}_step(&ws, y, r, &u);
        capped += status == {P}_ITERATION_LIMIT;
        printf("%.4f,%.6g,%.9g,%.9g,%d,%d\\n", k * {P}_SAMPLE_TIME, (double)r[0], (double)depth, (double)u, (int)status,
               (int)ws.iterations);
        for (i = 0; i < {n}; ++i) {{
            next[i] = B[i] * u;
            for (j = 0; j < {n}; ++j) {{
                next[i] += A[i * {n} + j] * x[j];
            }}
        }}
        for (i = 0; i < {n}; ++i) {{
            x[i] = next[i];
        }}
    }}
    fprintf(stderr, "%d samples, %d at the iteration cap\\n", SAMPLES, capped);
    return 0;
}}
"""


def makefile(spec: ControllerSpec) -> str:
    p = spec.prefix
    return f"""# Builds the exported controller: `make` (the example, a step response), `make lib{p}.a`.
CC ?= cc
CFLAGS ?= {C_FLAGS}

all: example

example: main.c {p}.c {p}.h
\t$(CC) $(CFLAGS) -o $@ main.c {p}.c -lm

lib{p}.a: {p}.c {p}.h
\t$(CC) $(CFLAGS) -c {p}.c -o {p}.o
\tar rcs $@ {p}.o

clean:
\trm -f example {p}.o lib{p}.a

.PHONY: all clean
"""


def cmake(spec: ControllerSpec) -> str:
    p = spec.prefix
    return f"""cmake_minimum_required(VERSION 3.10)
project({p} C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

add_library({p} STATIC {p}.c)
target_include_directories({p} PUBLIC ${{CMAKE_CURRENT_SOURCE_DIR}})
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  # no fused multiply-add: the C then gives the Python controller's numbers
  target_compile_options({p} PRIVATE -Wall -Wextra -Wpedantic -ffp-contract=off)
endif()
find_library(MATH_LIBRARY m)
if(MATH_LIBRARY)
  target_link_libraries({p} PUBLIC ${{MATH_LIBRARY}})
endif()

add_executable({p}_example main.c)
target_link_libraries({p}_example {p})
"""


def readme(spec: ControllerSpec, bound_text: str = "") -> str:
    p, P = spec.prefix, _upper(spec)
    unit = _unit(spec)
    y_text = "y[0], the measured depth (m, positive down)" + (
        f"; y[1] … y[{spec.n}], the vehicle's state ({', '.join(spec.states)}), as the design model has it"
        if spec.state == "true"
        else ""
    )
    r_text = (
        f"R(k+1) … R(k+{spec.prediction_horizon}), the next set-points (m), with reference preview"
        if spec.preview
        else "r[0] = r(k), the depth set-point (m), held over the horizon"
    )
    state_text = {
        "true": "the vehicle's state, as given in y (Δx from its previous value)",
        "model": "the design model run on the applied inputs (an internal model)",
        "measured": "finite differences of the measured depth (and the design model for any other state)",
        "kalman": "a steady-state Kalman filter on the measured depth; the controller sees its filtered depth",
    }[spec.state]
    law = (
        f"the exact box-constrained QP of the plan's {spec.plan_size} moves (the kernel's active-set method, "
        "warm-started from the last sample's active set; solved only when the unconstrained plan leaves the box)"
        if spec.exact
        else "the unconstrained closed form (eq. 23), clipped to the box"
    )
    cap = (
        f"""
## The iteration cap

The box QP stops after `{P}_MAX_ITER` = {spec.max_iter} iterations. On the cap `{p}_step` returns
`{P}_ITERATION_LIMIT` and applies the {_fallback(spec)} (chosen at export: `--on-cap`).
{bound_text}
"""
        if spec.exact
        else ""
    )
    return f"""# {p}: the depth controller of `{spec.scenario}`, variant `{spec.variant}`

Exported by `mpc-depth export` from `{spec.source}` (scenario fingerprint `{spec.fingerprint}`, solver
`{spec.solver}`, {spec.precision} precision). C99, no dynamic memory, no global mutable state, only
`<math.h>`, `<stddef.h>` and `<stdint.h>`; the caller owns the workspace.

## Interface

```c
#include "{p}.h"

{p}_workspace ws;                 /* caller-owned: static, on the stack, anywhere */
{p}_init(&ws);                    /* the scenario's initial state, u(-1) = 0 */
/* every {spec.sample_time:g} s (`{P}_SAMPLE_TIME`): */
{p}_status s = {p}_step(&ws, y, r, &u);
```

- `y` ({spec.measured_size} numbers, `{P}_N_MEASURED`): {y_text}.
- `r` ({spec.reference_size} numbers, `{P}_N_REFERENCE`): {r_text}.
- `u`: the input to apply until the next sample ({unit}: {"thrust, positive down" if unit == "N" else "fin angle"}),
  within [`{P}_U_MIN`, `{P}_U_MAX`] = [{spec.u_min:g}, {spec.u_max:g}] {unit}.
- `{p}_reset(&ws, x0, u_prev)` starts again from the design-model state `x0` ({spec.n} numbers:
  {", ".join(spec.states)}) with u(-1) = u_prev.
- The status: `{P}_OK`; `{P}_ITERATION_LIMIT` (the box QP's cap, below); `{P}_NONFINITE_INPUT`
  (a NaN or an infinity in y or r: u is u(k-1) and the workspace is left as it was).

The state increment comes from {state_text}. The move is {law}. u_trim = {spec.u_trim:g} {unit}.
{cap}
## Building

`make` builds the example (`main.c`, a 1 m step on the design model, printed as CSV) with
`{C_FLAGS}`; `make lib{p}.a` the library alone; CMake: `add_subdirectory` this folder and link `{p}`.
Keep `-ffp-contract=off` (and no `-ffast-math`): the C then gives the Python controller's numbers.
`mpc-depth export … --check` compiles this code and runs the scenario's closed loop with it.
"""
