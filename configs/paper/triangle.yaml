# Table 5 of the paper: the triangle of eq. 32 between 0 and 2 m, period 200 s, from 1 m at rest.
name: paper-triangle
description: "Yao et al. 2019, section 4.3 and Table 5: conventional vs energy-aware MPC on a triangle"
duration: 400.0
sample_time: 0.16666666666666666
plant: {mass: 135.0727, linear_damping: 214.9528, quadratic_damping: -41.8985, uncertainty: 0.0}
initial: {depth: 1.0, velocity: 0.0}
reference: {kind: triangle, low: 0.0, high: 2.0, period: 200.0}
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
  error_window: [100.0, 400.0]
