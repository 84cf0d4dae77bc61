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
from mpc_depth.export import ctext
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
    # in float, the value float holds (a value below float's least magnitude is its 0, not a constant
    # the compiler truncates with a warning)
    text = repr(v) if precision == "double" else f"{float(np.float32(v)):.9g}"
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
    p, m = spec.prefix, spec.plan_size
    qp = ctext.QP_MEMBERS.substitute(m=m, p=p, work=core.qp_work_size(m)) if spec.exact else ""
    return ctext.HEADER.substitute(
        _names(spec),
        states=", ".join(spec.states),
        n_measured=spec.measured_size,
        measured_note=", then the vehicle's state" if spec.state == "true" else "",
        n_reference=spec.reference_size,
        reference_note="R(k+1) ... R(k+p), the depth set-points (m)"
        if spec.preview
        else "r(k), the depth set-point (m)",
        m=m,
        max_iter=spec.max_iter,
        sample_time=number(spec.sample_time, "double"),
        u_min=number(spec.u_min, "double"),
        u_max=number(spec.u_max, "double"),
        unit=_unit(spec),
        real="double" if spec.precision == "double" else "float",
        fallback=_fallback(spec),
        state_size=core.state_size(spec.n),
        qp_members=qp,
    )


def _names(spec: ControllerSpec) -> dict:
    """The substitutions every file shares."""
    return {
        "p": spec.prefix,
        "P": _upper(spec),
        "n": spec.n,
        "scenario": spec.scenario,
        "variant": spec.variant,
        "fingerprint": spec.fingerprint,
        "zero": number(0, spec.precision),
        "one": number(1, spec.precision),
    }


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
    names = _names(spec)
    c = lambda v: number(v, spec.precision)  # noqa: E731
    m = spec.plan_size
    jz, jv = int(spec.increment[-2]), int(spec.increment[-1])
    z = max(jz, 0)
    reference = (
        ctext.REFERENCE_PREVIEW.substitute(names, p=spec.prediction_horizon)
        if spec.preview
        else ctext.REFERENCE_HELD.substitute(names)
    )
    return ctext.SOURCE.substitute(
        names,
        sample_time=c(spec.sample_time),
        u_min=c(spec.u_min),
        u_max=c(spec.u_max),
        u_trim=c(spec.u_trim),
        data=_data(spec),
        law=_law(spec, names, jz, jv),
        qp=_qp_code(spec, names) if spec.exact else "",
        jz=z,
        rate0=f"x0[{jv}]" if jv >= 0 else f"{names['zero']} * x0[{z}]",
        reset_qp=ctext.RESET_QP.substitute(m=m, work=core.qp_work_size(m)) if spec.exact else "",
        reference=reference,
        exact=_exact_step(spec) if spec.exact else "",
    )


def _exact_step(spec: ControllerSpec) -> str:
    n, pr = spec.n, spec.prediction_horizon
    preview = ctext.EXACT_PREVIEW.substitute(p=pr) if spec.preview else ""
    return ctext.EXACT_STEP.substitute(m=spec.plan_size, width=n + 2, n=n, n1=n + 1, preview=preview)


def _law(spec: ControllerSpec, names: dict, jz: int, jv: int) -> str:
    """state_increment of the spec's kind (kernel.state_increment) with its helpers, the clipping,
    first_move and applied_input."""
    kind = spec.state
    helpers = ""
    if kind == "true":
        body = ctext.TRUE_BODY
    elif kind == "model":
        body, helpers = ctext.MODEL_BODY, ctext.PREDICT
    elif kind == "measured":
        from_model = spec.n > 2 or jv < 0
        body = "    real dz, dv, vm;\n" + (ctext.MEASURED_MODEL if from_model else "    (void)u_prev;\n")
        body += ctext.MEASURED_BODY.substitute(names, jz=jz)
        body += (f"    dx[{jv}] = dv;\n" if jv >= 0 else "    (void)dv;\n") + "    return y[0];\n"
        helpers = ctext.PREDICT if from_model else ""
    else:
        body, helpers = ctext.KALMAN_BODY, ctext.PREDICT + "\n" + ctext.OUTPUT_OF.substitute(names)
    hold = spec.on_cap == "hold"
    return ctext.LAW.substitute(
        helpers=helpers,
        body=body,
        fallback=_fallback(spec),
        fallback_value="u_prev" if hold else "u_closed",
        unused="u_closed" if hold else "u_prev",
    )


def _qp_code(spec: ControllerSpec, names: dict) -> str:
    return ctext.BOX_QP.substitute(
        names,
        m=spec.plan_size,
        interior=core.QP_INTERIOR,
        solved=core.QP_SOLVED,
        limit=core.QP_ITERATION_LIMIT,
        tol=number(QP_TOLERANCE[spec.precision], spec.precision),
        cap=f"{_upper(spec)}_MAX_ITER",
        sqrt="sqrt" if spec.precision == "double" else "sqrtf",
    )


def example(spec: ControllerSpec) -> str:
    """main.c: a step response on the design model (the only file that prints)."""
    A, B, C = spec.design
    n, pr = spec.n, spec.precision
    depth0 = float(np.dot(C, spec.x0))
    target = depth0 + 1.0
    measured = "    y[0] = depth + noise;\n"
    if spec.state == "true":
        measured += f"    for (j = 0; j < {n}; ++j) {{\n        y[1 + j] = x[j];\n    }}\n"
    reference = (
        f"    for (j = 0; j < {_upper(spec)}_N_REFERENCE; ++j) {{\n        r[j] = {number(target, pr)};\n    }}\n"
    )
    join = lambda values: ", ".join(number(v, pr) for v in np.ravel(values))  # noqa: E731
    return ctext.EXAMPLE.substitute(
        _names(spec),
        depth0=number(depth0, "double"),
        target=number(target, "double"),
        nn=n * n,
        A=join(A),
        B=join(B),
        C=join(C),
        X0=join(spec.x0),
        measured=measured,
        reference=reference,
    )


def makefile(spec: ControllerSpec) -> str:
    return ctext.MAKEFILE.substitute(p=spec.prefix, flags=C_FLAGS)


def cmake(spec: ControllerSpec) -> str:
    return ctext.CMAKE.substitute(p=spec.prefix)


STATE_TEXT = {
    "true": "the vehicle's state, as given in y (Δx from its previous value)",
    "model": "the design model run on the applied inputs (an internal model)",
    "measured": "finite differences of the measured depth (and the design model for any other state)",
    "kalman": "a steady-state Kalman filter on the measured depth; the controller sees its filtered depth",
}


def _numbers(k: int) -> str:
    return f"{k} number" if k == 1 else f"{k} numbers"


def readme(spec: ControllerSpec, bound_text: str = "") -> str:
    names = _names(spec)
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
    law = (
        f"the exact box-constrained QP of the plan's {spec.plan_size} moves (the kernel's active-set method, "
        "warm-started from the last sample's active set; solved only when the unconstrained plan leaves the box)"
        if spec.exact
        else "the unconstrained closed form (eq. 23), clipped to the box"
    )
    cap = (
        ctext.README_CAP.substitute(names, max_iter=spec.max_iter, fallback=_fallback(spec), bound=bound_text)
        if spec.exact
        else ""
    )
    return ctext.README.substitute(
        names,
        source=spec.source,
        solver=spec.solver,
        precision=spec.precision,
        sample_time=f"{spec.sample_time:g}",
        n_measured=_numbers(spec.measured_size),
        n_reference=_numbers(spec.reference_size),
        y_text=y_text,
        r_text=r_text,
        unit=unit,
        u_text="thrust, positive down" if unit == "N" else "fin angle",
        u_min=f"{spec.u_min:g}",
        u_max=f"{spec.u_max:g}",
        states=", ".join(spec.states),
        state_text=STATE_TEXT[spec.state],
        law=law,
        u_trim=f"{spec.u_trim:g}",
        cap=cap,
        flags=C_FLAGS,
    )
