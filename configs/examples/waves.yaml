# The paper's sine (Table 4) under a wave-induced heave force, a sum of three sinusoids (N) taken at
# the operating depth and integrated as a continuous force by the plant's RK4 stages. The
# conventional MPC fights the waves; the energy-aware MPC lets more of them through for less thrust.
name: sine-waves
description: "Paper sine with a wave-induced heave force (three components, 6-11 s)"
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
disturbance:
  waves:                         # f(t) = sum a sin(2 pi t / T + phase), N, positive down
    - {amplitude: 4.0, period: 6.0, phase: 0.0}
    - {amplitude: 3.0, period: 8.5, phase: 1.1}
    - {amplitude: 2.0, period: 11.0, phase: 2.3}
compare:
  conventional: {beta: 0.0}
  energy: {}
baseline: conventional
metrics:
  error_window: [100.0, 400.0]
