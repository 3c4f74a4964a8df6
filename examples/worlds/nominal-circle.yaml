# The paper's circle robot exactly as the mission describes it, on MuJoCo physics: the true path
# matches the ideal plant's within about a millimetre (docs/emulators.md, "Truth worlds").
physics: mujoco
mission: ../circle.yaml
