# Two laps of a Gerono figure-eight (1.6 m wide, 0.8 m tall) in exactly 60 s: the cruise speed is
# solved so that a trapezoid with 0.1 m/s² ramps covers two laps, starting and ending at rest.
name: figure-eight
robot:
  model: diff_drive
  track_width: 0.17      # m
  wheel_radius: 0.03     # m
  counts_per_rev: 1440
  mass: 1.0
  inertia: 0.006
  wheel_inertia: 1.5e-5
  max_wheel_speed: 0.4
  max_wheel_accel: 0.8
path:
  kind: figure_eight
  half_width: 0.8        # m, x = ±0.8 at the loops' far ends
  half_height: 0.4       # m, y amplitude (Gerono proportions)
  centre: [0.0, 0.0]
speed:
  law: trapezoid
  accel: 0.1             # m/s²
duration: 60.0
laps: 2
