# Broken on purpose (tests/corpus): see docs/bad-input.md.
# An encoder of 1,000,000 counts per revolution: a table stores it in a u16.
# A rigid differential-drive robot on a 0.5 m circle: ramps up at 0.2 m/s² to 0.15 m/s,
# drives two laps and ramps down to rest.
name: diff-circle
robot:
  model: diff_drive
  track_width: 0.16      # m, wheel spacing
  wheel_radius: 0.0325   # m
  counts_per_rev: 1000000
  mass: 1.2              # kg
  inertia: 0.008         # kg·m² about the axle midpoint
  wheel_inertia: 2.0e-5  # kg·m², each wheel
  max_wheel_speed: 0.5   # m/s
  max_wheel_accel: 1.0   # m/s²
path:
  kind: circle
  radius: 0.5
  centre: [0.0, 0.0]
  direction: ccw
  start_angle: -1.5707963267948966   # start at (0, -0.5) heading +x
speed:
  law: trapezoid
  speed: 0.15
  accel: 0.2
laps: 2
