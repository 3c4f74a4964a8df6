"""The teleop's status block: a few lines redrawn in place with ANSI codes (no curses)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from uktool.teleop.control import Q16, Geometry, Pose, Teleop, WheelRates
from uktool.wire import generated as g

HELP = (
    "arrows or WASD: drive while held | 1-9, +/-: speed | space: stop | q, Ctrl-C: quit | "
    "Ctrl-Z: stop and suspend"
)
CLEAR_LINE = "\x1b[2K"


@dataclass(frozen=True)
class View:
    """Everything the status block shows."""

    teleop: Teleop
    rates: WheelRates  # the setpoint being sent
    telemetry: g.Telemetry | None  # the device's latest
    state: int  # the device's latest known state
    pose: Pose
    fault_names: str = "none"
    note: str = ""  # the last event or refusal


# One wheel's line: set and measured speed in m/s and counts/tick, and its PWM.
def _wheel(name: str, set_q16: int, view: View, geom: Geometry) -> str:
    t = view.telemetry
    meas_q16 = 0 if t is None else getattr(t, f"{name}_meas_rate_q16")
    pwm = 0 if t is None else getattr(t, f"{name}_pwm")
    set_cpt, meas_cpt = set_q16 / Q16, meas_q16 / Q16
    return (
        f"{name:5s} set {geom.speed_mps(set_cpt, name):+.3f} m/s {set_cpt:+7.3f} c/t   "
        f"meas {geom.speed_mps(meas_cpt, name):+.3f} m/s {meas_cpt:+7.3f} c/t   pwm {pwm:+5d}"
    )


# The status lines for `view`.
def status_lines(view: View, geom: Geometry) -> list[str]:
    tp, p = view.teleop, view.pose
    state = g.State(view.state).name
    return [
        f"speed {tp.level}/9 ({tp.speed_mps:.2f} m/s)  state {state}  faults {view.fault_names}"
        + (f"  {view.note}" if view.note else ""),
        _wheel("left", view.rates.left_q16, view, geom),
        _wheel("right", view.rates.right_q16, view, geom),
        f"odometry x {p.x_m:+.3f} m  y {p.y_m:+.3f} m  heading {math.degrees(p.heading_rad):+.1f}°",
    ]


# The bytes that redraw `lines` over the previous block of `previous` lines.
def redraw(lines: list[str], previous: int) -> str:
    up = f"\x1b[{previous}F" if previous else "\r"
    return up + "".join(f"{CLEAR_LINE}{line}\n" for line in lines)  # OPOST adds the \r
