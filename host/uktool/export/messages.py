"""A run as timestamped messages for Foxglove: poses, paths, transforms and plot messages.

Frames: `world` is the mission's frame (the planned path); `start` is the robot's pose at the
run's start (the run log's odometry and the truth file are in it), placed in `world` at the
planned start pose by one FrameTransform (the identity without a mission); `base_link` is the
robot, moved by the odometry at every row. Log times are the run's: the log header's
`started_utc` plus the row's robot time (`time_s`), so plots line up with the run's clock.
Pure: the log, the planned pose and the truth rows in, the messages out.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass
from typing import Any

from uktool.device.runlog import RunHeader, RunLog, tick_time_s
from uktool.errors import InputError
from uktool.report.analysis import Pose
from uktool.wire.generated import State, TelemetryFlag
from uktool.world.truth import TruthRow

WORLD, START, ROBOT = "world", "start", "base_link"
# topic -> schema name, in the order the channels are registered
TOPICS: dict[str, str] = {
    "/tf": "foxglove.FrameTransform",
    "/odometry/pose": "foxglove.PoseInFrame",
    "/odometry/path": "foxglove.PosesInFrame",
    "/planned/path": "foxglove.PosesInFrame",
    "/truth/pose": "foxglove.PoseInFrame",
    "/truth/path": "foxglove.PosesInFrame",
    "/wheels/left": "uktool.Wheel",
    "/wheels/right": "uktool.Wheel",
    "/device": "uktool.DeviceState",
}


@dataclass(frozen=True)
class Message:
    """One message of the export: its topic, log time (ns since the epoch) and JSON body."""

    topic: str
    log_time_ns: int
    data: dict[str, Any]


@dataclass(frozen=True)
class Truth:
    """One run of a truth file (the chassis' true pose per tick or per video frame)."""

    source: str
    run: int
    rows: list[TruthRow]


# The run's start as ns since the epoch (0 when the log does not say when it started).
def run_start_ns(header: RunHeader, source: str = "run log") -> int:
    if not header.started_utc:
        return 0
    try:
        start = dt.datetime.fromisoformat(header.started_utc)
    except ValueError:
        raise InputError(
            source, "started_utc", f"not an ISO time, got {header.started_utc!r}"
        ) from None
    return max(int(start.timestamp()) * 1_000_000_000, 0)


# A Foxglove time from ns since the epoch.
def stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


# A planar pose as a Foxglove Pose: z = 0, the heading a rotation about z.
def planar_pose(x_m: float, y_m: float, heading_rad: float) -> dict[str, Any]:
    return {
        "position": {"x": x_m, "y": y_m, "z": 0.0},
        "orientation": {
            "x": 0.0,
            "y": 0.0,
            "z": math.sin(heading_rad / 2),
            "w": math.cos(heading_rad / 2),
        },
    }


# A FrameTransform placing `child` at a planar pose in `parent`.
def transform(ns: int, parent: str, child: str, x: float, y: float, h: float) -> dict[str, Any]:
    p = planar_pose(x, y, h)
    return {
        "timestamp": stamp(ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": p["position"],
        "rotation": p["orientation"],
    }


# A PosesInFrame of a whole track.
def path(ns: int, frame: str, xs, ys, hs) -> dict[str, Any]:
    poses = [planar_pose(float(x), float(y), float(h)) for x, y, h in zip(xs, ys, hs, strict=True)]
    return {"timestamp": stamp(ns), "frame_id": frame, "poses": poses}


# The messages of every telemetry row: the robot's transform and pose, both wheels, the state.
def row_messages(log: RunLog, t0_ns: int) -> list[Message]:
    c, out = log.columns, []
    for i in range(len(log)):
        ns = t0_ns + round(c["time_s"][i] * 1e9)
        x, y, h = c["x_m"][i], c["y_m"][i], c["heading_rad"][i]
        out += [
            Message("/tf", ns, transform(ns, START, ROBOT, x, y, h)),
            Message(
                "/odometry/pose",
                ns,
                {"timestamp": stamp(ns), "frame_id": START, "pose": planar_pose(x, y, h)},
            ),
            Message("/wheels/left", ns, _wheel(c, i, "left", ns)),
            Message("/wheels/right", ns, _wheel(c, i, "right", ns)),
            Message("/device", ns, _device(c, i, ns)),
        ]
    return out


# One wheel's plot message at row i.
def _wheel(c: dict[str, list], i: int, side: str, ns: int) -> dict[str, Any]:
    def col(name: str) -> Any:
        return c[f"{side}_{name}"][i]

    return {
        "timestamp": stamp(ns),
        "lap": c["lap"][i],
        "tick": c["tick"][i],
        "time_s": c["time_s"][i],
        "ref_speed_mps": col("ref_speed_mps"),
        "meas_speed_mps": col("meas_speed_mps"),
        "ref_travel_m": col("ref_travel_m"),
        "meas_travel_m": col("meas_travel_m"),
        "travel_error_m": col("meas_travel_m") - col("ref_travel_m"),
        "pwm_pct": col("pwm") / 1024 * 100,
        "ref_counts": col("ref_counts"),
        "meas_counts": col("meas_counts"),
        "ref_rate_q16": col("ref_rate_q16"),
        "meas_rate_q16": col("meas_rate_q16"),
        "pwm": col("pwm"),
    }


# The device state message at row i.
def _device(c: dict[str, list], i: int, ns: int) -> dict[str, Any]:
    state, flags = c["state"][i], c["flags"][i]
    names = [f.name for f in TelemetryFlag if flags & f and f.name is not None]
    return {
        "timestamp": stamp(ns),
        "lap": c["lap"][i],
        "tick": c["tick"][i],
        "time_s": c["time_s"][i],
        "host_time_s": c["host_time_s"][i],
        "state": state,
        "state_name": State(state).name if state in State._value2member_map_ else str(state),
        "flags": flags,
        "flag_names": names,
    }


# The truth run's poses on the clock of the log's last lap (the report compares that lap with
# it): a truth row at t_s after RUN is the telemetry tick that ends one period later.
def truth_messages(log: RunLog, truth: Truth, t0_ns: int) -> list[Message]:
    lap = log.lap(log.lap_numbers()[-1])
    period_us = log.header.period_us
    offset_s = lap.columns["time_s"][0] - tick_time_s(lap.columns["tick"][0], period_us)
    out = []
    for r in truth.rows:
        ns = t0_ns + round((offset_s + r.t_s + period_us * 1e-6) * 1e9)
        body = {
            "timestamp": stamp(ns),
            "frame_id": START,
            "pose": planar_pose(r.x_m, r.y_m, r.heading_rad),
        }
        out.append(Message("/truth/pose", ns, body))
    rows = truth.rows
    body = path(
        t0_ns, START, [r.x_m for r in rows], [r.y_m for r in rows], [r.heading_rad for r in rows]
    )
    return [Message("/truth/path", t0_ns, body), *out]


# Every message of the export, in log-time order: the frames and whole paths at the start, then
# each row's, and the truth's when given. `planned` is the mission's planned pose (or None);
# `source` names the log in errors.
def export_messages(
    log: RunLog, planned: Pose | None, truth: Truth | None, source: str = "run log"
) -> list[Message]:
    if len(log) == 0:
        raise InputError(source, "rows", "no telemetry rows to export")
    if any(math.isnan(v) for v in log.columns["x_m"]):
        raise InputError(
            source,
            "wheel_radius_m",
            "the log has no robot geometry (run without --mission): give --mission MISSION.yaml",
        )
    t0 = run_start_ns(log.header, source)
    start = (0.0, 0.0, 0.0) if planned is None else _start_of(planned)
    c = log.columns
    out = [
        Message("/tf", t0, transform(t0, WORLD, START, *start)),
        Message("/odometry/path", t0, path(t0, START, c["x_m"], c["y_m"], c["heading_rad"])),
    ]
    if planned is not None:
        body = path(t0, WORLD, planned.x_m, planned.y_m, planned.heading_rad)
        out.append(Message("/planned/path", t0, body))
    out += row_messages(log, t0)
    if truth is not None:
        out += truth_messages(log, truth, t0)
    return sorted(out, key=lambda m: m.log_time_ns)


# The planned start pose (x, y, heading).
def _start_of(planned: Pose) -> tuple[float, float, float]:
    return float(planned.x_m[0]), float(planned.y_m[0]), float(planned.heading_rad[0])
