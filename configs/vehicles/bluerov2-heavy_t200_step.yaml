# The paper's step on a BlueROV2 Heavy whose 4 vertical T200 thrusters at 16 V are priced by their
# measured bollard table (Blue Robotics, T200 Public Performance Data 10-20V, September 2019): the
# input box is the thrusters' (206 N down, 160 N up; forward thrust pushes down) and the electrical
# cost prices thrust by the table's convex envelope. The frontier study of docs/findings.md runs it
# as it is, with the map made symmetric (t200-16v-symmetric.csv beside this file), and with the
# vehicle 20 N heavy (buoyancy -20: it holds 20 N of upward, reverse thrust, the costly direction)
# or 20 N buoyant (+20: 20 N of forward thrust):
#   mpc-depth frontier configs/vehicles/bluerov2-heavy_t200_step.yaml --seeds 3
#   mpc-depth frontier configs/vehicles/bluerov2-heavy_t200_step.yaml --seeds 3 \
#     --set "power.thruster={csv: t200-16v-symmetric.csv, count: 4, deadband: 0}"
#   mpc-depth frontier configs/vehicles/bluerov2-heavy_t200_step.yaml --seeds 3 --set plant.buoyancy=-20
name: bluerov2-t200-step
description: "BlueROV2 Heavy with 4 x T200 at 16 V (bollard table): the paper's step"
duration: 60.0
sample_time: 0.1
plant: {preset: bluerov2-heavy}
initial: {depth: 0.0}
reference:
  kind: step
  levels: [[0.0, 1.0], [30.0, 0.0]]
noise: {std: 0.01}
seed: 0
controller:
  alpha: 1.33e-3
  beta: 5.0e-6
  prediction_horizon: 40
  control_horizon: 8
  u_trim: auto
  solver: daqp
compare:
  conventional: {beta: 0.0}
  energy: {}
baseline: conventional
metrics:
  steady_windows: [[10.0, 30.0], [40.0, 60.0]]
power:
  # the table's dead band (0.39 N a thruster) is left out: it acts in the plant only, alike for every
  # controller, and the batch path does not step it yet (a sweep would run every cell one at a time)
  thruster: {preset: t200-16v, count: 4, deadband: 0}
