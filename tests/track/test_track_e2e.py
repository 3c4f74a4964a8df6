"""`uktool track` end to end on synthetic clips: the paper circle's first seconds flown on the
MuJoCo world (the Python emulator), filmed by a synthetic camera 2.6 m above the floor tilted
~25° (motion blur, sensor noise, lens distortion, a lighting change, the marker occluded for
0.3 s), tracked, and the measured truth compared with the emulator's.

Requirements (issue): position <= 3 mm rms and <= 8 mm max, heading <= 1°, time sync within one
frame, occluded frames reported as gaps; bad input gets one line and writes nothing. The full lap
(lap time within one frame period) and the 1080p clips are bench/track_accuracy.py's."""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import pytest

cv2 = pytest.importorskip("cv2")

from tests.e2e.test_calibrate import uktool as run_uktool  # noqa: E402
from uktool.track import synth  # noqa: E402
from uktool.trial import camera as trial  # noqa: E402
from uktool.world.truth import read_truth  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
REST_S = 1.0  # the robot stands still this long before the run (and the LED) starts
FPS = 30.0


# Run uktool; (exit status, stdout, stderr).
def uktool(*args: str) -> tuple[int, str, str]:
    proc = run_uktool(*args, ok=False)
    return proc.returncode, proc.stdout, proc.stderr


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The emulator's truth of the circle's first 6 s and a 720p clip of it."""
    tmp = tmp_path_factory.mktemp("track")
    mission = tmp / "circle-6s.yaml"
    mission.write_text(
        (ROOT / "examples" / "circle.yaml").read_text().replace("duration: 26.0", "duration: 6.0")
    )
    truth, log = trial.emulator_run(tmp, mission)
    camera = synth.camera_for(1280, 720, 70.0, k1=-0.08)
    placement = synth.Placement((1.0, -0.2, 2.6), (1.0, 1.0, 0.0))
    effects = synth.Effects(
        blur_subframes=3, noise_sigma=2.0, lighting=((3.0, 4.0, 0.7),), occlusions=((4.5, 4.8),)
    )
    clip = synth.render_clip(
        tmp / "clip.avi",
        trial.FLOOR,
        camera,
        placement,
        trial.floor_trajectory(truth, REST_S),
        REST_S + truth[-1].t_s + 0.5,
        FPS,
        led_on_s=REST_S,
        effects=effects,
        seed=1,
    )
    (tmp / "floor.yaml").write_text(trial.floor_yaml(clip.led_px) + "camera: camera.yaml\n")
    from uktool.track.floor import write_camera

    write_camera(tmp / "camera.yaml", camera, "the synthetic camera's own intrinsics")
    return tmp, truth, log, mission, clip


def test_the_tracked_robot_is_where_the_emulator_put_it(run):
    tmp, truth, _log, _mission, clip = run
    out = tmp / "measured.csv"
    code, stdout, stderr = uktool(
        "track", str(clip.path), "--floor", str(tmp / "floor.yaml"), "-o", str(out)
    )
    assert code == 0, stderr
    measured = read_truth(out)
    e = trial.errors(measured, truth)
    print(
        f"figure: 720p: position rms {1e3 * e.position_rms_m:.2f} mm, max "
        f"{1e3 * e.position_max_m:.2f} mm, "
        f"heading max {math.degrees(e.heading_max_rad):.3f} deg over {e.rows} frames"
    )
    assert e.position_rms_m <= 0.003 and e.position_max_m <= 0.008
    assert math.degrees(e.heading_max_rad) <= 1.0
    assert e.rows >= 0.8 * FPS * truth[-1].t_s
    # the LED came on at REST_S: the run's start is found within one frame
    line = next(s for s in stdout.splitlines() if s.startswith("run start at"))
    onset = float(line.split()[3])
    assert abs(onset - REST_S) <= 1 / FPS, line
    # occluded frames are gaps, not guesses
    t_hidden = [clip.poses[i][0] - REST_S for i in clip.occluded]
    assert t_hidden and not any(abs(r.t_s - t) < 0.5 / FPS for r in measured for t in t_hidden)
    assert "gaps (robot not seen): frames" in stdout


def test_bad_input_gets_one_line_and_writes_nothing(run, tmp_path):
    tmp, _truth, _log, _mission, clip = run
    floor = (tmp / "floor.yaml").read_text()
    out = tmp_path / "truth.csv"
    corrupt = tmp_path / "corrupt.avi"
    corrupt.write_bytes(b"RIFF" + bytes(range(256)) * 20)
    other_robot = tmp_path / "other-robot.yaml"
    other_robot.write_text(floor.replace("id: 10,", "id: 11,").replace("camera: camera.yaml\n", ""))
    no_floor = tmp_path / "no-floor.yaml"
    no_floor.write_text(
        floor.replace("    0: [", "    20: [")
        .replace("    1: [", "    21: [")
        .replace("    2: [", "    22: [")
        .replace("    3: [", "    23: [")
        .replace("camera: camera.yaml\n", "")
    )
    bad_floor = tmp_path / "bad-floor.yaml"
    bad_floor.write_text(floor.replace("robot_marker:", "robot:"))
    cases = [
        (
            corrupt,
            tmp / "floor.yaml",
            f"uktool: {corrupt}: video: not a video this OpenCV can read",
        ),
        (clip.path, other_robot, f"uktool: {clip.path}: robot marker: marker 11 is never seen"),
        (
            clip.path,
            no_floor,
            f"uktool: {clip.path}: floor markers: none of the floor file's markers",
        ),
        (clip.path, bad_floor, f"uktool: {bad_floor}: robot: unknown field"),
    ]
    for video, floor_file, message in cases:
        code, _out, err = uktool("track", str(video), "--floor", str(floor_file), "-o", str(out))
        assert code == 2, err
        lines = [s for s in err.splitlines() if s.startswith("uktool:")]
        assert len(lines) == 1 and lines[0].startswith(message), err
        assert not out.exists()


def test_markers_print_at_their_true_size(tmp_path):
    code, _out, err = uktool("markers", "-o", str(tmp_path / "markers.pdf"), "--charuco")
    assert code == 0, err
    pdf = (tmp_path / "markers.pdf").read_bytes()
    # a page each: the robot's marker, four floor markers, the board
    assert pdf.startswith(b"%PDF") and len(re.findall(rb"/Type\s*/Page[^s]", pdf)) == 6
    code, _out, err = uktool("markers", "-o", str(tmp_path / "m.png"), "--robot-mm", "80")
    assert code == 0, err
    image = cv2.imread(str(tmp_path / "m-1.png"), cv2.IMREAD_GRAYSCALE)
    # the robot marker's black square is 80 mm at 300 dpi: 945 px, found by the detector
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    corners, ids, _ = detector.detectMarkers(image)
    assert ids is not None and 10 in ids.ravel()
    side_px = float(cv2.norm(corners[0][0][0] - corners[0][0][1]))
    assert side_px == pytest.approx(80 / 25.4 * 300, rel=0.01)


def test_the_report_compares_the_measured_truth_and_says_how_it_was_measured(run):
    tmp, _truth, log, mission, clip = run
    out = tmp / "measured-report.csv"
    code, _stdout, err = uktool(
        "track", str(clip.path), "--floor", str(tmp / "floor.yaml"), "-o", str(out)
    )
    assert code == 0, err
    reports = {}
    for name, truth_file in (("camera", out), ("emulator", tmp / "truth-cam.csv")):
        code, stdout, err = uktool(
            "report", str(log), "--mission", str(mission), "--truth", str(truth_file), "--json"
        )
        assert code == 0, err
        reports[name] = json.loads(stdout)["truth"]
    cam, emu = reports["camera"], reports["emulator"]
    assert cam["measured"]["sync"].startswith("run start at 1.0")
    assert "measured" not in emu
    # the same path errors, to the tracker's accuracy (3 mm)
    assert abs(cam["path_error_max_m"] - emu["path_error_max_m"]) <= 0.003
    assert abs(cam["odometry_drift_max_m"] - emu["odometry_drift_max_m"]) <= 0.003


def test_without_an_led_the_start_is_where_the_robot_starts_to_move(run, tmp_path):
    tmp, _truth, _log, _mission, clip = run
    floor = tmp_path / "no-led.yaml"
    text = (tmp / "floor.yaml").read_text()
    floor.write_text("\n".join(s for s in text.splitlines() if not s.startswith("led:")) + "\n")
    (tmp_path / "camera.yaml").write_bytes((tmp / "camera.yaml").read_bytes())
    code, stdout, err = uktool(
        "track", str(clip.path), "--floor", str(floor), "-o", str(tmp_path / "t.csv")
    )
    assert code == 0, err
    line = next(s for s in stdout.splitlines() if s.startswith("run start at"))
    onset = float(line.split()[3])
    print(f"figure: motion sync: start {1e3 * (onset - REST_S):+.1f} ms from the LED's")
    assert "the robot started to move" in line
    assert abs(onset - REST_S) <= 1 / FPS  # the circle starts at speed: a clear onset


def test_track_without_opencv_says_how_to_install_it(monkeypatch):
    from click.testing import CliRunner

    from uktool.cli import cli

    monkeypatch.setitem(sys.modules, "cv2", None)  # import cv2 now raises ImportError
    result = CliRunner().invoke(
        cli, ["track", "x.mp4", "--floor", str(ROOT / "pyproject.toml"), "-o", "t.csv"]
    )
    from uktool.errors import UsageError

    assert isinstance(result.exception, UsageError)  # uktool's main prints it as one line
    assert "pip install 'uktool[video]'" in str(result.exception)
