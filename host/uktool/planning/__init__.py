"""Planning: a mission's path and speed law integrated into a sampled motion profile.

    planner.py   mission -> motion profile (the Udwadia-Kalaba integration), its summary and CSV
    motion.py    the motion profile: Profile, WheelProfile, Violation
    dynamics/    the pure math: fundamental equation, models, paths, speed laws, integrator

May import: uktool.errors, uktool.progress, uktool.mission.
"""
