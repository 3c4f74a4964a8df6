# Broken on purpose (tests/corpus): see docs/bad-input.md.
# A rigid differential-drive robot on a 0.5 m circle: ramps up at 0.2 m/s² to 0.15 m/s,
# drives two laps and ramps down to rest.
name: diff-circle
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
