# The energy/accuracy trade-off on the paper's sine: 20 x 20 alpha/beta cells x 3 noise seeds.
# Each (cell, seed) runs the `energy` variant and the conventional baseline (beta = 0 at the
# cell's alpha) on the same noise; `mpc-depth sweep configs/sweeps/alpha_beta.yaml` writes
# sweep.csv, sweep_summary.csv, pareto.csv and pareto.png.
name: sine-alpha-beta
description: "alpha in [0.01, 0.5] (the paper's stability range) x beta in {0} + [1e-5, 1e-2] on the sine of Table 4"
base: ../paper/sine.yaml          # relative to this file
grid:
  controller.alpha: {logspace: [-2, -0.30103, 20]}       # 0.01 ... 0.5
  controller.beta: [0.0, {logspace: [-5, -2, 19]}]        # 0, 1e-5 ... 1e-2 (1e-4 is a cell)
seeds: 3                           # or a list of seed indices, e.g. [0, 1, 2]
root_seed: 0                       # noise seeds derive from it (numpy SeedSequence)
noise_streams: common              # common: seed j is the same noise in every cell; per_cell
variant: energy                    # the variant whose metrics fill a row
pareto: {x: energy, y: mean_abs_error}
