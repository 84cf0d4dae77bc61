# The paper's step (Table 3) with the controller fed three ways: the vehicle's true state (the
# paper's reading), a Kalman filter on the noisy depth alone (estimator.py), and finite differences
# of the noisy depth. `mpc-depth run configs/examples/kalman.yaml`; over seeds:
# `mpc-depth sweep configs/examples/kalman.yaml --grid controller.beta=0,1e-4 --variant kalman --seeds 10`.
name: step-kalman
description: "Paper step: true-state feedback, a Kalman filter on the noisy depth, finite differences"
duration: 400.0
sample_time: 0.16666666666666666
plant: {mass: 135.0727, linear_damping: 214.9528, quadratic_damping: -41.8985, uncertainty: 0.0}
initial: {depth: 0.0, velocity: 0.0}
reference:
  kind: step
  levels: [[0.0, 1.0], [200.0, 0.0]]
noise: {dbw: 28}                     # sigma 25.12 mm: also the filter's measurement noise
seed: 0
controller:
  alpha: 0.01
  beta: 1.0e-4
  prediction_horizon: 80
  control_horizon: 8
  u_max: 16.0
  solver: closed
  kalman_process_std: 0.5            # N: force noise per sample through B (the model's mismatch)
  kalman_disturbance: false          # true: also estimate a constant force (buoyancy, current drag)
  kalman_disturbance_std: 0.05       # N per sample: random walk of that force
  # kalman_measurement_std: 0.0251   # m; default: the scenario's noise sigma
compare:
  true_state: {state: "true"}        # the paper: Δx from the vehicle's true state
  kalman: {state: kalman}            # Δx̂ and the filtered depth from the noisy depth alone
  finite_difference: {state: measured}   # Δx from differences of the noisy depth
baseline: true_state
metrics:
  error_window: [0.0, 400.0]
  steady_windows: [[20.0, 200.0], [220.0, 400.0]]
