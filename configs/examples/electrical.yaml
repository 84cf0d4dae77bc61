# The paper's step with the thrusters' power in the MPC cost (controller.cost: electrical):
#   J = ‖Y − R‖² + α²‖ΔU‖² + β‖U‖² + γ·Tc·Σ P(u(k+i)),  P from `power:` (|T|^1.5, momentum theory)
# solved at every sample by the compiled solver (`native`; Clarabel and SCS pose it as a power-cone
# program and cross-check it: mpc-depth compare-solvers configs/examples/electrical.yaml --variant
# electrical). The electrical
# variant is a point of the step's frontier (mpc-depth frontier configs/paper/step.yaml) at the
# paper's mean error: about the same error as `energy` (α = 0.01, β = 1e-4), about a quarter fewer joules.
name: step-electrical
description: "Paper step: Σu² weights (the paper) beside the thrusters' power in the cost"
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
  solver: daqp                   # the box on the horizon, as the electrical variant has
compare:
  conventional: {beta: 0.0}
  energy: {}                     # the paper's energy-aware MPC
  electrical:                    # the thrusters' power in the cost
    cost: electrical
    solver: native               # the compiled solver; or clarabel, scs: the power-cone program (slower)
    alpha: 0.0535
    beta: 0.0
    gamma: 0.0017                # m² per joule
baseline: conventional
metrics:
  error_window: [0.0, 400.0]
  steady_windows: [[20.0, 200.0], [220.0, 400.0]]
power:
  reverse_efficiency_ratio: 1.0  # reverse thrust's efficiency over forward; 0.7: reverse costs 1/0.7 the power
