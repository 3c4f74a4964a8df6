"""The true robot and floor under the emulators, and the truth they report.

    model.py    the world file: the true robot as deviations from the mission's nominal one
    mjcf.py     the world as a MuJoCo model (MJCF XML) and its motor constants (pure)
    physics.py  the MuJoCo plant: duty in, wheel angles, pose and slip out (Python bindings)
    truth.py    the truth CSV: true pose and wheel slip at every control tick of a run

May import: uktool.errors, uktool.mission (the robot section's fields only). The emulators
(uktool.sim) run on it; reports read its truth CSV.
"""
