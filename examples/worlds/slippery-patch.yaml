# The circle robot crossing a slippery patch of floor: friction 0.02 on a 20 x 20 cm square
# where the circle passes a quarter of the way round (x 0.3..0.5 m, y 0.3..0.5 m in the start
# frame: x along the start heading, y to its left).
physics: mujoco
mission: ../circle.yaml
seed: 7
patches:
  - {x: [0.3, 0.5], y: [0.3, 0.5], friction: 0.02}
