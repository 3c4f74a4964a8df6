"""Synthetic overhead-camera clips rendered from a known trajectory, for the tracker's tests and
benches: the ground truth is exact and the output is the same for the same seed.

Conventions (besides those of `uktool.track.model`):
- Pixels: OpenCV's, an integer coordinate is a pixel's centre; `project` is `cv2.projectPoints`.
- The camera is placed by a look-at (`Placement`), z up; when it looks straight down the image's
  "up" is floor +y.
- A printed marker (`marker_image`) is the black square of side s (border included) surrounded by
  a white quiet zone one module wide (s / (bits + 2)); the model's corners are the black square's.
- Distortion: the scene is rendered with the ideal pinhole, then remapped so that a point the
  pinhole puts at p appears at distort(p), exactly where `cv2.projectPoints` with the camera's
  coefficients puts it.
- Time: frame i is exposed during [i / fps, i / fps + exposure_s); its time, and the pose that is
  its truth, is the exposure's middle. Lighting, occlusion and the LED follow that time.
- The LED is self-lit: the lighting gain does not dim it. It is lit in every frame whose time is
  at or after `led_on_s`.
"""

from __future__ import annotations

import functools
import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from uktool.track.model import Camera, Floor, RobotMarker
from uktool.world.truth import TruthRow

Trajectory = Callable[[float], tuple[float, float, float]]

SUPERSAMPLE = 4  # edges are drawn at this many sub-pixels per pixel, then area-averaged
MODULE_PX = 16  # pixels per marker module in the marker images that are warped into the scene
TEXTURE_PX_PER_M = 250.0  # the floor texture's resolution
TEXTURE_MARGIN_M = 2.0  # how far the textured floor extends beyond the floor markers
PAPER_BLACK = 25.0  # grey level of the printed black
PAPER_WHITE = 235.0  # grey level of the paper
FLOOR_BGR = (160.0, 166.0, 170.0)
WALL_BGR = (90.0, 95.0, 100.0)  # what is seen above the horizon
OUTER_FLOOR_BGR = (120.0, 125.0, 130.0)  # the floor beyond the texture
BODY_BGR = (45.0, 42.0, 40.0)
LID_BGR = (62.0, 60.0, 58.0)
BLOB_BGR = (105.0, 110.0, 118.0)
LED_DARK_BGR = (30.0, 28.0, 28.0)
LED_LIT_BGR = (120.0, 120.0, 255.0)
LED_CORE_BGR = (250.0, 250.0, 255.0)
BODY_MIN_RADIUS_M = 0.09
SHADOW_SHIFT_M = (0.03, -0.025)
SHADOW_DEPTH = 0.45  # the shadow's darkest point multiplies the floor by 1 - this
SHADOW_SOFTEN_PX = 3.0  # the Gaussian blur (sigma) of the shadow's edge
ROBOT_PAD_PX = 16  # margin around the robot's outline that a frame redraws (covers the blur)


@dataclass(frozen=True)
class Placement:
    """Where the camera is and the point it looks at, floor frame (m); roll about the view axis."""

    position_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    roll_rad: float = 0.0


@dataclass(frozen=True)
class Effects:
    """The imperfections of a real camera: motion blur (sub-frame renders averaged across the
    exposure), sensor noise (grey levels), lighting changes ((t0_s, t1_s, gain) intervals),
    occlusions of the robot marker ([t0_s, t1_s) intervals) and optional JPEG re-encoding."""

    blur_subframes: int = 5
    exposure_s: float = 1 / 60
    noise_sigma: float = 2.0
    lighting: tuple[tuple[float, float, float], ...] = ()
    occlusions: tuple[tuple[float, float], ...] = ()
    jpeg_quality: int | None = None


@dataclass(frozen=True)
class Clip:
    """A rendered clip and its truth: the intrinsics used, the pose of the axle midpoint at each
    frame's time (t_s, x_m, y_m, heading_rad; floor frame), the frames where the robot marker is
    hidden, the first frame with the LED lit and the LED's region (x, y, w, h pixels)."""

    path: Path
    fps: float
    frames: int
    width_px: int
    height_px: int
    camera: Camera
    poses: list[tuple[float, float, float, float]]
    occluded: list[int]
    led_on_frame: int | None
    led_px: tuple[int, int, int, int] | None


@dataclass(frozen=True)
class _Scene:
    """What does not change between frames: the camera's pose, the ideal (undistorted) image of
    the empty floor on a canvas large enough for the distortion, and the distortion's remap."""

    k_canvas: np.ndarray  # intrinsics of the ideal canvas (principal point shifted by the margin)
    rotation: np.ndarray  # world -> camera
    translation: np.ndarray
    background: np.ndarray  # ideal canvas, BGR uint8
    map_x: np.ndarray | None  # output pixel -> ideal canvas pixel
    map_y: np.ndarray | None


# The OpenCV ArUco dictionary named like "4x4_50".
def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, f"DICT_{name.upper()}"))


# The number of data bits on a side of the markers of dictionary `name` ("4x4_50" -> 4).
def marker_bits(name: str) -> int:
    return int(name.lower().split("x", 1)[0])


# The printed marker, grey uint8: the black square `pixels` wide plus a white quiet zone of one
# module (pixels / (bits + 2), rounded) on each side.
def marker_image(dictionary: str, marker_id: int, pixels: int) -> np.ndarray:
    inner = cv2.aruco.generateImageMarker(aruco_dictionary(dictionary), marker_id, pixels)
    quiet = max(1, round(pixels / (marker_bits(dictionary) + 2)))
    return cv2.copyMakeBorder(inner, quiet, quiet, quiet, quiet, cv2.BORDER_CONSTANT, value=255)


# A pinhole camera of the given size and horizontal field of view, radial distortion k1, k2.
def camera_for(
    width_px: int, height_px: int, hfov_deg: float = 70.0, k1: float = 0.0, k2: float = 0.0
) -> Camera:
    f_px = (width_px / 2) / math.tan(math.radians(hfov_deg) / 2)
    return Camera(
        width_px, height_px, f_px, f_px, (width_px - 1) / 2, (height_px - 1) / 2, (k1, k2, 0, 0, 0)
    )


# The 3x3 intrinsic matrix of `camera`.
def camera_matrix(camera: Camera) -> np.ndarray:
    return np.array(
        [[camera.fx_px, 0, camera.cx_px], [0, camera.fy_px, camera.cy_px], [0, 0, 1]], float
    )


# The camera's pose from `placement`: (R, t) with x_cam = R @ x_world + t (OpenCV axes).
def camera_pose(placement: Placement) -> tuple[np.ndarray, np.ndarray]:
    eye = np.array(placement.position_m, float)
    forward = np.array(placement.target_m, float) - eye
    forward /= np.linalg.norm(forward)
    up = np.array([0.0, 0.0, 1.0])
    if abs(forward @ up) > 0.999:  # looking straight down (or up): the image's up is floor +y
        up = np.array([0.0, 1.0, 0.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    c, s = math.cos(placement.roll_rad), math.sin(placement.roll_rad)
    right, down = c * right + s * down, -s * right + c * down
    rotation = np.stack([right, down, forward])
    return rotation, -rotation @ eye


# Where `points_m` (N x 3, floor frame) appear in the image, distortion included (N x 2 pixels).
def project(camera: Camera, placement: Placement, points_m: np.ndarray) -> np.ndarray:
    rotation, translation = camera_pose(placement)
    rvec, _ = cv2.Rodrigues(rotation)
    px, _ = cv2.projectPoints(
        np.asarray(points_m, float).reshape(-1, 1, 3),
        rvec,
        translation,
        camera_matrix(camera),
        np.array(camera.distortion, float),
    )
    return px.reshape(-1, 2)


# The corners (4 x 3, floor frame, ArUco order) of each floor marker, by id.
def floor_marker_corners_m(floor: Floor) -> dict[int, np.ndarray]:
    h = floor.marker_size_m / 2
    signs = np.array([[-1, 1], [1, 1], [1, -1], [-1, -1]], float)
    return {
        m.id: np.column_stack([m.x_m + h * signs[:, 0], m.y_m + h * signs[:, 1], np.zeros(4)])
        for m in floor.markers
    }


# The robot marker's corners (4 x 3, floor frame, ArUco order) at pose (x_m, y_m, heading_rad).
def robot_marker_corners_m(robot: RobotMarker, pose: tuple[float, float, float]) -> np.ndarray:
    h = robot.size_m / 2
    local = np.array([[h, h], [h, -h], [-h, -h], [-h, h]]) + np.array(robot.offset_m)
    xy = local @ _rotation_2d(pose[2]).T + np.array(pose[:2])
    return np.column_stack([xy, np.full(4, robot.height_m)])


# The robot marker's centre (x, y, z), floor frame, at pose (x_m, y_m, heading_rad).
def robot_marker_centre_m(robot: RobotMarker, pose: tuple[float, float, float]) -> np.ndarray:
    xy = _rotation_2d(pose[2]) @ np.array(robot.offset_m) + np.array(pose[:2])
    return np.array([xy[0], xy[1], robot.height_m])


# The 2x2 rotation by `angle_rad`.
def _rotation_2d(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


# The homography from plane z = z_m (floor x, y) to ideal pixels of intrinsics `k`.
def plane_homography(
    k: np.ndarray, rotation: np.ndarray, translation: np.ndarray, z_m: float
) -> np.ndarray:
    return k @ np.column_stack([rotation[:, 0], rotation[:, 1], z_m * rotation[:, 2] + translation])


# The affine map (3x3) from a marker image's pixels (black square `pixels` wide after `quiet_px`
# of quiet zone) to the plane: the image's top edge along `right_m`, its left edge along `down_m`.
def _marker_affine(
    top_left_m: np.ndarray, right_m: np.ndarray, down_m: np.ndarray, pixels: int, quiet_px: int
) -> np.ndarray:
    u_step = right_m / pixels
    v_step = down_m / pixels
    origin = top_left_m - (quiet_px - 0.5) * (u_step + v_step)
    return np.array(
        [[u_step[0], v_step[0], origin[0]], [u_step[1], v_step[1], origin[1]], [0, 0, 1]]
    )


# The marker image for `marker_id` with its geometry: (grey image, black square px, quiet px).
@functools.lru_cache(maxsize=64)
def _marker_sprite(dictionary: str, marker_id: int) -> tuple[np.ndarray, int, int]:
    pixels = MODULE_PX * (marker_bits(dictionary) + 2)
    image = marker_image(dictionary, marker_id, pixels)
    paper = (PAPER_BLACK + image.astype(np.float32) * ((PAPER_WHITE - PAPER_BLACK) / 255)).round()
    return paper.astype(np.uint8), pixels, (image.shape[0] - pixels) // 2


# The mapping from supersampled to normal pixels' coordinates in a region starting at `origin`.
def _supersample_from(origin: tuple[int, int]) -> np.ndarray:
    s = SUPERSAMPLE
    off = (s - 1) / 2
    return np.array([[s, 0, off - s * origin[0]], [0, s, off - s * origin[1]], [0, 0, 1]], float)


# Area-average a supersampled image back to normal pixels (float32).
def _downsample(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return cv2.resize(
        image.astype(np.float32),
        (w // SUPERSAMPLE, h // SUPERSAMPLE),
        interpolation=cv2.INTER_AREA,
    )


# Paint a grey `sprite` onto the float BGR region `crop` (top-left at canvas `origin`) through the
# homography `h_canvas` (sprite pixels -> canvas pixels), edges anti-aliased.
def _paint_sprite(
    crop: np.ndarray, origin: tuple[int, int], sprite: np.ndarray, h_canvas: np.ndarray
) -> None:
    h_hi = _supersample_from(origin) @ h_canvas
    size = (crop.shape[1] * SUPERSAMPLE, crop.shape[0] * SUPERSAMPLE)
    face = cv2.warpPerspective(sprite, h_hi, size, flags=cv2.INTER_LINEAR)
    mask = cv2.warpPerspective(
        np.full(sprite.shape, 255, np.uint8), h_hi, size, flags=cv2.INTER_LINEAR
    )
    alpha = _downsample(mask)[..., None] / 255
    crop *= 1 - alpha
    crop += alpha * _downsample(face)[..., None]


# Paint a filled polygon (canvas pixel coordinates) in `colour` onto `crop`, or darken by
# `darken` (a multiplier's complement) instead; `soften_px` blurs its edge.
def _paint_polygon(
    crop: np.ndarray,
    origin: tuple[int, int],
    points_px: np.ndarray,
    colour: tuple[float, float, float] | None,
    darken: float = 0.0,
    soften_px: float = 0.0,
) -> None:
    hi = np.column_stack([points_px, np.ones(len(points_px))]) @ _supersample_from(origin).T
    mask = np.zeros((crop.shape[0] * SUPERSAMPLE, crop.shape[1] * SUPERSAMPLE), np.uint8)
    cv2.fillPoly(mask, [np.round(hi[:, :2] * 16).astype(np.int32)], 255, cv2.LINE_8, 4)
    alpha = _downsample(mask) / 255
    if soften_px > 0:
        alpha = np.asarray(cv2.GaussianBlur(alpha, (0, 0), soften_px))
    alpha = alpha[..., None]
    if colour is None:
        crop *= 1 - darken * alpha
    else:
        crop *= 1 - alpha
        crop += alpha * np.array(colour, np.float32)


# Points (N x 2, canvas pixels) of `points_m` (N x 3, floor frame) on the ideal canvas.
def _to_canvas(scene: _Scene, points_m: np.ndarray) -> np.ndarray:
    cam = points_m @ scene.rotation.T + scene.translation
    px = cam @ scene.k_canvas.T
    return px[:, :2] / px[:, 2:3]


# A circle of `radius_m` around (x, y) at height z, as N x 3 points.
def _circle_m(x_m: float, y_m: float, z_m: float, radius_m: float, n: int = 48) -> np.ndarray:
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return np.column_stack(
        [x_m + radius_m * np.cos(a), y_m + radius_m * np.sin(a), np.full(n, z_m)]
    )


# The radius of the robot's body: the smallest that carries its marker's paper, at least the
# minimum.
def _body_radius_m(robot: RobotMarker, dictionary: str) -> float:
    bits = marker_bits(dictionary)
    paper_half_m = robot.size_m * (bits + 4) / (bits + 2) / 2
    ox, oy = robot.offset_m
    reach_m = math.hypot(abs(ox) + paper_half_m, abs(oy) + paper_half_m)
    return max(BODY_MIN_RADIUS_M, reach_m + 0.005)


# The robot's outline points (floor frame) at `pose`: body bottom, body top and shadow.
def _robot_outline_m(floor: Floor, pose: tuple[float, float, float]) -> np.ndarray:
    r = _body_radius_m(floor.robot, floor.dictionary)
    x, y, _ = pose
    top = floor.robot.height_m - 0.002
    sx, sy = SHADOW_SHIFT_M
    return np.vstack(
        [
            _circle_m(x, y, 0.0, r),
            _circle_m(x, y, top, r),
            _circle_m(x + sx, y + sy, 0.0, r * 1.15),
        ]
    )


# Draw the robot at `pose` onto `crop` (float BGR, canvas region at `origin`).
def _paint_robot(
    crop: np.ndarray, origin: tuple[int, int], scene: _Scene, floor: Floor, pose: tuple[float, ...]
) -> None:
    x, y, heading = pose
    robot = floor.robot
    r = _body_radius_m(robot, floor.dictionary)
    top = robot.height_m - 0.002
    sx, sy = SHADOW_SHIFT_M
    shadow = _to_canvas(scene, _circle_m(x + sx, y + sy, 0.0, r * 1.15))
    _paint_polygon(crop, origin, shadow, None, darken=SHADOW_DEPTH, soften_px=SHADOW_SOFTEN_PX)
    sides = np.vstack([_to_canvas(scene, _circle_m(x, y, z, r)) for z in (0.0, top)])
    hull = cv2.convexHull(sides.astype(np.float32)).reshape(-1, 2)
    _paint_polygon(crop, origin, hull, BODY_BGR)
    _paint_polygon(crop, origin, _to_canvas(scene, _circle_m(x, y, top, r * 0.97)), LID_BGR)
    sprite, pixels, quiet = _marker_sprite(floor.dictionary, robot.id)
    corners = robot_marker_corners_m(robot, (x, y, heading))[:, :2]
    affine = _marker_affine(
        corners[0], corners[1] - corners[0], corners[3] - corners[0], pixels, quiet
    )
    h_plane = plane_homography(scene.k_canvas, scene.rotation, scene.translation, robot.height_m)
    _paint_sprite(crop, origin, sprite, h_plane @ affine)


# The bounding box (x0, y0, x1, y1) of canvas points, padded and clipped to a w x h canvas, or
# None when it is empty.
def _box(points_px: np.ndarray, w: int, h: int, pad: int = 4) -> tuple[int, int, int, int] | None:
    x0 = max(0, math.floor(points_px[:, 0].min()) - pad)
    y0 = max(0, math.floor(points_px[:, 1].min()) - pad)
    x1 = min(w, math.ceil(points_px[:, 0].max()) + pad + 1)
    y1 = min(h, math.ceil(points_px[:, 1].max()) + pad + 1)
    return (x0, y0, x1, y1) if x0 < x1 and y0 < y1 else None


# The remap from output (distorted) pixels to ideal pixels, or None without distortion.
def _undistort_map(camera: Camera) -> np.ndarray | None:
    if not any(camera.distortion):
        return None
    u, v = np.meshgrid(
        np.arange(camera.width_px, dtype=np.float64), np.arange(camera.height_px, dtype=np.float64)
    )
    points = np.column_stack([u.ravel(), v.ravel()]).reshape(-1, 1, 2)
    k = camera_matrix(camera)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-10)
    ideal = cv2.undistortPoints(
        points, k, np.array(camera.distortion, float), None, k, criteria=criteria
    )
    return ideal.reshape(camera.height_px, camera.width_px, 2)


# The floor's texture (BGR uint8) and the affine map from its pixels to floor x, y.
def _floor_texture(floor: Floor) -> tuple[np.ndarray, np.ndarray]:
    xs = [m.x_m for m in floor.markers] or [0.0]
    ys = [m.y_m for m in floor.markers] or [0.0]
    x0, y1 = min(xs) - TEXTURE_MARGIN_M, max(ys) + TEXTURE_MARGIN_M
    w = int((max(xs) - min(xs) + 2 * TEXTURE_MARGIN_M) * TEXTURE_PX_PER_M)
    h = int((max(ys) - min(ys) + 2 * TEXTURE_MARGIN_M) * TEXTURE_PX_PER_M)
    rng = np.random.default_rng(20240)
    mottle = cv2.resize(
        rng.normal(0, 6, (h // 40 + 2, w // 40 + 2)).astype(np.float32),
        (w, h),
        interpolation=cv2.INTER_CUBIC,
    )
    grain = rng.normal(0, 3, (h, w))
    grey = mottle + grain
    texture = np.stack([c + grey for c in FLOOR_BGR], axis=-1)
    step = 1 / TEXTURE_PX_PER_M
    affine = np.array([[step, 0, x0 + step / 2], [0, -step, y1 - step / 2], [0, 0, 1]])
    return np.clip(texture, 0, 255).round().astype(np.uint8), affine


# The ideal image of the empty floor (BGR uint8) on a w x h canvas.
def _background(floor: Floor, scene: _Scene, w: int, h: int) -> np.ndarray:
    texture, affine = _floor_texture(floor)
    h_floor = plane_homography(scene.k_canvas, scene.rotation, scene.translation, 0.0)
    image = cv2.warpPerspective(
        texture,
        h_floor @ affine,
        (w, h),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=OUTER_FLOOR_BGR,
    ).astype(np.float32)
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    below = scene.rotation.T @ np.linalg.inv(scene.k_canvas)  # pixel -> world ray
    ray_z = below[2, 0] * u + below[2, 1] * v + below[2, 2]
    image[ray_z >= -1e-3] = WALL_BGR
    sprites = [(m, _marker_sprite(floor.dictionary, m.id)) for m in floor.markers]
    corners = floor_marker_corners_m(floor)
    for marker, (sprite, pixels, quiet) in sprites:
        c = corners[marker.id][:, :2]
        affine_m = _marker_affine(c[0], c[1] - c[0], c[3] - c[0], pixels, quiet)
        h_marker = h_floor @ affine_m
        edge = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * (sprite.shape[1] - 1)
        box = _box(cv2.perspectiveTransform(edge.reshape(-1, 1, 2), h_marker).reshape(-1, 2), w, h)
        if box is None:
            continue
        x0, y0, x1, y1 = box
        _paint_sprite(image[y0:y1, x0:x1], (x0, y0), sprite, h_marker)
    return np.clip(image, 0, 255).round().astype(np.uint8)


# The LED's region: the floor's when given, else a small square in the image corner farthest from
# every floor marker.
def _led_region(floor: Floor, camera: Camera, placement: Placement) -> tuple[int, int, int, int]:
    if floor.led_px is not None:
        return floor.led_px
    w, h = camera.width_px, camera.height_px
    side = max(8, w // 80)
    inset = max(4, w // 50)
    spots = [
        (inset, inset),
        (w - inset - side, inset),
        (inset, h - inset - side),
        (w - inset - side, h - inset - side),
    ]
    corners = np.vstack(list(floor_marker_corners_m(floor).values()) or [np.zeros((1, 3))])
    marks = project(camera, placement, corners)

    def clearance(spot: tuple[int, int]) -> float:
        centre = np.array(spot) + side / 2
        return float(np.min(np.linalg.norm(marks - centre, axis=1)))

    x, y = max(spots, key=clearance)
    return (int(x), int(y), side, side)


# What does not change between the frames of a clip (cached: the background is costly).
@functools.lru_cache(maxsize=4)
def _scene(floor: Floor, camera: Camera, placement: Placement) -> _Scene:
    rotation, translation = camera_pose(placement)
    ideal = _undistort_map(camera)
    ox = oy = 0
    w, h = camera.width_px, camera.height_px
    if ideal is not None:
        ox = max(0, math.ceil(-ideal[..., 0].min()) + 2)
        oy = max(0, math.ceil(-ideal[..., 1].min()) + 2)
        w = max(w, math.ceil(ideal[..., 0].max()) + 3) + ox
        h = max(h, math.ceil(ideal[..., 1].max()) + 3) + oy
    k_canvas = camera_matrix(camera)
    k_canvas[0, 2] += ox
    k_canvas[1, 2] += oy
    bare = _Scene(k_canvas, rotation, translation, np.zeros((0, 0, 3), np.uint8), None, None)
    background = _background(floor, bare, w, h)
    map_x = map_y = None
    if ideal is not None:
        map_x = (ideal[..., 0] + ox).astype(np.float32)
        map_y = (ideal[..., 1] + oy).astype(np.float32)
    return _Scene(k_canvas, rotation, translation, background, map_x, map_y)


# The times (s) of the sub-frame renders of the exposure centred on `t_s`.
def subframe_times(t_s: float, effects: Effects) -> list[float]:
    n = max(1, effects.blur_subframes)
    return [t_s + effects.exposure_s * ((i + 0.5) / n - 0.5) for i in range(n)]


# True when `t_s` falls in one of the [t0, t1) `intervals`.
def _within(t_s: float, intervals: Sequence[tuple[float, ...]]) -> bool:
    return any(iv[0] <= t_s < iv[1] for iv in intervals)


# The lighting gain at `t_s`: the product of the gains of the intervals it falls in.
def _gain(t_s: float, effects: Effects) -> float:
    return math.prod(g for t0, t1, g in effects.lighting if t0 <= t_s < t1)


# The ideal canvas with the robot drawn, averaged across the exposure's sub-frames.
def _exposure(scene: _Scene, floor: Floor, poses: list[tuple[float, float, float]]) -> np.ndarray:
    h, w = scene.background.shape[:2]
    outline = np.vstack([_to_canvas(scene, _robot_outline_m(floor, p)) for p in poses])
    box = _box(outline, w, h, pad=ROBOT_PAD_PX)
    if box is None:
        return scene.background
    x0, y0, x1, y1 = box
    base = scene.background[y0:y1, x0:x1].astype(np.float32)
    total = np.zeros_like(base)
    for pose in poses:
        crop = base.copy()
        _paint_robot(crop, (x0, y0), scene, floor, pose)
        total += crop
    image = scene.background.copy()
    image[y0:y1, x0:x1] = np.clip(total / len(poses), 0, 255).round().astype(np.uint8)
    return image


# Hide the robot marker (all its positions across the exposure) under a grey blob.
def _paint_occluder(
    image: np.ndarray,
    camera: Camera,
    placement: Placement,
    floor: Floor,
    poses: list[tuple[float, float, float]],
) -> None:
    robot = floor.robot
    bits = marker_bits(floor.dictionary)
    paper = robot.size_m * (bits + 4) / (bits + 2)
    corners = [robot_marker_corners_m(robot, p) for p in poses]
    centres = [robot_marker_centre_m(robot, p) for p in poses]
    grown = np.vstack(
        [c + (q - c) * 0.8 * paper / robot.size_m for c, q in zip(centres, corners, strict=True)]
    )
    px = project(camera, placement, grown).astype(np.float32)
    hull = cv2.convexHull(px).reshape(-1, 2)
    cv2.fillConvexPoly(image, np.round(hull * 16).astype(np.int32), BLOB_BGR, cv2.LINE_AA, 4)


# The inverse normal CDF at the 65536 mid-quantiles, scaled by `sigma`: a table of Gaussian samples.
@functools.lru_cache(maxsize=8)
def _normal_table(sigma: float) -> np.ndarray:
    normal = statistics.NormalDist(0.0, sigma)
    return np.array([normal.inv_cdf((i + 0.5) / 65536) for i in range(65536)], np.float32)


# Gaussian noise (float32, `sigma` grey levels) of `shape`: uniform 16-bit draws looked up in the
# quantile table, twice as fast as numpy's normal sampler.
def _noise(rng: np.random.Generator, shape: tuple[int, ...], sigma: float) -> np.ndarray:
    draws = rng.integers(0, 65536, math.prod(shape), dtype=np.uint16)
    return _normal_table(float(sigma))[draws].reshape(shape)


# Draw the LED's housing, lit or dark, into `image` (BGR uint8).
def _paint_led(image: np.ndarray, region: tuple[int, int, int, int], lit: bool) -> None:
    x, y, w, h = region
    image[y : y + h, x : x + w] = LED_LIT_BGR if lit else LED_DARK_BGR
    if lit:
        mx, my = max(1, w // 4), max(1, h // 4)
        image[y + my : y + h - my, x + mx : x + w - mx] = LED_CORE_BGR


# One frame (BGR uint8) at `t_s` (the middle of its exposure): the floor and its markers, the
# robot at `trajectory`'s poses across the exposure, then occlusion, lighting, LED (when
# `led_on_s` is given: lit from it on), noise and JPEG artefacts as `effects` say.
def render_frame(
    floor: Floor,
    camera: Camera,
    placement: Placement,
    trajectory: Trajectory,
    t_s: float,
    led_on_s: float | None = None,
    effects: Effects = Effects(),
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    scene = _scene(floor, camera, placement)
    poses = [tuple(float(v) for v in trajectory(t)) for t in subframe_times(t_s, effects)]
    poses3 = [(p[0], p[1], p[2]) for p in poses]
    ideal = _exposure(scene, floor, poses3)
    if scene.map_x is not None and scene.map_y is not None:
        image = cv2.remap(ideal, scene.map_x, scene.map_y, cv2.INTER_LINEAR)
    else:
        image = ideal.copy()
    if _within(t_s, effects.occlusions):
        _paint_occluder(image, camera, placement, floor, poses3)
    gain = _gain(t_s, effects)
    if gain != 1.0:
        image = cv2.convertScaleAbs(image, alpha=gain)  # >= 0, so only saturates
    if led_on_s is not None:
        _paint_led(image, _led_region(floor, camera, placement), t_s >= led_on_s)
    out = image
    if effects.noise_sigma > 0:
        noise = _noise(rng or np.random.default_rng(0), image.shape, effects.noise_sigma)
        out = cv2.add(image, noise, dtype=cv2.CV_8U)  # rounds and saturates
    if effects.jpeg_quality is not None:
        ok, data = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, effects.jpeg_quality])
        decoded = cv2.imdecode(data, cv2.IMREAD_COLOR) if ok else None
        if decoded is None:
            raise RuntimeError("JPEG re-encoding failed")
        out = decoded
    return np.asarray(out)


# The number of frames in `duration_s` at `fps` (each frame's exposure starts within it).
def frame_count(duration_s: float, fps: float) -> int:
    return max(0, math.floor(duration_s * fps - 1e-9) + 1) if duration_s > 0 else 0


# The time (s) of frame `index`: the middle of its exposure.
def frame_time_s(index: int, fps: float, effects: Effects) -> float:
    return index / fps + effects.exposure_s / 2


# Render the clip the camera would film while the robot follows `trajectory` for `duration_s`
# and write it to `path` (`fourcc`, default MJPG in .avi); return it with its truth.
def render_clip(
    path: Path,
    floor: Floor,
    camera: Camera,
    placement: Placement,
    trajectory: Trajectory,
    duration_s: float,
    fps: float = 30.0,
    led_on_s: float | None = None,
    effects: Effects = Effects(),
    seed: int = 0,
    fourcc: str = "MJPG",
) -> Clip:
    path = Path(path)
    rng = np.random.default_rng(seed)
    size = (camera.width_px, camera.height_px)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*fourcc), fps, size)
    if not writer.isOpened():
        raise RuntimeError(f"cannot write {path} with codec {fourcc}")
    poses: list[tuple[float, float, float, float]] = []
    occluded: list[int] = []
    led_on_frame: int | None = None
    try:
        for i in range(frame_count(duration_s, fps)):
            t = frame_time_s(i, fps, effects)
            x, y, heading = (float(v) for v in trajectory(t))
            poses.append((t, x, y, heading))
            if _within(t, effects.occlusions):
                occluded.append(i)
            if led_on_s is not None and led_on_frame is None and t >= led_on_s:
                led_on_frame = i
            writer.write(
                render_frame(floor, camera, placement, trajectory, t, led_on_s, effects, rng)
            )
    finally:
        writer.release()
    led = _led_region(floor, camera, placement) if led_on_s is not None else None
    return Clip(path, fps, len(poses), size[0], size[1], camera, poses, occluded, led_on_frame, led)


# A trajectory in the floor frame from truth rows (run's start frame) and the floor pose
# (x_m, y_m, heading_rad) where the run started: linear in time, heading unwrapped, ends held.
def trajectory_from_truth(
    rows: Sequence[TruthRow], start_floor_pose: tuple[float, float, float]
) -> Trajectory:
    if not rows:
        raise ValueError("no truth rows")
    t = np.array([r.t_s for r in rows], float)
    if np.any(np.diff(t) < 0):
        raise ValueError("truth rows are not in time order")
    x0, y0, h0 = start_floor_pose
    local = np.array([[r.x_m, r.y_m] for r in rows], float)
    xy = local @ _rotation_2d(h0).T + np.array([x0, y0])
    heading = np.unwrap(np.array([r.heading_rad for r in rows], float)) + h0

    def at(t_s: float) -> tuple[float, float, float]:
        return (
            float(np.interp(t_s, t, xy[:, 0])),
            float(np.interp(t_s, t, xy[:, 1])),
            float(np.interp(t_s, t, heading)),
        )

    return at
