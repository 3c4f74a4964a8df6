"""The planned path of the axle's midpoint: the table the device holds, replayed with the
firmware's integer arithmetic and dead-reckoned with the robot's geometry, so the page draws
exactly the reference the wheels are driven along."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uktool.device.runlog import RunHeader
from uktool.report.analysis import metres_per_count, odometry, planned_pose
from uktool.trajectory.executor import replay
from uktool.trajectory.format import decode_table

MAX_POINTS = 1500  # the planned path is sent to the page thinned to about this many points


@dataclass(frozen=True)
class StartPose:
    """Where the axle's midpoint starts: metres and heading in radians."""

    x_m: float = 0.0
    y_m: float = 0.0
    heading_rad: float = 0.0

    def as_tuple(self) -> tuple[float, float, float]:
        """(x, y, heading) as report.analysis.odometry takes it."""
        return (self.x_m, self.y_m, self.heading_rad)


@dataclass(frozen=True)
class PlannedPath:
    """The planned path, thinned for the page, and the table's length in ticks."""

    x_m: tuple[float, ...]
    y_m: tuple[float, ...]
    total_ticks: int
    start: StartPose


# The start pose of a plan (its first sample), or the origin facing +x without one (a .ukt).
def start_of(profile) -> StartPose:
    if profile is None:
        return StartPose()
    p = planned_pose(profile)
    return StartPose(float(p.x_m[0]), float(p.y_m[0]), float(p.heading_rad[0]))


# Replay `table_bytes` tick by tick and dead-reckon its wheel positions from `start`.
def planned_path(table_bytes: bytes, header: RunHeader, start: StartPose) -> PlannedPath:
    table = decode_table(table_bytes, "table")
    wheels = replay(table)
    left = np.asarray(wheels["left"]["position_q16"], dtype=float) / 65536.0
    right = np.asarray(wheels["right"]["position_q16"], dtype=float) / 65536.0
    ticks = np.arange(1, len(left) + 1, dtype=float)
    pose = odometry(
        np.concatenate([[0.0], ticks]),
        np.concatenate([[0.0], left]),
        np.concatenate([[0.0], right]),
        (metres_per_count(header, "left"), metres_per_count(header, "right")),
        header.track_width_m,
        start.as_tuple(),
    )
    step = -(-len(pose.x_m) // MAX_POINTS)  # ceiling: at most MAX_POINTS, plus the last
    keep = np.unique(np.r_[np.arange(0, len(pose.x_m), step), len(pose.x_m) - 1])
    return PlannedPath(
        tuple(round(float(v), 5) for v in pose.x_m[keep]),
        tuple(round(float(v), 5) for v in pose.y_m[keep]),
        table.header.total_ticks,
        start,
    )
