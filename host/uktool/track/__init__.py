"""The overhead-camera tracker: where the real robot went, as the truth CSV the emulators write.

    model.py   the floor file, the camera and the per-frame pose (typed, no OpenCV)
    synth.py   synthetic clips rendered from a known trajectory (tests and benches)
    detect.py  ArUco detection, the floor's plane, the robot marker's pose (OpenCV)

May import: uktool.errors, uktool.mission.source, uktool.world.truth, uktool.progress. OpenCV
(`pip install uktool[video]`) only here, imported on demand.
"""
