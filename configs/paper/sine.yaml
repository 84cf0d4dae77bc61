# Table 4 of the paper: z_d(t) = sin(pi t / 100) + 1 (eq. 31), from 0 m at rest.
name: paper-sine
description: "Yao et al. 2019, section 4.2 and Table 4: conventional vs energy-aware MPC on a sine"
duration: 400.0
sample_time: 0.16666666666666666
plant: {mass: 135.0727, linear_damping: 214.9528, quadratic_damping: -41.8985, uncertainty: 0.0}
initial: {depth: 0.0, velocity: 0.0}
reference: {kind: sine, amplitude: 1.0, period: 200.0, offset: 1.0}
noise: {dbw: 28}
seed: 0
controller:
  alpha: 0.01
  beta: 1.0e-4
  prediction_horizon: 80
  control_horizon: 8
  u_max: 16.0
  solver: closed
compare:
  conventional: {beta: 0.0}
  energy: {}
baseline: conventional
metrics:
  error_window: [100.0, 400.0]   # s: the paper's "stable tracking stage"
