"""The tracker's detection on frames rendered here from a known camera, floor and robot pose.

The renderer is minimal: each marker (with a white margin) is warped onto its plane (z = 0 for
the floor, z = height for the robot's top) by the plane's homography, at 3x the resolution, then
the frame is averaged down, blurred slightly and given sensor noise. Pixel coordinates follow
OpenCV's convention (integers at pixel centres) at both resolutions.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import pytest

from uktool.track.model import Camera, Floor, FloorMarker, RobotMarker

cv2 = pytest.importorskip("cv2")
detect = pytest.importorskip("uktool.track.detect")

SUPERSAMPLE = 3
MARKER_PX = 120  # source image of a marker, its border included
MARGIN = 0.25  # white margin around each marker, in marker sides
FLOOR_GREY = 150
ROBOT_ID = 0
# Floor markers near the edges and corners of a 2 m x 2 m floor.
FLOOR_XY_M = [(x, y) for y in (0.15, 1.0, 1.85) for x in (0.15, 1.0, 1.85) if (x, y) != (1.0, 1.0)]
# Robot poses (x m, y m, heading deg) over the floor, corners included.
POSES = [
    (1.0, 1.0, 0.0),
    (0.4, 0.4, 30.0),
    (1.6, 0.4, 120.0),
    (0.4, 1.6, -60.0),
    (1.6, 1.6, 200.0),
    (0.7, 1.25, 75.0),
    (1.3, 0.7, -150.0),
]


@dataclass(frozen=True)
class Scene:
    """A camera (true intrinsics and floor -> camera pose) over a floor file."""

    camera: Camera
    rvec: np.ndarray
    tvec: np.ndarray
    floor: Floor

    @property
    def size(self) -> tuple[int, int]:
        return (self.camera.width_px, self.camera.height_px)


# A floor file with the 8 floor markers and a robot marker of the given height.
def make_floor(robot_height_m: float = 0.12) -> Floor:
    markers = tuple(FloorMarker(i + 1, x, y) for i, (x, y) in enumerate(FLOOR_XY_M))
    robot = RobotMarker(ROBOT_ID, 0.10, robot_height_m, (0.04, 0.0))
    return Floor("4x4_50", markers, 0.15, robot, source="test-floor")


# A camera `height_m` above the floor looking at its centre, tilted `tilt_deg` from vertical
# (towards floor +y) and rolled 3 degrees about its axis.
def make_scene(
    size: tuple[int, int] = (1280, 720),
    tilt_deg: float = 20.0,
    height_m: float = 2.5,
    robot_height_m: float = 0.12,
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0),
) -> Scene:
    f = 760.0 * size[0] / 1280
    camera = Camera(size[0], size[1], f, f, (size[0] - 1) / 2, (size[1] - 1) / 2, distortion)
    tilt = math.radians(tilt_deg)
    axis = np.array([0.0, math.sin(tilt), -math.cos(tilt)])
    right = np.array([1.0, 0.0, 0.0])
    down = np.cross(axis, right)
    roll = math.radians(3.0)
    right, down = (
        math.cos(roll) * right + math.sin(roll) * down,
        -math.sin(roll) * right + math.cos(roll) * down,
    )
    rotation = np.array([right, down, axis])
    centre = np.array([1.0, 1.0, 0.0]) - axis * height_m / math.cos(tilt)
    rvec = cv2.Rodrigues(rotation)[0]
    return Scene(camera, rvec, -rotation @ centre, make_floor(robot_height_m))


# The 3x3 matrix from a marker's source pixels to its plane's coordinates (m): centre, side
# (margin included) and the direction of the marker's printed "up" edge (rad from +x).
def source_to_plane(centre_m: np.ndarray, side_m: float, up_rad: float, n_px: int) -> np.ndarray:
    k = side_m / n_px
    up = np.array([math.cos(up_rad), math.sin(up_rad)])
    right = np.array([up[1], -up[0]])
    offset = centre_m + right * (k / 2 - side_m / 2) + up * (side_m / 2 - k / 2)
    return np.array([[*(k * right), 0], [*(-k * up), 0], [*offset, 1]]).T


# The homography from a plane z = z_m (its x, y in m) to the supersampled image.
def plane_homography(scene: Scene, z_m: float) -> np.ndarray:
    s = SUPERSAMPLE
    k = detect.camera_matrix(scene.camera)
    k = np.array([[s, 0, (s - 1) / 2], [0, s, (s - 1) / 2], [0, 0, 1]]) @ k
    r = cv2.Rodrigues(scene.rvec)[0]
    return k @ np.column_stack([r[:, 0], r[:, 1], r[:, 2] * z_m + scene.tvec.reshape(3)])


# A marker with its white margin, as a grey source image.
def marker_image(marker_id: int) -> np.ndarray:
    d = detect.dictionary("4x4_50")
    image = cv2.aruco.generateImageMarker(d, marker_id, MARKER_PX, borderBits=1)
    pad = round(MARGIN * MARKER_PX)
    return cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)


# Warp a source image onto the canvas by a homography (only over its bounding box).
def paste(canvas: np.ndarray, source: np.ndarray, h: np.ndarray) -> None:
    n = source.shape[0]
    edge = np.array([[-0.5, -0.5], [n - 0.5, -0.5], [n - 0.5, n - 0.5], [-0.5, n - 0.5]])
    quad = cv2.perspectiveTransform(edge.reshape(-1, 1, 2), h).reshape(-1, 2)
    lo = np.maximum(np.floor(quad.min(axis=0)) - 1, 0).astype(int)
    hi = np.minimum(np.ceil(quad.max(axis=0)) + 2, canvas.shape[::-1]).astype(int)
    if np.any(hi <= lo):
        return
    shift = np.array([[1, 0, -lo[0]], [0, 1, -lo[1]], [0, 0, 1.0]]) @ h
    size = (int(hi[0] - lo[0]), int(hi[1] - lo[1]))
    warped = cv2.warpPerspective(source, shift, size, flags=cv2.INTER_LINEAR)
    alpha = cv2.warpPerspective(np.full_like(source, 255), shift, size, flags=cv2.INTER_LINEAR)
    region = canvas[lo[1] : hi[1], lo[0] : hi[0]].astype(np.float32)
    a = alpha.astype(np.float32) / 255
    canvas[lo[1] : hi[1], lo[0] : hi[0]] = (region * (1 - a) + warped * a).round().astype(np.uint8)


# Apply the scene camera's lens distortion to an ideal (pinhole) image.
def distort(scene: Scene, ideal: np.ndarray) -> np.ndarray:
    w, h = scene.size
    k = detect.camera_matrix(scene.camera)
    grid = np.stack(np.meshgrid(np.arange(w), np.arange(h)), axis=-1).reshape(-1, 1, 2)
    dist = np.array(scene.camera.distortion)
    ideal_px = cv2.undistortPoints(grid.astype(np.float32), k, dist, P=k).reshape(h, w, 2)
    return cv2.remap(ideal, ideal_px[..., 0], ideal_px[..., 1], cv2.INTER_LINEAR)


# One grey frame of the scene with the robot at `pose` (x m, y m, heading deg) or absent, and
# the floor markers drawn or not.
def render(
    scene: Scene,
    pose: tuple[float, float, float] | None,
    floor_markers: bool = True,
    noise: float = 2.0,
    seed: int = 0,
) -> np.ndarray:
    w, h = scene.size
    canvas = np.full((h * SUPERSAMPLE, w * SUPERSAMPLE), FLOOR_GREY, np.uint8)
    side = 1 + 2 * MARGIN
    floor = scene.floor
    if floor_markers:
        h0 = plane_homography(scene, 0.0)
        for m in floor.markers:
            source = marker_image(m.id)
            centre = np.array([m.x_m, m.y_m])
            plane = source_to_plane(
                centre, floor.marker_size_m * side, math.pi / 2, source.shape[0]
            )
            paste(canvas, source, h0 @ plane)
    if pose is not None:
        x, y, heading_deg = pose
        heading = math.radians(heading_deg)
        r = floor.robot
        centre = np.array([x, y]) + detect.rotation_2d(heading) @ np.array(r.offset_m)
        source = marker_image(r.id)
        plane = source_to_plane(centre, r.size_m * side, heading, source.shape[0])
        paste(canvas, source, plane_homography(scene, r.height_m) @ plane)
    image = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)
    image = cv2.GaussianBlur(image, (0, 0), 0.6)
    if any(scene.camera.distortion):
        image = distort(scene, image)
    rng = np.random.default_rng(seed)
    noisy = image.astype(np.float32) + rng.normal(0, noise, image.shape).astype(np.float32)
    return np.clip(noisy, 0, 255).round().astype(np.uint8)


# The position (mm) and heading (deg) errors of observed poses against the true ones.
def errors(
    tracker: detect.Tracker, frames: list[tuple[tuple[float, float, float], np.ndarray]]
) -> tuple[np.ndarray, np.ndarray]:
    position_mm, heading_deg = [], []
    for i, (pose, image) in enumerate(frames):
        seen = tracker.observe(image, i, i / 30)
        assert seen.seen, pose
        position_mm.append(1000 * math.hypot(seen.x_m - pose[0], seen.y_m - pose[1]))
        error = (math.degrees(seen.heading_rad) - pose[2] + 180) % 360 - 180
        heading_deg.append(abs(error))
    return np.array(position_mm), np.array(heading_deg)


# A one-line summary of position and heading errors.
def summary(label: str, position_mm: np.ndarray, heading_deg: np.ndarray) -> str:
    rms = math.sqrt(float(np.mean(position_mm**2)))
    return (
        f"{label}: position rms {rms:.2f} mm, max {position_mm.max():.2f} mm; "
        f"heading max {heading_deg.max():.3f} deg"
    )


# The distance (mm) and angle (deg) between a view's camera pose and the scene's.
def camera_error(view: detect.FloorView, scene: Scene) -> tuple[float, float]:
    r_true = cv2.Rodrigues(scene.rvec)[0]
    centre_true = -r_true.T @ scene.tvec.reshape(3)
    cos = (np.trace(view.rotation @ r_true.T) - 1) / 2
    angle = math.degrees(math.acos(min(1.0, cos)))
    return 1000 * float(np.linalg.norm(view.centre_m - centre_true)), angle


@pytest.fixture(scope="module")
def scene() -> Scene:
    return make_scene()


@pytest.fixture(scope="module")
def frames(scene: Scene) -> list[tuple[tuple[float, float, float], np.ndarray]]:
    return [(pose, render(scene, pose, seed=seed)) for seed in (1, 2) for pose in POSES]


def test_dictionary_names_and_refusals():
    assert detect.dictionary("4x4_50").bytesList.shape[0] == 50
    assert detect.dictionary("6x6_250").bytesList.shape[0] == 250
    with pytest.raises(detect.TrackError, match=r"^floor\.yaml: dictionary: unknown ArUco"):
        detect.dictionary("7x7_1000", "floor.yaml")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"dictionary": "apriltag"}, r"^test-floor: dictionary: unknown"),
        ({"robot": RobotMarker(3, 0.1, 0.12)}, r"^test-floor: robot\.id: id 3 is also a floor"),
        ({"robot": RobotMarker(50, 0.1, 0.12)}, r"^test-floor: markers: id 50 not in 4x4_50"),
        ({"marker_size_m": 0.0}, r"^test-floor: marker_size_m: must be > 0"),
        ({"robot": RobotMarker(0, 0.1, -0.1)}, r"^test-floor: robot\.height_m: must be >= 0"),
        ({"markers": (FloorMarker(1, 0, 0), FloorMarker(1, 1, 1))}, r"markers: marker ids repeat"),
        ({"markers": (FloorMarker(1, 0, 0),)}, r"markers: needs at least 2 floor markers"),
    ],
)
def test_bad_floor_files_are_refused_in_one_line(change, message):
    with pytest.raises(detect.TrackError, match=message) as raised:
        detect.Tracker(replace(make_floor(), **change), None, (1280, 720))
    assert "\n" not in str(raised.value)


def test_camera_and_frames_must_match_the_video(scene):
    with pytest.raises(
        detect.TrackError, match=r"camera: calibrated for 1280x720, video is 640x480"
    ):
        detect.Tracker(scene.floor, scene.camera, (640, 480))
    tracker = detect.Tracker(scene.floor, scene.camera, scene.size)
    with pytest.raises(detect.TrackError, match=r"^video: frame 7: is 640x480"):
        tracker.observe(np.zeros((480, 640), np.uint8), 7, 0.2)


def test_camera_pose_from_the_floor_markers(scene):
    tracker = detect.Tracker(scene.floor, scene.camera, scene.size)
    pose = tracker.observe(render(scene, None), 0, 0.0)
    assert not pose.seen and pose.heading_rad is None and pose.quality_px is None
    view = tracker.view
    assert view is not None and view.markers_seen == len(FLOOR_XY_M)
    distance_mm, angle_deg = camera_error(view, scene)
    print(f"camera pose: centre {distance_mm:.2f} mm, rotation {angle_deg:.4f} deg off")
    assert distance_mm < 3.0 and angle_deg < 0.05
    assert view.reprojection_px < 0.5
    assert view.tilt_deg == pytest.approx(20.0, abs=0.1)


def test_robot_pose_with_known_intrinsics(scene, frames):
    tracker = detect.Tracker(scene.floor, scene.camera, scene.size)
    position_mm, heading_deg = errors(tracker, frames)
    print(summary("known intrinsics", position_mm, heading_deg))
    assert position_mm.max() < 1.0 and heading_deg.max() < 1.0
    last = tracker.observe(frames[0][1], 99, 3.3)
    assert last.frame == 99 and last.t_s == 3.3 and 0 < last.quality_px < 0.5


def test_without_the_marker_height_the_error_is_large(scene, frames):
    flat = replace(scene.floor, robot=replace(scene.floor.robot, height_m=0.0))
    position_mm, heading_deg = errors(detect.Tracker(flat, scene.camera, scene.size), frames)
    print(summary("marker height ignored", position_mm, heading_deg))
    # 0.12 m of height seen from 2.5 m: the marker appears centimetres further from the nadir.
    assert position_mm.max() > 40.0 and np.median(position_mm) > 15.0


def test_robot_pose_with_estimated_intrinsics(scene, frames):
    tracker = detect.Tracker(scene.floor, None, scene.size)
    position_mm, heading_deg = errors(tracker, frames)
    f = tracker.view.camera.fx_px
    print(summary(f"estimated intrinsics (f {f:.1f} px, true 760)", position_mm, heading_deg))
    assert f == pytest.approx(scene.camera.fx_px, rel=0.01)
    assert position_mm.max() < 1.5 and heading_deg.max() < 1.0


def test_near_nadir_the_focal_length_falls_back_to_70_degrees():
    scene = make_scene(tilt_deg=3.0)
    tracker = detect.Tracker(scene.floor, None, scene.size)
    position_mm, _ = errors(tracker, [(POSES[1], render(scene, POSES[1]))])
    assert tracker.view.camera.fx_px == pytest.approx(640 / math.tan(math.radians(35)))
    print(f"near nadir, fallback focal length (20 % off): position {position_mm[0]:.1f} mm")
    assert position_mm[0] < 20.0


def test_lens_distortion_is_undone():
    scene = make_scene(distortion=(-0.25, 0.08, 0.0, 0.0, 0.0))
    frames = [(pose, render(scene, pose)) for pose in POSES[1:5]]
    position_mm, heading_deg = errors(detect.Tracker(scene.floor, scene.camera, scene.size), frames)
    print(summary("distorted lens, known", position_mm, heading_deg))
    assert position_mm.max() < 1.0 and heading_deg.max() < 1.0


def test_unseen_until_the_floor_is_seen_then_the_view_is_held(scene):
    tracker = detect.Tracker(scene.floor, scene.camera, scene.size)
    robot_only = render(scene, POSES[1], floor_markers=False)
    assert not tracker.observe(robot_only, 0, 0.0).seen
    assert tracker.view is None and not tracker.floor_seen
    assert not tracker.observe(render(scene, None), 1, 1 / 30).seen
    assert tracker.floor_seen
    held = tracker.view
    pose = tracker.observe(robot_only, 2, 2 / 30)
    assert tracker.view is held
    assert pose.seen and math.hypot(pose.x_m - 0.4, pose.y_m - 0.4) < 1e-3


# Frames of the robot driving a diagonal of the scene, its pose changing every frame.
def drive(scene: Scene, n: int) -> list[tuple[tuple[float, float, float], np.ndarray]]:
    poses = [(0.5 + 0.8 * i / n, 0.6 + 0.6 * i / n, 10.0 * i) for i in range(n)]
    return [(pose, render(scene, pose, seed=i)) for i, pose in enumerate(poses)]


@pytest.fixture(scope="module")
def driving(scene: Scene) -> list[tuple[tuple[float, float, float], np.ndarray]]:
    return drive(scene, 20)


def test_searching_the_robots_region_gives_the_full_image_poses(scene, driving):
    poses = {}
    for every in (1, detect.FLOOR_EVERY_FRAMES):
        tracker = detect.Tracker(scene.floor, scene.camera, scene.size, full_every_frames=every)
        poses[every] = [tracker.observe(image, i, i / 30) for i, (_, image) in enumerate(driving)]
    for full, region in zip(*poses.values(), strict=True):
        assert math.hypot(full.x_m - region.x_m, full.y_m - region.y_m) < 1e-4
        assert abs(full.heading_rad - region.heading_rad) < 1e-3


def test_observe_is_fast_enough_at_720p(scene, driving):
    tracker = detect.Tracker(scene.floor, scene.camera, scene.size)
    start = time.perf_counter()
    for i, (_, image) in enumerate(driving):
        assert tracker.observe(image, i, i / 30).seen
    ms = 1000 * (time.perf_counter() - start) / len(driving)
    print(f"observe at 720p: {ms:.1f} ms per frame (bench/track_detect.py: clutter, 1080p)")
    assert ms < 1000 / 30
