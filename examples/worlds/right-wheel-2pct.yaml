# The circle robot whose right wheel is 2 % larger than the mission says (a worn or different
# tyre). Odometry cannot see it: the report's lap and travel agree with the plan while the true
# lap is about 5 % short. Calibration (UMBmark) is what finds it.
physics: mujoco
mission: ../circle.yaml
wheel_radius: {left: 0.0325, right: 0.03315}
