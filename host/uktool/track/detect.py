"""ArUco detection, the floor's plane as the camera sees it, and the robot's pose in each frame.

Per frame, `Tracker.observe`:
1. detects the markers (cv2.aruco.ArucoDetector, CORNER_REFINE_SUBPIX over half a cell, see
   `detector_parameters`). CORNER_REFINE_APRILTAG's corners can be a little better but it takes
   ~420 ms a 720p frame against ~5 ms, far from 30 fps;
2. when at least MIN_FLOOR_MARKERS floor markers are seen, re-estimates the camera's pose from
   their corners (solvePnP IPPE, refined by solvePnPRefineLM). Each floor marker's corners are
   averaged over frames (exponentially, SMOOTHING) so the view does not jitter; a marker whose
   corners move by more than JUMP_PX starts its average afresh (the camera was moved). A frame
   with too few floor markers keeps the last good view; before the first one, poses are unseen;
3. intersects the rays through the robot marker's 4 corners with the plane z = height_m of the
   marker's face (floor frame) and fits the marker's model corners to these 4 points (a 2-D
   rigid fit), which gives the axle midpoint and the heading at once. With the floor's pose known
   from markers spread over the whole image, this leaves only the robot's 3 planar degrees of
   freedom to 8 measured coordinates; a solvePnP of the small robot marker alone would have to
   find its distance and tilt too from a square some 30 pixels wide (poorly conditioned, and
   with IPPE's two mirror solutions), and would not use the known height.
MIN_FLOOR_MARKERS is 2: 8 corners spread over the floor condition the pose well; one marker's
4 corners span too little of the image.

Intrinsics: with a Camera given, detected corners are undistorted (cv2.undistortPoints, P = K)
and everything after works on the pinhole model K. Without one, the principal point is the image
centre, pixels are square, distortion is zero and the focal length comes from the first good
floor view: Zhang's (2000) two constraints of a plane's homography (its first two columns,
through K^-1, are orthogonal and of equal length) solved for 1/f^2 in least squares, then refined
with the pose by Levenberg-Marquardt (cv2.calibrateCamera with only f free). This needs the
camera tilted from the floor's normal; below MIN_TILT_DEG, or when the estimate is not a
plausible lens, the focal length is the one of a FALLBACK_HFOV_DEG horizontal field of view.
The intrinsics are then kept for the whole video.

Speed: a full-image detection finds every marker. Between full detections (every
FLOOR_EVERY_FRAMES frames while the robot is tracked) only a region around the robot marker's
last corners is searched; when the robot is not found there, the whole image is searched again.
So while the robot is tracked the floor view is re-estimated every FLOOR_EVERY_FRAMES frames and
held between. On 2 cores (bench/track_detect.py) a full detection takes ~6 ms at 720p and
~10 ms at 1080p on clean frames, ~18 and ~22 ms on cluttered ones; with the region ~2 and ~5 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from uktool.errors import InputError
from uktool.track.model import DICTIONARIES, Camera, Floor, FloorMarker, FramePose, RobotMarker

ARUCO_DICTIONARIES = {
    "4x4_50": cv2.aruco.DICT_4X4_50,
    "5x5_100": cv2.aruco.DICT_5X5_100,
    "6x6_250": cv2.aruco.DICT_6X6_250,
}
assert set(ARUCO_DICTIONARIES) == set(DICTIONARIES)

MIN_FLOOR_MARKERS = 2  # floor markers (8 corners) a view needs; one square alone is too small
SMOOTHING = 0.2  # weight of a new observation in a floor marker's averaged corners
JUMP_PX = 2.0  # a floor corner moving more than this restarts that marker's average
MIN_TILT_DEG = 10.0  # below this tilt the focal length is not estimated from the floor
FALLBACK_HFOV_DEG = 70.0  # horizontal field of view assumed when it cannot be estimated
PLAUSIBLE_HFOV_DEG = (20.0, 150.0)  # an estimated field of view outside this is refused
FLOOR_EVERY_FRAMES = 5  # full-image detection period while the robot is tracked in its region
ROI_MARGIN = 1.5  # region around the robot marker's last corners, in marker diagonals


class TrackError(InputError):
    """Bad tracker input (floor file, camera, video): names the source and the field."""


@dataclass(frozen=True, eq=False)
class FloorView:
    """The floor plane as this camera sees it: the floor -> camera pose (Rodrigues rvec, tvec in
    metres), the intrinsics used (given or estimated), the rms reprojection error of the floor
    corners and how many floor markers gave it."""

    rvec: np.ndarray
    tvec: np.ndarray
    camera: Camera
    reprojection_px: float
    markers_seen: int

    @property
    def rotation(self) -> np.ndarray:
        """The floor -> camera rotation matrix."""
        return cv2.Rodrigues(self.rvec)[0]

    @property
    def centre_m(self) -> np.ndarray:
        """The camera's centre in the floor frame, m."""
        return -self.rotation.T @ self.tvec.reshape(3)

    @property
    def tilt_deg(self) -> float:
        """The angle between the optical axis and the floor's normal, degrees."""
        return math.degrees(math.acos(min(1.0, abs(float(self.rotation[2, 2])))))


# The OpenCV dictionary of a floor file's dictionary name.
def dictionary(name: str, source: str = "floor") -> cv2.aruco.Dictionary:
    if name not in ARUCO_DICTIONARIES:
        known = ", ".join(ARUCO_DICTIONARIES)
        raise TrackError(
            source, "dictionary", f"unknown ArUco dictionary {name!r} (known: {known})"
        )
    return cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARIES[name])


# A floor marker's corners in the floor frame (4x3, m), in ArUco order.
def floor_corners_m(marker: FloorMarker, size_m: float) -> np.ndarray:
    h = size_m / 2
    x, y = marker.x_m, marker.y_m
    return np.array([[x - h, y + h, 0], [x + h, y + h, 0], [x + h, y - h, 0], [x - h, y - h, 0]])


# The robot marker's corners in the robot frame (4x2, m), in ArUco order.
def robot_corners_m(robot: RobotMarker) -> np.ndarray:
    h = robot.size_m / 2
    ox, oy = robot.offset_m
    return np.array([[ox + h, oy + h], [ox + h, oy - h], [ox - h, oy - h], [ox - h, oy + h]])


# The pinhole matrix K of a camera.
def camera_matrix(camera: Camera) -> np.ndarray:
    return np.array(
        [[camera.fx_px, 0.0, camera.cx_px], [0.0, camera.fy_px, camera.cy_px], [0.0, 0.0, 1.0]]
    )


# A camera of focal length f_px, square pixels, no distortion, principal point the image centre.
def centred_camera(image_size: tuple[int, int], f_px: float) -> Camera:
    w, h = image_size
    return Camera(w, h, f_px, f_px, (w - 1) / 2, (h - 1) / 2)


# The focal length (px) of a horizontal field of view over an image width.
def focal_from_hfov_px(width_px: int, hfov_deg: float) -> float:
    return (width_px / 2) / math.tan(math.radians(hfov_deg) / 2)


# The horizontal field of view (degrees) of a focal length over an image width.
def hfov_deg(width_px: int, f_px: float) -> float:
    return math.degrees(2 * math.atan((width_px / 2) / f_px))


# The floor's tilt (degrees) from a floor -> image homography and a focal length.
def homography_tilt_deg(h_px: np.ndarray, cx_px: float, cy_px: float, f_px: float) -> float:
    k_inv = np.linalg.inv(np.array([[f_px, 0, cx_px], [0, f_px, cy_px], [0, 0, 1.0]]))
    a = k_inv @ h_px
    r1, r2 = a[:, 0] / np.linalg.norm(a[:, 0]), a[:, 1] / np.linalg.norm(a[:, 1])
    normal = np.cross(r1, r2)
    return math.degrees(math.acos(min(1.0, abs(normal[2]) / np.linalg.norm(normal))))


# Zhang's closed-form focal length (px) from a floor -> image homography, principal point known
# and square pixels, or None when the constraints give no real focal length.
def zhang_focal_px(h_px: np.ndarray, cx_px: float, cy_px: float) -> float | None:
    a = np.array([[1, 0, -cx_px], [0, 1, -cy_px], [0, 0, 1.0]]) @ h_px
    h1, h2 = a[:, 0], a[:, 1]
    # Each constraint reads coef * (1/f^2) + rest = 0.
    coef = np.array(
        [h1[0] * h2[0] + h1[1] * h2[1], h1[0] ** 2 + h1[1] ** 2 - h2[0] ** 2 - h2[1] ** 2]
    )
    rest = np.array([h1[2] * h2[2], h1[2] ** 2 - h2[2] ** 2])
    inv_f2 = -float(coef @ rest) / float(coef @ coef)
    return 1 / math.sqrt(inv_f2) if inv_f2 > 0 else None


# The focal length (px) refined with the pose by least squares over the floor corners.
def refine_focal_px(
    floor_m: np.ndarray, image_px: np.ndarray, image_size: tuple[int, int], f_px: float
) -> float:
    k = camera_matrix(centred_camera(image_size, f_px))
    flags = (
        cv2.CALIB_USE_INTRINSIC_GUESS
        | cv2.CALIB_FIX_PRINCIPAL_POINT
        | cv2.CALIB_FIX_ASPECT_RATIO
        | cv2.CALIB_ZERO_TANGENT_DIST
        | cv2.CALIB_FIX_K1
        | cv2.CALIB_FIX_K2
        | cv2.CALIB_FIX_K3
    )
    obj = [floor_m.astype(np.float32)]
    img = [image_px.astype(np.float32)]
    _, k, *_ = cv2.calibrateCamera(obj, img, image_size, k, np.zeros(5), flags=flags)
    return float(k[0, 0])


# Intrinsics estimated from one floor view (raw pixels): Zhang's focal length refined, or the
# fallback field of view when the view is too close to the floor's normal to tell.
def estimate_camera(
    floor_m: np.ndarray, image_px: np.ndarray, image_size: tuple[int, int]
) -> Camera:
    cx, cy = (image_size[0] - 1) / 2, (image_size[1] - 1) / 2
    fallback = focal_from_hfov_px(image_size[0], FALLBACK_HFOV_DEG)
    h_px, _ = cv2.findHomography(floor_m[:, :2], image_px, 0)
    f = zhang_focal_px(h_px, cx, cy) if h_px is not None else None
    if f is None or not _plausible(h_px, cx, cy, f, fallback, image_size[0]):
        return centred_camera(image_size, fallback)
    f = refine_focal_px(floor_m, image_px, image_size, f)
    if not PLAUSIBLE_HFOV_DEG[0] <= hfov_deg(image_size[0], f) <= PLAUSIBLE_HFOV_DEG[1]:
        return centred_camera(image_size, fallback)
    return centred_camera(image_size, f)


# True when an estimated focal length is a plausible lens and the view tilted enough for it.
def _plausible(
    h_px: np.ndarray, cx: float, cy: float, f_px: float, fallback_px: float, width_px: int
) -> bool:
    lo, hi = PLAUSIBLE_HFOV_DEG
    if not lo <= hfov_deg(width_px, f_px) <= hi:
        return False
    tilts = (homography_tilt_deg(h_px, cx, cy, f) for f in (f_px, fallback_px))
    return min(tilts) >= MIN_TILT_DEG


# The floor -> camera pose (rvec, tvec) and rms reprojection (px) from undistorted corners.
def solve_floor(
    floor_m: np.ndarray, image_px: np.ndarray, k: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    ok, rvec, tvec = cv2.solvePnP(floor_m, image_px, k, None, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise TrackError("video", "floor", "solvePnP found no pose for the floor markers")
    rvec, tvec = cv2.solvePnPRefineLM(floor_m, image_px, k, None, rvec, tvec)
    return rvec, tvec, rms_reprojection_px(floor_m, image_px, rvec, tvec, k)


# The rms distance (px) between projected floor-frame points and their image points.
def rms_reprojection_px(
    points_m: np.ndarray, image_px: np.ndarray, rvec: np.ndarray, tvec: np.ndarray, k: np.ndarray
) -> float:
    projected, _ = cv2.projectPoints(points_m, rvec, tvec, k, None)
    return float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - image_px) ** 2, axis=1))))


# Floor-frame points (Nx3, m) where the rays through undistorted pixels meet the plane z = z_m.
def rays_to_plane_m(image_px: np.ndarray, view: FloorView, z_m: float) -> np.ndarray:
    k_inv = np.linalg.inv(camera_matrix(view.camera))
    pixels = np.column_stack([image_px, np.ones(len(image_px))])
    rays = (view.rotation.T @ k_inv @ pixels.T).T  # floor-frame directions
    centre = view.centre_m
    scale = (z_m - centre[2]) / rays[:, 2]
    return centre + scale[:, None] * rays


# The robot frame's origin (x, y, m) and heading (rad) that best map its model corners (Nx2) onto
# measured floor points (Nx2): the least-squares 2-D rotation and translation.
def fit_planar_pose(model_m: np.ndarray, measured_m: np.ndarray) -> tuple[float, float, float]:
    mc, pc = model_m - model_m.mean(axis=0), measured_m - measured_m.mean(axis=0)
    dot = float(np.sum(mc * pc))
    cross = float(np.sum(mc[:, 0] * pc[:, 1] - mc[:, 1] * pc[:, 0]))
    heading = math.atan2(cross, dot)
    origin = measured_m.mean(axis=0) - rotation_2d(heading) @ model_m.mean(axis=0)
    return float(origin[0]), float(origin[1]), heading


# The 2-D rotation matrix of an angle (rad).
def rotation_2d(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


# The robot marker's corners in the floor frame (4x3, m) for a robot pose.
def robot_corners_floor_m(
    robot: RobotMarker, x_m: float, y_m: float, heading_rad: float
) -> np.ndarray:
    xy = robot_corners_m(robot) @ rotation_2d(heading_rad).T + [x_m, y_m]
    return np.column_stack([xy, np.full(4, robot.height_m)])


# The grey image of a BGR or grey frame.
def _grey(image: np.ndarray) -> np.ndarray:
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    raise TrackError("video", "frame", f"expected a grey or BGR image, got shape {image.shape}")


# The refusals of a floor file the tracker cannot use, as a TrackError.
def check_floor(floor: Floor) -> None:
    ids = [m.id for m in floor.markers]
    limit = dictionary(floor.dictionary, floor.source).bytesList.shape[0]
    if floor.marker_size_m <= 0:
        raise TrackError(floor.source, "marker_size_m", f"must be > 0, got {floor.marker_size_m}")
    if floor.robot.size_m <= 0:
        raise TrackError(floor.source, "robot.size_m", f"must be > 0, got {floor.robot.size_m}")
    if floor.robot.height_m < 0:
        raise TrackError(
            floor.source, "robot.height_m", f"must be >= 0, got {floor.robot.height_m}"
        )
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise TrackError(floor.source, "markers", f"marker ids repeat: {dup}")
    if floor.robot.id in ids:
        raise TrackError(floor.source, "robot.id", f"id {floor.robot.id} is also a floor marker")
    for i in [*ids, floor.robot.id]:
        if not 0 <= i < limit:
            raise TrackError(
                floor.source, "markers", f"id {i} not in {floor.dictionary} (0..{limit - 1})"
            )
    if len(ids) < MIN_FLOOR_MARKERS:
        raise TrackError(
            floor.source, "markers", f"needs at least {MIN_FLOOR_MARKERS} floor markers"
        )


# The refusals of a camera that does not match the video, as a TrackError.
def check_camera(camera: Camera, image_size: tuple[int, int], source: str) -> None:
    if (camera.width_px, camera.height_px) != image_size:
        size = f"{camera.width_px}x{camera.height_px}"
        raise TrackError(
            source, "camera", f"calibrated for {size}, video is {image_size[0]}x{image_size[1]}"
        )
    if camera.fx_px <= 0 or camera.fy_px <= 0:
        raise TrackError(source, "camera", "focal lengths must be > 0")


# ArUco detector parameters: sub-pixel corner refinement over a window reaching half a marker's
# cell (at most 5 px) each side of the corner. The window must stay inside the cell around the
# corner: one cell out are the quiet zone's outer edge (a marker printed with a one-cell white
# border on a dark robot lid) and the first data bits, whose edges pull the corner towards them.
# With 0.7 of a cell, a 0.08 m robot marker 2.7 m away (cells ~4.5 px) had corners ~2 px off and
# headings up to 6 degrees off, worse with a larger marker (a wider window); with 0.5 the
# corners are within ~0.25 px rms and the heading within 0.8 degrees. 0.3 (OpenCV's default)
# rounds to a 1 px window on such small cells, too little to refine.
def detector_parameters() -> cv2.aruco.DetectorParameters:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 5
    params.relativeCornerRefinmentWinSize = 0.5
    params.cornerRefinementMaxIterations = 50
    params.cornerRefinementMinAccuracy = 0.01
    return params


class Tracker:
    """Per-frame robot poses from an overhead video of a floor with markers (see the module)."""

    # Prepare for a video of a floor; `camera` None estimates the intrinsics from the floor.
    # `full_every_frames` is the full-image detection period while the robot is tracked (1:
    # every frame).
    def __init__(
        self,
        floor: Floor,
        camera: Camera | None,
        image_size: tuple[int, int],
        *,
        full_every_frames: int = FLOOR_EVERY_FRAMES,
    ):
        check_floor(floor)
        if camera is not None:
            check_camera(camera, image_size, str(floor.camera_path or floor.source))
        self.floor = floor
        self.image_size = image_size
        self.camera = camera
        self.view: FloorView | None = None
        self._detector = cv2.aruco.ArucoDetector(
            dictionary(floor.dictionary, floor.source), detector_parameters()
        )
        self._floor_m = {m.id: floor_corners_m(m, floor.marker_size_m) for m in floor.markers}
        self._robot_model_m = robot_corners_m(floor.robot)
        self._smoothed_px: dict[int, np.ndarray] = {}
        self._last_robot_px: np.ndarray | None = None
        self._full_every = max(1, full_every_frames)
        self._since_full = self._full_every

    @property
    def floor_seen(self) -> bool:
        """True once a frame has shown enough floor markers for a view."""
        return self.view is not None

    # The robot's pose in one frame (unseen until the floor has been seen once).
    def observe(self, image: np.ndarray, frame: int, t_s: float) -> FramePose:
        grey = _grey(image)
        if (grey.shape[1], grey.shape[0]) != self.image_size:
            got = f"{grey.shape[1]}x{grey.shape[0]}"
            raise TrackError("video", f"frame {frame}", f"is {got}, expected {self.image_size}")
        markers = self._detect(grey)
        floor_px = {i: c for i, c in markers.items() if i in self._floor_m}
        if len(floor_px) >= MIN_FLOOR_MARKERS:
            self._update_view(floor_px)
        robot_px = markers.get(self.floor.robot.id)
        self._last_robot_px = robot_px
        if robot_px is None or self.view is None:
            return FramePose(frame, t_s, None, None, None, None)
        return self._robot_pose(self._undistort(robot_px), frame, t_s)

    # Detected markers (id -> 4x2 raw corners, px): in the robot's region when it is tracked
    # and a full detection is not due, else in the whole image.
    def _detect(self, grey: np.ndarray) -> dict[int, np.ndarray]:
        if self._last_robot_px is not None and self._since_full < self._full_every:
            self._since_full += 1
            found = self._detect_region(grey, self._last_robot_px)
            if self.floor.robot.id in found:
                return found
        self._since_full = 1
        return self._detect_in(grey, 0, 0)

    # Markers detected in a region around the robot marker's last corners.
    def _detect_region(self, grey: np.ndarray, last_px: np.ndarray) -> dict[int, np.ndarray]:
        margin = ROI_MARGIN * float(np.linalg.norm(last_px[0] - last_px[2]))
        lo = np.maximum(np.floor(last_px.min(axis=0) - margin), 0).astype(int)
        hi = np.minimum(np.ceil(last_px.max(axis=0) + margin), grey.shape[::-1]).astype(int)
        found = self._detect_in(grey[lo[1] : hi[1], lo[0] : hi[0]], int(lo[0]), int(lo[1]))
        return {i: c for i, c in found.items() if i == self.floor.robot.id}

    # Markers detected in an image (or a region of one whose top-left is at x0, y0).
    def _detect_in(self, grey: np.ndarray, x0: int, y0: int) -> dict[int, np.ndarray]:
        corners, ids, _ = self._detector.detectMarkers(grey)
        if ids is None:
            return {}
        found: dict[int, np.ndarray] = {}
        for marker_id, c in zip(ids.reshape(-1), corners, strict=True):
            found.setdefault(
                int(marker_id), c.reshape(4, 2).astype(np.float64) + np.array([x0, y0])
            )
        return found

    # Raw corners (Nx2 px) undistorted onto the pinhole model of the camera in use.
    def _undistort(self, raw_px: np.ndarray) -> np.ndarray:
        if self.camera is None or not any(self.camera.distortion):
            return raw_px
        k = camera_matrix(self.camera)
        dist = np.array(self.camera.distortion)
        out = cv2.undistortPoints(raw_px.reshape(-1, 1, 2), k, dist, P=k)
        return out.reshape(-1, 2)

    # A marker's corners averaged over frames; a jump restarts the average.
    def _smooth(self, marker_id: int, corners_px: np.ndarray) -> np.ndarray:
        previous = self._smoothed_px.get(marker_id)
        if previous is None or np.max(np.abs(corners_px - previous)) > JUMP_PX:
            smoothed = corners_px
        else:
            smoothed = previous + SMOOTHING * (corners_px - previous)
        self._smoothed_px[marker_id] = smoothed
        return smoothed

    # Re-estimate the floor view from the floor markers seen in this frame.
    def _update_view(self, floor_px: dict[int, np.ndarray]) -> None:
        ids = sorted(floor_px)
        floor_m = np.concatenate([self._floor_m[i] for i in ids])
        raw_px = np.concatenate([self._smooth(i, floor_px[i]) for i in ids])
        camera = self.camera or estimate_camera(floor_m, raw_px, self.image_size)
        self.camera = camera
        rvec, tvec, rms = solve_floor(floor_m, self._undistort(raw_px), camera_matrix(camera))
        self.view = FloorView(rvec, tvec, camera, rms, len(ids))

    # The robot's pose from its marker's undistorted corners and the current floor view.
    def _robot_pose(self, corners_px: np.ndarray, frame: int, t_s: float) -> FramePose:
        assert self.view is not None
        robot = self.floor.robot
        points_m = rays_to_plane_m(corners_px, self.view, robot.height_m)
        x, y, heading = fit_planar_pose(self._robot_model_m, points_m[:, :2])
        model_m = robot_corners_floor_m(robot, x, y, heading)
        k = camera_matrix(self.view.camera)
        quality = rms_reprojection_px(model_m, corners_px, self.view.rvec, self.view.tvec, k)
        return FramePose(frame, t_s, x, y, heading, quality)
