"""The teleop's geometry: from a robot file (`uktool calibrate --out`), a mission file, or the
documented defaults; the encoder's counts per revolution from the file, else from the device."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uktool.errors import InputError
from uktool.mission.source import read_yaml, show
from uktool.teleop.control import DEFAULT_TRACK_WIDTH_M, DEFAULT_WHEEL_RADIUS_M, Geometry

DEFAULT_TOP_SPEED_MPS = 0.3  # level 9's forward speed unless the robot's max_wheel_speed is lower


# A positive finite number at `field` of `source` (InputError naming both otherwise).
def _positive(value: Any, source: str, field: str) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value <= 0:
        raise InputError(source, field, f"must be a positive number, got {show(value)}")
    return float(value)


# (left, right) radii from a robot section's wheel_radius: one number or {left: M, right: M}.
def _radii(robot: dict, source: str) -> tuple[float, float]:
    value = robot.get("wheel_radius", DEFAULT_WHEEL_RADIUS_M)
    if isinstance(value, dict):
        return tuple(  # type: ignore[return-value]
            _positive(value.get(s), source, f"robot.wheel_radius.{s}") for s in ("left", "right")
        )
    r = _positive(value, source, "robot.wheel_radius")
    return r, r


# The robot section of a robot file or a mission (a mission has a `path`), checked.
def _robot_section(path: Path) -> tuple[dict, str]:
    source = path.name
    data = read_yaml(path, source)
    if isinstance(data, dict) and "path" in data:
        from uktool.mission.load import load_mission

        r = load_mission(path).robot
        return {
            "wheel_radius": {"left": r.wheel_radius_left_m, "right": r.wheel_radius_right_m},
            "track_width": r.track_width_m,
            "counts_per_rev": r.counts_per_rev,
            "max_wheel_speed": r.max_wheel_speed_mps,
        }, source
    from uktool.mission.robot import read_robot_file

    return read_robot_file(path, source).get("robot", {}), source


@dataclass(frozen=True)
class RobotNumbers:
    """What a robot or mission file says about the geometry (None: not given there)."""

    source: str | None = None
    wheel_radius_left_m: float = DEFAULT_WHEEL_RADIUS_M
    wheel_radius_right_m: float = DEFAULT_WHEEL_RADIUS_M
    track_width_m: float | None = None
    counts_per_rev: int | None = None
    top_speed_mps: float = DEFAULT_TOP_SPEED_MPS


# The numbers of the robot or mission file at `path` (the defaults for None), before any I/O.
def load_geometry(path: Path | None) -> RobotNumbers:
    if path is None:
        return RobotNumbers()
    robot, source = _robot_section(path)
    left, right = _radii(robot, source)
    track = robot.get("track_width")
    cpr = robot.get("counts_per_rev")
    whole = isinstance(cpr, int) and not isinstance(cpr, bool)
    if cpr is not None and not (whole and 1 <= cpr <= 65535):
        raise InputError(source, "robot.counts_per_rev", f"must be in [1, 65535], got {show(cpr)}")
    top = DEFAULT_TOP_SPEED_MPS
    if "max_wheel_speed" in robot:
        top = min(top, _positive(robot["max_wheel_speed"], source, "robot.max_wheel_speed"))
    return RobotNumbers(
        source,
        left,
        right,
        None if track is None else _positive(track, source, "robot.track_width"),
        cpr,
        top,
    )


# The Geometry from the file's numbers, the defaults, and the device's encoder and tick.
def geometry_for(found: RobotNumbers, device_cpr: int, period_us: int) -> Geometry:
    src = found.source
    parts = [
        f"radius from {src}" if src else f"radius default {DEFAULT_WHEEL_RADIUS_M} m",
        f"track from {src}"
        if found.track_width_m is not None
        else f"track default {DEFAULT_TRACK_WIDTH_M} m",
        f"counts/rev from {src}" if found.counts_per_rev else "counts/rev of the device",
    ]
    return Geometry(
        found.wheel_radius_left_m,
        found.wheel_radius_right_m,
        found.track_width_m or DEFAULT_TRACK_WIDTH_M,
        found.counts_per_rev or device_cpr,
        period_us * 1e-6,
        ", ".join(parts),
    )
