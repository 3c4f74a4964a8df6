# Broken on purpose (tests/corpus): see docs/bad-input.md.
# The seed paper's Section 4: the two-wheel polar model on a circle of radius R = 0.5 m.
# Wheel 1 (the right, outer wheel) is held on the circle; wheel 2 (left, inner) stays l = 0.2 m
# from it. Expected: wheel speeds 0.125 and 0.075 m/s, one lap in 2π/0.25 = 25.13 s.
name: paper-circle
robot:
  model: paper
  masses: [1.25, 1.25]        # m1, m2, kg
  inertias: [0.3125, 0.3125]  # I1, I2, kg·m²
  track_width: 0.2            # l, m
  wheel1: right
  wheel_radius: 0.0325        # not in the paper: a small robot's wheel (assumption)
  counts_per_rev: 1440        # not in the paper (assumption)
  max_wheel_speed: 0.5
  max_wheel_accel: 1.0
path:
  kind: ellipse
  semi_axes: [0.5, 0.3]
initial_state:
  q: [0.5, 0.25, 0.3, 0.25]   # r1 m, θ1 rad, r2 m, θ2 rad (the paper prints 50 and 30 cm)
  qd: [0.0, 0.25, 0.0, 0.25]  # m/s, rad/s, m/s, rad/s
duration: 26.0
sample_rate: 100
