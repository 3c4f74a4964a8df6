"""The tracker's typed boundary: the floor file, the camera model and the pose of one frame.

Frames and conventions:
- Floor frame: metres on the floor plane, z up (right-handed); the floor markers fix it.
- A floor marker lies flat with its printed "up" edge towards floor +y and its "right" edge
  towards +x. Its corners in OpenCV's ArUco order (top-left, top-right, bottom-right,
  bottom-left) are (cx - s/2, cy + s/2), (cx + s/2, cy + s/2), (cx + s/2, cy - s/2),
  (cx - s/2, cy - s/2) with s the marker's side (the black square, its border included).
- The robot marker lies flat on top of the robot at `height_m` above the floor, its printed "up"
  edge towards the robot's front. In the robot frame (x forward, y left, origin the axle
  midpoint) its centre is at `offset_m` and its corners are offset + (+s/2, +s/2), (+s/2, -s/2),
  (-s/2, -s/2), (-s/2, +s/2).
- Camera: the pinhole model of OpenCV (fx, fy, cx, cy in pixels) with its distortion
  coefficients (k1, k2, p1, p2, k3).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

DICTIONARIES = ("4x4_50", "5x5_100", "6x6_250")


@dataclass(frozen=True)
class FloorMarker:
    """One floor marker: its id and where its centre is on the floor, m."""

    id: int
    x_m: float
    y_m: float


@dataclass(frozen=True)
class RobotMarker:
    """The marker on the robot: id, side, height of its face above the floor, and the position
    of its centre from the axle midpoint in the robot frame (x forward, y left), m."""

    id: int
    size_m: float
    height_m: float
    offset_m: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class Floor:
    """The floor file: the ArUco dictionary, the floor markers and their side, the robot's marker,
    an optional camera file, and the status LED's region in the image (x, y, w, h pixels)."""

    dictionary: str
    markers: tuple[FloorMarker, ...]
    marker_size_m: float
    robot: RobotMarker
    camera_path: Path | None = None
    led_px: tuple[int, int, int, int] | None = None
    source: str = "floor"


@dataclass(frozen=True)
class Camera:
    """A camera's intrinsics: image size, focal lengths and principal point (pixels), and
    OpenCV's distortion coefficients (k1, k2, p1, p2, k3)."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class FramePose:
    """The robot in one frame, floor frame: the axle midpoint (m) and heading (rad, from floor
    +x, counter-clockwise), or None for all three when the robot marker was not seen. `quality`
    is the robot marker's reprojection error in pixels (None when not seen)."""

    frame: int
    t_s: float
    x_m: float | None
    y_m: float | None
    heading_rad: float | None
    quality_px: float | None = None

    @property
    def seen(self) -> bool:
        """True when the robot marker was found in this frame."""
        return self.x_m is not None
