# Broken on purpose (tests/corpus): see docs/bad-input.md.
# An exponent YAML 1.1 reads as text (2e-1 needs a dot: 2.0e-1) on a diff-drive circle.
name: diff-circle
robot:
  model: diff_drive
  track_width: 0.16      # m, wheel spacing
  wheel_radius: 0.0325   # m
  counts_per_rev: 1440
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
  accel: 2e-1             # YAML reads this as text: no dot, no sign in the exponent
laps: 2
