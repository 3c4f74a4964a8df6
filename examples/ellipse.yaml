# One lap of a 1.6 m × 1.0 m ellipse at a constant 0.12 m/s (note: a constant law starts with a
# speed step; see diff-circle.yaml for a trapezoid).
name: ellipse
robot:
  model: diff_drive
  track_width: 0.16
  wheel_radius: 0.0325
  counts_per_rev: 1440
  mass: 1.2
  inertia: 0.008
  max_wheel_speed: 0.5
  max_wheel_accel: 1.0
path:
  kind: ellipse
  semi_axes: [0.8, 0.5]   # m
  rotation: 0.3           # rad
  direction: ccw
speed:
  law: constant
  speed: 0.12
laps: 1
