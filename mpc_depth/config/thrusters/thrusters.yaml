# Thruster presets: `power: {thruster: {preset: NAME, count: 4}}`. Each is a table of bollard (zero
# advance speed) thrust against electrical power for one thruster, forward and reverse, read from
# the CSV beside this file; `model: table`. Forward is the thruster's forward thrust, which pushes
# the vehicle down (+u) unless `orientation: up` says it is mounted the other way round.
#
# Source of the T200 tables: Blue Robotics, "T200 Public Performance Data 10-20V (September 2019)",
# a spreadsheet of one sheet per bus voltage (PWM 1100-1900 us in 4 us steps: RPM, current, voltage,
# power, force in kgf, efficiency), https://bluerobotics.com/store/thrusters/t100-t200-thrusters/t200-thruster-r2-rp/
# (Technical Details, performance charts and data). The CSV exports of the 12, 16 and 20 V sheets used
# here are those published in the vortexntnu/vortex-auv repository,
# motion/thruster_interface_auv/resources/T200-Thrusters-{12,16,20}V.csv (commit 8a0f2e81).
# Force is converted with g = 9.80665 m/s^2 (standard gravity) by the loader (thrust_kgf column).
citation: >-
  Blue Robotics, "T200 Public Performance Data 10-20V (September 2019)", bollard tests of the T200
  thruster, https://bluerobotics.com/store/thrusters/t100-t200-thrusters/t200-thruster-r2-rp/ (CSV
  exports of the 12, 16 and 20 V sheets as in github.com/vortexntnu/vortex-auv,
  motion/thruster_interface_auv/resources/, commit 8a0f2e81)
presets:
  t200-12v:
    title: "Blue Robotics T200 at 12 V (bollard, September 2019)"
    csv: t200-12v.csv
    deadband: 0.392266        # N = 0.04 kgf: the smallest thrust the sweep produced (1536 us)
    figures:                  # at full throttle, from the sheet
      max_forward: 36.38      # N = 3.71 kgf, 201.9 W
      max_reverse: 28.64      # N = 2.92 kgf, 205.0 W
  t200-16v:
    title: "Blue Robotics T200 at 16 V (bollard, September 2019)"
    csv: t200-16v.csv
    deadband: 0.392266        # N = 0.04 kgf (1532 us)
    figures:
      max_forward: 51.48      # N = 5.25 kgf, 381.3 W
      max_reverse: 39.91      # N = 4.07 kgf, 388.8 W
  t200-20v:
    title: "Blue Robotics T200 at 20 V (bollard, September 2019)"
    csv: t200-20v.csv
    deadband: 0.392266        # N = 0.04 kgf (the reverse side's smallest; forward starts at 0.06 kgf)
    figures:
      max_forward: 65.90      # N = 6.72 kgf, 624.2 W
      max_reverse: 49.43      # N = 5.04 kgf, 643.5 W
