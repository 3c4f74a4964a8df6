# The circle robot crossing a wet patch of floor: friction 0.05 on a 20 x 20 cm square where the
# circle passes (x 0.4..0.6 m, y 0.4..0.6 m in the start frame).
physics: mujoco
mission: ../circle.yaml
seed: 7
patches:
  - {x: [0.4, 0.6], y: [0.4, 0.6], friction: 0.05}
