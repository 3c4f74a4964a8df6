"""The run as the live page sees it: the planned path, and for every TELEMETRY row the odometry
pose, each wheel's reference and measured rate (m/s) and PWM (%), lap progress and the state;
the device's events, the outcome, and the STOP request from the page.

One LiveRun is shared by the run loop (which adds rows and events, and asks `stop_requested`)
and the server's threads (which read it and request the stop); a condition guards it.
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass, field

from uktool.device.run import fault_names
from uktool.device.runlog import (
    OdometryPose,
    RunHeader,
    metres_per_count,
    mps_per_q16,
    odometry_step,
)
from uktool.live.planned import PlannedPath
from uktool.wire import generated as g


@dataclass(frozen=True)
class Cursor:
    """How much of a LiveRun a reader has already sent: samples, events, and the outcome."""

    samples: int = 0
    events: int = 0
    ended: bool = False


@dataclass(frozen=True)
class Changes:
    """What is new for a reader since its cursor."""

    samples: list[dict]
    events: list[dict]
    end: dict | None
    cursor: Cursor


@dataclass
class _Odometry:
    """The dead-reckoned pose and the counts it was last advanced to (they restart every lap)."""

    pose: OdometryPose
    lap: int = 0
    left_counts: int = 0
    right_counts: int = 0


@dataclass
class LiveRun:
    """The shared state of one live run."""

    header: RunHeader
    planned: PlannedPath
    mission: str
    samples: list[dict] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    end: dict | None = None

    def __post_init__(self) -> None:
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._odo = _Odometry(OdometryPose(*self.planned.start.as_tuple()))
        h = self.header
        self._period_s = h.period_us * 1e-6
        self._m_per_count = (metres_per_count(h, "left"), metres_per_count(h, "right"))
        self._mps_per_q16 = (mps_per_q16(h, "left"), mps_per_q16(h, "right"))

    # The static part of the page: what runs, where, and the planned path.
    def hello(self) -> dict:
        h, p = self.header, self.planned
        return {
            "mission": self.mission,
            "port": h.port,
            "laps": h.laps,
            "lap_ticks": p.total_ticks,
            "period_s": self._period_s,
            "track_width_m": h.track_width_m,
            "planned": {"x": list(p.x_m), "y": list(p.y_m)},
            "start": p.start.as_tuple(),
        }

    # Add one run-log row (uktool.device.run.telemetry_row) as a page sample.
    def add_row(self, row: dict) -> None:
        sample = self._sample(row)
        with self._cond:
            self.samples.append(sample)
            self._cond.notify_all()

    # Add one EVENT from the device.
    def add_event(self, event: g.Event) -> None:
        entry = {
            "code": _name(g.EventCode, event.code),
            "state": _name(g.State, event.state),
            "faults": _fault_names(event.fault_bits),
            "tick": event.tick,
            "detail": event.detail,
        }
        with self._cond:
            self.events.append(entry)
            self._cond.notify_all()

    # Record how the run ended; readers send it and the page shows it.
    def finish(self, outcome: str, rows: int, seconds: float, fault_bits: int = 0) -> None:
        with self._cond:
            self.end = {
                "outcome": outcome,
                "rows": rows,
                "seconds": round(seconds, 3),
                "faults": _fault_names(fault_bits),
                "stop_clicked": self._stop.is_set(),
            }
            self._cond.notify_all()

    # The page's STOP: returns False once the run has ended (nothing left to stop).
    def request_stop(self) -> bool:
        with self._cond:
            if self.end is not None:
                return False
            self._stop.set()
            self._cond.notify_all()
            return True

    # True once the page asked to stop (the run loop sends STOP).
    def stop_requested(self) -> bool:
        return self._stop.is_set()

    # Everything new since `cursor`, waiting up to `timeout_s` for something new.
    def changes(self, cursor: Cursor, timeout_s: float) -> Changes:
        with self._cond:
            self._cond.wait_for(lambda: self._has_news(cursor), timeout_s)
            end = self.end if not cursor.ended else None
            news = Changes(
                self.samples[cursor.samples :],
                self.events[cursor.events :],
                end,
                Cursor(len(self.samples), len(self.events), cursor.ended or end is not None),
            )
        return news

    def _has_news(self, c: Cursor) -> bool:
        fresh = len(self.samples) > c.samples or len(self.events) > c.events
        return fresh or (self.end is not None and not c.ended)

    # One page sample: robot time, pose, rates (m/s), PWM (%), lap, tick, state, flags.
    def _sample(self, row: dict) -> dict:
        o = self._odo
        lap = int(row.get("lap", 1))
        if lap != o.lap:  # every lap is a fresh RUN: the counts start again from zero
            o.lap, o.left_counts, o.right_counts = lap, 0, 0
        dl, dr = row["left_meas_counts"] - o.left_counts, row["right_meas_counts"] - o.right_counts
        o.left_counts, o.right_counts = row["left_meas_counts"], row["right_meas_counts"]
        step = (dl * self._m_per_count[0], dr * self._m_per_count[1])
        o.pose = odometry_step(o.pose, step[0], step[1], self.header.track_width_m)
        kl, kr = self._mps_per_q16
        return {
            "lap": lap,
            "tick": row["tick"],
            "t": (row["tick"] + 1) * self._period_s,
            "x": o.pose.x_m,
            "y": o.pose.y_m,
            "h": o.pose.heading_rad,
            "lr": row["left_ref_rate_q16"] * kl,
            "lm": row["left_meas_rate_q16"] * kl,
            "rr": row["right_ref_rate_q16"] * kr,
            "rm": row["right_meas_rate_q16"] * kr,
            "lp": 100.0 * row["left_pwm"] / g.PWM_FULL_SCALE,
            "rp": 100.0 * row["right_pwm"] / g.PWM_FULL_SCALE,
            "state": _name(g.State, row["state"]),
            "flags": _flag_names(row["flags"]),
        }


# The name of an enum value, or the number when this host does not know it.
@functools.cache
def _name(enum: type, value: int) -> str:
    try:
        return str(enum(value).name)
    except ValueError:
        return str(value)


# Names of the set fault bits ("" for none).
def _fault_names(bits: int) -> str:
    return fault_names(bits) if bits else ""  # the page shows faults only when there are some


# Names of the set TELEMETRY flags ("" for none).
@functools.cache
def _flag_names(bits: int) -> str:
    return "|".join(f.name for f in g.TelemetryFlag if bits & f and f.name is not None)
