"""Speed of mpc-depth on the paper's problem (m = 8, p = 80, 2400 samples, nonlinear plant, noise),
against a CVXPY formulation of the same QP, with the machine named. `make bench` runs it.

Every figure is measured in this one run; ratios compare figures of this run only. Medians with the
10th-90th percentile spread. Timing is wall-clock (time.perf_counter) on an otherwise idle machine.
`python benchmarks/bench.py electrical` prints only the electrical cost's figures, `... native` only
the native back-end's (step, run and sweep against Clarabel and the quadratic batch path),
`... states` only the batch path by state count.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STEP = ROOT / "configs" / "paper" / "step.yaml"
SINE = ROOT / "configs" / "paper" / "sine.yaml"


def machine() -> str:
    cpu = platform.processor() or "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numpy

    return (
        f"{cpu}, {os.cpu_count()} cores; {platform.system()} {platform.release()}; "
        f"Python {platform.python_version()}, numpy {numpy.__version__}"
    )


def spread(values) -> tuple[float, float, float]:
    a = np.asarray(values, dtype=float)
    return float(np.median(a)), float(np.percentile(a, 10)), float(np.percentile(a, 90))


def fmt(med, lo, hi, unit):
    return f"{med:,.2f} {unit} ({lo:,.2f}–{hi:,.2f})"


def energy_settings(name=STEP, overrides=()):
    from mpc_depth.config import load_scenario

    sc = load_scenario(name, ["compare={energy: {}}", "baseline=energy", *overrides])
    return sc, sc.controller


def per_step_times():
    """Controller time per step inside the library's closed loop, per back-end."""
    from mpc_depth.loop.simulate import simulate_variant

    rows = {}
    for solver in ("closed", "daqp", "osqp", "clarabel"):
        sc, s = energy_settings(overrides=[f"controller.solver={solver}"])
        simulate_variant(sc, "energy", s)  # warm up
        times = simulate_variant(sc, "energy", s).solve_time * 1e6
        rows[solver] = spread(times)
    return rows


def whole_runs(repeats=15):
    """A whole 2400-sample run through the library (controller, plant, noise, recording)."""
    from mpc_depth.loop.simulate import simulate_variant

    rows = {}
    for solver, n in (("closed", repeats), ("daqp", max(3, repeats // 3)), ("osqp", 3), ("clarabel", 3)):
        sc, s = energy_settings(overrides=[f"controller.solver={solver}"])
        simulate_variant(sc, "energy", s)
        t = []
        for _ in range(n):
            t0 = time.perf_counter()
            simulate_variant(sc, "energy", s)
            t.append((time.perf_counter() - t0) * 1e3)
        rows[solver] = spread(t)
    return rows


def batch(n_cells=1000):
    """The closed-form batch path (the compiled kernel): runs per second on one core."""
    from mpc_depth.config import load_scenario_dict, scenario_from_dict
    from mpc_depth.loop.batch import make_case

    base = load_scenario_dict(SINE)
    alphas = np.geomspace(0.01, 0.5, 50)
    betas = np.linspace(0.0, 0.005, n_cells // 50)
    cases = []
    for a in alphas:
        for b in betas:
            sc = scenario_from_dict(base, str(SINE), [("controller.alpha", float(a)), ("controller.beta", float(b))])
            cases.append(make_case(sc, sc.controller, seed=1))
    out = {"numba": timed_rate(cases)}
    return out, len(cases)


def _sweep_seconds(solver, n_cells, workers, fast=True):
    """Wall time of `mpc-depth sweep configs/paper/sine.yaml --grid controller.beta=0:0.01:N --seeds 1`
    in the library (validation, batch or one-run path, metrics, CSV, summaries), and its row count."""
    import tempfile
    from dataclasses import replace

    from mpc_depth.studies.sweep import make_sweep, parse_axis, run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        sw = make_sweep(
            SINE,
            {"controller.beta": parse_axis(f"0:0.01:{n_cells}", "grid")},
            seeds=1,
            overrides=[f"controller.solver={solver}"],
        )
        if not fast:
            sw = replace(sw, fast=False)
        result = run_sweep(sw, Path(tmp), workers=workers)
        dt = time.perf_counter() - t0
    assert result.n_rows == n_cells and result.paths.get("batch" if fast else "single") == n_cells
    return dt


def sweep_rates(workers, big=10_010, small=10, repeats=3):
    """Rows per second of a sweep at the margin: (T(big cells) − T(small cells)) / (big − small),
    so start-up (processes, imports, numba's cache) cancels out. Median of `repeats`."""
    out = {}
    for solver, fast, n_big in (("closed", True, big), ("daqp", True, big), ("daqp", False, 210)):
        rates = []
        for _ in range(repeats):
            t_small = _sweep_seconds(solver, small, workers, fast)
            t_big = _sweep_seconds(solver, n_big, workers, fast)
            rates.append((n_big - small) / max(t_big - t_small, 1e-9))
        out[(solver, "batch" if fast else "one-run")] = spread(rates)
    return out


def timed_rate(cases) -> tuple[float, float, float]:
    """Runs per second of the batch path on `cases` (run_cases), after a warm-up of 4: median of 3."""
    from mpc_depth.loop.batch import run_cases

    run_cases(cases[:4])  # compile / warm up
    t = []
    for _ in range(3):
        t0 = time.perf_counter()
        run_cases(cases)
        t.append(len(cases) / (time.perf_counter() - t0))
    return spread(t)


def kernel_alone(n_runs=2000):
    """The compiled kernel alone on the sweep's runs (one core): runs per second, median of 3."""
    from mpc_depth.config import load_scenario
    from mpc_depth.loop.batch import make_case

    sc = load_scenario(SINE)
    cases = [
        make_case(sc, sc.controller.model_copy(update={"beta": float(b)}), seed=1)
        for b in np.linspace(0.0, 0.01, n_runs)
    ]
    return timed_rate(cases)


VEHICLES = ROOT / "configs" / "vehicles"
# one length for every model (1200 samples) and the same settings apart from the model's own weights
STATE_COUNTS = {
    "2-state paper heave (nonlinear, RK4)": (
        STEP,
        [
            "duration=200",
            "reference.levels=[[0,1],[100,0]]",
            "metrics.error_window=[0,200]",
            "metrics.steady_windows=[]",
        ],
    ),
    "3-state heave with thruster lag (linear)": (
        VEHICLES / "bluerov2-heavy_lag_state_space.yaml",
        ["duration=120", "metrics.steady_windows=[]"],
    ),
    "4-state DSRV, w q θ z (linear)": (
        VEHICLES / "dsrv_step.yaml",
        [
            "duration=240",
            "reference.levels=[[5,10],[120,0]]",
            "metrics.steady_windows=[]",
            "metrics.error_window=[0,240]",
        ],
    ),
}


def by_state_count(n_runs=640):
    """The batch path's runs per second by the design model's state count, one core, median of 3: the
    same 1200 samples, p and m as each config, state true, β over a grid."""
    from mpc_depth.config import load_scenario
    from mpc_depth.loop.batch import make_case

    out = {}
    for solver in ("closed", "daqp"):
        for label, (path, over) in STATE_COUNTS.items():
            sc = load_scenario(path, over + [f"controller.solver={solver}", "controller.state=true"])
            betas = np.linspace(0.0, 2.0 * sc.controller.beta + 1e-6, n_runs)
            cases = [make_case(sc, sc.controller.model_copy(update={"beta": float(b)}), seed=1) for b in betas]
            out[(solver, label)] = timed_rate(cases)
    return out


def print_state_counts() -> None:
    rates = by_state_count()
    print("\nthe batch path by state count: 1200 samples, state true, one core (runs/s, median of 3)")
    for solver in ("closed", "daqp"):
        first = None
        for label in STATE_COUNTS:
            med, lo, hi = rates[(solver, label)]
            first = first or med
            print(
                f"  {solver:7s} {label:42s} {med:9,.0f} runs/s ({lo:,.0f}–{hi:,.0f})   {med / first:5.2f}× the 2-state"
            )


def cvxpy_peer(steps=300):
    """The same QP posed in CVXPY with Parameters, solved by OSQP and Clarabel through CVXPY, in shadow
    mode on the states of our DAQP-driven loop: first moves checked against ours, then timed."""
    try:
        import cvxpy as cp
    except ImportError:
        return None
    from mpc_depth.control.controller import EnergyMPC
    from mpc_depth.loop.simulate import design_from_scenario, loop_inputs, plant_from_scenario, run_loop

    sc, s = energy_settings(overrides=["controller.solver=daqp"])
    ctrl = EnergyMPC.from_settings(design_from_scenario(sc), s)
    states = []
    run_loop(
        ctrl,
        plant_from_scenario(sc),
        loop_inputs(sc, s.state, s.prediction_horizon),
        on_step=lambda k, dx, y, r, up, res: states.append((*dx, y, r, up, res.u - up)),
    )
    pred = ctrl.prediction
    p, m = pred.S_u.shape
    dU = cp.Variable(m)
    e = cp.Parameter(p)
    u_prev = cp.Parameter()
    U = u_prev + pred.I_delta @ dU
    cost = cp.sum_squares(pred.S_u @ dU - e) + s.alpha**2 * cp.sum_squares(dU) + s.beta * cp.sum_squares(U)
    problem = cp.Problem(cp.Minimize(cost), [U <= s.u_max, U >= -s.u_max])
    idx = np.linspace(0, len(states) - 1, steps).astype(int)
    out = {}
    for solver, opts in (
        ("OSQP", {"eps_abs": 1e-12, "eps_rel": 1e-12, "polish": True, "max_iter": 200000}),
        ("CLARABEL", {"tol_gap_abs": 1e-13, "tol_gap_rel": 1e-13, "tol_feas": 1e-13}),
    ):
        worst, times = 0.0, []
        for i in idx:
            d0, d1, y, r, up, ref_move = states[i]
            e.value = r - pred.S_x @ np.array([d0, d1]) - y
            u_prev.value = up
            t0 = time.perf_counter()
            problem.solve(solver=solver, warm_start=True, **opts)
            times.append((time.perf_counter() - t0) * 1e6)
            worst = max(worst, abs(float(dU.value[0]) - ref_move))
        out[f"cvxpy+{solver.lower()}"] = (spread(times), worst)
    return out


def electrical_step_times(gamma=0.01):
    """The electrical cost's power-cone program per step inside the closed loop (Clarabel, with and
    without the active-set polish; SCS), symmetric and with reverse_efficiency_ratio 0.7, and the
    per-step first-move gap between Clarabel and SCS measured in shadow mode on the same states."""
    from mpc_depth.control.controller import EnergyMPC
    from mpc_depth.loop.simulate import (
        design_from_scenario,
        loop_inputs,
        plant_from_scenario,
        run_loop,
        simulate_variant,
    )

    rows = {}
    for rho in (1.0, 0.7):
        base = [
            "controller.cost=electrical",
            f"controller.gamma={gamma}",
            "controller.beta=0",
            f"power.reverse_efficiency_ratio={rho}",
        ]
        for label, extra in (
            ("clarabel", []),
            ("clarabel, no polish", ["controller.solver_options={polish: false}"]),
            ("scs", ["controller.solver=scs"]),
        ):
            solver = ["controller.solver=clarabel"] if not label.startswith("scs") else []
            sc, s = energy_settings(overrides=base + solver + extra)
            t0 = time.perf_counter()
            traj = simulate_variant(sc, "energy", s)
            wall = time.perf_counter() - t0
            rows[(rho, label)] = (spread(traj.solve_time * 1e6), float(np.median(traj.iterations)), wall)
    sc, s = energy_settings(
        overrides=[
            "controller.cost=electrical",
            f"controller.gamma={gamma}",
            "controller.beta=0",
            "controller.solver=clarabel",
        ]
    )
    model = design_from_scenario(sc)
    ctrl = EnergyMPC.from_settings(model, s, power=sc.power)
    other = EnergyMPC.from_settings(model, s.model_copy(update={"solver": "scs"}), power=sc.power)
    gaps = []

    def on_step(k, dx, y, r, up, res):
        q = ctrl.qp.linear_term_held(dx, y, r, up)
        lo, hi = ctrl.qp.bounds(up)
        o = other.backend.solve(q, lo, hi, up)
        gaps.append(abs(float(o.x[0]) - (res.u - up)) if o.ok else float("inf"))

    run_loop(ctrl, plant_from_scenario(sc), loop_inputs(sc, s.state, s.prediction_horizon), on_step=on_step)
    return rows, max(gaps)


def print_electrical() -> None:
    rows, gap = electrical_step_times()
    print(
        "electrical cost (power cones), paper step, γ = 0.01 m²/J, β = 0: time per step inside the closed loop "
        "(median, p10-p90), median interior-point iterations, whole run"
    )
    for (rho, label), ((med, lo, hi), iters, wall) in rows.items():
        print(f"  ratio {rho:3.1f}  {label:20s} {fmt(med, lo, hi, 'µs'):36s} {iters:5.0f} it   {wall:6.2f} s")
    print(f"  Clarabel against SCS in shadow mode, 2400 steps: max |Δu − Δu_scs| {gap:.1e} N (target 1e-5 N)")


ELECTRICAL = ["controller.cost=electrical", "controller.beta=0", "controller.alpha=0.0535"]


def _grid_sweep_seconds(grid: str, values: str, overrides, path=SINE, workers=1) -> tuple[float, dict]:
    """Wall time of a sweep over `grid` in the library, and its rows by path."""
    import tempfile

    from mpc_depth.studies.sweep import make_sweep, parse_axis, run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        sw = make_sweep(path, {grid: parse_axis(values, "grid")}, seeds=1, overrides=list(overrides))
        result = run_sweep(sw, Path(tmp), workers=workers)
        return time.perf_counter() - t0, dict(result.paths)


def _median3(fn) -> float:
    return float(np.median([fn() for _ in range(3)]))


def native_figures(gamma=0.0017, cells=410, small=10):
    """The electrical cost on `native` against Clarabel and against the quadratic batch path, each
    figure the median of 3 in this run: the step (µs inside the loop), one whole run (one-run path
    and batch path), and a sweep at the margin (T(cells) − T(small)) / (cells − small): the sine with
    a γ grid on native against the same sweep with a β grid on the closed form, one worker."""
    from mpc_depth.loop.batch import make_case, run_cases
    from mpc_depth.loop.simulate import simulate_variant

    out: dict = {}
    el = [*ELECTRICAL, f"controller.gamma={gamma}"]
    settings = {
        "native": energy_settings(overrides=[*el, "controller.solver=native"]),
        "clarabel": energy_settings(overrides=[*el, "controller.solver=clarabel"]),
        "daqp": energy_settings(overrides=["controller.solver=daqp"]),
        "closed": energy_settings(overrides=["controller.solver=closed"]),
    }
    for name, (sc, st) in settings.items():
        traj = simulate_variant(sc, "energy", st)  # warm up (numba's cache)
        out[("step", name)] = float(np.median(traj.solve_time * 1e6))
        out[("iterations", name)] = (float(np.median(traj.iterations)), int(traj.iterations.max()))

        def one_run(sc=sc, st=st):
            t0 = time.perf_counter()
            simulate_variant(sc, "energy", st)
            return time.perf_counter() - t0

        out[("run", name)] = _median3(one_run)
        if name != "clarabel":
            case = make_case(sc, st, seed=0)
            run_cases([case])

            def batch_run(case=case):
                t0 = time.perf_counter()
                run_cases([case])
                return time.perf_counter() - t0

            out[("batch run", name)] = _median3(batch_run)
    for label, grid, values, over in (
        ("native", "controller.gamma", "0.0001:0.03:{}", [*ELECTRICAL, "controller.solver=native"]),
        ("closed", "controller.beta", "0:0.01:{}", ["controller.solver=closed"]),
        ("daqp", "controller.beta", "0:0.01:{}", ["controller.solver=daqp"]),
    ):
        rates = []
        for _ in range(3):
            t_small, _ = _grid_sweep_seconds(grid, values.format(small), over)
            t_big, paths = _grid_sweep_seconds(grid, values.format(cells), over)
            assert paths == {"batch": cells}, paths
            rates.append((cells - small) / max(t_big - t_small, 1e-9))
        out[("sweep", label)] = float(np.median(rates))
    t_el, paths = _grid_sweep_seconds(
        "controller.gamma", "0.0001:0.03:4", [*ELECTRICAL, "controller.solver=clarabel"], workers=1
    )
    out[("sweep", "clarabel")] = 4 / t_el  # (4 cells on the one-run path, start-up included)
    return out


TABLE = ["power.thruster={preset: t200-16v}", "controller.u_min=-16"]  # one T200 at 16 V, the paper's box


def table_step_figures(gamma=0.002) -> dict:
    """The table map's electrical cost per step inside the loop (µs, median over the run's steps, the
    median of 3 runs in this one): on native (kernel.envelope_qp) and on DAQP by segments, against the
    quadratic cost on DAQP on the same scenario (the issue's 3× is against that)."""
    from mpc_depth.loop.simulate import simulate_variant

    el = [*TABLE, *ELECTRICAL, f"controller.gamma={gamma}"]
    cases = {
        "native": energy_settings(overrides=[*el, "controller.solver=native"]),
        "daqp segments": energy_settings(overrides=[*el, "controller.solver=daqp"]),
        "daqp quadratic": energy_settings(overrides=[*TABLE, "controller.solver=daqp"]),
    }
    out = {}
    for name, (sc, st) in cases.items():
        simulate_variant(sc, "energy", st)  # warm up (numba's cache)
        runs = [simulate_variant(sc, "energy", st) for _ in range(3)]
        out[name] = float(np.median([np.median(t.solve_time) * 1e6 for t in runs]))
        out[name, "iterations"] = float(np.median(runs[0].iterations))
    return out


def print_native() -> None:
    t = table_step_figures()
    print(
        "\nthe table map's electrical cost (one T200 at 16 V, γ = 0.002 m²/J, the paper step), per step inside the "
        f"loop, medians of 3 in this run: native {t['native']:.1f} µs ({t['native', 'iterations']:.0f} iterations "
        f"median), daqp by segments {t['daqp segments']:.1f} µs, the quadratic cost on daqp {t['daqp quadratic']:.1f} µs: "
        f"native / quadratic daqp {t['native'] / t['daqp quadratic']:.2f}× (target ≤ 3×), daqp segments / quadratic "
        f"daqp {t['daqp segments'] / t['daqp quadratic']:.1f}×"
    )
    f = native_figures()
    print(
        "\nthe electrical cost on native (γ = 0.0017 m²/J, β = 0, α = 0.0535): against Clarabel and the quadratic "
        "batch path, medians of 3 in this run"
    )
    it, worst = f[("iterations", "native")]
    print(
        f"  step inside the loop: native {f[('step', 'native')]:.1f} µs ({it:.0f} iterations median, {worst} worst), "
        f"clarabel {f[('step', 'clarabel')]:.0f} µs: {f[('step', 'clarabel')] / f[('step', 'native')]:.0f}×; "
        f"daqp {f[('step', 'daqp')]:.1f} µs, closed {f[('step', 'closed')]:.1f} µs"
    )
    print(
        f"  one run, one-run path: native {f[('run', 'native')] * 1e3:.1f} ms, clarabel {f[('run', 'clarabel')] * 1e3:.0f} ms: "
        f"{f[('run', 'clarabel')] / f[('run', 'native')]:.1f}× (target 30×); daqp {f[('run', 'daqp')] * 1e3:.1f} ms, "
        f"closed {f[('run', 'closed')] * 1e3:.1f} ms"
    )
    print(
        f"  one run, batch path: native {f[('batch run', 'native')] * 1e3:.1f} ms "
        f"({f[('run', 'clarabel')] / f[('batch run', 'native')]:.0f}× clarabel's one-run), "
        f"daqp {f[('batch run', 'daqp')] * 1e3:.1f} ms, closed {f[('batch run', 'closed')] * 1e3:.1f} ms: "
        f"native / daqp {f[('batch run', 'native')] / f[('batch run', 'daqp')]:.2f}×"
    )
    print(
        f"  sweep of the sine at the margin, one worker: native γ grid {f[('sweep', 'native')]:,.0f} rows/s, "
        f"closed β grid {f[('sweep', 'closed')]:,.0f}, daqp β grid {f[('sweep', 'daqp')]:,.0f}, "
        f"clarabel γ grid (one-run path) {f[('sweep', 'clarabel')]:.1f}: native / closed "
        f"{f[('sweep', 'native')] / f[('sweep', 'closed')]:.2f} (target ≥ 0.25), native / daqp "
        f"{f[('sweep', 'native')] / f[('sweep', 'daqp')]:.2f}, native / clarabel "
        f"{f[('sweep', 'native')] / f[('sweep', 'clarabel')]:,.0f}×"
    )


def main() -> int:
    print(f"machine: {machine()}")
    if sys.argv[1:] == ["electrical"]:
        print_electrical()
        print_native()
        return 0
    if sys.argv[1:] == ["native"]:
        print_native()
        return 0
    if sys.argv[1:] == ["states"]:
        print_state_counts()
        return 0
    print("problem: paper step (energy variant), m = 8, p = 80, 2400 samples, nonlinear plant, 28 dBW noise\n")
    steps = per_step_times()
    closed = steps["closed"][0]
    print("controller time per step, inside the closed loop (median, p10-p90)")
    for name, (med, lo, hi) in steps.items():
        print(f"  {name:10s} {fmt(med, lo, hi, 'µs'):34s} {med / closed:8.1f}× closed")
    runs = whole_runs()
    closed_run = runs["closed"][0]
    print("\nwhole 2400-sample run through the library (median, p10-p90)")
    for name, (med, lo, hi) in runs.items():
        print(f"  {name:10s} {fmt(med, lo, hi, 'ms'):34s} {med / closed_run:8.1f}× closed")
    rates, n = batch()
    print(f"\nclosed-form batch path, {n} cells of the sine, one core (runs/s, median of 3)")
    for name, (med, lo, hi) in rates.items():
        print(
            f"  {name:10s} {med:10,.0f} runs/s ({lo:,.0f}–{hi:,.0f})   {med * closed_run / 1e3:6.1f}× the one-run path"
        )
    print_state_counts()
    workers = os.cpu_count() or 1
    kernel = kernel_alone()
    rates = sweep_rates(workers)
    print(
        f"\nsweeps end to end, the sine, --grid controller.beta=0:0.01:N --seeds 1 --workers {workers}: rows/s at "
        "the margin, (T(10,010 cells) − T(10 cells)) / 10,000 (one-run: 210 cells), median of 3"
    )
    for (solver, path), (med, lo, hi) in rates.items():
        print(f"  {solver:7s} {path:8s} {med:10,.0f} rows/s ({lo:,.0f}–{hi:,.0f})")
    closed_rate = rates[("closed", "batch")][0]
    print(
        f"  ratios: constrained (daqp) batch / one-run {rates[('daqp', 'batch')][0] / rates[('daqp', 'one-run')][0]:,.0f}×"
    )
    if kernel is not None:
        print(
            f"  the kernel alone, one core: {kernel[0]:,.0f} runs/s; closed-form sweep end to end / "
            f"({workers} × kernel alone) = {closed_rate / (workers * kernel[0]):.2f}"
        )
    peers = cvxpy_peer()
    print("\npeers: the same QP, shadow mode on our DAQP loop's states (per step, median, p10-p90)")
    if peers is None:
        print("  cvxpy not installed (pip install 'mpc-depth[bench]')")
    else:
        for name, ((med, lo, hi), worst) in peers.items():
            ok = "agrees" if worst <= 1e-6 else "DIFFERS"
            print(
                f"  {name:16s} {fmt(med, lo, hi, 'µs'):34s} {med / steps['daqp'][0]:6.0f}× our daqp, "
                f"{med / steps['osqp'][0]:5.1f}× our osqp; first move {ok} (max |Δ| {worst:.1e} N)"
            )
    print(
        "  qpmpc, do-mpc: not timed — neither can pose this cost (a weight on y alone, α² on ΔU and β on U "
        "over a control horizon shorter than the prediction horizon), so their first moves cannot match ours"
    )
    print()
    print_electrical()
    print_native()
    return 0


if __name__ == "__main__":
    sys.exit(main())
