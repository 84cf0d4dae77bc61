"""docs/energy_error_kalman.png: energy against steady true-depth error over β, true-state feedback
against the Kalman filter (paper step, 5 seeds). Run from the project folder:
`.venv/bin/python docs/fig_kalman.py`."""
import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from mpc_depth.scenario import load_scenario
from mpc_depth.experiment import run_scenario
betas = [0.0, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3]
out = {}
for b in betas:
    sc = load_scenario("configs/examples/kalman.yaml", [f"controller.beta={b}", "compare={true_state: {state: 'true'}, kalman: {state: kalman}}"])
    for s in range(5):
        for r in run_scenario(sc, seed=s).rows:
            out.setdefault((r["controller"], b), []).append((r["mean_abs_error_steady_true"], r["energy"], r["energy_j"]))
fig, axes = plt.subplots(1, 2, figsize=(10, 4))
for name, color in (("true_state", "C0"), ("kalman", "C1")):
    pts = np.array([np.mean(out[(name, b)], axis=0) for b in betas])
    for ax, col, lab in ((axes[0], 1, "energy Σu² (N²)"), (axes[1], 2, "electrical energy (J)")):
        ax.plot(pts[:, 0] * 1e3, pts[:, col], "o-", color=color, label={"true_state": "true-state feedback (paper)", "kalman": "Kalman filter on the noisy depth"}[name])
        for b, (x, *_), y in zip(betas, pts, pts[:, col]):
            ax.annotate(f"β={b:g}", (x * 1e3, y), textcoords="offset points", xytext=(5, 2) if name == "true_state" else (-48, -9), fontsize=7, color=color)
        ax.set_xlabel("mean |r − z|, steady windows, true depth (mm)")
        ax.set_ylabel(lab)
        ax.set_yscale("log")
        ax.set_xscale("log")
        ax.grid(alpha=0.3)
axes[0].legend(fontsize=8)
fig.suptitle("Paper step (seed means over 5 seeds): energy against error, β from 0 to 3e-3")
fig.tight_layout()
fig.savefig("docs/energy_error_kalman.png", dpi=120)
for b in betas:
    print(b, [tuple(np.round(np.mean(out[(n, b)], axis=0), 5)) for n in ("true_state", "kalman")])
