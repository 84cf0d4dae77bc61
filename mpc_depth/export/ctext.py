"""The C of an export as text templates (string.Template: `$name` is filled in by emit.py).

Each piece repeats one function of mpc_depth/kernel.py, statement for statement: the same sums in
the same order and the same comparisons, so that double precision gives the kernel's numbers.
`$zero` and `$one` are the precision's constants (0.0 or 0.0f), `$cap` the iteration cap's macro.
"""

from __future__ import annotations

from string import Template

# kernel.model_predict and kernel.estimate_increment
PREDICT = """static void model_predict(real *S, real u, real *dx)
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

# kernel.output_of
OUTPUT_OF = Template("""static real output_of(const real *S)
{
    /* C x over C's non-zero entries (kernel.output_of) */
    real s = $zero, t;
    int j, first = 1;
    for (j = 0; j < N; ++j) {
        if (MODEL_C[j] != $zero) {
            t = MODEL_C[j] * S[N + j];
            s = first ? t : s + t;
            first = 0;
        }
    }
    return s;
}
""")

# kernel.state_increment's bodies, by kind (measured: emit.py, from its pieces)
TRUE_BODY = """    int j;
    (void)k;
    (void)u_prev;
    for (j = 0; j < N; ++j) {
        dx[j] = y[1 + j] - S[j];
        S[j] = y[1 + j];
    }
    return y[0];
"""
MODEL_BODY = """    if (k > 0) {
        model_predict(S, u_prev, dx);
    }
    estimate_increment(S, dx);
    return y[0];
"""
MEASURED_MODEL = """    if (k > 0) {
        model_predict(S, u_prev, dx);
    }
    estimate_increment(S, dx);
"""
MEASURED_BODY = Template("""    if (k == 0) {
        dz = dv = $zero * y[0];
    } else {
        vm = (y[0] - S[3 * N]) / SAMPLE_TIME;
        dz = y[0] - S[3 * N];
        dv = vm - S[3 * N + 1];
        S[3 * N + 1] = vm;
    }
    S[3 * N] = y[0];
    dx[$jz] = dz;
""")
KALMAN_BODY = """    int j;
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

# kernel.clip_input, kernel.state_increment's frame, kernel.first_move and kernel.applied_input
LAW = Template("""static real clip(real u)
{
    if (u > U_MAX) {
        return U_MAX;
    }
    if (u < U_MIN) {
        return U_MIN;
    }
    return u; /* a NaN passes, as kernel.clip_input; the step never hands one on */
}

$helpers
/* Δx(k) into dx, the increment state S updated; returns the depth the controller sees */
static real state_increment(int32_t k, const real *y, real u_prev, real *S, real *dx)
{
$body}

static real first_move(const real *dx, real ey, real ref_term, real u_prev)
{
    /* u(k-1) + Δu(k) of eq. 23: g_x dx + g_y e_y + ref_term + g_u (u(k-1) - u_trim) */
    int j;
    real s = GAIN[0] * dx[0];
    for (j = 1; j < N; ++j) {
        s += GAIN[j] * dx[j];
    }
    return u_prev + (s + GAIN[N] * ey + ref_term + GAIN[N + 1] * (u_prev - U_TRIM));
}

static real applied_input(int ok, real u_plan, real u_prev, real u_closed)
{
    /* kernel.applied_input: the plan when solved, else the $fallback; never a NaN */
    real u;
    if (ok) {
        u = u_plan;
    } else {
        u = $fallback_value;
        (void)$unused;
        if (!isfinite(u)) {
            u = u_prev;
        }
    }
    return clip(u);
}
""")

# kernel.box_qp and kernel.box_qp_step on PLAN_G (M × M, by rows)
BOX_QP = Template("""#define M $m
#define QP_INTERIOR $interior
#define QP_SOLVED $solved
#define QP_ITERATION_LIMIT ($limit)

static real absval(real v)
{
    return v < 0 ? -v : v;
}

/* kernel.box_qp: min 1/2 d'G d + g'd, lo <= d_i <= hi, by a primal active-set method warm-started
 * from W; x holds the start and receives the solution; returns QP_SOLVED or QP_ITERATION_LIMIT. */
static int box_qp(const real *g, real lo, real hi, int32_t *W, real *x, real *work, int32_t *free_, int32_t *iters)
{
    real *L = work;
    real *rhs = work + M * M;
    real *xn = work + M * M + M;
    real *factored = work + M * M + 3 * M;
    const int valid = M * (M + 4);
    real scale = $zero, gmax, tol, s, step, t, p, worst, grad, lam;
    int i, j, a, b, cc, nf, same, it, block, side, leave;
    for (i = 0; i < M; ++i) {
        if (absval(g[i]) > scale) {
            scale = absval(g[i]);
        }
    }
    gmax = work[valid + 1];
    if (gmax == $zero) {
        for (i = 0; i < M; ++i) {
            for (j = 0; j < M; ++j) {
                if (absval(PLAN_G[i * M + j]) > gmax) {
                    gmax = absval(PLAN_G[i * M + j]);
                }
            }
        }
        work[valid + 1] = gmax;
    }
    if (gmax * (absval(lo) + absval(hi)) > scale) {
        scale = gmax * (absval(lo) + absval(hi));
    }
    tol = $tol * scale;
    for (i = 0; i < M; ++i) {
        if (W[i] < 0) {
            x[i] = lo;
        } else if (W[i] > 0) {
            x[i] = hi;
        } else if (x[i] < lo) {
            x[i] = lo;
        } else if (x[i] > hi) {
            x[i] = hi;
        }
    }
    for (it = 0; it < $cap; ++it) {
        nf = 0;
        same = work[valid] == $one;
        for (i = 0; i < M; ++i) {
            if (W[i] == 0) {
                free_[nf] = i;
                nf += 1;
            }
            if ((W[i] == 0) != (factored[i] == $one)) {
                same = 0;
            }
        }
        /* the minimiser over the free variables: G_FF x_F = -(g_F + G_FB x_B) */
        for (a = 0; a < nf; ++a) {
            i = free_[a];
            s = -g[i];
            for (j = 0; j < M; ++j) {
                if (W[j] != 0) {
                    s -= PLAN_G[i * M + j] * x[j];
                }
            }
            rhs[a] = s;
        }
        if (!same) { /* G_FF = L L', in place (lower triangle) */
            for (a = 0; a < nf; ++a) {
                for (b = 0; b <= a; ++b) {
                    L[a * M + b] = PLAN_G[free_[a] * M + free_[b]];
                }
            }
            for (a = 0; a < nf; ++a) {
                for (b = 0; b <= a; ++b) {
                    s = L[a * M + b];
                    for (cc = 0; cc < b; ++cc) {
                        s -= L[a * M + cc] * L[b * M + cc];
                    }
                    if (a == b) {
                        L[a * M + a] = $sqrt(s);
                    } else {
                        L[a * M + b] = s / L[b * M + b];
                    }
                }
            }
            for (i = 0; i < M; ++i) {
                factored[i] = W[i] == 0 ? $one : $zero;
            }
            work[valid] = $one;
        }
        for (a = 0; a < nf; ++a) {
            s = rhs[a];
            for (cc = 0; cc < a; ++cc) {
                s -= L[a * M + cc] * rhs[cc];
            }
            rhs[a] = s / L[a * M + a];
        }
        for (a = nf - 1; a >= 0; --a) {
            s = rhs[a];
            for (cc = a + 1; cc < nf; ++cc) {
                s -= L[cc * M + a] * rhs[cc];
            }
            rhs[a] = s / L[a * M + a];
        }
        for (i = 0; i < M; ++i) {
            xn[i] = x[i];
        }
        for (a = 0; a < nf; ++a) {
            xn[free_[a]] = rhs[a];
        }
        /* the longest feasible step towards it */
        step = $one;
        block = -1;
        side = 0;
        for (a = 0; a < nf; ++a) {
            i = free_[a];
            p = xn[i] - x[i];
            if (xn[i] < lo && p < $zero) {
                t = (lo - x[i]) / p;
                if (t < step) {
                    step = t;
                    block = i;
                    side = -1;
                }
            } else if (xn[i] > hi && p > $zero) {
                t = (hi - x[i]) / p;
                if (t < step) {
                    step = t;
                    block = i;
                    side = 1;
                }
            }
        }
        if (block >= 0) {
            for (a = 0; a < nf; ++a) {
                i = free_[a];
                x[i] = x[i] + step * (xn[i] - x[i]);
            }
            x[block] = side < 0 ? lo : hi;
            W[block] = side;
            continue;
        }
        for (i = 0; i < M; ++i) {
            x[i] = xn[i];
        }
        /* multipliers of the bound variables: lambda = +-(G x + g), positive when the bound holds x back */
        worst = -tol;
        leave = -1;
        for (i = 0; i < M; ++i) {
            if (W[i] != 0) {
                grad = g[i];
                for (j = 0; j < M; ++j) {
                    grad += PLAN_G[i * M + j] * x[j];
                }
                lam = W[i] < 0 ? grad : -grad;
                if (lam < worst) {
                    worst = lam;
                    leave = i;
                }
            }
        }
        if (leave < 0) {
            *iters = it + 1;
            return QP_SOLVED;
        }
        W[leave] = 0;
    }
    *iters = $cap;
    return QP_ITERATION_LIMIT;
}

/* kernel.box_qp_step: the active-set solve only when the unconstrained plan d* leaves the box */
static int box_qp_step(const real *dstar, real lo, real hi, int32_t *W, real *x, real *work, int32_t *free_,
                       int32_t *iters)
{
    real *g = work + M * (M + 2);
    real s;
    int i, j, feasible = 1;
    for (i = 0; i < M; ++i) {
        x[i] = dstar[i];
    }
    for (i = 0; i < M; ++i) {
        if (dstar[i] < lo || dstar[i] > hi) {
            feasible = 0;
            break;
        }
    }
    if (feasible) {
        for (i = 0; i < M; ++i) {
            W[i] = 0;
        }
        *iters = 0;
        return QP_INTERIOR;
    }
    for (i = 0; i < M; ++i) {
        s = $zero;
        for (j = 0; j < M; ++j) {
            s -= PLAN_G[i * M + j] * dstar[j];
        }
        g[i] = s;
    }
    return box_qp(g, lo, hi, W, x, work, free_, iters);
}
""")

# the plan d* = D (dx, e_y, u(k-1) - u_trim) + D_R R and the box QP step, inside the step
EXACT_STEP = Template("""    {
        int row, exit_;
        real s, ut = up - U_TRIM;
        for (row = 0; row < $m; ++row) {
            s = PLAN_D[row * $width] * dx[0];
            for (j = 1; j < N; ++j) {
                s += PLAN_D[row * $width + j] * dx[j];
            }
            s = s + PLAN_D[row * $width + $n] * ey + PLAN_D[row * $width + $n1] * ut;
$preview            ws->unconstrained[row] = s;
        }
        exit_ = box_qp_step(ws->unconstrained, U_MIN - up, U_MAX - up, ws->working_set, ws->plan, ws->qp_work,
                            ws->free_list, &ws->iterations);
        if (exit_ == QP_SOLVED) {
            un = up + ws->plan[0];
        }
        ok = exit_ != QP_ITERATION_LIMIT;
    }
""")
EXACT_PREVIEW = Template("""        for (j = 0; j < $p; ++j) {
            s += PLAN_DR[row * $p + j] * r[j];
        }
""")
REFERENCE_HELD = Template("""    acc = $zero;
    ey = yc - r[0];
""")
REFERENCE_PREVIEW = Template("""    acc = $zero;
    for (j = 0; j < $p; ++j) {
        acc += PREVIEW_GAIN[j] * r[j];
    }
    ey = yc;
""")
RESET_QP = Template("""    for (j = 0; j < $m; ++j) {
        ws->working_set[j] = 0;
        ws->free_list[j] = 0;
        ws->plan[j] = 0;
        ws->unconstrained[j] = 0;
    }
    for (j = 0; j < $work; ++j) {
        ws->qp_work[j] = 0; /* no factor yet, max |G_ij| not yet known */
    }
""")

# <prefix>.c: the data, the pieces above, and the interface (kernel.initial_state as the reset)
SOURCE = Template("""/* $p.c: depth MPC of $scenario (variant $variant), exported by mpc-depth.
 * Scenario fingerprint $fingerprint. The arithmetic is mpc_depth/kernel.py's, statement for
 * statement; compile without fused multiply-add (-ffp-contract=off) to get its numbers. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "$p.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

typedef ${p}_real real;

#define N $n
#define SAMPLE_TIME $sample_time
#define U_MIN $u_min
#define U_MAX $u_max
#define U_TRIM $u_trim

$data
$law
$qp
void ${p}_reset(${p}_workspace *ws, const real x0[N], real u_prev)
{
    int j;
    for (j = 0; j < N; ++j) {
        ws->increment_state[j] = x0[j];
        ws->increment_state[N + j] = x0[j];
        ws->increment_state[2 * N + j] = x0[j];
    }
    ws->increment_state[3 * N] = $zero * x0[$jz];
    ws->increment_state[3 * N + 1] = $rate0;
    ws->increment_state[3 * N + 2] = $zero * x0[$jz];
    ws->u_prev = u_prev;
    ws->k = 0;
    ws->iterations = 0;
${reset_qp}}

void ${p}_init(${p}_workspace *ws)
{
    ${p}_reset(ws, X0, $zero);
}

${p}_status ${p}_step(${p}_workspace *ws, const real y[${P}_N_MEASURED], const real r[${P}_N_REFERENCE], real *u)
{
    real dx[N];
    real yc, ey, acc, up, u_closed, un;
    int j, ok = 1;
    for (j = 0; j < ${P}_N_MEASURED; ++j) {
        if (!isfinite(y[j])) {
            *u = ws->u_prev;
            return ${P}_NONFINITE_INPUT;
        }
    }
    for (j = 0; j < ${P}_N_REFERENCE; ++j) {
        if (!isfinite(r[j])) {
            *u = ws->u_prev;
            return ${P}_NONFINITE_INPUT;
        }
    }
    up = ws->u_prev;
    yc = state_increment(ws->k, y, up, ws->increment_state, dx);
${reference}    u_closed = first_move(dx, ey, acc, up);
    un = u_closed;
    ws->iterations = 0;
${exact}    un = applied_input(ok, un, up, u_closed);
    ws->u_prev = un;
    if (ws->k < INT32_MAX) {
        ws->k += 1;
    }
    *u = un;
    return ok ? ${P}_OK : ${P}_ITERATION_LIMIT;
}
""")

# <prefix>.h
HEADER = Template("""/* $p.h: depth MPC of $scenario (variant $variant), exported by mpc-depth.
 * Scenario fingerprint $fingerprint. See README.md for the interface and units. */
#ifndef ${P}_H
#define ${P}_H

#include <stddef.h>
#include <stdint.h>

#define ${P}_N_STATES $n          /* the design model's states: $states */
#define ${P}_N_MEASURED $n_measured        /* numbers in y: the measured depth (m)$measured_note */
#define ${P}_N_REFERENCE $n_reference       /* numbers in r: $reference_note */
#define ${P}_PLAN $m              /* moves of the box QP's plan (0: the clipped closed form) */
#define ${P}_MAX_ITER $max_iter          /* the box QP's iteration cap */
#define ${P}_SAMPLE_TIME $sample_time /* s: call ${p}_step once per sample */
#define ${P}_U_MIN $u_min   /* $unit: the input box */
#define ${P}_U_MAX $u_max

typedef $real ${p}_real;

typedef enum {
    ${P}_OK = 0,              /* u is the controller's move */
    ${P}_ITERATION_LIMIT = 1, /* the box QP reached ${P}_MAX_ITER: u is the $fallback */
    ${P}_NONFINITE_INPUT = 2  /* y or r held a NaN or an infinity: u is u(k-1), the workspace unchanged */
} ${p}_status;

/* The caller-owned workspace: everything the controller remembers from one sample to the next. */
typedef struct {
    ${p}_real increment_state[$state_size]; /* x(k-1), the estimate, its previous value, y(k-1), v(k-1), d */
    ${p}_real u_prev;                /* u(k-1), the input applied last */
    int32_t k;                      /* samples since the last reset */
    int32_t iterations;             /* the box QP's iterations at the last step (0: not needed) */
${qp_members}} ${p}_workspace;

/* Reset to the scenario's initial state (u(-1) = 0); call once before the first step. */
void ${p}_init(${p}_workspace *ws);

/* Reset to the design-model state x0 (${P}_N_STATES numbers) and u(-1) = u_prev. */
void ${p}_reset(${p}_workspace *ws, const ${p}_real x0[${P}_N_STATES], ${p}_real u_prev);

/* One sample: from y (${P}_N_MEASURED) and r (${P}_N_REFERENCE), the input u(k) ($unit),
 * clipped to [${P}_U_MIN, ${P}_U_MAX]. Returns ${P}_OK, ${P}_ITERATION_LIMIT or ${P}_NONFINITE_INPUT. */
${p}_status ${p}_step(${p}_workspace *ws, const ${p}_real y[${P}_N_MEASURED], const ${p}_real r[${P}_N_REFERENCE],
                      ${p}_real *u);

#endif /* ${P}_H */
""")
QP_MEMBERS = Template("""    /* the box QP's warm start and scratch (kernel.box_qp's layout) */
    int32_t working_set[$m];               /* 0 free, -1 at the lower bound, +1 at the upper */
    int32_t free_list[$m];
    ${p}_real plan[$m];                     /* the plan's cumulative increments d = U - u(k-1) */
    ${p}_real unconstrained[$m];            /* d*, the unconstrained plan */
    ${p}_real qp_work[$work];    /* its Cholesky factor (kept), vectors, flags */
""")

# main.c: a step response on the design model
EXAMPLE = Template("""/* main.c: a step response of the exported controller, $depth0 m to
 * $target m, on its own design model (a linear plant), printed as CSV. The only file
 * of the folder that prints; the controller itself ($p.c) has no I/O. */
#include <stdio.h>

#include "$p.h"

#define SAMPLES 600

static const ${p}_real A[$nn] = {$A};
static const ${p}_real B[$n] = {$B};
static const ${p}_real C[$n] = {$C};
static const ${p}_real X0[$n] = {$X0};

int main(void)
{
    ${p}_workspace ws;
    ${p}_real x[$n], next[$n], y[${P}_N_MEASURED], r[${P}_N_REFERENCE], u = 0, depth, noise = 0;
    int i, j, k, capped = 0;
    ${p}_status status;
    for (j = 0; j < $n; ++j) {
        x[j] = X0[j];
    }
    ${p}_init(&ws);
    printf("t,r,depth,u,status,iterations\\n");
    for (k = 0; k < SAMPLES; ++k) {
        depth = 0;
        for (j = 0; j < $n; ++j) {
            depth += C[j] * x[j];
        }
$measured$reference        status = ${p}_step(&ws, y, r, &u);
        capped += status == ${P}_ITERATION_LIMIT;
        printf("%.4f,%.6g,%.9g,%.9g,%d,%d\\n", k * ${P}_SAMPLE_TIME, (double)r[0], (double)depth, (double)u, (int)status,
               (int)ws.iterations);
        for (i = 0; i < $n; ++i) {
            next[i] = B[i] * u;
            for (j = 0; j < $n; ++j) {
                next[i] += A[i * $n + j] * x[j];
            }
        }
        for (i = 0; i < $n; ++i) {
            x[i] = next[i];
        }
    }
    fprintf(stderr, "%d samples, %d at the iteration cap\\n", SAMPLES, capped);
    return 0;
}
""")

MAKEFILE = Template("""# Builds the exported controller: `make` (the example, a step response), `make lib$p.a`.
CC ?= cc
CFLAGS ?= $flags

all: example

example: main.c $p.c $p.h
\t$$(CC) $$(CFLAGS) -o $$@ main.c $p.c -lm

lib$p.a: $p.c $p.h
\t$$(CC) $$(CFLAGS) -c $p.c -o $p.o
\tar rcs $$@ $p.o

clean:
\trm -f example $p.o lib$p.a

.PHONY: all clean
""")

CMAKE = Template("""cmake_minimum_required(VERSION 3.10)
project($p C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

add_library($p STATIC $p.c)
target_include_directories($p PUBLIC $${CMAKE_CURRENT_SOURCE_DIR})
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  # no fused multiply-add: the C then gives the Python controller's numbers
  target_compile_options($p PRIVATE -Wall -Wextra -Wpedantic -ffp-contract=off)
endif()
find_library(MATH_LIBRARY m)
if(MATH_LIBRARY)
  target_link_libraries($p PUBLIC $${MATH_LIBRARY})
endif()

add_executable(${p}_example main.c)
target_link_libraries(${p}_example $p)
""")

README = Template("""# $p: the depth controller of `$scenario`, variant `$variant`

Exported by `mpc-depth export` from `$source` (scenario fingerprint `$fingerprint`, solver
`$solver`, $precision precision). C99, no dynamic memory, no global mutable state, only
`<math.h>`, `<stddef.h>` and `<stdint.h>`; the caller owns the workspace.

## Interface

```c
#include "$p.h"

${p}_workspace ws;                 /* caller-owned: static, on the stack, anywhere */
${p}_init(&ws);                    /* the scenario's initial state, u(-1) = 0 */
/* every $sample_time s (`${P}_SAMPLE_TIME`): */
${p}_status s = ${p}_step(&ws, y, r, &u);
```

- `y` ($n_measured, `${P}_N_MEASURED`): $y_text.
- `r` ($n_reference, `${P}_N_REFERENCE`): $r_text.
- `u`: the input to apply until the next sample ($unit: $u_text),
  within [`${P}_U_MIN`, `${P}_U_MAX`] = [$u_min, $u_max] $unit.
- `${p}_reset(&ws, x0, u_prev)` starts again from the design-model state `x0` ($n numbers:
  $states) with u(-1) = u_prev.
- The status: `${P}_OK`; `${P}_ITERATION_LIMIT` (the box QP's cap, below); `${P}_NONFINITE_INPUT`
  (a NaN or an infinity in y or r: u is u(k-1) and the workspace is left as it was).

The state increment comes from $state_text. The move is $law. u_trim = $u_trim $unit.
$cap
## Building

`make` builds the example (`main.c`, a 1 m step on the design model, printed as CSV) with
`$flags`; `make lib$p.a` the library alone; CMake: `add_subdirectory` this folder and link `$p`.
Keep `-ffp-contract=off` (and no `-ffast-math`): the C then gives the Python controller's numbers.
`mpc-depth export … --check` compiles this code and runs the scenario's closed loop with it.
""")
README_CAP = Template("""
## The iteration cap

The box QP stops after `${P}_MAX_ITER` = $max_iter iterations. On the cap `${p}_step` returns
`${P}_ITERATION_LIMIT` and applies the $fallback (chosen at export: `--on-cap`).
$bound
""")
