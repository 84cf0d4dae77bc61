"""docs/energy_error_kalman.png: energy against steady true-depth error over β, true-state feedback
against the Kalman filter (the paper's step, means over 10 seeds, as the numbers beside it). Run from the project folder:
`.venv/bin/python docs/fig_kalman.py`."""

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter

from mpc_depth.config import load_scenario
from mpc_depth.studies.experiment import run_scenario

BETAS = [0.0, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3]
MARKERS = ["o", "s", "^", "D", "v", "P", "X"]  # one per β, shared by both curves
NAMES = {"true_state": ("true-state feedback (the paper)", "C0"), "kalman": ("Kalman filter on the noisy depth", "C1")}
SEEDS = range(10)

out = {}
for b in BETAS:
    sc = load_scenario(
        "configs/examples/kalman.yaml",
        [f"controller.beta={b}", "compare={true_state: {state: 'true'}, kalman: {state: kalman}}"],
    )
    for s in SEEDS:
        for r in run_scenario(sc, seed=s).rows:
            out.setdefault((r["controller"], b), []).append(
                (r["mean_abs_error_steady_true"], r["energy"], r["energy_j"])
            )

fig = Figure(figsize=(11, 4.6), layout="constrained")
axes = fig.subplots(1, 2)
plain = FuncFormatter(lambda v, _: f"{v:g}")
for name, (_label, colour) in NAMES.items():
    pts = np.array([np.mean(out[(name, b)], axis=0) for b in BETAS])
    for ax, col in ((axes[0], 1), (axes[1], 2)):
        ax.plot(pts[:, 0] * 1e3, pts[:, col], "-", color=colour, lw=1.4, zorder=1)
        for (x, *_), y, marker in zip(pts, pts[:, col], MARKERS):
            ax.plot([x * 1e3], [y], marker=marker, color=colour, mec="black", mew=0.6, ms=8, ls="none", zorder=2)
for ax, label in ((axes[0], "energy Σu² (N²)"), (axes[1], "electrical energy (J)")):
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(plain)
        axis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if f"{v:.0e}"[0] in "25" else ""))
    ax.set_xlabel("mean |r − z| over the steady windows, true depth (mm, log)")
    ax.set_ylabel(label + ", log")
    ax.grid(True, which="both", alpha=0.25)
curves = [Line2D([], [], color=c, lw=1.6, label=lab) for lab, c in NAMES.values()]
betas = [
    Line2D([], [], marker=m, color="0.6", mec="black", mew=0.6, ms=7, ls="none", label=f"β = {b:g}")
    for b, m in zip(BETAS, MARKERS)
]
axes[0].legend(handles=curves, fontsize="small", loc="lower left")
fig.legend(handles=betas, loc="outside right center", fontsize="small", title="energy weight", frameon=False)
fig.suptitle(
    "The paper's step, means over 10 noise seeds: energy against steady error as β grows (lower left is better)",
    fontsize="medium",
)
fig.savefig("docs/energy_error_kalman.png", dpi=120, metadata={"Software": None})
for b in BETAS:
    print(b, [tuple(np.round(np.mean(out[(n, b)], axis=0), 5)) for n in NAMES])
