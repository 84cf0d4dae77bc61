# The paper's step (Table 3) with the electrical energy beside Σu²: two 76 mm thrusters share the heave
# thrust (momentum theory, P = |T|^1.5 / (η sqrt(2 ρ A n))), a 12 W hotel load and a 500 Wh battery.
# metrics.csv gains thruster_energy_j, energy_j, energy_wh, mean_power_w, endurance_h, reduction_j_pct;
# `mpc-depth run` warns when a variant lowers Σu² but raises the electrical energy.
name: step-power
description: "Paper step with a thruster model, a hotel load and a battery: Σu² against watt-hours"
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
compare:
  conventional: {beta: 0.0}
  energy: {}
baseline: conventional
metrics:
  error_window: [0.0, 400.0]
  steady_windows: [[20.0, 200.0], [220.0, 400.0]]
power:
  thruster:
    density: 1025.0              # kg/m^3, sea water
    disc_area: 0.004536          # m^2 per thruster: a 76 mm propeller, pi (0.038)^2
    efficiency: 0.4              # ideal induced power / electrical power (figure of merit x motor x driver)
    count: 2                     # thrusters sharing the heave thrust equally
  hotel_load_w: 12.0             # W: sensors, computer, radio, drawn all the time
  battery_wh: 500.0              # Wh usable: endurance_h = battery_wh / mean_power_w
