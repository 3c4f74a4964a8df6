"""Compare a measured run with its plan: odometry, lap time, travel, path and rate errors.

Pure functions over arrays; `build_report` is the one entry point used by `uktool report`. Every
motion figure here is odometry: dead-reckoned from the robot's own encoder counts (MEASURED_BY);
uktool.report.truth compares the same run with the chassis' true pose when a truth file exists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uktool.device.runlog import (
    OdometryPose,
    RunLog,
    metres_per_count,
    mps_per_q16,
    odometry_step,
)
from uktool.device.runlog import tick_time_s as _tick_time_s
from uktool.errors import InputError
from uktool.planning.motion import Profile

MEASURED_BY = "odometry"  # what the figures of a Report are measured with: the robot's encoders


@dataclass(frozen=True)
class Pose:
    """Planar poses over time: positions (m) and heading (rad, unwrapped)."""

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray


@dataclass(frozen=True)
class WheelReport:
    """One wheel's travel and rate tracking, measured against the plan."""

    travel_planned_m: float
    travel_measured_m: float
    travel_error_pct: float
    rate_error_rms_mps: float
    rate_error_max_mps: float


@dataclass(frozen=True)
class Report:
    """The numbers of one run against its plan."""

    duration_s: float
    lap_time_s: float | None
    lap_time_planned_s: float | None
    lap_time_error_pct: float | None
    path_error_max_m: float
    path_error_rms_m: float
    left: WheelReport
    right: WheelReport
    outcome: str | None
    measured: Pose
    planned: Pose

    # The JSON-ready numbers (arrays left out).
    def to_json(self) -> dict:
        wheels = {"left": self.left, "right": self.right}
        return {
            "duration_s": self.duration_s,
            "lap_time_s": self.lap_time_s,
            "lap_time_planned_s": self.lap_time_planned_s,
            "lap_time_error_pct": self.lap_time_error_pct,
            "travel_error_pct": {k: w.travel_error_pct for k, w in wheels.items()},
            "travel_m": {
                k: {"planned": w.travel_planned_m, "measured": w.travel_measured_m}
                for k, w in wheels.items()
            },
            "rate_error_rms_mps": {k: w.rate_error_rms_mps for k, w in wheels.items()},
            "rate_error_max_mps": {k: w.rate_error_max_mps for k, w in wheels.items()},
            "path_error_max_m": self.path_error_max_m,
            "path_error_rms_m": self.path_error_rms_m,
            "outcome": self.outcome,
            "measured_by": MEASURED_BY,
        }


# The planned pose of the robot's axle midpoint over time, from the profile's wheel paths.
def planned_pose(profile: Profile) -> Pose:
    if profile.wheel_paths_m:
        left, right = profile.wheel_paths_m["left"], profile.wheel_paths_m["right"]
        mid = 0.5 * (left + right)
        axle = right - left
        heading = np.unwrap(np.arctan2(axle[:, 1], axle[:, 0]) + math.pi / 2)
        return Pose(profile.t, mid[:, 0], mid[:, 1], heading)
    idx = {name: i for i, name in enumerate(profile.coords)}
    return Pose(
        profile.t,
        profile.q[:, idx["x"]],
        profile.q[:, idx["y"]],
        np.unwrap(profile.q[:, idx["phi"]]),
    )


# Dead-reckon the pose from cumulative wheel counts, one uktool.device.runlog.odometry_step per
# sample (the run log's own odometry columns come from the same step); metres per count is one
# for both wheels or (left, right).
def odometry(
    t_s: np.ndarray,
    left_counts: np.ndarray,
    right_counts: np.ndarray,
    metres_per_count: float | tuple[float, float],
    track_width_m: float,
    start: tuple[float, float, float],
) -> Pose:
    per_count = metres_per_count if isinstance(metres_per_count, tuple) else (metres_per_count,) * 2
    dl = np.diff(np.asarray(left_counts, dtype=float), prepend=0) * per_count[0]
    dr = np.diff(np.asarray(right_counts, dtype=float), prepend=0) * per_count[1]
    pose = OdometryPose(*start)
    out = np.empty((len(dl), 3))
    for k, (left_m, right_m) in enumerate(zip(dl.tolist(), dr.tolist(), strict=True)):
        pose = odometry_step(pose, left_m, right_m, track_width_m)
        out[k] = (pose.x_m, pose.y_m, pose.heading_rad)
    return Pose(t_s, out[:, 0], out[:, 1], out[:, 2])


# First time at which `values` (monotone on average) reaches `target`, linearly interpolated.
def first_crossing(t_s: np.ndarray, values: np.ndarray, target: float) -> float | None:
    sign = 1.0 if target >= 0 else -1.0
    v = sign * values
    hit = np.nonzero(v >= sign * target)[0]
    if len(hit) == 0:
        return None
    k = int(hit[0])
    if k == 0:
        return float(t_s[0])
    frac = (sign * target - v[k - 1]) / (v[k] - v[k - 1])
    return float(t_s[k - 1] + frac * (t_s[k] - t_s[k - 1]))


# Lap time of a pose track: when its heading has turned as far as the planned first lap did, or,
# for a path whose lap turns by zero net angle (a figure-eight), when it has covered the planned
# lap's arc length.
def lap_time(pose: Pose, planned: Pose, planned_lap_s: float | None) -> float | None:
    if planned_lap_s is None:
        return None
    k = planned_lap_index(planned, planned_lap_s)
    turn = planned.heading_rad[k] - planned.heading_rad[0]
    if abs(turn) >= math.pi:
        return first_crossing(pose.t_s, pose.heading_rad - pose.heading_rad[0], turn)
    arc_planned = arc_length_m(planned)
    arc = arc_length_m(pose)
    return first_crossing(pose.t_s, arc, float(arc_planned[k]))


# Index of the planned sample at the end of the first lap (the last sample when it lies beyond).
def planned_lap_index(planned: Pose, planned_lap_s: float) -> int:
    return min(int(np.searchsorted(planned.t_s, planned_lap_s)), len(planned.t_s) - 1)


# Lap time error against the planned lap (%), None when either is unknown.
def lap_error_pct(lap_s: float | None, planned_lap_s: float | None) -> float | None:
    if lap_s is None or not planned_lap_s:
        return None
    return 100.0 * (lap_s - planned_lap_s) / planned_lap_s


# Cumulative distance along a pose track (m).
def arc_length_m(pose: Pose) -> np.ndarray:
    step = np.hypot(np.diff(pose.x_m, prepend=pose.x_m[0]), np.diff(pose.y_m, prepend=pose.y_m[0]))
    return np.cumsum(step)


# Robot time of telemetry ticks within a lap (s), uktool.device.runlog.tick_time_s of each.
def tick_time_s(ticks: np.ndarray, period_us: int) -> np.ndarray:
    return np.array([_tick_time_s(int(k), period_us) for k in np.asarray(ticks).tolist()])


# Distance from each measured point to the planned path (a dense polyline), in chunks.
def path_distance(measured: Pose, planned: Pose) -> np.ndarray:
    ax, ay = planned.x_m[:-1], planned.y_m[:-1]
    bx, by = planned.x_m[1:], planned.y_m[1:]
    vx, vy = bx - ax, by - ay
    vv = np.maximum(vx * vx + vy * vy, 1e-18)
    out = np.empty(len(measured.x_m))
    for start in range(0, len(out), 256):
        px = measured.x_m[start : start + 256, None]
        py = measured.y_m[start : start + 256, None]
        s = np.clip(((px - ax) * vx + (py - ay) * vy) / vv, 0.0, 1.0)
        d2 = (ax + s * vx - px) ** 2 + (ay + s * vy - py) ** 2
        out[start : start + 256] = np.sqrt(d2.min(axis=1))
    return out


# Planned wheel travel (m) at times t, from the profile's wheel surface speeds.
def planned_travel(profile: Profile, side: str, t_s: np.ndarray) -> np.ndarray:
    v = profile.wheel(side).speed_mps
    dt = np.diff(profile.t)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    return np.interp(t_s, profile.t, cum)


# One wheel's travel and rate errors from its telemetry columns.
def wheel_report(log: RunLog, profile: Profile, side: str, t_s: np.ndarray) -> WheelReport:
    h = log.header
    meas = np.asarray(log.columns[f"{side}_meas_counts"], dtype=float) * metres_per_count(h, side)
    planned = float(planned_travel(profile, side, t_s[-1:])[0])
    measured = float(meas[-1])
    err = (
        np.asarray(log.columns[f"{side}_meas_rate_q16"], dtype=float)
        - np.asarray(log.columns[f"{side}_ref_rate_q16"], dtype=float)
    ) * mps_per_q16(h, side)
    pct = 100.0 * (measured - planned) / planned if abs(planned) > 1e-12 else 0.0
    return WheelReport(
        planned, measured, pct, float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err)))
    )


# The log with the profile's geometry when it has none of its own (logged without a mission).
def with_profile_geometry(log: RunLog, profile: Profile) -> RunLog:
    if log.has_geometry():
        return log
    p = profile
    return log.with_geometry(
        p.wheel_radius_m, p.track_width_m, p.wheel_radius_left_m, p.wheel_radius_right_m
    )


# Compare a run log with the profile it was planned from.
def build_report(log: RunLog, profile: Profile) -> Report:
    log = with_profile_geometry(log, profile)
    h = log.header
    if len(log) == 0:
        raise InputError("run log", "rows", "no telemetry rows to report on")
    t_s = tick_time_s(np.asarray(log.columns["tick"]), h.period_us)
    planned = planned_pose(profile)
    start = (float(planned.x_m[0]), float(planned.y_m[0]), float(planned.heading_rad[0]))
    measured = odometry(
        np.concatenate([[0.0], t_s]),
        np.concatenate([[0], log.columns["left_meas_counts"]]),
        np.concatenate([[0], log.columns["right_meas_counts"]]),
        (metres_per_count(h, "left"), metres_per_count(h, "right")),
        h.track_width_m,
        start,
    )
    lap = lap_time(measured, planned, profile.lap_time_s)
    planned_lap = profile.lap_time_s
    lap_err = lap_error_pct(lap, planned_lap)
    dist = path_distance(measured, planned)
    return Report(
        float(t_s[-1]),
        lap,
        planned_lap,
        lap_err,
        float(dist.max()),
        float(np.sqrt(np.mean(dist**2))),
        wheel_report(log, profile, "left", t_s),
        wheel_report(log, profile, "right", t_s),
        h.outcome,
        measured,
        planned,
    )
