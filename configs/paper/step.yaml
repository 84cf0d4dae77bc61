# Table 3 of the paper: step 0 -> 1 m at t = 0, back to 0 m at t = 200 s.
name: paper-step
description: "Yao et al. 2019, section 4.1 and Table 3: conventional vs energy-aware MPC on a step"
duration: 400.0                  # s
sample_time: 0.16666666666666666 # s (Tc = 1/6 s)
plant:                           # mass z'' + (linear_damping + quadratic_damping*|z'|) z' = u  (eq. 27)
  mass: 135.0727                 # kg
  linear_damping: 214.9528       # N s/m
  quadratic_damping: -41.8985    # N s^2/m^2 (the paper's sign)
  uncertainty: 0.0               # x: the plant's A_c is (1 - x) times the design model's
initial: {depth: 0.0, velocity: 0.0}
reference:
  kind: step
  levels: [[0.0, 1.0], [200.0, 0.0]]   # (time s, depth m) from that time on (eq. 30)
noise: {dbw: 28}                 # 28 dBW in millimetres: sigma = 25.12 mm
seed: 0
controller:                      # shared by every variant
  alpha: 0.01                    # Gamma_u = alpha I: the input-increment weight is alpha^2
  beta: 1.0e-4                   # Theta = beta I: the energy weight
  prediction_horizon: 80
  control_horizon: 8
  u_max: 16.0                    # N, |u| <= u_max
  solver: closed                 # closed | osqp | clarabel | daqp | qpsolvers:NAME
  state: "true"                  # "true": the vehicle's state; model: internal model; measured: finite differences
  reference_preview: false       # false: r(k) held over the horizon (the paper); true: the future reference
compare:                         # variants run side by side; each overrides `controller`
  conventional: {beta: 0.0}
  energy: {}
baseline: conventional           # reduction % is taken against this variant
metrics:
  error_window: [0.0, 400.0]     # s, mean/max abs error ("average of absolute tracking error 1")
  steady_windows: [[20.0, 200.0], [220.0, 400.0]]   # "error 2": the two steady stages
