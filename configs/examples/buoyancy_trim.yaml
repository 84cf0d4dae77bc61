# The paper's step on a vehicle 5 N positively buoyant (it floats up unless pushed down). The energy
# term β‖U‖² then trades depth for thrust: the energy-aware MPC settles ~26 mm shallow. With
# u_trim: auto the energy term is β‖U − u_trim‖², u_trim = the 5 N that holds the vehicle, and the
# offset is gone (tests/test_disturbance.py). Conventional MPC (β = 0) has no offset either way.
name: step-buoyancy-trim
description: "Paper step with a 5 N buoyancy offset: the energy term's steady offset, and the trimmed energy term"
duration: 400.0
sample_time: 0.16666666666666666
plant: {mass: 135.0727, linear_damping: 214.9528, quadratic_damping: -41.8985, uncertainty: 0.0}
initial: {depth: 0.0, velocity: 0.0}
reference:
  kind: step
  levels: [[0.0, 1.0], [200.0, 0.5]]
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
  buoyancy: 5.0                  # N, positive: buoyant, pushes towards smaller depth
compare:
  conventional: {beta: 0.0}
  energy: {}                     # β‖U‖²: pulls u towards 0, so the depth sags
  energy_trimmed: {u_trim: auto} # β‖U − 5 N‖²: u_trim = buoyancy − (d1 + d2|w|) w = 5 N here
baseline: conventional
metrics:
  error_window: [0.0, 400.0]
  steady_windows: [[20.0, 200.0], [220.0, 400.0]]
