"""The floor file (`--floor floor.yaml`) and the camera file (`uktool track calibrate-camera`).

    dictionary: 4x4_50              # ArUco dictionary of every marker (4x4_50, 5x5_100, 6x6_250)
    floor_markers:
      size: 0.15                    # side of each floor marker's black square, m
      at:                           # id: [x, y] of its centre on the floor, m
        0: [0.0, 0.0]
        1: [2.0, 0.0]
        2: [2.0, 2.0]
        3: [0.0, 2.0]
    robot_marker:
      id: 10
      size: 0.08                    # its black square's side, m
      height: 0.12                  # its face above the floor, m
      offset: [0.0, 0.0]            # its centre from the axle midpoint: forward, left, m
    camera: camera.yaml             # optional: intrinsics from uktool track calibrate-camera
    led: [40, 600, 24, 24]          # optional: the status LED's region in the image (x, y, w, h px)

Orientation: each floor marker lies with its printed top edge towards floor +y, the robot marker
with its top edge towards the robot's front (uktool.track.model).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from uktool.errors import InputError
from uktool.mission.source import read_yaml, show
from uktool.track.model import DICTIONARIES, Camera, Floor, FloorMarker, RobotMarker

FLOOR_KEYS = ("dictionary", "floor_markers", "robot_marker", "camera", "led")
MIN_FLOOR_MARKERS = 3


# A finite number > 0 (or >= 0), else InputError naming the field.
def _length(value: Any, source: str, field: str, zero_ok: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not zero_ok):
        want = ">= 0" if zero_ok else "> 0"
        raise InputError(source, field, f"must be a number {want} (m), got {show(value)}")
    return float(value)


# A pair of finite numbers.
def _pair(value: Any, source: str, field: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise InputError(source, field, f"must be [x, y] in m, got {show(value)}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise InputError(source, field, f"must be [x, y] in m, got {show(value)}")
    return float(value[0]), float(value[1])


# A marker id: an integer >= 0.
def _marker_id(value: Any, source: str, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(source, field, f"must be a marker id (an integer >= 0), got {show(value)}")
    return value


# Read and check a floor file.
def read_floor(path: Path) -> Floor:
    source = str(path)
    data = read_yaml(path, source)
    if not isinstance(data, dict):
        raise InputError(source, "", f"a floor file is a mapping, got {show(data)}")
    for key in data:
        if key not in FLOOR_KEYS:
            raise InputError(source, str(key), f"unknown field (known: {', '.join(FLOOR_KEYS)})")
    dictionary = data.get("dictionary", "4x4_50")
    if dictionary not in DICTIONARIES:
        raise InputError(
            source,
            "dictionary",
            f"must be one of {', '.join(DICTIONARIES)}, got {show(dictionary)}",
        )
    floor = data.get("floor_markers")
    if not isinstance(floor, dict) or not isinstance(floor.get("at"), dict):
        raise InputError(source, "floor_markers", "must hold size and at: {id: [x, y], ...}")
    size = _length(floor.get("size"), source, "floor_markers.size")
    markers = tuple(
        FloorMarker(
            _marker_id(k, source, f"floor_markers.at.{k}"),
            *_pair(v, source, f"floor_markers.at.{k}"),
        )
        for k, v in floor["at"].items()
    )
    if len(markers) < MIN_FLOOR_MARKERS:
        raise InputError(
            source,
            "floor_markers.at",
            f"needs at least {MIN_FLOOR_MARKERS} markers, got {len(markers)}",
        )
    robot = _robot_marker(data.get("robot_marker"), source)
    if robot.id in {m.id for m in markers}:
        raise InputError(source, "robot_marker.id", f"{robot.id} is also a floor marker's id")
    camera = data.get("camera")
    if camera is not None and not isinstance(camera, str):
        raise InputError(source, "camera", f"must be a file name, got {show(camera)}")
    return Floor(
        dictionary,
        markers,
        size,
        robot,
        (path.parent / camera) if camera else None,
        _led(data.get("led"), source),
        source,
    )


# The robot_marker section.
def _robot_marker(value: Any, source: str) -> RobotMarker:
    if not isinstance(value, dict):
        raise InputError(
            source, "robot_marker", f"must be a mapping with id, size, height, got {show(value)}"
        )
    for key in value:
        if key not in ("id", "size", "height", "offset"):
            raise InputError(
                source, f"robot_marker.{key}", "unknown field (known: id, size, height, offset)"
            )
    return RobotMarker(
        _marker_id(value.get("id"), source, "robot_marker.id"),
        _length(value.get("size"), source, "robot_marker.size"),
        _length(value.get("height"), source, "robot_marker.height", zero_ok=True),
        _pair(value.get("offset", [0.0, 0.0]), source, "robot_marker.offset"),
    )


# The LED region [x, y, w, h] in pixels, or None.
def _led(value: Any, source: str) -> tuple[int, int, int, int] | None:
    if value is None:
        return None
    ok = isinstance(value, list) and len(value) == 4
    ok = ok and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value)
    if not ok or value[2] < 1 or value[3] < 1:
        raise InputError(source, "led", f"must be [x, y, w, h] in whole pixels, got {show(value)}")
    return (value[0], value[1], value[2], value[3])


# Read a camera file (what calibrate-camera writes).
def read_camera(path: Path) -> Camera:
    source = str(path)
    data = read_yaml(path, source)
    keys = ("width_px", "height_px", "fx_px", "fy_px", "cx_px", "cy_px", "distortion")
    if not isinstance(data, dict) or any(k not in data for k in keys):
        raise InputError(source, "", f"a camera file holds {', '.join(keys)}")
    numbers = []
    for k in keys[:6]:
        v = data[k]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise InputError(source, k, f"must be a number > 0, got {show(v)}")
        numbers.append(v)
    dist = data["distortion"]
    if (
        not isinstance(dist, list)
        or len(dist) != 5
        or not all(isinstance(v, int | float) for v in dist)
    ):
        raise InputError(source, "distortion", f"must be [k1, k2, p1, p2, k3], got {show(dist)}")
    k1, k2, p1, p2, k3 = (float(v) for v in dist)
    fx, fy, cx, cy = (float(v) for v in numbers[2:6])
    return Camera(int(numbers[0]), int(numbers[1]), fx, fy, cx, cy, (k1, k2, p1, p2, k3))


# Write a camera file (through a temporary file and a rename).
def write_camera(path: Path, camera: Camera, note: str) -> None:
    import yaml

    doc = {
        "width_px": camera.width_px,
        "height_px": camera.height_px,
        "fx_px": camera.fx_px,
        "fy_px": camera.fy_px,
        "cx_px": camera.cx_px,
        "cy_px": camera.cy_px,
        "distortion": list(camera.distortion),
    }
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(f"# {note}\n" + yaml.safe_dump(doc, sort_keys=False))
    tmp.replace(path)
