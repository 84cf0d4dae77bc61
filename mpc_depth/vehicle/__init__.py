"""The vehicle and its world: what the controller is designed on and what it drives.

- `model`: vehicle parameters, the linearisation at v_z = 0 and its exact zero-order hold;
- `plant`: the nonlinear heave plant of eq. 27 (the kernel's RK4 step) with its uncertainty, and the
  depth noise;
- `disturbance`: buoyancy offset, vertical current, wave force;
- `reference`: step, sine, triangle and waypoint references;
- `energy`: thruster power and hotel load: joules, watt-hours, endurance.

May import: `config`, `kernel`, `errors`. Nothing here knows of the controller.
"""
