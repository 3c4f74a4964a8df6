"""The overhead-camera tracker: where the real robot went, as a truth CSV `uktool report` reads.

    model.py       the floor file, the camera and the per-frame pose (typed, no OpenCV)
    floor.py       the floor and camera files read and checked (and the camera file written)
    detect.py      ArUco detection, the floor's plane and camera pose, the robot marker's pose
    pipeline.py    a video's frames tracked, the run's start (LED or first motion), truth rows
    run.py         `uktool track VIDEO` in order: nothing written unless all of it succeeded
    sheets.py      the markers and the ChArUco board to print, at their true sizes
    camera_cal.py  the camera's intrinsics and distortion from photos of the board
    synth.py       synthetic clips rendered from a known trajectory (tests and benches)

May import: uktool, uktool.errors, uktool.progress, uktool.mission.source, uktool.world.truth.
OpenCV (`pip install uktool[video]`) only here (and commands/, to say how to install it),
matplotlib only in sheets.py.
"""
