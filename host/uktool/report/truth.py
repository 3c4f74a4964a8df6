"""Compare a run with the chassis' true pose (a truth CSV, uktool.world.truth): true lap time,
true path error, true final position error, and how far the odometry drifted from the truth.

One run of the truth file is compared with one lap of the run log (each lap is one RUN of the
table, and each RUN is one run of the truth file). Truth poses are in the frame of the run's
start pose; they are placed in the plan's frame by composing them with the planned start pose,
and on the report's clock by their tick (the truth row of tick k is the instant of TELEMETRY tick
k, uktool.report.analysis.tick_time_s), so true and odometry figures share one frame and one
clock. Pure functions over rows and arrays; reading the file is the caller's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uktool.device.runlog import RunLog
from uktool.errors import InputError
from uktool.report.analysis import (
    Pose,
    Report,
    arc_length_m,
    lap_error_pct,
    path_distance,
    planned_lap_index,
    tick_time_s,
)
from uktool.world.truth import TruthRow, runs

MEASURED_BY = "truth"  # the figures of a TruthReport: the chassis' true pose, not the encoders
# A measured (camera) truth file has a row per frame: the pose at a logged tick is interpolated
# between the frames around it when they are at most this far apart; a tick in a longer gap (the
# marker unseen) is left out of every figure, never guessed.
MAX_FRAME_GAP_S = 0.2
# A lap ends at the first forward crossing of the start gate after the true pose has covered this
# share of the planned lap's arc length (a figure-eight passes its start point half-way round).
LAP_ARC_SHARE = 0.75
# The gate is a segment: a crossing counts within this share of the planned lap's largest
# distance from the start point (a closed path may cross the gate's line far from the start).
GATE_HALF_WIDTH_SHARE = 0.5


@dataclass(frozen=True)
class TruthInput:
    """A truth file's rows and which of its runs to compare with which lap (None: the last)."""

    source: str  # the file's name as the user gave it, for messages and provenance
    rows: list[TruthRow]
    run: int | None = None
    lap: int | None = None


@dataclass(frozen=True)
class TruthReport:
    """One lap of a run against the chassis' true pose and the plan."""

    source: str
    run: int
    lap: int
    rows: int  # truth rows compared (ticks 0 to the lap's last logged tick)
    lap_time_s: float | None
    lap_time_planned_s: float | None
    lap_time_error_pct: float | None
    path_error_max_m: float
    path_error_rms_m: float
    final_position_error_m: float
    odometry_drift_max_m: float
    true: Pose  # in the plan's frame, on the report's clock
    drift_m: np.ndarray  # odometry minus truth distance at each logged tick of the lap

    # The JSON-ready numbers (arrays left out).
    def to_json(self) -> dict:
        return {
            "measured_by": MEASURED_BY,
            "file": self.source,
            "run": self.run,
            "lap": self.lap,
            "rows": self.rows,
            "lap_time_s": self.lap_time_s,
            "lap_time_planned_s": self.lap_time_planned_s,
            "lap_time_error_pct": self.lap_time_error_pct,
            "path_error_max_m": self.path_error_max_m,
            "path_error_rms_m": self.path_error_rms_m,
            "final_position_error_m": self.final_position_error_m,
            "odometry_drift_max_m": self.odometry_drift_max_m,
        }


# The run to compare (default: the last in the file) and its rows in tick order.
def select_run(rows: list[TruthRow], run: int | None, source: str) -> tuple[int, list[TruthRow]]:
    by_run = runs(rows)
    if not by_run:
        raise InputError(source, "rows", "no truth rows after the header")
    number = max(by_run) if run is None else run
    if number not in by_run:
        held = ", ".join(str(n) for n in sorted(by_run))
        raise InputError(source, "run", f"no run {number} in the file (it holds runs {held})")
    return number, by_run[number]


# The truth rows of ticks 0 .. the lap's last logged tick; InputError unless every logged tick
# of the lap has exactly one truth row.
def covering_rows(
    run_rows: list[TruthRow], lap_ticks: np.ndarray, run: int, lap: int, source: str
) -> list[TruthRow]:
    field = f"run {run} tick"
    seen: set[int] = set()
    for r in run_rows:
        if r.tick in seen:
            raise InputError(source, field, f"tick {r.tick} appears twice")
        seen.add(r.tick)
    first, last = int(lap_ticks.min()), int(lap_ticks.max())
    missing = [int(k) for k in lap_ticks if int(k) not in seen]
    if missing:
        span = f"ticks {run_rows[0].tick}-{run_rows[-1].tick}"
        raise InputError(
            source,
            field,
            f"no tick {missing[0]} ({len(missing)} of the run log's lap {lap} ticks "
            f"{first}-{last} missing; the run holds {span})",
        )
    return [r for r in run_rows if r.tick <= last]


# A measured file's rows resampled at the lap's logged ticks (linear in time, heading unwrapped);
# ticks in a gap longer than MAX_FRAME_GAP_S, or outside the frames, have no row.
def resampled_rows(
    run_rows: list[TruthRow], lap_ticks: np.ndarray, period_us: int, run: int, lap: int, source: str
) -> list[TruthRow]:
    if len(run_rows) < 2:
        raise InputError(source, f"run {run}", "fewer than two frames with the robot seen")
    t = np.array([r.t_s for r in run_rows])
    if np.any(np.diff(t) <= 0):
        raise InputError(source, f"run {run} t_s", "frames are not in time order")
    x, y = np.array([r.x_m for r in run_rows]), np.array([r.y_m for r in run_rows])
    heading = np.unwrap(np.array([r.heading_rad for r in run_rows]))
    ticks = np.unique(np.asarray(lap_ticks, dtype=int))
    t_ticks = ticks * period_us * 1e-6
    after = np.searchsorted(t, t_ticks)  # the frame at or after each tick's instant
    inside = (after > 0) & (after < len(t))
    at = np.clip(after, 1, len(t) - 1)
    gap_ok = (t[at] - t[at - 1]) <= MAX_FRAME_GAP_S
    exact = (after < len(t)) & (t[np.minimum(after, len(t) - 1)] == t_ticks)
    keep = (inside & gap_ok) | exact
    if not np.any(keep):
        raise InputError(source, f"run {run}", f"no frame covers the run log's lap {lap}")
    q = np.array([r.quality_px or 0.0 for r in run_rows])
    out = []
    for k, tk in zip(ticks[keep], t_ticks[keep], strict=True):
        xi, yi, hi, qi = (float(np.interp(tk, t, v)) for v in (x, y, heading, q))
        out.append(TruthRow(run, int(k), float(tk), xi, yi, hi, math.nan, math.nan, qi))
    return out


# Truth rows as a pose track in the plan's frame (composed with the planned start pose), timed
# on the report's clock.
def true_pose(rows: list[TruthRow], start: tuple[float, float, float], period_us: int) -> Pose:
    x0, y0, h0 = start
    c, s = math.cos(h0), math.sin(h0)
    x = np.array([r.x_m for r in rows])
    y = np.array([r.y_m for r in rows])
    heading = np.unwrap(np.array([r.heading_rad for r in rows]))
    ticks = np.array([r.tick for r in rows])
    return Pose(tick_time_s(ticks, period_us), x0 + c * x - s * y, y0 + s * x + c * y, h0 + heading)


# When a pose track first crosses the start gate forward after going around (s), or None: the
# gate is the line through the planned start pose perpendicular to its heading, limited to a
# segment about the start point; going around is covering LAP_ARC_SHARE of the planned lap.
def gate_lap_time(pose: Pose, planned: Pose, planned_lap_s: float | None) -> float | None:
    if planned_lap_s is None:
        return None
    k = planned_lap_index(planned, planned_lap_s)
    x0, y0, h0 = planned.x_m[0], planned.y_m[0], planned.heading_rad[0]
    ux, uy = math.cos(h0), math.sin(h0)
    lap_arc_m = float(arc_length_m(planned)[k])
    reach_m = float(np.max(np.hypot(planned.x_m[: k + 1] - x0, planned.y_m[: k + 1] - y0)))
    half_width_m = GATE_HALF_WIDTH_SHARE * reach_m
    ahead_m = (pose.x_m - x0) * ux + (pose.y_m - y0) * uy  # signed distance past the gate
    side_m = -(pose.x_m - x0) * uy + (pose.y_m - y0) * ux  # along the gate
    around = arc_length_m(pose) >= LAP_ARC_SHARE * lap_arc_m
    for i in np.nonzero(around[1:] & (ahead_m[:-1] < 0) & (ahead_m[1:] >= 0))[0]:
        frac = -ahead_m[i] / (ahead_m[i + 1] - ahead_m[i])
        if abs(side_m[i] + frac * (side_m[i + 1] - side_m[i])) <= half_width_m:
            return float(pose.t_s[i] + frac * (pose.t_s[i + 1] - pose.t_s[i]))
    return None


# Distance between the odometry pose and the true pose at each logged tick of the lap (m).
def odometry_drift_m(
    odometry: Pose, lap_ticks: np.ndarray, true: Pose, true_ticks: np.ndarray
) -> np.ndarray:
    index = {int(k): i for i, k in enumerate(true_ticks)}
    rows = np.array([i for i, k in enumerate(lap_ticks) if int(k) in index], dtype=int)
    at = np.array([index[int(lap_ticks[i])] for i in rows], dtype=int)
    # odometry[0] is the start pose; odometry[i + 1] is the pose after log row i (a measured
    # file's gaps leave their ticks out)
    return np.hypot(odometry.x_m[rows + 1] - true.x_m[at], odometry.y_m[rows + 1] - true.y_m[at])


# Compare one lap (its log rows and its odometry report) with one run of the truth file.
def build_truth_report(
    lap_log: RunLog, lap_report: Report, truth: TruthInput, lap: int, planned_lap_s: float | None
) -> TruthReport:
    run, run_rows = select_run(truth.rows, truth.run, truth.source)
    lap_ticks = np.asarray(lap_log.columns["tick"], dtype=int)
    if run_rows and run_rows[0].measured:
        period = lap_log.header.period_us
        rows = resampled_rows(run_rows, lap_ticks, period, run, lap, truth.source)
    else:
        rows = covering_rows(run_rows, lap_ticks, run, lap, truth.source)
    planned = lap_report.planned
    start = (float(planned.x_m[0]), float(planned.y_m[0]), float(planned.heading_rad[0]))
    true = true_pose(rows, start, lap_log.header.period_us)
    lap_s = gate_lap_time(true, planned, planned_lap_s)
    dist = path_distance(true, planned)
    final_m = math.hypot(true.x_m[-1] - planned.x_m[-1], true.y_m[-1] - planned.y_m[-1])
    drift = odometry_drift_m(
        lap_report.measured, lap_ticks, true, np.array([r.tick for r in rows], dtype=int)
    )
    return TruthReport(
        truth.source,
        run,
        lap,
        len(rows),
        lap_s,
        planned_lap_s,
        lap_error_pct(lap_s, planned_lap_s),
        float(dist.max()),
        float(np.sqrt(np.mean(dist**2))),
        final_m,
        float(drift.max()),
        true,
        drift,
    )
