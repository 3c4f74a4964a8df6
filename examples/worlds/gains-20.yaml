# The circle robot with motors 20 % apart: the left one 20 % stronger, the right 20 % weaker
# than nominal. The wheel loops absorb it; truth shows what is left.
physics: mujoco
mission: ../circle.yaml
motor_gain: {left: 1.2, right: 0.8}
