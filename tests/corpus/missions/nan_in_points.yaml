# Broken on purpose (tests/corpus): see docs/bad-input.md.
# A NaN where a waypoint's x goes.
# A closed, smooth (periodic cubic spline) loop through six waypoints, once round.
name: waypoints
robot:
  model: diff_drive
  track_width: 0.16
  wheel_radius: 0.0325
  counts_per_rev: 1440
  max_wheel_speed: 0.5
  max_wheel_accel: 1.0
path:
  kind: waypoints
  closed: true
  points:
    - [0.0, 0.0]
    - [.nan, -0.2]
    - [1.6, 0.4]
    - [1.2, 1.2]
    - [0.4, 1.0]
    - [-0.3, 0.6]
speed:
  law: trapezoid
  speed: 0.15
  accel: 0.1
laps: 1
