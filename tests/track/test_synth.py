"""Synthetic overhead-camera clips: the rendered scene is where the camera model says it is."""

from __future__ import annotations

import math

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from uktool.track import synth  # noqa: E402
from uktool.track.model import Floor, FloorMarker, RobotMarker  # noqa: E402
from uktool.world.truth import TruthRow  # noqa: E402

FLOOR = Floor(
    "4x4_50",
    (
        FloorMarker(0, 0.0, 0.0),
        FloorMarker(1, 2.0, 0.0),
        FloorMarker(2, 2.0, 2.0),
        FloorMarker(3, 0.0, 2.0),
    ),
    0.15,
    RobotMarker(7, 0.10, 0.12, (0.03, 0.0)),
)
PLACEMENT = synth.Placement((1.0, -0.6, 2.5), (1.0, 1.0, 0.0))
CAMERA_720 = synth.camera_for(1280, 720, 70.0, k1=-0.15, k2=0.02)
CLEAN = synth.Effects(blur_subframes=1, noise_sigma=0.0)


# A circle of 0.5 m about the floor's centre, facing along it.
def circle(t_s: float) -> tuple[float, float, float]:
    a = 0.5 * t_s
    return (1.0 + 0.5 * math.cos(a), 1.0 + 0.5 * math.sin(a), a + math.pi / 2)


# The markers found in `image`: id -> 4 x 2 corners (sub-pixel refined).
def detect(image: np.ndarray) -> dict[int, np.ndarray]:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(synth.aruco_dictionary(FLOOR.dictionary), params)
    corners, ids, _ = detector.detectMarkers(image)
    if ids is None:
        return {}
    return {int(i): c.reshape(4, 2) for i, c in zip(ids.ravel(), corners, strict=True)}


# Every frame of the video at `path`.
def read_frames(path) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    return frames


def test_floor_markers_are_where_the_distorted_projection_puts_them():
    image = synth.render_frame(FLOOR, CAMERA_720, PLACEMENT, circle, 1.0, effects=CLEAN)
    found = detect(image)
    corners = synth.floor_marker_corners_m(FLOOR)
    assert set(corners) <= set(found)
    pinhole = synth.Camera(**{**CAMERA_720.__dict__, "distortion": (0.0, 0.0, 0.0, 0.0, 0.0)})
    for marker_id, corners_m in corners.items():
        expected = synth.project(CAMERA_720, PLACEMENT, corners_m)
        assert np.abs(found[marker_id] - expected).max() < 0.5, marker_id
        # the distortion moves the near markers by pixels: the test above sees its direction
        if marker_id in (0, 1):
            assert np.abs(synth.project(pinhole, PLACEMENT, corners_m) - expected).max() > 5


@pytest.mark.parametrize("t_s", [0.0, 2.0, 4.5])
def test_the_robot_marker_follows_the_trajectory(t_s):
    image = synth.render_frame(FLOOR, CAMERA_720, PLACEMENT, circle, t_s, effects=CLEAN)
    found = detect(image)[FLOOR.robot.id]
    pose = circle(t_s)
    corners = synth.project(CAMERA_720, PLACEMENT, synth.robot_marker_corners_m(FLOOR.robot, pose))
    centre = synth.project(CAMERA_720, PLACEMENT, synth.robot_marker_centre_m(FLOOR.robot, pose))
    assert np.abs(found - corners).max() < 0.5
    assert np.linalg.norm(found.mean(axis=0) - centre[0]) < 0.5


def test_a_straight_down_camera_has_floor_plus_y_up_in_the_image():
    camera = synth.camera_for(320, 240)
    placement = synth.Placement((1.0, 1.0, 2.0), (1.0, 1.0, 0.0))
    px = synth.project(
        camera, placement, np.array([[1.0, 1.0, 0.0], [1.0, 1.5, 0.0], [1.5, 1.0, 0.0]])
    )
    assert px[0] == pytest.approx([camera.cx_px, camera.cy_px])
    assert px[1][1] < px[0][1] and px[1][0] == pytest.approx(px[0][0])  # +y is up
    assert px[2][0] > px[0][0] and px[2][1] == pytest.approx(px[0][1])  # +x is right


@pytest.mark.parametrize("size", [(320, 240), (1920, 1080)])
def test_a_clip_reads_back_with_its_frame_count_size_and_truth(tmp_path, size):
    camera = synth.camera_for(*size)
    effects = synth.Effects(blur_subframes=2)
    duration_s = 0.3 if size[0] > 1000 else 1.0
    clip = synth.render_clip(
        tmp_path / "c.avi", FLOOR, camera, PLACEMENT, circle, duration_s, fps=30.0, effects=effects
    )
    frames = read_frames(clip.path)
    assert clip.frames == len(frames) == round(duration_s * 30)
    assert all(f.shape == (size[1], size[0], 3) for f in frames)
    assert (clip.width_px, clip.height_px, clip.camera) == (size[0], size[1], camera)
    for i, (t, x, y, heading) in enumerate(clip.poses):
        assert t == pytest.approx(i / 30 + effects.exposure_s / 2)
        assert (x, y, heading) == pytest.approx(circle(t))


def test_the_led_is_dark_before_it_comes_on_and_bright_from_then(tmp_path):
    clip = synth.render_clip(
        tmp_path / "c.avi", FLOOR, synth.camera_for(320, 240), PLACEMENT, circle, 1.0, led_on_s=0.5
    )
    assert clip.led_on_frame == 15  # the first frame whose mid-exposure is at or after 0.5 s
    assert clip.led_px is not None
    x, y, w, h = clip.led_px
    levels = [float(f[y : y + h, x : x + w].max(axis=2).mean()) for f in read_frames(clip.path)]
    assert max(levels[: clip.led_on_frame]) < 60
    assert min(levels[clip.led_on_frame :]) > 200


def test_the_led_uses_the_floor_files_region(tmp_path):
    floor = Floor(
        FLOOR.dictionary, FLOOR.markers, FLOOR.marker_size_m, FLOOR.robot, led_px=(10, 200, 12, 12)
    )
    image = synth.render_frame(
        floor, synth.camera_for(320, 240), PLACEMENT, circle, 1.0, 0.0, CLEAN
    )
    assert image[200:212, 10:22].min() > 100
    assert image[200:212, 10:22, 2].min() == 255


def test_an_occluded_frame_does_not_show_the_robot_marker(tmp_path):
    effects = synth.Effects(blur_subframes=2, noise_sigma=1.0, occlusions=((1.0, 1.5),))
    seen = synth.render_frame(FLOOR, CAMERA_720, PLACEMENT, circle, 0.9, effects=effects)
    hidden = synth.render_frame(FLOOR, CAMERA_720, PLACEMENT, circle, 1.2, effects=effects)
    assert FLOOR.robot.id in detect(seen)
    assert FLOOR.robot.id not in detect(hidden)
    assert {0, 1, 2, 3} <= set(detect(hidden))
    clip = synth.render_clip(
        tmp_path / "c.avi",
        FLOOR,
        synth.camera_for(160, 120),
        PLACEMENT,
        circle,
        2.0,
        effects=effects,
    )
    # frame i's time is i/30 + 1/120: in [1.0, 1.5) for i = 30 .. 44
    assert clip.occluded == list(range(30, 45))


def test_the_same_seed_gives_the_same_bytes(tmp_path):
    camera = synth.camera_for(320, 240, k1=-0.1)
    effects = synth.Effects(blur_subframes=2, noise_sigma=3.0, lighting=((0.2, 0.3, 0.7),))

    def render(name: str, seed: int) -> bytes:
        path = tmp_path / name
        synth.render_clip(path, FLOOR, camera, PLACEMENT, circle, 0.5, effects=effects, seed=seed)
        return path.read_bytes()

    first = render("a.avi", 3)
    assert render("b.avi", 3) == first
    assert render("c.avi", 4) != first


def test_noise_lighting_and_jpeg_change_the_image_as_asked():
    camera = synth.camera_for(320, 240)
    clean = synth.render_frame(FLOOR, camera, PLACEMENT, circle, 1.0, effects=CLEAN).astype(float)
    noisy = synth.render_frame(
        FLOOR,
        camera,
        PLACEMENT,
        circle,
        1.0,
        effects=synth.Effects(blur_subframes=1, noise_sigma=4.0),
    ).astype(float)
    assert np.std(noisy - clean) == pytest.approx(4.0, rel=0.05)
    dim = synth.Effects(blur_subframes=1, noise_sigma=0.0, lighting=((0.5, 1.5, 0.5),))
    dimmed = synth.render_frame(FLOOR, camera, PLACEMENT, circle, 1.0, effects=dim).astype(float)
    assert np.abs(dimmed - clean * 0.5).max() <= 1.0
    jpeg = synth.Effects(blur_subframes=1, noise_sigma=0.0, jpeg_quality=30)
    coded = synth.render_frame(FLOOR, camera, PLACEMENT, circle, 1.0, effects=jpeg).astype(float)
    assert 0.1 < np.abs(coded - clean).mean() < 5


def test_motion_blur_averages_the_exposure():
    camera = synth.camera_for(640, 360)
    fast = synth.Effects(blur_subframes=4, exposure_s=0.2, noise_sigma=0.0)
    times = synth.subframe_times(1.0, fast)
    assert times == pytest.approx([0.925, 0.975, 1.025, 1.075])
    blurred = synth.render_frame(FLOOR, camera, PLACEMENT, circle, 1.0, effects=fast).astype(float)
    sharp = [
        synth.render_frame(FLOOR, camera, PLACEMENT, lambda _t, t=t: circle(t), 1.0, effects=CLEAN)
        for t in times
    ]
    assert np.abs(blurred - np.mean(sharp, axis=0)).max() <= 1.0


def test_a_marker_image_has_a_white_quiet_zone_of_one_module():
    image = synth.marker_image("4x4_50", 5, 60)
    assert image.shape == (80, 80)
    ring = np.concatenate(
        [image[:10].ravel(), image[-10:].ravel(), image[:, :10].ravel(), image[:, -10:].ravel()]
    )
    assert ring.min() == 255
    assert image[10:70, 10:70].min() == 0
    assert list(
        detect(
            cv2.cvtColor(
                cv2.copyMakeBorder(image, 20, 20, 20, 20, cv2.BORDER_CONSTANT, value=255),
                cv2.COLOR_GRAY2BGR,
            )
        )
    ) == [5]


def row(t_s: float, x_m: float, y_m: float, heading_rad: float) -> TruthRow:
    return TruthRow(1, round(t_s * 100), t_s, x_m, y_m, heading_rad, 0.0, 0.0)


def test_trajectory_from_truth_moves_the_run_onto_the_floor_and_interpolates():
    rows = [row(0.0, 0.0, 0.0, 3.0), row(1.0, 1.0, 0.0, -3.0), row(2.0, 1.0, 1.0, -2.5)]
    trajectory = synth.trajectory_from_truth(rows, (1.0, 0.5, math.pi / 2))
    assert trajectory(0.0) == pytest.approx((1.0, 0.5, 3.0 + math.pi / 2))
    assert trajectory(1.0) == pytest.approx((1.0, 1.5, 2 * math.pi - 3.0 + math.pi / 2))
    x, y, heading = trajectory(0.5)
    assert (x, y) == pytest.approx((1.0, 1.0))
    assert heading == pytest.approx(math.pi + math.pi / 2)  # through pi, not through 0
    assert trajectory(-1.0) == trajectory(0.0)
    assert (
        trajectory(5.0)
        == trajectory(2.0)
        == pytest.approx((0.0, 1.5, 2 * math.pi - 2.5 + math.pi / 2))
    )
    with pytest.raises(ValueError):
        synth.trajectory_from_truth([], (0.0, 0.0, 0.0))
