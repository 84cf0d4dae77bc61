# The paper's step in a slowly varying vertical current (first-order Gauss–Markov: mean 1 cm/s down,
# std 1 cm/s, time constant 60 s; its own random stream, derived from `seed`). The current drags the
# vehicle through its damping, a force of ~2 N per cm/s. True-state feedback and a Kalman filter that
# also estimates a constant force (kalman_disturbance) hold the depth; the plain filter explains the
# force by a wrong state and drifts. Every variant's energy term is trimmed to the mean current.
name: step-current
description: "Paper step in a Gauss-Markov vertical current: true state, Kalman filter with and without a disturbance state"
duration: 400.0
sample_time: 0.16666666666666666
plant: {mass: 135.0727, linear_damping: 214.9528, quadratic_damping: -41.8985, uncertainty: 0.0}
initial: {depth: 0.0, velocity: 0.0}
reference:
  kind: step
  levels: [[0.0, 1.0], [200.0, 0.0]]
noise: {dbw: 28}
seed: 0
controller:
  alpha: 0.01
  beta: 1.0e-4
  prediction_horizon: 80
  control_horizon: 8
  u_max: 16.0
  solver: closed
  u_trim: auto                   # the thrust that holds against the mean current: −(d1 + d2 |w|) w = −2.1 N
disturbance:
  current: {kind: gauss_markov, mean: 0.01, std: 0.01, time_constant: 60.0}   # m/s (positive down), s
compare:
  true_state: {state: "true"}
  kalman: {state: kalman}
  kalman_disturbance: {state: kalman, kalman_disturbance: true, kalman_disturbance_std: 0.05}
baseline: true_state
metrics:
  error_window: [0.0, 400.0]
  steady_windows: [[20.0, 200.0], [220.0, 400.0]]
